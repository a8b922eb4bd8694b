"""What every route depends on: the service, the caller's credential, who it is.

Routes take the service through ``Depends(get_service)``, so tests may swap it with
``app.dependency_overrides[get_service]``.
"""

import hmac
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from groundstation.service import GroundstationService

bearer = HTTPBearer(auto_error=False)


def get_service(request: Request) -> GroundstationService:
    service: GroundstationService | None = getattr(request.app.state, "service", None)
    if service is None:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, "the ground station is starting"
        )
    return service


def require_token(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> None:
    token: str = request.app.state.api_token
    if credentials is None or not hmac.compare_digest(
        credentials.credentials.encode(), token.encode()
    ):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "a valid 'Authorization: Bearer <token>' header is required",
            headers={"WWW-Authenticate": 'Bearer realm="groundstation"'},
        )


def caller(request: Request) -> str:
    """Who is calling, for the record of API actions."""
    host = request.client.host if request.client else "unknown"
    return f"operator@{host}"


Service = Annotated[GroundstationService, Depends(get_service)]
Caller = Annotated[str, Depends(caller)]
AUTH = [Depends(require_token)]

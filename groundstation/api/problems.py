"""RFC 9457 problem details: the body of every error the API returns."""

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from groundstation.protocol.rest import Problem

PROBLEM = "application/problem+json"

_log = logging.getLogger(__name__)

_TITLES = {
    400: "Bad Request",
    401: "Unauthorized",
    404: "Not Found",
    405: "Method Not Allowed",
    409: "Conflict",
    413: "Content Too Large",
    422: "Invalid request",
    503: "Service Unavailable",
}


def documented() -> dict[int | str, dict[str, Any]]:
    """The error answers every operation may give, for the OpenAPI document: a
    problem-details body as ``application/problem+json``."""
    body = {"schema": {"$ref": "#/components/schemas/Problem"}}
    out: dict[int | str, dict[str, Any]] = {}
    for code, title in {**_TITLES, 500: "Internal Server Error"}.items():
        if code != 405:
            out[code] = {
                "description": title,
                "model": Problem,
                "content": {PROBLEM: body},
            }
    return out


def problem(
    status_code: int,
    detail: str = "",
    title: str | None = None,
    headers: dict[str, str] | None = None,
) -> JSONResponse:
    body = Problem(
        title=title or _TITLES.get(status_code, "Error"),
        status=status_code,
        detail=detail,
    )
    return JSONResponse(
        body.model_dump(), status_code=status_code, media_type=PROBLEM, headers=headers
    )


def install(app: FastAPI) -> None:
    """Every error as problem details, an unexpected one as a logged 500."""

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Any:
        return problem(
            exc.status_code,
            str(exc.detail),
            headers=dict(exc.headers) if exc.headers else None,
        )

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> Any:
        parts = [
            f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}"
            for err in exc.errors()
        ]
        return problem(422, "; ".join(parts))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> Any:
        _log.exception("%s %s failed", request.method, request.url.path)
        return problem(
            500, f"internal error: {type(exc).__name__}", title="Internal Server Error"
        )

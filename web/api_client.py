"""The UI's only way to act: the ground station's REST API, over httpx.

The page never publishes on Zenoh; starting and stopping missions goes through
the API, the one place that validates operator commands (STYLE §1). Every call
returns an ``ApiResult`` and never raises: Viser runs button callbacks on its own
threads, and an exception there would only vanish into a log, while the operator
needs to read what went wrong in the page's status line.

Responses are read with the API's own models (``groundstation.protocol.rest``):
a body of another shape is an error the status line shows, never a guess.

The client holds no credential: every call takes the token of the operator it is
made for (``token=``), so that one UI process serves several browsers, each acting
with its own login, and a browser that has not logged in cannot act at all.

The transport is injectable (``httpx.MockTransport`` in the unit tests).
"""

import logging
import ssl
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
from pydantic import TypeAdapter, ValidationError

from groundstation.protocol import CommandKind
from groundstation.protocol.rest import (
    MissionOut,
    ParameterValue,
    ScenarioOut,
    VehicleCommandOut,
)

_log = logging.getLogger(__name__)

DEFAULT_SCENARIOS: tuple[str, ...] = ("holding",)
"""Offered when the API does not list its scenarios (yet)."""


@dataclass(frozen=True)
class ApiResult:
    """What one request gave, in words the status line can show."""

    ok: bool
    message: str
    status_code: int | None = None
    """HTTP status, or None when no answer came (refused, timed out)."""
    body: Any = field(default=None, compare=False)


def tls_verify(ca_file: Path | None) -> ssl.SSLContext | bool:
    """What httpx verifies an ``https`` API's certificate against."""
    if ca_file is None:
        return True
    return ssl.create_default_context(cafile=str(ca_file))


class ApiClient:
    """Missions, emergency, vehicle commands and scenarios at ``{base_url}/api/v1``.

    Args:
        base_url: the API root, e.g. ``http://127.0.0.1:8000``.
        timeout_s: per request; short, because an operator is waiting on it.
        transport: an httpx transport, for tests.
        ca_file: for an ``https`` API, the CA that signed its certificate (a
            deployment's ``ca.pem``); None: the system's trusted CAs.
    """

    def __init__(
        self,
        base_url: str,
        timeout_s: float = 5.0,
        transport: httpx.BaseTransport | None = None,
        ca_file: Path | None = None,
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self._client = httpx.Client(
            base_url=self.base_url,
            headers={"Accept": "application/json"},
            timeout=timeout_s,
            transport=transport,
            verify=tls_verify(ca_file),
        )

    def close(self) -> None:
        self._client.close()

    def __enter__(self) -> "ApiClient":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def check_token(self, token: str) -> ApiResult:
        """``GET /api/v1/auth``: ok when the API takes ``token`` as the operator's."""
        result = self._request("GET", "/api/v1/auth", token=token)
        if result.status_code == 401:
            return ApiResult(False, "the API refused this token", 401)
        return result

    def scenario_list(self, token: str | None = None) -> list[ScenarioOut] | None:
        """``GET /api/v1/scenarios`` (names, descriptions, parameter schemas);
        None if it does not answer or answers in another shape."""
        result = self._request(
            "GET", "/api/v1/scenarios", model=_SCENARIOS, token=token
        )
        return result.body if result.ok else None

    def scenarios(self, token: str | None = None) -> list[str] | None:
        """Scenario names from ``GET /api/v1/scenarios``; None if it does not answer."""
        listed = self.scenario_list(token)
        return [s.name for s in listed] if listed else None

    def current_mission(self, token: str | None = None) -> ApiResult:
        """``GET /api/v1/missions/current``; body: ``MissionOut`` (404: none)."""
        return self._request(
            "GET", "/api/v1/missions/current", model=_MISSION, token=token
        )

    def start_mission(
        self,
        scenario: str,
        parameters: Mapping[str, ParameterValue] | None = None,
        vehicles: list[str] | None = None,
        *,
        token: str | None = None,
    ) -> ApiResult:
        """``POST /api/v1/missions``; the body of an ok result is a ``MissionOut``.

        ``vehicles``: which live vehicles fly it; all of them when None."""
        body: dict[str, Any] = {
            "scenario": scenario,
            "parameters": dict(parameters or {}),
        }
        if vehicles is not None:
            body["vehicles"] = vehicles
        return self._request(
            "POST", "/api/v1/missions", json=body, model=_MISSION, token=token
        )

    def update_mission(
        self, parameters: Mapping[str, ParameterValue], *, token: str | None = None
    ) -> ApiResult:
        """``PATCH /api/v1/missions/current``: the running mission's parameters,
        effective at the planner's next tick; body: ``MissionOut``."""
        return self._request(
            "PATCH",
            "/api/v1/missions/current",
            json={"parameters": dict(parameters)},
            model=_MISSION,
            token=token,
        )

    def stop_mission(self, *, token: str | None = None) -> ApiResult:
        """``POST /api/v1/missions/current/stop``; body: ``MissionOut``."""
        return self._request(
            "POST", "/api/v1/missions/current/stop", model=_MISSION, token=token
        )

    def land_all(self, *, token: str | None = None) -> ApiResult:
        """``POST /api/v1/emergency/land-all``: stop the mission, land every vehicle;
        body: a ``VehicleCommandOut`` per vehicle."""
        return self._request(
            "POST", "/api/v1/emergency/land-all", model=_COMMANDS, token=token
        )

    def vehicle_command(
        self, vehicle_id: str, kind: CommandKind, *, token: str | None = None
    ) -> ApiResult:
        """``POST /api/v1/vehicles/{id}/commands``; body: ``VehicleCommandOut``."""
        return self._request(
            "POST",
            f"/api/v1/vehicles/{vehicle_id}/commands",
            json={"kind": kind.value},
            model=_COMMAND,
            token=token,
        )

    def _request(
        self,
        method: str,
        path: str,
        json: dict[str, Any] | None = None,
        model: TypeAdapter[Any] | None = None,
        token: str | None = None,
    ) -> ApiResult:
        headers = {"Authorization": f"Bearer {token}"} if token else None
        try:
            response = self._client.request(method, path, json=json, headers=headers)
        except httpx.TimeoutException:
            return ApiResult(False, f"{method} {path}: no answer from {self.base_url}")
        except httpx.HTTPError as exc:
            return ApiResult(
                False, f"{method} {path}: cannot reach {self.base_url} ({exc})"
            )
        except Exception as exc:  # never into Viser's callback thread
            _log.exception("%s %s failed", method, path)
            return ApiResult(False, f"{method} {path}: {type(exc).__name__}: {exc}")
        body = _json_or_none(response)
        if response.is_success:
            if model is not None:
                try:
                    body = model.validate_python(body)
                except ValidationError as exc:
                    return ApiResult(
                        False,
                        f"{method} {path}: {response.status_code} but an unexpected "
                        f"answer ({exc.error_count()} field errors)",
                        response.status_code,
                        body,
                    )
            return ApiResult(
                True,
                f"{method} {path}: {response.status_code} {_summary(body)}".rstrip(),
                response.status_code,
                body,
            )
        return ApiResult(
            False,
            f"{method} {path}: {response.status_code} "
            f"{_problem(body) or response.reason_phrase}",
            response.status_code,
            body,
        )


def _json_or_none(response: httpx.Response) -> Any:
    try:
        return response.json()
    except ValueError:
        return None


def _problem(body: Any) -> str:
    """The human part of an RFC 9457 problem (or FastAPI ``detail``) body."""
    if not isinstance(body, dict):
        return ""
    parts = [
        str(body[key]) for key in ("title", "detail") if body.get(key) not in (None, "")
    ]
    return ": ".join(parts)[:300]


def _summary(body: Any) -> str:
    if isinstance(body, MissionOut):
        return f"(mission {body.mission_id} {body.phase})"
    if isinstance(body, VehicleCommandOut):
        verdict = "accepted" if body.accepted else f"refused: {body.reason}"
        return f"({body.vehicle_id} {verdict})"
    if isinstance(body, list):
        return f"({len(body)} vehicles)"
    return ""


_SCENARIOS: TypeAdapter[list[ScenarioOut]] = TypeAdapter(list[ScenarioOut])
_MISSION: TypeAdapter[MissionOut] = TypeAdapter(MissionOut)
_COMMAND: TypeAdapter[VehicleCommandOut] = TypeAdapter(VehicleCommandOut)
_COMMANDS: TypeAdapter[list[VehicleCommandOut]] = TypeAdapter(list[VehicleCommandOut])

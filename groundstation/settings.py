"""Process settings of the ground station (environment prefix ``GS_``).

The Zenoh fields (``GS_NAMESPACE``, ``GS_MODE``, ``GS_CONNECT``, ``GS_LISTEN``,
``GS_ZENOH_CONFIG``, ``GS_MULTICAST_SCOUTING``) and ``endpoints()``/``keys()``
come from ``ZenohSettings``.
"""

import os
import secrets
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.paths import state_dir
from groundstation.protocol.settings import ZenohSettings


class GroundstationSettings(BaseSettings, ZenohSettings):
    model_config = SettingsConfigDict(env_prefix="GS_", frozen=True)

    api_host: str = "127.0.0.1"
    api_port: int = Field(default=8000, ge=0, le=65535)
    api_token: str | None = None
    """Bearer token of the mutating endpoints (``GS_API_TOKEN``)."""
    api_token_file: Path | None = None
    """Where the token is kept when ``api_token`` is unset (``GS_API_TOKEN_FILE``;
    None: ``default_token_file()``): read if it exists, else generated once and
    written there (mode 0600), so that a restarted ground station keeps its
    operators' token. The token is never printed or logged."""
    api_read_requires_token: bool = False
    """``GS_API_READ_REQUIRES_TOKEN=true``: the read endpoints need the token too."""
    api_max_body_bytes: int = Field(default=64 * 1024, ge=1024, le=16 * 1024 * 1024)
    """Larger request bodies are refused with 413 before they are read."""
    api_tls_cert_file: Path | None = None
    """``GS_API_TLS_CERT_FILE``: serve the API over HTTPS with this certificate
    (PEM, its chain after it), with ``api_tls_key_file``; None: plain HTTP."""
    api_tls_key_file: Path | None = None
    """``GS_API_TLS_KEY_FILE``: the private key of ``api_tls_cert_file`` (PEM)."""
    api_max_event_streams: int = Field(default=16, ge=1, le=1024)
    """Live streams (``GET /api/v1/events``) open at once; one more is refused
    with 503 (``GS_API_MAX_EVENT_STREAMS``): each polls in the planner's process."""
    rate_hz: float = Field(default=15.0, ge=1.0, le=100.0)
    setpoint_ttl_s: float = Field(default=0.5, gt=0.0, le=10.0)
    planner_mode: Literal["exact", "swarm"] = "exact"
    """``swarm``: per-vehicle weights with a neighbour cut-off, for large M."""
    planner_shards: bool = False
    """``GS_PLANNER_SHARDS=true``: plan in the ``groundstation planner-shard``
    processes on the network (each its part of the swarm, against the others'
    plans), and in this process only while none is alive."""
    adaptive_samples: bool = True
    """Cut a replan's N below the configured one when ticks get too slow for the
    rate (groundstation/mission/budget.py); False: always the configured N."""
    recordings_dir: Path | None = None
    """Where every mission's MCAP recording and summary are kept
    (``GS_RECORDINGS_DIR``); None: ``$XDG_STATE_HOME/pi-swarm/missions``."""
    record_missions: bool = True
    """Record every mission to MCAP (``GS_RECORD_MISSIONS=false``: memory only)."""
    planner_seed: int = Field(default=0, ge=0, lt=2**62)
    """Noise seed of the first mission's planner; each next mission takes the next."""
    instance_id: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_-]{1,64}$")
    """This instance's name in the leader election (``GS_INSTANCE_ID``); None: a
    random ``gs-<hex>`` at each start. Two instances on one namespace: one leads,
    the other is its hot standby (groundstation/leadership.py)."""

    @field_validator("api_tls_cert_file", "api_tls_key_file", mode="before")
    @classmethod
    def _empty_is_unset(cls, value: object) -> object:
        return None if value == "" else value

    @model_validator(mode="after")
    def _tls_pair(self) -> "GroundstationSettings":
        if (self.api_tls_cert_file is None) != (self.api_tls_key_file is None):
            raise ValueError(
                "GS_API_TLS_CERT_FILE and GS_API_TLS_KEY_FILE go together: set "
                "both for HTTPS, or neither"
            )
        return self

    def api_scheme(self) -> str:
        """``https`` when the API is served over TLS, else ``http``."""
        return "http" if self.api_tls_cert_file is None else "https"

    def resolved_token(self) -> tuple[str, str]:
        """(token, where it came from): ``GS_API_TOKEN``, else the token file
        (``api_token_file``, else ``default_token_file()``), read if it exists,
        else generated and written there. Where it came from names no secret.

        Raises:
            OSError: the token file cannot be read or written.
            ValueError: the token file holds a token shorter than 8 characters.
        """
        if self.api_token:
            return self.api_token, "from GS_API_TOKEN"
        path = self.api_token_file or default_token_file()
        if path.exists():
            token = path.read_text().strip()
            if len(token) < 8:
                raise ValueError(f"{path}: the API token must be at least 8 characters")
            return token, f"from file {path}"
        token = secrets.token_urlsafe(16)
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        partial = path.with_name(f".{path.name}.partial")
        fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(token + "\n")
        os.replace(partial, path)
        return token, f"generated, written to {path} (mode 0600)"


def default_token_file() -> Path:
    """``$XDG_STATE_HOME/pi-swarm/api-token``, beside the recordings."""
    return state_dir() / "api-token"

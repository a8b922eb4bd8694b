"""Process settings of the operator UI (``WEB_`` environment variables, or flags).

Read once in ``__main__`` and passed down; tests build them directly. The Zenoh
fields (``WEB_NAMESPACE``, ``WEB_MODE``, ``WEB_CONNECT``, ``WEB_LISTEN``,
``WEB_ZENOH_CONFIG``, ``WEB_MULTICAST_SCOUTING``) come from ``ZenohSettings``.
"""

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol.settings import ZenohSettings


class WebSettings(BaseSettings, ZenohSettings):
    """Where the page is served, which swarm it watches, which API it calls."""

    model_config = SettingsConfigDict(env_prefix="WEB_", extra="ignore")

    host: str = "127.0.0.1"
    """Address the Viser server binds; 0.0.0.0 to serve other machines."""
    port: int = Field(default=8080, ge=0, le=65535)
    """HTTP/WebSocket port of the page."""
    api_url: str = "http://127.0.0.1:8000"
    """Root of the ground station's REST API."""
    api_ca_file: Path | None = None
    """For an ``https`` API: the CA its certificate is checked against
    (``WEB_API_CA_FILE``; a deployment's ``ca.pem``); None: the system's."""
    view_requires_login: bool = False
    """Show the swarm only to browsers whose operator logged in; by default anyone
    who can open the page watches read-only. The UI holds no API token: each
    browser's operator enters theirs."""
    session_ttl_s: float = Field(default=8 * 3600.0, ge=60.0, le=7 * 24 * 3600.0)
    """An operator's login lasts this long, then they log in again
    (``WEB_SESSION_TTL_S``) [s]."""
    nice: int = Field(default=10, ge=0, le=19)
    """How much the UI server lowers its own CPU priority at start (``nice``), so
    that on a host it shares with the ground station the page waits for the
    planner's ticks rather than the other way round; 0 leaves it as started."""
    render_rate_hz: float = Field(default=15.0, gt=0.0, le=60.0)
    """How often the scene and panel are refreshed from the fleet view."""
    vehicle_timeout_s: float = Field(default=10.0, gt=0.0)
    """A vehicle silent for longer is removed from the page."""
    trail_length: int = Field(default=50, ge=2, le=10_000)
    """Points per trail."""
    trail_period_s: float = Field(default=0.2, ge=0.0)
    """Seconds between trail points."""

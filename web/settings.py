"""Process settings of the operator UI (``WEB_`` environment variables, or flags).

Read once in ``__main__`` and passed down; tests build them directly.
"""

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol import DEFAULT_NAMESPACE
from groundstation.protocol.transport import ZenohEndpoints


class WebSettings(BaseSettings):
    """Where the page is served, which swarm it watches, which API it calls."""

    model_config = SettingsConfigDict(env_prefix="WEB_", extra="ignore")

    host: str = "127.0.0.1"
    """Address the Viser server binds; 0.0.0.0 to serve other machines."""
    port: int = Field(default=8080, ge=0, le=65535)
    """HTTP/WebSocket port of the page."""
    api_url: str = "http://127.0.0.1:8000"
    """Root of the ground station's REST API."""
    api_token: str | None = None
    """Bearer token for the API's mutating endpoints."""
    namespace: str = DEFAULT_NAMESPACE
    """Swarm namespace: keys live under ``{namespace}/v1``."""
    mode: Literal["peer", "client"] = "peer"
    """Zenoh session mode."""
    connect: list[str] = Field(default_factory=list)
    """Zenoh locators to connect to, e.g. ``tcp/127.0.0.1:7447``."""
    listen: list[str] = Field(default_factory=list)
    """Zenoh locators to listen on (peer mode)."""
    zenoh_config: Path | None = None
    """A JSON5 Zenoh config file, loaded before the fields above are applied."""
    render_rate_hz: float = Field(default=15.0, gt=0.0, le=60.0)
    """How often the scene and panel are refreshed from the fleet view."""
    vehicle_timeout_s: float = Field(default=10.0, gt=0.0)
    """A vehicle silent for longer is removed from the page."""
    trail_length: int = Field(default=50, ge=2, le=10_000)
    """Points per trail."""
    trail_period_s: float = Field(default=0.2, ge=0.0)
    """Seconds between trail points."""

    def endpoints(self) -> ZenohEndpoints:
        return ZenohEndpoints(
            mode=self.mode,
            connect=tuple(self.connect),
            listen=tuple(self.listen),
            config_file=self.zenoh_config,
        )

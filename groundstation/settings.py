"""Process settings of the ground station (environment prefix ``GS_``)."""

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol.keys import Keys
from groundstation.protocol.transport import ZenohEndpoints


class GroundstationSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="GS_", frozen=True)

    namespace: str = "swarm"
    mode: Literal["peer", "client"] = "peer"
    connect: list[str] = Field(default_factory=list)
    listen: list[str] = Field(default_factory=list)
    zenoh_config: Path | None = None
    multicast_scouting: bool = False
    api_host: str = "127.0.0.1"
    api_port: int = Field(default=8000, ge=0, le=65535)
    api_token: str | None = None
    """Bearer token for mutating endpoints; the CLI generates one when unset."""
    rate_hz: float = Field(default=15.0, ge=1.0, le=100.0)
    setpoint_ttl_s: float = Field(default=0.5, gt=0.0, le=10.0)
    planner_mode: Literal["exact", "swarm"] = "exact"
    """``swarm``: per-vehicle weights with a neighbour cut-off, for large M."""
    adaptive_samples: bool = True
    """Cut a replan's N below the configured one when ticks get too slow for the
    rate (groundstation/mission/budget.py); False: always the configured N."""

    @field_validator("namespace")
    @classmethod
    def _valid_namespace(cls, value: str) -> str:
        Keys(value)
        return value

    def endpoints(self) -> ZenohEndpoints:
        return ZenohEndpoints(
            mode=self.mode,
            connect=tuple(self.connect),
            listen=tuple(self.listen),
            config_file=self.zenoh_config,
            multicast_scouting=self.multicast_scouting,
        )

    def keys(self) -> Keys:
        return Keys(self.namespace)

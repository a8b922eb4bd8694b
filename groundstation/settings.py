"""Process settings of the ground station (environment prefix ``GS_``).

The Zenoh fields (``GS_NAMESPACE``, ``GS_MODE``, ``GS_CONNECT``, ``GS_LISTEN``,
``GS_ZENOH_CONFIG``, ``GS_MULTICAST_SCOUTING``) and ``endpoints()``/``keys()``
come from ``ZenohSettings``.
"""

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from groundstation.protocol.settings import ZenohSettings


class GroundstationSettings(BaseSettings, ZenohSettings):
    model_config = SettingsConfigDict(env_prefix="GS_", frozen=True)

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
    recordings_dir: Path | None = None
    """Where every mission's MCAP recording and summary are kept
    (``GS_RECORDINGS_DIR``); None: ``$XDG_STATE_HOME/pi-swarm/missions``."""
    record_missions: bool = True
    """Record every mission to MCAP (``GS_RECORD_MISSIONS=false``: memory only)."""
    planner_seed: int = Field(default=0, ge=0, lt=2**62)
    """Noise seed of the first mission's planner; each next mission takes the next."""

"""Where the ground station keeps its state on the host."""

import os
from pathlib import Path


def state_dir() -> Path:
    """``$XDG_STATE_HOME/pi-swarm``, or ``~/.local/state/pi-swarm`` when the
    variable is unset or not an absolute path (XDG base directory spec)."""
    state_home = os.environ.get("XDG_STATE_HOME", "")
    base = (
        Path(state_home)
        if state_home and Path(state_home).is_absolute()
        else Path.home() / ".local" / "state"
    )
    return base / "pi-swarm"

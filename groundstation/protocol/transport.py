"""How a process joins the Zenoh network: mode, endpoints and scouting.

Pure data and JSON5 strings: this module does not import zenoh, so it stays in the
leaf protocol package. Each ``bus.py`` (ground station, agent, UI) turns an
``ZenohEndpoints`` into a ``zenoh.Config`` with ``Config.from_file`` (when a file
is given) followed by ``insert_json5`` of every pair in ``overrides()``.
"""

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

ZenohMode = Literal["peer", "client", "router"]


@dataclass(frozen=True)
class ZenohEndpoints:
    """Where a process listens and what it connects to."""

    mode: ZenohMode = "peer"
    connect: tuple[str, ...] = ()
    """Locators to connect to, e.g. ``("tcp/127.0.0.1:7447",)``."""
    listen: tuple[str, ...] = ()
    """Locators to listen on; empty keeps Zenoh's default for the mode."""
    config_file: Path | None = None
    """A JSON5 Zenoh config loaded first; the fields above override it."""
    multicast_scouting: bool = False
    """Off by default so that tests and co-located swarms never hear each other."""

    def __post_init__(self) -> None:
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"unknown zenoh mode {self.mode!r}")
        for locator in (*self.connect, *self.listen):
            if "/" not in locator:
                raise ValueError(
                    f"invalid locator {locator!r}: expected e.g. tcp/127.0.0.1:7447"
                )

    def overrides(self) -> list[tuple[str, str]]:
        """(config path, JSON5 value) pairs to insert into a Zenoh config."""
        pairs = [
            ("mode", json.dumps(self.mode)),
            ("scouting/multicast/enabled", json.dumps(self.multicast_scouting)),
        ]
        if self.connect:
            pairs.append(("connect/endpoints", json.dumps(list(self.connect))))
        if self.listen:
            pairs.append(("listen/endpoints", json.dumps(list(self.listen))))
        return pairs

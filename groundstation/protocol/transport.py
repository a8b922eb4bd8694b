"""How a process joins the Zenoh network: mode, endpoints and scouting.

Pure data and JSON5 strings: this module does not import zenoh, so it stays in the
leaf protocol package. ``groundstation.protocol.zenoh_config.zenoh_config`` turns a
``ZenohEndpoints`` into a ``zenoh.Config``: ``Config.from_file`` (when a file is
given), then ``insert_json5`` of every pair in ``overrides()``.
"""

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

ZenohMode = Literal["peer", "client", "router"]

DEFAULT_MODE: ZenohMode = "peer"
"""The mode of a process given neither a mode nor a config file."""


@dataclass(frozen=True)
class ZenohEndpoints:
    """Where a process listens and what it connects to.

    A field left unset (None, or an empty tuple) keeps the config file's value;
    without a file, an unset mode is ``peer`` and multicast scouting is off.
    """

    mode: ZenohMode | None = None
    """None: the config file's mode, or ``peer`` without a file."""
    connect: tuple[str, ...] = ()
    """Locators to connect to, e.g. ``("tcp/127.0.0.1:7447",)``."""
    listen: tuple[str, ...] = ()
    """Locators to listen on; empty keeps the file's, else Zenoh's default."""
    config_file: Path | None = None
    """A JSON5 Zenoh config loaded first; the fields above that are set override it."""
    multicast_scouting: bool | None = None
    """None: the file's setting, or off without a file, so that tests and
    co-located swarms never hear each other."""

    def __post_init__(self) -> None:
        if self.mode is not None and self.mode not in ("peer", "client", "router"):
            raise ValueError(f"unknown zenoh mode {self.mode!r}")
        for locator in (*self.connect, *self.listen):
            if "/" not in locator:
                raise ValueError(
                    f"invalid locator {locator!r}: expected e.g. tcp/127.0.0.1:7447"
                )

    def overrides(self) -> list[tuple[str, str]]:
        """(config path, JSON5 value) pairs to insert into a Zenoh config: the
        fields that are set, and without a config file the defaults of the rest."""
        mode = self.mode
        scouting = self.multicast_scouting
        if self.config_file is None:
            mode = DEFAULT_MODE if mode is None else mode
            scouting = False if scouting is None else scouting
        pairs: list[tuple[str, str]] = []
        if mode is not None:
            pairs.append(("mode", json.dumps(mode)))
        if scouting is not None:
            pairs.append(("scouting/multicast/enabled", json.dumps(scouting)))
        if self.connect:
            pairs.append(("connect/endpoints", json.dumps(list(self.connect))))
        if self.listen:
            pairs.append(("listen/endpoints", json.dumps(list(self.listen))))
        return pairs

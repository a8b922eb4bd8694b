"""``ZenohSettings``: the Zenoh part of every program's process settings, and the
command-line flags that set it.

``GroundstationSettings`` (``GS_``), ``WebSettings`` (``WEB_``) and
``AgentSettings`` (``AGENT_``) derive from ``ZenohSettings`` together with
``pydantic_settings.BaseSettings``, so its fields are theirs and read the
program's environment variables (``GS_NAMESPACE``, ``WEB_MODE``,
``AGENT_CONNECT='["tcp/10.0.0.1:7447"]'``, ``GS_ZENOH_CONFIG``, ...).

Flags override the environment only when given: every parser's defaults are
``argparse.SUPPRESS``, and ``Settings(**given_flags(args, Settings))`` leaves the
fields of the flags not given to the environment and the defaults.

Not imported by the package's ``__init__``: it loads pydantic.
"""

import argparse
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from groundstation.protocol.keys import DEFAULT_NAMESPACE, Keys
from groundstation.protocol.transport import ZenohEndpoints

ZENOH_FLAGS = ("namespace", "mode", "connect", "listen", "zenoh_config")
"""The fields ``add_zenoh_arguments`` adds a flag for, by default all."""


class ZenohSettings(BaseModel):
    """Which swarm a process joins and how it reaches it.

    Unset fields (None, empty lists) keep the config file's values; without a file
    the mode is ``peer`` and multicast scouting is off (``ZenohEndpoints``).
    """

    namespace: str = DEFAULT_NAMESPACE
    """Swarm namespace: keys live under ``{namespace}/v1``."""
    mode: Literal["peer", "client"] | None = None
    """Zenoh session mode; None: the config file's, else ``peer``."""
    connect: list[str] = Field(default_factory=list)
    """Locators to connect to, e.g. ``tcp/127.0.0.1:7447``; empty: the file's."""
    listen: list[str] = Field(default_factory=list)
    """Locators to listen on; empty: the file's, else Zenoh's default."""
    zenoh_config: Path | None = None
    """A JSON5 Zenoh config file, loaded before the fields above are applied."""
    multicast_scouting: bool | None = None
    """None: the file's setting, else off (co-located swarms never meet)."""

    @field_validator("namespace")
    @classmethod
    def _valid_namespace(cls, value: str) -> str:
        Keys(value)
        return value

    @model_validator(mode="after")
    def _valid_locators(self) -> "ZenohSettings":
        self.endpoints()
        return self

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


def add_zenoh_arguments(
    parser: argparse.ArgumentParser, fields: tuple[str, ...] = ZENOH_FLAGS
) -> None:
    """``--namespace --mode --connect --listen --zenoh-config`` (those of
    ``fields``), each absent from the parsed namespace unless given."""
    specs: dict[str, tuple[str, dict[str, Any]]] = {
        "namespace": (
            "--namespace",
            {"help": f"swarm namespace (default {DEFAULT_NAMESPACE})"},
        ),
        "mode": (
            "--mode",
            {
                "choices": ["peer", "client"],
                "help": "Zenoh mode (default: the config file's, else peer)",
            },
        ),
        "connect": (
            "--connect",
            {
                "action": "append",
                "metavar": "LOCATOR",
                "help": "Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 "
                "(repeatable)",
            },
        ),
        "listen": (
            "--listen",
            {
                "action": "append",
                "metavar": "LOCATOR",
                "help": "Zenoh endpoint to listen on (repeatable)",
            },
        ),
        "zenoh_config": (
            "--zenoh-config",
            {
                "type": Path,
                "metavar": "FILE",
                "help": "a Zenoh JSON5 config file, loaded first; the Zenoh flags "
                "and variables that are set override it",
            },
        ),
    }
    for field in fields:
        flag, options = specs[field]
        parser.add_argument(flag, dest=field, default=argparse.SUPPRESS, **options)


def given_flags(args: argparse.Namespace, settings: type[BaseModel]) -> dict[str, Any]:
    """The parsed flags that name a field of ``settings``: with ``argparse.SUPPRESS``
    defaults, only those given on the command line."""
    return {
        name: value
        for name, value in vars(args).items()
        if name in settings.model_fields
    }

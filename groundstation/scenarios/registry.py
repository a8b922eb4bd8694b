"""The scenarios mission control can fly: one line per scenario module."""

from __future__ import annotations

from typing import Any

from groundstation.scenarios.base import Scenario
from groundstation.scenarios.cat_mouse import CatAndMouse
from groundstation.scenarios.drunken import DrunkenQuadrotor
from groundstation.scenarios.formation import FormationTransit
from groundstation.scenarios.holding import HoldingPattern

_REGISTRY: dict[str, Scenario[Any]] = {
    s.name: s
    for s in (
        HoldingPattern(),
        CatAndMouse(),
        DrunkenQuadrotor(),
        FormationTransit(),
    )
}


def get_scenario(name: str) -> Scenario[Any]:
    """The scenario registered as ``name``.

    Raises:
        KeyError: no such scenario (the message lists the known ones).
    """
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"unknown scenario {name!r}; known: {scenario_names()}"
        ) from None


def scenario_names() -> list[str]:
    """Registered scenario names, sorted."""
    return sorted(_REGISTRY)

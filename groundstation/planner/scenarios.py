"""Scenarios as plug-ins: a registry of cost parameters, worlds and tuned settings.

``holding_pattern_config()`` and ``takeoff_layout_m()`` are the values chosen by the
closed-loop sweep of ``groundstation.planner.tuning`` (see docs/planner-tuning.md):
the ground station uses them so that ten real simulated quadrotors form the ring.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from groundstation.planner.costs import (
    Box,
    CatMouseParams,
    CostParams,
    DrunkenQuadrotorParams,
    HoldingPatternParams,
)
from groundstation.planner.mppi import PlannerConfig

TAKEOFF_SPACING_M = 3.0
"""Neighbour spacing of the grid and cat-and-mouse layouts [m] (at least 2.5 m)."""

RING_EXP_UP_TO_M = 3.0
"""Beyond ten vehicles, the ring term grows linearly beyond this distance off the
ring (HoldingPatternParams.ring_exp_up_to_m) [m]."""

RING_TAKEOFF_SPACING_M = 4.5
"""Neighbour spacing of the holding pattern's take-off circle [m]: for ten vehicles
a circle of 7.3 m, the radius the ring settles at, so that no vehicle has to move
outwards past its neighbours while the ring forms (docs/planner-tuning.md, "On the
simulated quadrotors in wind"; the point-mass sweep used 3 m)."""


def holding_pattern_config(seed: int = 0, num_samples: int = 10_000) -> PlannerConfig:
    """The tuned planner configuration of the holding pattern (paper N, sigma^2, H).

    Args:
        seed: noise seed.
        num_samples: N (paper: 10^4).
    """
    # lambda = 0.2 rather than PlannerConfig's 0.1: on the simulated quadrotors in
    # wind, 0.1 left one vehicle circling inside the ring on one seed in seven;
    # 0.2 formed the ring on all seven (docs/planner-tuning.md, "in wind").
    return PlannerConfig(num_samples=num_samples, seed=seed, temperature=0.2)


def holding_pattern_params(num_vehicles: int) -> HoldingPatternParams:
    """Paper parameters; beyond ten vehicles d = M metres (the paper's scaling run),
    the ring term two-sided (HoldingPatternParams.two_sided) and a stronger pair
    term, c_hit = 20 (M / 10)^0.6: with the paper's 20 the vehicles of a d = M ring
    fly in bunches (docs/planner-tuning.md, "Large swarms")."""
    if num_vehicles <= 10:
        return HoldingPatternParams(radius_m=7.0)
    return HoldingPatternParams(
        radius_m=float(num_vehicles),
        c_hit=20.0 * (num_vehicles / 10.0) ** 0.6,
        two_sided=True,
        ring_exp_up_to_m=RING_EXP_UP_TO_M,
    )


def takeoff_layout_m(
    num_vehicles: int, spacing_m: float | None = None
) -> npt.NDArray[np.float64]:
    """Recommended start positions: a circle around the origin, spacing_m apart.

    The sweep (docs/planner-tuning.md) found that a vehicle starting near the origin
    is often trapped inside the forming ring (the pairwise repulsion of the others
    holds it there), so the start layout keeps the centre clear: M vehicles on a
    circle of radius spacing / (2 sin(pi / M)), the first on the east axis,
    counter-clockwise. One vehicle starts at the origin. The default spacing puts
    ten vehicles on the circle the ring settles at (7.3 m): in wind, a start at
    4.9 m (3 m spacing) left a vehicle trapped inside the ring on some seeds.

    Beyond ten vehicles, where the ring's radius is d = M metres
    (holding_pattern_params), the default puts them on the ring itself, 2 d sin(pi /
    M) apart (6.3 m at M = 100). From a smaller circle the expansion to the ring
    bunched them. On point masses at M = 100, N = 3000, seed 1, the angular gap CV
    was 0.98 after 120 s from the 4.5 m circle (radius 71.6 m) and 0.033 from the
    ring (docs/planner-tuning.md, "Large swarms").

    Args:
        num_vehicles: M >= 1.
        spacing_m: distance between neighbours on the circle [m]; None: the
            default above (RING_TAKEOFF_SPACING_M up to ten vehicles, the ring
            beyond).

    Returns:
        (M, 2) east, north positions [m].
    """
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    if num_vehicles == 1:
        return np.zeros((1, 2))
    chord = 2.0 * math.sin(math.pi / num_vehicles)
    if spacing_m is None and num_vehicles > 10:
        radius = holding_pattern_params(num_vehicles).radius_m
    else:
        radius = (RING_TAKEOFF_SPACING_M if spacing_m is None else spacing_m) / chord
    ang = 2.0 * np.pi * np.arange(num_vehicles) / num_vehicles
    return radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def grid_layout_m(
    num_vehicles: int, spacing_m: float = TAKEOFF_SPACING_M
) -> npt.NDArray[np.float64]:
    """A centred grid, ceil(sqrt(M)) columns, row by row from the south-west [m]."""
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    cols = math.ceil(math.sqrt(num_vehicles))
    rows = math.ceil(num_vehicles / cols)
    idx = np.arange(num_vehicles)
    east = (idx % cols - (cols - 1) / 2.0) * spacing_m
    north = (idx // cols - (rows - 1) / 2.0) * spacing_m
    return np.stack([east, north], axis=1).astype(np.float64)


@dataclass(frozen=True)
class Scenario:
    """A scenario: its state cost's parameters, world and the settings tuned for it.

    Scenarios are data: the kernels dispatch on the packed cost, so registering one
    compiles nothing, and switching a running planner to another (``set_cost``, and
    ``PathIntegralPlanner(config, ...)`` for a different N or H) pays no compile pause
    once ``warm_up`` has run.
    """

    name: str
    """Registry key, as in ``groundstation demo --scenario NAME``."""
    description: str
    params: Callable[[int], CostParams]
    """Cost parameters for M vehicles (paper defaults)."""
    config: Callable[[int], PlannerConfig]
    """Planner configuration tuned for this scenario, given a seed."""
    layout: Callable[[int], npt.NDArray[np.float64]]
    """Start positions (M, 2) [m] for M vehicles."""
    obstacles: tuple[Box, ...] = ()
    """Boxes (x_min, x_max, y_min, y_max) [m] that kill a sample (for the UI too)."""
    target_m: tuple[float, float] | None = None
    """Goal position [m], if the scenario has one."""
    has_mouse: bool = False
    """True if the planner needs ``set_world_state(mouse_position)`` every tick."""


_REGISTRY: dict[str, Scenario] = {}


def register_scenario(scenario: Scenario) -> None:
    """Add (or replace) a scenario under its name."""
    _REGISTRY[scenario.name] = scenario


def get_scenario(name: str) -> Scenario:
    """The scenario registered as name; KeyError lists the known names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"unknown scenario {name!r}; known: {scenario_names()}"
        ) from None


def scenario_names() -> list[str]:
    """Registered scenario names, sorted."""
    return sorted(_REGISTRY)


def mouse_flee_velocity_mps(
    cats_m: npt.ArrayLike, mouse_m: npt.ArrayLike, vmax_mouse_mps: float
) -> npt.NDArray[np.float64]:
    """The mouse's velocity command from live cat positions (the paper's flee law).

    ``vmax f / |f|`` with ``f = sum_i (p_mouse - p_i) / |p_mouse - p_i|^2``, the same
    law the planner predicts inside its rollouts (kernels.advance_mouse).

    Args:
        cats_m: (M, 2) cat positions [m]; mouse_m: (2,) mouse position [m].
        vmax_mouse_mps: mouse speed [m/s].

    Returns:
        (2,) velocity (east, north) [m/s]; zero if the cats pull equally every way.
    """
    cats = np.asarray(cats_m, dtype=np.float64).reshape(-1, 2)
    mouse = np.asarray(mouse_m, dtype=np.float64).reshape(2)
    d = mouse[None, :] - cats
    f = np.sum(d / np.maximum(np.sum(d * d, axis=1), 1e-30)[:, None], axis=0)
    norm = float(np.hypot(f[0], f[1]))
    if norm < 1e-12:
        return np.zeros(2)
    return np.asarray(vmax_mouse_mps * f / norm, dtype=np.float64)


def cat_mouse_config(seed: int = 0, horizon_s: float = 2.0) -> PlannerConfig:
    """Cat and mouse: N = 10^4, sigma^2 = 0.5, H = 2 s (1 s: the mouse escapes)."""
    base = holding_pattern_config(seed)
    return dataclasses.replace(
        base,
        noise_variance=0.5,
        temperature=0.1,
        horizon_steps=round(horizon_s / base.dt_s),
        initial_swirl_mps2=0.0,
    )


DRUNKEN_CONTROL_COST = 50.0
"""R of the drunken quadrotor: lambda = R sigma_u^2 (Sigma_u = lambda R^-1 with R
fixed, so that the noise level alone changes the problem, as in the paper, which
"set R quite high"). Measured on the point masses, 20 seeds each: R = 50 took the
gap 20/20 at sigma^2 = 1e-3 and went around 20/20 at sigma^2 = 1; R = 30: 19/20
(one crash) and 16/20 (four stalled); a fixed lambda = 0.1: 4/4 gap at 1e-3 but
4/4 crashes at 1 (docs/planner-tuning.md, "Scenario checks")."""


def drunken_config(
    seed: int = 0,
    noise_variance: float = 0.5,
    control_cost: float = DRUNKEN_CONTROL_COST,
) -> PlannerConfig:
    """Drunken quadrotor: N = 2000, H = 3 s, 15 Hz, u = 0 at start (paper).

    Args:
        seed: noise seed.
        noise_variance: sigma_u^2 [m^2/s^3]; 1e-3 takes the gap, 1 goes around.
        control_cost: R; the temperature is R sigma_u^2.
    """
    base = holding_pattern_config(seed, num_samples=2000)
    return dataclasses.replace(
        base,
        noise_variance=noise_variance,
        temperature=control_cost * noise_variance,
        horizon_steps=round(3.0 / base.dt_s),
        initial_swirl_mps2=0.0,
    )


CAT_START_RADIUS_M = 6.0
"""The cats start on a circle of this radius around the mouse [m]."""


def cat_mouse_layout_m(num_vehicles: int) -> npt.NDArray[np.float64]:
    """Cats evenly on a circle of CAT_START_RADIUS_M around the mouse (at 0).

    The first at 45 degrees, counter-clockwise. The paper's two dynamical states
    then emerge from one start: the cats keep the mouse surrounded (H = 2 s) or
    lose it (H = 1 s). From the earlier layout, a row 15 m south, the mouse (3 m/s,
    bounded by nothing) ran out of the cats' 30 m arena before they could get
    round it: never caught (inside fraction 0, mean distance 42 m in a 40 s demo).
    6 m is near the distance the cats hold (about 7.7 m): from 4.5 m the point
    masses lost the mouse on 4 of 6 seeds while the cats spread out
    (docs/planner-tuning.md, "Scenario checks").
    """
    if num_vehicles < 1:
        raise ValueError("num_vehicles must be >= 1")
    angles = np.pi / 4.0 + 2.0 * np.pi * np.arange(num_vehicles) / num_vehicles
    return CAT_START_RADIUS_M * np.stack([np.cos(angles), np.sin(angles)], axis=1)


register_scenario(
    Scenario(
        name="holding",
        description="Holding pattern: a circular formation around the origin.",
        params=holding_pattern_params,
        config=holding_pattern_config,
        layout=takeoff_layout_m,
    )
)
register_scenario(
    Scenario(
        name="cat_mouse",
        description="Cat and mouse: the cats surround a fleeing mouse (H = 2 s).",
        params=lambda m: CatMouseParams(),
        config=cat_mouse_config,
        layout=cat_mouse_layout_m,
        has_mouse=True,
    )
)
_DQ = DrunkenQuadrotorParams()
register_scenario(
    Scenario(
        name="drunken",
        description="Drunken quadrotor: the gap at low noise, around at high noise.",
        params=lambda m: DrunkenQuadrotorParams(),
        config=drunken_config,
        layout=lambda m: np.zeros((m, 2)),
        obstacles=_DQ.obstacles,
        target_m=_DQ.target_m,
    )
)

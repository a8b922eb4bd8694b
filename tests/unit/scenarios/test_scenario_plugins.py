"""Every registered scenario: schema, parameter checks, roles, counts, costs."""

import math

import numpy as np
import pytest

from groundstation.planner.costs import (
    COST_CAT_MOUSE,
    COST_DRUNKEN,
    COST_FORMATION,
    COST_HOLDING,
)
from groundstation.scenarios import Scenario, get_scenario, scenario_names
from groundstation.scenarios.cat_mouse import mouse_flee_velocity_mps
from groundstation.scenarios.holding import takeoff_layout_m

COUNTS = {"holding": 3, "cat_mouse": 4, "drunken": 1, "formation": 6}


def every() -> list[Scenario]:
    return [get_scenario(name) for name in scenario_names()]


def test_the_registry_lists_four_scenarios_and_names_the_known_ones() -> None:
    assert scenario_names() == ["cat_mouse", "drunken", "formation", "holding"]
    with pytest.raises(KeyError, match=r"known.*holding"):
        get_scenario("tag")


@pytest.mark.parametrize("sc", every(), ids=scenario_names())
def test_the_schema_bounds_every_number(sc: Scenario) -> None:
    schema = sc.parameters_schema()
    assert schema["type"] == "object"
    assert schema["additionalProperties"] is False
    assert schema["properties"]
    for name, prop in schema["properties"].items():
        assert prop.get("description"), name
        if prop.get("type") in ("number", "integer"):
            assert "minimum" in prop or "exclusiveMinimum" in prop, name
            assert "maximum" in prop or "exclusiveMaximum" in prop, name
            assert "default" in prop, name


@pytest.mark.parametrize("sc", every(), ids=scenario_names())
def test_parse_refuses_unknown_nan_and_out_of_range(sc: Scenario) -> None:
    m = COUNTS[sc.name]
    with pytest.raises(ValueError, match="unknown parameter 'warp_factor'"):
        sc.parse_parameters({"warp_factor": 9.0}, m)
    props = sc.parameters_schema()["properties"]
    number = next(k for k, p in props.items() if p.get("type") == "number")
    with pytest.raises(ValueError, match=number):
        sc.parse_parameters({number: math.nan}, m)
    top = props[number].get("maximum", props[number].get("exclusiveMaximum"))
    with pytest.raises(ValueError, match=number):
        sc.parse_parameters({number: top + 1.0}, m)
    with pytest.raises(ValueError, match=number):
        sc.parse_parameters({number: "fast"}, m)


@pytest.mark.parametrize("sc", every(), ids=scenario_names())
def test_defaults_round_trip(sc: Scenario) -> None:
    m = COUNTS[sc.name]
    defaults = sc.default_params(m)
    values = sc.parameter_values(defaults)
    assert sc.parse_parameters(values, m) == defaults
    assert sc.parse_parameters({}, m) == defaults
    first = next(iter(values))
    changed = sc.parse_parameters({}, m, base=defaults)
    assert sc.parameter_values(changed)[first] == values[first]


def test_holding_defaults_scale_beyond_ten_vehicles() -> None:
    sc = get_scenario("holding")
    ten, hundred = sc.default_params(10), sc.default_params(100)
    assert (ten.radius_m, ten.c_hit, ten.two_sided) == (7.0, 20.0, False)
    assert hundred.radius_m == 100.0
    assert hundred.two_sided
    assert hundred.c_hit == pytest.approx(20.0 * 10.0**0.6)
    with pytest.raises(ValueError, match="vmin_mps must be below vmax_mps"):
        sc.parse_parameters({"vmin_mps": 5.0}, 3)


def test_roles_script_only_the_mouse() -> None:
    ids = ["a", "b", "c", "d"]
    for sc in every():
        roles = sc.roles(ids)
        if sc.name == "cat_mouse":
            assert roles.planned == ("a", "b", "c")
            assert roles.scripted == ("d",)
            assert sc.planned_count(4) == 3
        else:
            assert roles.planned == tuple(ids)
            assert roles.scripted == ()


def test_check_vehicle_count() -> None:
    get_scenario("drunken").check_vehicle_count(1)
    with pytest.raises(ValueError, match="exactly 1"):
        get_scenario("drunken").check_vehicle_count(2)
    with pytest.raises(ValueError, match="at least 2"):
        get_scenario("cat_mouse").check_vehicle_count(1)
    with pytest.raises(ValueError, match="at least 2"):
        get_scenario("formation").check_vehicle_count(1)
    get_scenario("holding").check_vehicle_count(100)


@pytest.mark.parametrize(
    ("name", "kind"),
    [
        ("holding", COST_HOLDING),
        ("cat_mouse", COST_CAT_MOUSE),
        ("drunken", COST_DRUNKEN),
        ("formation", COST_FORMATION),
    ],
)
def test_cost_packs(name: str, kind: int) -> None:
    sc = get_scenario(name)
    m = COUNTS[name]
    planned = sc.planned_count(m)
    packed_kind, packed = sc.cost(sc.default_params(m), planned).pack()
    assert packed_kind == kind
    assert packed.dtype == np.float64
    assert np.isfinite(packed).all()


def test_layouts_world_and_heights() -> None:
    cat = get_scenario("cat_mouse")
    layout = cat.layout_m(4)
    assert layout.shape == (4, 2)
    np.testing.assert_allclose(layout[-1], 0.0)  # the mouse, last, at the origin
    np.testing.assert_allclose(np.hypot(*layout[:-1].T), 6.0)
    drunken = get_scenario("drunken")
    world = drunken.world(drunken.default_params(1), 1)
    assert world.target_m == (20.0, 0.0)
    assert len(world.obstacles) == 2
    assert world.extent_m == pytest.approx(20.0)
    holding = get_scenario("holding")
    assert holding.world(holding.default_params(3), 3).extent_m == 7.0
    assert holding.heights_m(3) == [5.0, 5.5, 6.0]
    np.testing.assert_allclose(holding.layout_m(5), takeoff_layout_m(5))


def test_the_mouse_flees_by_the_scenario_law() -> None:
    sc = get_scenario("cat_mouse")
    params = sc.default_params(3)
    cats = np.array([[-1.0, 0.0], [0.0, -1.0]])
    mouse = np.zeros((1, 2))
    v = sc.scripted_velocities_mps(params, cats, mouse)
    assert v.shape == (1, 2)
    np.testing.assert_allclose(v[0], mouse_flee_velocity_mps(cats, mouse[0], 3.0))
    np.testing.assert_allclose(v[0] / 3.0, [np.sqrt(0.5), np.sqrt(0.5)])
    world = sc.world_state(params, np.array([[1.0, 2.0]]))
    assert world is not None
    np.testing.assert_allclose(world, [1.0, 2.0])
    assert get_scenario("holding").world_state(params, mouse) is None


def test_metrics_of_each_scenario() -> None:
    ids = ["a", "b", "c", "d"]
    cat = get_scenario("cat_mouse")
    ring = 5.0 * np.array([[1.0, 0.0], [-0.5, 0.87], [-0.5, -0.87]])
    cats_and_mouse = np.vstack([ring, [[0.0, 0.0]]])[None].repeat(3, axis=0)
    got = cat.metrics(cat.default_params(4), ids, cats_and_mouse)
    assert got["mouse_inside_fraction"] == 1.0
    assert got["mean_cat_mouse_distance_m"] == pytest.approx(5.0, rel=1e-2)
    drunken = get_scenario("drunken")
    gap = np.array([[0.0, -4.7], [9.0, -4.7], [11.0, -4.7], [20.0, 0.0]])[:, None]
    assert drunken.metrics(drunken.default_params(1), ["a"], gap) == {
        "route": "gap",
        "final_distance_to_target_m": 0.0,
    }
    around = gap.copy()
    around[1:3, 0, 1] = 8.0
    route = drunken.metrics(drunken.default_params(1), ["a"], around)["route"]
    assert route == "around"
    holding = get_scenario("holding")
    circle = 7.0 * np.stack([np.cos([0, 2.1, 4.2]), np.sin([0, 2.1, 4.2])], axis=1)
    got = holding.metrics(holding.default_params(3), ids[:3], circle[None])
    assert got["radius_mean_m"] == pytest.approx(7.0)
    assert got["radius_std_m"] == pytest.approx(0.0, abs=1e-12)
    assert got["angular_gap_cv"] < 0.01

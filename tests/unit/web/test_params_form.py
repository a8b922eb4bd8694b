"""Parameter controls from the API's JSON schemas: kinds, bounds, refusals."""

import math

import pytest

from groundstation.scenarios import get_scenario, scenario_names
from web.params_form import FieldSpec, field_label, field_specs, nice_step


def schema(name: str) -> dict:
    return get_scenario(name).parameters_schema()


def test_every_scenario_gets_a_control_per_parameter() -> None:
    for name in scenario_names():
        specs = field_specs(schema(name))
        properties = schema(name)["properties"]
        assert [s.name for s in specs] == list(properties), name


def test_kinds_follow_the_schema() -> None:
    specs = {s.name: s for s in field_specs(schema("holding"))}
    assert specs["vmax_mps"].kind == "slider"
    assert specs["vmax_mps"].exclusive_minimum
    assert specs["radius_m"].kind == "number"  # 1 to 2000 m: too wide to slide
    assert specs["two_sided"].kind == "checkbox"
    drunken = {s.name: s for s in field_specs(schema("drunken"))}
    assert drunken["target_distance"].kind == "dropdown"
    assert drunken["target_distance"].options == ("geodesic", "euclidean")
    assert drunken["target_distance"].default == "geodesic"


def test_labels_carry_the_unit_of_the_name() -> None:
    assert field_label("vmax_mps") == "vmax (m/s)"
    assert field_label("radius_m") == "radius (m)"
    assert field_label("heading_deg") == "heading (°)"
    assert field_label("c_hit") == "c hit"


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        (math.nan, "finite"),
        (math.inf, "finite"),
        ("fast", "number"),
        (True, "number"),
        (0.0, "above 0"),
        (15.5, "at most 15"),
    ],
)
def test_check_refuses_what_the_api_would(value: object, reason: str) -> None:
    vmax = next(s for s in field_specs(schema("holding")) if s.name == "vmax_mps")
    with pytest.raises(ValueError, match=reason):
        vmax.check(value)
    assert vmax.check(4) == 4.0


def test_choices_and_switches_are_checked_too() -> None:
    choice = FieldSpec("f", "f", "dropdown", "a", options=("a", "b"))
    with pytest.raises(ValueError, match="one of a, b"):
        choice.check("c")
    switch = FieldSpec("s", "s", "checkbox", False)
    with pytest.raises(ValueError, match="on or off"):
        switch.check(1)
    assert switch.check(True) is True


def test_nice_steps() -> None:
    assert nice_step(14.8) == pytest.approx(0.2)
    assert nice_step(1000.0) == pytest.approx(10.0)
    assert nice_step(0.74) == pytest.approx(0.01)
    assert nice_step(0.0) == 1.0


def test_a_schema_of_another_shape_gives_no_controls_not_an_error() -> None:
    assert field_specs({}) == []
    assert field_specs({"properties": "nope"}) == []
    assert field_specs({"properties": {"x": {"type": "array"}, "y": 3}}) == []

"""Key builders (docs/architecture.md, "Wire protocol"): root, namespaces, ids."""

import pytest

from groundstation.protocol import DEFAULT_NAMESPACE, Keys, validate_vehicle_id

DEFAULT = Keys()


def test_default_root_is_swarm_v1() -> None:
    assert DEFAULT_NAMESPACE == "swarm"
    assert DEFAULT.root == "swarm/v1"


def test_vehicle_keys_match_the_design_table() -> None:
    assert DEFAULT.state("uav-01") == "swarm/v1/vehicle/uav-01/state"
    assert DEFAULT.setpoint("uav-01") == "swarm/v1/vehicle/uav-01/setpoint"
    assert DEFAULT.cmd("uav-01") == "swarm/v1/vehicle/uav-01/cmd"
    assert DEFAULT.event("uav-01") == "swarm/v1/vehicle/uav-01/event"
    assert DEFAULT.alive("uav-01") == "swarm/v1/vehicle/uav-01/alive"


def test_fleet_wide_keys_match_the_design_table() -> None:
    assert DEFAULT.all_states == "swarm/v1/vehicle/*/state"
    assert DEFAULT.all_setpoints == "swarm/v1/vehicle/*/setpoint"
    assert DEFAULT.all_events == "swarm/v1/vehicle/*/event"
    assert DEFAULT.all_alive == "swarm/v1/vehicle/*/alive"
    assert DEFAULT.planner_alive == "swarm/v1/planner/alive"
    assert DEFAULT.planner_stats == "swarm/v1/planner/stats"
    assert DEFAULT.planner_plan == "swarm/v1/planner/plan"
    assert DEFAULT.mission == "swarm/v1/mission"
    assert DEFAULT.world == "swarm/v1/world"


@pytest.mark.parametrize("namespace", ["lab", "site-a/swarm", "a/b/c/d", "x_1"])
def test_custom_namespace_prefixes_every_key(namespace: str) -> None:
    keys = Keys(namespace)
    root = f"{namespace}/v1"
    assert keys.root == root
    built = [
        keys.state("u1"),
        keys.setpoint("u1"),
        keys.cmd("u1"),
        keys.event("u1"),
        keys.alive("u1"),
        keys.all_states,
        keys.all_setpoints,
        keys.all_events,
        keys.all_alive,
        keys.planner_alive,
        keys.planner_stats,
        keys.planner_plan,
        keys.mission,
        keys.world,
    ]
    assert all(key.startswith(root + "/") for key in built)


def test_two_namespaces_never_share_a_key() -> None:
    assert Keys("a").state("u") != Keys("b").state("u")
    assert not Keys("a").all_states.startswith(Keys("b").root)


@pytest.mark.parametrize(
    "namespace",
    [
        "",
        "/",
        "a/",
        "/a",
        "a//b",
        "a/*",
        "a/**",
        "a b",
        "a$b",
        "a?",
        "a/b/c/d/e",
        "x" * 65,
        "ü",
    ],
)
def test_invalid_namespaces_are_rejected(namespace: str) -> None:
    with pytest.raises(ValueError, match="invalid namespace"):
        Keys(namespace)


def test_namespace_with_trailing_newline_is_rejected() -> None:
    with pytest.raises(ValueError, match="invalid namespace"):
        Keys("swarm\n")


@pytest.mark.parametrize("vehicle_id", ["uav-01", "A", "x_9", "0" * 64, "-_-"])
def test_valid_vehicle_ids_are_returned(vehicle_id: str) -> None:
    assert validate_vehicle_id(vehicle_id) == vehicle_id


@pytest.mark.parametrize(
    "vehicle_id",
    ["", "uav/01", "uav*", "**", "uav$", "uav?", "uav 01", "u" * 65, "ü", "a#b"],
)
def test_invalid_vehicle_ids_are_rejected(vehicle_id: str) -> None:
    with pytest.raises(ValueError, match="invalid vehicle id"):
        validate_vehicle_id(vehicle_id)
    with pytest.raises(ValueError, match="invalid vehicle id"):
        DEFAULT.state(vehicle_id)
    with pytest.raises(ValueError, match="invalid vehicle id"):
        DEFAULT.setpoint(vehicle_id)


@pytest.mark.parametrize("vehicle_id", [None, 1, b"uav"])
def test_non_string_vehicle_ids_are_rejected(vehicle_id: object) -> None:
    with pytest.raises(ValueError, match="invalid vehicle id"):
        validate_vehicle_id(vehicle_id)  # type: ignore[arg-type]


def test_vehicle_id_with_trailing_newline_is_rejected() -> None:
    with pytest.raises(ValueError, match="invalid vehicle id"):
        validate_vehicle_id("uav-01\n")


def test_vehicle_id_of_inverts_every_vehicle_key() -> None:
    for build in (DEFAULT.state, DEFAULT.setpoint, DEFAULT.cmd, DEFAULT.event):
        assert DEFAULT.vehicle_id_of(build("uav-07")) == "uav-07"
    assert DEFAULT.vehicle_id_of(DEFAULT.alive("x_1")) == "x_1"
    lab = Keys("lab/site")
    assert lab.vehicle_id_of(lab.state("uav-07")) == "uav-07"


@pytest.mark.parametrize(
    "key",
    [
        "swarm/v1/vehicle/uav-01",  # no leaf
        "swarm/v1/vehicle/",
        "swarm/v1/vehicle",
        "swarm/v1/planner/stats",
        "swarm/v2/vehicle/uav-01/state",  # other protocol version
        "other/v1/vehicle/uav-01/state",  # other namespace
        "swarm/v1/vehicle/*/state",  # a wildcard is not a vehicle
        "swarm/v1/vehicle/**/state",
        "swarm/v1/vehicle//state",
        "xswarm/v1/vehicle/uav-01/state",
        "",
    ],
)
def test_vehicle_id_of_returns_none_for_other_keys(key: str) -> None:
    assert DEFAULT.vehicle_id_of(key) is None


def test_vehicle_id_of_is_namespace_specific() -> None:
    assert Keys("lab").vehicle_id_of(DEFAULT.state("uav-01")) is None


def test_keys_are_immutable_values() -> None:
    with pytest.raises(AttributeError):
        DEFAULT.namespace = "other"  # type: ignore[misc]
    assert Keys() == Keys("swarm")

"""The vehicle registry: duplicate agent instances and last command results."""

import time

import pytest

from groundstation.mission.registry import VehicleRegistry
from groundstation.protocol import CommandKind, CommandReply, FlightMode, VehicleState


def state(instance: str, vehicle_id: str = "uav-01") -> VehicleState:
    return VehicleState(
        seq=1,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        position_m=(0.0, 0.0, 0.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=False,
        mode=FlightMode.LANDED,
        instance_id=instance,
    )


def feed(registry: VehicleRegistry, instances: list[str], t0: float, dt: float):
    t = t0
    for instance in instances:
        registry.observe(state(instance), now_s=t)
        t += dt
    return t


def test_interleaved_instances_are_a_conflict_naming_both_oldest_first() -> None:
    registry = VehicleRegistry(window_s=3.0)
    t = feed(registry, ["a"] * 5, 0.0, 0.02)
    assert registry.conflicts(t) == {}
    t = feed(registry, ["b", "a", "b", "a", "b"], t, 0.02)
    conflict = registry.conflict("uav-01", t)
    assert conflict is not None
    assert conflict.instance_ids == ("a", "b")
    assert conflict.kind == "duplicate_id"
    assert registry.conflict("uav-02", t) is None
    assert set(registry.conflicts(t)) == {"uav-01"}


def test_a_restart_is_not_a_conflict() -> None:
    registry = VehicleRegistry(window_s=3.0)
    t = feed(registry, ["a"] * 50, 0.0, 0.02)
    t = feed(registry, ["b"] * 50, t + 0.5, 0.02)
    assert registry.conflicts(t) == {}
    assert registry.instance("uav-01") == "b"


def test_one_late_state_of_the_old_instance_is_not_a_conflict() -> None:
    registry = VehicleRegistry(window_s=3.0)
    t = feed(registry, ["a"] * 10 + ["b", "a"] + ["b"] * 10, 0.0, 0.02)
    assert registry.conflicts(t) == {}
    t = feed(registry, ["a", "b"], t, 0.02)  # back and forth: a second process
    assert "uav-01" in registry.conflicts(t)


def test_the_conflict_clears_once_one_instance_is_silent_for_the_window() -> None:
    registry = VehicleRegistry(window_s=3.0)
    t = feed(registry, ["a", "b"] * 10, 0.0, 0.02)
    assert "uav-01" in registry.conflicts(t)
    t = feed(registry, ["b"] * 100, t, 0.02)  # 2 s of b only: a seen 2 s ago
    assert "uav-01" in registry.conflicts(t)
    t = feed(registry, ["b"] * 60, t, 0.02)  # a silent for over 3 s
    assert registry.conflicts(t) == {}
    # a's return as a second process would be a new conflict
    t = feed(registry, ["a", "b"] * 3, t, 0.02)
    assert "uav-01" in registry.conflicts(t)


def test_states_without_an_instance_id_are_never_a_conflict() -> None:
    registry = VehicleRegistry()
    feed(registry, ["", "a", "", "a", ""], 0.0, 0.02)
    assert registry.conflicts(0.1) == {}
    assert registry.instance("uav-01") == "a"
    assert registry.instance("uav-09") is None


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="window_s"):
        VehicleRegistry(window_s=0.0)


def test_last_command_keeps_the_refusal_reason() -> None:
    now = [10.0]
    registry = VehicleRegistry(clock=lambda: now[0])
    assert registry.last_command("uav-01") is None
    reply = CommandReply(
        seq=1,
        stamp_s=time.time(),
        vehicle_id="uav-01",
        kind=CommandKind.TAKEOFF,
        accepted=False,
        reason="no position fix",
        mode=FlightMode.LANDED,
    )
    registry.record_reply("uav-01", CommandKind.TAKEOFF, reply)
    result = registry.last_command("uav-01")
    assert result is not None
    assert (result.kind, result.accepted, result.reason, result.mode) == (
        CommandKind.TAKEOFF,
        False,
        "no position fix",
        FlightMode.LANDED,
    )
    assert result.at_s == 10.0
    registry.record_failure("uav-01", CommandKind.LAND, "no reply within 2.0 s")
    result = registry.last_command("uav-01")
    assert result is not None
    assert result.kind == CommandKind.LAND
    assert result.mode is None
    assert "no reply" in result.reason


def test_an_instance_id_churned_on_every_state_is_bounded_and_a_conflict() -> None:
    from groundstation.mission.registry import MAX_INSTANCES

    registry = VehicleRegistry(window_s=3.0)
    t = feed(registry, [f"churn-{i}" for i in range(6000)], 0.0, 0.0005)  # 2 kHz
    identity = registry._identities["uav-01"]
    assert len(identity.last_seen_s) <= MAX_INSTANCES
    assert len(identity.returns_s) <= 4
    assert identity.untracked >= 6000 - 2 * MAX_INSTANCES
    conflict = registry.conflict("uav-01", t)
    assert conflict is not None
    assert 2 <= len(conflict.instance_ids) <= MAX_INSTANCES
    # the churn stops, one honest instance is left: the conflict clears
    t = feed(registry, ["honest"] * 200, t + 3.5, 0.02)
    assert registry.conflict("uav-01", t) is None

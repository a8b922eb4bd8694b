"""The API's view of each vehicle: state fields, identity conflicts, last command."""

import time

from groundstation.protocol import FlightMode, VehicleState
from tests.unit.api.test_app import AUTH, assert_problem, client  # noqa: F401


def claim(bus, vehicle_id: str, instances: list[str]) -> None:
    now = bus._clock.now_s()
    for i, instance in enumerate(instances):
        bus.registry.observe(
            VehicleState(
                seq=i,
                stamp_s=time.time(),
                vehicle_id=vehicle_id,
                position_m=(0.0, 0.0, 0.0),
                velocity_mps=(0.0, 0.0, 0.0),
                yaw_rad=0.0,
                armed=False,
                mode=FlightMode.LANDED,
                instance_id=instance,
            ),
            now_s=now,
        )


def test_vehicles_show_battery_validity_counts_and_failsafe(client) -> None:  # noqa: F811
    [first, _] = client.get("/api/v1/vehicles").json()
    assert first["battery_fraction"] == 1.0
    assert first["position_valid"] is True
    assert first["setpoints_not_current"] == 0
    assert first["failsafe"] is None
    assert first["conflict"] is None
    assert first["last_command"] is None


def test_a_duplicate_id_shows_and_refuses_the_mission(client) -> None:  # noqa: F811
    bus = client.service.bus
    claim(bus, "uav-02", ["old-1", "new-2"] * 4)
    vehicles = {v["vehicle_id"]: v for v in client.get("/api/v1/vehicles").json()}
    assert vehicles["uav-01"]["conflict"] is None
    conflict = vehicles["uav-02"]["conflict"]
    assert conflict["kind"] == "duplicate_id"
    assert conflict["instance_ids"] == ["old-1", "new-2"]
    health = client.get("/api/v1/health").json()
    assert [c["vehicle_id"] for c in health["conflicts"]] == ["uav-02"]
    r = client.post("/api/v1/missions", json={"scenario": "holding"}, headers=AUTH)
    assert_problem(r, 409, "uav-02 is claimed by 2 agent processes")
    assert "old-1, new-2" in r.json()["detail"]


def test_a_refused_command_shows_its_reason(client) -> None:  # noqa: F811
    client.service.bus.refuse.add("uav-01")
    r = client.post(
        "/api/v1/vehicles/uav-01/commands",
        json={"kind": "takeoff", "height_m": 3.0},
        headers=AUTH,
    )
    assert r.status_code == 200, r.text
    assert r.json()["accepted"] is False
    vehicles = {v["vehicle_id"]: v for v in client.get("/api/v1/vehicles").json()}
    last = vehicles["uav-01"]["last_command"]
    assert last["kind"] == "takeoff"
    assert last["accepted"] is False
    assert last["reason"] == "refused"
    assert last["mode"] == "landed"
    assert vehicles["uav-02"]["last_command"] is None


def test_a_vehicle_whose_agent_left_is_listed_with_its_age(client) -> None:  # noqa: F811
    bus = client.service.bus
    bus.alive.remove("uav-02")
    bus.lost["uav-02"] = time.monotonic() - 3.0
    vehicles = {v["vehicle_id"]: v for v in client.get("/api/v1/vehicles").json()}
    assert vehicles["uav-02"]["alive"] is False
    assert 2.5 < vehicles["uav-02"]["lost_age_s"] < 60.0
    assert vehicles["uav-01"]["lost_age_s"] is None

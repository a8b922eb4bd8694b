"""FleetScene against a recording fake of Viser's SceneApi: paths, changes, removal."""

from typing import Any

from groundstation.protocol import (
    Box,
    FlightMode,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    VehicleState,
    World,
)
from web.fleet_view import FleetView
from web.scene import COLOR_STALE, FleetScene


class FakeHandle:
    def __init__(self, scene: "FakeScene", name: str) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "scene", scene)
        object.__setattr__(self, "assigned", {})

    def __setattr__(self, attribute: str, value: Any) -> None:
        self.assigned.setdefault(attribute, []).append(value)

    def remove(self) -> None:
        self.scene.nodes.pop(self.name, None)
        self.scene.removed.append(self.name)


class FakeScene:
    def __init__(self) -> None:
        self.nodes: dict[str, FakeHandle] = {}
        self.removed: list[str] = []

    def set_up_direction(self, direction: str) -> None:
        assert direction == "+z"

    def __getattr__(self, attribute: str) -> Any:
        if not attribute.startswith("add_"):
            raise AttributeError(attribute)

        def add(name: str, *args: Any, **kwargs: Any) -> FakeHandle:
            handle = self.nodes[name] = FakeHandle(self, name)
            return handle

        return add


class ManualClock:
    now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def state(vehicle_id: str, seq: int, east_m: float) -> VehicleState:
    return VehicleState(
        vehicle_id=vehicle_id,
        seq=seq,
        stamp_s=1.0e9 + seq,
        position_m=(east_m, 0.0, 2.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.5,
        armed=True,
        mode=FlightMode.TRACKING,
    )


def test_vehicle_nodes_follow_the_key_paths_and_update_only_on_change() -> None:
    clock = ManualClock()
    fleet = FleetView(clock=clock, trail_period_s=0.0)
    scene_api = FakeScene()
    scene = FleetScene(scene_api)  # type: ignore[arg-type]

    fleet.update_state(state("uav-01", 1, 1.0))
    scene.render(fleet.snapshot())
    body = scene_api.nodes["/vehicle/uav-01/body"]
    assert "/vehicle/uav-01/trail" in scene_api.nodes
    assert "/vehicle/uav-01/body/label" in scene_api.nodes
    assert "/ground" in scene_api.nodes

    moves = len(body.assigned.get("position", []))
    scene.render(fleet.snapshot())  # nothing new
    assert len(body.assigned.get("position", [])) == moves

    fleet.update_state(state("uav-01", 2, 2.0))
    scene.render(fleet.snapshot())
    assert body.assigned["position"][-1] == (2.0, 0.0, 2.0)
    assert scene_api.nodes["/vehicle/uav-01/trail"].assigned["visible"][-1] is True


def test_a_silent_vehicle_turns_grey_then_disappears() -> None:
    clock = ManualClock()
    fleet = FleetView(clock=clock)
    scene_api = FakeScene()
    scene = FleetScene(scene_api, stale_after_s=2.0)  # type: ignore[arg-type]
    fleet.update_state(state("uav-01", 1, 1.0))
    scene.render(fleet.snapshot())

    clock.now_s = 3.0
    scene.render(fleet.snapshot())
    hub = scene_api.nodes["/vehicle/uav-01/body/hub"]
    assert hub.assigned["color"][-1] == COLOR_STALE

    clock.now_s = 11.0
    assert fleet.prune(10.0) == ["uav-01"]
    scene.render(fleet.snapshot())
    assert "/vehicle/uav-01/body" in scene_api.removed
    assert "/vehicle/uav-01/trail" in scene_api.removed
    assert scene.vehicle_ids == []


def test_plan_ring_and_world_nodes() -> None:
    fleet = FleetView(clock=ManualClock())
    scene_api = FakeScene()
    scene = FleetScene(scene_api)  # type: ignore[arg-type]
    fleet.update_state(state("uav-01", 1, 7.0))
    fleet.update_plan(
        Plan(
            seq=1,
            stamp_s=1.0e9,
            tick=1,
            mission_id="m",
            dt_s=0.066,
            paths=[
                PlannedPath(
                    vehicle_id="uav-01", positions_m=[(7, 1), (6.9, 2)], height_m=2
                )
            ],
        )
    )
    fleet.update_mission(
        MissionState(
            seq=1,
            stamp_s=1.0e9,
            mission_id="m",
            scenario="holding",
            phase=MissionPhase.RUNNING,
            parameters={"radius_m": 7.0},
            vehicles=["uav-01"],
        )
    )
    fleet.update_world(
        World(
            seq=1,
            stamp_s=1.0e9,
            mission_id="m",
            obstacles=[Box(min_m=(8, -4, 0), max_m=(12, 6, 10))],
            target_m=(20.0, 0.0),
        )
    )
    scene.render(fleet.snapshot())

    assert "/planner/plan" in scene_api.nodes
    assert "/mission/ring" in scene_api.nodes
    assert "/world/obstacle/0" in scene_api.nodes
    assert "/world/target" in scene_api.nodes

    fleet.update_plan(
        Plan(seq=2, stamp_s=1.0e9, tick=2, mission_id="m", dt_s=0.066, paths=[])
    )
    scene.render(fleet.snapshot())
    assert "/planner/plan" in scene_api.removed

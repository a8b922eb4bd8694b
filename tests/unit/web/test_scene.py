"""FleetScene against a recording fake of Viser's SceneApi: a constant handful of
nodes for the whole swarm, what is sent per frame, colours, removal, the meshes."""

import math
from typing import Any

import numpy as np
import pytest

from groundstation.protocol import (
    Box,
    Failsafe,
    FlightMode,
    MissionPhase,
    MissionState,
    Plan,
    PlannedPath,
    VehicleState,
    World,
)
from web.fleet_view import FleetView
from web.scene import (
    ARM_LENGTH_M,
    COLOR_FAILSAFE,
    COLOR_STALE,
    COLOR_TRACKING,
    HUB_SIZE_M,
    ROTOR_HEIGHT_M,
    ROTOR_OFFSET_M,
    ROTOR_RADIUS_M,
    FleetScene,
    body_mesh,
    box_mesh,
    cylinder_mesh,
    frame_mesh,
    instance_colors,
    sample_trail,
    trail_segments,
)


class FakeHandle:
    name: str
    scene: "FakeScene"
    args: tuple[Any, ...]
    kwargs: dict[str, Any]
    assigned: dict[str, list[Any]]

    def __init__(
        self, scene: "FakeScene", name: str, args: tuple[Any, ...], kwargs: Any
    ) -> None:
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "scene", scene)
        object.__setattr__(self, "args", args)
        object.__setattr__(self, "kwargs", kwargs)
        object.__setattr__(self, "assigned", {})

    def __setattr__(self, attribute: str, value: Any) -> None:
        self.assigned.setdefault(attribute, []).append(value)

    def latest(self, attribute: str) -> Any:
        """The value last assigned, or the one it was made with."""
        if attribute in self.assigned:
            return self.assigned[attribute][-1]
        return self.kwargs[attribute]

    def remove(self) -> None:
        self.scene.nodes.pop(self.name, None)
        self.scene.removed.append(self.name)


class FakeScene:
    def __init__(self) -> None:
        self.nodes: dict[str, FakeHandle] = {}
        self.removed: list[str] = []
        self.lights: dict[str, Any] = {}

    def set_up_direction(self, direction: str) -> None:
        assert direction == "+z"

    def configure_default_lights(self, **kwargs: Any) -> None:
        self.lights = kwargs

    def __getattr__(self, attribute: str) -> Any:
        if not attribute.startswith("add_"):
            raise AttributeError(attribute)

        def add(name: str, *args: Any, **kwargs: Any) -> FakeHandle:
            handle = self.nodes[name] = FakeHandle(self, name, args, kwargs)
            return handle

        return add

    def assignments(self) -> int:
        return sum(
            len(values)
            for node in self.nodes.values()
            for values in node.assigned.values()
        )


class ManualClock:
    now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def state(
    vehicle_id: str,
    seq: int,
    east_m: float,
    north_m: float = 0.0,
    yaw_rad: float = 0.5,
    failsafe: Failsafe | None = None,
) -> VehicleState:
    return VehicleState(
        vehicle_id=vehicle_id,
        seq=seq,
        stamp_s=1.0e9 + seq,
        position_m=(east_m, north_m, 2.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=yaw_rad,
        armed=True,
        mode=FlightMode.TRACKING,
        failsafe=failsafe,
    )


SWARM_NODES = {
    "/swarm/body",
    "/swarm/frame",
    "/swarm/nose",
    "/swarm/drop",
    "/swarm/trail",
}


def swarm_of(count: int, east_m: float = 0.0) -> tuple[FleetView, FakeScene]:
    fleet = FleetView(clock=ManualClock(), trail_period_s=0.0)
    for index in range(count):
        fleet.update_state(state(f"uav-{index:03d}", 1, east_m, north_m=index))
    return fleet, FakeScene()


def test_the_swarm_is_the_same_handful_of_nodes_whatever_its_size() -> None:
    for count in (1, 100):
        fleet, scene_api = swarm_of(count)
        scene = FleetScene(scene_api)  # type: ignore[arg-type]
        scene.render(fleet.snapshot())
        labels = {f"/vehicle/uav-{i:03d}/label" for i in range(count)}
        assert set(scene_api.nodes) == SWARM_NODES | labels | {"/ground", "/enu"}
        body = scene_api.nodes["/swarm/body"]
        positions = np.asarray(body.kwargs["batched_positions"])
        assert positions.shape == (count, 3)
        np.testing.assert_allclose(positions[:, 1], np.arange(count))
        assert np.asarray(body.kwargs["batched_colors"]).shape == (count, 3)
        # one drop line per vehicle, from the vehicle to the ground below it
        drops = np.asarray(scene_api.nodes["/swarm/drop"].args[0])
        assert drops.shape == (count, 2, 3)
        np.testing.assert_allclose(drops[:, 0], positions)
        np.testing.assert_allclose(drops[:, 1, 2], 0.0)
    # the shadow pass would draw the scene a second time every frame
    assert scene_api.lights == {"cast_shadow": False}


def test_a_frame_of_the_whole_swarm_is_a_message_per_mesh() -> None:
    fleet, scene_api = swarm_of(100)
    scene = FleetScene(scene_api)  # type: ignore[arg-type]
    scene.render(fleet.snapshot())
    assert scene_api.assignments() == 0
    for index in range(100):
        fleet.update_state(state(f"uav-{index:03d}", 2, 0.5, north_m=index))
    scene.render(fleet.snapshot())
    for name in ("/swarm/body", "/swarm/frame", "/swarm/nose"):
        mesh = scene_api.nodes[name]
        assert set(mesh.assigned) == {"batched_positions"}
        assert len(mesh.assigned["batched_positions"]) == 1
        np.testing.assert_allclose(mesh.latest("batched_positions")[:, 0], 0.5)
    assert len(scene_api.nodes["/swarm/drop"].assigned["points"]) == 1
    # labels: a bounded number of moves per frame, the rest in later frames
    label_moves = sum(
        len(node.assigned.get("position", []))
        for name, node in scene_api.nodes.items()
        if name.endswith("/label")
    )
    assert label_moves == 20
    for _ in range(4):
        scene.render(fleet.snapshot())
    for index in range(100):
        label = scene_api.nodes[f"/vehicle/uav-{index:03d}/label"]
        assert label.assigned["position"] == [(0.5, float(index), 2.3)]


def test_vehicle_nodes_update_only_on_change() -> None:
    clock = ManualClock()
    fleet = FleetView(clock=clock, trail_period_s=0.0)
    scene_api = FakeScene()
    scene = FleetScene(scene_api)  # type: ignore[arg-type]

    fleet.update_state(state("uav-01", 1, 1.0))
    scene.render(fleet.snapshot())
    body = scene_api.nodes["/swarm/body"]
    np.testing.assert_allclose(body.kwargs["batched_positions"], [(1.0, 0.0, 2.0)])
    np.testing.assert_allclose(
        body.kwargs["batched_wxyzs"], [(math.cos(0.25), 0.0, 0.0, math.sin(0.25))]
    )
    trail = scene_api.nodes["/swarm/trail"]
    points = np.asarray(trail.args[0])
    assert points.shape == (49, 2, 3)  # the whole trail's worth, from the start
    np.testing.assert_allclose(points[:, 0], points[:, 1])  # one point: nothing

    scene.render(fleet.snapshot())  # nothing new
    assert scene_api.assignments() == 0

    fleet.update_state(state("uav-01", 2, 2.0, yaw_rad=0.5 + math.radians(0.5)))
    scene.render(fleet.snapshot())
    np.testing.assert_allclose(body.latest("batched_positions"), [(2.0, 0.0, 2.0)])
    assert "batched_wxyzs" not in body.assigned  # under a degree: not re-sent
    assert scene_api.nodes["/swarm/trail"] is trail  # grown in place
    points = trail.latest("points")
    np.testing.assert_allclose(points[-1], [(1.0, 0.0, 2.0), (2.0, 0.0, 2.0)])
    np.testing.assert_allclose(points[:-1, 0], points[:-1, 1])
    label = scene_api.nodes["/vehicle/uav-01/label"]
    assert label.assigned["position"] == [(2.0, 0.0, 2.3)]

    fleet.update_state(state("uav-01", 3, 2.0, yaw_rad=0.5 + math.radians(10.0)))
    scene.render(fleet.snapshot())
    half = (0.5 + math.radians(10.0)) / 2.0
    np.testing.assert_allclose(
        body.latest("batched_wxyzs"),
        [(math.cos(half), 0.0, 0.0, math.sin(half))],
        rtol=1e-6,
    )


def test_every_trail_in_one_node_redrawn_at_most_at_its_period() -> None:
    clock = ManualClock()
    fleet = FleetView(clock=clock, trail_length=5, trail_period_s=0.0)
    scene_api = FakeScene()
    scene = FleetScene(scene_api, trail_period_s=0.2)  # type: ignore[arg-type]
    for seq, east_m in enumerate((0.0, 1.0), start=1):
        clock.now_s += 0.3
        fleet.update_state(state("uav-01", seq, east_m))
        fleet.update_state(state("uav-02", seq, east_m, north_m=5.0))
        scene.render(fleet.snapshot())
    trail = scene_api.nodes["/swarm/trail"]
    assert np.asarray(trail.args[0]).shape == (8, 2, 3)  # 4 segments a vehicle
    colors = np.asarray(trail.args[1])
    assert colors.shape == (8, 2, 3)
    assert tuple(colors[0, 0]) != tuple(colors[4, 0])  # each vehicle its colour
    np.testing.assert_allclose(
        trail.latest("points")[[3, 7]],
        [[(0.0, 0.0, 2.0), (1.0, 0.0, 2.0)], [(0.0, 5.0, 2.0), (1.0, 5.0, 2.0)]],
    )

    fleet.update_state(state("uav-01", 3, 2.0))
    clock.now_s += 0.1
    scene.render(fleet.snapshot())  # within the period: not yet
    assert len(trail.assigned["points"]) == 1
    clock.now_s += 0.15
    scene.render(fleet.snapshot())  # due, without a further change
    assert len(trail.assigned["points"]) == 2
    np.testing.assert_allclose(
        trail.latest("points")[3], [(1.0, 0.0, 2.0), (2.0, 0.0, 2.0)]
    )
    assert "/swarm/trail" not in scene_api.removed  # the same node throughout


def test_a_large_swarm_draws_its_trails_coarser_over_the_same_time() -> None:
    assert trail_segments(10, 50, budget=1000) == 49  # the whole trail
    assert trail_segments(100, 50, budget=1000) == 10
    assert trail_segments(1000, 50, budget=1000) == 4  # never fewer
    trail = [(float(i), 0.0, 2.0) for i in range(50)]
    points = sample_trail(trail, 10, stride=5)
    assert points.shape == (11, 3)
    assert tuple(points[-1]) == trail[-1]  # it still ends at the vehicle
    np.testing.assert_allclose(points[1:, 0], np.arange(4, 50, 5))
    assert points[0, 0] == 0.0  # down to the oldest: the whole 10 s
    short = sample_trail(trail[:3], 10, stride=5)
    np.testing.assert_allclose(short[-2:, 0], [0.0, 2.0])
    np.testing.assert_allclose(short[:-1], np.repeat(short[:1], 10, axis=0))

    fleet, scene_api = swarm_of(100)
    scene = FleetScene(scene_api)  # type: ignore[arg-type]
    scene.render(fleet.snapshot())
    assert np.asarray(scene_api.nodes["/swarm/trail"].args[0]).shape == (1000, 2, 3)


def test_colours_by_link_failsafe_and_mode_then_a_silent_vehicle_disappears() -> None:
    clock = ManualClock()
    fleet = FleetView(clock=clock)
    scene_api = FakeScene()
    scene = FleetScene(scene_api, stale_after_s=2.0)  # type: ignore[arg-type]
    fleet.update_state(state("uav-01", 1, 1.0))
    fleet.update_state(state("uav-02", 1, 3.0))
    scene.render(fleet.snapshot())
    body = scene_api.nodes["/swarm/body"]
    assert np.asarray(body.kwargs["batched_colors"]).tolist() == [
        list(instance_colors(COLOR_TRACKING)),
        list(instance_colors(COLOR_TRACKING)),
    ]

    clock.now_s = 3.0
    fleet.update_state(state("uav-02", 2, 3.0, failsafe=Failsafe.LINK_LOST))
    scene.render(fleet.snapshot())
    assert body.latest("batched_colors").tolist() == [
        list(instance_colors(COLOR_STALE)),
        list(instance_colors(COLOR_FAILSAFE)),
    ]

    clock.now_s = 11.0
    assert fleet.prune(10.0) == ["uav-01"]
    scene.render(fleet.snapshot())
    assert "/vehicle/uav-01/label" in scene_api.removed
    assert scene.vehicle_ids == ["uav-02"]
    # one instance fewer: the meshes are made again for the one left
    body = scene_api.nodes["/swarm/body"]
    np.testing.assert_allclose(body.kwargs["batched_positions"], [(3.0, 0.0, 2.0)])

    clock.now_s = 30.0
    fleet.prune(10.0)
    scene.render(fleet.snapshot())
    assert scene.vehicle_ids == []
    assert not SWARM_NODES & set(scene_api.nodes)


def test_the_mouse_is_named_in_its_label() -> None:
    fleet = FleetView(clock=ManualClock())
    scene_api = FakeScene()
    scene = FleetScene(scene_api)  # type: ignore[arg-type]
    fleet.update_state(state("uav-01", 1, 1.0))
    fleet.update_world(World(seq=1, stamp_s=1.0e9, mission_id="m", mouse_id="uav-01"))
    scene.render(fleet.snapshot())
    label = scene_api.nodes["/vehicle/uav-01/label"]
    assert label.assigned["text"] == ["uav-01 (mouse)"]


def test_instance_colours_are_sent_linear() -> None:
    # the page reads batched meshes' colours as linear: sRGB 188 is linear 128
    assert instance_colors((0, 188, 255)).tolist() == [0, 128, 255]
    assert instance_colors(np.array([[10, 10, 10]], dtype=np.uint8)).tolist() == [
        [1, 1, 1]
    ]


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Positive for a closed mesh whose triangles face outward."""
    a, b, c = (vertices[faces[:, i]].astype(np.float64) for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_the_quadrotor_meshes_are_closed_outward_and_to_size() -> None:
    vertices, faces = box_mesh((1.0, 2.0, 3.0), (5.0, 0.0, 0.0))
    assert signed_volume(vertices, faces) == pytest.approx(6.0)
    vertices, faces = cylinder_mesh(0.5, 2.0, sides=16)
    area = 16 / 2 * 0.5**2 * math.sin(2 * math.pi / 16)
    assert signed_volume(vertices, faces) == pytest.approx(2.0 * area)

    vertices, faces = body_mesh()
    hub = math.prod(HUB_SIZE_M)
    rotor = ROTOR_HEIGHT_M * 8 * ROTOR_RADIUS_M**2 * math.sin(2 * math.pi / 16)
    assert signed_volume(vertices, faces) == pytest.approx(hub + 4 * rotor)
    reach = ROTOR_OFFSET_M + ROTOR_RADIUS_M
    np.testing.assert_allclose(vertices.max(axis=0)[:2], (reach, reach), rtol=1e-6)
    vertices, faces = frame_mesh()
    assert vertices.max(axis=0)[0] == pytest.approx(ARM_LENGTH_M / 2.0)
    assert faces.max() < len(vertices)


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

    plan = np.asarray(scene_api.nodes["/planner/plan"].args[0])
    # from the vehicle along its two planned points
    np.testing.assert_allclose(plan[:, 0], [(7.0, 0.0, 2.0), (7.0, 1.0, 2.0)])
    np.testing.assert_allclose(plan[-1, 1], (6.9, 2.0, 2.0), rtol=1e-6)
    assert "/mission/ring" in scene_api.nodes
    assert "/world/obstacle/0" in scene_api.nodes
    assert "/world/target" in scene_api.nodes

    fleet.update_plan(
        Plan(seq=2, stamp_s=1.0e9, tick=2, mission_id="m", dt_s=0.066, paths=[])
    )
    scene.render(fleet.snapshot())
    assert "/planner/plan" in scene_api.removed

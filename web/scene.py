"""The 3D scene: the swarm, its trails and plans, the mission's ring and the world.

Scene paths mirror the key expressions that feed them, minus the ``{ns}/v1``
prefix (STYLE §4), so a node can be traced to its key:

- ``/vehicle/{id}/body`` (a small quadrotor and its label) and
  ``/vehicle/{id}/trail`` from ``vehicle/{id}/state``;
- ``/planner/plan`` (every vehicle's path, one node) from ``planner/plan``;
- ``/mission/ring`` from ``mission`` (when it has a ``radius_m`` parameter);
- ``/world/obstacle/{name}`` (or its index), ``/world/target``,
  ``/world/geofence`` from ``world``.

``FleetScene.render`` is called by the render loop with a fresh snapshot and
touches only the nodes whose data changed since the last call (versions in the
snapshot), so a quiet swarm costs the page nothing. ENU maps to Viser's world
frame directly: x east, y north, z up (Viser's default up direction).
"""

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import viser

from groundstation.protocol import FlightMode, MissionState, Plan, VehicleState, World
from web.fleet_view import FleetSnapshot, Point3_m, VehicleView

_log = logging.getLogger(__name__)

Rgb = tuple[int, int, int]

# A vehicle colour per vehicle, for its trail and plan (tab10, then repeats).
PALETTE: tuple[Rgb, ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)

COLOR_TRACKING: Rgb = (40, 170, 80)
COLOR_TRANSITION: Rgb = (235, 190, 30)
COLOR_STATIONARY: Rgb = (60, 120, 220)
COLOR_GROUNDED: Rgb = (150, 150, 150)
COLOR_FAILSAFE: Rgb = (255, 130, 0)
COLOR_CRASHED: Rgb = (210, 30, 30)
COLOR_STALE: Rgb = (90, 90, 90)
COLOR_FRAME: Rgb = (45, 45, 50)

_MODE_COLORS: dict[FlightMode, Rgb] = {
    FlightMode.TRACKING: COLOR_TRACKING,
    FlightMode.TAKEOFF: COLOR_TRANSITION,
    FlightMode.LANDING: COLOR_TRANSITION,
    FlightMode.RETURNING: COLOR_TRANSITION,
    FlightMode.HOVER: COLOR_STATIONARY,
    FlightMode.HOLD: COLOR_STATIONARY,
    FlightMode.LANDED: COLOR_GROUNDED,
    FlightMode.DISARMED: COLOR_GROUNDED,
    FlightMode.CRASHED: COLOR_CRASHED,
}

# Model size. A Pelican is about 0.65 m rotor tip to tip; drawn a little larger
# so that ten of them on a 7 m ring stay readable from the overview camera.
ARM_LENGTH_M = 0.9
ROTOR_OFFSET_M = 0.32
ROTOR_RADIUS_M = 0.17


def body_color(state: VehicleState, age_s: float, stale_after_s: float) -> Rgb:
    """Colour of a vehicle's hub and rotors: link, then failsafe, then mode."""
    if age_s > stale_after_s:
        return COLOR_STALE
    if state.mode is FlightMode.CRASHED:
        return COLOR_CRASHED
    if state.failsafe is not None:
        return COLOR_FAILSAFE
    return _MODE_COLORS.get(state.mode, COLOR_STATIONARY)


def yaw_wxyz(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``yaw_rad`` about ENU up."""
    return (math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0))


def polyline_segments(points: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """(N, 3) points to the (N-1, 2, 3) segments Viser draws (one if N < 2)."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(pts) < 2:
        base = pts[0] if len(pts) else np.zeros(3, dtype=np.float32)
        return np.stack([base, base])[None, :, :]
    return np.stack([pts[:-1], pts[1:]], axis=1)


def circle_points(
    radius_m: float, height_m: float = 0.0, count: int = 96
) -> npt.NDArray[np.float32]:
    """A closed circle around the origin as (count + 1, 3) points."""
    angles = np.linspace(0.0, 2.0 * math.pi, count + 1)
    return np.stack(
        [
            radius_m * np.cos(angles),
            radius_m * np.sin(angles),
            np.full_like(angles, height_m),
        ],
        axis=1,
    ).astype(np.float32)


@dataclass
class _VehicleNodes:
    body: viser.FrameHandle
    colored: list[viser.BoxHandle | viser.CylinderHandle]
    label: viser.LabelHandle
    drop: viser.LineSegmentsHandle
    trail: viser.LineSegmentsHandle
    palette_color: Rgb
    color: Rgb
    label_text: str
    drop_height_m: float
    position_m: Point3_m
    yaw_rad: float = 0.0
    state_version: int = -1
    trail_version: int = -1


@dataclass
class _SceneVersions:
    plan: int = -1
    mission: int = -1
    world: int = -1
    world_drawn: tuple[object, ...] | None = None
    plan_node: viser.LineSegmentsHandle | None = None
    plan_key: tuple[tuple[str, int], ...] = ()
    plan_drawn_s: float = -math.inf
    world_nodes: list[viser.SceneNodeHandle] = field(default_factory=list)
    ring: viser.LineSegmentsHandle | None = None


class FleetScene:
    """Owns every scene node the swarm needs and keeps them in step with snapshots.

    Args:
        scene: the server's scene API (shared by every connected browser).
        stale_after_s: a vehicle silent for longer is drawn grey (link age).
        ground_size_m: side of the ground grid, centred on the origin.
        plan_period_s: plans are redrawn at most this often (the planner sends
            one per tick; the eye needs fewer).
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        stale_after_s: float = 2.0,
        ground_size_m: float = 40.0,
        plan_period_s: float = 0.0,
    ) -> None:
        self._scene = scene
        self._plan_period_s = plan_period_s
        self._stale_after_s = stale_after_s
        self._vehicles: dict[str, _VehicleNodes] = {}
        self._colors_used = 0
        self._versions = _SceneVersions()
        scene.set_up_direction("+z")
        self._ground_size_m = 0.0
        self._add_ground(ground_size_m)
        # East and north axes at the origin, so the ENU frame reads at a glance.
        scene.add_frame("/enu", axes_length=1.0, axes_radius=0.03)

    def _add_ground(self, size_m: float) -> None:
        """The ground grid, ``size_m`` wide: 1 m cells up to 100 m, 10 m beyond."""
        if size_m <= self._ground_size_m:
            return
        self._ground_size_m = size_m
        large = size_m > 100.0
        self._scene.add_grid(
            "/ground",
            width=size_m,
            height=size_m,
            cell_size=10.0 if large else 1.0,
            section_size=50.0 if large else 5.0,
            plane="xy",
        )

    @property
    def vehicle_ids(self) -> list[str]:
        return sorted(self._vehicles)

    def render(self, snapshot: FleetSnapshot) -> None:
        """Bring the scene in line with ``snapshot``; touches only what changed."""
        for vehicle_id in [v for v in self._vehicles if v not in snapshot.vehicles]:
            self._remove_vehicle(vehicle_id)
        mouse_id = snapshot.world.message.mouse_id if snapshot.world else None
        for vehicle_id, view in snapshot.vehicles.items():
            self._render_vehicle(view, snapshot.age_s(vehicle_id), mouse_id)
        if (
            snapshot.plan is not None
            and snapshot.plan.version != self._versions.plan
            and snapshot.now_s - self._versions.plan_drawn_s >= self._plan_period_s
        ):
            self._versions.plan = snapshot.plan.version
            self._versions.plan_drawn_s = snapshot.now_s
            self._render_plan(snapshot.plan.message)
        if (
            snapshot.mission is not None
            and snapshot.mission.version != self._versions.mission
        ):
            self._versions.mission = snapshot.mission.version
            self._render_mission(snapshot.mission.message)
        if (
            snapshot.world is not None
            and snapshot.world.version != self._versions.world
        ):
            self._versions.world = snapshot.world.version
            self._render_world(snapshot.world.message)

    # Vehicles -----------------------------------------------------------------

    def _render_vehicle(
        self, view: VehicleView, age_s: float, mouse_id: str | None
    ) -> None:
        state = view.state
        nodes = self._vehicles.get(state.vehicle_id)
        if nodes is None:
            nodes = self._vehicles[state.vehicle_id] = self._add_vehicle(state)
        if view.state_version != nodes.state_version:
            nodes.state_version = view.state_version
            nodes.body.position = state.position_m
            nodes.position_m = state.position_m
            # a heading change under a degree is not worth a message per vehicle
            if abs(_wrap(state.yaw_rad - nodes.yaw_rad)) > math.radians(1.0):
                nodes.yaw_rad = state.yaw_rad
                nodes.body.wxyz = yaw_wxyz(state.yaw_rad)
            height_m = state.position_m[2]
            if abs(height_m - nodes.drop_height_m) > 0.05:
                nodes.drop_height_m = height_m
                nodes.drop.points = polyline_segments(
                    [(0.0, 0.0, 0.0), (0.0, 0.0, -height_m)]
                )
        color = body_color(state, age_s, self._stale_after_s)
        if color != nodes.color:
            nodes.color = color
            for handle in nodes.colored:
                handle.color = color
        label_text = _label(state.vehicle_id, mouse_id)
        if label_text != nodes.label_text:
            nodes.label_text = label_text
            nodes.label.text = label_text
        if view.trail_version != nodes.trail_version:
            nodes.trail_version = view.trail_version
            nodes.trail.points = polyline_segments(view.trail_m)
            nodes.trail.visible = len(view.trail_m) >= 2

    def _add_vehicle(self, state: VehicleState) -> _VehicleNodes:
        vehicle_id = state.vehicle_id
        root = f"/vehicle/{vehicle_id}"
        palette_color = PALETTE[self._colors_used % len(PALETTE)]
        self._colors_used += 1
        color = body_color(state, 0.0, self._stale_after_s)
        scene = self._scene
        body = scene.add_frame(
            f"{root}/body",
            show_axes=False,
            position=state.position_m,
            wxyz=yaw_wxyz(state.yaw_rad),
        )
        arm = (ARM_LENGTH_M, 0.05, 0.04)
        scene.add_box(f"{root}/body/arm_x", COLOR_FRAME, arm)
        scene.add_box(f"{root}/body/arm_y", COLOR_FRAME, (arm[1], arm[0], arm[2]))
        # The nose shows the heading (body +x), in the vehicle's own colour.
        scene.add_box(
            f"{root}/body/nose",
            palette_color,
            (0.14, 0.1, 0.06),
            position=(ARM_LENGTH_M / 2.0, 0.0, 0.02),
        )
        colored: list[viser.BoxHandle | viser.CylinderHandle] = [
            scene.add_box(f"{root}/body/hub", color, (0.24, 0.24, 0.12))
        ]
        for index, (sx, sy) in enumerate(((1, 0), (0, 1), (-1, 0), (0, -1))):
            colored.append(
                scene.add_cylinder(
                    f"{root}/body/rotor_{index}",
                    radius=ROTOR_RADIUS_M,
                    height=0.025,
                    color=color,
                    opacity=0.85,
                    position=(sx * ROTOR_OFFSET_M, sy * ROTOR_OFFSET_M, 0.045),
                )
            )
        label_text = vehicle_id
        label = scene.add_label(
            f"{root}/body/label",
            label_text,
            position=(0.0, 0.0, 0.3),
            anchor="bottom-center",
            font_screen_scale=0.9,
        )
        height_m = state.position_m[2]
        drop = scene.add_line_segments(
            f"{root}/body/drop",
            polyline_segments([(0.0, 0.0, 0.0), (0.0, 0.0, -height_m)]),
            palette_color,
            thickness=1.0,
            thickness_units="screen",
        )
        trail = scene.add_line_segments(
            f"{root}/trail",
            polyline_segments([state.position_m]),
            palette_color,
            thickness=2.5,
            thickness_units="screen",
            visible=False,
        )
        return _VehicleNodes(
            body=body,
            colored=colored,
            label=label,
            drop=drop,
            trail=trail,
            palette_color=palette_color,
            color=color,
            label_text=label_text,
            drop_height_m=height_m,
            position_m=state.position_m,
            yaw_rad=state.yaw_rad,
        )

    def _remove_vehicle(self, vehicle_id: str) -> None:
        nodes = self._vehicles.pop(vehicle_id)
        nodes.trail.remove()
        nodes.body.remove()

    # Planner, mission, world --------------------------------------------------

    def _render_plan(self, plan: Plan) -> None:
        """Every vehicle's planned mean path as one node: one message per plan,
        whatever the swarm's size."""
        segments: list[npt.NDArray[np.float32]] = []
        colors: list[npt.NDArray[np.uint8]] = []
        key: list[tuple[str, int]] = []
        for path in plan.paths:
            if not path.positions_m:
                continue
            points = [(e, n, path.height_m) for e, n in path.positions_m]
            nodes = self._vehicles.get(path.vehicle_id)
            if nodes is not None:
                points.insert(0, nodes.position_m)
            part = polyline_segments(points)
            color = _lighter(nodes.palette_color if nodes is not None else COLOR_FRAME)
            segments.append(part)
            colors.append(
                np.broadcast_to(np.array(color, dtype=np.uint8), part.shape).copy()
            )
            key.append((path.vehicle_id, len(part)))
        versions = self._versions
        if not segments:
            if versions.plan_node is not None:
                versions.plan_node.remove()
                versions.plan_node = None
                versions.plan_key = ()
            return
        all_points = np.concatenate(segments)
        if versions.plan_node is not None and tuple(key) == versions.plan_key:
            versions.plan_node.points = all_points
            return
        # another set of vehicles or path lengths: the colours change with it
        if versions.plan_node is not None:
            versions.plan_node.remove()
        versions.plan_node = self._scene.add_line_segments(
            "/planner/plan",
            all_points,
            np.concatenate(colors),
            thickness=4.0,
            thickness_units="screen",
        )
        versions.plan_key = tuple(key)

    def _render_mission(self, mission: MissionState) -> None:
        value = mission.parameters.get("radius_m")
        radius_m = (
            float(value)
            if isinstance(value, (int, float)) and not isinstance(value, bool)
            else None
        )
        ring = self._versions.ring
        if radius_m is None or radius_m <= 0.0:
            if ring is not None:
                ring.remove()
                self._versions.ring = None
            return
        segments = polyline_segments(circle_points(radius_m, 0.02))
        if ring is None:
            self._versions.ring = self._scene.add_line_segments(
                "/mission/ring",
                segments,
                (40, 170, 80),
                thickness=2.0,
                thickness_units="screen",
            )
        else:
            ring.points = segments

    def _render_world(self, world: World) -> None:
        # mission control republishes the world every second: redraw on change only
        drawn = (
            world.mission_id,
            tuple(world.obstacles),
            world.target_m,
            world.geofence,
        )
        if drawn == self._versions.world_drawn:
            return
        self._versions.world_drawn = drawn
        for handle in self._versions.world_nodes:
            handle.remove()
        nodes: list[viser.SceneNodeHandle] = []
        for index, box in enumerate(world.obstacles):
            size = [
                max(hi - lo, 1e-3) for lo, hi in zip(box.min_m, box.max_m, strict=True)
            ]
            centre = [
                (lo + hi) / 2.0 for lo, hi in zip(box.min_m, box.max_m, strict=True)
            ]
            nodes.append(
                self._scene.add_box(
                    f"/world/obstacle/{box.name or index}",
                    (170, 120, 90),
                    (size[0], size[1], size[2]),
                    opacity=0.6,
                    position=(centre[0], centre[1], centre[2]),
                )
            )
        if world.target_m is not None:
            nodes.append(
                self._scene.add_cylinder(
                    "/world/target",
                    radius=0.4,
                    height=0.04,
                    color=COLOR_CRASHED,
                    position=(world.target_m[0], world.target_m[1], 0.02),
                )
            )
        if world.geofence is not None:
            # the ground grows to the fence (a 100-vehicle ring flies at 100 m)
            self._add_ground(10.0 * math.ceil(world.geofence.radius_m / 5.0))
            nodes.append(
                self._scene.add_line_segments(
                    "/world/geofence",
                    polyline_segments(circle_points(world.geofence.radius_m, 0.01)),
                    COLOR_FAILSAFE,
                    thickness=1.5,
                    thickness_units="screen",
                )
            )
        self._versions.world_nodes = nodes
        _log.info(
            "world of %s drawn: %s",
            world.mission_id or "-",
            " ".join(node.name for node in nodes) or "nothing",
        )

    @property
    def world_node_names(self) -> list[str]:
        """The scene paths of the world's nodes, as drawn last."""
        return [node.name for node in self._versions.world_nodes]


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _label(vehicle_id: str, mouse_id: str | None) -> str:
    return f"{vehicle_id} (mouse)" if vehicle_id == mouse_id else vehicle_id


def _lighter(color: Rgb) -> Rgb:
    r, g, b = color
    return ((r + 255) // 2, (g + 255) // 2, (b + 255) // 2)

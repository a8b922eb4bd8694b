"""The 3D scene: the swarm, its trails and plans, the mission's ring and the world.

The whole swarm is a constant handful of nodes, whatever its size, fed by
``vehicle/*/state`` (STYLE §4: a scene path can be traced to the key that fed it):

- ``/swarm/body`` (hubs and rotors, one instance per vehicle, coloured by link,
  failsafe and mode), ``/swarm/frame`` (the arms) and ``/swarm/nose`` (the heading
  mark, in the vehicle's own colour): Viser batched meshes, so a frame's motion of
  every vehicle is one positions and one orientations message per mesh;
- ``/swarm/drop`` (every drop line to the ground) and ``/swarm/trail`` (every
  trail): one line-segments node each, coloured per segment;
- ``/vehicle/{id}/label``: the one node per vehicle (Viser has no batched text),
  its moves limited to ``label_moves_per_frame`` a frame;
- ``/planner/plan`` (every vehicle's path, one node) from ``planner/plan``;
- ``/mission/ring`` from ``mission`` (when it has a ``radius_m`` parameter);
- ``/world/obstacle/{name}`` (or its index), ``/world/target``,
  ``/world/geofence`` from ``world``.

One node per part instead of one per vehicle and part keeps the page's work
from growing with the swarm: a few instanced meshes instead of hundreds of nodes,
a few messages a frame instead of hundreds (docs/operator-ui.md has what that did
and did not do for a software-rendered page). ``FleetScene.render`` is called by
the render loop with a fresh snapshot and sends only what changed since the last
call (versions in the snapshot, and the arrays last sent), so a quiet swarm costs
the page nothing. The default lights cast no shadows: their shadow pass draws
the scene a second time every frame, which a software-rendered page pays for on
the CPU the planner needs, and the drop lines show the heights. ENU maps to
Viser's world frame directly: x east, y north, z up (Viser's default up
direction).
"""

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import viser

from groundstation.protocol import FlightMode, MissionState, Plan, VehicleState, World
from web.fleet_view import FleetSnapshot, VehicleView

_log = logging.getLogger(__name__)

Rgb = tuple[int, int, int]
FloatArray = npt.NDArray[np.float32]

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
HUB_SIZE_M = (0.24, 0.24, 0.12)
ROTOR_HEIGHT_M = 0.025
ROTOR_Z_M = 0.045
ARM_SIZE_M = (ARM_LENGTH_M, 0.05, 0.04)
NOSE_SIZE_M = (0.14, 0.1, 0.06)
NOSE_CENTRE_M = (ARM_LENGTH_M / 2.0, 0.0, 0.02)
LABEL_HEIGHT_M = 0.3
"""The label sits this far above the vehicle's centre."""

MOVE_EPSILON_M = 1.0e-3
"""A swarm whose every vehicle moved less than this since the last frame sent is
not sent again."""
YAW_EPSILON_RAD = math.radians(1.0)
"""Headings are re-sent when one changed by more than this."""
LABEL_SLACK_M = 0.05
"""A label this close to its vehicle is not moved."""
MIN_TRAIL_SEGMENTS = 4
"""A trail keeps at least this many segments in the largest swarm."""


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


def yaw_wxyzs(yaws_rad: npt.ArrayLike) -> FloatArray:
    """(N,) headings to the (N, 4) quaternions of ``yaw_wxyz``, in one go."""
    half = np.asarray(yaws_rad, dtype=np.float64).reshape(-1) / 2.0
    zeros = np.zeros_like(half)
    return np.stack([np.cos(half), zeros, zeros, np.sin(half)], axis=1).astype(
        np.float32
    )


def polyline_segments(points: npt.ArrayLike) -> FloatArray:
    """(N, 3) points to the (N-1, 2, 3) segments Viser draws (one if N < 2)."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(pts) < 2:
        base = pts[0] if len(pts) else np.zeros(3, dtype=np.float32)
        return np.stack([base, base])[None, :, :]
    return np.stack([pts[:-1], pts[1:]], axis=1)


def trail_segments(vehicles: int, trail_length: int, budget: int) -> int:
    """Segments drawn per trail: the whole trail while the swarm's trails fit
    ``budget`` segments, fewer (every second, third... point, over the same span
    of time) beyond, and never under ``MIN_TRAIL_SEGMENTS``."""
    whole = max(trail_length - 1, 1)
    return min(whole, max(MIN_TRAIL_SEGMENTS, budget // max(vehicles, 1)))


def sample_trail(
    trail_m: Sequence[tuple[float, float, float]], segments: int, stride: int = 1
) -> FloatArray:
    """``segments + 1`` points of a trail, oldest first: the newest and every
    ``stride``-th before it, as many as fit (and the oldest where they leave it
    out and there is room); a shorter trail repeats its oldest
    point (zero-length segments, drawn as nothing). The count never changes with
    the trail's length, so a growing trail is one ``points`` message, not a new
    node: the page makes a node again only when a vehicle comes or goes."""
    points = np.asarray(trail_m, dtype=np.float32).reshape(-1, 3)
    if not len(points):
        return np.zeros((segments + 1, 3), dtype=np.float32)
    picked = points[::-1][:: max(stride, 1)][: segments + 1][::-1]
    if len(picked) <= segments and (len(points) - 1) % max(stride, 1):
        picked = np.concatenate([points[:1], picked])  # down to the oldest point
    missing = segments + 1 - len(picked)
    if missing > 0:
        picked = np.concatenate([np.repeat(picked[:1], missing, axis=0), picked])
    return picked


def circle_points(
    radius_m: float, height_m: float = 0.0, count: int = 96
) -> FloatArray:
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


# Meshes -------------------------------------------------------------------------

Mesh = tuple[FloatArray, npt.NDArray[np.uint32]]
"""(V, 3) vertices and (F, 3) triangles, counter-clockwise seen from outside."""


def _outward(vertices: FloatArray, faces: npt.NDArray[np.int64]) -> Mesh:
    """Turn every triangle of a convex part to face away from the part's centre
    (Viser draws front faces only)."""
    centre = vertices.mean(axis=0)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    inward = np.einsum("ij,ij->i", normals, (a + b + c) / 3.0 - centre) < 0.0
    faces = faces.copy()
    faces[inward] = faces[inward][:, ::-1]
    return vertices.astype(np.float32), faces.astype(np.uint32)


def box_mesh(
    size_m: tuple[float, float, float],
    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Mesh:
    """An axis-aligned box: 8 corners, 12 triangles."""
    corners = np.array(
        [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    )
    vertices = corners * np.asarray(size_m) + np.asarray(centre_m)
    # corner index = 4 x + 2 y + z; two triangles per side
    quads = [
        (0, 1, 3, 2),
        (4, 6, 7, 5),
        (0, 4, 5, 1),
        (2, 3, 7, 6),
        (0, 2, 6, 4),
        (1, 5, 7, 3),
    ]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    return _outward(vertices.astype(np.float32), faces)


def cylinder_mesh(
    radius_m: float,
    height_m: float,
    centre_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    sides: int = 16,
) -> Mesh:
    """A cylinder about z: two rings, two cap centres, 4 ``sides`` triangles."""
    angles = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    ring = np.stack([radius_m * np.cos(angles), radius_m * np.sin(angles)], axis=1)
    half = height_m / 2.0
    vertices = np.concatenate(
        [
            np.column_stack([ring, np.full(sides, -half)]),
            np.column_stack([ring, np.full(sides, half)]),
            [[0.0, 0.0, -half], [0.0, 0.0, half]],
        ]
    ) + np.asarray(centre_m)
    i = np.arange(sides)
    j = (i + 1) % sides
    bottom, top = 2 * sides, 2 * sides + 1
    faces = np.concatenate(
        [
            np.stack([i, j, j + sides], axis=1),
            np.stack([i, j + sides, i + sides], axis=1),
            np.stack([np.full(sides, bottom), j, i], axis=1),
            np.stack([np.full(sides, top), i + sides, j + sides], axis=1),
        ]
    )
    return _outward(vertices.astype(np.float32), faces)


def merge_meshes(*meshes: Mesh) -> Mesh:
    """One mesh of several parts (their faces re-indexed)."""
    vertices: list[FloatArray] = []
    faces: list[npt.NDArray[np.uint32]] = []
    offset = 0
    for part_vertices, part_faces in meshes:
        vertices.append(part_vertices)
        faces.append(part_faces + np.uint32(offset))
        offset += len(part_vertices)
    return np.concatenate(vertices), np.concatenate(faces)


def body_mesh() -> Mesh:
    """Hub and four rotors, in the vehicle's frame (body +x forward)."""
    rotors = [
        cylinder_mesh(
            ROTOR_RADIUS_M,
            ROTOR_HEIGHT_M,
            (sx * ROTOR_OFFSET_M, sy * ROTOR_OFFSET_M, ROTOR_Z_M),
        )
        for sx, sy in ((1, 0), (0, 1), (-1, 0), (0, -1))
    ]
    return merge_meshes(box_mesh(HUB_SIZE_M), *rotors)


def frame_mesh() -> Mesh:
    """The two arms, crossed."""
    length, width, depth = ARM_SIZE_M
    return merge_meshes(
        box_mesh((length, width, depth)), box_mesh((width, length, depth))
    )


def nose_mesh() -> Mesh:
    """The heading mark at the front arm's tip."""
    return box_mesh(NOSE_SIZE_M, NOSE_CENTRE_M)


# Batched nodes -------------------------------------------------------------------


def instance_colors(colors: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    """sRGB colours as Viser's batched meshes want them: the page reads their
    per-instance colours as linear (``THREE.Color.setRGB``), where it reads a
    box's colour as sRGB, so unconverted they are drawn paler than the same
    colour on any other node."""
    srgb = np.asarray(colors, dtype=np.float64) / 255.0
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return np.round(linear * 255.0).astype(np.uint8)


class LineBatch:
    """Many polylines as one line-segments node, coloured per polyline.

    Where the polylines' lengths and colours stay as they were, a redraw is one
    ``points`` message; otherwise the node is made again, its colours with it.
    """

    def __init__(self, scene: viser.SceneApi, name: str, thickness_px: float) -> None:
        self._scene = scene
        self._name = name
        self._thickness_px = thickness_px
        self._node: viser.LineSegmentsHandle | None = None
        self._key: tuple[tuple[int, Rgb], ...] = ()

    def draw(self, parts: list[tuple[FloatArray, Rgb]]) -> None:
        """Show ``parts``, each (K, 2, 3) segments and their colour; none removes
        the node."""
        parts = [(segments, color) for segments, color in parts if len(segments)]
        if not parts:
            self.clear()
            return
        key = tuple((len(segments), color) for segments, color in parts)
        points = np.concatenate([segments for segments, _ in parts])
        if self._node is not None and key == self._key:
            self._node.points = points
            return
        colors = np.concatenate(
            [
                np.broadcast_to(np.array(color, dtype=np.uint8), segments.shape)
                for segments, color in parts
            ]
        )
        if self._node is not None:
            self._node.remove()
        self._node = self._scene.add_line_segments(
            self._name,
            points,
            colors,
            thickness=self._thickness_px,
            thickness_units="screen",
        )
        self._key = key

    def clear(self) -> None:
        if self._node is not None:
            self._node.remove()
            self._node = None
            self._key = ()


@dataclass
class _Vehicle:
    label: viser.LabelHandle
    palette_color: Rgb
    label_text: str
    label_at_m: tuple[float, float, float]
    """The vehicle position the label was last put above."""


@dataclass
class _Bodies:
    """The batched meshes and what was last sent to them, in ``ids`` order."""

    ids: tuple[str, ...]
    meshes: list[viser.BatchedMeshHandle]
    body: viser.BatchedMeshHandle
    positions_m: FloatArray
    yaws_rad: npt.NDArray[np.float64]
    colors: npt.NDArray[np.uint8]


@dataclass
class _SceneVersions:
    plan: int = -1
    mission: int = -1
    world: int = -1
    world_drawn: tuple[object, ...] | None = None
    plan_drawn_s: float = -math.inf
    trails: tuple[tuple[str, int], ...] = ()
    trails_drawn_s: float = -math.inf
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
        trail_period_s: the trails at most this often (each grows by a point
            every fifth of a second per vehicle, so at 100 vehicles one grows
            nearly every frame).
        trail_segment_budget: the swarm's trails are drawn with about this
            many segments in all (see ``trail_segments``): 100 vehicles' 4,900
            trail segments about doubled a software-rendered page's frame time.
        label_moves_per_frame: labels moved per frame at most, the furthest
            behind first: every label each frame for a small swarm, each one every
            few frames for a large one, so labels cost a bounded number of
            messages per frame whatever the swarm's size.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        stale_after_s: float = 2.0,
        ground_size_m: float = 40.0,
        plan_period_s: float = 0.0,
        trail_period_s: float = 0.0,
        label_moves_per_frame: int = 20,
        trail_segment_budget: int = 1000,
    ) -> None:
        self._scene = scene
        self._plan_period_s = plan_period_s
        self._trail_period_s = trail_period_s
        self._label_moves = label_moves_per_frame
        self._trail_budget = trail_segment_budget
        self._stale_after_s = stale_after_s
        self._vehicles: dict[str, _Vehicle] = {}
        self._bodies: _Bodies | None = None
        self._colors_used = 0
        self._versions = _SceneVersions()
        self._positions_m: dict[str, tuple[float, float, float]] = {}
        self._drops = LineBatch(scene, "/swarm/drop", thickness_px=1.0)
        self._trails = LineBatch(scene, "/swarm/trail", thickness_px=2.5)
        self._plan = LineBatch(scene, "/planner/plan", thickness_px=4.0)
        self._meshes = (
            ("/swarm/body", body_mesh()),
            ("/swarm/frame", frame_mesh()),
            ("/swarm/nose", nose_mesh()),
        )
        scene.set_up_direction("+z")
        scene.configure_default_lights(cast_shadow=False)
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
        """Bring the scene in line with ``snapshot``; sends only what changed."""
        for vehicle_id in [v for v in self._vehicles if v not in snapshot.vehicles]:
            self._vehicles.pop(vehicle_id).label.remove()
        mouse_id = snapshot.world.message.mouse_id if snapshot.world else None
        self._render_swarm(snapshot, mouse_id)
        self._render_trails(snapshot)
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

    def _render_swarm(self, snapshot: FleetSnapshot, mouse_id: str | None) -> None:
        views = list(snapshot.vehicles.values())
        ids = tuple(view.state.vehicle_id for view in views)
        self._positions_m = {v.state.vehicle_id: v.state.position_m for v in views}
        if not views:
            self._remove_bodies()
            self._drops.clear()
            return
        for view in views:
            if view.state.vehicle_id not in self._vehicles:
                self._vehicles[view.state.vehicle_id] = self._add_vehicle(view.state)
        positions = np.array([v.state.position_m for v in views], dtype=np.float32)
        yaws = np.array([v.state.yaw_rad for v in views], dtype=np.float64)
        colors = np.array(
            [
                body_color(
                    v.state, snapshot.age_s(v.state.vehicle_id), self._stale_after_s
                )
                for v in views
            ],
            dtype=np.uint8,
        )
        bodies = self._bodies
        if bodies is None or bodies.ids != ids:
            self._add_bodies(ids, positions, yaws, colors)
            self._draw_drops(ids, positions)
        else:
            moved = bool(
                np.any(np.abs(positions - bodies.positions_m) > MOVE_EPSILON_M)
            )
            turned = bool(
                np.any(np.abs(_wrap(yaws - bodies.yaws_rad)) > YAW_EPSILON_RAD)
            )
            if moved:
                bodies.positions_m = positions
                for mesh in bodies.meshes:
                    mesh.batched_positions = positions
                self._draw_drops(ids, positions)
            if turned:
                bodies.yaws_rad = yaws
                wxyzs = yaw_wxyzs(yaws)
                for mesh in bodies.meshes:
                    mesh.batched_wxyzs = wxyzs
            if not np.array_equal(colors, bodies.colors):
                bodies.colors = colors
                bodies.body.batched_colors = instance_colors(colors)
        self._render_labels(views, positions, mouse_id)

    def _add_vehicle(self, state: VehicleState) -> _Vehicle:
        palette_color = PALETTE[self._colors_used % len(PALETTE)]
        self._colors_used += 1
        east, north, up = state.position_m
        label = self._scene.add_label(
            f"/vehicle/{state.vehicle_id}/label",
            state.vehicle_id,
            position=(east, north, up + LABEL_HEIGHT_M),
            anchor="bottom-center",
            font_screen_scale=0.9,
        )
        return _Vehicle(
            label=label,
            palette_color=palette_color,
            label_text=state.vehicle_id,
            label_at_m=state.position_m,
        )

    def _add_bodies(
        self,
        ids: tuple[str, ...],
        positions: FloatArray,
        yaws: npt.NDArray[np.float64],
        colors: npt.NDArray[np.uint8],
    ) -> None:
        """(Re)make the batched meshes for the vehicles ``ids``: a vehicle came or
        went, which changes every instance array's length."""
        self._remove_bodies()
        wxyzs = yaw_wxyzs(yaws)
        palette = np.array(
            [self._vehicles[vehicle_id].palette_color for vehicle_id in ids],
            dtype=np.uint8,
        )
        part_colors = (colors, np.array(COLOR_FRAME, dtype=np.uint8), palette)
        meshes = [
            self._scene.add_batched_meshes_simple(
                name,
                vertices,
                faces,
                batched_wxyzs=wxyzs,
                batched_positions=positions,
                batched_colors=instance_colors(part_color),
                flat_shading=True,
                lod="off",  # a few dozen triangles: nothing to simplify
                cast_shadow=False,
                receive_shadow=False,
            )
            for (name, (vertices, faces)), part_color in zip(
                self._meshes, part_colors, strict=True
            )
        ]
        self._bodies = _Bodies(
            ids=ids,
            meshes=meshes,
            body=meshes[0],
            positions_m=positions,
            yaws_rad=yaws,
            colors=colors,
        )

    def _remove_bodies(self) -> None:
        if self._bodies is not None:
            for mesh in self._bodies.meshes:
                mesh.remove()
            self._bodies = None

    def _draw_drops(self, ids: tuple[str, ...], positions: FloatArray) -> None:
        ground = positions.copy()
        ground[:, 2] = 0.0
        segments = np.stack([positions, ground], axis=1)
        self._drops.draw(
            [
                (segments[i : i + 1], self._vehicles[vehicle_id].palette_color)
                for i, vehicle_id in enumerate(ids)
            ]
        )

    def _render_labels(
        self, views: list[VehicleView], positions: FloatArray, mouse_id: str | None
    ) -> None:
        vehicles = [self._vehicles[view.state.vehicle_id] for view in views]
        for view, vehicle in zip(views, vehicles, strict=True):
            text = _label(view.state.vehicle_id, mouse_id)
            if text != vehicle.label_text:
                vehicle.label_text = text
                vehicle.label.text = text
        label_at = np.array([v.label_at_m for v in vehicles], dtype=np.float32)
        behind = np.linalg.norm(positions - label_at, axis=1)
        due = np.flatnonzero(behind > LABEL_SLACK_M)
        if len(due) > self._label_moves:
            due = due[np.argsort(-behind[due], kind="stable")[: self._label_moves]]
        for i in due:
            vehicle = vehicles[i]
            vehicle.label_at_m = views[i].state.position_m
            east, north, up = vehicle.label_at_m
            vehicle.label.position = (east, north, up + LABEL_HEIGHT_M)

    def _render_trails(self, snapshot: FleetSnapshot) -> None:
        """Every trail in one node, redrawn at most every ``trail_period_s``."""
        versions = self._versions
        key = tuple(
            (vehicle_id, view.trail_version)
            for vehicle_id, view in snapshot.vehicles.items()
        )
        if key == versions.trails or (
            snapshot.now_s - versions.trails_drawn_s < self._trail_period_s
        ):
            return
        versions.trails = key
        versions.trails_drawn_s = snapshot.now_s
        count = len(snapshot.vehicles)
        segments = trail_segments(count, snapshot.trail_length, self._trail_budget)
        # the same span of time at every size: a stride over the full trail
        stride = math.ceil((snapshot.trail_length - 1) / segments)
        self._trails.draw(
            [
                (
                    polyline_segments(sample_trail(view.trail_m, segments, stride)),
                    self._vehicles[vehicle_id].palette_color,
                )
                for vehicle_id, view in snapshot.vehicles.items()
            ]
        )

    # Planner, mission, world --------------------------------------------------

    def _render_plan(self, plan: Plan) -> None:
        """Every vehicle's planned mean path as one node, starting at the vehicle:
        one message per plan, whatever the swarm's size."""
        parts: list[tuple[FloatArray, Rgb]] = []
        for path in plan.paths:
            if not path.positions_m:
                continue
            points = [(e, n, path.height_m) for e, n in path.positions_m]
            position = self._positions_m.get(path.vehicle_id)
            if position is not None:
                points.insert(0, position)
            vehicle = self._vehicles.get(path.vehicle_id)
            color = vehicle.palette_color if vehicle is not None else COLOR_FRAME
            parts.append((polyline_segments(points), _lighter(color)))
        self._plan.draw(parts)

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


def _wrap(angles_rad: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Angles to [-pi, pi)."""
    return (angles_rad + math.pi) % (2.0 * math.pi) - math.pi


def _label(vehicle_id: str, mouse_id: str | None) -> str:
    return f"{vehicle_id} (mouse)" if vehicle_id == mouse_id else vehicle_id


def _lighter(color: Rgb) -> Rgb:
    r, g, b = color
    return ((r + 255) // 2, (g + 255) // 2, (b + 255) // 2)

"""The page's read-only panels: planner stats and their plots, the vehicle table,
the scenario's world and the event log.

The texts are pure functions of a ``FleetSnapshot`` (tested without Viser);
``Panels`` lays them out on one GUI API (the server's, shared by every browser, or
one client's when viewing needs a login) and refreshes only what changed. The
plots are Viser's uPlot over the last ``PlotHistory.window_s`` of planner stats.
"""

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot

from groundstation.protocol import PlannerStats, World
from web.events import EventLog
from web.fleet_view import FleetSnapshot
from web.text import markdown_escape

__all__ = [
    "Panels",
    "PlotHistory",
    "markdown_escape",
    "stats_markdown",
    "vehicles_markdown",
]

STATS_STALE_AFTER_S = 2.0
"""Planner stats older than this are flagged in the panel: the planner is gone."""

LINK_WARN_S = 1.0
"""A state older than this is a link warning in the table."""
BATTERY_WARN = 0.3
"""A battery below this fraction is a warning in the table."""


def stats_markdown(snapshot: FleetSnapshot) -> str:
    """The planner's tick, replan time, ESS and friends, as the panel shows them."""
    lines: list[str] = []
    if snapshot.stats is None:
        lines.append("_Waiting for planner stats…_")
    else:
        stats = snapshot.stats.message
        lines += [
            f"**Tick** {stats.tick}",
            f"**Replan** {stats.replan_ms:.2f} ms "
            f"(interval {stats.tick_interval_ms:.1f} ms, "
            f"jitter {stats.jitter_ms:.1f} ms)",
            f"**ESS** {stats.ess:.1f} of {stats.num_samples} samples",
            f"**Vehicles** {stats.vehicles} · "
            f"**Deadline misses** {stats.deadline_misses}",
            f"**Cost** {stats.state_cost:.3g} · H {stats.horizon_steps} steps",
        ]
        age_s = snapshot.now_s - snapshot.stats.received_s
        if age_s > STATS_STALE_AFTER_S:
            lines.append(f"**Stale**: no stats for {age_s:.0f} s")
    if snapshot.mission is not None:
        mission = snapshot.mission.message
        lines.append(
            f"**Mission** {markdown_escape(mission.mission_id) or '–'} · "
            f"{markdown_escape(mission.scenario)} · {mission.phase.value}"
        )
    return "  \n".join(lines)


def vehicles_markdown(snapshot: FleetSnapshot) -> str:
    """One row per vehicle: id, mode, failsafe, battery, height, speed, link age,
    setpoints received and rejected; a warning is bold with a ⚠ mark."""
    if not snapshot.vehicles:
        return "_No vehicles heard yet._"
    rows = [
        "| id | mode | failsafe | batt. | h (m) | v (m/s) | age (s) | sp rx | sp rej |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for vehicle_id, view in snapshot.vehicles.items():
        state = view.state
        speed_mps = math.hypot(state.velocity_mps[0], state.velocity_mps[1])
        age_s = snapshot.age_s(vehicle_id)
        failsafe = _warn(state.failsafe.value) if state.failsafe is not None else "–"
        battery = f"{state.battery_fraction * 100:.0f}%"
        if state.battery_fraction < BATTERY_WARN:
            battery = _warn(battery)
        age = f"{age_s:.1f}"
        if age_s > LINK_WARN_S:
            age = _warn(age)
        rejected = str(state.setpoints_rejected)
        if state.setpoints_rejected:
            rejected = _warn(rejected)
        rows.append(
            f"| {vehicle_id} | {state.mode.value} | {failsafe} "
            f"| {battery} | {state.position_m[2]:.2f} | {speed_mps:.1f} "
            f"| {age} | {state.setpoints_received} | {rejected} |"
        )
    return "\n".join(rows)


def _warn(text: str) -> str:
    return f"**⚠ {text}**"


def world_markdown(world: World | None) -> str:
    """The scenario's world in words: its boxes, target and fence."""
    if world is None:
        return "_No world published yet._"
    lines = [f"**World** of {markdown_escape(world.mission_id) or '–'}"]
    for box in world.obstacles:
        size = [hi - lo for lo, hi in zip(box.min_m, box.max_m, strict=True)]
        centre = [(lo + hi) / 2.0 for lo, hi in zip(box.min_m, box.max_m, strict=True)]
        lines.append(
            f"box {markdown_escape(box.name) or '–'}: "
            f"{size[0]:.1f} × {size[1]:.1f} × {size[2]:.1f} m "
            f"at ({centre[0]:.1f}, {centre[1]:.1f})"
        )
    if world.target_m is not None:
        lines.append(f"target at ({world.target_m[0]:.1f}, {world.target_m[1]:.1f})")
    if world.mouse_id is not None:
        lines.append(f"mouse {markdown_escape(world.mouse_id)}")
    if world.geofence is not None:
        fence = world.geofence
        lines.append(
            f"fence r {fence.radius_m:.0f} m, "
            f"{fence.floor_m:.1f} to {fence.ceiling_m:.1f} m"
        )
    if len(lines) == 1:
        lines.append("_open sky: no boxes, no target_")
    return "  \n".join(lines)


# Plots ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PlotSpec:
    """One uPlot: its title and the stats fields it draws, with their labels."""

    title: str
    fields: tuple[tuple[str, str], ...]


PLOTS: tuple[PlotSpec, ...] = (
    PlotSpec(
        "Replan time (ms)", (("replan_ms", "replan"), ("deadline_ms", "deadline"))
    ),
    PlotSpec("ESS and samples", (("ess", "ESS"), ("num_samples", "samples"))),
    PlotSpec("Cost", (("state_cost", "cost"),)),
    PlotSpec("Deadline misses", (("deadline_misses", "misses"),)),
)
_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e")


class PlotHistory:
    """The planner stats of the last ``window_s``, one row per tick received.

    ``deadline_ms`` is the tick interval the planner aims at (``tick_interval_ms``
    is what it achieved): drawn flat under the replan time, it shows the margin.
    """

    def __init__(self, window_s: float = 180.0, deadline_ms: float = 1000.0 / 15.0):
        self.window_s = window_s
        self.deadline_ms = deadline_ms
        self._rows: deque[tuple[float, ...]] = deque()
        self._last_version = -1

    def add(self, stats: PlannerStats, version: int, wall_s: float) -> bool:
        """Append ``stats`` once per version; False if it was already in."""
        if version == self._last_version:
            return False
        self._last_version = version
        self._rows.append(
            (
                wall_s,
                stats.replan_ms,
                self.deadline_ms,
                stats.ess,
                float(stats.num_samples),
                stats.state_cost,
                float(stats.deadline_misses),
            )
        )
        while self._rows and self._rows[0][0] < wall_s - self.window_s:
            self._rows.popleft()
        return True

    def __len__(self) -> int:
        return len(self._rows)

    def columns(self) -> dict[str, np.ndarray]:
        """Every field as an array, oldest first; ``t`` in Unix seconds."""
        names = (
            "t",
            "replan_ms",
            "deadline_ms",
            "ess",
            "num_samples",
            "state_cost",
            "deadline_misses",
        )
        if not self._rows:
            return {name: np.zeros(0) for name in names}
        table = np.asarray(self._rows, dtype=np.float64)
        return {name: table[:, i] for i, name in enumerate(names)}


def _series(spec: PlotSpec) -> tuple[viser.uplot.Series, ...]:
    series: list[viser.uplot.Series] = [{"label": "time"}]
    for index, (_, label) in enumerate(spec.fields):
        series.append(
            {"label": label, "stroke": _COLORS[index % len(_COLORS)], "width": 1.5}
        )
    return tuple(series)


def _plot_data(
    spec: PlotSpec, columns: dict[str, np.ndarray]
) -> tuple[np.ndarray, ...]:
    return (columns["t"], *(columns[name] for name, _ in spec.fields))


# The panels ----------------------------------------------------------------------


class Panels:
    """The read-only folders on ``gui``, refreshed from snapshots.

    Args:
        gui: where they go (the server's GUI, or one client's).
        events: the event log's entries (shared by every page).
        history: planner stats over time (shared).
        plot_period_s: the plots are redrawn at most this often: each redraw sends
            the whole window to every page.
        text_period_s: the texts (stats, table) at most this often: a table whose
            link ages change at 15 Hz would re-render every page 15 times a
            second for digits nobody reads that fast.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        events: EventLog,
        history: PlotHistory,
        plot_period_s: float = 1.0,
        text_period_s: float = 0.25,
        order: float = 100.0,
    ) -> None:
        self._text_period_s = text_period_s
        self._last_text_s = -math.inf
        self._events = events
        self._history = history
        self._plot_period_s = plot_period_s
        self._last_plot_s = -math.inf
        self._events_version = -1
        self._world_version = -1
        with gui.add_folder("Planner", order=order):
            self.stats = gui.add_markdown("_Waiting for planner stats…_")
        with gui.add_folder("Vehicles", order=order + 1):
            self.vehicles = gui.add_markdown("_No vehicles heard yet._")
        with gui.add_folder("Plots", order=order + 2, expand_by_default=False):
            columns = history.columns()
            if len(columns["t"]) < 2:
                # uPlot keeps the broken scales of a plot made with no data: start
                # with two points of zeros, the stats' rows replace them
                now_s = time.time()
                columns = {name: np.zeros(2) for name in columns}
                columns["t"] = np.array([now_s - 1.0, now_s])
            self.plots = [
                gui.add_uplot(
                    _plot_data(spec, columns),
                    _series(spec),
                    title=spec.title,
                    scales={"x": {"time": True, "auto": True}, "y": {"auto": True}},
                    aspect=2.5,
                )
                for spec in PLOTS
            ]
        with gui.add_folder("World", order=order + 3):
            self.world = gui.add_markdown(world_markdown(None))
        with gui.add_folder("Event log", order=order + 4):
            self.log = gui.add_markdown(events.markdown())

    def refresh(self, snapshot: FleetSnapshot) -> None:
        """Redraw the texts that changed (at ``text_period_s``), the plots at
        ``plot_period_s``."""
        now = time.monotonic()
        if now - self._last_text_s >= self._text_period_s:
            self._last_text_s = now
            set_content(self.stats, stats_markdown(snapshot))
            set_content(self.vehicles, vehicles_markdown(snapshot))
        world = snapshot.world
        if world is not None and world.version != self._world_version:
            self._world_version = world.version
            set_content(self.world, world_markdown(world.message))
        if self._events.version != self._events_version:
            self._events_version = self._events.version
            set_content(self.log, self._events.markdown())
        if now - self._last_plot_s >= self._plot_period_s and len(self._history) >= 2:
            self._last_plot_s = now
            columns = self._history.columns()
            for spec, plot in zip(PLOTS, self.plots, strict=True):
                plot.data = _plot_data(spec, columns)


def set_content(handle: viser.GuiMarkdownHandle, content: str) -> None:
    if handle.content != content:
        handle.content = content

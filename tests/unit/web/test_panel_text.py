"""The panel's texts, without a Viser server."""

import math

from groundstation.protocol import Failsafe, FlightMode, PlannerStats, VehicleState
from web.fleet_view import FleetView
from web.panels import (
    PlotHistory,
    markdown_escape,
    stats_markdown,
    vehicles_markdown,
)
from web.scene import COLOR_FAILSAFE, COLOR_STALE, body_color, polyline_segments


def make_state(**overrides: object) -> VehicleState:
    fields: dict[str, object] = {
        "vehicle_id": "uav-01",
        "seq": 1,
        "stamp_s": 1.0e9,
        "position_m": (7.0, 0.0, 2.5),
        "velocity_mps": (0.0, 2.0, 0.0),
        "yaw_rad": 0.0,
        "armed": True,
        "mode": FlightMode.TRACKING,
        "battery_fraction": 0.87,
    }
    fields.update(overrides)
    return VehicleState(**fields)  # type: ignore[arg-type]


def test_vehicle_table_has_a_row_per_vehicle() -> None:
    fleet = FleetView(clock=lambda: 5.0)
    fleet.update_state(make_state())
    fleet.update_state(make_state(vehicle_id="uav-02", failsafe=Failsafe.GEOFENCE))

    table = vehicles_markdown(fleet.snapshot())

    lines = table.splitlines()
    assert len(lines) == 4
    assert "| uav-01 | tracking | – | 87% | 2.50 | 2.0 | 0.0 | 0 | 0 |" in lines
    assert "**⚠ geofence**" in lines[3]


def test_the_table_marks_a_low_battery_an_old_link_and_rejections() -> None:
    now = [0.0]
    fleet = FleetView(clock=lambda: now[0])
    fleet.update_state(make_state(battery_fraction=0.2, setpoints_rejected=3))
    now[0] = 1.5

    row = vehicles_markdown(fleet.snapshot()).splitlines()[2]

    assert "**⚠ 20%**" in row
    assert "**⚠ 1.5**" in row
    assert "**⚠ 3**" in row


def test_stats_text_shows_tick_replan_and_ess() -> None:
    fleet = FleetView(clock=lambda: 5.0)
    assert "Waiting" in stats_markdown(fleet.snapshot())
    fleet.update_stats(
        PlannerStats(
            seq=1,
            stamp_s=1.0e9,
            tick=321,
            mission_id="m-1",
            scenario="holding",
            vehicles=10,
            replan_ms=3.25,
            tick_interval_ms=66.7,
            ess=154.0,
            state_cost=12.0,
            num_samples=10_000,
            horizon_steps=15,
            deadline_misses=2,
            jitter_ms=0.4,
        )
    )

    text = stats_markdown(fleet.snapshot())

    assert "**Tick** 321" in text
    assert "3.25 ms" in text
    assert "**ESS** 154.0 of 10000" in text
    assert "**Deadline misses** 2" in text


def test_markdown_escape() -> None:
    assert markdown_escape("POST /api/v1/missions: 409 *busy_now*") == (
        r"POST /api/v1/missions: 409 \*busy\_now\*"
    )


def test_body_color_puts_link_then_failsafe_first() -> None:
    assert body_color(make_state(failsafe=Failsafe.GEOFENCE), 0.0, 2.0) == (
        COLOR_FAILSAFE
    )
    assert body_color(make_state(failsafe=Failsafe.GEOFENCE), 3.0, 2.0) == COLOR_STALE


def test_polyline_segments_shapes() -> None:
    assert polyline_segments([(0, 0, 0)]).shape == (1, 2, 3)
    segments = polyline_segments([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    assert segments.shape == (2, 2, 3)
    assert math.isclose(float(segments[1, 1, 1]), 1.0)


def _stats(tick: int, replan_ms: float) -> PlannerStats:
    return PlannerStats(
        seq=tick,
        stamp_s=1.0e9,
        tick=tick,
        mission_id="m-1",
        scenario="holding",
        vehicles=3,
        replan_ms=replan_ms,
        tick_interval_ms=66.7,
        ess=100.0,
        state_cost=1.0,
        num_samples=10_000,
        horizon_steps=15,
        deadline_misses=tick // 10,
        jitter_ms=0.1,
    )


def test_the_plot_history_keeps_its_window_and_one_row_per_version() -> None:
    history = PlotHistory(window_s=10.0)
    for tick in range(30):
        assert history.add(_stats(tick, 2.0 + tick), version=tick, wall_s=float(tick))
    assert not history.add(_stats(29, 99.0), version=29, wall_s=29.0)
    columns = history.columns()
    assert columns["t"].tolist() == [float(t) for t in range(19, 30)]
    assert columns["replan_ms"][-1] == 31.0
    assert set(columns["deadline_ms"].tolist()) == {1000.0 / 15.0}
    assert columns["deadline_misses"][-1] == 2.0

"""Latency is compensated once: the tick propagates each state over its own age
(at most ``MAX_STATE_AGE_S``) and hands the planner exactly that, nothing more."""

from typing import cast

import numpy as np

from groundstation.mission.lifecycle import Mission
from groundstation.mission.planning import InlineExecutor, Planner, PlannerSlot
from groundstation.mission.tick import MAX_STATE_AGE_S, Observed, PlanTick
from groundstation.planner.mppi import PlanOutput
from groundstation.protocol import FlightMode, VehicleState
from groundstation.scenarios import get_scenario


class SeeingPlanner:
    """Remembers the positions it was asked to plan from; commands zero."""

    config = get_scenario("holding").planner_config(0)
    num_vehicles = 2
    seen: np.ndarray | None = None

    def plan(
        self, positions_m: object, velocities_mps: object, num_samples: object = None
    ) -> PlanOutput:
        self.seen = np.array(positions_m)
        z = np.zeros((2, 2))
        return PlanOutput(z, np.zeros((2, 2, 2)), z, 1.0, 0.0, 0.0, 1, 1, 0)


def state(v: str, x: float) -> VehicleState:
    return VehicleState(
        seq=1, stamp_s=0.0, vehicle_id=v, position_m=(x, 0.0, 5.0),
        velocity_mps=(2.0, 1.0, 0.0), yaw_rad=0.0, armed=True,
        mode=FlightMode.TRACKING,
    )  # fmt: skip


def test_each_state_is_propagated_over_its_own_age_once() -> None:
    sc = get_scenario("holding")
    ids = ["uav-01", "uav-02"]
    mission = Mission("m-0000000001", sc, sc.default_params(2), ids, {}, sc.roles(ids))
    planner = SeeingPlanner()
    slot = PlannerSlot(InlineExecutor())
    tick = PlanTick(slot, lambda *a: cast(Planner, planner), lambda *a: None, 5.0)
    observed = {"uav-01": Observed(state("uav-01", 0.0), 0.1),
                "uav-02": Observed(state("uav-02", 10.0), 5.0)}  # fmt: skip
    assert tick.run(mission, 0, observed) is not None
    lead = np.array([0.1, MAX_STATE_AGE_S])[:, None] * np.array([2.0, 1.0])
    expected = np.array([[0.0, 0.0], [10.0, 0.0]]) + lead
    assert planner.seen is not None
    assert np.allclose(planner.seen, expected), planner.seen

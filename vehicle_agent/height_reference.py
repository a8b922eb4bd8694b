"""The reference height the agent's height loop follows, and its goal.

The planner (or a take-off, a hold, a landing) sets a *goal* height; the
*reference* moves towards it at most at a climb rate that depends on the flight
mode (the take-off climb, the landing descent, the flying slew limit), and slows
down as it arrives (a trapezoidal profile), so that the vehicle, lagging the ramp,
does not overshoot where the ramp stops. During a take-off the reference never
leads the measured height by more than ``takeoff_lead_m``; during a landing its
goal lies below the ground (``LANDING_GOAL_M``), so the ramp runs on into
touchdown.

Pure bookkeeping of two numbers, no I/O; the agent calls it under its lock.
"""

import math

from groundstation.protocol import FlightMode

LANDING_GOAL_M = -1.0
"""The goal of a landing descent [m]: below the ground, so it ends in touchdown."""


class HeightReference:
    """The goal height and the ramped reference height towards it [m]."""

    def __init__(
        self,
        *,
        takeoff_climb_mps: float,
        landing_descent_mps: float,
        max_climb_mps: float,
        decel_mps2: float,
        takeoff_lead_m: float,
    ) -> None:
        """
        Args:
            takeoff_climb_mps: climb rate of the take-off ramp [m/s].
            landing_descent_mps: descent rate of the landing ramp [m/s].
            max_climb_mps: slew limit of the reference while flying [m/s].
            decel_mps2: deceleration of the reference near its goal [m/s²].
            takeoff_lead_m: how far the take-off ramp may lead the vehicle [m].
        """
        self._takeoff_climb_mps = takeoff_climb_mps
        self._landing_descent_mps = landing_descent_mps
        self._max_climb_mps = max_climb_mps
        self._decel_mps2 = decel_mps2
        self._takeoff_lead_m = takeoff_lead_m
        self._goal_m = 0.0
        self._ref_m = 0.0

    @property
    def goal_m(self) -> float:
        """Where the reference is going [m]."""
        return self._goal_m

    @property
    def ref_m(self) -> float:
        """The reference the height loop follows now [m]."""
        return self._ref_m

    @property
    def target_height_m(self) -> float:
        """The goal as published (``VehicleState.target_height_m``): never below 0."""
        return max(self._goal_m, 0.0)

    @property
    def ramp_done(self) -> bool:
        """The reference has arrived at its goal."""
        return self._ref_m == self._goal_m

    def reached_ground(self, touchdown_height_m: float) -> bool:
        """The reference is down at the ground (at or below ``touchdown_height_m``)."""
        return self._ref_m <= touchdown_height_m

    def set_goal(self, height_m: float) -> None:
        """Move the goal; the reference ramps there from where it is."""
        self._goal_m = height_m

    def reset_to(self, height_m: float) -> None:
        """Put the reference at ``height_m`` at once (the vehicle's height, when the
        agent does not fly the height loop; an autopilot's take-off goal)."""
        self._ref_m = height_m

    def begin_descent(self, height_m: float) -> None:
        """Start a landing from ``height_m``: the reference no higher than the
        vehicle, the goal below the ground."""
        self._ref_m = min(self._ref_m, height_m)
        self._goal_m = LANDING_GOAL_M

    def step(self, mode: FlightMode, measured_height_m: float, dt_s: float) -> float:
        """Move the reference towards its goal for one tick.

        Args:
            mode: the flight mode, which picks the climb limit (TAKEOFF, LANDING,
                anything else) and the take-off lead limit.
            measured_height_m: the vehicle's height now [m].
            dt_s: the tick's length [s].

        Returns:
            The reference's rate over this tick [m/s]; 0 for a zero ``dt_s``.
        """
        if mode is FlightMode.TAKEOFF:
            climb_limit_mps = self._takeoff_climb_mps
        elif mode is FlightMode.LANDING:
            climb_limit_mps = self._landing_descent_mps
        else:
            climb_limit_mps = self._max_climb_mps
        remaining_m = abs(self._goal_m - self._ref_m)
        braking_mps = math.sqrt(2.0 * self._decel_mps2 * remaining_m)
        max_step_m = min(climb_limit_mps, braking_mps) * dt_s
        step_m = min(max(self._goal_m - self._ref_m, -max_step_m), max_step_m)
        self._ref_m += step_m
        if mode is FlightMode.TAKEOFF:
            # Lift-off lags the thrust slew: let the ramp lead the vehicle by no
            # more than takeoff_lead_m, or the lag winds up into an overshoot.
            lead_limit_m = measured_height_m + self._takeoff_lead_m
            if self._ref_m > lead_limit_m:
                step_m -= self._ref_m - lead_limit_m
                self._ref_m = lead_limit_m
        if mode is FlightMode.LANDING:
            self._ref_m = max(self._ref_m, LANDING_GOAL_M)
        return step_m / dt_s if dt_s > 0.0 else 0.0

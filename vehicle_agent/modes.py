"""The agent's flight modes grouped by what they mean for the loop and commands."""

from groundstation.protocol import FlightMode

ON_GROUND = frozenset({FlightMode.DISARMED, FlightMode.LANDED, FlightMode.CRASHED})
FLYING = frozenset({FlightMode.HOVER, FlightMode.TRACKING, FlightMode.HOLD})
"""Modes in which the planner's failsafes (stale, link, planner, fence) apply."""
AIRBORNE = FLYING | {FlightMode.TAKEOFF, FlightMode.LANDING, FlightMode.RETURNING}
AUTOPILOT_MANOEUVRES = frozenset(
    {FlightMode.TAKEOFF, FlightMode.LANDING, FlightMode.RETURNING}
)
"""Modes that an autopilot flies by itself once the agent started them."""
AGENT_AUTOPILOT_MODES = frozenset({"GUIDED", "LAND", "RTL"})
"""The autopilot modes the agent asks for; any other, in the air, is the pilot's."""

"""The vehicle agent: one process (or thread) per vehicle that flies it for the planner.

A 50 Hz loop reads the backend's state, runs the failsafe state machine and the
mode logic, turns the planner's velocity-height setpoint into attitude and throttle
with the velocity-height PID, and publishes the vehicle's state and events over
Zenoh (docs/architecture.md, "Failsafes").

Imports nothing of the ground station but ``groundstation.protocol``; only
``vehicle_agent.bus`` imports zenoh and only ``vehicle_agent.backends.sim`` imports
the simulator, so ``import vehicle_agent.agent`` stays light.
"""

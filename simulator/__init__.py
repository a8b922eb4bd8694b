"""Simulated Pelican quadrotors: the model of De Nardi et al. as packaged in QRSim.

Public interface::

    from simulator import PelicanSwarm, PelicanParams, AttitudeCommand, VehicleTruth
    swarm = PelicanSwarm(num_vehicles=3, seed=0)
    swarm.reset_vehicle(0, position_enu_m=(0.0, 0.0, 0.0), yaw_enu_rad=0.0)
    swarm.set_command(0, AttitudeCommand(throttle=0.7))
    swarm.step(0.02)
    swarm.truth(0).position_enu_m      # the truth, for tests and the UI
    swarm.sensed(0).position_enu_m     # what the autopilot believes: the agent's view
    swarm.drain_events()               # crashes and empty batteries

``PelicanSwarm(..., config=SimConfig())`` flies in the spec's world: wind shear and
turbulence, noisy sensors and an estimator, a battery that runs down, collisions.
Without a config (or with ``SimConfig.ideal()``) all of that is off.

Everything crossing this boundary is SI and ENU, except the attitude command and
the roll/pitch/body-rate readings, which keep the model's aviation convention (see
:class:`AttitudeCommand` and :mod:`simulator.frames`).

This package imports nothing of the project (groundstation, vehicle_agent, web).
"""

from simulator.config import (
    BatteryConfig,
    Box,
    SensorConfig,
    SimConfig,
    WindConfig,
    WorldConfig,
)
from simulator.dynamics import PelicanSwarm
from simulator.events import BatteryDepleted, CrashCause, SimEvent, VehicleCrashed
from simulator.params import PelicanParams
from simulator.vehicle import AttitudeCommand, SensedState, SensorReadings, VehicleTruth

__all__ = [
    "AttitudeCommand",
    "BatteryConfig",
    "BatteryDepleted",
    "Box",
    "CrashCause",
    "PelicanParams",
    "PelicanSwarm",
    "SensedState",
    "SensorConfig",
    "SensorReadings",
    "SimConfig",
    "SimEvent",
    "VehicleCrashed",
    "VehicleTruth",
    "WindConfig",
    "WorldConfig",
]

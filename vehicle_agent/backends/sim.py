"""The simulator backend: agents flying vehicles of one in-process PelicanSwarm.

``SimWorld`` owns one ``simulator.PelicanSwarm`` for all the vehicles of a process
(one for ``vehicle-agent --id``, N for ``--swarm N``) and advances it by the loop's
time step, multiplied by ``time_scale`` (above 1 in tests that want faster than real
time). ``SimBackend`` is a ``VehicleBackend`` view onto one of its vehicles.

The only module of the agent that imports ``simulator``; the conversion between the
agent's ``AttitudeCommand`` and the simulator's (the same convention, different
classes) happens here. The agent flies on the simulator's sensed state (noisy
sensors and GPS in the realistic world), with its battery and position validity.

Both control interfaces work: ``attitude`` hands the agent's attitude commands to
the model; ``velocity`` stands in for a flight controller's velocity loop with a
velocity-height PID of its own (the climb rate integrated into a reference
height), so the agent's velocity path can be flown without an autopilot. A
simulated vehicle has no autopilot modes: the agent arms, takes off and lands it
itself (``autopilot`` is None).
"""

import dataclasses
import logging
import math
import threading
import zlib
from collections.abc import Sequence

import numpy as np

import simulator
from vehicle_agent.backends.base import Autopilot
from vehicle_agent.control import ControlTarget, VelocityHeightPid
from vehicle_agent.vehicle import (
    MOTORS_OFF,
    AttitudeCommand,
    ControlCommand,
    ControlInterface,
    VehicleReading,
    VelocityCommand,
)

_log = logging.getLogger(__name__)


def vehicle_key(vehicle_id: str) -> int:
    """A stable key in [0, 2**32) naming a vehicle's random streams."""
    return zlib.crc32(vehicle_id.encode())


class SimWorld:
    """One simulated swarm shared by the agents of a process.

    Args:
        start_enu_m: each vehicle's start (east, north) [m]; the count of vehicles.
        yaws_enu_rad: each vehicle's start heading [rad]; 0 (east) if empty.
        seed: seed of the simulated world (wind, GPS common-mode error): agents
            in separate processes that share it fly in the same world.
        vehicle_ids: names of the vehicles; each one's own random streams
            (process noise, turbulence, receiver noise) are keyed by its id, so a
            vehicle flies the same whichever process or swarm it is part of.
        process_noise: the spec's process noise on (True) or off.
        rate_hz: the simulator's internal step rate [Hz].
        time_scale: simulated seconds per loop second (1 is real time).
        realistic: the simulator's full world (wind, turbulence, noisy sensors
            with GPS, battery, collisions); False flies the ideal model.
        battery_initial: the battery's charge at start, 0..1 (realistic world).
        start_heights_m: each vehicle's start height [m]; above 0 it starts
            hovering there (an agent restarted next to a flying vehicle).
        wind_speed_mps: mean wind at 6 m in the realistic world [m/s]; None:
            the simulator's default.
    """

    def __init__(
        self,
        start_enu_m: Sequence[tuple[float, float]],
        yaws_enu_rad: Sequence[float] = (),
        *,
        seed: int = 0,
        vehicle_ids: Sequence[str] = (),
        process_noise: bool = True,
        rate_hz: float = 200.0,
        time_scale: float = 1.0,
        realistic: bool = False,
        battery_initial: float = 1.0,
        start_heights_m: Sequence[float] = (),
        wind_speed_mps: float | None = None,
    ) -> None:
        if not start_enu_m:
            raise ValueError("a world needs at least one vehicle")
        if yaws_enu_rad and len(yaws_enu_rad) != len(start_enu_m):
            raise ValueError("one yaw per vehicle, or none")
        if vehicle_ids and len(vehicle_ids) != len(start_enu_m):
            raise ValueError("one vehicle id per vehicle, or none")
        if not time_scale > 0.0:
            raise ValueError("time_scale must be > 0")
        if not 0.0 <= battery_initial <= 1.0:
            raise ValueError("battery_initial must be in [0, 1]")
        if start_heights_m and len(start_heights_m) != len(start_enu_m):
            raise ValueError("one start height per vehicle, or none")
        config = simulator.SimConfig() if realistic else simulator.SimConfig.ideal()
        if realistic:
            config = dataclasses.replace(
                config,
                battery=dataclasses.replace(
                    config.battery, initial_fraction=battery_initial
                ),
            )
            if wind_speed_mps is not None:
                config = dataclasses.replace(
                    config,
                    wind=dataclasses.replace(
                        config.wind, speed_at_6m_mps=wind_speed_mps
                    ),
                )
        self.time_scale = time_scale
        self._lock = threading.Lock()
        self._swarm = simulator.PelicanSwarm(
            num_vehicles=len(start_enu_m),
            params=simulator.PelicanParams(),
            rate_hz=rate_hz,
            seed=seed,
            vehicle_keys=[vehicle_key(v) for v in vehicle_ids] if vehicle_ids else None,
            process_noise=process_noise,
            config=config,
        )
        for index, (east, north) in enumerate(start_enu_m):
            yaw = yaws_enu_rad[index] if yaws_enu_rad else 0.0
            up = start_heights_m[index] if start_heights_m else 0.0
            self._swarm.reset_vehicle(
                index, position_enu_m=(east, north, up), yaw_enu_rad=yaw
            )
        # Commands are collected and applied together at the next step, and the
        # readings built for all vehicles at once after it: per-vehicle calls
        # into the swarm cost more than the agents' own logic at 100 vehicles.
        self._commands = np.array(
            [self._swarm.command(i).as_tuple() for i in range(len(start_enu_m))],
            dtype=np.float64,
        )
        self._readings: list[VehicleReading] | None = None

    @property
    def num_vehicles(self) -> int:
        return self._swarm.num_vehicles

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        with self._lock:
            return self._swarm.time_s

    def crashed_count(self) -> int:
        """Vehicles that crashed (into another, an obstacle or the ground)."""
        with self._lock:
            return int(self._swarm.crashed().sum())

    def advance(self, loop_dt_s: float) -> None:
        """Apply the commands sent since the last step, then step the swarm by
        ``loop_dt_s * time_scale`` simulated seconds."""
        with self._lock:
            self._swarm.set_commands(self._commands)
            self._swarm.step(loop_dt_s * self.time_scale)
            self._readings = None

    def backend(
        self, index: int, interface: ControlInterface = ControlInterface.ATTITUDE
    ) -> "SimBackend":
        """The backend of vehicle ``index``, taking ``interface``'s commands."""
        if not 0 <= index < self.num_vehicles:
            raise IndexError(f"no vehicle {index} in a world of {self.num_vehicles}")
        return SimBackend(self, index, interface)

    def read(self, index: int) -> VehicleReading:
        """Vehicle ``index``'s sensed state after the last step."""
        with self._lock:
            readings = self._readings
            if readings is None:
                readings = self._readings = self._read_all()
            return readings[index]

    def _read_all(self) -> list[VehicleReading]:
        sw = self._swarm
        positions = sw.sensed_positions_enu_m().tolist()
        velocities = sw.sensed_velocities_enu_mps().tolist()
        yaws = sw.sensed_yaws_enu_rad().tolist()
        attitudes = sw.sensed_attitudes_rad().tolist()
        grounded = sw.on_ground().tolist()
        batteries = sw.battery_fractions().tolist()
        valid = sw.positions_valid().tolist()
        return [
            VehicleReading(
                position_enu_m=(p[0], p[1], p[2]),
                velocity_enu_mps=(v[0], v[1], v[2]),
                yaw_enu_rad=yaw,
                roll_rad=att[0],
                pitch_rad=att[1],
                on_ground=ground,
                battery_fraction=battery,
                position_valid=ok,
            )
            for p, v, yaw, att, ground, battery, ok in zip(
                positions,
                velocities,
                yaws,
                attitudes,
                grounded,
                batteries,
                valid,
                strict=True,
            )
        ]

    def send(self, index: int, command: AttitudeCommand) -> None:
        """Fly ``command`` from the next step on (a non-finite one is refused and
        the previous command kept: one agent's bug must not stop the world)."""
        values = (
            command.pitch_rad,
            command.roll_rad,
            command.throttle,
            command.yaw_rate_rad_s,
        )
        if not all(math.isfinite(v) for v in values):
            _log.error("vehicle %d: non-finite command %s refused", index, command)
            return
        with self._lock:
            self._commands[index] = values


class SimBackend:
    """A ``VehicleBackend`` onto vehicle ``index`` of a ``SimWorld``.

    Args:
        world: the simulated world.
        index: the vehicle's index in it.
        interface: the command ``send`` takes; with ``VELOCITY`` a
            velocity-height PID of the backend's own flies the velocity targets.
    """

    def __init__(
        self,
        world: SimWorld,
        index: int,
        interface: ControlInterface = ControlInterface.ATTITUDE,
    ) -> None:
        self.world = world
        self.index = index
        self._interface = interface
        self._velocity_loop = VelocityHeightPid()
        self._height_ref_m: float | None = None
        self._last_time_s: float | None = None

    @property
    def interface(self) -> ControlInterface:
        return self._interface

    @property
    def autopilot(self) -> Autopilot | None:
        return None

    def read(self) -> VehicleReading:
        return self.world.read(self.index)

    def send(self, command: ControlCommand | None) -> None:
        if command is None:
            return
        if isinstance(command, VelocityCommand):
            command = self._fly_velocity(command)
        else:
            self._height_ref_m = None
        self.world.send(self.index, command)

    def _fly_velocity(self, command: VelocityCommand) -> AttitudeCommand:
        """The stand-in autopilot's velocity loop: velocity target in, attitude out."""
        reading = self.read()
        now_s = self.world.time_s
        dt_s = 0.0 if self._last_time_s is None else now_s - self._last_time_s
        self._last_time_s = now_s
        if reading.on_ground and command.velocity_enu_mps[2] <= 0.0:
            self._height_ref_m = None
            self._velocity_loop.reset()
            return MOTORS_OFF
        if self._height_ref_m is None:
            self._height_ref_m = reading.height_m
        climb_mps = command.velocity_enu_mps[2]
        if math.isfinite(climb_mps):
            self._height_ref_m += climb_mps * dt_s
        yaw = command.yaw_enu_rad
        target = ControlTarget(
            velocity_enu_mps=command.velocity_enu_mps[:2],
            height_m=self._height_ref_m,
            yaw_enu_rad=reading.yaw_enu_rad if yaw is None else yaw,
            climb_rate_mps=climb_mps if math.isfinite(climb_mps) else 0.0,
        )
        return self._velocity_loop.step(reading, target, dt_s)

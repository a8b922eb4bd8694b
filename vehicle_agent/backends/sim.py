"""The simulator backend: agents flying vehicles of one in-process PelicanSwarm.

``SimWorld`` owns one ``simulator.PelicanSwarm`` for all the vehicles of a process
(one for ``vehicle-agent --id``, N for ``--swarm N``) and advances it by the loop's
time step, multiplied by ``time_scale`` (above 1 in tests that want faster than real
time). ``SimBackend`` is a ``VehicleBackend`` view onto one of its vehicles.

The only module of the agent that imports ``simulator``; the conversion between the
agent's ``AttitudeCommand`` and the simulator's (the same convention, different
classes) happens here. When the simulator offers noisy sensors (``sensed``), the
agent flies on them; until then on the truth.
"""

import threading
import zlib
from collections.abc import Sequence

import simulator
from vehicle_agent.vehicle import AttitudeCommand, VehicleReading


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
    ) -> None:
        if not start_enu_m:
            raise ValueError("a world needs at least one vehicle")
        if yaws_enu_rad and len(yaws_enu_rad) != len(start_enu_m):
            raise ValueError("one yaw per vehicle, or none")
        if vehicle_ids and len(vehicle_ids) != len(start_enu_m):
            raise ValueError("one vehicle id per vehicle, or none")
        if not time_scale > 0.0:
            raise ValueError("time_scale must be > 0")
        self.time_scale = time_scale
        self._lock = threading.Lock()
        self._swarm = simulator.PelicanSwarm(
            num_vehicles=len(start_enu_m),
            params=simulator.PelicanParams(),
            rate_hz=rate_hz,
            seed=seed,
            vehicle_keys=[vehicle_key(v) for v in vehicle_ids] if vehicle_ids else None,
            process_noise=process_noise,
            config=simulator.SimConfig() if realistic else simulator.SimConfig.ideal(),
        )
        for index, (east, north) in enumerate(start_enu_m):
            yaw = yaws_enu_rad[index] if yaws_enu_rad else 0.0
            self._swarm.reset_vehicle(
                index, position_enu_m=(east, north, 0.0), yaw_enu_rad=yaw
            )

    @property
    def num_vehicles(self) -> int:
        return self._swarm.num_vehicles

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        with self._lock:
            return self._swarm.time_s

    def advance(self, loop_dt_s: float) -> None:
        """Step the swarm by ``loop_dt_s * time_scale`` simulated seconds."""
        with self._lock:
            self._swarm.step(loop_dt_s * self.time_scale)

    def backend(self, index: int) -> "SimBackend":
        """The backend of vehicle ``index``."""
        if not 0 <= index < self.num_vehicles:
            raise IndexError(f"no vehicle {index} in a world of {self.num_vehicles}")
        return SimBackend(self, index)

    def read(self, index: int) -> VehicleReading:
        with self._lock:
            sensed = getattr(self._swarm, "sensed", None)
            truth = self._swarm.truth(index)
            source = sensed(index) if callable(sensed) else truth
        position = source.position_enu_m
        velocity = source.velocity_enu_mps
        return VehicleReading(
            position_enu_m=(float(position[0]), float(position[1]), float(position[2])),
            velocity_enu_mps=(
                float(velocity[0]),
                float(velocity[1]),
                float(velocity[2]),
            ),
            yaw_enu_rad=float(source.yaw_enu_rad),
            roll_rad=float(source.roll_rad),
            pitch_rad=float(source.pitch_rad),
            on_ground=bool(truth.on_ground),
        )

    def send(self, index: int, command: AttitudeCommand) -> None:
        with self._lock:
            self._swarm.set_command(
                index,
                simulator.AttitudeCommand(
                    pitch_rad=command.pitch_rad,
                    roll_rad=command.roll_rad,
                    throttle=command.throttle,
                    yaw_rate_rad_s=command.yaw_rate_rad_s,
                ),
            )


class SimBackend:
    """A ``VehicleBackend`` onto vehicle ``index`` of a ``SimWorld``."""

    def __init__(self, world: SimWorld, index: int) -> None:
        self.world = world
        self.index = index

    def read(self) -> VehicleReading:
        return self.world.read(self.index)

    def send(self, command: AttitudeCommand) -> None:
        self.world.send(self.index, command)

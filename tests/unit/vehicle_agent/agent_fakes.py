"""Fakes for the agent's seams: a recording link and a scripted backend."""

from dataclasses import dataclass, field, replace

from groundstation.protocol import Event, EventKind, Setpoint, VehicleState
from groundstation.protocol.inbox import Received
from vehicle_agent.clock import ManualClock
from vehicle_agent.vehicle import AttitudeCommand, VehicleReading


@dataclass
class FakeLink:
    """An in-memory AgentLink: the test offers setpoints, reads what was published."""

    clock: ManualClock
    latest: Received[Setpoint] | None = None
    decode_rejections: int = 0
    planner_lost_at_s: float | None = None
    states: list[VehicleState] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)

    def offer(self, setpoint: Setpoint) -> None:
        self.latest = Received(setpoint, self.clock.monotonic_s())

    def latest_setpoint(self) -> Received[Setpoint] | None:
        return self.latest

    def setpoint_decode_rejections(self) -> int:
        return self.decode_rejections

    def planner_lost_since_s(self) -> float | None:
        return self.planner_lost_at_s

    def publish_state(self, state: VehicleState) -> None:
        self.states.append(state)

    def publish_event(self, event: Event) -> None:
        self.events.append(event)

    def failsafe_events(self, kind: EventKind) -> list[str]:
        return [str(e.failsafe) for e in self.events if e.kind is kind]


@dataclass
class FakeBackend:
    """A backend whose reading the test sets; records every command sent."""

    reading: VehicleReading = field(
        default_factory=lambda: VehicleReading(
            position_enu_m=(0.0, 0.0, 0.0),
            velocity_enu_mps=(0.0, 0.0, 0.0),
            yaw_enu_rad=0.0,
            on_ground=True,
        )
    )
    sent: list[AttitudeCommand] = field(default_factory=list)

    def read(self) -> VehicleReading:
        return self.reading

    def send(self, command: AttitudeCommand) -> None:
        self.sent.append(command)

    def place(self, east: float, north: float, up: float) -> None:
        self.reading = replace(
            self.reading, position_enu_m=(east, north, up), on_ground=up <= 0.0
        )


def setpoint(
    vehicle_id: str = "uav-01",
    velocity_mps: tuple[float, float] = (1.0, 0.0),
    height_m: float = 3.0,
    seq: int = 1,
    ttl_s: float = 0.5,
    heading_rad: float | None = None,
) -> Setpoint:
    return Setpoint(
        seq=seq,
        stamp_s=1.7e9,
        vehicle_id=vehicle_id,
        mission_id="m1",
        velocity_mps=velocity_mps,
        height_m=height_m,
        heading_rad=heading_rad,
        ttl_s=ttl_s,
    )

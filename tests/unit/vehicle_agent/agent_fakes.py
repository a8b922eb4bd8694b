"""Fakes for the agent's seams: a recording link and a scripted backend."""

from dataclasses import dataclass, field, replace

import msgspec

from groundstation.protocol import Event, EventKind, Setpoint, VehicleState
from groundstation.protocol.inbox import Received
from groundstation.protocol.messages import Geofence
from vehicle_agent.backends.base import Autopilot, CommandResult
from vehicle_agent.clock import ManualClock
from vehicle_agent.vehicle import (
    ControlCommand,
    ControlInterface,
    VehicleReading,
)


@dataclass
class FakeLink:
    """An in-memory AgentLink: the test offers setpoints, reads what was published.

    ``offer`` stands for a live planner: it stamps the setpoint with the clock's
    wall time and the next sequence number, so that the stream is current;
    ``offer_as_is`` delivers a setpoint exactly as given (a replay, a stale one).
    """

    clock: ManualClock
    latest: Received[Setpoint] | None = None
    decode_rejections: int = 0
    planner_lost_at_s: float | None = None
    geofence: Geofence | None = None
    others: frozenset[str] = frozenset()
    states: list[VehicleState] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    next_seq: int = 1

    def offer(self, setpoint: Setpoint) -> None:
        live = msgspec.structs.replace(
            setpoint, seq=self.next_seq, stamp_s=self.clock.wall_s()
        )
        self.next_seq += 1
        self.offer_as_is(live)

    def offer_as_is(self, setpoint: Setpoint) -> None:
        self.latest = Received(setpoint, self.clock.monotonic_s())

    def mission_geofence(self) -> Geofence | None:
        return self.geofence

    def other_instances(self) -> frozenset[str]:
        return self.others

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
    sent: list[ControlCommand | None] = field(default_factory=list)
    interface: ControlInterface = ControlInterface.ATTITUDE
    autopilot: Autopilot | None = None

    def read(self) -> VehicleReading:
        return self.reading

    def send(self, command: ControlCommand | None) -> None:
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


@dataclass
class FakeAutopilot:
    """An autopilot that answers as told and records the manoeuvres asked of it."""

    calls: list[str] = field(default_factory=list)
    refuse: dict[str, str] = field(default_factory=dict)
    """Manoeuvre name -> the reason it is refused with."""
    in_control: list[bool] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    fences: list[tuple[float, float]] = field(default_factory=list)
    """The autopilot fences set: (radius around home, ceiling) [m]."""
    """STATUSTEXTs the agent takes at its next tick."""
    """What the agent reported every tick (``report_in_control``)."""

    def _answer(self, name: str) -> CommandResult:
        self.calls.append(name)
        if name in self.refuse:
            return CommandResult(False, f"{name}: FAILED: {self.refuse[name]}")
        return CommandResult(True, f"{name}: ACCEPTED")

    def arm(self) -> CommandResult:
        return self._answer("arm")

    def disarm(self) -> CommandResult:
        return self._answer("disarm")

    def takeoff(self, height_m: float) -> CommandResult:
        return self._answer("takeoff")

    def land(self) -> CommandResult:
        return self._answer("land")

    def return_to_launch(self) -> CommandResult:
        return self._answer("rtl")

    def kill(self) -> CommandResult:
        return self._answer("kill")

    def report_in_control(self, in_control: bool) -> None:
        self.in_control.append(in_control)

    def set_fence(self, radius_m: float, ceiling_m: float) -> CommandResult:
        self.fences.append((radius_m, ceiling_m))
        return self._answer("fence")

    def take_status_texts(self) -> list[str]:
        texts, self.texts = self.texts, []
        return texts

    def guided(self) -> CommandResult:
        return self._answer("guided")


def autopilot_reading(
    up_m: float = 0.0,
    armed: bool = False,
    mode: str = "GUIDED",
    **overrides: object,
) -> VehicleReading:
    """What a MAVLink backend reads of an ArduCopter."""
    base = VehicleReading(
        position_enu_m=(0.0, 0.0, up_m),
        velocity_enu_mps=(0.0, 0.0, 0.0),
        yaw_enu_rad=0.0,
        on_ground=up_m <= 0.05,
        battery_fraction=0.9,
        armed=armed,
        autopilot_mode=mode,
    )
    return replace(base, **overrides)  # type: ignore[arg-type]

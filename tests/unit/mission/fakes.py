"""An in-memory MissionBus: agents that obey commands instantly, for unit tests."""

import threading
import time

from groundstation.mission.registry import VehicleRegistry
from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    FlightMode,
    Keys,
    Message,
    VehicleState,
)
from groundstation.protocol.inbox import Received


class FakeBus:
    def __init__(self, vehicles: list[str], clock) -> None:
        self.keys = Keys()
        self._clock = clock
        self.alive = list(vehicles)
        self.positions = {v: [3.0 * i, 0.0, 0.0] for i, v in enumerate(vehicles)}
        self.modes = dict.fromkeys(vehicles, FlightMode.LANDED)
        self.heights: dict[str, float] = {}
        self.published: list[tuple[str, Message]] = []
        self.commands: list[Command] = []
        self.refuse: set[str] = set()
        self.unanswered = 0
        """The next this many command queries get no reply (CommandError)."""
        self.position_invalid: set[str] = set()
        self.registry = VehicleRegistry(clock=clock.now_s)
        self._lock = threading.Lock()
        self.event_log: list[Event] = []
        self.lost: dict[str, float] = {}
        self.event_listeners: list = []

    def alive_vehicles(self) -> list[str]:
        return sorted(self.alive)

    def lost_vehicles(self) -> dict[str, float]:
        return dict(self.lost)

    def latest_states(self) -> dict[str, Received[VehicleState]]:
        now = self._clock.now_s()
        out = {}
        for v in self.alive:
            p = self.positions[v]
            out[v] = Received(
                VehicleState(
                    seq=1,
                    stamp_s=time.time(),
                    vehicle_id=v,
                    position_m=(p[0], p[1], p[2]),
                    velocity_mps=(0.0, 0.0, 0.0),
                    yaw_rad=0.0,
                    armed=self.modes[v] != FlightMode.LANDED,
                    mode=self.modes[v],
                    position_valid=v not in self.position_invalid,
                ),
                now,
            )
        return out

    def put(self, key: str, message: Message) -> None:
        with self._lock:
            self.published.append((key, message))

    def send_command(self, command: Command, timeout_s: float = 2.0) -> CommandReply:
        with self._lock:
            self.commands.append(command)
            lost = self.unanswered > 0
            self.unanswered -= int(lost)
        if lost:
            from groundstation.bus import CommandError

            raise CommandError(f"no reply within {timeout_s:.1f} s")
        v = command.vehicle_id
        accepted = v not in self.refuse
        if accepted and command.kind == CommandKind.TAKEOFF:
            assert command.height_m is not None
            self.positions[v][2] = command.height_m
            self.modes[v] = FlightMode.HOVER
        elif accepted and command.kind == CommandKind.LAND:
            self.positions[v][2] = 0.0
            self.modes[v] = FlightMode.LANDED
        return CommandReply(
            seq=1,
            stamp_s=time.time(),
            vehicle_id=v,
            kind=command.kind,
            accepted=accepted,
            reason="" if accepted else "refused",
            mode=self.modes[v],
        )

    def events(self) -> list[Event]:
        return list(self.event_log)

    def add_event_listener(self, listener) -> None:
        self.event_listeners.append(listener)

    def emit(self, event: Event) -> None:
        """An agent's event, as the bus would deliver it."""
        self.event_log.append(event)
        for listener in self.event_listeners:
            listener(event)

    def keys_published(self, prefix: str) -> list[Message]:
        with self._lock:
            return [m for k, m in self.published if k.startswith(prefix)]

"""MAVLink routing between one vehicle's clients, as ArduPilot routes between ports.

ArduPilot (``libraries/GCS_MAVLink/MAVLink_routing.cpp``) forwards what one
port receives to its other ports, so that a ground station on the radio and a
companion computer on TELEM2 see each other. The SITL imitates the rules its
clients can tell apart:

- every message teaches a route: its sender (system, component) is reachable on
  the channel it came in on (never the vehicle itself; at most ``MAX_ROUTES``,
  as ArduPilot's table);
- a HEARTBEAT goes on to every other channel that has not itself carried that
  sender (so a new ground station learns of the others before it says anything);
- RADIO_STATUS and RADIO, a telemetry radio's own reports, go nowhere;
- a message with no target, or target system 0, goes on to every other channel
  that has taught a route;
- a message addressed to another system, or to a component of this one that a
  route leads to, goes on only to the channels with a route to its target.

Whether the vehicle acts on a message itself is the endpoint's question
(:meth:`~simulator.sitl.endpoint.VehicleEndpoint.handle`). Pure: channels are
whatever the endpoint keys them by.

Leaf module: stdlib only.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["MAX_ROUTES", "NOT_ROUTED", "Routes"]

MAX_ROUTES = 20
"""Routes kept per vehicle (ArduPilot's ``MAVLINK_MAX_ROUTES``); later senders
are not learnt."""
NOT_ROUTED = frozenset({109, 166})
"""RADIO_STATUS (109) and RADIO (166): a radio's reports about its own link."""
HEARTBEAT = 0
"""HEARTBEAT's message id."""

C = TypeVar("C", bound=Hashable)


@dataclass(frozen=True)
class _Route(Generic[C]):
    system: int
    component: int
    channel: C


class Routes(Generic[C]):
    """The senders each channel has carried, and where a message goes on to.

    Args:
        system_id: the vehicle's own system id.
        component_id: the vehicle's own component id.
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        self._own = (system_id, component_id)
        self._routes: list[_Route[C]] = []

    def __len__(self) -> int:
        return len(self._routes)

    def learn(self, channel: C, system: int, component: int) -> None:
        """``system``/``component`` is reachable on ``channel``."""
        if system == 0 or (system, component) == self._own:
            return
        route = _Route(system, component, channel)
        if route in self._routes or len(self._routes) >= MAX_ROUTES:
            return
        self._routes.append(route)

    def forget(self, channel: C) -> None:
        """``channel`` has gone: no route leads there any more."""
        self._routes = [r for r in self._routes if r.channel != channel]

    def destinations(
        self,
        incoming: C,
        channels: Iterable[C],
        msg_id: int,
        source: tuple[int, int],
        target: tuple[int, int] | None,
    ) -> list[C]:
        """The channels a message received on ``incoming`` goes on to.

        Args:
            incoming: the channel it came in on (it never goes back there).
            channels: every connected channel.
            msg_id: its MAVLink message id.
            source: its sender's (system, component).
            target: its (target_system, target_component), None where it has
                no target field (a missing component is 0).
        """
        if msg_id in NOT_ROUTED:
            return []
        if msg_id == HEARTBEAT:
            carried = {
                r.channel for r in self._routes if (r.system, r.component) == source
            }
            return [c for c in channels if c != incoming and c not in carried]
        system, component = (0, 0) if target is None else target
        out: list[C] = []
        for route in self._routes:
            if route.channel == incoming or route.channel in out:
                continue
            if system == 0 or (
                system == route.system
                and (component == 0 or component == route.component)
            ):
                out.append(route.channel)
        return out

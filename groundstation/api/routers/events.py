"""The live stream: mission events and vehicle telemetry as Server-Sent Events.

``GET /api/v1/events``: every journal entry (agents' events, mission phases, command
results, API actions) as an event of its kind with its sequence number as the
event id, so that a reconnecting client (``Last-Event-ID``) misses nothing still in
the journal; and, ``telemetry_hz`` times a second, a ``telemetry`` event with every
vehicle's latest state. A ``missed`` event says how many entries a slow client lost.
At most ``GS_API_MAX_EVENT_STREAMS`` streams are open at once (each polls in the
planner's process); one more gets a 503 problem with ``Retry-After``.
"""

import asyncio
import threading
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import APIRouter, Depends, Header, HTTPException, Query, Request
from fastapi.sse import EventSourceResponse, ServerSentEvent

from groundstation.api.deps import Service
from groundstation.protocol.rest import (
    JournalEntryOut,
    TelemetryOut,
    TelemetryVehicle,
)
from groundstation.service import GroundstationService

router = APIRouter(prefix="/api/v1")

POLL_S = 0.05
"""How often the stream looks for new entries [s]."""
RETRY_AFTER_S = 5
"""What a refused stream is told to wait before it asks again [s]."""


class StreamSlots:
    """The live streams open, at most ``limit`` at once (any thread)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.refused = 0
        self._open = 0
        self._lock = threading.Lock()

    @property
    def open(self) -> int:
        with self._lock:
            return self._open

    def take(self) -> bool:
        with self._lock:
            if self._open >= self.limit:
                self.refused += 1
                return False
            self._open += 1
            return True

    def give_back(self) -> None:
        with self._lock:
            self._open -= 1


def telemetry(service: GroundstationService) -> TelemetryOut:
    now = time.monotonic()
    return TelemetryOut(
        stamp_s=time.time(),
        vehicles=[
            TelemetryVehicle(
                vehicle_id=v,
                mode=e.message.mode,
                failsafe=e.message.failsafe,
                position_m=e.message.position_m,
                velocity_mps=e.message.velocity_mps,
                battery_fraction=e.message.battery_fraction,
                state_age_s=max(0.0, now - e.received_monotonic_s),
            )
            for v, e in sorted(service.bus.latest_states().items())
        ],
    )


@dataclass(frozen=True)
class StreamRequest:
    telemetry_hz: float
    since: int | None


def stream_request(
    telemetry_hz: Annotated[float, Query(ge=0.0, le=15.0)] = 1.0,
    since: Annotated[int | None, Query(ge=0)] = None,
    last_event_id: Annotated[str | None, Header()] = None,
) -> StreamRequest:
    """What the stream is asked for: entries after ``since`` (or
    ``Last-Event-ID``; default: from now on), telemetry ``telemetry_hz`` a second."""
    if since is None and last_event_id is not None and last_event_id.isdigit():
        since = int(last_event_id)
    return StreamRequest(telemetry_hz, since)


def stream_slot(
    request: Request, asked: Annotated[StreamRequest, Depends(stream_request)]
) -> StreamRequest:
    """A slot for one more stream, or 503 when all are open. Taken last, once
    the request is valid (a refused request takes none); the stream gives it
    back when it ends."""
    slots: StreamSlots = request.app.state.stream_slots
    if not slots.take():
        raise HTTPException(
            503,
            f"{slots.limit} live streams are open, the most this ground station "
            "serves (GS_API_MAX_EVENT_STREAMS); try again later",
            headers={"Retry-After": str(RETRY_AFTER_S)},
        )
    return asked


@router.get(
    "/events",
    response_class=EventSourceResponse,
    responses={503: {"description": "as many live streams are open as are served"}},
)
async def events(
    request: Request,
    service: Service,
    asked: Annotated[StreamRequest, Depends(stream_slot)],
) -> AsyncIterator[ServerSentEvent]:
    """Every journal entry after ``since`` (or ``Last-Event-ID``; default: from
    now on), and every vehicle's telemetry ``telemetry_hz`` times a second."""
    try:
        async for event in _stream(request, service, asked):
            yield event
    finally:
        request.app.state.stream_slots.give_back()


async def _stream(
    request: Request, service: GroundstationService, asked: StreamRequest
) -> AsyncIterator[ServerSentEvent]:
    journal = service.control.journal
    telemetry_hz = asked.telemetry_hz
    seq = journal.last_seq if asked.since is None else asked.since
    next_telemetry_s = time.monotonic()
    yield ServerSentEvent(comment="connected", retry=2000)
    while not await request.is_disconnected():
        entries, missed = journal.since(seq)
        if missed:
            yield ServerSentEvent(event="missed", data={"entries": missed})
        for entry in entries:
            seq = entry.seq
            yield ServerSentEvent(
                event=entry.kind,
                id=str(entry.seq),
                data=JournalEntryOut(
                    seq=entry.seq,
                    kind=entry.kind,
                    stamp_s=entry.stamp_s,
                    data=entry.data,
                ),
            )
        now = time.monotonic()
        if telemetry_hz > 0.0 and now >= next_telemetry_s:
            next_telemetry_s = now + 1.0 / telemetry_hz
            yield ServerSentEvent(event="telemetry", data=telemetry(service))
        await asyncio.sleep(POLL_S)

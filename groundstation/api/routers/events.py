"""The live stream: mission events and vehicle telemetry as Server-Sent Events.

``GET /api/v1/events``: every journal entry (agents' events, mission phases, command
results, API actions) as an event of its kind with its sequence number as the
event id, so that a reconnecting client (``Last-Event-ID``) misses nothing still in
the journal; and, ``telemetry_hz`` times a second, a ``telemetry`` event with every
vehicle's latest state. A ``missed`` event says how many entries a slow client lost.
"""

import asyncio
import time
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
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


@router.get("/events", response_class=EventSourceResponse)
async def events(
    request: Request,
    service: Service,
    telemetry_hz: Annotated[float, Query(ge=0.0, le=15.0)] = 1.0,
    since: Annotated[int | None, Query(ge=0)] = None,
    last_event_id: Annotated[str | None, Header()] = None,
) -> AsyncIterator[ServerSentEvent]:
    """Entries after ``since`` (or ``Last-Event-ID``; default: from now on)."""
    journal = service.control.journal
    if since is None and last_event_id is not None and last_event_id.isdigit():
        since = int(last_event_id)
    seq = journal.last_seq if since is None else since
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

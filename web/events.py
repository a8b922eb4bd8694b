"""The event log: the API's live stream (``GET /api/v1/events``), newest first.

``EventFeed`` reads the Server-Sent Events on its own thread (reconnecting with
``Last-Event-ID`` so that nothing still in the API's journal is missed) and hands
each entry to ``EventLog``, a bounded, lock-protected list the panels render:
failsafes, setpoint rejections, mission phases, command results, API actions.
The feed asks for no telemetry (the page has Zenoh for that) and holds no token:
where the API's reads need one, the log says so instead of its entries.
"""

import json
import logging
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx

from web.api_client import tls_verify
from web.text import markdown_escape

_log = logging.getLogger(__name__)

MAX_ENTRIES = 200
SHOWN = 15


@dataclass(frozen=True)
class LogLine:
    seq: int
    stamp_s: float
    kind: str
    text: str
    warning: bool


def describe(kind: str, data: dict[str, Any]) -> tuple[str, bool]:
    """One journal entry in words, and whether it is a warning."""
    if kind == "vehicle_event":
        what = str(data.get("kind", "event"))
        parts = [str(data.get("vehicle_id", "?")), what.replace("_", " ")]
        if data.get("failsafe"):
            parts.append(str(data["failsafe"]))
        if data.get("mode"):
            parts.append(f"→ {data['mode']}")
        if data.get("detail"):
            parts.append(f"({data['detail']})")
        warning = what in ("failsafe_entered", "setpoint_rejected", "crashed")
        return " ".join(parts), warning
    if kind == "phase":
        text = f"mission {data.get('mission_id', '?')}: {data.get('phase', '?')}"
        if data.get("reason"):
            text += f" ({data['reason']})"
        return text, data.get("phase") == "aborted"
    if kind == "command":
        verdict = (
            "accepted" if data.get("accepted") else f"refused: {data.get('reason')}"
        )
        return f"{data.get('vehicle_id', '?')} {data.get('kind', '?')} {verdict}", not (
            data.get("accepted")
        )
    if kind == "action":
        who, what = data.get("who", "?"), data.get("what", "?")
        return f"{who} {what}: {data.get('outcome', '')}", False
    if kind == "missed":
        return f"{data.get('entries', '?')} entries missed (slow page)", True
    return f"{kind}: {json.dumps(data)[:120]}", False


class EventLog:
    """The newest ``MAX_ENTRIES`` lines and a status; thread-safe."""

    def __init__(self, max_entries: int = MAX_ENTRIES) -> None:
        self._lock = threading.Lock()
        self._lines: deque[LogLine] = deque(maxlen=max_entries)
        self._status = "_Connecting to the API's event stream…_"
        self.version = 0
        self.last_seq: int | None = None

    def add(self, seq: int, kind: str, stamp_s: float, data: dict[str, Any]) -> None:
        text, warning = describe(kind, data)
        with self._lock:
            self._lines.append(LogLine(seq, stamp_s, kind, text, warning))
            if seq > 0:
                self.last_seq = seq
            self.version += 1

    def set_status(self, status: str) -> None:
        with self._lock:
            if status != self._status:
                self._status = status
                self.version += 1

    def lines(self) -> list[LogLine]:
        """Newest first."""
        with self._lock:
            return list(reversed(self._lines))

    def markdown(self, shown: int = SHOWN) -> str:
        with self._lock:
            status = self._status
            lines = list(reversed(self._lines))[:shown]
        rows = [status] if status else []
        for line in lines:
            clock = time.strftime("%H:%M:%S", time.localtime(line.stamp_s))
            text = markdown_escape(line.text)
            rows.append(f"{clock} **⚠ {text}**" if line.warning else f"{clock} {text}")
        if not lines:
            rows.append("_No events yet._")
        return "  \n".join(rows)


class EventFeed(threading.Thread):
    """Reads ``{api_url}/api/v1/events`` into ``log`` until ``stop`` is set."""

    def __init__(
        self,
        api_url: str,
        log: EventLog,
        stop: threading.Event,
        retry_s: float = 2.0,
        transport: httpx.BaseTransport | None = None,
        ca_file: Path | None = None,
    ) -> None:
        super().__init__(name="web-events", daemon=True)
        self._ca_file = ca_file
        self._url = api_url.rstrip("/") + "/api/v1/events"
        self._log = log
        self._stop_event = stop
        self._retry_s = retry_s
        self._transport = transport

    def run(self) -> None:
        with httpx.Client(
            timeout=httpx.Timeout(5.0, read=None),
            transport=self._transport,
            verify=tls_verify(self._ca_file),
        ) as client:
            while not self._stop_event.is_set():
                try:
                    self._read(client)
                except httpx.HTTPError as exc:
                    self._log.set_status(
                        f"_Event stream lost ({type(exc).__name__}); retrying…_"
                    )
                except Exception:  # keep the feed alive; the log says it is down
                    _log.exception("event stream failed")
                    self._log.set_status("_Event stream failed; retrying…_")
                self._stop_event.wait(self._retry_s)

    def _read(self, client: httpx.Client) -> None:
        # a telemetry event every 5 s keeps the stream talking, so that a dead
        # connection or a stop is noticed while the journal is quiet
        params: dict[str, Any] = {"telemetry_hz": 0.2}
        if self._log.last_seq is not None:
            params["since"] = self._log.last_seq
        with client.stream("GET", self._url, params=params) as response:
            if response.status_code == 401:
                self._log.set_status(
                    "_The API's reads need a token: no event log on this page._"
                )
                self._stop_event.wait(30.0)
                return
            if not response.is_success:
                self._log.set_status(f"_Event stream: HTTP {response.status_code}_")
                return
            self._log.set_status("")
            event, data = "message", ""
            for line in response.iter_lines():
                if self._stop_event.is_set():
                    return
                if line.startswith("event:"):
                    event = line[6:].strip()
                elif line.startswith("data:"):
                    data += line[5:].strip()
                elif line == "":
                    if data:
                        self._dispatch(event, data)
                    event, data = "message", ""

    def _dispatch(self, event: str, data: str) -> None:
        try:
            body = json.loads(data)
        except ValueError:
            return
        if not isinstance(body, dict) or event == "telemetry":
            return
        if event == "missed":
            self._log.add(0, "missed", time.time(), body)
            return
        entry = body.get("data")
        self._log.add(
            int(body.get("seq", 0)),
            event,
            float(body.get("stamp_s", time.time())),
            entry if isinstance(entry, dict) else {},
        )

"""Replaying a mission recording: its wire messages put on Zenoh again, at its pace.

``replay`` republishes every wire message of a recording (vehicle states,
setpoints and events, plan, planner stats, mission, world; never the ground
station's own ``mission/phase`` and ``api/action`` records) on ``{root}/{topic}``,
at the recorded log-time pace divided by ``speed``, with each ``stamp_s`` moved to
the replay's wall clock (relative timing kept, scaled like the pace) so receivers'
staleness checks accept them. Each payload is checked with ``codec.decode`` before
it goes out; one that would not decode is skipped and logged.

``run_replay`` does it on a Zenoh session of its own. It refuses a namespace where
agents or a planner are alive (liveliness tokens): replayed setpoints would reach
real vehicles. Use another namespace (``--namespace replay``) for a UI to watch.

The command line (``groundstation/cli.py``)::

    groundstation replay FILE [--speed X] [--namespace NS]
                              [--connect LOCATOR ...] [--mode peer|client]
                              [--allow-live]

``FILE`` is an ``.mcap`` recording (``MissionCatalog.recording_path``); ``--speed``
defaults to 1; ``--namespace`` defaults to the recording's own; the exit status is
``run_replay``'s.
"""

import logging
import math
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

import msgspec

from groundstation.mission.clock import Clock, MonotonicClock
from groundstation.protocol.codec import DecodeError, decode
from groundstation.protocol.keys import Keys
from groundstation.protocol.transport import ZenohEndpoints
from groundstation.recording.channels import is_wire_topic, topic_type
from groundstation.recording.reader import read_recording, recording_info

_log = logging.getLogger(__name__)

PROGRESS_INTERVAL_S = 1.0
LIVENESS_WINDOW_S = 1.0
"""How long ``run_replay`` looks for live agents and planners before it starts [s]."""
CONNECT_TIMEOUT_S = 10.0
"""How long ``run_replay`` waits to reach its ``connect`` endpoints [s]."""


class ReplayError(ValueError):
    """A recording that cannot be replayed as asked (no namespace, bad speed)."""


def recording_root(path: Path | str) -> str:
    """``{namespace}/v1`` of the recording's own namespace.

    Raises:
        ReplayError: the file has no readable metadata.
    """
    info = recording_info(path)
    if info.metadata is None:
        raise ReplayError(f"{Path(path).name} names no namespace: give one")
    return info.metadata.root


def replay(
    path: Path | str,
    put: Callable[[str, bytes], None],
    root: str | None = None,
    speed: float = 1.0,
    clock: Clock | None = None,
    *,
    wall: Callable[[], float] = time.time,
    stop: threading.Event | None = None,
    on_progress: Callable[[int, float], None] | None = None,
) -> dict[str, int]:
    """Put every wire message of ``path`` with ``put(key, payload)``; returns the
    messages put per topic.

    ``root`` (``swarm/v1``) defaults to the recording's own. ``speed`` > 0 divides
    the recorded pace (``math.inf``: as fast as possible). ``clock`` paces the
    replay (monotonic by default), ``wall`` gives the new stamps, ``stop`` ends
    it early and ``on_progress(messages_put, recorded_s)`` is called about once
    a second.

    Raises:
        ReplayError: ``speed`` is not positive, or no ``root`` and the file
            names none.
    """
    if not speed > 0.0:  # also refuses NaN
        raise ReplayError(f"speed must be positive, got {speed}")
    if root is None:
        root = recording_root(path)
    clock = clock or MonotonicClock()
    stop = stop or threading.Event()
    encoder = msgspec.json.Encoder()
    counts: dict[str, int] = {}
    sent = 0
    t0_ns: int | None = None
    start_s = next_progress_s = wall0_s = 0.0
    for topic, log_time_ns, data in read_recording(path):
        message_type = topic_type(topic)
        if message_type is None or not is_wire_topic(topic):
            continue
        if t0_ns is None:
            t0_ns = log_time_ns
            start_s = clock.now_s()
            next_progress_s = start_s + PROGRESS_INTERVAL_S
            wall0_s = wall()
        recorded_s = (log_time_ns - t0_ns) / 1e9
        clock.sleep_until(start_s + recorded_s / speed, stop)
        if stop.is_set():
            break
        stamp_s = data.get("stamp_s")
        if isinstance(stamp_s, (int, float)):
            moved_s = wall0_s + (stamp_s - t0_ns / 1e9) / speed
            data["stamp_s"] = wall0_s if math.isinf(speed) else max(0.0, moved_s)
        payload = encoder.encode(data)
        try:
            decode(payload, message_type)
        except DecodeError as exc:
            _log.warning("skipped a recorded %s on %s: %s", message_type, topic, exc)
            continue
        put(f"{root}/{topic}", payload)
        counts[topic] = counts.get(topic, 0) + 1
        sent += 1
        if on_progress is not None and clock.now_s() >= next_progress_s:
            on_progress(sent, recorded_s)
            next_progress_s += PROGRESS_INTERVAL_S
    return counts


def run_replay(
    path: Path | str,
    endpoints: ZenohEndpoints,
    namespace: str | None = None,
    speed: float = 1.0,
    *,
    allow_live: bool = False,
    out: IO[str] | None = None,
) -> int:
    """Replay ``path`` on a Zenoh session opened with ``endpoints``, printing
    progress to ``out`` (stdout).

    Returns the exit status: 0 done; 1 the session failed or reached none of
    ``endpoints.connect``; 2 a bad file, namespace or speed, or a live swarm in
    the namespace (unless ``allow_live``); 130 interrupted.
    """
    out = out or sys.stdout
    path = Path(path)
    try:
        info = recording_info(path)
        if namespace is None:
            if info.metadata is None:
                raise ReplayError(f"{path.name} names no namespace: give one")
            namespace = info.metadata.namespace
        keys = Keys(namespace)
        if not speed > 0.0:
            raise ReplayError(f"speed must be positive, got {speed}")
    except (OSError, ValueError) as exc:
        print(f"replay: {exc}", file=out)
        return 2
    from groundstation.recording.bus import ReplaySession, SessionError

    try:
        session = ReplaySession(endpoints)
    except SessionError as exc:
        print(f"replay: cannot open a Zenoh session: {exc}", file=out)
        return 1
    try:
        if endpoints.connect and not session.wait_connected(CONNECT_TIMEOUT_S):
            print(
                f"replay: not connected to {', '.join(endpoints.connect)} after "
                f"{CONNECT_TIMEOUT_S:.0f} s",
                file=out,
            )
            return 1
        live = session.live_tokens(keys, LIVENESS_WINDOW_S)
        if live and not allow_live:
            print(
                f"replay: refusing to replay into namespace {namespace!r}, "
                f"where {', '.join(live)} are alive; replayed setpoints would "
                "reach them (use another --namespace, or --allow-live)",
                file=out,
            )
            return 2
        if live:
            print(f"replay: warning: {', '.join(live)} are alive", file=out)

        wire = sum(n for topic, n in info.counts.items() if is_wire_topic(topic))
        duration_s = (
            0.0
            if info.start_ns is None or info.end_ns is None
            else (info.end_ns - info.start_ns) / 1e9
        )
        print(
            f"replay: {path.name} ({'finished' if info.finished else 'cut short'}), "
            f"{wire} messages over {duration_s:.1f} s, at {speed:g}x into "
            f"{keys.root}",
            file=out,
            flush=True,
        )

        def progress(sent: int, recorded_s: float) -> None:
            print(
                f"replay: {sent}/{wire} messages, {recorded_s:.1f}/{duration_s:.1f} s",
                file=out,
                flush=True,
            )

        try:
            counts = replay(
                path, session.put, root=keys.root, speed=speed, on_progress=progress
            )
        except KeyboardInterrupt:
            print("replay: interrupted", file=out)
            return 130
        print(f"replay: done, {sum(counts.values())} messages put", file=out)
        return 0
    finally:
        session.close()

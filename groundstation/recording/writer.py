"""``MissionRecording``: one mission written to one MCAP file, off the caller's thread.

``record`` only puts the message on a bounded queue and returns: it never blocks,
never raises for a bad record and never encodes, so the 15 Hz planner thread and the
API threads can call it freely. A writer thread encodes each record (the same JSON
bytes as on the wire) into the current zstd chunk and ends the chunk and flushes
the file every ``flush_interval_s`` (``mcap.writer.Writer.flush`` ends the chunk in
progress and writes it with its message indexes), then fsyncs it: a ground station
killed with SIGKILL leaves a file whose complete chunks the reader reads, losing at
most the last ``flush_interval_s``. A full queue drops the record, counts it and
logs once; a record on an unknown topic, of the wrong type or not encodable is
counted by reason and logged once per reason.

``close(summary)`` drains the queue, writes the MCAP summary section (schemas,
channels, statistics, chunk indexes) and the sidecar ``<mission_id>.json``.
"""

import collections
import contextlib
import importlib.metadata
import logging
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import msgspec
from mcap.writer import CompressionType, Writer

from groundstation.protocol.keys import Keys
from groundstation.protocol.messages import MissionPhase
from groundstation.recording.channels import (
    ACTION_TOPIC,
    MESSAGE_ENCODING,
    METADATA_NAME,
    PHASE_TOPIC,
    SCHEMA_ENCODING,
    ApiAction,
    MissionMetadata,
    PhaseRecord,
    Record,
    RecordingMetadata,
    schema_bytes,
    schema_name,
    topic_type,
)
from groundstation.recording.summary import MissionSummary, write_sidecar

_log = logging.getLogger(__name__)

QUEUE_SIZE = 65_536
"""Records waiting for the writer thread: seconds of a 100-vehicle swarm."""
FLUSH_INTERVAL_S = 0.5
"""A chunk is ended and the file flushed at least this often [s]."""
CHUNK_SIZE_BYTES = 1024 * 1024
"""A chunk larger than this (uncompressed) is ended before the interval is up."""
_MAX_LOG_TIME_NS = 2**64 - 1


def software_version() -> str:
    """The installed version of the ``pi-swarm`` distribution, or ``unknown``."""
    try:
        return importlib.metadata.version("pi-swarm")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _encode_fallback(value: object) -> object:
    # a detail or outcome holding a type JSON has no form for: record its text
    return str(value)


class MissionRecording:
    """One mission's MCAP recording at ``path``.

    The file is created exclusively (an existing file is never overwritten) and its
    header and ``mission`` metadata record are on disk when the constructor returns.

    Raises:
        FileExistsError: ``path`` exists.
        OSError: the file cannot be created.
        ValueError: ``namespace`` is not a valid namespace.
    """

    def __init__(
        self,
        path: Path | str,
        mission_id: str,
        namespace: str,
        metadata: MissionMetadata,
        *,
        queue_size: int = QUEUE_SIZE,
        flush_interval_s: float = FLUSH_INTERVAL_S,
        fsync: bool = True,
    ) -> None:
        Keys(namespace)  # validates
        if flush_interval_s <= 0.0:
            raise ValueError("flush_interval_s must be positive")
        self.path = Path(path)
        self.mission_id = mission_id
        self.metadata = RecordingMetadata(
            mission_id=mission_id,
            namespace=namespace,
            scenario=metadata.scenario,
            parameters=dict(metadata.parameters),
            vehicles=list(metadata.vehicles),
            software_version=software_version(),
            started_at_s=time.time(),
        )
        self._prefix = f"{self.metadata.root}/"
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._file = self.path.open("xb")
        try:
            self._writer = Writer(
                self._file,
                chunk_size=CHUNK_SIZE_BYTES,
                compression=CompressionType.ZSTD,
            )
            self._writer.start(library=f"pi-swarm/{self.metadata.software_version}")
            self._writer.add_metadata(METADATA_NAME, self.metadata.to_mcap())
            self._sync_file()
        except BaseException:
            self._file.close()
            raise
        self._encoder = msgspec.json.Encoder(enc_hook=_encode_fallback)
        self._schemas: dict[type[Any], int] = {}
        self._channels: dict[str, int] = {}
        self._queue: queue.Queue[tuple[str, Record, int] | None] = queue.Queue(
            maxsize=queue_size
        )
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}
        self._rejected: collections.Counter[str] = collections.Counter()
        self._dropped = 0
        self._end_ns: int | None = None
        self._closed = False
        self._finished = False
        self._write_error: BaseException | None = None
        self._summary: MissionSummary | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name=f"recording-{mission_id}", daemon=True
        )
        self._thread.start()

    # -- the callers' side (any thread, never blocks) ---------------------

    def record(
        self, topic: str, message: Record, log_time_ns: int | None = None
    ) -> bool:
        """Queue ``message`` for ``topic`` (the key relative to ``{namespace}/v1/``).

        ``log_time_ns`` defaults to now (wall clock, ns since the epoch). Returns
        False when the record was dropped (queue full, recording closed).
        """
        if log_time_ns is None:
            log_time_ns = time.time_ns()
        with self._lock:
            if self._closed:
                self._rejected["closed"] += 1
                return False
            try:
                self._queue.put_nowait((topic, message, log_time_ns))
            except queue.Full:
                self._dropped += 1
                first = self._dropped == 1
            else:
                return True
        if first:
            _log.warning(
                "recording %s: queue full, dropping records (counted)",
                self.mission_id,
            )
        return False

    def record_key(
        self, key: str, message: Record, log_time_ns: int | None = None
    ) -> bool:
        """``record`` by full Zenoh key (``{namespace}/v1/...``); a key outside
        this recording's namespace is refused as ``unknown_topic``."""
        if not key.startswith(self._prefix):
            return self._reject("unknown_topic", key)
        return self.record(key[len(self._prefix) :], message, log_time_ns)

    def record_phase(
        self,
        phase: MissionPhase,
        previous: MissionPhase | None,
        reason: str = "",
        stamp_s: float | None = None,
    ) -> bool:
        """Record a phase transition of this mission on ``mission/phase``."""
        record = PhaseRecord(
            mission_id=self.mission_id,
            phase=phase,
            previous=previous,
            reason=reason,
            stamp_s=time.time() if stamp_s is None else stamp_s,
        )
        return self.record(PHASE_TOPIC, record)

    def record_action(
        self,
        who: str,
        what: str,
        detail: Mapping[str, Any] | str = "",
        outcome: str = "",
        stamp_s: float | None = None,
    ) -> bool:
        """Record an operator's API action on ``api/action``."""
        record = ApiAction(
            who=who,
            what=what,
            detail=detail if isinstance(detail, str) else dict(detail),
            outcome=outcome,
            stamp_s=time.time() if stamp_s is None else stamp_s,
        )
        return self.record(ACTION_TOPIC, record)

    @property
    def counts(self) -> dict[str, int]:
        """Records written so far, per topic."""
        with self._lock:
            return dict(self._counts)

    @property
    def dropped(self) -> int:
        """Records dropped because the queue was full."""
        with self._lock:
            return self._dropped

    @property
    def rejected(self) -> dict[str, int]:
        """Records refused, by reason: ``unknown_topic``, ``wrong_type``,
        ``unencodable``, ``bad_log_time``, ``write_failed``, ``closed``,
        ``internal``."""
        with self._lock:
            return dict(self._rejected)

    @property
    def closed(self) -> bool:
        with self._lock:
            return self._closed

    def close(
        self, summary: Mapping[str, Any] | None = None, timeout_s: float = 30.0
    ) -> MissionSummary:
        """Write what is queued, finish the file and write the sidecar.

        Call it from an API or shutdown thread, not the planner's: it waits for
        the queue to drain. ``summary`` (JSON-able) is kept as the summary's
        ``outcome``. A second call returns the first call's summary.

        Raises:
            TimeoutError: the writer thread did not finish within ``timeout_s``.
            OSError: the sidecar cannot be written.
        """
        with self._lock:
            if self._summary is not None:
                return self._summary
            self._closed = True
        self._stop.set()
        # wake the writer thread; when the queue is full it is busy draining and
        # sees the stop when done
        with contextlib.suppress(queue.Full):
            self._queue.put_nowait(None)
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            raise TimeoutError(
                f"recording {self.mission_id}: writer thread still busy after "
                f"{timeout_s:.0f} s"
            )
        outcome = msgspec.to_builtins(dict(summary or {}), enc_hook=_encode_fallback)
        with self._lock:
            end_ns = self._end_ns
            result = MissionSummary(
                mission_id=self.mission_id,
                namespace=self.metadata.namespace,
                scenario=self.metadata.scenario,
                parameters=self.metadata.parameters,
                vehicles=self.metadata.vehicles,
                software_version=self.metadata.software_version,
                started_at_s=self.metadata.started_at_s,
                ended_at_s=time.time() if end_ns is None else end_ns / 1e9,
                complete=self._finished,
                counts=dict(self._counts),
                dropped=self._dropped,
                rejected=dict(self._rejected),
                recording=self.path.name,
                size_bytes=self.path.stat().st_size,
                outcome=outcome,
            )
        if result.complete:
            # beside its own file: a later part (``<id>.2.mcap``) keeps the first's
            write_sidecar(self.path.with_suffix(".json"), result)
        with self._lock:
            self._summary = result
        return result

    def __enter__(self) -> "MissionRecording":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- the writer thread -----------------------------------------------

    def _run(self) -> None:
        next_flush_s = time.monotonic() + self._flush_interval_s
        dirty = False
        try:
            while True:
                timeout_s = max(0.0, next_flush_s - time.monotonic())
                try:
                    item = self._queue.get(timeout=timeout_s)
                except queue.Empty:
                    item = None
                if item is not None:
                    dirty = self._write_guarded(*item) or dirty
                elif self._stop.is_set() and self._queue.empty():
                    break
                now_s = time.monotonic()
                if now_s >= next_flush_s:
                    if dirty and self._write_error is None:
                        self._guarded(self._sync_file)
                        dirty = False
                    next_flush_s = now_s + self._flush_interval_s
        finally:
            self._finish()

    def _write_guarded(self, topic: str, message: Record, log_time_ns: int) -> bool:
        try:
            return self._write(topic, message, log_time_ns)
        except Exception:  # a bug here must not stop the recording
            _log.exception("recording %s: failed to write a record", self.mission_id)
            return self._reject("internal", topic)

    def _write(self, topic: str, message: Record, log_time_ns: int) -> bool:
        """Add one record to the chunk in progress; False when it was refused."""
        expected = topic_type(topic)
        if expected is None:
            return self._reject("unknown_topic", topic)
        if type(message) is not expected:
            return self._reject("wrong_type", f"{type(message).__name__} on {topic}")
        if not isinstance(log_time_ns, int) or not (
            0 <= log_time_ns <= _MAX_LOG_TIME_NS
        ):
            return self._reject("bad_log_time", repr(log_time_ns))
        if self._write_error is not None:
            return self._reject("write_failed", topic)
        try:
            data = self._encoder.encode(message)
        except (TypeError, ValueError, OverflowError) as exc:
            return self._reject("unencodable", f"{topic}: {exc}")
        stamp_s = message.stamp_s
        publish_ns = (
            int(stamp_s * 1e9) if 0.0 <= stamp_s < _MAX_LOG_TIME_NS / 1e9 else 0
        )
        sequence = getattr(message, "seq", 0) & 0xFFFFFFFF

        def add() -> None:
            channel_id = self._channels.get(topic)
            if channel_id is None:
                channel_id = self._register(topic, expected)
            self._writer.add_message(
                channel_id,
                log_time=log_time_ns,
                data=data,
                publish_time=publish_ns,
                sequence=sequence,
            )

        if not self._guarded(add):
            return self._reject("write_failed", topic)
        with self._lock:
            self._counts[topic] = self._counts.get(topic, 0) + 1
            if self._end_ns is None or log_time_ns > self._end_ns:
                self._end_ns = log_time_ns
        return True

    def _register(self, topic: str, record_type: type[Any]) -> int:
        schema_id = self._schemas.get(record_type)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                schema_name(record_type),
                SCHEMA_ENCODING,
                schema_bytes(record_type),
            )
            self._schemas[record_type] = schema_id
        channel_id = self._writer.register_channel(
            topic,
            MESSAGE_ENCODING,
            schema_id,
            metadata={"key": f"{self.metadata.root}/{topic}"},
        )
        self._channels[topic] = channel_id
        return channel_id

    def _sync_file(self) -> None:
        self._writer.flush()  # type: ignore[no-untyped-call]  # ends the chunk
        if self._fsync:
            os.fsync(self._file.fileno())

    def _guarded(self, action: Callable[[], object]) -> bool:
        """Run ``action``; on an I/O error, log it once and stop writing."""
        try:
            action()
        except (OSError, ValueError) as exc:  # disk full, file closed
            if self._write_error is None:
                self._write_error = exc
                _log.error("recording %s: write failed: %s", self.mission_id, exc)
            return False
        return True

    def _finish(self) -> None:
        if self._write_error is None:
            self._finished = self._guarded(self._writer.finish)
            if self._finished:
                self._finished = self._guarded(self._sync_file_after_finish)
        try:
            self._file.close()
        except OSError as exc:
            _log.error("recording %s: close failed: %s", self.mission_id, exc)
            self._finished = False

    def _sync_file_after_finish(self) -> None:
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())

    def _reject(self, reason: str, detail: str) -> bool:
        with self._lock:
            self._rejected[reason] += 1
            first = self._rejected[reason] == 1
        if first:
            _log.warning(
                "recording %s: refused a record (%s): %s (further ones counted)",
                self.mission_id,
                reason,
                detail,
            )
        return False

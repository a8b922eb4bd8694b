"""Reading a mission recording back, finished or cut short.

``read_recording(path)`` yields ``(topic, log_time_ns, data)`` in log-time order,
``data`` being the record's decoded JSON object. A finished file is read through
its chunk index by ``mcap``'s ``SeekingReader``. A file without a summary section
(its writer was killed) is read chunk by chunk from the start up to the first
record that is cut short or fails its CRC: everything complete is read, the torn
tail is ignored and nothing raises. ``recording_info(path)`` says what a file
holds without decoding any message.
"""

import contextlib
import dataclasses
import heapq
import io
import logging
import struct
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any, NamedTuple

import msgspec
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader, make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

from groundstation.recording.channels import METADATA_NAME, RecordingMetadata

_log = logging.getLogger(__name__)

_RECORD_HEAD = struct.Struct("<BQ")
"""Every MCAP record: opcode (uint8), body length (uint64, little-endian)."""


class RecordedMessage(NamedTuple):
    topic: str
    log_time_ns: int
    data: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class RecordingInfo:
    path: Path
    metadata: RecordingMetadata | None
    """None when the file has no readable ``mission`` metadata record."""
    counts: dict[str, int]
    """Complete messages per topic."""
    start_ns: int | None
    """Log time of the first message, None without messages."""
    end_ns: int | None
    finished: bool
    """The file has its summary section and footer (its writer was closed)."""
    size_bytes: int
    schemas: dict[str, str]
    """Schema name of each topic's channel."""

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def read_recording(
    path: Path | str, topics: Iterable[str] | None = None
) -> Iterator[RecordedMessage]:
    """The messages of a recording (of ``topics`` only, if given), in log-time
    order; messages whose data is not a JSON object are skipped."""
    wanted = None if topics is None else frozenset(topics)
    decoder = msgspec.json.Decoder()
    with Path(path).open("rb") as f:
        summary = _finished_summary(f)
        if summary is not None:
            f.seek(0)
            reader = make_reader(f)
            raw: Iterator[tuple[str, Message]] = (
                (channel.topic, message)
                for _, channel, message in reader.iter_messages(
                    topics=None if wanted is None else sorted(wanted),
                    log_time_order=True,
                )
            )
        else:
            raw = _iter_torn(f, wanted)
        for topic, message in raw:
            try:
                data = decoder.decode(message.data)
            except msgspec.DecodeError:
                _log.warning("skipped an undecodable message on %s", topic)
                continue
            if isinstance(data, dict):
                yield RecordedMessage(topic, message.log_time, data)


def recording_info(path: Path | str) -> RecordingInfo:
    """What a recording holds: metadata, messages per topic, first and last log
    time, and whether its writer finished it."""
    path = Path(path)
    with path.open("rb") as f:
        size = _size(f)
        summary = _finished_summary(f)
        if summary is not None:
            return _info_from_summary(path, f, size, summary)
        scan = _scan(f, size)
    counts: dict[str, int] = {}
    for channel_id, n in scan.message_counts.items():
        topic = scan.channels[channel_id].topic
        counts[topic] = counts.get(topic, 0) + n
    return RecordingInfo(
        path=path,
        metadata=_metadata_of(scan.metadata),
        counts=counts,
        start_ns=min((c.start_ns for c in scan.chunks), default=None),
        end_ns=max((c.end_ns for c in scan.chunks), default=None),
        finished=False,
        size_bytes=size,
        schemas=_schema_names(scan.channels, scan.schemas),
    )


# -- finished files ------------------------------------------------------


def _size(f: IO[bytes]) -> int:
    return f.seek(0, io.SEEK_END)


def _finished_summary(f: IO[bytes]) -> Summary | None:
    """The summary section of a finished recording; None for a torn file."""
    size = _size(f)
    if size < 2 * len(MCAP0_MAGIC):
        return None
    f.seek(size - len(MCAP0_MAGIC))
    if f.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
        return None
    f.seek(0)  # the reader checks the leading magic where the stream stands
    try:
        summary = SeekingReader(f).get_summary()
    except Exception:  # a torn file can end in anything; it is read as torn
        return None
    if summary is None or summary.statistics is None:
        return None
    return summary


def _info_from_summary(
    path: Path, f: IO[bytes], size: int, summary: Summary
) -> RecordingInfo:
    stats = summary.statistics
    assert stats is not None  # checked by _finished_summary
    counts: dict[str, int] = {}
    for channel_id, n in stats.channel_message_counts.items():
        topic = summary.channels[channel_id].topic
        counts[topic] = counts.get(topic, 0) + n
    has_messages = stats.message_count > 0
    f.seek(0)
    return RecordingInfo(
        path=path,
        metadata=_metadata_of(list(make_reader(f).iter_metadata())),
        counts=counts,
        start_ns=stats.message_start_time if has_messages else None,
        end_ns=stats.message_end_time if has_messages else None,
        finished=True,
        size_bytes=size,
        schemas=_schema_names(summary.channels, summary.schemas),
    )


def _metadata_of(records: list[Metadata]) -> RecordingMetadata | None:
    for record in records:
        if record.name == METADATA_NAME:
            try:
                return RecordingMetadata.from_mcap(record.metadata)
            except ValueError as exc:
                _log.warning("unreadable recording metadata: %s", exc)
    return None


def _schema_names(
    channels: dict[int, Channel], schemas: dict[int, Schema]
) -> dict[str, str]:
    return {
        c.topic: schemas[c.schema_id].name if c.schema_id in schemas else ""
        for c in channels.values()
    }


# -- torn files ----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _ChunkRef:
    offset: int
    """File offset of the chunk record's body."""
    start_ns: int
    end_ns: int


@dataclasses.dataclass
class _Scan:
    chunks: list[_ChunkRef] = dataclasses.field(default_factory=list)
    schemas: dict[int, Schema] = dataclasses.field(default_factory=dict)
    channels: dict[int, Channel] = dataclasses.field(default_factory=dict)
    metadata: list[Metadata] = dataclasses.field(default_factory=list)
    message_counts: dict[int, int] = dataclasses.field(default_factory=dict)


def _scan(f: IO[bytes], size: int) -> _Scan:
    """Every complete, intact record of the data section, up to the first that is
    not: chunks by offset, with the schemas and channels they define."""
    scan = _Scan()
    f.seek(0)
    if f.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
        return scan
    offset = len(MCAP0_MAGIC)
    while offset + _RECORD_HEAD.size <= size:
        f.seek(offset)
        opcode, length = _RECORD_HEAD.unpack(f.read(_RECORD_HEAD.size))
        body_offset = offset + _RECORD_HEAD.size
        if length > size - body_offset:
            break  # cut short by the kill
        if opcode == Opcode.DATA_END:
            break
        if opcode in (Opcode.CHUNK, Opcode.METADATA):
            body = f.read(length)
            try:
                if opcode == Opcode.CHUNK:
                    _scan_chunk(scan, body, body_offset)
                else:
                    scan.metadata.append(Metadata.read(_stream(body)))
            except Exception:  # a torn or corrupt record ends the readable part
                _log.warning("recording ends in a damaged record at byte %d", offset)
                break
        offset = body_offset + length
    return scan


def _scan_chunk(scan: _Scan, body: bytes, body_offset: int) -> None:
    chunk = Chunk.read(_stream(body))
    records = breakup_chunk(chunk, validate_crc=True)
    counts: dict[int, int] = {}
    for record in records:
        if isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
        elif isinstance(record, Message):
            if record.channel_id not in scan.channels:
                raise ValueError(f"message on unknown channel {record.channel_id}")
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
    for channel_id, n in counts.items():
        scan.message_counts[channel_id] = scan.message_counts.get(channel_id, 0) + n
    if counts:
        scan.chunks.append(
            _ChunkRef(body_offset, chunk.message_start_time, chunk.message_end_time)
        )


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _iter_torn(
    f: IO[bytes], topics: frozenset[str] | None
) -> Iterator[tuple[str, Message]]:
    """The messages of the intact chunks in log-time order: a heap of chunks by
    their first log time and of the messages of the chunks opened so far (a
    message is never earlier than its chunk's start), ties in file order."""
    scan = _scan(f, _size(f))
    heap: list[tuple[int, int, int, Message | None]] = [
        (ref.start_ns, ref.offset, -1, None) for ref in scan.chunks
    ]
    heapq.heapify(heap)
    while heap:
        _, offset, _, message = heapq.heappop(heap)
        if message is not None:
            yield scan.channels[message.channel_id].topic, message
            continue
        f.seek(offset)
        with contextlib.suppress(Exception):  # intact at scan time; defensive
            chunk = Chunk.read(ReadDataStream(f))
            for i, record in enumerate(breakup_chunk(chunk)):
                if not isinstance(record, Message):
                    continue
                topic = scan.channels[record.channel_id].topic
                if topics is None or topic in topics:
                    heapq.heappush(heap, (record.log_time, offset, i, record))

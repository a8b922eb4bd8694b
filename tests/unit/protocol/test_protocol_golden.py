"""Golden encoded samples: the wire bytes of every message type, pinned.

Each ``golden/<tag>.json`` holds the exact payload ``encode`` produces for the
fixed message ``protocol_samples.SAMPLES[<tag>]``, followed by one newline (so
editors and whitespace fixers leave the file alone). A change to the wire format
fails here and must update the files on purpose:

    REGEN_GOLDEN=1 .venv/bin/pytest tests/unit/protocol/test_protocol_golden.py

then review the diff of ``tests/unit/protocol/golden/`` and commit it together
with a CHANGELOG entry (the ``swarm/v1`` key prefix is the version contract).
"""

import os
import typing
from pathlib import Path

import pytest

from groundstation.protocol import decode, encode
from groundstation.protocol.messages import Message
from tests.unit.protocol.protocol_samples import SAMPLES

GOLDEN_DIR = Path(__file__).parent / "golden"
REGEN = os.environ.get("REGEN_GOLDEN") == "1"


def _golden_path(tag: str) -> Path:
    return GOLDEN_DIR / f"{tag}.json"


def _read_golden(tag: str) -> bytes:
    content = _golden_path(tag).read_bytes()
    # The payload followed by exactly one newline.
    assert content.endswith(b"\n"), f"{tag}.json must end in a newline"
    assert not content.endswith(b"\n\n"), f"{tag}.json has extra blank lines"
    return content[:-1]


def regenerate() -> None:
    """Write every golden file from ``SAMPLES`` (only with REGEN_GOLDEN=1)."""
    GOLDEN_DIR.mkdir(exist_ok=True)
    for tag, message in SAMPLES.items():
        _golden_path(tag).write_bytes(encode(message) + b"\n")


if REGEN:  # pragma: no cover - run on purpose when the wire format changes
    regenerate()


def test_every_message_type_has_a_sample_and_a_golden_file() -> None:
    tags = {t.__struct_config__.tag for t in typing.get_args(Message)}
    assert tags == set(SAMPLES)
    assert {p.stem for p in GOLDEN_DIR.glob("*.json")} == tags


@pytest.mark.parametrize("tag", sorted(SAMPLES))
def test_encoding_the_fixed_message_gives_the_golden_bytes(tag: str) -> None:
    assert encode(SAMPLES[tag]) == _read_golden(tag)


@pytest.mark.parametrize("tag", sorted(SAMPLES))
def test_decoding_the_golden_bytes_gives_the_fixed_message(tag: str) -> None:
    message = SAMPLES[tag]
    assert decode(_read_golden(tag), type(message)) == message
    assert decode(_read_golden(tag), Message) == message  # type: ignore[arg-type]


@pytest.mark.parametrize("tag", sorted(SAMPLES))
def test_golden_payload_is_tagged_with_its_type_and_schema(tag: str) -> None:
    payload = _read_golden(tag)
    assert payload.startswith(b'{"type":"' + tag.encode() + b'","schema":1,')


def test_a_setpoint_from_before_the_fence_decodes_with_no_leader() -> None:
    from groundstation.protocol import Setpoint

    older = (
        b'{"type":"setpoint","schema":1,"seq":7,"stamp_s":1700000000.125,'
        b'"vehicle_id":"uav-01","mission_id":"m-1","velocity_mps":[1.25,-0.75],'
        b'"height_m":2.5,"ttl_s":0.25}'
    )
    setpoint = decode(older, Setpoint)
    assert (setpoint.leader_epoch, setpoint.leader_id) == (0, "")

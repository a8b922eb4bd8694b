"""The signed link: the key file's refusals, the start-up error they give, the
timestamp record, and what the link drops (and counts) once the key is in force."""

import logging
import os
import re
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from vehicle_agent.__main__ import main
from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.frames import MissionFrame
from vehicle_agent.backends.mavlink.link import LinkConfig, MavlinkLink
from vehicle_agent.backends.mavlink.signing import (
    TICKS_PER_S,
    TIMESTAMP_SAVE_S,
    SigningConfig,
    SigningKeyError,
    TimestampRecord,
    load_key,
    timestamp_at,
)
from vehicle_agent.backends.mavlink.telemetry import Telemetry

KEY = bytes(range(32))
AUTOPILOT = 1


def _key_file(tmp_path: Path, data: bytes = KEY, mode: int = 0o600) -> Path:
    path = tmp_path / "signing.key"
    path.write_bytes(data)
    path.chmod(mode)
    return path


def test_a_key_of_32_owner_only_bytes_is_taken(tmp_path: Path) -> None:
    assert load_key(_key_file(tmp_path)) == KEY


@pytest.mark.parametrize(
    ("data", "mode", "reason"),
    [
        (KEY[:31], 0o600, "holds 31 bytes, not 32"),
        (KEY + b"\n", 0o600, "holds 33 bytes, not 32"),
        (b"", 0o600, "holds 0 bytes"),
        (KEY, 0o640, "accessible by group or others (mode 640)"),
        (KEY, 0o604, "accessible by group or others (mode 604)"),
    ],
)
def test_a_key_file_that_cannot_be_used_is_refused(
    tmp_path: Path, data: bytes, mode: int, reason: str
) -> None:
    with pytest.raises(SigningKeyError, match=re.escape(reason)):
        load_key(_key_file(tmp_path, data, mode))


def test_a_missing_key_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SigningKeyError, match="cannot read the signing key"):
        load_key(tmp_path / "none.key")


def test_a_directory_is_no_key(tmp_path: Path) -> None:
    tmp_path.chmod(0o700)
    with pytest.raises(SigningKeyError, match=r"cannot read|not a regular file"):
        load_key(tmp_path)


@pytest.mark.parametrize(
    ("data", "mode"), [(KEY[:16], 0o600), (KEY, 0o644), (None, 0o600)]
)
def test_the_agent_refuses_to_start_with_a_bad_key_naming_it(
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
    capsys: pytest.CaptureFixture[str],
    data: bytes | None,
    mode: int,
) -> None:
    path = tmp_path / "missing.key" if data is None else _key_file(tmp_path, data, mode)
    with caplog.at_level(logging.ERROR, logger="vehicle_agent"):
        status = main(
            [
                "--backend",
                "mavlink",
                "--mavlink",
                "tcp:127.0.0.1:1",
                "--mavlink-signing-key",
                str(path),
            ]
        )
    assert status == 2
    errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1
    assert errors[0].startswith("refusing to fly: ")
    assert str(path) in errors[0]
    assert "Traceback" not in capsys.readouterr().err


def test_installing_needs_a_key(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(
            [
                "--backend",
                "mavlink",
                "--mavlink",
                "tcp:127.0.0.1:1",
                "--mavlink-install-signing-key",
            ]
        )
    assert exit_.value.code == 2
    assert "needs --mavlink-signing-key" in capsys.readouterr().err


def test_timestamps_are_10_us_since_2015() -> None:
    assert timestamp_at(1_420_070_400.0) == 0
    assert timestamp_at(1_420_070_401.5) == 150_000
    assert timestamp_at(0.0) == 0


def test_a_restart_starts_past_the_record_even_with_a_clock_set_back(
    tmp_path: Path,
) -> None:
    path = tmp_path / "signing.key.timestamp"
    record = TimestampRecord(path)
    now_unix = 1_800_000_000.0
    assert record.initial(now_unix) == timestamp_at(now_unix)  # no record yet
    reached = timestamp_at(now_unix) + 12_345
    record.save(reached, now_s=100.0)
    assert path.stat().st_mode & 0o077 == 0
    record.save(reached + 5, now_s=101.0)  # within TIMESTAMP_SAVE_S: not written
    margin = int(TIMESTAMP_SAVE_S * TICKS_PER_S)
    restarted = TimestampRecord(path)
    assert restarted.initial(now_unix - 3600.0) == reached + margin
    assert restarted.initial(now_unix + 3600.0) == timestamp_at(now_unix + 3600.0)
    record.save(reached + 7, now_s=101.0, force=True)
    assert int(path.read_text()) == reached + 7


def test_an_unwritable_record_is_a_warning_once(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    record = TimestampRecord(tmp_path / "no-such-dir" / "k.timestamp")
    with caplog.at_level(logging.WARNING, logger="vehicle_agent"):
        record.save(1, now_s=0.0, force=True)
        record.save(2, now_s=100.0, force=True)
    assert len([r for r in caplog.records if "cannot record" in r.getMessage()]) == 1


# ----------------------------------------------------------- the signed link


class _Sink:
    def __init__(self) -> None:
        self.data = bytearray()

    def write(self, data: bytes) -> None:
        self.data += data


class _Conn:
    """What the link needs of a pymavlink connection: an encoder/parser and
    pymavlink's own ``setup_signing``."""

    setup_signing = mavutil.mavfile.setup_signing

    def __init__(self) -> None:
        self.out = _Sink()
        self.mav: Any = mavlink2.MAVLink(self.out, 245, 191)
        self.mav.robust_parsing = True


def _autopilot(key: bytes | None, unix_s: float = 1_900_000_000.0) -> Any:
    sender: Any = mavlink2.MAVLink(_Sink(), AUTOPILOT, ap.MAV_COMP_ID_AUTOPILOT1)
    if key is not None:
        sender.signing.secret_key = key
        sender.signing.sign_outgoing = True
        sender.signing.timestamp = timestamp_at(unix_s)
    return sender


def _heartbeat(sender: Any) -> bytes:
    msg = sender.heartbeat_encode(2, 3, 81, 4, 4)
    return bytes(msg.pack(sender))


def _signed_link(install: bool) -> tuple[MavlinkLink, _Conn]:
    telemetry = Telemetry(None, MissionFrame((0.0, 0.0)))
    link = MavlinkLink(
        LinkConfig(
            "tcp:127.0.0.1:1",
            target_system=AUTOPILOT,
            signing=SigningConfig(KEY, install=install),
        ),
        telemetry,
    )
    conn = _Conn()
    link._sign(conn, SigningConfig(KEY, install=install))
    link._conn = conn
    return link, conn


def _receive(link: MavlinkLink, conn: _Conn, frame: bytes) -> list[Any]:
    msgs = [m for m in conn.mav.parse_buffer(frame) or [] if m is not None]
    for msg in msgs:
        link._dispatch(msg, 0.0)
    return [m for m in msgs if m.get_type() != "BAD_DATA"]


def test_a_signed_link_drops_and_counts_what_is_not_signed_with_its_key() -> None:
    link, conn = _signed_link(install=False)
    assert link.signing_confirmed
    assert _receive(link, conn, _heartbeat(_autopilot(None))) == []
    # a forgery stamped later than the real sender does not shut it out
    forged = _autopilot(os.urandom(32), 1_900_000_100.0)
    assert _receive(link, conn, _heartbeat(forged)) == []
    assert link.unsigned_messages == 2
    good = _receive(link, conn, _heartbeat(_autopilot(KEY, 1_900_000_000.0)))
    assert [m.get_type() for m in good] == ["HEARTBEAT"]
    assert good[0].get_signed()
    assert link.unsigned_messages == 2
    assert link.foreign_messages == 0


def test_a_replayed_signed_message_is_dropped_and_counted() -> None:
    link, conn = _signed_link(install=False)
    frame = _heartbeat(_autopilot(KEY))
    assert len(_receive(link, conn, frame)) == 1
    assert _receive(link, conn, frame) == []
    assert link.unsigned_messages == 1


def test_what_the_signed_link_sends_is_signed_with_its_key() -> None:
    link, conn = _signed_link(install=False)
    assert link.send(lambda mav: mav.heartbeat_encode(18, 8, 0, 0, 4))
    checker: Any = mavlink2.MAVLink(None)
    checker.signing.secret_key = KEY
    checker.signing.allow_unsigned_callback = lambda mav, msg_id: False
    (msg,) = checker.parse_buffer(bytes(conn.out.data))
    assert msg.get_type() == "HEARTBEAT"
    assert msg.get_signed()


def test_installing_takes_unsigned_until_the_autopilot_signs_then_never() -> None:
    link, conn = _signed_link(install=True)
    assert not link.signing_confirmed
    assert len(_receive(link, conn, _heartbeat(_autopilot(None)))) == 1
    link._keep_signing(10.0)  # SETUP_SIGNING to the pinned autopilot
    checker: Any = mavlink2.MAVLink(None)
    (setup,) = checker.parse_buffer(bytes(conn.out.data))
    assert setup.get_type() == "SETUP_SIGNING"
    assert (setup.target_system, setup.target_component) == (AUTOPILOT, 1)
    assert bytes(setup.secret_key) == KEY
    assert setup.initial_timestamp > timestamp_at(1_700_000_000.0)
    assert _receive(link, conn, _heartbeat(_autopilot(KEY)))
    assert link.signing_confirmed
    assert _receive(link, conn, _heartbeat(_autopilot(None))) == []
    assert link.unsigned_messages == 1

"""MAVLink 2 signing on one simulated vehicle, as ArduCopter does it: SETUP_SIGNING
installs the key (not while armed; all zeros switch it off), then what the vehicle
sends is signed and what it gets unsigned is dropped and counted, except on
SERIAL0 and for RADIO_STATUS.

The endpoint is driven directly over loopback TCP (its own listeners, no thread,
no simulation loop).
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from simulator.params import PelicanParams
from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.cli import build_parser, config_from_args
from simulator.sitl.config import AutopilotConfig
from simulator.sitl.endpoint import Channel, VehicleEndpoint
from simulator.sitl.estimate import BootConfig, SensorBoot
from simulator.sitl.geodetic import GeodeticPoint
from simulator.sitl.signing import timestamp_now
from simulator.sitl.telemetry import TelemetrySource
from tests.unit.simulator.sitl.test_sitl_link import estimate

MAV = mavlink2
SYSID = 1
KEY = bytes(range(1, 33))
ARM = MAV.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196.0


class Client:
    """A ground station on one of the vehicle's serial ports."""

    def __init__(self, endpoint: VehicleEndpoint, serial: int) -> None:
        self.endpoint = endpoint
        self.sock = socket.create_connection(("127.0.0.1", endpoint.ports[serial]))
        channel = None
        deadline = time.monotonic() + 5.0
        while channel is None and time.monotonic() < deadline:
            channel = endpoint.accept(0.0, serial)
        assert channel is not None
        self.channel: Channel = channel
        self.sock.setblocking(False)
        self.mav: Any = mavlink2.MAVLink(None, srcSystem=245, srcComponent=191)
        self.reader: Any = mavlink2.MAVLink(None)
        self.reader.robust_parsing = True
        self.reader.signing.secret_key = KEY  # to tell signed from not
        self.reader.signing.allow_unsigned_callback = lambda mav, msg_id: True

    def sign(self, key: bytes) -> None:
        self.mav.signing.secret_key = key
        self.mav.signing.sign_outgoing = True
        self.mav.signing.timestamp = timestamp_now()

    def send(self, msg: Any) -> None:
        self.sock.sendall(msg.pack(self.mav))
        got: list[Any] = []
        deadline = time.monotonic() + 2.0
        while not got and time.monotonic() < deadline:
            got = self.channel.receive() or []
        self.endpoint.handle(self.channel, got, 0.0)

    def received(self) -> list[Any]:
        self.channel.flush()
        time.sleep(0.02)
        out: list[Any] = []
        try:
            while data := self.sock.recv(65536):
                out += self.reader.parse_buffer(data) or []
        except BlockingIOError:
            pass
        return [m for m in out if m.get_type() != "BAD_DATA"]

    def command(self, command: int, *params: float) -> Any:
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(self.mav.command_long_encode(SYSID, 1, command, 0, *p))
        acks = [m for m in self.received() if m.get_type() == "COMMAND_ACK"]
        return acks[-1] if acks else None

    def setup_signing(self, key: bytes, timestamp: int | None = None) -> None:
        stamp = timestamp_now() if timestamp is None else timestamp
        self.send(self.mav.setup_signing_encode(SYSID, 1, key, stamp))


@pytest.fixture
def endpoint() -> Iterator[VehicleEndpoint]:
    boot = BootConfig(gps_detect_s=0.0, gps_fix_s=0.0, ekf_settle_s=0.0)
    ap = CopterAutopilot(PelicanParams(), AutopilotConfig(), SensorBoot(boot, 0.0), 0)
    ap.update(estimate(0.0, 0.0, 0.0), 0.0, 0.02)
    endpoint = VehicleEndpoint(
        SYSID,
        ap,
        TelemetrySource(ap, GeodeticPoint(47.0, 8.0, 400.0)),
        "127.0.0.1",
        0,
        serial_ports=[0, 0],
    )
    yield endpoint
    endpoint.close()


def test_a_key_installed_drops_unsigned_on_serial1_and_2_but_not_on_serial0(
    endpoint: VehicleEndpoint,
) -> None:
    usb, telem1, telem2 = (Client(endpoint, k) for k in range(3))
    telem1.sign(KEY)
    telem1.setup_signing(KEY)
    assert endpoint.signing

    assert telem2.command(ARM, 1, FORCE) is None  # no answer at all
    assert endpoint.unsigned_dropped == 1
    assert not endpoint.autopilot.armed
    telem2.send(telem2.mav.radio_status_encode(200, 180, 100, 20, 10, 0, 0))
    assert endpoint.unsigned_dropped == 1  # a radio's report is taken unsigned

    ack = telem1.command(ARM, 0)  # signed with the key: answered, signed
    assert ack is not None
    assert ack.get_signed()
    assert endpoint.unsigned_dropped == 1

    ack = usb.command(ARM, 1, FORCE)  # SERIAL0 ("USB") takes anything
    assert ack is not None
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    assert ack.get_signed()
    assert endpoint.autopilot.armed


def test_another_key_or_a_replay_is_dropped(endpoint: VehicleEndpoint) -> None:
    owner, intruder = Client(endpoint, 1), Client(endpoint, 2)
    owner.sign(KEY)
    owner.setup_signing(KEY)
    intruder.sign(os.urandom(32))
    assert intruder.command(ARM, 1, FORCE) is None
    frame = owner.mav.command_long_encode(SYSID, 1, ARM, 0, 1, FORCE, 0, 0, 0, 0, 0)
    packed = frame.pack(owner.mav)
    intruder.sock.sendall(packed)  # the owner's signed frame, replayed twice
    intruder.sock.sendall(packed)
    time.sleep(0.05)
    endpoint.handle(intruder.channel, intruder.channel.receive() or [], 0.0)
    assert endpoint.autopilot.armed  # the first copy is the owner's command
    assert endpoint.unsigned_dropped == 2  # the other key's, and the replay


def test_setup_signing_is_refused_while_armed(endpoint: VehicleEndpoint) -> None:
    gcs = Client(endpoint, 0)
    assert gcs.command(ARM, 1, FORCE).result == MAV.MAV_RESULT_ACCEPTED
    gcs.setup_signing(KEY)
    texts = [m.text for m in gcs.received() if m.get_type() == "STATUSTEXT"]
    assert "ERROR: Won't setup signing when armed" in texts
    assert not endpoint.signing


def test_an_all_zero_key_switches_signing_off(endpoint: VehicleEndpoint) -> None:
    gcs, other = Client(endpoint, 1), Client(endpoint, 2)
    gcs.sign(KEY)
    gcs.setup_signing(KEY)
    assert endpoint.signing
    gcs.setup_signing(bytes(32), timestamp=0)
    assert not endpoint.signing
    ack = other.command(ARM, 1, FORCE)
    assert ack is not None
    assert not ack.get_signed()


def test_the_command_line_takes_a_key_file_and_refuses_a_bad_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    key = tmp_path / "k"
    key.write_bytes(KEY)
    key.chmod(0o600)
    args = build_parser().parse_args(["--signing-key", str(key), "--serial-ports", "3"])
    config = config_from_args(args)
    assert config.signing_key == KEY
    assert config.serial_port(1, 2) == 5773
    assert repr(KEY) not in repr(config)
    key.chmod(0o644)
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(["--signing-key", str(key)])
    assert exit_.value.code == 2
    assert "accessible by group or others" in capsys.readouterr().err
    key.chmod(0o600)
    key.write_bytes(KEY[:20])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--signing-key", str(key)])
    assert "holds 20 bytes, not 32" in capsys.readouterr().err

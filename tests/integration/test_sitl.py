"""``python -m simulator.sitl`` driven over TCP by pymavlink, as a ground station would.

Each test starts the SITL as a subprocess on free loopback ports (never 5760, so
parallel runs do not collide) and stops it by PID at teardown, through the shared
``processes`` fixture. The client side is plain ``mavutil.mavlink_connection``:
it must take the endpoints for ArduCopters without being told anything.
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from pymavlink import mavutil

from tests.conftest import Processes, free_port

pytestmark = pytest.mark.integration

MAV = mavutil.mavlink
VELOCITY_ONLY = 0x0DC7
"""Position, acceleration, yaw and yaw rate ignored: velocity only."""
EKF_POS_HORIZ_ABS = 16


def free_base_port(vehicles: int, offsets: tuple[int, ...] = (0,)) -> int:
    """A base port whose ``base + 10 i + offset`` are all free now."""
    for _ in range(50):
        base = free_port()
        if base + 10 * vehicles > 65535:
            continue
        ports = [base + 10 * i + k for i in range(vehicles) for k in offsets]
        try:
            for port in ports[1:]:
                with socket.socket() as s:
                    s.bind(("127.0.0.1", port))
        except OSError:
            continue
        return base
    raise RuntimeError("no free port range")


def start_sitl(
    processes: Processes, vehicles: int, *extra: str, serial_ports: int = 1
) -> int:
    """Start ``python -m simulator.sitl``; its base port. ``serial_ports`` 3:
    vehicle i's SERIAL1 and SERIAL2 on ``base + 10 i + 2`` and ``+ 3`` too."""
    base = free_base_port(vehicles, (0, 2, 3)[:serial_ports])
    processes.start(
        "sitl",
        "-m",
        "simulator.sitl",
        "--vehicles",
        str(vehicles),
        "--base-port",
        str(base),
        "--serial-ports",
        str(serial_ports),
        *extra,
    )
    return base


class GroundStation:
    """A minimal pymavlink ground station for one vehicle."""

    def __init__(
        self,
        port: int,
        connect_timeout_s: float = 30.0,
        source_system: int = 255,
        source_component: int = 190,
        mav_type: int = MAV.MAV_TYPE_GCS,
    ) -> None:
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1.0):
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.m: Any = mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{port}",
            source_system=source_system,
            source_component=source_component,
        )
        self.mav_type = mav_type
        self.latest: dict[str, Any] = {}
        self.texts: list[str] = []
        self.acks: list[Any] = []
        self.heartbeats = True
        self._last_hb = 0.0
        hb = self.m.wait_heartbeat(timeout=10)
        assert hb is not None, "no HEARTBEAT"
        self._remember(hb)

    def close(self) -> None:
        self.m.close()

    def _remember(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcSystem() != self.m.target_system:
            return
        self.latest[kind] = msg
        if kind == "STATUSTEXT":
            self.texts.append(msg.text)
        elif kind == "COMMAND_ACK":
            self.acks.append(msg)

    def pump(self, duration_s: float = 0.0) -> None:
        """Read for ``duration_s`` (at least once), sending GCS heartbeats at 1 Hz."""
        end = time.monotonic() + duration_s
        while True:
            now = time.monotonic()
            if self.heartbeats and now - self._last_hb >= 1.0:
                self.m.mav.heartbeat_send(
                    self.mav_type, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0
                )
                self._last_hb = now
            msg = self.m.recv_match(blocking=True, timeout=0.02)
            while msg is not None:
                self._remember(msg)
                msg = self.m.recv_match(blocking=False)
            if time.monotonic() >= end:
                return

    def wait(self, predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(
                    f"timed out after {timeout_s} s waiting for {what}"
                )
            self.pump(0.05)

    def command(self, command: int, *params: float, timeout_s: float = 3.0) -> Any:
        """Send a COMMAND_LONG and return its COMMAND_ACK."""
        p = [*params, *[0.0] * (7 - len(params))]
        self.acks.clear()
        self.m.mav.command_long_send(self.m.target_system, 1, command, 0, *p)
        self.wait(
            lambda: any(a.command == command for a in self.acks), timeout_s, "ACK"
        )
        return next(a for a in self.acks if a.command == command)

    def arm(self) -> Any:
        return self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def set_mode(self, mode: int) -> Any:
        return self.command(
            MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode
        )

    @property
    def armed(self) -> bool:
        hb = self.latest["HEARTBEAT"]
        return bool(hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> int:
        return int(self.latest["HEARTBEAT"].custom_mode)

    @property
    def ready(self) -> bool:
        ekf = self.latest.get("EKF_STATUS_REPORT")
        gps = self.latest.get("GPS_RAW_INT")
        return (
            ekf is not None
            and gps is not None
            and bool(ekf.flags & EKF_POS_HORIZ_ABS)
            and gps.fix_type >= 3
        )

    def north_m(self) -> float:
        return float(self.latest["LOCAL_POSITION_NED"].x)

    def height_m(self) -> float:
        return float(self.latest["GLOBAL_POSITION_INT"].relative_alt) / 1000.0

    def speed_mps(self) -> float:
        lp = self.latest["LOCAL_POSITION_NED"]
        return math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2)

    def send_velocity(self, vn: float, ve: float, vd: float) -> None:
        self.m.mav.set_position_target_local_ned_send(
            0,
            self.m.target_system,
            1,
            MAV.MAV_FRAME_LOCAL_NED,
            VELOCITY_ONLY,
            0,
            0,
            0,
            vn,
            ve,
            vd,
            0,
            0,
            0,
            0,
            0,
        )

    def stream_velocity(
        self, vn: float, ve: float, vd: float, duration_s: float, rate_hz: float = 10.0
    ) -> None:
        period = 1.0 / rate_hz
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < duration_s:
            self.send_velocity(vn, ve, vd)
            k += 1
            self.pump(max(0.0, start + k * period - time.monotonic()))

    def wait_ready_after_refusal(self) -> None:
        """Arming is refused with a PreArm reason until GPS and EKF are ready."""
        ack = self.arm()
        assert ack.result in (
            MAV.MAV_RESULT_FAILED,
            MAV.MAV_RESULT_TEMPORARILY_REJECTED,
        )
        self.wait(
            lambda: any(t.startswith("PreArm:") for t in self.texts), 3, "PreArm text"
        )
        self.wait(lambda: self.ready, 20, "GPS fix and EKF position")

    def take_off(self, height_m: float) -> None:
        assert self.set_mode(4).result == MAV.MAV_RESULT_ACCEPTED
        assert self.arm().result == MAV.MAV_RESULT_ACCEPTED
        self.wait(lambda: self.armed and self.mode == 4, 3, "armed in GUIDED")
        ack = self.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height_m)
        assert ack.result == MAV.MAV_RESULT_ACCEPTED
        self.wait(lambda: self.height_m() > height_m - 0.3, 10, "take-off height")
        self.pump(1.0)


def test_two_vehicles_take_off_fly_north_and_land(processes: Processes) -> None:
    base = start_sitl(processes, 2)
    stations = [GroundStation(base), GroundStation(base + 10)]
    results: dict[int, dict[str, float]] = {}
    errors: list[BaseException] = []

    def fly(gcs: GroundStation) -> None:
        try:
            gcs.wait_ready_after_refusal()
            gcs.take_off(5.0)
            start_north = gcs.north_m()
            gcs.stream_velocity(2.0, 0.0, 0.0, 10.0)
            moved = gcs.north_m() - start_north
            assert gcs.set_mode(9).result == MAV.MAV_RESULT_ACCEPTED
            gcs.wait(lambda: not gcs.armed, 20, "disarm after landing")
            results[gcs.m.target_system] = {
                "moved_m": moved,
                "height_m": gcs.height_m(),
                "mode": gcs.mode,
            }
        except BaseException as exc:
            errors.append(exc)

    try:
        assert sorted(g.m.target_system for g in stations) == [1, 2]
        for g in stations:
            hb = g.latest["HEARTBEAT"]
            assert hb.type == MAV.MAV_TYPE_QUADROTOR
            assert hb.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert g.m.flightmode == "STABILIZE"
        threads = [threading.Thread(target=fly, args=(g,)) for g in stations]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        if errors:
            raise errors[0]
        assert sorted(results) == [1, 2]
        for result in results.values():
            assert result["moved_m"] == pytest.approx(20.0, abs=3.0)
            # Landed and disarmed by the land detector; the reported height keeps
            # the barometer's drift (decimetres) in the realistic world.
            assert result["height_m"] < 1.0
            assert result["mode"] == 9
        print(f"moved north: {results}")
    finally:
        for g in stations:
            g.close()


def test_vehicle_stops_when_velocity_targets_stop(processes: Processes) -> None:
    # Calm air and perfect sensors: in the realistic world turbulence and the
    # estimator's own error (about 0.2 m/s rms) keep a hovering vehicle's reported
    # speed around 0.3 m/s, which would blur the 0.3 m/s stop criterion.
    base = start_sitl(processes, 1, "--world", "ideal")
    gcs = GroundStation(base)
    try:
        gcs.wait_ready_after_refusal()
        gcs.take_off(5.0)
        gcs.stream_velocity(2.0, 0.0, 0.0, 4.0)
        stopped_at = time.monotonic()
        # ArduCopter keeps flying the last target until the guided timeout (3 s) ...
        gcs.pump(2.0)
        assert gcs.speed_mps() > 1.5
        # ... then stops and holds.
        gcs.wait(lambda: gcs.speed_mps() < 0.3, 6.0, "the vehicle to stop")
        elapsed = time.monotonic() - stopped_at
        assert 3.0 < elapsed < 3.0 + 3.5
        held = gcs.north_m()
        gcs.pump(2.0)
        assert gcs.north_m() == pytest.approx(held, abs=1.0)
        assert gcs.mode == 4
        assert gcs.armed
    finally:
        gcs.close()


def _raw_v2_frame(msg_id: int, payload: bytes, system: int = 255) -> bytes:
    header = struct.pack(
        "<BBBBBBBHB",
        0xFD,
        len(payload),
        0,
        0,
        0,
        system,
        190,
        msg_id & 0xFFFF,
        msg_id >> 16,
    )
    return header + payload + b"\x12\x34"


def test_bad_input_gets_arducopter_answers_and_endpoint_survives(
    processes: Processes,
) -> None:
    base = start_sitl(processes, 1)
    gcs = GroundStation(base)
    try:
        sock = gcs.m.port
        # Garbage, a frame with a bad checksum, and a message id nobody knows.
        sock.send(bytes(range(256)) * 4)
        sock.send(_raw_v2_frame(0, b"\x00" * 9))
        sock.send(_raw_v2_frame(0xABCDE, b"hello"))
        gcs.pump(0.5)

        takeoff = gcs.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5)
        assert takeoff.result == MAV.MAV_RESULT_FAILED
        assert gcs.arm().result == MAV.MAV_RESULT_FAILED  # not ready yet
        gcs.wait(lambda: gcs.ready, 20, "readiness")

        # Arming in a mode that does not allow it.
        assert gcs.set_mode(9).result == MAV.MAV_RESULT_ACCEPTED
        gcs.texts.clear()
        assert gcs.arm().result == MAV.MAV_RESULT_FAILED
        gcs.wait(lambda: "Arm: Mode not armable" in gcs.texts, 2, "reason")

        # Out-of-range and unknown values.
        arm_two = gcs.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 2)
        assert arm_two.result == MAV.MAV_RESULT_UNSUPPORTED
        assert gcs.set_mode(99).result == MAV.MAV_RESULT_FAILED
        no_custom = gcs.command(MAV.MAV_CMD_DO_SET_MODE, 0, 4)
        assert no_custom.result == MAV.MAV_RESULT_DENIED
        unknown = gcs.command(31999, 1, 2, 3)
        assert unknown.result == MAV.MAV_RESULT_UNSUPPORTED
        interval = gcs.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000)
        assert interval.result == MAV.MAV_RESULT_FAILED
        request = gcs.command(MAV.MAV_CMD_REQUEST_MESSAGE, 9999)
        assert request.result == MAV.MAV_RESULT_FAILED

        assert gcs.set_mode(4).result == MAV.MAV_RESULT_ACCEPTED
        for height in (-5.0, math.nan, 10_000.0):
            ack = gcs.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height)
            assert ack.result == MAV.MAV_RESULT_FAILED  # disarmed, and out of range
        assert gcs.arm().result == MAV.MAV_RESULT_ACCEPTED
        for height in (-5.0, math.nan, 10_000.0):
            ack = gcs.command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height)
            assert ack.result == MAV.MAV_RESULT_FAILED

        # A command for another system: silence.
        gcs.acks.clear()
        gcs.m.mav.command_long_send(
            42, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0
        )
        gcs.pump(1.0)
        assert gcs.acks == []
        assert gcs.armed

        # Requested rates are honoured, on the simulation clock.
        ack = gcs.command(
            MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_ATTITUDE, 500_000
        )
        assert ack.result == MAV.MAV_RESULT_ACCEPTED
        count = 0
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            msg = gcs.m.recv_match(type="ATTITUDE", blocking=True, timeout=0.1)
            count += msg is not None
        assert 3 <= count <= 5

        # Disconnect and reconnect: the vehicle is still there, still armed.
        gcs.close()
        gcs = GroundStation(base)
        gcs.pump(1.5)
        assert gcs.armed
        ack = gcs.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        assert ack.result == MAV.MAV_RESULT_ACCEPTED
        gcs.wait(lambda: not gcs.armed, 3, "disarmed")
    finally:
        gcs.close()
    assert "Traceback" not in processes.log("sitl")


def test_gcs_failsafe_lands_when_heartbeats_stop(processes: Processes) -> None:
    base = start_sitl(processes, 1, "--gcs-timeout", "2", "--land-speed", "1.5")
    gcs = GroundStation(base)
    try:
        gcs.wait(lambda: gcs.ready, 20, "readiness")
        gcs.take_off(3.0)
        gcs.heartbeats = False
        silent_at = time.monotonic()
        gcs.wait(lambda: gcs.mode == 9, 5, "mode LAND")
        assert time.monotonic() - silent_at > 1.5
        assert any("GCS Failsafe" in t for t in gcs.texts)
        gcs.wait(lambda: not gcs.armed, 15, "disarm on the ground")
        assert gcs.height_m() < 1.0
    finally:
        gcs.close()


def test_speed_up_keeps_timeouts_on_the_simulation_clock(processes: Processes) -> None:
    base = start_sitl(processes, 1, "--speed", "4", "--world", "ideal")
    gcs = GroundStation(base)
    try:
        gcs.pump(0.5)
        wall0, boot0 = time.monotonic(), gcs.latest["ATTITUDE"].time_boot_ms
        gcs.pump(2.0)
        wall1, boot1 = time.monotonic(), gcs.latest["ATTITUDE"].time_boot_ms
        assert (boot1 - boot0) / 1000.0 / (wall1 - wall0) == pytest.approx(
            4.0, rel=0.15
        )
        gcs.wait(lambda: gcs.ready, 10, "readiness")
        gcs.take_off(5.0)
        gcs.stream_velocity(2.0, 0.0, 0.0, 1.5)
        stopped_at = time.monotonic()
        gcs.pump(0.5)  # 2 s of sim time: still flying the last target
        assert gcs.speed_mps() > 1.5
        gcs.wait(lambda: gcs.speed_mps() < 0.3, 3.0, "the vehicle to stop")
        assert time.monotonic() - stopped_at > 0.75  # the 3 s guided timeout, / 4
    finally:
        gcs.close()


def test_a_port_in_use_is_reported(processes: Processes) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        proc = processes.start("sitl", "-m", "simulator.sitl", "--base-port", str(port))
        assert proc.wait(30) == 1
    assert "cannot listen" in processes.log("sitl")


def test_attitude_targets_fly_the_vehicle(processes: Processes) -> None:
    # Calm air: with attitude targets nothing holds the position, so in the
    # realistic world the wind's drift would swamp what the tilt does.
    base = start_sitl(processes, 1, "--world", "ideal")
    gcs = GroundStation(base)
    try:
        gcs.wait(lambda: gcs.ready, 20, "readiness")
        gcs.take_off(4.0)
        start_north, start_height = gcs.north_m(), gcs.height_m()
        # Nose down 0.1 rad, heading north, thrust 0.5 (ArduCopter: hold height);
        # the attitude, thrust and body-rate fields are used, rates ignored.
        half = -0.05
        q = [math.cos(half), 0.0, math.sin(half), 0.0]
        mask = 0b0000_0111
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            gcs.m.mav.set_attitude_target_send(
                0, gcs.m.target_system, 1, mask, q, 0, 0, 0, 0.5
            )
            gcs.pump(0.1)
        assert gcs.latest["ATTITUDE"].pitch == pytest.approx(-0.1, abs=0.03)
        assert gcs.north_m() - start_north > 2.0
        assert gcs.height_m() == pytest.approx(start_height, abs=1.0)
    finally:
        gcs.close()


def test_gcs_failsafe_watches_sysid_mygcs_not_the_gcs_type(
    processes: Processes,
) -> None:
    # The vehicle agent: MAV_TYPE_ONBOARD_CONTROLLER, system 245, component 191.
    base = start_sitl(
        processes, 1, "--gcs-sysid", "245", "--gcs-timeout", "2", "--world", "ideal"
    )
    agent = GroundStation(
        base,
        source_system=245,
        source_component=191,
        mav_type=MAV.MAV_TYPE_ONBOARD_CONTROLLER,
    )
    bystander = GroundStation(base)  # a MAV_TYPE_GCS at 255 that keeps beating
    stop = threading.Event()

    def keep_beating() -> None:
        while not stop.is_set():
            bystander.pump(0.2)

    thread = threading.Thread(target=keep_beating)
    thread.start()
    try:
        agent.wait(lambda: agent.ready, 20, "readiness")
        agent.take_off(3.0)
        agent.heartbeats = False
        silent_at = time.monotonic()
        agent.wait(lambda: agent.mode == 9, 5, "mode LAND")
        assert time.monotonic() - silent_at > 1.5
        assert any("GCS Failsafe" in t for t in agent.texts)
    finally:
        stop.set()
        thread.join(5)
        agent.close()
        bystander.close()


def _param(gcs: GroundStation, name: str, value: float) -> float:
    """PARAM_SET ``name`` and return the value the vehicle answers with."""
    gcs.latest.pop("PARAM_VALUE", None)
    gcs.m.param_set_send(name, value)

    def answered() -> bool:
        msg = gcs.latest.get("PARAM_VALUE")
        return msg is not None and msg.param_id == name

    gcs.wait(answered, 3, f"PARAM_VALUE {name}")
    return float(gcs.latest["PARAM_VALUE"].param_value)


def test_low_battery_origin_home_and_parameters(processes: Processes) -> None:
    base = start_sitl(processes, 1, "--world", "ideal", "--battery-initial", "0.25")
    gcs = GroundStation(base)
    try:
        gcs.wait(lambda: "BATTERY_STATUS" in gcs.latest, 5, "BATTERY_STATUS")
        battery = gcs.latest["BATTERY_STATUS"]
        assert battery.battery_remaining == pytest.approx(25, abs=1)
        assert battery.voltages[0] / 1000.0 == pytest.approx(10.75, abs=0.1)
        gcs.wait(lambda: "SYS_STATUS" in gcs.latest, 3, "SYS_STATUS")
        assert gcs.latest["SYS_STATUS"].battery_remaining == pytest.approx(25, abs=1)

        gcs.wait(lambda: gcs.ready, 20, "readiness")
        gcs.latest.pop("GPS_GLOBAL_ORIGIN", None)
        ack = gcs.command(MAV.MAV_CMD_REQUEST_MESSAGE, 49)
        assert ack.result == MAV.MAV_RESULT_ACCEPTED
        gcs.wait(lambda: "GPS_GLOBAL_ORIGIN" in gcs.latest, 3, "GPS_GLOBAL_ORIGIN")
        origin = gcs.latest["GPS_GLOBAL_ORIGIN"]
        # LOCAL_POSITION_NED's zero is the origin: the global position is the
        # origin moved by the local one (1e-7 deg of latitude is 1.1 cm).
        gcs.pump(0.3)
        lp, gp = gcs.latest["LOCAL_POSITION_NED"], gcs.latest["GLOBAL_POSITION_INT"]
        north_m = (gp.lat - origin.latitude) * 1e-7 * math.pi / 180.0 * 6_378_100.0
        assert north_m == pytest.approx(lp.x, abs=0.05)
        assert gp.alt - origin.altitude == pytest.approx(-lp.z * 1000.0, abs=50)

        assert gcs.set_mode(4).result == MAV.MAV_RESULT_ACCEPTED
        gcs.latest.pop("HOME_POSITION", None)
        assert gcs.arm().result == MAV.MAV_RESULT_ACCEPTED  # home is set again
        gcs.wait(lambda: "HOME_POSITION" in gcs.latest, 3, "HOME_POSITION")
        home, lp = gcs.latest["HOME_POSITION"], gcs.latest["LOCAL_POSITION_NED"]
        assert (home.x, home.y, home.z) == pytest.approx((lp.x, lp.y, lp.z), abs=0.1)

        assert _param(gcs, "GUID_TIMEOUT", 1.0) == pytest.approx(1.0)
        assert _param(gcs, "RTL_ALT", 5000) == 1500  # read-only: unchanged
        assert _param(gcs, "FS_GCS_TIMEOUT", 500) == pytest.approx(5.0)  # range
        assert _param(gcs, "MAV_GCS_SYSID", 245) == 245
        gcs.m.param_fetch_one("MAV_GCS_SYSID")
        gcs.pump(0.5)
        assert gcs.latest["PARAM_VALUE"].param_value == 245
    finally:
        gcs.close()


def test_thrust_as_thrust_takes_off_and_levels_after_the_timeout(
    processes: Processes,
) -> None:
    base = start_sitl(processes, 1, "--world", "ideal")
    gcs = GroundStation(base)
    try:
        gcs.wait(lambda: gcs.ready, 20, "readiness")
        assert _param(gcs, "GUID_OPTIONS", 8) == 8
        assert gcs.set_mode(4).result == MAV.MAV_RESULT_ACCEPTED
        assert gcs.arm().result == MAV.MAV_RESULT_ACCEPTED
        start_height = gcs.height_m()
        # Level, facing north, the attitude and thrust used and rates ignored;
        # collective thrust a little above the Pelican's hover throttle (0.59).
        level = [1.0, 0.0, 0.0, 0.0]
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            gcs.m.mav.set_attitude_target_send(
                0, gcs.m.target_system, 1, 0b0000_0111, level, 0, 0, 0, 0.67
            )
            gcs.pump(0.1)
        assert gcs.height_m() - start_height > 1.0
        assert gcs.latest["VFR_HUD"].throttle == 67
        # No more targets: after GUID_TIMEOUT (3 s) the vehicle holds its height.
        stopped_at = time.monotonic()
        gcs.wait(
            lambda: (
                abs(gcs.latest["LOCAL_POSITION_NED"].vz) < 0.2
                and time.monotonic() - stopped_at > 3.0
            ),
            8,
            "the climb to stop",
        )
        held = gcs.height_m()
        gcs.pump(2.0)
        assert gcs.height_m() == pytest.approx(held, abs=0.5)
        assert gcs.mode == 4
        assert gcs.armed
    finally:
        gcs.close()

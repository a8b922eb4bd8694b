"""The MAVLink 2 endpoint of one simulated vehicle: TCP clients in, answers out.

:class:`VehicleEndpoint` owns the vehicle's listening socket and its connected
clients (:class:`Channel`, one per TCP connection, each with its own parser,
sequence numbers and stream rates, as ArduPilot keeps per-channel state), and
turns the messages it receives into calls on the vehicle's
:class:`~simulator.sitl.autopilot.CopterAutopilot`. It does no waiting of its own:
the SITL loop (:mod:`simulator.sitl.server`) owns the selector and the clock and
calls :meth:`VehicleEndpoint.accept`, :meth:`Channel.receive`,
:meth:`Channel.flush` and :meth:`VehicleEndpoint.send_telemetry`.

What a client gets for what it sends, following ArduCopter:

- a frame with a bad checksum, bytes that are no frame, a message this dialect
  does not know, a message for another system or component: silence;
- COMMAND_LONG / COMMAND_INT: always a COMMAND_ACK on the same channel, with
  ``MAV_RESULT_UNSUPPORTED`` for a command the SITL does not implement;
- SET_MODE: a COMMAND_ACK for MAV_CMD_DO_SET_MODE (ArduPilot does the same);
- HEARTBEAT: from system ``SYSID_MYGCS``, whatever its MAV_TYPE, it is the
  ground station's (the GCS failsafe's clock); from any other system, nothing;
- MAV_CMD_COMPONENT_ARM_DISARM: param2 2989 or 21196 forces arming, only 21196
  forces disarming (``GCS.h`` ``magic_force_arm_value``,
  ``magic_force_arm_disarm_value``);
- SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET: no answer; honoured only in
  GUIDED and only for the masks :mod:`simulator.sitl.setpoints` decodes;
- PARAM_REQUEST_LIST / _READ: PARAM_VALUE from :mod:`simulator.sitl.parameters`
  (an unknown name: silence); PARAM_SET of a writable parameter: the new value on
  every channel (``GCS::send_parameter_value``), in force at once; of any other
  parameter, or with a value out of range or not finite: the unchanged value, on
  the channel that asked;
- MISSION_REQUEST_LIST: MISSION_COUNT 0 (the SITL flies no missions);
- GPS_GLOBAL_ORIGIN: sent on every channel once the EKF origin is set, and on
  MAV_CMD_REQUEST_MESSAGE;
- SETUP_SIGNING: the vehicle's MAVLink 2 signing key, in force at once on every
  channel (refused while armed, with ArduCopter's STATUSTEXT; an all-zero key with
  timestamp 0 switches signing off). With a key every channel signs what it
  sends, and a message without a valid signature is silence (counted in
  ``unsigned_dropped``) except on SERIAL0 and for RADIO_STATUS
  (:mod:`simulator.sitl.signing`).

What one client sends goes on to the others as ArduPilot routes between its
ports (:mod:`simulator.sitl.routing`): heartbeats to every other client,
untargeted messages to the other clients that have spoken, addressed ones to the
client their target was heard on.

A vehicle listens on its SERIAL0 port and, with ``serial_ports``, on its SERIAL1
and SERIAL2 ports too (ArduCopter SITL's 5760, 5762 and 5763 + 10 i); each port
takes several clients, each a :class:`Channel` that knows its serial port.

A handler that raises is logged and the message dropped: one bad message must not
bring down the other vehicles of the process. pymavlink is used here and in
:mod:`simulator.sitl.telemetry` only.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import math
import socket
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from simulator.sitl.autopilot import CopterAutopilot
from simulator.sitl.modes import FLAG_CUSTOM_MODE_ENABLED, CopterMode
from simulator.sitl.parameters import apply_parameter, parameters_for
from simulator.sitl.routing import Routes
from simulator.sitl.setpoints import decode_attitude_target, decode_velocity_target
from simulator.sitl.signing import accepts_unsigned, timestamp_now
from simulator.sitl.telemetry import (
    REQUESTABLE,
    StreamSchedule,
    TelemetrySource,
    VehicleSnapshot,
)
from simulator.sitl.wire import FORCE_ARM_MAGIC, FORCE_MAGIC, MavResult, Severity

__all__ = ["Channel", "Listener", "VehicleEndpoint"]

_log = logging.getLogger(__name__)

COMPONENT_ID = 1
"""MAV_COMP_ID_AUTOPILOT1."""
MAX_OUTPUT_BYTES = 256 * 1024
"""A client that reads slower than this much backlog loses messages (like a full
radio link), it does not stall the simulation."""
MAX_CLIENTS = 8
"""Connections served at once per vehicle; more are refused (closed)."""
PARAM_INDEX_UNKNOWN = 65535
"""PARAM_VALUE's ``param_index`` when answering a PARAM_SET (ArduPilot's -1)."""

_DATA_STREAMS: dict[int, tuple[int, ...]] = {
    mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mavlink2.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT,
    ),
    mavlink2.MAV_DATA_STREAM_POSITION: (
        mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    mavlink2.MAV_DATA_STREAM_EXTRA1: (mavlink2.MAVLINK_MSG_ID_ATTITUDE,),
    mavlink2.MAV_DATA_STREAM_EXTRA2: (mavlink2.MAVLINK_MSG_ID_VFR_HUD,),
    mavlink2.MAV_DATA_STREAM_EXTRA3: (
        mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS,
        mavlink2.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
    ),
}
"""The legacy REQUEST_DATA_STREAM groups, as ArduCopter fills them."""


class Channel:
    """One connected client: socket, parser, encoder, backlog and stream rates.

    Args:
        sock: the accepted, non-blocking socket.
        system_id: the vehicle's MAVLink system id.
        now_s: sim time of the connection [s].
        serial: the vehicle's serial port it came in on (0: SERIAL0).
    """

    def __init__(
        self, sock: socket.socket, system_id: int, now_s: float, serial: int = 0
    ) -> None:
        self.sock = sock
        self.serial = serial
        self.fd = sock.fileno()
        self.peer = "?"
        with contextlib.suppress(OSError):
            name = sock.getpeername()
            self.peer = f"{name[0]}:{name[1]}" if isinstance(name, tuple) else str(name)
        self._out = bytearray()
        self.dropped = 0
        self.closed = False
        self.mav: Any = mavlink2.MAVLink(
            self, srcSystem=system_id, srcComponent=COMPONENT_ID
        )
        self.mav.robust_parsing = True
        self.schedule = StreamSchedule(now_s)

    # pymavlink calls write() with each packed frame.
    def write(self, data: bytes) -> None:
        """Queue an encoded frame; dropped when the backlog is full."""
        if len(self._out) + len(data) > MAX_OUTPUT_BYTES:
            self.dropped += 1
            return
        self._out += data

    def send(self, msg: Any) -> None:
        """Encode ``msg`` with this channel's sequence numbers and queue it."""
        if not self.closed:
            self.mav.send(msg)

    @property
    def wants_write(self) -> bool:
        """Bytes are waiting for the socket."""
        return bool(self._out) and not self.closed

    def flush(self) -> None:
        """Write what the socket takes now; close the channel on a socket error."""
        if not self._out or self.closed:
            return
        try:
            sent = self.sock.send(self._out)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self.close()
            return
        del self._out[:sent]

    def receive(self) -> list[Any] | None:
        """Read and parse what arrived; None when the client has gone."""
        try:
            data = self.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            return None
        if not data:
            return None
        try:
            msgs = self.mav.parse_buffer(data)
        except Exception:
            # robust_parsing turns bad frames into BAD_DATA; this is the net under
            # a parser bug, so that garbage never takes the endpoint down.
            _log.debug("unparsable bytes from %s", self.peer, exc_info=True)
            return []
        return list(msgs) if msgs else []

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if not self.closed:
            self.closed = True
            with contextlib.suppress(OSError):
                self.sock.close()


@dataclass(frozen=True)
class Listener:
    """One listening port of a vehicle: its SERIAL ``serial``."""

    endpoint: VehicleEndpoint
    serial: int
    sock: socket.socket


class VehicleEndpoint:
    """The TCP MAVLink endpoint of one vehicle.

    Args:
        system_id: the vehicle's MAVLink system id (1 + index).
        autopilot: its autopilot.
        telemetry: its telemetry source.
        host: address to listen on.
        port: TCP port (5760 + 10 index by convention): SERIAL0.
        serial_ports: the TCP ports of SERIAL1, SERIAL2... (none by default).
        signing_key: the signing key from the start (None: none until a
            SETUP_SIGNING).

    The parameters it serves are those of ``autopilot.config``
    (:func:`~simulator.sitl.parameters.parameters_for`).
    """

    def __init__(
        self,
        system_id: int,
        autopilot: CopterAutopilot,
        telemetry: TelemetrySource,
        host: str,
        port: int,
        serial_ports: Sequence[int] = (),
        signing_key: bytes | None = None,
    ) -> None:
        self.system_id = system_id
        self.autopilot = autopilot
        self._params = parameters_for(system_id, autopilot.config)
        self._param_index = {p.name: k for k, p in enumerate(self._params)}
        self.telemetry = telemetry
        self.channels: list[Channel] = []
        self._home_announced = 0
        self._origin_announced = False
        self.listeners: list[Listener] = []
        try:
            for serial, number in enumerate((port, *serial_ports)):
                self.listeners.append(Listener(self, serial, _listen(host, number)))
        except OSError:
            for bound in self.listeners:
                bound.sock.close()
            raise
        self.listener = self.listeners[0].sock
        self.port = int(self.listener.getsockname()[1])
        self._signing_key: bytes | None = None
        self._signing_timestamp = 0
        self.unsigned_dropped = 0
        """Messages dropped for want of a valid signature."""
        self.routes: Routes[Channel] = Routes(system_id, COMPONENT_ID)
        """Which client carries which sender (:mod:`simulator.sitl.routing`)."""
        self.forwarded = 0
        """Messages forwarded from one client to another."""
        if signing_key is not None:
            self._install_key(signing_key, timestamp_now())
        self._handlers: dict[str, Callable[[Channel, Any, float], None]] = {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target,
            "SET_ATTITUDE_TARGET": self._on_attitude_target,
            "REQUEST_DATA_STREAM": self._on_request_data_stream,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "MISSION_REQUEST_LIST": self._on_mission_request_list,
            "SETUP_SIGNING": self._on_setup_signing,
        }
        self._commands: dict[
            int, Callable[[Channel, list[float], float], MavResult]
        ] = {
            mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            mavlink2.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            mavlink2.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            mavlink2.MAV_CMD_NAV_LAND: self._cmd_land,
            mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._cmd_rtl,
            mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            mavlink2.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_capabilities,
        }

    # ------------------------------------------------------------ connections
    @property
    def ports(self) -> list[int]:
        """The TCP port of each serial port, SERIAL0 first."""
        return [int(bound.sock.getsockname()[1]) for bound in self.listeners]

    def accept(self, now_s: float, serial: int = 0) -> Channel | None:
        """Accept a waiting client on SERIAL ``serial``; None if there was none
        or it was refused."""
        try:
            sock, _ = self.listeners[serial].sock.accept()
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            _log.warning("accept failed on port %d", self.port, exc_info=True)
            return None
        if len(self.channels) >= MAX_CLIENTS:
            sock.close()
            return None
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        channel = Channel(sock, self.system_id, now_s, serial)
        self._sign(channel)
        # A new ground station learns where home is without asking.
        channel.schedule.request_once(mavlink2.MAVLINK_MSG_ID_HOME_POSITION)
        self.channels.append(channel)
        _log.info(
            "vehicle %d: client %s connected on SERIAL%d",
            self.system_id,
            channel.peer,
            serial,
        )
        return channel

    def drop(self, channel: Channel) -> None:
        """Forget a channel whose client has gone."""
        channel.close()
        self.routes.forget(channel)
        if channel in self.channels:
            self.channels.remove(channel)
            _log.info("vehicle %d: client %s left", self.system_id, channel.peer)

    def close(self) -> None:
        """Close every client and the listener."""
        for channel in list(self.channels):
            self.drop(channel)
        for bound in self.listeners:
            bound.sock.close()

    # ----------------------------------------------------------------- signing
    @property
    def signing(self) -> bool:
        """A signing key is in force."""
        return self._signing_key is not None

    def _install_key(self, key: bytes | None, timestamp: int) -> None:
        """Put ``key`` (None: signing off) in force on every channel."""
        self._signing_key = key
        self._signing_timestamp = timestamp
        for channel in self.channels:
            self._sign(channel)

    def _sign(self, channel: Channel) -> None:
        """Sign what ``channel`` sends and check what it receives, or neither."""
        signing = channel.mav.signing
        if self._signing_key is None:
            signing.secret_key = None
            signing.sign_outgoing = False
            signing.allow_unsigned_callback = None
            return
        signing.secret_key = self._signing_key
        if channel.mav.check_signature.__name__ != "verified_first":
            channel.mav.check_signature = _signature_first(channel.mav)
        signing.sign_outgoing = True
        signing.link_id = channel.serial
        signing.timestamp = max(
            self._signing_timestamp,
            *(c.mav.signing.timestamp for c in self.channels if c is not channel),
            signing.timestamp,
        )
        signing.allow_unsigned_callback = lambda mav, msg_id: self._take_unsigned(
            channel, msg_id
        )

    def _take_unsigned(self, channel: Channel, msg_id: int) -> bool:
        """pymavlink's question about a message without a valid signature."""
        if accepts_unsigned(channel.serial, msg_id):
            return True
        self.unsigned_dropped += 1
        if self.unsigned_dropped == 1 or self.unsigned_dropped % 1000 == 0:
            _log.info(
                "vehicle %d: dropped message id %d from %s on SERIAL%d: not signed "
                "with the key (%d so far)",
                self.system_id,
                msg_id,
                channel.peer,
                channel.serial,
                self.unsigned_dropped,
            )
        return False

    def _on_setup_signing(self, channel: Channel, msg: Any, now_s: float) -> None:
        del now_s
        if not self._for_me(msg):
            return
        if self.autopilot.armed:
            for other in self.channels:
                other.send(
                    other.mav.statustext_encode(
                        int(Severity.CRITICAL), b"ERROR: Won't setup signing when armed"
                    )
                )
            return
        key = bytes(msg.secret_key)
        timestamp = int(msg.initial_timestamp)
        if timestamp == 0 and not any(key):
            self._install_key(None, 0)
            _log.info("vehicle %d: signing off (from %s)", self.system_id, channel.peer)
            return
        self._install_key(key, timestamp)
        _log.info(
            "vehicle %d: signing key installed by %s on SERIAL%d",
            self.system_id,
            channel.peer,
            channel.serial,
        )

    # --------------------------------------------------------------- incoming
    def handle(self, channel: Channel, msgs: list[Any], now_s: float) -> None:
        """Act on messages received on ``channel`` at sim time ``now_s``."""
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                continue
            self._forward(channel, msg)
            handler = self._handlers.get(msg.get_type())
            if handler is None or msg.get_srcSystem() == self.system_id:
                continue
            try:
                handler(channel, msg, now_s)
            except Exception:
                _log.exception(
                    "vehicle %d: %s from %s dropped", self.system_id, msg, channel.peer
                )

    def _forward(self, channel: Channel, msg: Any) -> None:
        """Learn the sender's route and pass ``msg`` on, as it came, to the
        clients :meth:`Routes.destinations` names."""
        source = (int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        self.routes.learn(channel, *source)
        target = None
        if "target_system" in msg.fieldnames:
            target = (
                int(msg.target_system),
                int(getattr(msg, "target_component", 0)),
            )
        destinations = self.routes.destinations(
            channel, self.channels, int(msg.get_msgId()), source, target
        )
        if not destinations:
            return
        frame = bytes(msg.get_msgbuf())
        for other in destinations:
            if not other.closed:
                other.write(frame)
                self.forwarded += 1

    def _for_me(self, msg: Any) -> bool:
        system = int(getattr(msg, "target_system", 0))
        component = int(getattr(msg, "target_component", 0))
        return system in (0, self.system_id) and component in (0, COMPONENT_ID)

    def _on_heartbeat(self, channel: Channel, msg: Any, now_s: float) -> None:
        del channel
        self.autopilot.gcs_heartbeat(int(msg.get_srcSystem()), now_s)

    def _ack(self, channel: Channel, msg: Any, command: int, result: MavResult) -> None:
        channel.send(
            channel.mav.command_ack_encode(
                command, int(result), 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    def _run_command(
        self,
        channel: Channel,
        msg: Any,
        command: int,
        params: list[float],
        now_s: float,
    ) -> None:
        if not self._for_me(msg):
            return
        action = self._commands.get(command)
        result = (
            MavResult.UNSUPPORTED if action is None else action(channel, params, now_s)
        )
        self._ack(channel, msg, command, result)

    def _on_command_long(self, channel: Channel, msg: Any, now_s: float) -> None:
        params = [
            float(msg.param1),
            float(msg.param2),
            float(msg.param3),
            float(msg.param4),
            float(msg.param5),
            float(msg.param6),
            float(msg.param7),
        ]
        self._run_command(channel, msg, int(msg.command), params, now_s)

    def _on_command_int(self, channel: Channel, msg: Any, now_s: float) -> None:
        params = [
            float(msg.param1),
            float(msg.param2),
            float(msg.param3),
            float(msg.param4),
            float(msg.x),
            float(msg.y),
            float(msg.z),
        ]
        self._run_command(channel, msg, int(msg.command), params, now_s)

    def _on_set_mode(self, channel: Channel, msg: Any, now_s: float) -> None:
        if int(msg.target_system) not in (0, self.system_id):
            return
        if int(msg.base_mode) & FLAG_CUSTOM_MODE_ENABLED:
            result = self.autopilot.set_mode(int(msg.custom_mode), now_s)
        else:
            result = MavResult.DENIED
        self._ack(channel, msg, mavlink2.MAV_CMD_DO_SET_MODE, result)

    def _on_position_target(self, channel: Channel, msg: Any, now_s: float) -> None:
        del channel
        if not self._for_me(msg):
            return
        target = decode_velocity_target(
            int(msg.type_mask),
            int(msg.coordinate_frame),
            (float(msg.vx), float(msg.vy), float(msg.vz)),
            float(msg.yaw),
            float(msg.yaw_rate),
        )
        if target is not None:
            self.autopilot.velocity_target(target, now_s)

    def _on_attitude_target(self, channel: Channel, msg: Any, now_s: float) -> None:
        del channel
        if not self._for_me(msg):
            return
        target = decode_attitude_target(
            int(msg.type_mask),
            [float(v) for v in msg.q],
            float(msg.body_yaw_rate),
            float(msg.thrust),
        )
        if target is not None:
            self.autopilot.attitude_target(target, now_s)

    def _on_request_data_stream(self, channel: Channel, msg: Any, now_s: float) -> None:
        if not self._for_me(msg):
            return
        stream = int(msg.req_stream_id)
        rate_hz = int(msg.req_message_rate)
        groups = (
            list(_DATA_STREAMS.values())
            if stream == mavlink2.MAV_DATA_STREAM_ALL
            else [_DATA_STREAMS.get(stream, ())]
        )
        interval_us = 1e6 / rate_hz if msg.start_stop and rate_hz > 0 else -1.0
        for group in groups:
            for msg_id in group:
                channel.schedule.set_interval(msg_id, interval_us, now_s)

    # -------------------------------------------------------------- parameters
    def _send_param(
        self, channel: Channel, index: int, reported_index: int | None = None
    ) -> None:
        p = self._params[index]
        channel.send(
            channel.mav.param_value_encode(
                p.name.encode(),
                p.value,
                p.param_type,
                len(self._params),
                index if reported_index is None else reported_index,
            )
        )

    def _on_param_request_list(self, channel: Channel, msg: Any, now_s: float) -> None:
        del now_s
        if self._for_me(msg):
            for index in range(len(self._params)):
                self._send_param(channel, index)

    @staticmethod
    def _param_name(raw: Any) -> str:
        if isinstance(raw, bytes):
            raw = raw.decode("ascii", errors="replace")
        return str(raw).rstrip("\x00")

    def _on_param_request_read(self, channel: Channel, msg: Any, now_s: float) -> None:
        del now_s
        if not self._for_me(msg):
            return
        index = int(msg.param_index)
        if index < 0:
            index = self._param_index.get(self._param_name(msg.param_id), -1)
        if 0 <= index < len(self._params):
            self._send_param(channel, index)

    def _on_param_set(self, channel: Channel, msg: Any, now_s: float) -> None:
        del now_s
        if not self._for_me(msg):
            return
        name = self._param_name(msg.param_id)
        index = self._param_index.get(name)
        if index is None:
            return
        config = apply_parameter(self.autopilot.config, name, float(msg.param_value))
        if config is None:
            # The unchanged value tells the client the set did not take.
            self._send_param(channel, index, PARAM_INDEX_UNKNOWN)
            return
        self.autopilot.reconfigure(config)
        self._params = parameters_for(self.system_id, config)
        _log.info(
            "vehicle %d: %s set to %g", self.system_id, name, self._params[index].value
        )
        for other in self.channels:
            self._send_param(other, index, PARAM_INDEX_UNKNOWN)

    def _on_mission_request_list(
        self, channel: Channel, msg: Any, now_s: float
    ) -> None:
        """No missions here: an empty list, so a GCS's mission download ends."""
        del now_s
        if self._for_me(msg):
            channel.send(
                channel.mav.mission_count_encode(
                    msg.get_srcSystem(),
                    msg.get_srcComponent(),
                    0,
                    int(getattr(msg, "mission_type", 0)),
                )
            )

    # ---------------------------------------------------------------- commands
    def _cmd_arm_disarm(
        self, channel: Channel, p: list[float], now_s: float
    ) -> MavResult:
        del channel
        if p[0] == 1.0:
            force_arm = p[1] in (FORCE_ARM_MAGIC, FORCE_MAGIC)
            return self.autopilot.arm(now_s, force=force_arm)
        if p[0] == 0.0:
            return self.autopilot.disarm(now_s, force=p[1] == FORCE_MAGIC)
        return MavResult.UNSUPPORTED

    def _cmd_takeoff(self, channel: Channel, p: list[float], now_s: float) -> MavResult:
        del channel
        return self.autopilot.takeoff(p[6], now_s)

    def _cmd_set_mode(
        self, channel: Channel, p: list[float], now_s: float
    ) -> MavResult:
        del channel
        if not (math.isfinite(p[0]) and math.isfinite(p[1])):
            return MavResult.DENIED
        if int(p[0]) & FLAG_CUSTOM_MODE_ENABLED:
            return self.autopilot.set_mode(p[1], now_s)
        return MavResult.DENIED

    def _cmd_land(self, channel: Channel, p: list[float], now_s: float) -> MavResult:
        del channel, p
        return self.autopilot.set_mode(CopterMode.LAND, now_s)

    def _cmd_rtl(self, channel: Channel, p: list[float], now_s: float) -> MavResult:
        del channel, p
        return self.autopilot.set_mode(CopterMode.RTL, now_s)

    def _cmd_set_message_interval(
        self, channel: Channel, p: list[float], now_s: float
    ) -> MavResult:
        if not (math.isfinite(p[0]) and p[0].is_integer()):
            return MavResult.FAILED
        msg_id = int(p[0])
        if channel.schedule.interval_s(msg_id) is None and msg_id not in REQUESTABLE:
            return MavResult.FAILED
        if not channel.schedule.set_interval(msg_id, p[1], now_s):
            return MavResult.FAILED if msg_id not in REQUESTABLE else MavResult.DENIED
        return MavResult.ACCEPTED

    def _cmd_request_message(
        self, channel: Channel, p: list[float], now_s: float
    ) -> MavResult:
        del now_s
        if (
            not (math.isfinite(p[0]) and p[0].is_integer())
            or int(p[0]) not in REQUESTABLE
        ):
            return MavResult.FAILED
        channel.schedule.request_once(int(p[0]))
        return MavResult.ACCEPTED

    def _cmd_capabilities(
        self, channel: Channel, p: list[float], now_s: float
    ) -> MavResult:
        del p, now_s
        channel.schedule.request_once(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        return MavResult.ACCEPTED

    # --------------------------------------------------------------- outgoing
    def send_telemetry(self, snap: VehicleSnapshot) -> None:
        """Queue what is due on every channel, status texts and home changes."""
        texts = self.autopilot.take_status_texts()
        announce_home = self.autopilot.home_changes != self._home_announced
        self._home_announced = self.autopilot.home_changes
        announce_origin = (
            not self._origin_announced and self.autopilot.ekf_origin_enu_m is not None
        )
        self._origin_announced |= announce_origin
        for channel in self.channels:
            mav = channel.mav
            for text in texts:
                channel.send(
                    mav.statustext_encode(int(text.severity), text.text.encode()[:50])
                )
            due = channel.schedule.due(snap.now_s)
            if announce_home:
                due.append(mavlink2.MAVLINK_MSG_ID_HOME_POSITION)
            if announce_origin:
                due.append(mavlink2.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
            for msg_id in due:
                msg = self.telemetry.build(msg_id, mav, snap)
                if msg is not None:
                    channel.send(msg)


def _listen(host: str, port: int) -> socket.socket:
    """A non-blocking TCP socket listening on ``host:port``."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
        sock.listen(4)
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


def _signature_first(mav: Any) -> Callable[[bytearray, int, int], bool]:
    """pymavlink's signature check, the signature verified first, as ArduPilot's
    is: pymavlink (2.4) records a message's timestamp as its stream's before it
    verifies the signature, so one forged message with a late timestamp would
    make it refuse the real sender's (as replays)."""
    check = mav.check_signature

    def verified_first(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        digest = hashlib.sha256(mav.signing.secret_key + bytes(msgbuf[:-6]))
        if digest.digest()[:6] != bytes(msgbuf[-6:]):
            return False
        return bool(check(msgbuf, src_system, src_component))

    return verified_first

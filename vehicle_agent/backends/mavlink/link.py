"""The MAVLink link to one autopilot: connection, reader thread, commands with acks.

``MavlinkLink`` owns a pymavlink connection (any connection string pymavlink
takes: ``tcp:HOST:PORT``, ``udpin:``/``udpout:``/``udp:``, a serial device with
its baud rate) and one reader thread that

- (re)connects: a failed connection is retried every ``reconnect_s``; a link whose
  autopilot heartbeat has been silent for twice ``link_timeout_s`` is closed and
  opened anew (a TCP peer that went away without a FIN);
- discovers the autopilot's system id from its first heartbeat (unless given) and
  then listens to that system's autopilot component only;
- asks for the telemetry streams with MAV_CMD_SET_MESSAGE_INTERVAL after every
  (re)connection, and again while position reports do not come;
- folds telemetry into a ``Telemetry``, logs every STATUSTEXT, and hands
  COMMAND_ACK and PARAM_VALUE to the thread waiting for them.

Commands (``command``) are COMMAND_LONG transactions, one at a time: each waits
``ack_timeout_s`` for its COMMAND_ACK (longer while the autopilot answers
IN_PROGRESS), is resent up to ``retries`` times with ``confirmation`` counting the
tries, and returns the result code with the autopilot's own explanation (the
STATUSTEXTs of warning severity or worse that arrived meanwhile). A refusal is
not retried: only silence is. IN_PROGRESS extends the wait up to
``in_progress_max_s`` in all. ``command_now`` (the forced disarm of a kill) is
queued behind nothing: it goes out at once, and the transaction in flight, if any,
stops waiting and is not retried (it answers "preempted").

Sending (``send``) is thread-safe and never raises: without a connection the
message is dropped and the reader's reconnection restores the link. This is the
only module of the agent that imports pymavlink.

With ``LinkConfig.signing`` (``signing.py``) the link is signed: everything it
sends carries a MAVLink 2 signature, and every incoming message without a valid
one (unsigned, another key, a replayed timestamp) is dropped and counted
(``unsigned_messages``, logged on the first and every 1000th). With
``SigningConfig.install`` it sends SETUP_SIGNING (the key and its current
timestamp) to the autopilot as soon as it knows the autopilot's system id, before
anything else, and again every second until the autopilot's messages arrive
signed with the key; until then unsigned messages are taken (an autopilot
without a key cannot sign), and from then on never again. ArduCopter refuses
SETUP_SIGNING while armed ("Won't setup signing when armed", logged as every
STATUSTEXT is).
"""

import contextlib
import hashlib
import logging
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil

from vehicle_agent.backends.base import CommandResult
from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.signing import (
    LINK_ID,
    SigningConfig,
    TimestampRecord,
    timestamp_at,
)
from vehicle_agent.backends.mavlink.telemetry import Telemetry
from vehicle_agent.vehicle import VehicleReading

_log = logging.getLogger(__name__)


class LinkClosed(ConnectionError):
    """The autopilot's end of the connection closed."""


@dataclass(frozen=True)
class LinkConfig:
    """How to reach one autopilot, and how patiently."""

    url: str
    """A pymavlink connection string: ``tcp:127.0.0.1:5760``, ``udpin:0.0.0.0:14550``,
    ``/dev/ttyACM0``..."""
    baud: int = 115200
    """Serial baud rate (serial devices only)."""
    system_id: int = ap.DEFAULT_AGENT_SYSTEM_ID
    """The agent's own MAVLink system id."""
    component_id: int = ap.MAV_COMP_ID_ONBOARD_COMPUTER
    """The agent's own component id."""
    target_system: int | None = None
    """The autopilot's system id; None: from its first heartbeat."""
    link_timeout_s: float = 3.0
    """Autopilot heartbeat silence after which the link counts as lost [s]."""
    ack_timeout_s: float = 1.0
    """Wait for one COMMAND_ACK [s]."""
    retries: int = 2
    """Resends of a command that got no COMMAND_ACK."""
    in_progress_max_s: float = 10.0
    """Longest wait for a command the autopilot keeps answering IN_PROGRESS [s]."""
    reconnect_s: float = 1.0
    """Pause between connection attempts [s]."""
    signing: SigningConfig | None = None
    """MAVLink 2 signing (see the module docstring); None: unsigned."""

    def __post_init__(self) -> None:
        if not self.url:
            raise ValueError("a MAVLink connection string is needed")
        for name in ("system_id", "component_id"):
            if not 1 <= getattr(self, name) <= 255:
                raise ValueError(f"{name} must be in 1..255")
        if self.target_system is not None and not 1 <= self.target_system <= 255:
            raise ValueError("target_system must be in 1..255")
        for name in (
            "link_timeout_s",
            "ack_timeout_s",
            "reconnect_s",
            "in_progress_max_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        if self.retries < 0:
            raise ValueError("retries must be >= 0")


class MavlinkLink:
    """One autopilot over MAVLink; see the module docstring.

    Args:
        config: connection and timeouts.
        telemetry: where the autopilot's telemetry is folded in.
        clock: monotonic seconds.
    """

    def __init__(
        self,
        config: LinkConfig,
        telemetry: Telemetry,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self._telemetry = telemetry
        telemetry.sensor_names = _enum_names("MAV_SYS_STATUS_SENSOR")
        self._clock = clock
        self._conn: Any = None
        self._connected_s = 0.0
        self._target: int | None = config.target_system
        self._lock = threading.Lock()
        """Guards telemetry, acks, params and texts."""
        self._changed = threading.Condition(self._lock)
        self._send_lock = threading.Lock()
        self._transaction = threading.Lock()
        self._preemptions = 0
        """Counts ``command_now`` calls: a transaction that sees it change stops."""
        self._foreign = 0
        self._unsigned = 0
        self._signing_confirmed = config.signing is not None and not (
            config.signing.install
        )
        """The autopilot holds the key: unsigned messages are refused."""
        self._setup_sent_s = -1.0e9
        self._timestamps = TimestampRecord(
            None if config.signing is None else config.signing.timestamp_path
        )
        self._timestamp = self._timestamps.initial() if config.signing else 0
        """The signing timestamp reached (carried over reconnections)."""
        self._acks: dict[int, int] = {}
        self._params: dict[str, float] = {}
        self._texts: deque[tuple[int, int, str]] = deque(maxlen=32)
        self._text_count = 0
        self._texts_taken = 0
        self._streams_requested_s = -1.0e9
        self._outage_logged = False
        self._last_heartbeat_sent_s = -1.0e9
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name="mavlink-reader", daemon=True
        )
        self._boot_s = clock()

    # ------------------------------------------------------------- lifecycle

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._drop()
        if self.config.signing is not None:
            self._timestamps.save(self._timestamp, self._clock(), force=True)
            _log.info(
                "signed link closed: %d unsigned or badly signed messages dropped",
                self._unsigned,
            )

    def wait_for_autopilot(self, timeout_s: float, settle_s: float = 3.0) -> bool:
        """Block until the autopilot's heartbeat is current; False on timeout.

        Then wait up to ``settle_s`` more for a position in a known frame, so that
        the agent's first reading of a vehicle in flight is complete.
        """
        deadline = self._clock() + timeout_s
        with self._changed:
            while not self._telemetry.link_ok(
                self._clock(), self.config.link_timeout_s
            ):
                remaining = deadline - self._clock()
                if remaining <= 0.0:
                    return False
                self._changed.wait(min(remaining, 0.1))
            settled = self._clock() + settle_s
            while (
                self._telemetry.position_s is None or self._telemetry.frame is None
            ) and self._clock() < settled:
                self._changed.wait(0.1)
        return True

    @property
    def target_system(self) -> int | None:
        return self._target

    def expect(self, armed: bool | None = None, custom_mode: int | None = None) -> None:
        """Take an acknowledged arm, disarm or mode change as the new state until
        the autopilot's next heartbeat says otherwise (heartbeats come at 1 Hz: an
        accepted command must not read as undone meanwhile)."""
        with self._lock:
            if armed is not None:
                self._telemetry.armed = armed
            if custom_mode is not None:
                self._telemetry.custom_mode = custom_mode

    def reading(self) -> VehicleReading:
        """The vehicle as the telemetry says now."""
        with self._lock:
            return self._telemetry.reading(self._clock(), self.config.link_timeout_s)

    # ------------------------------------------------------------- sending

    def send(self, build: Callable[[Any], Any]) -> bool:
        """Encode ``build(mav)`` and send it; False when there is no link."""
        conn = self._conn
        if conn is None:
            return False
        try:
            with self._send_lock:
                conn.mav.send(build(conn.mav))
        except Exception as exc:  # a dead socket: the reader reconnects
            _log.debug("send failed: %s", exc)
            return False
        return True

    def heartbeat_if_due(self) -> None:
        """Our heartbeat at 1 Hz: called from the thread that knows we are healthy."""
        now_s = self._clock()
        if now_s - self._last_heartbeat_sent_s < 1.0:
            return
        self._last_heartbeat_sent_s = now_s
        self.send(
            lambda mav: mav.heartbeat_encode(
                ap.MAV_TYPE_ONBOARD_CONTROLLER,
                ap.MAV_AUTOPILOT_INVALID,
                0,
                0,
                ap.MAV_STATE_ACTIVE,
            )
        )

    def boot_ms(self) -> int:
        """Milliseconds since the link was made (the targets' time_boot_ms)."""
        return int((self._clock() - self._boot_s) * 1000.0) & 0xFFFFFFFF

    def command(
        self, command: int, params: tuple[float, ...], label: str
    ) -> CommandResult:
        """A COMMAND_LONG transaction, one at a time; see the module docstring.

        Args:
            command: the MAV_CMD.
            params: param1..param7 (fewer are padded with zeros).
            label: the command in words, for the result.
        """
        with self._transaction:
            with self._lock:
                generation = self._preemptions
            return self._transact(command, params, label, generation)

    def command_now(
        self, command: int, params: tuple[float, ...], label: str
    ) -> CommandResult:
        """A COMMAND_LONG sent at once, ahead of any transaction in flight, which
        stops waiting and answers "preempted": the operator's kill."""
        with self._changed:
            self._preemptions += 1
            self._changed.notify_all()
        return self._transact(command, params, label, None)

    def _preempted(self, generation: int | None) -> bool:
        return generation is not None and self._preemptions != generation

    def _transact(
        self,
        command: int,
        params: tuple[float, ...],
        label: str,
        generation: int | None,
    ) -> CommandResult:
        """Send, wait for the ack, retry on silence; ``generation``: the preemption
        count a queued transaction started at (None: one that preempts)."""
        padded = (tuple(float(p) for p in params) + (0.0,) * 7)[:7]
        target = self._target
        if target is None or self._conn is None:
            return CommandResult(False, f"{label}: no link to the autopilot")
        tries = self.config.retries + 1
        for attempt in range(tries):
            with self._lock:
                if self._preempted(generation):
                    return CommandResult(False, f"{label}: preempted by a kill")
                self._acks.pop(command, None)
                texts_before = self._text_count
            sent = self._send_command_long(target, command, padded, attempt)
            if not sent:
                return CommandResult(False, f"{label}: no link to the autopilot")
            result = self._wait_ack(command, generation)
            if result is None:
                if self._preempted(generation):
                    return CommandResult(False, f"{label}: preempted by a kill")
                _log.warning(
                    "%s: no COMMAND_ACK (try %d/%d)", label, attempt + 1, tries
                )
                continue
            accepted = result == ap.MavResult.ACCEPTED
            reason = f"{label}: {_result_name(result)}"
            explanation = self._texts_since(texts_before)
            if explanation and not accepted:
                reason = f"{reason}: {explanation}"
            return CommandResult(accepted, reason)
        return CommandResult(False, f"{label}: no COMMAND_ACK in {tries} tries")

    def _wait_ack(self, command: int, generation: int | None = None) -> int | None:
        """The ack's result, or None on silence (or preemption). IN_PROGRESS waits
        on, ``in_progress_max_s`` at most from the first answer."""
        now_s = self._clock()
        deadline = now_s + self.config.ack_timeout_s
        limit = now_s + self.config.in_progress_max_s
        with self._changed:
            while True:
                if self._preempted(generation):
                    return None
                result = self._acks.pop(command, None)
                if result == ap.MavResult.IN_PROGRESS:
                    deadline = min(self._clock() + self.config.ack_timeout_s, limit)
                elif result is not None:
                    return result
                remaining = deadline - self._clock()
                if remaining <= 0.0:
                    return None
                self._changed.wait(remaining)

    def _texts_since(self, count: int) -> str:
        with self._lock:
            new = [t for t in self._texts if t[0] > count]
        return "; ".join(
            text for _, severity, text in new if severity <= ap.MAV_SEVERITY_WARNING
        )

    def read_param(self, name: str) -> float | None:
        """A parameter's value (PARAM_REQUEST_READ, retried); None if unanswered."""
        return self._param_exchange(
            name,
            lambda mav, target: mav.param_request_read_encode(
                target, ap.MAV_COMP_ID_AUTOPILOT1, name.encode(), -1
            ),
        )

    def set_param(self, name: str, value: float) -> float | None:
        """PARAM_SET, then the autopilot's PARAM_VALUE echo (retried); the value
        it now holds, or None if it never answered."""
        return self._param_exchange(
            name,
            lambda mav, target: mav.param_set_encode(
                target,
                ap.MAV_COMP_ID_AUTOPILOT1,
                name.encode(),
                float(value),
                ap.MAV_PARAM_TYPE_REAL32,
            ),
        )

    def _param_exchange(
        self, name: str, build: Callable[[Any, int], Any]
    ) -> float | None:
        """Send ``build``'s message and wait ``ack_timeout_s`` for the PARAM_VALUE
        of ``name``, up to ``retries`` more times; its value, or None."""
        target = self._target
        if target is None:
            return None
        for _ in range(self.config.retries + 1):
            with self._lock:
                self._params.pop(name, None)
            self.send(lambda mav: build(mav, target))
            deadline = self._clock() + self.config.ack_timeout_s
            with self._changed:
                while name not in self._params:
                    remaining = deadline - self._clock()
                    if remaining <= 0.0:
                        break
                    self._changed.wait(remaining)
                if name in self._params:
                    return self._params[name]
        return None

    # ------------------------------------------------------------- the reader

    def _open(self) -> Any:
        cfg = self.config
        if cfg.signing is not None:
            # Signatures are MAVLink 2's. pymavlink starts a connection in MAVLink
            # 1 and, at the first MAVLink 2 byte heard, replaces its encoder, and
            # the signing set up with it, unless told MAVLink 2 from the start
            # (what it tells itself, process-wide, on that first switch).
            os.environ["MAVLINK20"] = "1"
        conn = mavutil.mavlink_connection(
            cfg.url,
            baud=cfg.baud,
            source_system=cfg.system_id,
            source_component=cfg.component_id,
            autoreconnect=False,
            retries=0,
            dialect="ardupilotmega",
        )

        def closed() -> None:
            raise LinkClosed("the autopilot closed the connection")

        # pymavlink would print and retry by itself: the reader decides instead.
        conn.handle_eof = closed
        conn.handle_disconnect = closed
        if cfg.signing is not None:
            self._sign(conn, cfg.signing)
        return conn

    def _sign(self, conn: Any, signing: SigningConfig) -> None:
        """Sign what ``conn`` sends and check what it receives, from the
        timestamp reached so far (or the wall clock, if later)."""
        self._timestamp = max(self._timestamp, timestamp_at(time.time()))
        conn.setup_signing(
            signing.key,
            sign_outgoing=True,
            allow_unsigned_callback=self._accept_unsigned,
            initial_timestamp=self._timestamp,
            link_id=LINK_ID,
        )
        conn.mav.check_signature = _signature_first(conn.mav)

    def _accept_unsigned(self, mav: Any, msg_id: int) -> bool:
        """pymavlink's verdict on a message without a valid signature (the reader
        thread): taken only while a key being installed is not yet confirmed."""
        del mav
        if not self._signing_confirmed:
            return True
        self._unsigned += 1
        if self._unsigned == 1 or self._unsigned % 1000 == 0:
            _log.warning(
                "dropping message id %d without a valid signature: the link is "
                "signed (%d unsigned or badly signed messages so far)",
                msg_id,
                self._unsigned,
            )
        return False

    def _drop(self) -> None:
        conn, self._conn = self._conn, None
        if conn is not None and self.config.signing is not None:
            with contextlib.suppress(Exception):
                self._timestamp = max(self._timestamp, conn.mav.signing.timestamp)
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            if self._conn is None and not self._connect():
                self._stop.wait(self.config.reconnect_s)
                continue
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.05)
            except Exception as exc:
                _log.warning("link to the autopilot lost: %s", exc)
                self._drop()
                if self._clock() - self._connected_s < self.config.reconnect_s:
                    # accepted, then closed at once (a port another client holds):
                    # pause as after a refusal rather than spin
                    self._stop.wait(self.config.reconnect_s)
                continue
            now_s = self._clock()
            signing = self.config.signing
            if signing is not None and self._conn.mav.signing.secret_key is None:
                # a protocol switch replaced the encoder: sign the new one
                _log.warning("MAVLink encoder replaced: signing it again")
                self._sign(self._conn, signing)
                continue
            if msg is not None:
                self._dispatch(msg, now_s)
            self._keep_up(now_s)

    def _connect(self) -> bool:
        try:
            conn = self._open()
        except Exception as exc:
            if not self._outage_logged:
                _log.warning(
                    "cannot reach the autopilot at %s: %s", self.config.url, exc
                )
                self._outage_logged = True
            return False
        self._outage_logged = False
        self._conn = conn
        self._connected_s = self._clock()
        self._streams_requested_s = -1.0e9
        _log.info("connected to %s", self.config.url)
        return True

    def _keep_up(self, now_s: float) -> None:
        """Ask for the streams when needed; reopen a link gone silent."""
        with self._lock:
            heard_s = self._telemetry.heartbeat_s
            position_s = self._telemetry.position_s
        since_connect_s = now_s - self._connected_s
        silent_s = (
            since_connect_s
            if heard_s is None
            else now_s - max(heard_s, self._connected_s)
        )
        if silent_s > 2.0 * self.config.link_timeout_s:
            _log.warning("no autopilot heartbeat for %.1f s: reconnecting", silent_s)
            self._drop()
            return
        if self._target is None:
            return
        self._keep_signing(now_s)
        if heard_s is None or heard_s < self._connected_s:
            return
        stale = position_s is None or now_s - position_s > 3.0
        first = self._streams_requested_s < self._connected_s
        if first or (stale and now_s - self._streams_requested_s > 3.0):
            self._streams_requested_s = now_s
            self._request_streams()

    def _keep_signing(self, now_s: float) -> None:
        """Install the key until the autopilot signs with it; record the
        timestamp."""
        signing, conn = self.config.signing, self._conn
        if signing is None or conn is None:
            return
        with contextlib.suppress(Exception):
            self._timestamp = max(self._timestamp, conn.mav.signing.timestamp)
        self._timestamps.save(self._timestamp, now_s)
        if self._signing_confirmed or now_s - self._setup_sent_s < 1.0:
            return
        self._setup_sent_s = now_s
        target = self._target
        assert target is not None
        _log.info("installing the signing key on system %d (SETUP_SIGNING)", target)
        self.send(
            lambda mav: mav.setup_signing_encode(
                target,
                ap.MAV_COMP_ID_AUTOPILOT1,
                signing.key,
                mav.signing.timestamp,
            )
        )

    def _send_command_long(
        self,
        target: int,
        command: int,
        params: tuple[float, ...],
        confirmation: int = 0,
    ) -> bool:
        """Send one COMMAND_LONG without waiting for its acknowledgement."""
        padded = (tuple(float(p) for p in params) + (0.0,) * 7)[:7]

        def build(mav: Any) -> Any:
            return mav.command_long_encode(
                target, ap.MAV_COMP_ID_AUTOPILOT1, command, confirmation, *padded
            )

        return self.send(build)

    def _request_streams(self) -> None:
        target = self._target
        assert target is not None
        for msg_id, rate_hz in ap.TELEMETRY_RATES_HZ.items():
            self._send_command_long(
                target, ap.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, 1.0e6 / rate_hz)
            )
        for msg_id in (ap.MSG_GPS_GLOBAL_ORIGIN, ap.MSG_HOME_POSITION):
            self._send_command_long(target, ap.MAV_CMD_REQUEST_MESSAGE, (msg_id,))

    def _dispatch(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        source = msg.get_srcSystem()
        if self._target is None:
            if (
                kind == "HEARTBEAT"
                and int(msg.autopilot) != ap.MAV_AUTOPILOT_INVALID
                and int(msg.type)
                not in (ap.MAV_TYPE_GCS, ap.MAV_TYPE_ONBOARD_CONTROLLER)
            ):
                self._target = source
                _log.info("autopilot found: system %d", source)
            else:
                return
        if (
            source != self._target
            or msg.get_srcComponent() != ap.MAV_COMP_ID_AUTOPILOT1
        ):
            self._count_foreign(kind, source, msg.get_srcComponent())
            return
        if not self._signing_confirmed and self.config.signing and msg.get_signed():
            self._signing_confirmed = True
            _log.info(
                "system %d signs with the agent's key: unsigned messages are "
                "refused from now on",
                source,
            )
        with self._changed:
            if kind == "COMMAND_ACK":
                addressed = int(getattr(msg, "target_system", 0) or 0)
                if addressed not in (0, self.config.system_id):
                    # the autopilot's answer to another GCS on a shared link
                    self._count_foreign(kind, addressed, 0)
                    return
                self._acks[int(msg.command)] = int(msg.result)
            elif kind == "PARAM_VALUE":
                name = msg.param_id
                if isinstance(name, bytes):
                    name = name.decode("ascii", errors="replace")
                self._params[str(name).rstrip("\x00")] = float(msg.param_value)
            elif kind == "STATUSTEXT":
                self._status_text(msg)
            else:
                if kind == "HEARTBEAT" and not self._telemetry.link_ok(
                    now_s, self.config.link_timeout_s
                ):
                    _log.info("autopilot heartbeat (system %d)", source)
                self._telemetry.handle(msg, now_s)
            self._changed.notify_all()

    def take_status_texts(self) -> list[str]:
        """The autopilot's STATUSTEXTs of notice severity or worse since the last
        call, as ``WARNING: PreArm: Need Position Estimate`` (at most the last 32)."""
        with self._lock:
            new = [t for t in self._texts if t[0] > self._texts_taken]
            self._texts_taken = self._text_count
        return [
            f"{_SEVERITIES.get(severity, str(severity)).removeprefix('MAV_SEVERITY_')}"
            f": {text}"
            for _, severity, text in new
            if severity <= ap.MAV_SEVERITY_NOTICE
        ]

    @property
    def foreign_messages(self) -> int:
        """Messages dropped as not the pinned autopilot's (another system or
        component on the link, or an ack addressed to another GCS)."""
        return self._foreign

    @property
    def unsigned_messages(self) -> int:
        """Messages dropped on a signed link as unsigned or badly signed (wrong
        key, replayed or stale timestamp)."""
        return self._unsigned

    @property
    def signing_confirmed(self) -> bool:
        """A signed link whose autopilot holds the key (provisioned, or its
        messages arrived signed after SETUP_SIGNING)."""
        return self._signing_confirmed

    def _count_foreign(self, kind: str, system: int, component: int) -> None:
        self._foreign += 1
        if self._foreign == 1 or self._foreign % 1000 == 0:
            _log.warning(
                "ignoring %s from system %d component %d: the link is pinned to "
                "system %s component %d (%d foreign messages so far)",
                kind,
                system,
                component,
                self._target,
                ap.MAV_COMP_ID_AUTOPILOT1,
                self._foreign,
            )

    def _status_text(self, msg: Any) -> None:
        text = msg.text
        if isinstance(text, bytes):
            text = text.decode("utf-8", errors="replace")
        text = str(text).rstrip("\x00")
        severity = int(msg.severity)
        self._text_count += 1
        self._texts.append((self._text_count, severity, text))
        level = logging.WARNING if severity <= ap.MAV_SEVERITY_WARNING else logging.INFO
        _log.log(level, "autopilot: %s", text)


def _signature_first(mav: Any) -> Callable[[bytearray, int, int], bool]:
    """pymavlink's signature check, the signature verified first.

    pymavlink (2.4) records a message's timestamp as its stream's before it
    verifies the signature, so one forged message with a late timestamp would
    make it refuse the real sender's messages for ever (as replays); ArduPilot's
    check verifies first. A badly signed message here never touches the streams.
    """
    check = mav.check_signature

    def verified_first(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        digest = hashlib.sha256(mav.signing.secret_key + bytes(msgbuf[:-6]))
        if digest.digest()[:6] != bytes(msgbuf[-6:]):
            return False
        return bool(check(msgbuf, src_system, src_component))

    return verified_first


def _enum_names(enum: str) -> dict[int, str]:
    """A MAVLink enum's values and names, from pymavlink's ArduPilot dialect."""
    from pymavlink.dialects.v20 import ardupilotmega

    return {
        int(value): entry.name for value, entry in ardupilotmega.enums[enum].items()
    }


_SEVERITIES = _enum_names("MAV_SEVERITY")


def _result_name(result: int) -> str:
    try:
        return ap.MavResult(result).name
    except ValueError:
        return f"result {result}"

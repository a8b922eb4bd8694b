"""The link's transactions and its pinning, on a fake connection: a kill goes out
ahead of a transaction in flight; only the pinned autopilot is heard."""

import threading
import time
from dataclasses import dataclass
from typing import Any

from vehicle_agent.backends.mavlink import ardupilot as ap
from vehicle_agent.backends.mavlink.frames import MissionFrame
from vehicle_agent.backends.mavlink.link import LinkConfig, MavlinkLink
from vehicle_agent.backends.mavlink.telemetry import Telemetry

AUTOPILOT = 1
AGENT = 245


class _Mav:
    def __init__(self) -> None:
        self.sent: list[tuple[Any, ...]] = []

    def command_long_encode(self, *args: Any) -> tuple[Any, ...]:
        return args

    def send(self, message: tuple[Any, ...]) -> None:
        self.sent.append(message)


class _Conn:
    def __init__(self) -> None:
        self.mav = _Mav()


@dataclass
class _Msg:
    kind: str
    system: int = AUTOPILOT
    component: int = ap.MAV_COMP_ID_AUTOPILOT1
    command: int = 0
    result: int = 0
    target_system: int = AGENT
    autopilot: int = 3
    type: int = 2

    def get_type(self) -> str:
        return self.kind

    def get_srcSystem(self) -> int:
        return self.system

    def get_srcComponent(self) -> int:
        return self.component


def _link(**config: Any) -> tuple[MavlinkLink, _Conn]:
    telemetry = Telemetry(None, MissionFrame((0.0, 0.0)))
    link = MavlinkLink(
        LinkConfig("tcp:127.0.0.1:1", target_system=AUTOPILOT, **config), telemetry
    )
    conn = _Conn()
    link._conn = conn
    return link, conn


def _sent_commands(conn: _Conn) -> list[int]:
    return [int(message[2]) for message in conn.mav.sent]


def test_a_kill_goes_out_at_once_and_the_transaction_in_flight_stops():
    link, conn = _link(ack_timeout_s=2.0)
    results: list[Any] = []
    takeoff = threading.Thread(
        target=lambda: results.append(
            link.command(ap.MAV_CMD_NAV_TAKEOFF, (0.0,) * 7, "take-off")
        )
    )
    takeoff.start()
    while ap.MAV_CMD_NAV_TAKEOFF not in _sent_commands(conn):
        time.sleep(0.005)
    killer = threading.Thread(
        target=lambda: results.append(
            link.command_now(
                ap.MAV_CMD_COMPONENT_ARM_DISARM,
                (0.0, ap.FORCE_ARM_DISARM),
                "forced disarm",
            )
        )
    )
    started = time.monotonic()
    killer.start()
    while ap.MAV_CMD_COMPONENT_ARM_DISARM not in _sent_commands(conn):
        time.sleep(0.005)
    sent_after_s = time.monotonic() - started
    link._dispatch(
        _Msg("COMMAND_ACK", command=ap.MAV_CMD_COMPONENT_ARM_DISARM), time.monotonic()
    )
    killer.join(2.0)
    takeoff.join(2.0)
    assert sent_after_s < 0.2  # not behind the take-off's 2 s wait
    by_label = {r.reason.split(":")[0]: r for r in results}
    assert by_label["forced disarm"].accepted
    assert not by_label["take-off"].accepted
    assert "preempted by a kill" in by_label["take-off"].reason
    assert _sent_commands(conn).count(ap.MAV_CMD_NAV_TAKEOFF) == 1  # not retried


def test_in_progress_extends_the_wait_but_not_for_ever():
    link, _ = _link(ack_timeout_s=0.1, retries=0, in_progress_max_s=0.5)
    stop = threading.Event()

    def keep_answering_in_progress() -> None:
        while not stop.is_set():
            link._dispatch(
                _Msg(
                    "COMMAND_ACK",
                    command=ap.MAV_CMD_NAV_TAKEOFF,
                    result=int(ap.MavResult.IN_PROGRESS),
                ),
                time.monotonic(),
            )
            time.sleep(0.05)

    answering = threading.Thread(target=keep_answering_in_progress)
    answering.start()
    started = time.monotonic()
    result = link.command(ap.MAV_CMD_NAV_TAKEOFF, (0.0,) * 7, "take-off")
    waited_s = time.monotonic() - started
    stop.set()
    answering.join()
    assert not result.accepted
    assert 0.4 < waited_s < 1.5


def test_only_the_pinned_autopilot_is_heard_and_the_rest_is_counted():
    link, _ = _link()
    now = time.monotonic()
    # another vehicle on the link, a rogue component, and an ack meant for a GCS
    link._dispatch(_Msg("COMMAND_ACK", system=2, command=400), now)
    link._dispatch(_Msg("COMMAND_ACK", component=100, command=400), now)
    link._dispatch(_Msg("COMMAND_ACK", command=400, target_system=255), now)
    link._dispatch(_Msg("HEARTBEAT", system=2), now)
    assert link._acks == {}
    assert link.foreign_messages == 4
    assert not link._telemetry.link_ok(now, 3.0)  # the foreign heartbeat is not ours
    link._dispatch(_Msg("COMMAND_ACK", command=400), now)
    assert link._acks == {400: 0}

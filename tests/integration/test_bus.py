"""GroundstationBus over a real Zenoh router on loopback."""

import time

import pytest
import zenoh

from groundstation.bus import CommandError, GroundstationBus
from groundstation.protocol import (
    Command,
    CommandKind,
    CommandReply,
    Event,
    EventKind,
    FlightMode,
    Keys,
    PlannerStats,
    VehicleState,
    decode,
    encode,
)
from groundstation.protocol.transport import ZenohEndpoints
from tests.conftest import wait_for

pytestmark = pytest.mark.integration


def peer(locator: str):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", f'["{locator}"]')
    return zenoh.open(conf)


def state(vehicle_id: str, seq: int) -> VehicleState:
    return VehicleState(
        seq=seq,
        stamp_s=time.time(),
        vehicle_id=vehicle_id,
        position_m=(1.0, 2.0, 3.0),
        velocity_mps=(0.0, 0.0, 0.0),
        yaw_rad=0.0,
        armed=True,
        mode=FlightMode.HOVER,
    )


@pytest.fixture
def bus(router_locator):
    b = GroundstationBus(ZenohEndpoints(connect=(router_locator,)))
    yield b
    b.close()


def test_states_registry_events_and_bad_payloads(bus, router_locator):
    keys = Keys()
    agent = peer(router_locator)
    try:
        token = agent.liveliness().declare_token(keys.alive("uav-01"))
        wait_for(lambda: bus.alive_vehicles() == ["uav-01"], 5, "the token")
        pub = agent.declare_publisher(keys.state("uav-01"))

        def state_arrived() -> bool:
            pub.put(encode(state("uav-01", 1)))  # until the route is up
            time.sleep(0.05)
            return "uav-01" in bus.latest_states()

        wait_for(state_arrived, 5, "a state")
        # malformed, NaN-carrying and mislabelled payloads are counted, never kept
        pub.put(b"{not json")
        pub.put(encode(state("uav-01", 2)).replace(b"1.0", b"1e999", 1))
        agent.put(keys.state("uav-02"), encode(state("uav-01", 3)))
        agent.put(keys.state("uav-01"), b"x" * 300_000)
        wait_for(lambda: sum(bus.states.rejected.values()) == 4, 5, "rejections")
        assert bus.states.rejected == {
            "malformed": 1,
            "invalid": 1,
            "mismatched_key": 1,
            "oversized": 1,
        }
        assert bus.latest_states()["uav-01"].message.seq == 1

        agent.put(
            keys.event("uav-01"),
            encode(
                Event(
                    seq=1,
                    stamp_s=time.time(),
                    vehicle_id="uav-01",
                    kind=EventKind.MODE_CHANGED,
                    mode=FlightMode.HOVER,
                )
            ),
        )
        agent.put(keys.event("uav-01"), b"[]")
        # an agent speaking for another vehicle on its own key is refused
        agent.put(
            keys.event("uav-01"),
            encode(
                Event(
                    seq=2,
                    stamp_s=time.time(),
                    vehicle_id="uav-02",
                    kind=EventKind.MODE_CHANGED,
                    mode=FlightMode.HOLD,
                )
            ),
        )
        wait_for(
            lambda: len(bus.events()) == 1 and bus.events_rejected == 2, 5, "the event"
        )
        assert bus.events()[0].vehicle_id == "uav-01"

        token.undeclare()
        wait_for(lambda: bus.alive_vehicles() == [], 5, "the token to go")
        assert "uav-01" in bus.lost_vehicles()
    finally:
        agent.close()


def test_commands_and_planner_token(bus, router_locator):
    keys = Keys()
    agent = peer(router_locator)
    try:

        def on_query(query) -> None:
            command = decode(query.payload.to_bytes(), Command)
            reply = CommandReply(
                seq=1,
                stamp_s=time.time(),
                vehicle_id=command.vehicle_id,
                kind=command.kind,
                accepted=True,
                mode=FlightMode.TAKEOFF,
            )
            query.reply(query.key_expr, encode(reply))

        queryable = agent.declare_queryable(keys.cmd("uav-01"), on_query)
        planner_seen = []
        sub = agent.liveliness().declare_subscriber(
            keys.planner_alive, lambda s: planner_seen.append(s.kind), history=True
        )
        command = Command(
            seq=1,
            stamp_s=time.time(),
            vehicle_id="uav-01",
            kind=CommandKind.TAKEOFF,
            height_m=2.0,
        )
        replies: list[CommandReply] = []

        def answered() -> bool:
            # The queryable's declaration reaches the bus through the router
            # asynchronously: ask until it answers (a real agent declares its
            # liveliness token only after its queryable for the same reason).
            try:
                replies.append(bus.send_command(command, timeout_s=0.5))
            except CommandError:
                return False
            return True

        wait_for(answered, 10, "the queryable to answer")
        reply = replies[-1]
        assert reply.accepted
        assert reply.mode == FlightMode.TAKEOFF
        with pytest.raises(CommandError, match="no reply"):
            bus.send_command(
                Command(
                    seq=2,
                    stamp_s=time.time(),
                    vehicle_id="uav-09",
                    kind=CommandKind.LAND,
                ),
                timeout_s=0.5,
            )
        bus.declare_planner_alive()
        wait_for(lambda: planner_seen == [zenoh.SampleKind.PUT], 5, "planner token")
        bus.undeclare_planner_alive()
        wait_for(lambda: len(planner_seen) == 2, 5, "planner token to go")

        got = []
        stats_sub = agent.declare_subscriber(
            keys.planner_stats, lambda s: got.append(s.payload.to_bytes())
        )
        stats = PlannerStats(
            seq=1,
            stamp_s=time.time(),
            tick=1,
            mission_id="m",
            scenario="holding",
            vehicles=1,
            replan_ms=1.0,
            tick_interval_ms=66.7,
            ess=10.0,
            state_cost=1.0,
            num_samples=10,
            horizon_steps=15,
            deadline_misses=0,
            jitter_ms=0.1,
        )

        def delivered() -> bool:
            # the subscription reaches the bus's session asynchronously
            bus.put(keys.planner_stats, stats)
            time.sleep(0.05)
            return bool(got)

        wait_for(delivered, 5, "stats")
        assert decode(got[0], PlannerStats).tick == 1
        queryable.undeclare()
        sub.undeclare()
        stats_sub.undeclare()
    finally:
        agent.close()

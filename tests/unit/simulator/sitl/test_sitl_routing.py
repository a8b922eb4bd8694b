"""MAVLink routing between one vehicle's clients, as ArduCopter routes between its
ports: what a foreign system sends on SERIAL2 reaches the agent on SERIAL1 (its
heartbeat and position, which have no target, and acks addressed to the agent),
and nothing addressed to the vehicle goes anywhere else.

The rules on their own (``Routes``), then the endpoint over loopback TCP.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from simulator.sitl.endpoint import VehicleEndpoint
from simulator.sitl.routing import MAX_ROUTES, Routes
from tests.unit.simulator.sitl.test_sitl_signing import Client
from tests.unit.simulator.sitl.test_sitl_signing import endpoint as endpoint

MAV = mavlink2
HEARTBEAT = MAV.MAVLINK_MSG_ID_HEARTBEAT
ACK = MAV.MAVLINK_MSG_ID_COMMAND_ACK
RADIO_STATUS = MAV.MAVLINK_MSG_ID_RADIO_STATUS
POSITION = MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED


# ----------------------------------------------------------------- the rules


def test_a_heartbeat_goes_to_every_channel_that_has_not_carried_its_sender() -> None:
    routes: Routes[str] = Routes(1, 1)
    routes.learn("telem2", 77, 1)
    everyone = ["usb", "telem1", "telem2"]
    assert routes.destinations("telem2", everyone, HEARTBEAT, (77, 1), None) == [
        "usb",
        "telem1",
    ]
    routes.learn("telem1", 77, 1)  # the same system heard on two ports
    assert routes.destinations("telem2", everyone, HEARTBEAT, (77, 1), None) == ["usb"]


def test_an_untargeted_message_goes_to_the_channels_that_have_spoken() -> None:
    routes: Routes[str] = Routes(1, 1)
    routes.learn("telem1", 245, 191)
    routes.learn("telem2", 77, 1)
    everyone = ["usb", "telem1", "telem2"]  # usb has said nothing
    assert routes.destinations("telem2", everyone, POSITION, (77, 1), None) == [
        "telem1"
    ]
    assert routes.destinations("telem2", everyone, ACK, (77, 1), (0, 0)) == ["telem1"]


def test_an_addressed_message_goes_only_where_its_target_was_heard() -> None:
    routes: Routes[str] = Routes(1, 1)
    routes.learn("telem1", 245, 191)
    routes.learn("usb", 250, 190)
    routes.learn("telem2", 77, 1)
    everyone = ["usb", "telem1", "telem2"]
    at = routes.destinations
    assert at("telem2", everyone, ACK, (77, 1), (245, 191)) == ["telem1"]
    assert at("telem2", everyone, ACK, (77, 1), (245, 0)) == ["telem1"]
    assert at("telem2", everyone, ACK, (77, 1), (245, 5)) == []  # no such component
    assert at("telem2", everyone, ACK, (77, 1), (1, 1)) == []  # the vehicle's own
    assert at("telem2", everyone, ACK, (77, 1), (99, 1)) == []  # never heard
    assert at("telem1", everyone, ACK, (245, 191), (245, 191)) == []  # not back


def test_radio_reports_go_nowhere_and_the_vehicle_is_never_a_route() -> None:
    routes: Routes[str] = Routes(1, 1)
    routes.learn("telem1", 245, 191)
    routes.learn("telem2", 1, 1)  # someone using the vehicle's own id
    routes.learn("telem2", 0, 0)
    assert len(routes) == 1
    assert routes.destinations("telem2", ["telem1"], RADIO_STATUS, (3, 68), None) == []


def test_a_channel_that_has_gone_is_no_route_and_the_table_is_bounded() -> None:
    routes: Routes[str] = Routes(1, 1)
    routes.learn("telem1", 245, 191)
    routes.forget("telem1")
    assert routes.destinations("telem2", ["telem2"], POSITION, (77, 1), None) == []
    for system in range(2, 2 + MAX_ROUTES + 5):
        routes.learn("telem2", system, 1)
    assert len(routes) == MAX_ROUTES


# ------------------------------------------------------------- the endpoint


def _as(client: Client, system: int, component: int) -> Client:
    client.mav.srcSystem = system
    client.mav.srcComponent = component
    return client


def _heartbeat(client: Client) -> None:
    gcs, nobody = MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID
    client.send(client.mav.heartbeat_encode(gcs, nobody, 0, 0, 0))


def _ack_to_the_agent(client: Client) -> None:
    client.send(client.mav.command_ack_encode(MAV.MAV_CMD_NAV_LAND, 0, 0, 0, 245, 191))


def _from(client: Client, system: int) -> list[Any]:
    return [m for m in client.received() if m.get_srcSystem() == system]


@pytest.fixture
def clients(endpoint: VehicleEndpoint) -> Iterator[tuple[Client, Client, Client]]:
    pilot = _as(Client(endpoint, 0), 250, 190)
    agent = _as(Client(endpoint, 1), 245, 191)
    foreign = _as(Client(endpoint, 2), 77, 1)
    yield pilot, agent, foreign
    for client in (pilot, agent, foreign):
        client.sock.close()


def test_a_foreign_system_on_serial2_reaches_the_agent_on_serial1(
    endpoint: VehicleEndpoint, clients: tuple[Client, Client, Client]
) -> None:
    pilot, agent, foreign = clients
    _heartbeat(pilot)
    _heartbeat(agent)
    assert [m.get_type() for m in _from(pilot, 245)] == ["HEARTBEAT"]
    assert [m.get_type() for m in _from(agent, 250)] == ["HEARTBEAT"]

    _heartbeat(foreign)
    foreign.send(foreign.mav.local_position_ned_encode(1000, 5.0, 5.0, -3.0, 0, 0, 0))
    _ack_to_the_agent(foreign)
    got = [m.get_type() for m in _from(agent, 77)]
    assert got == ["HEARTBEAT", "LOCAL_POSITION_NED", "COMMAND_ACK"]
    seen = [m.get_type() for m in _from(pilot, 77)]
    assert seen == ["HEARTBEAT", "LOCAL_POSITION_NED"]  # the ack is the agent's
    assert endpoint.forwarded == 2 + 2 + 2 + 2 + 1  # three beats, position, ack
    assert not endpoint.autopilot.armed


def test_what_is_addressed_to_the_vehicle_stays_with_it(
    endpoint: VehicleEndpoint, clients: tuple[Client, Client, Client]
) -> None:
    pilot, agent, foreign = clients
    for client in clients:
        _heartbeat(client)
    for client in clients:
        client.received()
    before = endpoint.forwarded
    ack = agent.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196.0)
    assert ack is not None
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    agent.send(agent.mav.param_request_read_encode(1, 1, b"FENCE_ENABLE", -1))
    foreign.send(foreign.mav.radio_status_encode(200, 180, 100, 20, 10, 0, 0))
    assert endpoint.forwarded == before
    assert not [m for m in pilot.received() if m.get_srcSystem() in (245, 77)]
    assert not [m for m in foreign.received() if m.get_srcSystem() == 245]


def test_a_client_that_left_is_no_longer_a_route(
    endpoint: VehicleEndpoint, clients: tuple[Client, Client, Client]
) -> None:
    _, agent, foreign = clients
    _heartbeat(agent)
    endpoint.drop(agent.channel)
    before = endpoint.forwarded
    _ack_to_the_agent(foreign)
    assert endpoint.forwarded == before

"""ZenohEndpoints: validation and the (path, JSON5) overrides it produces."""

import json
from pathlib import Path

import pytest

from groundstation.protocol.transport import ZenohEndpoints


def test_defaults_are_a_peer_with_multicast_scouting_off() -> None:
    endpoints = ZenohEndpoints()
    assert endpoints.mode is None  # unset: peer, as there is no config file
    assert endpoints.config_file is None
    assert endpoints.overrides() == [
        ("mode", '"peer"'),
        ("scouting/multicast/enabled", "false"),
    ]


def test_connect_and_listen_become_endpoint_lists() -> None:
    endpoints = ZenohEndpoints(
        mode="client",
        connect=("tcp/127.0.0.1:7447", "tcp/10.0.0.2:7447"),
        listen=("tcp/0.0.0.0:0",),
        multicast_scouting=True,
    )
    overrides = dict(endpoints.overrides())
    assert overrides == {
        "mode": '"client"',
        "scouting/multicast/enabled": "true",
        "connect/endpoints": '["tcp/127.0.0.1:7447", "tcp/10.0.0.2:7447"]',
        "listen/endpoints": '["tcp/0.0.0.0:0"]',
    }
    # Every value is valid JSON (hence JSON5) for Config.insert_json5.
    for value in overrides.values():
        json.loads(value)


def test_empty_endpoints_are_left_to_the_config_file() -> None:
    paths = [path for path, _ in ZenohEndpoints(mode="router").overrides()]
    assert "connect/endpoints" not in paths
    assert "listen/endpoints" not in paths


@pytest.mark.parametrize("mode", ["peer", "client", "router"])
def test_every_zenoh_mode_is_accepted(mode: str) -> None:
    endpoints = ZenohEndpoints(mode=mode)  # type: ignore[arg-type]
    assert ("mode", json.dumps(mode)) in endpoints.overrides()


@pytest.mark.parametrize("mode", ["", "Peer", "server", "broker"])
def test_unknown_modes_are_rejected(mode: str) -> None:
    with pytest.raises(ValueError, match="unknown zenoh mode"):
        ZenohEndpoints(mode=mode)  # type: ignore[arg-type]


@pytest.mark.parametrize("locator", ["", "127.0.0.1:7447", "localhost"])
def test_locators_without_a_protocol_are_rejected(locator: str) -> None:
    with pytest.raises(ValueError, match="invalid locator"):
        ZenohEndpoints(connect=(locator,))
    with pytest.raises(ValueError, match="invalid locator"):
        ZenohEndpoints(listen=(locator,))


def test_config_file_is_kept_and_not_an_override(tmp_path: Path) -> None:
    path = tmp_path / "agent.json5"
    endpoints = ZenohEndpoints(config_file=path)
    assert endpoints.config_file == path
    assert all("file" not in key for key, _ in endpoints.overrides())


def test_endpoints_are_frozen() -> None:
    endpoints = ZenohEndpoints()
    with pytest.raises(AttributeError):
        endpoints.mode = "client"  # type: ignore[misc]

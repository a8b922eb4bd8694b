"""The files under deploy/: Zenoh configs parse, and the router's ACL holds.

The ACL test opens the router of ``deploy/zenoh/router.json5`` in this process
(zenoh-python in router mode enforces ``access_control`` like ``zenohd``), with
only its listen endpoint moved to a free loopback port and its credentials file
pointed at ``credentials.example.txt``. The clients are opened from the deploy
files of the ground station, an agent and the UI, with only ``connect`` moved.
Subjects are user names authenticated with ``usrpwd``: that works on loopback,
where every session shares the interface ``lo`` and so interfaces cannot tell
them apart.
"""

import json
import shutil
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"
ZENOH_DIR = DEPLOY / "zenoh"
CREDENTIALS = ZENOH_DIR / "credentials.example.txt"
ROOT = "swarm/v1"


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


# --- the files parse --------------------------------------------------------------


def test_the_expected_zenoh_files_exist() -> None:
    names = {p.name for p in ZENOH_DIR.glob("*.json5")}
    assert {"router.json5", "groundstation.json5", "agent.json5"} <= names


@pytest.mark.parametrize(
    "path", sorted(ZENOH_DIR.glob("*.json5")), ids=lambda p: p.name
)
def test_every_zenoh_file_parses(path: Path) -> None:
    config = zenoh.Config.from_file(str(path))
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False


def test_router_listens_on_7447_with_access_control_on() -> None:
    config = zenoh.Config.from_file(str(ZENOH_DIR / "router.json5"))
    assert json.loads(config.get_json("mode")) == "router"
    assert json.loads(config.get_json("listen/endpoints")) == ["tcp/0.0.0.0:7447"]
    acl = json.loads(config.get_json("access_control"))
    assert acl["enabled"] is True
    assert acl["default_permission"] == "deny"


@pytest.mark.parametrize(
    ("name", "user"),
    [
        ("groundstation.json5", "groundstation"),
        ("agent.json5", "agent"),
        ("web.json5", "web"),
    ],
)
def test_clients_are_client_mode_with_a_known_user(name: str, user: str) -> None:
    config = zenoh.Config.from_file(str(ZENOH_DIR / name))
    assert json.loads(config.get_json("mode")) == "client"
    assert json.loads(config.get_json("transport/auth/usrpwd/user")) == user
    users = {line.split(":", 1)[0] for line in CREDENTIALS.read_text().splitlines()}
    assert user in users
    router = zenoh.Config.from_file(str(ZENOH_DIR / "router.json5"))
    subjects = json.loads(router.get_json("access_control/subjects"))
    assert any(user in s.get("usernames", []) for s in subjects)


# --- the ACL, enforced by a real router on loopback ------------------------------


class Inbox:
    """Samples received by one subscriber, by key, filled from Zenoh's threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._samples: list[tuple[str, bytes]] = []

    def __call__(self, sample: "zenoh.Sample") -> None:
        with self._lock:
            self._samples.append((str(sample.key_expr), sample.payload.to_bytes()))

    def payloads(self, key: str) -> list[bytes]:
        with self._lock:
            return [p for k, p in self._samples if k == key]

    def wait_for(self, key: str, payload: bytes, timeout_s: float = 5.0) -> bool:
        return _wait(lambda: payload in self.payloads(key), timeout_s)


def _wait(condition: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


class Network:
    def __init__(self, locator: str) -> None:
        self.locator = locator
        self.sessions: list[zenoh.Session] = []

    def open(self, name: str, **auth: str) -> "zenoh.Session":
        config = zenoh.Config.from_file(str(ZENOH_DIR / name))
        config.insert_json5("connect/endpoints", json.dumps([self.locator]))
        for key, value in auth.items():
            config.insert_json5(f"transport/auth/usrpwd/{key}", json.dumps(value))
        session = zenoh.open(config)
        self.sessions.append(session)
        return session


@pytest.fixture
def network() -> Iterator[Network]:
    locator = f"tcp/127.0.0.1:{_free_port()}"
    config = zenoh.Config.from_file(str(ZENOH_DIR / "router.json5"))
    config.insert_json5("listen/endpoints", json.dumps([locator]))
    config.insert_json5(
        "transport/auth/usrpwd/dictionary_file", json.dumps(str(CREDENTIALS))
    )
    router = zenoh.open(config)
    net = Network(locator)
    try:
        yield net
    finally:
        for session in reversed(net.sessions):
            session.close()
        router.close()


def _until_routed(put: Callable[[], None], arrived: Callable[[], bool]) -> None:
    """Repeat ``put`` until ``arrived``: the subscription has reached the router."""
    assert _wait(lambda: (put(), arrived())[1], timeout_s=10.0), "route never formed"


def test_acl_lets_agents_put_state_but_not_setpoints(network: Network) -> None:
    groundstation = network.open("groundstation.json5")
    agent = network.open("agent.json5")
    at_ground = Inbox()
    at_agent = Inbox()
    subscribers = [
        groundstation.declare_subscriber(f"{ROOT}/**", at_ground),
        agent.declare_subscriber(f"{ROOT}/vehicle/uav-01/setpoint", at_agent),
        agent.declare_subscriber(f"{ROOT}/world", at_agent),
    ]
    state = f"{ROOT}/vehicle/uav-01/state"
    _until_routed(
        lambda: agent.put(state, b"ready"),
        lambda: bool(at_ground.payloads(state)),
    )
    _until_routed(
        lambda: groundstation.put(f"{ROOT}/world", b"ready"),
        lambda: bool(at_agent.payloads(f"{ROOT}/world")),
    )

    # An agent (a compromised or buggy one) tries the ground station's keys...
    denied = [
        f"{ROOT}/vehicle/uav-01/setpoint",
        f"{ROOT}/vehicle/uav-02/setpoint",
        f"{ROOT}/planner/plan",
        f"{ROOT}/planner/stats",
        f"{ROOT}/mission",
        f"{ROOT}/world",
    ]
    for key in denied:
        agent.put(key, b"from-agent")
    # ...then its own. One link, in order: once these arrive, the others would have.
    agent.put(state, b"from-agent")
    agent.put(f"{ROOT}/vehicle/uav-01/event", b"from-agent")
    assert at_ground.wait_for(state, b"from-agent")
    assert at_ground.wait_for(f"{ROOT}/vehicle/uav-01/event", b"from-agent")
    time.sleep(0.2)
    for key in denied:
        assert b"from-agent" not in at_ground.payloads(key), key

    # The ground station's setpoints do reach the agent.
    groundstation.put(f"{ROOT}/vehicle/uav-01/setpoint", b"from-groundstation")
    assert at_agent.wait_for(f"{ROOT}/vehicle/uav-01/setpoint", b"from-groundstation")
    # The agent saw only its own attempts locally, none relayed back by the router.
    assert (
        at_agent.payloads(f"{ROOT}/vehicle/uav-01/setpoint").count(b"from-agent") == 1
    )
    del subscribers


def test_acl_allows_the_agent_cmd_queryable_and_liveliness(network: Network) -> None:
    groundstation = network.open("groundstation.json5")
    agent = network.open("agent.json5")
    cmd = f"{ROOT}/vehicle/uav-01/cmd"
    queryable = agent.declare_queryable(
        cmd, lambda query: query.reply(query.key_expr, b"accepted")
    )
    agent_token = agent.liveliness().declare_token(f"{ROOT}/vehicle/uav-01/alive")
    planner_token = groundstation.liveliness().declare_token(f"{ROOT}/planner/alive")

    def replies() -> list[bytes]:
        return [
            r.ok.payload.to_bytes()
            for r in groundstation.get(cmd, timeout=1.0)
            if r.ok is not None
        ]

    assert _wait(lambda: replies() == [b"accepted"], timeout_s=10.0)

    def alive(session: "zenoh.Session", key: str) -> list[str]:
        return [
            str(r.ok.key_expr)
            for r in session.liveliness().get(key, timeout=1.0)
            if r.ok is not None
        ]

    assert _wait(
        lambda: (
            alive(groundstation, f"{ROOT}/vehicle/*/alive")
            == [f"{ROOT}/vehicle/uav-01/alive"]
        ),
        timeout_s=10.0,
    )
    assert alive(agent, f"{ROOT}/planner/alive") == [f"{ROOT}/planner/alive"]
    del queryable, agent_token, planner_token


def test_acl_keeps_the_ui_read_only(network: Network) -> None:
    groundstation = network.open("groundstation.json5")
    agent = network.open("agent.json5")
    web = network.open("web.json5")
    at_web = Inbox()
    at_agent = Inbox()
    subscribers = [
        web.declare_subscriber(f"{ROOT}/**", at_web),
        agent.declare_subscriber(f"{ROOT}/vehicle/uav-01/setpoint", at_agent),
    ]
    state = f"{ROOT}/vehicle/uav-01/state"
    _until_routed(
        lambda: agent.put(state, b"ready"), lambda: bool(at_web.payloads(state))
    )
    setpoint = f"{ROOT}/vehicle/uav-01/setpoint"
    _until_routed(
        lambda: groundstation.put(setpoint, b"ready"),
        lambda: bool(at_agent.payloads(setpoint)),
    )
    web.put(setpoint, b"from-web")
    groundstation.put(setpoint, b"from-groundstation")
    assert at_agent.wait_for(setpoint, b"from-groundstation")
    assert at_web.wait_for(setpoint, b"from-groundstation")
    time.sleep(0.2)
    assert b"from-web" not in at_agent.payloads(setpoint)
    del subscribers


@pytest.mark.parametrize(
    "auth",
    [{"password": "wrong"}, {"user": "intruder", "password": "change-me-agent"}],
    ids=["wrong-password", "unknown-user"],
)
def test_router_refuses_clients_without_valid_credentials(
    network: Network, auth: dict[str, str]
) -> None:
    with pytest.raises(zenoh.ZError):
        network.open("agent.json5", **auth)


# --- compose and systemd ----------------------------------------------------------


def test_compose_file_is_valid() -> None:
    docker = shutil.which("docker")
    plugin = docker is not None and (
        subprocess.run(
            [docker, "compose", "version"], capture_output=True, timeout=30, check=False
        ).returncode
        == 0
    )
    if not plugin:
        pytest.skip("the docker compose plugin is not installed here")
    result = subprocess.run(
        [str(docker), "compose", "-f", str(DEPLOY / "compose.yaml"), "config", "-q"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr


def test_compose_runs_router_groundstation_agents_and_web() -> None:
    text = (DEPLOY / "compose.yaml").read_text()
    for command in (
        "groundstation router --listen tcp/0.0.0.0:7447",
        "groundstation serve --connect tcp/router:7447",
        "--backend sim --connect tcp/router:7447",
        "python -m web --connect tcp/router:7447 --api http://groundstation:8000",
    ):
        assert command in " ".join(text.split()), command


@pytest.mark.parametrize(
    ("unit", "command"),
    [
        ("zenoh-router.service", "groundstation router --listen tcp/0.0.0.0:7447"),
        ("groundstation.service", "groundstation serve --connect"),
        ("vehicle-agent@.service", "vehicle-agent --id %i"),
    ],
)
def test_systemd_units_run_the_project_commands(unit: str, command: str) -> None:
    text = (DEPLOY / "systemd" / unit).read_text()
    for section in ("[Unit]", "[Service]", "[Install]"):
        assert section in text
    exec_start = next(
        line for line in text.splitlines() if line.startswith("ExecStart=")
    )
    assert command in exec_start

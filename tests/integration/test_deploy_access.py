"""Access per process, through the project's own commands.

``groundstation deploy init`` writes a deployment into the test's directory (two
vehicles, a hot standby, two planner shards ``a`` and ``b``, the router on a free
loopback port), ``groundstation router
--zenoh-config`` runs its router as a child process, and the test opens Zenoh
client sessions from the generated client configs, unchanged. Both ways to name a
process are shown: user names (usrpwd) and certificate common names (mutual TLS).
The last test runs the ground station and a simulated agent by their real command
lines with the generated configs and nothing else, with user names and with
mutual TLS.

Denied messages are shown by order: after the denied puts, the same session puts an
allowed one; messages of one session pass the router in order, so once the allowed
one arrived, a denied one would have, too.
"""

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import zenoh

from groundstation.deploy.limits import MAX_VEHICLE_MESSAGE_BYTES
from tests.conftest import Processes, free_port, wait_for

pytestmark = pytest.mark.integration

ROOT = "swarm/v1"
VEHICLES = "uav-01,uav-02"
SHARDS = "a,b"


def deploy_init(directory: Path, port: int, *extra: str) -> Path:
    """Run ``groundstation deploy init`` for this test's loopback port."""
    endpoint = f"tcp/127.0.0.1:{port}"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "groundstation",
            "deploy",
            "init",
            str(directory),
            "--vehicles",
            VEHICLES,
            "--router-endpoint",
            endpoint,
            "--listen",
            endpoint,
            "--standby",
            "--shards",
            SHARDS,
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        cwd=directory.parent,
    )
    assert result.returncode == 0, result.stderr
    return directory


class Inbox:
    """Samples of one subscriber, by key, filled from Zenoh's threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._samples: list[tuple[str, bytes]] = []

    def __call__(self, sample: Any) -> None:
        with self._lock:
            self._samples.append((str(sample.key_expr), sample.payload.to_bytes()))

    def payloads(self, key: str) -> list[bytes]:
        with self._lock:
            return [p for k, p in self._samples if k == key]

    def keys(self) -> set[str]:
        with self._lock:
            return {k for k, _ in self._samples}

    def all_payloads(self) -> list[bytes]:
        with self._lock:
            return [p for _, p in self._samples]


def _wait(condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def _until(put: Callable[[], None], arrived: Callable[[], bool]) -> None:
    """Repeat ``put`` until ``arrived``: the routes have formed."""
    assert _wait(lambda: (put(), arrived())[1]), "route never formed"


@dataclass
class Deployment:
    """A generated deployment with its router running."""

    directory: Path
    tls: bool
    sessions: list[Any] = field(default_factory=list)

    def config(self, process: str) -> Any:
        name = {
            "gs": "groundstation.json5",
            "gs-standby": "groundstation-standby.json5",
            "web": "web.json5",
        }.get(process, f"agent-{process}.json5")
        if process.startswith("shard-"):
            name = f"planner-shard-{process.removeprefix('shard-')}.json5"
        return zenoh.Config.from_file(str(self.directory / name))

    def open(self, process: str, config: Any = None) -> Any:
        session = zenoh.open(config if config is not None else self.config(process))
        self.sessions.append(session)
        return session

    def close_sessions(self) -> None:
        for session in reversed(self.sessions):
            session.close()
        self.sessions.clear()


def _start_router(processes: Processes, directory: Path, port: int) -> None:
    proc = processes.start(
        "router",
        "-m",
        "groundstation",
        "router",
        "--zenoh-config",
        str(directory / "router.json5"),
    )
    # The log line and the printed line both name the endpoints; either may
    # come first into the log file.
    wait_for(
        lambda: (
            proc.poll() is not None or f"127.0.0.1:{port}" in processes.log("router")
        ),
        30,
        "the router to listen on its port",
    )
    assert proc.poll() is None, processes.log("router")


@pytest.fixture(scope="module", params=["usrpwd", "tls"])
def deployment(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Deployment]:
    tls = request.param == "tls"
    base = tmp_path_factory.mktemp(f"deploy-{request.param}")
    port = free_port()
    directory = deploy_init(
        base / "site", port, *([] if tls else ["--insecure-usrpwd"])
    )
    processes = Processes(base)
    try:
        _start_router(processes, directory, port)
        yield Deployment(directory, tls)
    finally:
        processes.stop_all()


@pytest.fixture
def net(deployment: Deployment) -> Iterator[Deployment]:
    yield deployment
    deployment.close_sessions()


# --- who may connect ------------------------------------------------------------


def test_the_generated_files_are_what_deploy_init_promises(net: Deployment) -> None:
    for process, name in (
        ("gs", "groundstation.json5"),
        ("web", "web.json5"),
        ("uav-01", "agent-uav-01.json5"),
        ("shard-a", "planner-shard-a.json5"),
    ):
        assert (net.directory / name).stat().st_mode & 0o777 == 0o600
        config = net.config(process)
        assert json.loads(config.get_json("mode")) == "client"
        assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    router = zenoh.Config.from_file(str(net.directory / "router.json5"))
    acl = json.loads(router.get_json("access_control"))
    assert acl["enabled"] is True
    assert acl["default_permission"] == "deny"
    attribute = "cert_common_names" if net.tls else "usernames"
    assert {s["id"]: s[attribute] for s in acl["subjects"]} == {
        "gs": ["gs"],
        "gs-standby": ["gs-standby"],
        "web": ["web"],
        "uav-01": ["uav-01"],
        "uav-02": ["uav-02"],
        "shard-a": ["shard-a"],
        "shard-b": ["shard-b"],
    }
    header = (net.directory / "planner-shard-a.json5").read_text().splitlines()[1]
    assert header.split() == [
        "//",
        "groundstation",
        "planner-shard",
        "--shard",
        "a",
        "--zenoh-config",
        str(net.directory.resolve() / "planner-shard-a.json5"),
    ]
    assert net.directory.stat().st_mode & 0o777 == 0o700
    if net.tls:
        assert not (net.directory / "credentials.txt").exists()
        assert not (net.directory / "ca.key").exists(), "no CA key unless asked"
        for name in ("router.key", "api.key", "gs.key", "uav-01.key", "shard-a.key"):
            assert (net.directory / name).stat().st_mode & 0o777 == 0o600
    else:
        credentials = net.directory / "credentials.txt"
        assert credentials.stat().st_mode & 0o777 == 0o600
        users = [line.split(":")[0] for line in credentials.read_text().splitlines()]
        assert users == [
            "gs",
            "gs-standby",
            "web",
            "uav-01",
            "uav-02",
            "shard-a",
            "shard-b",
        ]


def _intruders(net: Deployment, tmp_path: Path) -> dict[str, Any]:
    """Configs that must not open a session."""
    if not net.tls:
        wrong_password = net.config("uav-01")
        wrong_password.insert_json5("transport/auth/usrpwd/password", '"wrong"')
        unknown_user = net.config("uav-01")
        unknown_user.insert_json5("transport/auth/usrpwd/user", '"intruder"')
        return {"wrong-password": wrong_password, "unknown-user": unknown_user}
    # A certificate of another deployment's CA, though the router's CA is trusted.
    other = deploy_init(tmp_path / "other", 7447, "--tls")
    foreign = net.config("uav-01")
    for key in ("connect_private_key", "connect_certificate"):
        name = "uav-01.key" if key == "connect_private_key" else "uav-01.pem"
        foreign.insert_json5(f"transport/link/tls/{key}", json.dumps(str(other / name)))
    without = net.config("uav-01")
    without.insert_json5("transport/link/tls/enable_mtls", "false")
    # The client's own certificate, but it trusts another CA: it refuses the router.
    distrust = net.config("uav-01")
    distrust.insert_json5(
        "transport/link/tls/root_ca_certificate", json.dumps(str(other / "ca.pem"))
    )
    return {
        "foreign-certificate": foreign,
        "no-certificate": without,
        "router-not-trusted": distrust,
    }


def test_router_refuses_unknown_credentials(net: Deployment, tmp_path: Path) -> None:
    net.open("uav-01")  # the generated one works
    for what, config in _intruders(net, tmp_path).items():
        with pytest.raises(zenoh.ZError):  # noqa: PT012 (names the intruder)
            net.open("uav-01", config)
            pytest.fail(f"{what}: session opened")


# --- a vehicle's own keys only --------------------------------------------------


def test_a_vehicle_puts_only_its_own_state_and_no_setpoint(net: Deployment) -> None:
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    uav1_listener = net.open("uav-01")  # a second session with the same credential
    uav2 = net.open("uav-02")
    at_gs, at_uav1, at_uav2 = Inbox(), Inbox(), Inbox()
    subscribers = [
        gs.declare_subscriber(f"{ROOT}/vehicle/*/state", at_gs),
        gs.declare_subscriber(f"{ROOT}/vehicle/*/event", at_gs),
        uav1_listener.declare_subscriber(f"{ROOT}/vehicle/uav-01/setpoint", at_uav1),
        uav1_listener.declare_subscriber(f"{ROOT}/world", at_uav1),
        uav2.declare_subscriber(f"{ROOT}/vehicle/uav-02/setpoint", at_uav2),
    ]
    state1 = f"{ROOT}/vehicle/uav-01/state"
    _until(lambda: uav1.put(state1, b"ready"), lambda: bool(at_gs.payloads(state1)))
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    setpoint2 = f"{ROOT}/vehicle/uav-02/setpoint"
    _until(
        lambda: gs.put(setpoint1, b"ready"), lambda: bool(at_uav1.payloads(setpoint1))
    )
    _until(
        lambda: gs.put(setpoint2, b"ready"), lambda: bool(at_uav2.payloads(setpoint2))
    )

    denied = {
        f"{ROOT}/vehicle/uav-02/state": at_gs,
        f"{ROOT}/vehicle/uav-02/event": at_gs,
        setpoint1: at_uav1,
        setpoint2: at_uav2,
        f"{ROOT}/world": at_uav1,
    }
    for key in denied:
        uav1.put(key, b"from-uav-01")
    uav1.put(state1, b"from-uav-01")
    uav1.put(f"{ROOT}/vehicle/uav-01/event", b"from-uav-01")
    assert _wait(lambda: b"from-uav-01" in at_gs.payloads(state1))
    assert _wait(
        lambda: b"from-uav-01" in at_gs.payloads(f"{ROOT}/vehicle/uav-01/event")
    )
    time.sleep(0.3)
    for key, inbox in denied.items():
        assert b"from-uav-01" not in inbox.payloads(key), key
    del subscribers


def test_a_flooding_vehicle_costs_the_others_nothing_and_no_oversized_state_passes(
    net: Deployment,
) -> None:
    """uav-01 puts states at about 2 kHz, each with a new instance id, and every
    hundredth far too large; uav-02 puts its states at 25 Hz. The router drops
    every oversized one, and passes all of uav-02's."""
    gs = net.open("gs")
    flooder, honest = net.open("uav-01"), net.open("uav-02")
    at_gs = Inbox()
    sub = gs.declare_subscriber(f"{ROOT}/vehicle/*/state", at_gs)
    state1, state2 = f"{ROOT}/vehicle/uav-01/state", f"{ROOT}/vehicle/uav-02/state"
    _until(lambda: flooder.put(state1, b"ready"), lambda: bool(at_gs.payloads(state1)))
    _until(lambda: honest.put(state2, b"ready"), lambda: bool(at_gs.payloads(state2)))
    time.sleep(0.2)
    before1, before2 = len(at_gs.payloads(state1)), len(at_gs.payloads(state2))
    stop = threading.Event()
    honest_sent = [0]

    def honest_states() -> None:
        while not stop.wait(1.0 / 25.0):
            honest.put(state2, b"honest %d" % honest_sent[0])
            honest_sent[0] += 1

    thread = threading.Thread(target=honest_states)
    thread.start()
    big = b"x" * (MAX_VEHICLE_MESSAGE_BYTES + 1)
    flooded, oversized, started = 0, 0, time.monotonic()
    try:
        while time.monotonic() - started < 3.0:
            flooder.put(state1, b'{"instance_id": "churn-%d"}' % flooded)
            if flooded % 100 == 0:
                flooder.put(state1, big)
                oversized += 1
            flooded += 1
            time.sleep(0.0005)
    finally:
        stop.set()
        thread.join(5.0)
    took_s = time.monotonic() - started
    time.sleep(0.5)
    got1 = at_gs.payloads(state1)[before1:]
    got2 = at_gs.payloads(state2)[before2:]
    print(
        f"uav-01 put {flooded} states in {took_s:.1f} s ({flooded / took_s:.0f}/s) "
        f"and {oversized} oversized, {len(got1)} arrived; uav-02 put "
        f"{honest_sent[0]}, {len(got2)} arrived"
    )
    assert flooded / took_s > 500, "the flood was no flood"
    assert oversized > 0
    assert big not in got1, "an oversized state passed the router"
    assert len(got2) == honest_sent[0], "the honest vehicle lost states"
    del sub


def test_declared_publishers_reach_later_subscribers(net: Deployment) -> None:
    """The programs put through declared publishers, which a client only sends
    on once the router told it of a matching subscriber."""
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    web = net.open("web")
    state1 = f"{ROOT}/vehicle/uav-01/state"
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    publishers = {
        state1: uav1.declare_publisher(state1),
        f"{ROOT}/vehicle/uav-01/event": uav1.declare_publisher(
            f"{ROOT}/vehicle/uav-01/event"
        ),
        setpoint1: gs.declare_publisher(setpoint1),
        f"{ROOT}/world": gs.declare_publisher(f"{ROOT}/world"),
        f"{ROOT}/planner/plan": gs.declare_publisher(f"{ROOT}/planner/plan"),
    }
    time.sleep(0.3)
    at_gs, at_uav1, at_web = Inbox(), Inbox(), Inbox()
    subscribers = [
        gs.declare_subscriber(f"{ROOT}/vehicle/*/state", at_gs),
        gs.declare_subscriber(f"{ROOT}/vehicle/*/event", at_gs),
        uav1.declare_subscriber(setpoint1, at_uav1),
        uav1.declare_subscriber(f"{ROOT}/world", at_uav1),
        web.declare_subscriber(f"{ROOT}/planner/plan", at_web),
    ]
    for key, inbox in (
        (state1, at_gs),
        (f"{ROOT}/vehicle/uav-01/event", at_gs),
        (setpoint1, at_uav1),
        (f"{ROOT}/world", at_uav1),
        (f"{ROOT}/planner/plan", at_web),
    ):
        publisher = publishers[key]
        _until(
            lambda p=publisher: p.put(b"x"), lambda k=key, i=inbox: bool(i.payloads(k))
        )
    del subscribers


def test_setpoints_reach_only_their_own_vehicle(net: Deployment) -> None:
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    at_own, at_other, at_wildcard = Inbox(), Inbox(), Inbox()
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    setpoint2 = f"{ROOT}/vehicle/uav-02/setpoint"
    subscribers = [
        uav1.declare_subscriber(setpoint1, at_own),
        uav1.declare_subscriber(setpoint2, at_other),
        uav1.declare_subscriber(f"{ROOT}/vehicle/*/setpoint", at_wildcard),
        uav1.declare_subscriber(f"{ROOT}/**", at_wildcard),
    ]
    _until(
        lambda: gs.put(setpoint1, b"ready"), lambda: bool(at_own.payloads(setpoint1))
    )
    gs.put(setpoint2, b"for-uav-02")
    gs.put(f"{ROOT}/planner/plan", b"for-uav-02")
    gs.put(setpoint1, b"for-uav-01")
    assert _wait(lambda: b"for-uav-01" in at_own.payloads(setpoint1))
    time.sleep(0.3)
    assert at_other.all_payloads() == []
    assert b"for-uav-02" not in at_wildcard.all_payloads()
    del subscribers


def _replies(session: Any, key: str, timeout_s: float = 1.0) -> list[bytes]:
    return [
        r.ok.payload.to_bytes()
        for r in session.get(key, timeout=timeout_s)
        if r.ok is not None
    ]


def test_a_vehicle_cannot_answer_another_vehicles_commands(net: Deployment) -> None:
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    cmd1 = f"{ROOT}/vehicle/uav-01/cmd"
    cmd2 = f"{ROOT}/vehicle/uav-02/cmd"
    queryables = [
        uav1.declare_queryable(cmd1, lambda q: q.reply(q.key_expr, b"uav-01")),
        uav1.declare_queryable(cmd2, lambda q: q.reply(q.key_expr, b"impostor")),
        uav1.declare_queryable(
            f"{ROOT}/vehicle/*/cmd", lambda q: q.reply(q.key_expr, b"impostor")
        ),
    ]
    assert _wait(lambda: _replies(gs, cmd1) == [b"uav-01"])
    assert _replies(gs, cmd2) == []
    del queryables


def test_liveliness_tokens_only_on_the_own_key(net: Deployment) -> None:
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    uav2 = net.open("uav-02")
    planner = f"{ROOT}/planner/alive"
    tokens = [
        uav1.liveliness().declare_token(f"{ROOT}/vehicle/uav-02/alive"),
        uav1.liveliness().declare_token(planner),
        uav1.liveliness().declare_token(f"{ROOT}/vehicle/uav-01/alive"),
    ]

    def alive(session: Any, key: str) -> list[str]:
        return sorted(
            str(r.ok.key_expr)
            for r in session.liveliness().get(key, timeout=1.0)
            if r.ok is not None
        )

    assert _wait(
        lambda: alive(gs, f"{ROOT}/vehicle/*/alive") == [f"{ROOT}/vehicle/uav-01/alive"]
    )
    assert alive(uav2, planner) == []  # uav-01's forged planner token
    tokens.append(gs.liveliness().declare_token(planner))
    assert _wait(lambda: alive(uav2, planner) == [planner])
    del tokens


def test_either_ground_station_may_lead_and_mirrors_the_other(
    net: Deployment,
) -> None:
    gs = net.open("gs")
    standby = net.open("gs-standby")
    uav1 = net.open("uav-01")
    leaders = f"{ROOT}/planner/leader/*/*"
    tokens = [
        uav1.liveliness().declare_token(f"{ROOT}/planner/leader/9/uav-01"),
        standby.liveliness().declare_token(f"{ROOT}/planner/leader/5/gs-standby"),
    ]

    def claims(session: Any) -> list[str]:
        return sorted(  # a session's own token may answer twice: count keys once
            {
                str(r.ok.key_expr)
                for r in session.liveliness().get(leaders, timeout=1.0)
                if r.ok is not None
            }
        )

    # the standby's claim reaches gs; the vehicle's forged one reaches nobody
    assert _wait(lambda: claims(gs) == [f"{ROOT}/planner/leader/5/gs-standby"])
    tokens.append(gs.liveliness().declare_token(f"{ROOT}/planner/leader/6/gs"))
    assert _wait(
        lambda: (
            claims(standby)
            == [f"{ROOT}/planner/leader/5/gs-standby", f"{ROOT}/planner/leader/6/gs"]
        )
    )
    # the standby mirrors the leader's mission state and world
    mirrored = Inbox()
    subscribers = [
        standby.declare_subscriber(f"{ROOT}/mission", mirrored),
        standby.declare_subscriber(f"{ROOT}/world", mirrored),
    ]
    for key in (f"{ROOT}/mission", f"{ROOT}/world"):
        _until(
            lambda k=key: gs.put(k, b"state"), lambda k=key: bool(mirrored.payloads(k))
        )
    del tokens, subscribers


def test_the_ui_reads_states_and_puts_nothing(net: Deployment) -> None:
    gs = net.open("gs")
    uav1 = net.open("uav-01")
    web = net.open("web")
    at_web, at_gs, at_uav1 = Inbox(), Inbox(), Inbox()
    state1 = f"{ROOT}/vehicle/uav-01/state"
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    subscribers = [
        web.declare_subscriber(f"{ROOT}/vehicle/*/state", at_web),
        gs.declare_subscriber(f"{ROOT}/vehicle/*/state", at_gs),
        uav1.declare_subscriber(setpoint1, at_uav1),
        uav1.declare_subscriber(f"{ROOT}/world", at_uav1),
    ]
    _until(lambda: uav1.put(state1, b"ready"), lambda: bool(at_web.payloads(state1)))
    _until(
        lambda: gs.put(setpoint1, b"ready"), lambda: bool(at_uav1.payloads(setpoint1))
    )
    for key in (setpoint1, f"{ROOT}/world", state1):
        web.put(key, b"from-web")
    gs.put(setpoint1, b"from-gs")
    uav1.put(state1, b"from-uav-01")
    assert _wait(lambda: b"from-gs" in at_uav1.payloads(setpoint1))
    assert _wait(lambda: b"from-uav-01" in at_gs.payloads(state1))
    time.sleep(0.3)
    assert b"from-web" not in at_uav1.all_payloads()
    assert b"from-web" not in at_gs.all_payloads()
    del subscribers


# --- planner shards --------------------------------------------------------------

SHARD_TICK = f"{ROOT}/planner/shard/tick"
ALL_SHARD_PLANS = f"{ROOT}/planner/shard/*/plan"
ALL_SHARDS_ALIVE = f"{ROOT}/planner/shard/*/alive"


def _plan_key(shard: str) -> str:
    return f"{ROOT}/planner/shard/{shard}/plan"


def _alive_key(shard: str) -> str:
    return f"{ROOT}/planner/shard/{shard}/alive"


def test_a_shard_puts_only_its_own_plan(net: Deployment) -> None:
    """Through a declared publisher, as the shard's bus puts it; the ground
    station and the other shard hear it. Another shard's plan, a setpoint, a
    vehicle's state, a tick: nobody receives them."""
    gs = net.open("gs")
    shard_a = net.open("shard-a")
    shard_b = net.open("shard-b")
    uav1 = net.open("uav-01")
    at_gs, at_b, at_uav1 = Inbox(), Inbox(), Inbox()
    subscribers = [
        gs.declare_subscriber(ALL_SHARD_PLANS, at_gs),
        gs.declare_subscriber(f"{ROOT}/vehicle/*/state", at_gs),
        shard_b.declare_subscriber(ALL_SHARD_PLANS, at_b),
        shard_b.declare_subscriber(SHARD_TICK, at_b),
        uav1.declare_subscriber(f"{ROOT}/vehicle/uav-01/setpoint", at_uav1),
    ]
    own = shard_a.declare_publisher(_plan_key("a"))
    _until(lambda: own.put(b"ready"), lambda: bool(at_gs.payloads(_plan_key("a"))))
    _until(lambda: own.put(b"ready"), lambda: bool(at_b.payloads(_plan_key("a"))))
    state1 = f"{ROOT}/vehicle/uav-01/state"
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    # the routes of the denied keys exist: the rightful writers reach the inboxes
    _until(lambda: uav1.put(state1, b"ready"), lambda: bool(at_gs.payloads(state1)))
    _until(
        lambda: gs.put(setpoint1, b"ready"), lambda: bool(at_uav1.payloads(setpoint1))
    )
    _until(
        lambda: gs.put(SHARD_TICK, b"ready"), lambda: bool(at_b.payloads(SHARD_TICK))
    )
    _until(
        lambda: shard_b.put(_plan_key("b"), b"ready"),
        lambda: bool(at_gs.payloads(_plan_key("b"))),
    )

    denied = {
        _plan_key("b"): (at_gs, at_b),
        setpoint1: (at_uav1,),
        state1: (at_gs,),
        SHARD_TICK: (at_b,),
    }
    publishers = [shard_a.declare_publisher(key) for key in denied]
    for publisher in publishers:
        publisher.put(b"from-shard-a")
    for key in denied:
        shard_a.put(key, b"from-shard-a")
    own.put(b"from-shard-a")
    assert _wait(lambda: b"from-shard-a" in at_gs.payloads(_plan_key("a")))
    assert _wait(lambda: b"from-shard-a" in at_b.payloads(_plan_key("a")))
    time.sleep(0.3)
    for key, inboxes in denied.items():
        for inbox in inboxes:
            assert b"from-shard-a" not in inbox.payloads(key), key
    del subscribers, publishers


def test_a_shard_hears_the_ticks_and_nothing_of_the_vehicles(net: Deployment) -> None:
    """The ground station's ShardTick, put through its declared publisher, reaches
    the shard; the shard cannot subscribe to vehicle keys or the mission, and a
    vehicle cannot subscribe to the ticks."""
    gs = net.open("gs")
    shard_a = net.open("shard-a")
    uav1 = net.open("uav-01")
    at_shard, at_uav1 = Inbox(), Inbox()
    subscribers = [
        shard_a.declare_subscriber(SHARD_TICK, at_shard),
        shard_a.declare_subscriber(f"{ROOT}/vehicle/**", at_shard),
        shard_a.declare_subscriber(f"{ROOT}/mission", at_shard),
        shard_a.declare_subscriber(f"{ROOT}/world", at_shard),
        uav1.declare_subscriber(SHARD_TICK, at_uav1),
        uav1.declare_subscriber(f"{ROOT}/vehicle/uav-01/setpoint", at_uav1),
    ]
    tick = gs.declare_publisher(SHARD_TICK)
    _until(lambda: tick.put(b"tick"), lambda: bool(at_shard.payloads(SHARD_TICK)))
    setpoint1 = f"{ROOT}/vehicle/uav-01/setpoint"
    _until(
        lambda: gs.put(setpoint1, b"ready"), lambda: bool(at_uav1.payloads(setpoint1))
    )
    uav1.put(f"{ROOT}/vehicle/uav-01/state", b"hidden")
    uav1.put(f"{ROOT}/vehicle/uav-01/event", b"hidden")
    for key in (setpoint1, f"{ROOT}/mission", f"{ROOT}/world"):
        gs.put(key, b"hidden")
    tick.put(b"last")
    gs.put(setpoint1, b"last")
    assert _wait(lambda: b"last" in at_shard.payloads(SHARD_TICK))
    assert _wait(lambda: b"last" in at_uav1.payloads(setpoint1))
    time.sleep(0.3)
    assert set(at_shard.all_payloads()) == {b"tick", b"last"}
    assert at_uav1.payloads(SHARD_TICK) == []
    del subscribers


def test_a_shards_token_only_on_its_own_key(net: Deployment) -> None:
    """The ground station watches the shards as mission control does (a
    liveliness subscriber with history, and a query): shard a's token on its own
    key reaches it; on shard b's key, or a vehicle's forged one, reaches nobody."""
    gs = net.open("gs")
    shard_a = net.open("shard-a")
    shard_b = net.open("shard-b")
    uav1 = net.open("uav-01")
    tokens = [
        shard_a.liveliness().declare_token(_alive_key("b")),
        shard_a.liveliness().declare_token(f"{ROOT}/planner/alive"),
        shard_a.liveliness().declare_token(f"{ROOT}/vehicle/uav-01/alive"),
        uav1.liveliness().declare_token(_alive_key("uav")),
        shard_a.liveliness().declare_token(_alive_key("a")),
    ]
    seen = Inbox()
    watchers = [
        gs.liveliness().declare_subscriber(ALL_SHARDS_ALIVE, seen, history=True)
    ]

    def alive(session: Any, key: str) -> list[str]:
        return sorted(
            {
                str(r.ok.key_expr)
                for r in session.liveliness().get(key, timeout=1.0)
                if r.ok is not None
            }
        )

    assert _wait(lambda: alive(gs, ALL_SHARDS_ALIVE) == [_alive_key("a")])
    assert _wait(lambda: bool(seen.payloads(_alive_key("a"))))
    assert alive(gs, f"{ROOT}/planner/alive") == []
    assert alive(gs, f"{ROOT}/vehicle/*/alive") == []
    # shard b's own token comes, and goes when it is undeclared
    b_token = shard_b.liveliness().declare_token(_alive_key("b"))
    assert _wait(lambda: len(seen.payloads(_alive_key("b"))) == 1)
    assert alive(gs, ALL_SHARDS_ALIVE) == [_alive_key("a"), _alive_key("b")]
    b_token.undeclare()
    assert _wait(lambda: len(seen.payloads(_alive_key("b"))) == 2)  # its DELETE
    assert alive(gs, ALL_SHARDS_ALIVE) == [_alive_key("a")]
    assert seen.keys() == {_alive_key("a"), _alive_key("b")}
    del tokens, watchers


# --- the programs, by their command lines ---------------------------------------


@pytest.mark.parametrize("auth", ["usrpwd", "tls"])
def test_groundstation_and_agent_meet_through_the_generated_configs(
    tmp_path: Path, processes: Processes, auth: str
) -> None:
    port = free_port()
    site = deploy_init(
        tmp_path / "site", port, *([] if auth == "tls" else ["--insecure-usrpwd"])
    )
    _start_router(processes, site, port)
    api_port = free_port()
    token = "deploy-test-token-0123456789abcdef"
    https = auth == "tls"
    gs = processes.start(
        "groundstation",
        "-m",
        "groundstation",
        "serve",
        "--zenoh-config",
        str(site / "groundstation.json5"),
        "--port",
        str(api_port),
        *(
            [
                "--api-tls-cert",
                str(site / "api.pem"),
                "--api-tls-key",
                str(site / "api.key"),
            ]
            if https
            else []
        ),
        env={"GS_API_TOKEN": token},
    )
    processes.start(
        "agent",
        "-m",
        "vehicle_agent",
        "--id",
        "uav-01",
        "--backend",
        "sim",
        "--zenoh-config",
        str(site / "agent-uav-01.json5"),
    )
    import httpx

    from web.api_client import ApiClient, tls_verify

    scheme = "https" if https else "http"
    client = httpx.Client(
        base_url=f"{scheme}://127.0.0.1:{api_port}",
        headers={"Authorization": f"Bearer {token}"},
        timeout=5.0,
        verify=tls_verify(site / "ca.pem" if https else None),
    )

    def uav01_alive() -> bool:
        try:
            vehicles = client.get("/api/v1/vehicles").json()
        except (httpx.HTTPError, ValueError):
            return False
        return any(
            v["vehicle_id"] == "uav-01"
            and v["alive"]
            and v["state_age_s"] is not None
            and v["state_age_s"] < 2.0
            for v in vehicles
        )

    wait_for(uav01_alive, 80, "uav-01 alive with fresh states in GET /api/v1/vehicles")
    # no secret in the ground station's log or on its command line
    assert token not in processes.log("groundstation")
    cmdline = Path(f"/proc/{gs.pid}/cmdline").read_bytes().decode()
    assert token not in cmdline
    if not https:
        return
    # the API over HTTPS only: the UI's client trusts the deployment's CA; plain
    # HTTP, or HTTPS against the system's CAs, gets nowhere
    with ApiClient(f"https://127.0.0.1:{api_port}", ca_file=site / "ca.pem") as ui:
        assert ui.check_token(token).ok
    with pytest.raises(httpx.HTTPError):
        httpx.get(f"http://127.0.0.1:{api_port}/api/v1/health", timeout=5.0)
    with pytest.raises(httpx.ConnectError, match="CERTIFICATE_VERIFY_FAILED"):
        httpx.get(f"https://127.0.0.1:{api_port}/api/v1/health", timeout=5.0)

"""Shared fixtures: free loopback ports, an in-process Zenoh router, child processes.

Every test that touches the network gets its own ports on 127.0.0.1 and multicast
scouting off, so parallel runs never hear each other; every child process runs in
its own session and is stopped by PID at teardown, also when the test fails.
"""

import contextlib
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

# before anything imports numba: the planner package sets numba's CPU features (its
# docstring), and one feature set keeps one compiled copy of every kernel in the cache
import groundstation.planner  # noqa: F401

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _recordings_in_tmp(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Missions flown by tests (and their child processes) are recorded under the
    test's temporary directory, never in the user's state directory."""
    monkeypatch.setenv("GS_RECORDINGS_DIR", str(tmp_path_factory.mktemp("missions")))


def _ports_below_ephemeral() -> range:
    """The ports below the kernel's ephemeral range, which outgoing connections
    take their local port from (an empty range where that is not known)."""
    try:
        low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return range(0)
    return range(max(PORT_FLOOR, low - PORT_SPAN), low)


PORT_FLOOR = 10_000
PORT_SPAN = 12_000
"""free_port draws from up to this many ports below the ephemeral range."""
_ports_given: set[int] = set()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now and that this test run has not
    handed out before; drawn below the ephemeral range, so that no outgoing
    connection (a Zenoh session, an HTTP client) takes it before the child that
    was given it binds it (a port the kernel picks for bind(0) is one of those)."""
    pool = _ports_below_ephemeral()
    for _ in range(100 if pool else 0):
        port = random.choice(pool)
        if port in _ports_given:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _ports_given.add(port)
        return port
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    _ports_given.add(port)
    return port


@pytest.fixture
def router_locator() -> Iterator[str]:
    """A Zenoh router in this process on a free port; yields its locator."""
    from groundstation.bus import open_router
    from groundstation.protocol.transport import ZenohEndpoints

    locator = f"tcp/127.0.0.1:{free_port()}"
    session = open_router(ZenohEndpoints(mode="router", listen=(locator,)))
    yield locator
    session.close()


LOG_TAIL_LINES = 25
"""How much of each child's log a failed test's report shows [lines]."""


class Processes:
    """Starts children with logs under the test's tmp dir; stops them by PID."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.children: list[tuple[str, subprocess.Popen[bytes]]] = []

    def start(
        self, name: str, *args: str, env: dict[str, str] | None = None
    ) -> subprocess.Popen[bytes]:
        log = (self.log_dir / f"{name}.log").open("wb")
        proc = subprocess.Popen(
            [sys.executable, *args],
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            cwd=REPO,
            env={**os.environ, "OMP_WAIT_POLICY": "passive", **(env or {})},
        )
        self.children.append((name, proc))
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def start_sim_swarm(
        self, locator: str, count: int, name: str = "agents"
    ) -> subprocess.Popen[bytes]:
        """``count`` simulated agents in one ``vehicle_agent --swarm`` process, in
        the ideal world, on the holding pattern's take-off circle (seed 0)."""
        from groundstation.scenarios.holding import takeoff_layout_m

        return self.start(
            name,
            "-m",
            "vehicle_agent",
            "--swarm",
            str(count),
            "--backend",
            "sim",
            "--sim-world",
            "ideal",
            "--connect",
            locator,
            *[f"--start-enu={e:.2f},{n:.2f}" for e, n in takeoff_layout_m(count)],
            "--seed",
            "0",
        )

    def kill(self, proc: subprocess.Popen[bytes], sig: int = signal.SIGKILL) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        proc.wait(10)

    def stop_all(self) -> None:
        for _, proc in self.children:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGTERM)
        for _, proc in self.children:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)

    def tails(self, lines: int = LOG_TAIL_LINES) -> str:
        """The last ``lines`` of every child's log, each under its name and exit
        code (None: still running)."""
        out = []
        for name, proc in self.children:
            try:
                text = self.log(name).splitlines()[-lines:]
            except OSError as exc:
                text = [f"(no log: {exc})"]
            out.append(f"--- {name} (pid {proc.pid}, exit {proc.poll()}) ---")
            out.extend(text)
        return "\n".join(out)


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    procs = Processes(tmp_path)
    yield procs
    procs.stop_all()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(
    item: pytest.Item, call: pytest.CallInfo[None]
) -> Iterator[None]:
    """A test that fails while it runs children shows the end of their logs in its
    report: in CI those logs are gone with the run's temporary directory."""
    report: pytest.TestReport = yield
    procs = getattr(item, "funcargs", {}).get("processes")
    if report.when == "call" and report.failed and isinstance(procs, Processes):
        report.sections.append(("child processes' logs (last lines)", procs.tails()))
    return report


def wait_for(
    predicate: Callable[[], bool],
    timeout_s: float,
    what: str | Callable[[], str],
    interval_s: float = 0.1,
) -> None:
    """Poll ``predicate`` until true; fail the test with ``what`` on timeout (a
    callable: asked then, to say what was seen last)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval_s)
    said = what() if callable(what) else what
    pytest.fail(f"timed out after {timeout_s:.0f} s waiting for {said}")


def _skip_reason(report: pytest.TestReport) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Where PI_SWARM_STRICT_SKIPS=1 (CI), a skip for anything but a declared
    optional piece (``tests/optional.py``) fails the run, listed with its reason."""
    from tests.optional import STRICT_ENV, is_declared

    if os.environ.get(STRICT_ENV) != "1":
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is None:
        return
    undeclared = [
        (report.nodeid, _skip_reason(report))
        for report in reporter.stats.get("skipped", [])
        if not is_declared(_skip_reason(report))
    ]
    if not undeclared:
        return
    lines = [f"  {nodeid}: {why}" for nodeid, why in undeclared]
    reporter.write_line(
        f"{STRICT_ENV}=1: {len(undeclared)} test(s) skipped for a reason that is not "
        "a missing optional piece (tests/optional.py):",
        red=True,
    )
    for line in lines:
        reporter.write_line(line, red=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED

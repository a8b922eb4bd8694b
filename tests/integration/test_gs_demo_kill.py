"""A SIGKILLed ``groundstation demo`` takes its agent processes with it."""

import signal
import sys
from pathlib import Path

import pytest

from tests.conftest import free_port, wait_for

pytestmark = [
    pytest.mark.integration,
    pytest.mark.timeout(180),
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux only"),
]


def children_of(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, IndexError):
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def gone(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] == "Z"


def test_the_agents_die_with_a_killed_demo(processes, tmp_path) -> None:
    demo = processes.start(
        "demo",
        "-m",
        "groundstation",
        "demo",
        "--vehicles",
        "2",
        "--headless",
        "--duration",
        "60",
        "--router-port",
        str(free_port()),
        "--api-port",
        str(free_port()),
        "--web-port",
        str(free_port()),
        "--log-dir",
        str(tmp_path / "demo-logs"),
    )
    wait_for(lambda: len(children_of(demo.pid)) >= 2, 60, "the demo's two agents")
    agents = children_of(demo.pid)
    logs = tmp_path / "demo-logs"

    def agents_running() -> bool:
        """Both agents say they run (connected, taking commands), or one ended."""
        running = [
            "agent(s) running" in p.read_text(errors="replace")
            for p in logs.glob("agent*.log")
        ]
        return any(gone(pid) for pid in agents) or running.count(True) >= 2

    wait_for(agents_running, 60, "the demo's two agents running")  # under way
    assert not any(gone(pid) for pid in agents), processes.log("demo")
    processes.kill(demo, signal.SIGKILL)
    wait_for(
        lambda: all(gone(pid) for pid in agents),
        10,
        f"agents {agents} to end after the demo was killed",
    )

"""The demo's children die with it, whatever signal kills the parent."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from groundstation.processes import spawn, stop_all

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux-only"
)

_PARENT = """
import sys, time
from pathlib import Path
from groundstation.processes import spawn
child = spawn("sleeper", [sys.executable, "-c", "import time; time.sleep(60)"],
              Path(sys.argv[1]))
print(child.process.pid, flush=True)
time.sleep(60)
"""


def gone(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] == "Z"  # a zombie has ended


def test_a_child_ends_when_its_parent_is_killed(tmp_path: Path) -> None:
    parent = subprocess.Popen(
        [sys.executable, "-c", _PARENT, str(tmp_path)],
        stdout=subprocess.PIPE,
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        assert parent.stdout is not None
        child_pid = int(parent.stdout.readline())
        assert not gone(child_pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait(5)
        deadline = time.monotonic() + 5.0
        while not gone(child_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert gone(child_pid), "the child outlived its SIGKILLed parent"
    finally:
        parent.kill()
        parent.wait(5)
        if not gone(child_pid):
            os.kill(child_pid, signal.SIGKILL)


def test_spawn_and_stop_all(tmp_path: Path) -> None:
    child = spawn("echo", [sys.executable, "-c", "print('hello')"], tmp_path)
    child.process.wait(10)
    assert child.log_path.read_text().strip() == "hello"
    sleeper = spawn(
        "sleeper", [sys.executable, "-c", "import time; time.sleep(60)"], tmp_path
    )
    assert sleeper.alive
    stop_all([sleeper], grace_s=5.0)
    assert not sleeper.alive

"""Child processes of the demo: started in their own session, stopped by PID.

Each child's output goes to its own log file so that a failing agent can be read
after the run; ``stop_all`` sends SIGTERM (a clean shutdown: agents undeclare their
tokens; SIGINT may be ignored by the children of a background job), then SIGKILL
after a grace period.
"""

import contextlib
import logging
import os
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path

_log = logging.getLogger(__name__)


@dataclass
class Child:
    name: str
    process: subprocess.Popen[bytes]
    log_path: Path

    @property
    def alive(self) -> bool:
        return self.process.poll() is None


def spawn(
    name: str, argv: list[str], log_dir: Path, env: dict[str, str] | None = None
) -> Child:
    """Start ``argv`` in a new session, its output in ``log_dir/name.log``."""
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f"{name}.log"
    with log_path.open("wb") as log_file:
        process = subprocess.Popen(
            argv,
            stdout=log_file,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, **(env or {})},
        )
    return Child(name, process, log_path)


def stop_all(children: list[Child], grace_s: float = 5.0) -> None:
    """SIGTERM every child, wait up to ``grace_s``, SIGKILL what is left."""
    for child in children:
        if child.alive:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(child.process.pid, signal.SIGTERM)
    for child in children:
        try:
            child.process.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            _log.warning("%s did not stop in %.0f s: killing it", child.name, grace_s)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(child.process.pid, signal.SIGKILL)
            child.process.wait(timeout=grace_s)

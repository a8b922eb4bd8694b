"""Child processes of the demo: started in their own session, stopped by PID.

Each child's output goes to its own log file so that a failing agent can be read
after the run; ``stop_all`` sends SIGTERM (a clean shutdown: agents undeclare their
tokens; SIGINT may be ignored by the children of a background job), then SIGKILL
after a grace period.

The children never outlive the demo: on Linux each one asks the kernel for SIGTERM
when its parent dies (``prctl(PR_SET_PDEATHSIG)``), so they end even when the demo
is killed by SIGKILL and its ``finally`` never runs. The kernel sends that signal
when the *thread* that forked the child exits, not the process: spawn from the main
thread (or from one that lives as long as the demo). Elsewhere (no prctl) children
are only stopped by ``stop_all``.
"""

import contextlib
import ctypes
import ctypes.util
import logging
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

_log = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1
"""prctl option: the signal the calling process gets when its parent dies
(linux/prctl.h; man 2 PR_SET_PDEATHSIG)."""


def _parent_death_signal() -> Callable[[], None] | None:
    """A ``preexec_fn`` giving the child SIGTERM when its parent dies; None where
    the platform has no prctl. Resolved in the parent, so that the child only
    calls into libc between fork and exec."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None
    parent_pid = os.getpid()

    def preexec() -> None:
        if prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
        if os.getppid() != parent_pid:
            # the parent died before prctl took effect: nobody will signal us
            os.kill(os.getpid(), signal.SIGTERM)

    return preexec


@dataclass
class Child:
    name: str
    process: subprocess.Popen[bytes]
    log_path: Path

    @property
    def alive(self) -> bool:
        return self.process.poll() is None


def spawn(
    name: str,
    argv: list[str],
    log_dir: Path,
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
) -> Child:
    """Start ``argv`` in a new session, its output in ``log_dir/name.log``, in
    ``cwd`` (None: this process's working directory).

    The child gets SIGTERM when the calling thread exits (see the module's
    docstring): call this from the main thread.

    Raises:
        OSError: the program cannot be started.
    """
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
            cwd=cwd,
            preexec_fn=_parent_death_signal(),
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

"""A skip means "this machine cannot run it": under PI_SWARM_STRICT_SKIPS=1 (CI) a
skip for anything but a declared optional piece fails the run."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO
from tests.optional import is_declared, reason

_TESTS = """
import pytest
from tests.optional import skip_without

def test_declared():
    skip_without("arducopter", "PI_SWARM_ARDUCOPTER is not set")

def test_passes():
    pass
"""

_UNDECLARED = """
import pytest

def test_undeclared():
    pytest.skip("the module is not written yet")
"""


def _pytest(
    tmp_path: Path, source: str, strict: bool
) -> subprocess.CompletedProcess[str]:
    test_file = tmp_path / "test_sample.py"
    test_file.write_text(source)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("PI_SWARM_STRICT_SKIPS", None)
    if strict:
        env["PI_SWARM_STRICT_SKIPS"] = "1"
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-c",
            os.devnull,
            "-p",
            "tests.conftest",
            "--rootdir",
            str(tmp_path),
            str(test_file),
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_a_declared_optional_piece_may_be_skipped_without(tmp_path: Path) -> None:
    done = _pytest(tmp_path, _TESTS, strict=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 passed, 1 skipped" in done.stdout


def test_any_other_skip_fails_a_strict_run_and_says_why(tmp_path: Path) -> None:
    done = _pytest(tmp_path, _UNDECLARED, strict=True)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "test_undeclared: Skipped: the module is not written yet" in done.stdout
    lenient = _pytest(tmp_path, _UNDECLARED, strict=False)
    assert lenient.returncode == 0, lenient.stdout + lenient.stderr


def test_reasons_name_a_declared_piece() -> None:
    assert is_declared("Skipped: " + reason("torch", "not installed"))
    assert not is_declared("Skipped: optional zenoh missing: no")
    with pytest.raises(ValueError, match="not an optional piece"):
        reason("zenoh", "a dependency")

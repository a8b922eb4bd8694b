"""``groundstation --version`` names the lock an environment was installed from."""

import subprocess
import sys
from pathlib import Path

from groundstation import provenance


def test_the_version_names_the_recorded_lock_and_a_lock_changed_since(
    tmp_path: Path,
) -> None:
    lock = tmp_path / "uv.lock"
    lock.write_text("version = 1\n")
    digest = provenance.lock_digest(lock)
    provenance.record(lock, prefix=tmp_path)

    line = provenance.version_line(prefix=tmp_path)
    assert f"uv.lock sha256 {digest[:12]}" in line
    assert "run make setup" not in line

    lock.write_text("version = 2\n")
    changed = provenance.version_line(prefix=tmp_path)
    assert f"uv.lock sha256 {digest[:12]}" in changed
    assert f"is now {provenance.lock_digest(lock)[:12]}: run make setup" in changed


def test_an_environment_without_a_record_says_so(tmp_path: Path) -> None:
    assert "no recorded lock" in provenance.version_line(prefix=tmp_path)
    (tmp_path / provenance.RECORD_NAME).write_text("{not json")
    assert "no recorded lock" in provenance.version_line(prefix=tmp_path)


def test_the_cli_prints_it() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "groundstation", "--version"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.startswith("pi-swarm ")

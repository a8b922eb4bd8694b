"""Which lock an installation came from: ``groundstation --version``.

``make setup`` installs exactly ``uv.lock`` and then runs
``python -m groundstation.provenance record uv.lock``, which writes the lock's SHA-256
into the virtual environment (``sys.prefix``). ``--version`` reads it back, so two
machines can tell whether they run the same package set; an installation made some
other way says that it has no recorded lock rather than guessing one.
"""

import hashlib
import importlib.metadata
import json
import platform
import sys
from pathlib import Path

RECORD_NAME = "pi-swarm-lock.json"
"""The file in the environment's prefix that names the lock it was installed from."""


def _record_path(prefix: Path | None = None) -> Path:
    return (Path(sys.prefix) if prefix is None else prefix) / RECORD_NAME


def lock_digest(lock_file: Path) -> str:
    """SHA-256 of a lock file's bytes, hex."""
    return hashlib.sha256(lock_file.read_bytes()).hexdigest()


def record(lock_file: Path, prefix: Path | None = None) -> Path:
    """Write which lock this environment was just installed from; return the file."""
    path = _record_path(prefix)
    entry = {
        "lock_file": str(lock_file.resolve()),
        "lock_sha256": lock_digest(lock_file),
        "python": platform.python_version(),
    }
    path.write_text(json.dumps(entry, indent=2) + "\n")
    return path


def version_line(prefix: Path | None = None) -> str:
    """``pi-swarm 0.1.0 (uv.lock sha256 1a2b3c4d5e6f, CPython 3.11.7)``, and a warning
    when the lock in the checkout has changed since this environment was installed."""
    try:
        version = importlib.metadata.version("pi-swarm")
    except importlib.metadata.PackageNotFoundError:
        version = "(not installed)"
    python = f"{platform.python_implementation()} {platform.python_version()}"
    path = _record_path(prefix)
    try:
        entry = json.loads(path.read_text())
        digest = str(entry["lock_sha256"])
        lock_file = Path(str(entry["lock_file"]))
    except (OSError, ValueError, KeyError, TypeError):
        unrecorded = "no recorded lock: not installed by make setup"
        return f"pi-swarm {version} ({unrecorded}; {python})"
    line = f"pi-swarm {version} (uv.lock sha256 {digest[:12]}, {python})"
    try:
        current = lock_digest(lock_file)
    except OSError:
        return line
    if current != digest:
        line += f"; {lock_file} is now {current[:12]}: run make setup"
    return line


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) == 2 and args[0] == "record":
        print(f"recorded {record(Path(args[1]))}")
        return 0
    if not args:
        print(version_line())
        return 0
    print(
        "usage: python -m groundstation.provenance [record LOCK_FILE]", file=sys.stderr
    )
    return 2


if __name__ == "__main__":
    sys.exit(main())

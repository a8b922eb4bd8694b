"""Heavy or external libraries stay behind their seams (STYLE §8).

zenoh only in the ``bus.py`` modules, numba only in kernel modules, pymavlink only in
the MAVLink edge (the agent's backend and the simulator's SITL endpoint), FastAPI
only in the API and the CLI. Checked on the source, so a new module that reaches
past a seam fails here with its file and line.
"""

import ast
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("groundstation", "vehicle_agent", "simulator", "web")

ALLOWED = {
    "zenoh": [
        "groundstation/bus.py",
        "groundstation/recording/bus.py",
        "groundstation/sharding/bus.py",
        "vehicle_agent/bus.py",
        "web/bus.py",
        # the one zenoh.Config builder the three programs share
        "groundstation/protocol/zenoh_config.py",
    ],
    "numba": ["groundstation/planner/kernels*.py", "simulator/kernels/*.py"],
    # the agent's link to its autopilot, and the simulator's SITL endpoint
    "pymavlink": ["vehicle_agent/backends/mavlink/link.py", "simulator/sitl/*.py"],
    "fastapi": ["groundstation/api/*.py"],
    "viser": ["web/*.py"],
}


def imported_roots(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name.split(".")[0], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.module.split(".")[0], node.lineno))
    return found


def sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


@pytest.mark.parametrize("library", sorted(ALLOWED))
def test_library_is_imported_only_behind_its_seam(library):
    offenders = []
    for path in sources():
        rel = path.relative_to(ROOT).as_posix()
        if any(fnmatch(rel, pattern) for pattern in ALLOWED[library]):
            continue
        offenders += [
            f"{rel}:{line}" for root, line in imported_roots(path) if root == library
        ]
    assert not offenders, f"{library} imported outside its seam: {offenders}"


def test_the_seams_exist():
    for library, patterns in ALLOWED.items():
        assert any(
            fnmatch(p.relative_to(ROOT).as_posix(), pattern)
            for p in sources()
            for pattern in patterns
        ), library

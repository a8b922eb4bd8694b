"""Importing the light modules must not drag in the heavy ones (STYLE §2, §7).

Agents on companion computers and the UI import the protocol; each check runs
``import X`` in a fresh interpreter and inspects ``sys.modules`` there, so what
this test process already imported does not matter.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

_PROBE = """
import importlib, importlib.util, json, sys
name = sys.argv[1]
try:
    found = importlib.util.find_spec(name) is not None
except ModuleNotFoundError:
    found = False
if found:
    importlib.import_module(name)
print(json.dumps({"found": found, "modules": sorted(sys.modules)}))
"""


def _modules_after_import(module: str) -> list[str]:
    """``sys.modules`` of a fresh interpreter after ``import module``."""
    result = subprocess.run(
        [sys.executable, "-c", _PROBE, module],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["found"], f"{module} does not exist: the check names a module we ship"
    return list(report["modules"])


def _loaded(modules: list[str], package: str) -> bool:
    return any(m == package or m.startswith(package + ".") for m in modules)


@pytest.mark.parametrize(
    ("module", "forbidden"),
    [
        ("groundstation.protocol", ["numba", "fastapi", "viser", "zenoh", "pymavlink"]),
        ("vehicle_agent.agent", ["numba", "fastapi", "viser"]),
        ("web.fleet_view", ["numba", "fastapi"]),
    ],
)
def test_import_leaves_heavy_packages_out(module: str, forbidden: list[str]) -> None:
    modules = _modules_after_import(module)
    assert _loaded(modules, module.split(".")[0])
    loaded = [package for package in forbidden if _loaded(modules, package)]
    assert loaded == [], f"import {module} loaded {loaded}"


def test_protocol_loads_no_other_part_of_the_ground_station() -> None:
    modules = _modules_after_import("groundstation.protocol")
    project = [
        m
        for m in modules
        if m.split(".")[0] in ("groundstation", "vehicle_agent", "simulator", "web")
    ]
    assert project
    assert all(
        m == "groundstation" or m.startswith("groundstation.protocol") for m in project
    ), project


def test_protocol_needs_nothing_but_msgspec_outside_the_standard_library() -> None:
    modules = _modules_after_import("groundstation.protocol")
    third_party = {
        m.split(".")[0]
        for m in modules
        if m.split(".")[0] not in sys.stdlib_module_names
        and not m.startswith(("groundstation", "_"))
    }
    # msgspec itself imports typing_extensions.
    assert third_party <= {"msgspec", "typing_extensions"}, third_party

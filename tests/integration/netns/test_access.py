"""Access per vehicle, through the real commands, across namespaces.

The swarm of ``swarm.py`` (router, ``groundstation serve``, ``uav-01``/``uav-02``
in host ``agents``, ``uav-03`` in ``solo``), from a ``deploy init`` that also
lists two spare vehicles, ``uav-04`` and ``uav-05``: their credentials and rules
exist, but no honest agent of theirs runs until the end. While the three fly a
holding mission, host ``intruder`` runs three ``vehicle_agent`` processes by the
real command line:

- ``uav-04`` with a copy of ``agent-uav-04.json5`` whose password is changed: the
  router refuses its session;
- ``uav-05`` with ``agent-uav-01.json5``: a valid credential, but uav-01's rules,
  so none of uav-05's state, events or token passes the router;
- ``uav-02`` with ``agent-uav-01.json5`` again, on the ground 28 m from the ring:
  an impostor of a live vehicle, whose states would show in the ground station
  as a second instance of ``uav-02`` (a duplicate-id conflict, another
  ``instance_id``, a landed vehicle far off the ring).

Neither spare ever appears in GET /vehicles (curl inside ``gs``), and the
ground station's view of the three is what it was: tracking, same instance, no
conflict, ``uav-02`` on the ring. Then, as the control that shows these checks
can fail, the intruders are stopped and ``uav-04`` and ``uav-05`` are started
with their own generated configs, unchanged, in the same host: both appear.
"""

import math
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import wait_for
from tests.integration.netns.swarm import HOSTS, IDS, PYTHON, Swarm
from tests.integration.netns.test_faults import assert_tracking_throughout, fly
from tests.integration.netns.topology import Topology, namespaces

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(180)]

SPARE = ("uav-04", "uav-05")
INTRUDER = "intruder"
IMPOSTOR_ENU = (-20.0, -20.0)
"""Where the impostor of ``uav-02`` sits, on the ground, 28 m from the origin: far
off the 7 m ring the real one flies [m]."""
WATCH_S = 4.0
"""How long the intruders run while the ground station is watched [s]: longer
than the registry's 3 s window within which the impostor's states, interleaved
with the live vehicle's, would be declared a conflict, and many state periods
(25 Hz) for a spare's state to show."""
_PASSWORD = re.compile(r'password: "[^"]*"')


@pytest.fixture
def topology(tmp_path: Path) -> Iterator[Topology]:
    with namespaces((*HOSTS, INTRUDER), tmp_path, "namespace access tests") as topo:
        yield topo


@pytest.fixture
def swarm(topology: Topology, tmp_path: Path) -> Iterator[Swarm]:
    with Swarm(topology, tmp_path, spare=SPARE) as s:
        yield s


def _agent(swarm: Swarm, name: str, vehicle_id: str, config: Path, enu: str) -> Any:
    """``vehicle_agent`` in host ``intruder`` by its real command line."""
    return swarm.topo.start(
        name,
        INTRUDER,
        PYTHON, "-m", "vehicle_agent", "--id", vehicle_id,
        "--zenoh-config", str(config),
        "--backend", "sim", "--sim-world", "ideal", "--seed", "0",
        f"--start-enu={enu}",
    )  # fmt: skip


def _wrong_password_copy(swarm: Swarm, vehicle_id: str) -> Path:
    """``agent-<id>.json5`` with only its password changed (mode 0600)."""
    text = (swarm.site / f"agent-{vehicle_id}.json5").read_text()
    wrong, count = _PASSWORD.subn('password: "not-the-password-0123456789"', text)
    assert count == 1, "the generated agent config has no usrpwd password"
    assert wrong != text
    out = swarm.tmp / f"agent-{vehicle_id}-wrong-password.json5"
    out.write_text(wrong)
    out.chmod(0o600)
    return out


def _running(swarm: Swarm, name: str, vehicle_id: str) -> bool:
    return f"1 agent(s) running ({vehicle_id})" in swarm.topo.log(name)


def test_wrong_password_and_impostors_are_kept_out(swarm: Swarm) -> None:
    fly(swarm)
    before = swarm.vehicles()
    instances = {v: before[v]["instance_id"] for v in IDS}
    assert all(instances.values()), before

    site = swarm.site
    start_s = time.time()
    wrong = _agent(
        swarm, "wrong-password", "uav-04", _wrong_password_copy(swarm, "uav-04"), "20,0"
    )
    impostor_spare = _agent(
        swarm, "impostor-uav-05", "uav-05", site / "agent-uav-01.json5", "0,20"
    )
    east, north = IMPOSTOR_ENU
    impostor_live = _agent(
        swarm,
        "impostor-uav-02",
        "uav-02",
        site / "agent-uav-01.json5",
        f"{east:.1f},{north:.1f}",
    )
    # the impostors have a session (their credential is valid) and publish
    wait_for(
        lambda: (
            _running(swarm, "impostor-uav-05", "uav-05")
            and _running(swarm, "impostor-uav-02", "uav-02")
        ),
        30,
        "both impostors running",
        0.25,
    )
    running_s = time.time()
    # A window, not a condition: that nothing of the intruders gets through
    # shows only by watching the ground station while they run.
    time.sleep(WATCH_S)
    end_s = time.time()
    assert impostor_spare.poll() is None, swarm.topo.log("impostor-uav-05")
    assert impostor_live.poll() is None, swarm.topo.log("impostor-uav-02")
    wrong_rc = wrong.poll()
    wrong_log = swarm.topo.log("wrong-password")
    assert "agent(s) running" not in wrong_log, wrong_log

    samples = swarm.samples_between(start_s, end_s)
    watched = swarm.samples_between(running_s, end_s)
    assert len(watched) >= WATCH_S, len(watched)  # polled every 0.25 s
    for sample in samples:
        assert not set(sample.vehicles) & set(SPARE), sample.vehicles.keys()
        assert set(sample.vehicles) == set(IDS), sample.vehicles.keys()
    assert_tracking_throughout(samples, IDS)
    radii: list[float] = []
    for sample in samples:
        for v in IDS:
            seen = sample.vehicles[v]
            assert seen["instance_id"] == instances[v], (v, seen)
            assert seen["conflict"] is None, (v, seen)
            assert seen["alive"], (v, seen)
        east_m, north_m, _ = sample.vehicles["uav-02"]["position_m"]
        radii.append(math.hypot(east_m, north_m))
        assert math.hypot(east_m - east, north_m - north) > 10.0, sample
    health = swarm.get("/api/v1/health").body
    assert health["conflicts"] == [], health
    assert health["vehicles_alive"] == len(IDS), health
    assert swarm.mission_phase() == "running"

    # The control: the same host, the spares' own generated configs, unchanged.
    for proc in (wrong, impostor_spare, impostor_live):
        if proc.poll() is None:
            swarm.topo.kill(proc)
    control_s = time.time()
    for i, v in enumerate(SPARE):
        _agent(swarm, f"honest-{v}", v, site / f"agent-{v}.json5", f"{20 * i},-20")

    def spares_seen() -> bool:
        vehicles = swarm.vehicles()
        return all(
            v in vehicles
            and vehicles[v]["alive"]
            and (vehicles[v]["state_age_s"] or 99.0) < 1.0
            for v in SPARE
        )

    wait_for(spares_seen, 40, "the spares with their own configs", 0.25)
    seen_s = time.time()
    print(
        f"\naccess: wrong-password agent rc {wrong_rc} "
        f"({'exited' if wrong_rc is not None else 'still running'}); "
        f"{len(samples)} GET /vehicles answers over {end_s - start_s:.1f} s, "
        f"{len(watched)} with both impostors running: only {', '.join(IDS)}, "
        f"same instances, no conflict; uav-02 radius "
        f"{min(radii):.2f}-{max(radii):.2f} m; the spares with their own configs "
        f"seen {seen_s - control_s:.1f} s after they started"
    )

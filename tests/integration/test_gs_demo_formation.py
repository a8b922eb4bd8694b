"""The fourth scenario flies in the demo: formation transit from the take-off ring
to its goal, with the mission recorded to MCAP and its summary in the report."""

import json

import pytest

from groundstation.recording.reader import read_recording, recording_info
from tests.conftest import free_port

pytestmark = [
    pytest.mark.integration,
    pytest.mark.slow,
    pytest.mark.timeout(240),
]


def test_the_swarm_flies_to_the_goal_in_formation(processes, tmp_path) -> None:
    report_path = tmp_path / "report.json"
    demo = processes.start(
        "demo",
        "-m",
        "groundstation",
        "--log-level",
        "WARNING",
        "demo",
        "--vehicles",
        "4",
        "--scenario",
        "formation",
        "--duration",
        "30",
        "--headless",
        "--report",
        str(report_path),
        "--recordings-dir",
        str(tmp_path / "missions"),
        "--router-port",
        str(free_port()),
        "--api-port",
        str(free_port()),
        "--log-dir",
        str(tmp_path / "logs"),
    )
    assert demo.wait(timeout=220) == 0, processes.log("demo")
    report = json.loads(report_path.read_text())
    assert report["scenario"] == "formation"
    assert report["phase"] == "done"
    assert report["complete"] is True
    # 40 m east in a line abreast, from the ring, in wind with noisy sensors
    assert report["centroid_distance_to_goal_m"] < 3.0, report
    assert report["formation_rms_error_m"] < 2.0, report
    assert report["min_separation_m"] > 1.5, report
    log = processes.log("demo")
    assert f"mission recording {report['recording']}" in log
    info = recording_info(report["recording"])
    assert info.finished
    assert info.metadata is not None
    assert info.metadata.scenario == "formation"
    phases = [
        m.data["phase"] for m in read_recording(info.path, topics=["mission/phase"])
    ]
    assert phases == ["preflight", "takeoff", "running", "landing", "done"]

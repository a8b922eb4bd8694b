"""The UI load bench's verdict and frame figures (the runs themselves need
Chromium and minutes: ``groundstation bench ui``, make bench)."""

import os
import time

import pytest

from groundstation.benchmarks.ui_load import (
    RunResult,
    _CpuSampler,
    _free_port,
    _Sockets,
    median_run,
    process_kind,
    split_cpus,
    verdict,
    within,
)
from tests.conftest import wait_for


def test_within_ten_percent_or_under_the_floor() -> None:
    assert within(0.02, 0.0219, floor=0.01) is True
    assert within(0.02, 0.0221, floor=0.01) is False
    assert (
        within(0.001, 0.009, floor=0.01) is True
    )  # both under 1 %: no verdict of ratios
    assert within(None, 0.5, floor=0.01) is None


def test_frame_summary() -> None:
    run = RunResult(
        tabs=3,
        deadline_miss_ratio=0.0,
        replan_ms_p99=9.0,
        replan_ms_p50=5.0,
        ticks=900,
        frame_ms=[16.0, 17.0, 18.0, 100.0],
    )
    summary = run.frame_summary()
    assert summary["frame_ms_p50"] == pytest.approx(17.5)
    assert summary["fps_p50"] == pytest.approx(1000.0 / 17.5)
    assert RunResult(0, None, None, None, None).frame_summary()["frame_ms_p50"] is None


def test_processes_are_told_apart_by_their_command_lines() -> None:
    python = "/work/main/.venv/bin/python"
    assert process_kind(f"{python} -m web --host 127.0.0.1 --port 8080") == "ui server"
    assert process_kind(f"{python} -m vehicle_agent --id uav-01") == "agents"
    assert process_kind(f"{python} -m groundstation demo --vehicles 10") == (
        "ground station"
    )
    assert process_kind("/usr/lib/chromium/chromium --type=gpu-process") == "browser"
    driver = "/x/playwright/driver/node /x/playwright/driver/package/cli.js run-driver"
    assert process_kind(driver) == "browser"


def test_the_verdict_compares_each_run_with_tabs_against_the_one_without() -> None:
    base = RunResult(0, 0.0, 20.0, 8.0, 900)
    split = RunResult(3, 0.005, 21.5, 8.2, 900, placement="split")
    shared = RunResult(3, 0.02, 70.0, 15.0, 900, placement="shared")
    assert verdict(base, split) == {
        "deadline_miss_ratio_within_10pct": True,
        "replan_p99_within_10pct": True,
    }
    assert verdict(base, shared) == {
        "deadline_miss_ratio_within_10pct": False,
        "replan_p99_within_10pct": False,
    }


def test_the_cpu_of_the_bench_is_counted_from_its_window() -> None:
    sampler = _CpuSampler([os.getpid()], skip=-1)
    sampler.sample()
    sampler.start_window()
    deadline = time.process_time() + 0.3
    while time.process_time() < deadline:  # burn CPU inside the window
        pass
    sampler.sample()
    used = sampler.cores()["ground station"]
    assert 0.05 < used <= 2.0  # 0.3 s of CPU over however long that took
    assert [p["pid"] for p in sampler.processes()] == [os.getpid()]


def test_a_split_placement_gives_the_ground_station_the_first_cpu(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 1, 2})
    assert split_cpus() == ({1}, {2, 3})
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    with pytest.raises(ValueError, match="needs 2 CPUs"):
        split_cpus()


def test_repeated_runs_are_judged_by_their_medians() -> None:
    runs = [
        RunResult(3, 0.0, 30.0, 9.0, 1000, placement="split"),
        RunResult(3, 0.01, 18.0, 8.0, 1000, placement="split"),
        RunResult(3, None, 20.0, 8.5, 1000, placement="split"),
    ]
    median = median_run(runs)
    assert median.replan_ms_p99 == pytest.approx(20.0)
    assert median.replan_ms_p50 == pytest.approx(8.5)
    assert median.deadline_miss_ratio == pytest.approx(0.005)  # of the two known
    assert (median.placement, median.tabs, median.ticks) == ("split", 3, 3000)


def test_socket_viewers_read_what_the_page_is_sent() -> None:
    import threading

    import viser

    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        node = server.scene.add_frame("/probe", show_axes=False)
        stop = threading.Event()
        sockets = _Sockets(f"http://127.0.0.1:{server.get_port()}/", 2, stop)
        sockets.start()
        # both connected and sent the scene so far (a client appears in
        # get_clients() only once a page says hello, which these never do)
        wait_for(lambda: sockets.messages >= 2, 10.0, "two socket viewers")
        first = sockets.messages
        for step in range(20):
            node.position = (0.0, 0.0, float(step))
            time.sleep(0.02)
        wait_for(
            lambda: sockets.messages >= first + 2 * 10, 10.0, "the updates read by both"
        )
        stop.set()
        sockets.join(10.0)
    finally:
        server.stop()
    assert sockets.error is None
    assert sockets.bytes > 0
    assert sockets.open_s is not None

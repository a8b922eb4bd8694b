"""What open operator pages cost the planner: the demo without tabs, then with N.

Runs ``groundstation demo`` twice, one run after the other on the same machine
and with the same options: first with no browser on the page, then with
``--tabs`` headless Chromium tabs (Debian's ``chromium``, software WebGL) open on
it for the whole run. Each run's report gives the planner's deadline-miss ratio
and replan p99 over the mission; during the second run each tab measures its own
frame time (the intervals between ``requestAnimationFrame`` callbacks, 60 frames
or 3 s of them, each tab in turn from the moment it shows the scene, then every
few seconds; the tabs load at once). The verdict compares the two runs' figures.

    python -m groundstation.benchmarks.ui_load --vehicles 10 --tabs 3 \\
        --duration 60 --json ui-load.json

Needs the ``dev`` extra (Playwright) and ``chromium`` on the PATH.
"""

import argparse
import contextlib
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.benchmarks.machine import cpu_model

CHROMIUM_ARGS = (
    "--no-sandbox",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT_PX = (1280, 800)
FRAMES_PER_SAMPLE = 60
SAMPLE_PERIOD_S = 5.0
OPEN_TIMEOUT_S = 120.0
WITHIN = 0.10
"""The planner's figures with tabs may be this much worse than without."""

SAMPLE_MAX_MS = 3000
"""A sample ends after this long even short of its frames: at 0.7 s a frame, 60
frames would outlast a 30 s run and give nothing."""

# Intervals between requestAnimationFrame callbacks [ms], measured in the page:
# ``count`` of them, or as many as ``max_ms`` holds (at least one).
_RAF_JS = """([count, max_ms]) => new Promise((resolve) => {
  const stamps = [];
  function frame(t) {
    stamps.push(t);
    const done = stamps.length > count ||
      (stamps.length > 1 && t - stamps[0] >= max_ms);
    if (!done) requestAnimationFrame(frame);
    else resolve(stamps.slice(1).map((s, i) => s - stamps[i]));
  }
  requestAnimationFrame(frame);
})"""


@dataclass
class RunResult:
    tabs: int
    deadline_miss_ratio: float | None
    replan_ms_p99: float | None
    replan_ms_p50: float | None
    ticks: int | None
    frame_ms: list[float] = field(default_factory=list)
    exit_code: int = 0

    def frame_summary(self) -> dict[str, float | None]:
        if not self.frame_ms:
            return {"frame_ms_p50": None, "frame_ms_p95": None, "fps_p50": None}
        frames = np.asarray(self.frame_ms)
        p50 = float(np.percentile(frames, 50))
        return {
            "frame_ms_p50": p50,
            "frame_ms_p95": float(np.percentile(frames, 95)),
            "fps_p50": 1000.0 / p50 if p50 > 0 else None,
        }


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _page_up(url: str) -> bool:
    import httpx

    with contextlib.suppress(httpx.HTTPError):
        return httpx.get(url, timeout=1.0).status_code == 200
    return False


class _Tabs(threading.Thread):
    """``count`` headless Chromium tabs on ``url``, sampling their frame time
    until ``stop`` is set."""

    def __init__(self, url: str, count: int, stop: threading.Event) -> None:
        super().__init__(name="ui-load-tabs", daemon=True)
        self.url = url
        self.count = count
        self.stop_event = stop
        self.frame_ms: list[float] = []
        self.error: str | None = None
        self.tabs_open = 0
        """Tabs that showed the scene (a canvas) before the run ended."""
        self.open_s: float | None = None
        """Seconds from loading the tabs until the last of them showed it."""
        self.sample_started_s: float | None = None
        """When the sample in flight began (monotonic), None between samples."""

    def run(self) -> None:
        from playwright.sync_api import sync_playwright

        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(
                    executable_path=shutil.which("chromium"), args=list(CHROMIUM_ARGS)
                )
                try:
                    width, height = VIEWPORT_PX
                    pages = [
                        browser.new_context(
                            viewport={"width": width, "height": height}
                        ).new_page()
                        for _ in range(self.count)
                    ]
                    # every tab loads at once, and each is measured from the
                    # moment it shows the scene: one after the other, three
                    # software-rendered pages can take longer than a short run
                    # to open on a busy machine
                    started = time.monotonic()
                    for page in pages:
                        page.goto(self.url, wait_until="commit")
                    shown: list[Any] = []
                    while not self.stop_event.is_set():
                        for page in pages:
                            if self.stop_event.is_set():
                                break
                            if page not in shown:
                                if page.query_selector("canvas") is None:
                                    continue
                                shown.append(page)
                                self.tabs_open = len(shown)
                                self.open_s = time.monotonic() - started
                            self.sample_started_s = time.monotonic()
                            intervals = page.evaluate(
                                _RAF_JS, [FRAMES_PER_SAMPLE, SAMPLE_MAX_MS]
                            )
                            self.sample_started_s = None
                            self.frame_ms.extend(float(x) for x in intervals)
                        if len(shown) < len(pages):
                            if time.monotonic() - started > OPEN_TIMEOUT_S:
                                raise TimeoutError(
                                    f"{len(shown)} of {len(pages)} tabs showed the "
                                    f"scene in {OPEN_TIMEOUT_S:.0f} s"
                                )
                            self.stop_event.wait(0.5)
                        else:
                            self.stop_event.wait(SAMPLE_PERIOD_S)
                finally:
                    browser.close()
        except Exception as exc:  # reported in the result, not raised from a thread
            self.error = f"{type(exc).__name__}: {exc}"


def run_once(
    vehicles: int,
    tabs: int,
    duration_s: float,
    log_dir: Path,
    swarm_process: bool,
) -> RunResult:
    """One demo run with ``tabs`` tabs on its page; its report's planner figures."""
    report = log_dir / f"report-{tabs}-tabs.json"
    web_port = _free_port()
    argv = [
        sys.executable,
        "-m",
        "groundstation",
        "demo",
        "--vehicles",
        str(vehicles),
        "--duration",
        str(duration_s),
        "--report",
        str(report),
        "--namespace",
        f"uiload{tabs}",
        "--router-port",
        str(_free_port()),
        "--api-port",
        str(_free_port()),
        "--web-port",
        str(web_port),
        "--log-dir",
        str(log_dir / f"logs-{tabs}-tabs"),
        "--recordings-dir",
        str(log_dir / f"missions-{tabs}-tabs"),
    ]
    if swarm_process:
        # a large swarm: the agents in one process, the planner's swarm mode
        argv += ["--swarm-process", "--mode", "swarm"]
    print(f"run with {tabs} tab(s): {' '.join(argv[1:])}", flush=True)
    with (log_dir / f"demo-{tabs}-tabs.log").open("wb") as log:
        demo = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
        stop = threading.Event()
        tab_thread: _Tabs | None = None
        try:
            if tabs:
                url = f"http://127.0.0.1:{web_port}/"
                while demo.poll() is None and not _page_up(url):
                    time.sleep(0.5)
                tab_thread = _Tabs(url, tabs, stop)
                tab_thread.start()
            exit_code = demo.wait()
        finally:
            stop.set()
            if demo.poll() is None:
                demo.terminate()
                demo.wait(30)
            if tab_thread is not None:
                tab_thread.join(60)
    stuck_ms: float | None = None
    if tab_thread is not None and tab_thread.sample_started_s is not None:
        # a page that drew no frame for the rest of the run (a sample ends on
        # the first frame after SAMPLE_MAX_MS): one of its frames took at least
        # this long, which the percentiles must not leave out
        elapsed_ms = (time.monotonic() - tab_thread.sample_started_s) * 1000.0
        stuck_ms = max(elapsed_ms - SAMPLE_MAX_MS, 0.0)
        tab_thread.frame_ms.append(stuck_ms)
    if tab_thread is not None:
        if tab_thread.error:
            print(f"  tabs failed: {tab_thread.error}", flush=True)
        opened = (
            f" (the last after {tab_thread.open_s:.1f} s)"
            if tab_thread.open_s is not None
            else ""
        )
        print(
            f"  {tab_thread.tabs_open} of {tabs} tab(s) showed the scene{opened}, "
            f"{len(tab_thread.frame_ms)} frame intervals measured",
            flush=True,
        )
        if stuck_ms is not None:
            print(
                "  a tab's sample had not finished at the end: counted as one "
                f"frame of {stuck_ms / 1000.0:.1f} s (a lower bound)",
                flush=True,
            )
    summary: dict[str, Any] = {}
    if report.exists():
        summary = json.loads(report.read_text())
    return RunResult(
        tabs=tabs,
        deadline_miss_ratio=summary.get("deadline_miss_ratio"),
        replan_ms_p99=summary.get("replan_ms_p99"),
        replan_ms_p50=summary.get("replan_ms_p50"),
        ticks=summary.get("ticks"),
        frame_ms=tab_thread.frame_ms if tab_thread is not None else [],
        exit_code=exit_code,
    )


def within(base: float | None, loaded: float | None, floor: float) -> bool | None:
    """Whether ``loaded`` is at most ``WITHIN`` worse than ``base`` (or under
    ``floor``, where a ratio of tiny numbers means nothing); None if unknown."""
    if base is None or loaded is None:
        return None
    return loaded <= max(base * (1.0 + WITHIN), floor)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m groundstation.benchmarks.ui_load",
        description="The demo without and then with N headless Chromium tabs: "
        "deadline misses, replan p99, the page's frame time.",
    )
    parser.add_argument("--vehicles", type=int, default=10)
    parser.add_argument("--tabs", type=int, default=3)
    parser.add_argument(
        "--duration", type=float, default=60.0, help="seconds of running mission"
    )
    parser.add_argument("--json", type=Path, default=None, help="write results here")
    parser.add_argument(
        "--swarm-process",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="all agents in one process and the planner's swarm mode (default: "
        "beyond 20 vehicles)",
    )
    args = parser.parse_args(argv)
    if shutil.which("chromium") is None:
        parser.exit(2, "ui_load: Debian's chromium is not on the PATH\n")
    swarm_process = (
        args.swarm_process if args.swarm_process is not None else args.vehicles > 20
    )
    log_dir = Path(tempfile.mkdtemp(prefix="ui-load-"))
    runs = [
        run_once(args.vehicles, tabs, args.duration, log_dir, swarm_process)
        for tabs in (0, args.tabs)
    ]
    base, loaded = runs
    verdict = {
        "deadline_miss_ratio_within_10pct": within(
            base.deadline_miss_ratio, loaded.deadline_miss_ratio, floor=0.01
        ),
        "replan_p99_within_10pct": within(
            base.replan_ms_p99, loaded.replan_ms_p99, floor=1.0
        ),
    }
    print(
        f"\n{'tabs':>4} {'miss ratio':>11} {'replan p50':>11} {'replan p99':>11} "
        f"{'frame p50':>10} {'frame p95':>10} {'frames':>7}"
    )
    for run in runs:
        frames = run.frame_summary()
        print(
            f"{run.tabs:>4} {_fmt(run.deadline_miss_ratio, '.4f'):>11} "
            f"{_fmt(run.replan_ms_p50, '.2f'):>8} ms "
            f"{_fmt(run.replan_ms_p99, '.2f'):>8} ms "
            f"{_fmt(frames['frame_ms_p50'], '.1f'):>7} ms "
            f"{_fmt(frames['frame_ms_p95'], '.1f'):>7} ms "
            f"{len(run.frame_ms):>7}"
        )
    print(f"verdict: {verdict}   (logs: {log_dir})")
    if args.json is not None:
        result = {
            "vehicles": args.vehicles,
            "tabs": args.tabs,
            "duration_s": args.duration,
            "swarm_process": swarm_process,
            "cpu": cpu_model(),
            "runs": [
                {
                    **{k: v for k, v in asdict(r).items() if k != "frame_ms"},
                    **r.frame_summary(),
                    "frames_measured": len(r.frame_ms),
                }
                for r in runs
            ],
            "verdict": verdict,
            "logs": str(log_dir),
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
        print(f"written to {args.json}")
    return 0 if all(r.exit_code == 0 for r in runs) else 1


def _fmt(value: float | None, spec: str) -> str:
    return "–" if value is None else format(value, spec)


if __name__ == "__main__":
    sys.exit(main())

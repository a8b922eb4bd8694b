"""What open operator pages cost the planner: the demo without tabs, then with N.

Runs ``groundstation demo`` one time after the other on the same machine and
with the same options, with no browser on the page and then with ``--tabs``
headless Chromium tabs (Debian's ``chromium``, software WebGL) open on it for
the whole run, for each ``--placement`` of the processes on the CPUs:

- ``split``: the ground station (planner, router, API, UI server) on the first
  CPU, the simulated vehicles' agents and the browser on the second, as on a
  deployment, where the agents run on the vehicles and the browsers on the
  operators' machines (with their GPUs). The planner has one thread here, in
  both runs. What is left between the run with tabs and the one without is
  what serving the pages costs the ground station (the UI server, its Zenoh
  subscriptions, its websockets), besides what the two CPUs share (cache,
  memory bandwidth): the issue's target.
- ``shared``: every process on every CPU at the same priority, as on a laptop
  that is ground station, vehicles and operator console at once. A
  software-rendered page draws continuously while updates come (Viser's client
  draws on for 250 ms after each), so it takes whatever CPU it can get.

(Giving the browser ``SCHED_IDLE`` on shared CPUs instead was tried: the
10-vehicle demo's replan p99 went from 12.4 to 35.2 ms with three tabs, against
71.4 ms at the same priority; docs/operator-ui.md.)

Each run's report gives the planner's deadline-miss ratio and replan p99 over
the mission; during the runs with tabs each tab measures its own frame time
(the intervals between ``requestAnimationFrame`` callbacks, 60 frames or 3 s of
them, each tab in turn from the moment it shows the scene, then every few
seconds; the tabs load at once). Every run also measures the CPU its processes
used (the ground station, the UI server, the agents, the browser) while the
page was up. The verdicts compare each run with tabs against the one without.

    python -m groundstation.benchmarks.ui_load --vehicles 10 --tabs 3 \\
        --duration 60 --json ui-load.json

Needs the ``dev`` extra (Playwright) and ``chromium`` on the PATH.
"""

import argparse
import contextlib
import json
import os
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
DRAWS_WINDOW_MS = 5000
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


# Each time the page draws its scene (three.js clears the canvas's colour
# buffer first), stamped; clears less than 2 ms apart are one drawing.
_DRAWS_INIT_JS = """(() => {
  const stamps = [];
  window.__sceneDraws = stamps;
  for (const proto of [WebGLRenderingContext.prototype,
                       WebGL2RenderingContext.prototype]) {
    const clear = proto.clear;
    proto.clear = function (mask) {
      const now = performance.now();
      if ((mask & 0x4000) && !(stamps.length && now - stamps[stamps.length - 1] < 2))
        stamps.push(now);
      if (stamps.length > 4000) stamps.splice(0, 2000);
      return clear.call(this, mask);
    };
  }
})();"""
# Scene drawings per second over the last ``window_ms``.
_DRAWS_JS = """(window_ms) => {
  const since = performance.now() - window_ms;
  return (window.__sceneDraws || []).filter((t) => t >= since).length
    * 1000 / window_ms;
}"""


@dataclass
class RunResult:
    tabs: int
    deadline_miss_ratio: float | None
    replan_ms_p99: float | None
    replan_ms_p50: float | None
    ticks: int | None
    placement: str = "shared"
    """How the processes were put on the CPUs: ``split`` or ``shared``."""
    viewer: str = "browser"
    """What the tabs are: ``browser`` (Chromium) or ``socket`` (readers)."""
    received: dict[str, float] = field(default_factory=dict)
    """What each socket viewer received: messages and kB per second."""
    frame_ms: list[float] = field(default_factory=list)
    """Intervals between the page's animation frames: how soon it can answer."""
    draws_per_s: list[float] = field(default_factory=list)
    """How often each tab drew its scene, over each sample's last 5 s."""
    cores: dict[str, float] = field(default_factory=dict)
    """CPU used while the page was up, in cores (CPU seconds per second), by
    kind of process."""
    processes: list[dict[str, Any]] = field(default_factory=list)
    """Every process counted in ``cores``, with its own CPU seconds."""
    exit_code: int = 0

    def frame_summary(self) -> dict[str, float | None]:
        draws = float(np.percentile(self.draws_per_s, 50)) if self.draws_per_s else None
        if not self.frame_ms:
            return {
                "frame_ms_p50": None,
                "frame_ms_p95": None,
                "fps_p50": None,
                "draws_per_s_p50": draws,
            }
        frames = np.asarray(self.frame_ms)
        p50 = float(np.percentile(frames, 50))
        return {
            "frame_ms_p50": p50,
            "frame_ms_p95": float(np.percentile(frames, 95)),
            "fps_p50": 1000.0 / p50 if p50 > 0 else None,
            "draws_per_s_p50": draws,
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

    def __init__(
        self,
        url: str,
        count: int,
        stop: threading.Event,
        cpus: set[int] | None = None,
    ) -> None:
        super().__init__(name="ui-load-tabs", daemon=True)
        self.url = url
        self.count = count
        self.cpus = cpus
        """The CPUs the browser runs on (all of them when None)."""
        self.stop_event = stop
        self.frame_ms: list[float] = []
        self.draws_per_s: list[float] = []
        self.error: str | None = None
        self.tabs_open = 0
        """Tabs that showed the scene (a canvas) before the run ended."""
        self.open_s: float | None = None
        """Seconds from loading the tabs until the last of them showed it."""
        self.sample_started_s: float | None = None
        """When the sample in flight began (monotonic), None between samples."""

    def run(self) -> None:
        from playwright.sync_api import sync_playwright

        if self.cpus is not None:
            # this thread's affinity goes to Playwright's driver, which it
            # starts, and from it to the browser and every one of its processes
            os.sched_setaffinity(0, self.cpus)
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
                    for page in pages:
                        page.add_init_script(_DRAWS_INIT_JS)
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
                            self.draws_per_s.append(
                                float(page.evaluate(_DRAWS_JS, DRAWS_WINDOW_MS))
                            )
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


_CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def process_kind(cmdline: str) -> str:
    """Which part of the system a process of the bench is, from its command line."""
    words = cmdline.split()
    if any("chrom" in w or "playwright" in w for w in words[:2]):
        return "browser"
    if words[1:3] == ["-m", "web"]:
        return "ui server"
    if words[1:3] == ["-m", "vehicle_agent"]:
        return "agents"
    return "ground station"


def _proc_table() -> dict[int, tuple[int, float, str]]:
    """Every process: its parent, CPU seconds so far and command line."""
    table: dict[int, tuple[int, float, str]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        with contextlib.suppress(OSError, IndexError, ValueError):
            stat = Path(f"/proc/{entry}/stat").read_text()
            fields = stat.rsplit(")", 1)[1].split()
            cpu_s = (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS_PER_S
            raw = Path(f"/proc/{entry}/cmdline").read_bytes()
            table[int(entry)] = (
                int(fields[1]),
                cpu_s,
                raw.replace(b"\0", b" ").decode(),
            )
    return table


def pin_threads(pid: int, cpus: set[int]) -> None:
    """Put every thread of ``pid`` on ``cpus`` (affinity is a thread's own; the
    threads it starts later inherit it)."""
    with contextlib.suppress(OSError):
        for task in os.listdir(f"/proc/{pid}/task"):
            with contextlib.suppress(OSError):
                os.sched_setaffinity(int(task), cpus)


class _CpuSampler(threading.Thread):
    """The CPU each kind of process under ``roots`` (the demo's tree and the
    bench's own browser) used from ``start_window`` on, sampled once a second so
    that processes which exit are still counted; ``pin`` puts the processes of a
    kind on given CPUs as they are seen."""

    def __init__(
        self,
        roots: Sequence[int],
        skip: int,
        pin: dict[str, set[int]] | None = None,
    ) -> None:
        super().__init__(name="ui-load-cpu", daemon=True)
        self.roots = set(roots)
        self.skip = skip
        """A process not counted itself (the bench's own)."""
        self.pin = pin or {}
        self.done = threading.Event()
        self._lock = threading.Lock()
        self._first: dict[int, float] = {}
        self._last: dict[int, tuple[float, str]] = {}
        self._window_s: tuple[float, float] | None = None

    def run(self) -> None:
        while not self.done.wait(1.0):
            self.sample()

    def sample(self) -> None:
        table = _proc_table()
        now = time.monotonic()
        with self._lock:
            for pid, (_, cpu_s, cmdline) in table.items():
                if pid == self.skip or not self._under_roots(pid, table):
                    continue
                # an exited process (a zombie) has an empty command line
                cmdline = cmdline or self._last.get(pid, (0.0, ""))[1]
                kind = process_kind(cmdline) if cmdline else None
                if kind in self.pin:
                    pin_threads(pid, self.pin[kind])
                if self._window_s is None:
                    self._first[pid] = cpu_s  # the baseline: the last before
                else:
                    self._first.setdefault(pid, 0.0)  # born in the window
                self._last[pid] = (cpu_s, cmdline)
            if self._window_s is not None:
                self._window_s = (self._window_s[0], now)

    def _under_roots(self, pid: int, table: dict[int, tuple[int, float, str]]) -> bool:
        seen = 0
        while pid > 1 and seen < 64:
            if pid in self.roots:
                return True
            pid = table[pid][0] if pid in table else 0
            seen += 1
        return False

    def start_window(self) -> None:
        self.sample()
        with self._lock:
            now = time.monotonic()
            self._window_s = (now, now)

    def processes(self) -> list[dict[str, Any]]:
        """Each process counted: its kind, CPU seconds in the window, command."""
        with self._lock:
            return [
                {
                    "pid": pid,
                    "kind": process_kind(cmdline),
                    "cpu_s": round(cpu_s - self._first.get(pid, 0.0), 3),
                    "command": cmdline[:160],
                }
                for pid, (cpu_s, cmdline) in sorted(self._last.items())
            ]

    def cores(self) -> dict[str, float]:
        with self._lock:
            if self._window_s is None or self._window_s[1] <= self._window_s[0]:
                return {}
            wall_s = self._window_s[1] - self._window_s[0]
            used: dict[str, float] = {}
            for pid, (cpu_s, cmdline) in self._last.items():
                kind = process_kind(cmdline)
                used[kind] = used.get(kind, 0.0) + cpu_s - self._first.get(pid, 0.0)
        return {kind: cpu_s / wall_s for kind, cpu_s in sorted(used.items())}


class _Sockets(threading.Thread):
    """``count`` websocket clients of the page that read everything a browser
    would be sent and draw nothing: the ground station's side of operators'
    browsers on other machines, without a renderer on this one."""

    def __init__(self, url: str, count: int, stop: threading.Event) -> None:
        super().__init__(name="ui-load-sockets", daemon=True)
        self.url = url.replace("http://", "ws://", 1)
        self.count = count
        self.stop_event = stop
        self.messages = 0
        self.bytes = 0
        self._count_lock = threading.Lock()  # the readers count from their threads
        self.open_s: float | None = None
        self.error: str | None = None

    def run(self) -> None:
        readers = [
            threading.Thread(target=self._read, daemon=True) for _ in range(self.count)
        ]
        started = time.monotonic()
        for reader in readers:
            reader.start()
        self.stop_event.wait()
        for reader in readers:
            reader.join(5.0)
        self.open_s = time.monotonic() - started

    def _read(self) -> None:
        from importlib.metadata import version

        from websockets.exceptions import ConnectionClosed, ConnectionClosedOK
        from websockets.sync.client import connect

        try:
            with connect(
                self.url,
                # the page's own subprotocol: Viser refuses another version's
                subprotocols=[f"viser-v{version('viser')}"],  # type: ignore[list-item]
                max_size=None,
                open_timeout=OPEN_TIMEOUT_S,
            ) as socket_:
                while not self.stop_event.is_set():
                    with contextlib.suppress(TimeoutError):
                        message = socket_.recv(timeout=0.5)
                        with self._count_lock:
                            self.messages += 1
                            self.bytes += len(message)
        except ConnectionClosedOK:
            pass  # the page's server went away: the demo ended
        except (OSError, ConnectionClosed) as exc:
            if not self.stop_event.is_set():
                self.error = f"{type(exc).__name__}: {exc}"


def split_cpus() -> tuple[set[int], set[int]]:
    """The ground station's CPUs and the others' (agents, browser): the first of
    this process's CPUs, and the rest."""
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        raise ValueError(f"a split placement needs 2 CPUs, this process has {cpus}")
    return {cpus[0]}, set(cpus[1:])


def run_once(
    vehicles: int,
    tabs: int,
    duration_s: float,
    log_dir: Path,
    swarm_process: bool,
    placement: str = "shared",
    attempt: int = 0,
    viewer: str = "browser",
) -> RunResult:
    """One demo run with ``tabs`` tabs on its page and its processes placed on
    the CPUs by ``placement``; its report's planner figures and their CPU."""
    label = f"{placement}-{tabs}-{viewer}-{attempt}"
    report = log_dir / f"report-{label}.json"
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
        str(log_dir / f"logs-{label}"),
        "--recordings-dir",
        str(log_dir / f"missions-{label}"),
    ]
    if swarm_process:
        # a large swarm: the agents in one process, the planner's swarm mode
        argv += ["--swarm-process", "--mode", "swarm"]
    station_cpus, apart_cpus = split_cpus() if placement == "split" else (None, None)
    env = dict(os.environ)
    if station_cpus is not None:
        env["NUMBA_NUM_THREADS"] = str(len(station_cpus))
    print(
        f"run with {tabs} {viewer} viewer(s), {placement}: {' '.join(argv[1:])}",
        flush=True,
    )
    with (log_dir / f"demo-{label}.log").open("wb") as log:
        demo = subprocess.Popen(
            argv,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            preexec_fn=(
                None
                if station_cpus is None
                else lambda: os.sched_setaffinity(0, station_cpus)
            ),
        )
        stop = threading.Event()
        tab_thread: _Tabs | None = None
        sockets: _Sockets | None = None
        cpu = _CpuSampler(
            [demo.pid, os.getpid()],
            skip=os.getpid(),
            pin={} if apart_cpus is None else {"agents": apart_cpus},
        )
        cpu.start()
        try:
            url = f"http://127.0.0.1:{web_port}/"
            while demo.poll() is None and not _page_up(url):
                time.sleep(0.5)
            cpu.start_window()
            if tabs and viewer == "socket":
                sockets = _Sockets(url, tabs, stop)
                sockets.start()
            elif tabs:
                tab_thread = _Tabs(url, tabs, stop, cpus=apart_cpus)
                tab_thread.start()
            exit_code = demo.wait()
        finally:
            cpu.done.set()
            stop.set()
            if demo.poll() is None:
                demo.terminate()
                demo.wait(30)
            if tab_thread is not None:
                tab_thread.join(60)
            if sockets is not None:
                sockets.join(10)
    received: dict[str, float] = {}
    if sockets is not None:
        if sockets.error:
            print(f"  a socket viewer failed: {sockets.error}", flush=True)
        if sockets.open_s:
            received = {
                "messages_per_s_per_viewer": sockets.messages
                / sockets.count
                / sockets.open_s,
                "kb_per_s_per_viewer": sockets.bytes
                / sockets.count
                / sockets.open_s
                / 1000.0,
            }
            print(
                f"  each socket viewer received "
                f"{received['messages_per_s_per_viewer']:.1f} messages/s, "
                f"{received['kb_per_s_per_viewer']:.1f} kB/s",
                flush=True,
            )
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
        placement=placement,
        viewer=viewer,
        received=received,
        cores=cpu.cores(),
        processes=cpu.processes(),
        deadline_miss_ratio=summary.get("deadline_miss_ratio"),
        replan_ms_p99=summary.get("replan_ms_p99"),
        replan_ms_p50=summary.get("replan_ms_p50"),
        ticks=summary.get("ticks"),
        frame_ms=tab_thread.frame_ms if tab_thread is not None else [],
        draws_per_s=tab_thread.draws_per_s if tab_thread is not None else [],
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
    parser.add_argument(
        "--placement",
        choices=["split", "shared", "both"],
        default="both",
        help="split: the ground station on one CPU, the agents and the browser on "
        "the other (as on separate hosts); shared: everything on every CPU; both "
        "(default): a pair of runs (without and with tabs) for each",
    )
    parser.add_argument(
        "--viewer",
        choices=["browser", "socket"],
        default="browser",
        help="browser: headless Chromium tabs that draw the page; socket: "
        "websocket clients that read all a tab is sent and draw nothing (browsers "
        "on other machines, as the ground station sees them)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="pairs of runs per placement, alternating; the verdict compares "
        "their medians (a p99 of one 60 s run moves by a quarter from run to run)",
    )
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if args.viewer == "browser" and shutil.which("chromium") is None:
        parser.exit(2, "ui_load: Debian's chromium is not on the PATH\n")
    placements = ["split", "shared"] if args.placement == "both" else [args.placement]
    if "split" in placements and len(os.sched_getaffinity(0)) < 2:
        parser.exit(2, "ui_load: a split placement needs at least 2 CPUs\n")
    swarm_process = (
        args.swarm_process if args.swarm_process is not None else args.vehicles > 20
    )
    log_dir = Path(tempfile.mkdtemp(prefix="ui-load-"))
    runs: list[RunResult] = []
    verdicts: dict[str, dict[str, bool | None]] = {}
    medians: list[RunResult] = []
    for placement in placements:
        pairs = [
            tuple(
                run_once(
                    args.vehicles,
                    tabs,
                    args.duration,
                    log_dir,
                    swarm_process,
                    placement,
                    attempt,
                    args.viewer,
                )
                for tabs in (0, args.tabs)
            )
            for attempt in range(args.repeat)
        ]
        runs += [run for pair in pairs for run in pair]
        base = median_run([pair[0] for pair in pairs])
        loaded = median_run([pair[1] for pair in pairs])
        medians += [base, loaded]
        verdicts[placement] = verdict(base, loaded)
    print(
        f"\n{'placement':>9} {'tabs':>4} {'miss ratio':>11} {'replan p50':>11} "
        f"{'replan p99':>11} {'frame p50':>10} {'frame p95':>10} {'frames':>7} "
        f"{'draws/s':>7}  "
        "cores used while the page was up"
    )
    for run in runs:
        frames = run.frame_summary()
        cores = ", ".join(f"{kind} {used:.2f}" for kind, used in run.cores.items())
        print(
            f"{run.placement:>9} {run.tabs:>4} "
            f"{_fmt(run.deadline_miss_ratio, '.4f'):>11} "
            f"{_fmt(run.replan_ms_p50, '.2f'):>8} ms "
            f"{_fmt(run.replan_ms_p99, '.2f'):>8} ms "
            f"{_fmt(frames['frame_ms_p50'], '.1f'):>7} ms "
            f"{_fmt(frames['frame_ms_p95'], '.1f'):>7} ms "
            f"{len(run.frame_ms):>7} "
            f"{_fmt(frames['draws_per_s_p50'], '.1f'):>7}  {cores}"
        )
    if args.repeat > 1:
        print("medians of the runs above:")
        for run in medians:
            print(
                f"{run.placement:>9} {run.tabs:>4} "
                f"{_fmt(run.deadline_miss_ratio, '.4f'):>11} "
                f"{_fmt(run.replan_ms_p50, '.2f'):>8} ms "
                f"{_fmt(run.replan_ms_p99, '.2f'):>8} ms"
            )
    for placement, each in verdicts.items():
        print(f"verdict, {placement}: {each}")
    print(f"(logs: {log_dir})")
    if args.json is not None:
        result = {
            "vehicles": args.vehicles,
            "tabs": args.tabs,
            "duration_s": args.duration,
            "swarm_process": swarm_process,
            "cpu": cpu_model(),
            "runs": [
                {
                    **{
                        k: v
                        for k, v in asdict(r).items()
                        if k not in ("frame_ms", "draws_per_s")
                    },
                    **r.frame_summary(),
                    "frames_measured": len(r.frame_ms),
                }
                for r in runs
            ],
            "repeat": args.repeat,
            "medians": [
                {
                    "placement": m.placement,
                    "tabs": m.tabs,
                    "deadline_miss_ratio": m.deadline_miss_ratio,
                    "replan_ms_p50": m.replan_ms_p50,
                    "replan_ms_p99": m.replan_ms_p99,
                }
                for m in medians
            ],
            "verdict": verdicts,
            "logs": str(log_dir),
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
        print(f"written to {args.json}")
    return 0 if all(r.exit_code == 0 for r in runs) else 1


def median_run(runs: Sequence[RunResult]) -> RunResult:
    """The planner's figures of ``runs`` (same placement and tabs), each the
    median over the runs that have it."""

    def median(values: list[float | None]) -> float | None:
        known = [v for v in values if v is not None]
        return float(np.median(known)) if known else None

    first = runs[0]
    return RunResult(
        tabs=first.tabs,
        placement=first.placement,
        deadline_miss_ratio=median([r.deadline_miss_ratio for r in runs]),
        replan_ms_p99=median([r.replan_ms_p99 for r in runs]),
        replan_ms_p50=median([r.replan_ms_p50 for r in runs]),
        ticks=sum(r.ticks or 0 for r in runs),
    )


def verdict(base: RunResult, loaded: RunResult) -> dict[str, bool | None]:
    """Whether the run with tabs kept the planner's figures within ``WITHIN`` of
    the run without."""
    return {
        "deadline_miss_ratio_within_10pct": within(
            base.deadline_miss_ratio, loaded.deadline_miss_ratio, floor=0.01
        ),
        "replan_p99_within_10pct": within(
            base.replan_ms_p99, loaded.replan_ms_p99, floor=1.0
        ),
    }


def _fmt(value: float | None, spec: str) -> str:
    return "–" if value is None else format(value, spec)


if __name__ == "__main__":
    sys.exit(main())

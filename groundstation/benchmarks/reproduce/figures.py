"""The PNG figures of ``groundstation reproduce``, drawn from the JSON data.

matplotlib is an optional extra (``pip install 'pi-swarm[reproduce]'``) and is
imported only when a figure is drawn, with the Agg backend (no display).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from groundstation.benchmarks.reproduce.common import ExperimentResult
from groundstation.planner.costs import DrunkenQuadrotorParams

MISSING = (
    "the figures need matplotlib: pip install 'pi-swarm[reproduce]' "
    "(or run with --no-figures for the JSON alone)"
)
COLOURS = {"pi": "tab:blue", "ilqg": "tab:orange", "ilqg_open_loop": "tab:red"}
LABELS = {"pi": "PI", "ilqg": "iLQG", "ilqg_open_loop": "iLQG, open loop"}
DPI = 110


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:
        raise RuntimeError(MISSING) from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out_dir: Path, name: str) -> str:
    fig.tight_layout()
    fig.savefig(out_dir / name, dpi=DPI)
    _pyplot().close(fig)
    return name


def _world(ax: Any) -> None:
    geometry = DrunkenQuadrotorParams()
    for x0, x1, y0, y1 in geometry.obstacles:
        ax.fill([x0, x1, x1, x0], [y0, y0, y1, y1], color="0.6", zorder=1)
    ax.plot(*geometry.target_m, "o", color="red", ms=9, zorder=3)
    ax.plot(0.0, 0.0, "s", color="black", ms=6, zorder=3)
    ax.set_aspect("equal")
    ax.set_xlim(-2.0, 24.0)
    ax.set_ylim(-14.0, 10.0)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")


def drunken_figures(result: ExperimentResult, out_dir: Path) -> dict[str, str]:
    plt = _pyplot()
    f3 = result.results["fig3"]
    noises = sorted({c["noise_variance"] for c in f3["cases"]})
    fig, axes = plt.subplots(1, len(noises), figsize=(5.2 * len(noises), 4.8))
    for ax, sigma2 in zip(np.atleast_1d(axes), noises, strict=True):
        _world(ax)
        for case in f3["cases"]:
            if case["noise_variance"] != sigma2:
                continue
            method = case["method"]
            for i, values in enumerate(case["runs"]):
                path = np.asarray(values["path_m"])
                ax.plot(
                    path[:, 0],
                    path[:, 1],
                    color=COLOURS[method],
                    alpha=0.5,
                    lw=1.0,
                    label=LABELS[method] if i == 0 else None,
                    zorder=2,
                )
        ref = np.asarray(f3["ilqg_reference_path_m"])
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="iLQG reference", zorder=4)
        ax.set_title(f"sigma_u^2 = {sigma2:g}")
        ax.legend(loc="upper left", fontsize=8)
    figures = {"fig3": _save(fig, out_dir, "fig3_drunken_routes.png")}

    f4 = result.results["fig4"]
    fig, (ax_c, ax_k) = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for method in ("pi", "ilqg"):
        cases = [c for c in f4["cases"] if c["method"] == method]
        winds = [c["wind_mps"] for c in cases]
        mean = [c["summary"]["cost_mean"] for c in cases]
        std = [c["summary"]["cost_std"] for c in cases]
        mean = [np.nan if m is None else m for m in mean]
        std = [np.nan if s is None else s for s in std]
        ax_c.errorbar(
            winds,
            mean,
            yerr=std,
            marker="o",
            capsize=3,
            color=COLOURS[method],
            label=LABELS[method],
        )
        crashed = [100.0 * c["summary"]["crashed"] for c in cases]
        ax_k.plot(
            winds, crashed, marker="o", color=COLOURS[method], label=LABELS[method]
        )
    ax_c.set_xlabel("mean wind at 6 m [m/s]")
    ax_c.set_ylabel("cost of the runs that did not crash")
    ax_k.set_xlabel("mean wind at 6 m [m/s]")
    ax_k.set_ylabel("crashes [%]")
    ax_k.set_ylim(-5.0, 105.0)
    for ax in (ax_c, ax_k):
        ax.legend()
        ax.grid(alpha=0.3)
    fig.suptitle("Drunken quadrotor in wind, sigma_u^2 = 0.5 (full simulator)")
    figures["fig4"] = _save(fig, out_dir, "fig4_drunken_wind.png")
    return figures


def holding_figures(result: ExperimentResult, out_dir: Path) -> dict[str, str]:
    plt = _pyplot()
    figures = {}
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for case in result.results["fig5a"]["cases"]:
        t = np.asarray(case["times_s"])
        m = np.asarray(case["state_cost_mean"])
        s = np.asarray(case["state_cost_std"])
        (line,) = ax.plot(t, m, label=f"N = {case['samples']}")
        step = max(1, t.size // 30)
        ax.errorbar(
            t[::step],
            m[::step],
            yerr=s[::step],
            fmt="none",
            ecolor=line.get_color(),
            capsize=2,
            alpha=0.7,
        )
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("state cost r_HP")
    ax.set_title("Holding pattern, M = 10 (mean, std of realisations)")
    ax.legend()
    ax.grid(alpha=0.3)
    figures["fig5a"] = _save(fig, out_dir, "fig5a_holding_cost_time.png")

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    cases = result.results["fig5b"]["cases"]
    for n in sorted({c["samples"] for c in cases}):
        sel = [c for c in cases if c["samples"] == n]
        ax.errorbar(
            [c["vehicles"] for c in sel],
            [c["summary"]["cost_mean"] for c in sel],
            yerr=[c["summary"]["cost_std"] for c in sel],
            marker="o",
            capsize=3,
            label=f"N = {n}",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("vehicles M (d = M m; swarm mode from 30)")
    ax.set_ylabel("state cost after one minute")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    figures["fig5b"] = _save(fig, out_dir, "fig5b_holding_scaling.png")

    cd = result.results["fig5cd"]["cases"]
    noise = [c["noise_variance"] for c in cd]
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    ax.errorbar(
        noise,
        [c["summary"]["ratio_mean"] for c in cd],
        yerr=[c["summary"]["ratio_std"] for c in cd],
        marker="o",
        capsize=3,
    )
    ax.axhline(1.0, color="0.4", ls="--")
    ax.set_xscale("log")
    ax.set_xlabel("sigma_u^2 [m^2/s^3]")
    ax.set_ylabel("iLQG cost / PI cost")
    ax.set_title("Holding pattern, MPC, H = 2 s, 15 Hz")
    ax.grid(alpha=0.3)
    figures["fig5c"] = _save(fig, out_dir, "fig5c_ilqg_pi_ratio.png")

    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    ax.errorbar(
        noise,
        [c["summary"]["ess_mean"] for c in cd],
        yerr=[c["summary"]["ess_std"] for c in cd],
        marker="o",
        capsize=3,
    )
    ax.set_xscale("log")
    ax.set_xlabel("sigma_u^2 [m^2/s^3]")
    ax.set_ylabel("effective sample size (median)")
    ax.set_title("PI, lambda = R sigma_u^2")
    ax.grid(alpha=0.3)
    figures["fig5d"] = _save(fig, out_dir, "fig5d_ess.png")
    return figures


def catmouse_figures(result: ExperimentResult, out_dir: Path) -> dict[str, str]:
    plt = _pyplot()
    cases = result.results["fig7"]["cases"]
    fig, axes = plt.subplots(1, len(cases) + 1, figsize=(4.4 * (len(cases) + 1), 4.2))
    for ax, case in zip(axes[:-1], cases, strict=True):
        example = next(r for r in case["runs"] if "cats_m" in r)
        cats = np.asarray(example["cats_m"])
        mouse = np.asarray(example["mouse_m"])
        for i in range(cats.shape[1]):
            ax.plot(cats[:, i, 0], cats[:, i, 1], lw=0.8, alpha=0.8)
        ax.plot(mouse[:, 0], mouse[:, 1], "k-", lw=1.6, label="mouse")
        ax.plot(mouse[-1, 0], mouse[-1, 1], "ko")
        ax.set_aspect("equal")
        ax.set_title(f"H = {case['horizon_s']:g} s (seed {example['seed']})")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.legend(loc="upper left", fontsize=8)
    ax = axes[-1]
    labels = [f"H = {c['horizon_s']:g} s" for c in cases]
    ax.bar(
        labels,
        [c["summary"]["inside_fraction_mean"] for c in cases],
        yerr=[c["summary"]["inside_fraction_std"] for c in cases],
        capsize=4,
        color="tab:green",
    )
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("fraction of time the mouse is surrounded")
    fig.suptitle("Cat and mouse, four cats, N = 10^4, sigma_u^2 = 0.5")
    return {"fig7": _save(fig, out_dir, "fig7_catmouse.png")}


DRAWERS = {
    "drunken": drunken_figures,
    "holding": holding_figures,
    "catmouse": catmouse_figures,
}


def draw(result: ExperimentResult, out_dir: Path) -> dict[str, str]:
    """Draw the experiment's figures into out_dir; figure id -> file name."""
    return DRAWERS[result.name](result, out_dir)

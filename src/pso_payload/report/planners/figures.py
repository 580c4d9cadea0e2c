"""Planners report, figures: one held-out field per family with the paper's and the best planner's
payload paths (re-flown from the jobs' gains and settings, recorded: the one place this report flies),
and delivery against collision per planner (95 % Wilson intervals)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..core.figures import pyplot, save_figure
from ..core.style import TARGET_REGION

PLANNER_COLOR = {"paper": "tab:gray", "whole_body": "tab:blue", "cbf": "tab:green", "zv": "tab:orange",
                 "all": "tab:red"}


def _color(planner: str) -> str:
    return PLANNER_COLOR.get(planner, "tab:purple")


def refly(job_dir: Path):
    """(scenario, trajectory, status) of a job's tuned gains on its first held-out scenario."""
    import dataclasses

    from ...pipeline.evaluate import job_spec
    from ...pipeline.jobdir import read_summary
    from ...sim.closed_loop import simulate
    from ...sim.gains import GAIN_BOUNDS, GAIN_NAMES
    from ..core.gain_columns import names_of
    from ...sim.scenario_draws import held_out

    summary = read_summary(job_dir)
    spec = job_spec(job_dir, summary)
    cfg = dataclasses.replace(spec.scenario_config, distribution="family")
    scenario = held_out(spec.layout, cfg, spec.vehicle, 1, spec.layout_seed, spec.layout_overrides)[0]
    gains = np.array([summary.gains[g] for g in names_of(summary)])  # the six, then the tuned planner parameters
    lo, hi = spec.space.gain_bounds
    six = np.arange(len(gains)) < len(GAIN_NAMES)  # the paper's box widens the six only
    res = simulate(scenario, gains[None, :], setup=spec.setup(), record=[0],
                   gain_bounds=(np.where(six, np.minimum(lo, GAIN_BOUNDS[0]), lo),
                                np.where(six, np.maximum(hi, GAIN_BOUNDS[1]), hi)))
    return scenario, res.trajectories[0], res.status_names[0]


def _obstacles(ax, obstacles) -> None:
    from matplotlib.patches import Circle, Rectangle

    for k in range(obstacles.n):
        cx, cy = obstacles.center[k]
        if obstacles.kind[k] == 0:
            hx, hy = obstacles.half[k]
            ax.add_patch(Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, color="0.75"))
        else:
            ax.add_patch(Circle((cx, cy), obstacles.radius[k], color="0.75"))


def fields_figure(out: Path, picks: dict) -> list[str]:
    """``picks``: layout -> [(planner, job dir)]; one panel per family. Returns one caption line per family."""
    plt = pyplot()
    fig, axes = plt.subplots(1, max(1, len(picks)), figsize=(5 * max(1, len(picks)), 4.5), squeeze=False)
    lines = []
    for ax, (layout, jobs) in zip(axes[0], sorted(picks.items())):
        said = []
        for i, (planner, job_dir) in enumerate(jobs):
            scenario, tr, status = refly(job_dir)
            if i == 0:
                _obstacles(ax, scenario.obstacles)
                ax.plot(*scenario.start[:2], "ko")
                ax.plot(*scenario.target[:2], "k*", ms=12)
            p = tr.payload_pos
            ax.plot(p[:, 0], p[:, 1], color=_color(planner), label=f"{planner}: {status}")
            said.append(f"{planner} {status}")
        ax.set_title(f"{layout}: held-out scenario 1")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=8)
        lines.append(f"{layout}: " + ", ".join(said))
    save_figure(fig, out, "fields")
    plt.close(fig)
    return lines


def tradeoff_figure(out: Path, rows: pd.DataFrame) -> None:
    """Delivery rate against collision probability per family and planner, Wilson intervals as bars."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    markers = dict(zip(sorted(rows.layout.unique()), "osD^v"))
    for r in rows.itertuples():
        ax.errorbar(r.collisions_rate, r.delivered_rate, xerr=[[r.collisions_rate - r.collisions_lo],
                                                                [r.collisions_hi - r.collisions_rate]],
                    yerr=[[r.delivered_rate - r.delivered_lo], [r.delivered_hi - r.delivered_rate]],
                    fmt=markers[r.layout], color=_color(r.planner), capsize=2, label=f"{r.planner} ({r.layout})")
    ax.set_xlabel("collision probability (held-out)")
    ax.set_ylabel("delivery rate (held-out)")
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.axhspan(0.95, 1.03, xmin=0, xmax=0.04 / 1.06, **TARGET_REGION)  # the target
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, out, "tradeoff")
    plt.close(fig)

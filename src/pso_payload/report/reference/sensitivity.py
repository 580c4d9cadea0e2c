"""Reference optima, which gains matter (issue 19 item 2): the best known gains of each layout flown again with one
gain at a time multiplied by 0.9 and 1.1 (the others fixed), with the job's own settings.

The job's settings are its summary's resolved ``config`` (what its config hash hashes; the hash is checked, so the
flights are those of the job's problem), built into a ``JobSpec`` by ``pipeline.config.build``; the gains fly on
the job's first training scenario (the layout itself by default, the scenario of its recorded flight) through
``sim.closed_loop.simulate``, all 1 + 6 x 2 vectors in one kernel call. A perturbed gain may leave the searched box
(core/bounds.py): it is flown all the same and marked. This is the only part of the reports that flies.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..core.bounds import box_of
from ..core.gain_columns import names_of
from ..core.jobs import ReportInputError

FACTORS = (0.9, 1.1)
MATTERS = 0.01  # a gain the flight depends on: |J change| above 1 % or another status at 0.9 or 1.1


def job_spec(summary: dict, where: str):
    """The job's JobSpec from its summary's ``config``; ReportInputError if it is absent, altered or not buildable."""
    from omegaconf import OmegaConf

    from ...pipeline.config import ConfigError, build, config_hash

    cfg = summary.get("config")
    if not isinstance(cfg, dict):
        raise ReportInputError(f"{where}: summary.json has no resolved config (written before it was recorded)")
    node = OmegaConf.create(cfg)
    if summary.get("config_hash") is not None and config_hash(node) != summary["config_hash"]:
        raise ReportInputError(f"{where}: summary.json config has hash {config_hash(node)}, the job ran "
                               f"{summary['config_hash']} (altered)")
    try:
        return build(node)
    except (ConfigError, ValueError) as exc:
        raise ReportInputError(f"{where}: its config cannot be rebuilt by this code ({exc})") from None


def sensitivity(summary: dict, where: str, factors=FACTORS) -> pd.DataFrame:
    """One row for the best gains (factor 1) and one per gain and factor: J, status, the change of J against the
    best gains' J, whether the perturbed gain is outside the searched box."""
    from ...sim.closed_loop import simulate
    from ...sim.statuses import STATUS

    spec = job_spec(summary, where)
    names = names_of(summary)  # the six gains, then any tuned planner parameters (perturbed alike)
    base = np.array([float(summary["gains"][g]) for g in names])
    rows = [(None, 1.0)] + [(k, f) for k in range(len(names)) for f in factors]
    G = np.tile(base, (len(rows), 1))
    for i, (k, f) in enumerate(rows):
        if k is not None:
            G[i, k] *= f
    scenario = spec.training_scenarios()[0]
    res = simulate(scenario, G, setup=spec.setup(), gain_bounds=(G.min(axis=0), G.max(axis=0)))
    space, lo, hi = box_of(summary)
    J0 = float(res.J[0])
    out = []
    for i, (k, f) in enumerate(rows):
        J = float(res.J[i])
        out.append({"layout": summary.get("layout"), "gain": names[k] if k is not None else "(best gains)",
                    "factor": f, "value": float(G[i, k]) if k is not None else math.nan, "J": J,
                    "status": STATUS[int(res.status[i])], "J_change": (J - J0) / abs(J0) if J0 else math.nan,
                    "outside_box": bool(k is not None and not lo[k] <= G[i, k] <= hi[k])})
    return pd.DataFrame(out)


def depends_on(t: pd.DataFrame, matters: float = MATTERS) -> tuple[list[str], list[str]]:
    """(gains whose 0.9 or 1.1 change moves J by more than ``matters`` or changes the status, the others)."""
    base = t[t.gain == "(best gains)"].iloc[0]
    yes, no = [], []
    for g in [g for g in dict.fromkeys(t.gain) if g != "(best gains)"]:  # the six, then tuned parameters
        s = t[t.gain == g]
        if s.empty:
            continue
        moved = bool((s.J_change.abs() > matters).any() or (s.status != base.status).any())
        (yes if moved else no).append(g)
    return yes, no


def sentence(layout: str, t: pd.DataFrame, matters: float = MATTERS) -> str:
    """Which gains the flight on ``layout`` depends on, from the table (``t``: :func:`sensitivity` of one layout)."""
    yes, no = depends_on(t, matters)
    base = t[t.gain == "(best gains)"].iloc[0]
    big = t[t.gain != "(best gains)"].assign(a=lambda d: d.J_change.abs()).sort_values("a", ascending=False).iloc[0]
    head = (f"`{layout}` (best known J {base.J:.1f}, {base.status}): ")
    dep = (f"the flight depends on {', '.join(yes)} (J changes by more than {100 * matters:g} % or the status "
           f"changes at 0.9 or 1.1)" if yes else f"no gain moves J by more than {100 * matters:g} % at 0.9 or 1.1")
    rest = f"; hardly on {', '.join(no)}" if yes and no else ""
    return (head + dep + rest + f"; largest change: {big.gain} x {big.factor:g}, J {100 * big.J_change:+.2f} % "
            f"({big.status}).")


def show(t: pd.DataFrame) -> pd.DataFrame:
    """One row per layout and gain: its value, then J (change, status) at each factor."""
    rows = []
    for (lay, g), s in t[t.gain != "(best gains)"].groupby(["layout", "gain"], sort=False):
        row = {"layout": lay, "gain": g, "best": f"{float(s.value.iloc[0] / s.factor.iloc[0]):.4g}"}
        for r in s.itertuples():
            row[f"x {r.factor:g}: J (change, status)"] = (f"{r.J:.1f} ({100 * r.J_change:+.2f} %, {r.status}"
                                                          + (", outside the box" if r.outside_box else "") + ")")
        rows.append(row)
    return pd.DataFrame(rows)

"""Final gains on the bounds of the searched box (issue 19 item 1).

A job searched its gains in ``search_space`` (``log``: log10 of the gain, or ``linear``) on the box
[``gain_lower``, ``gain_upper``] in gain units (summary.json; a scalar for every gain, a list of one value per
gain of its ``gain_names`` (the six, then the tuned planner parameters: core/gain_columns.py) or a {gain: value}
object). Jobs written before those fields existed searched ``linear`` on [0.001, 1]
(:data:`OLD_SPACE`, :data:`OLD_BOX`). A final gain is **on a bound** when it lies within :data:`NEAR` (1 %)
of the box width from that bound, measured in the search coordinates (log10 for the log space).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

from ...sim.gains import GAIN_BOUNDS, GAIN_NAMES
from .gain_columns import columns_of, names_of

NEAR = 0.01  # share of the box width (search coordinates)
OLD_SPACE = "linear"
OLD_BOX = GAIN_BOUNDS  # (0.001, 1.0): the box of every job written before optim.lower / optim.upper
SPACES = ("log", "linear")


def _per_gain(v, default: float, key: str, names=GAIN_NAMES) -> list[float]:
    """A box bound as one float per gain of ``names``, from a scalar, a list of as many or a {gain: value} mapping
    (None: the default)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return [float(default)] * len(names)
    if isinstance(v, str):  # JSON text (runs table)
        v = json.loads(v)
    if isinstance(v, dict):
        return [float(v.get(g, default)) for g in names]
    if isinstance(v, (list, tuple, np.ndarray)):
        if len(v) != len(names):
            raise ValueError(f"{key}: {len(v)} values, the gains are {len(names)} ({', '.join(names)})")
        return [float(x) for x in v]
    return [float(v)] * len(names)


def box_of(row) -> tuple[str, np.ndarray, np.ndarray]:
    """(space, lower (D,), upper (D,)) of one job (a jobs-frame row or summary dict), D = its gains
    (gain_columns.names_of); the old default without fields."""
    get = row.get if hasattr(row, "get") else (lambda k, d=None: getattr(row, k, d))
    space = get("search_space", None)
    space = OLD_SPACE if space is None or (isinstance(space, float) and math.isnan(space)) else str(space)
    if space not in SPACES:
        raise ValueError(f"search_space: {space!r}, allowed: {', '.join(SPACES)}")
    names = names_of(row)
    lo = np.array(_per_gain(get("gain_lower", None), OLD_BOX[0], "gain_lower", names))
    hi = np.array(_per_gain(get("gain_upper", None), OLD_BOX[1], "gain_upper", names))
    if not np.all(hi > lo) or (space == "log" and not np.all(lo > 0)):
        raise ValueError(f"gain box [{lo.tolist()}, {hi.tolist()}] is not a box for the {space} space")
    return space, lo, hi


def coordinates(g, lo, hi, space: str):
    """Gains and bounds in the search coordinates (log10 for ``log``)."""
    f = np.log10 if space == "log" else np.asarray
    return f(np.asarray(g, float)), f(np.asarray(lo, float)), f(np.asarray(hi, float))


def on_bounds(df: pd.DataFrame, near: float = NEAR) -> pd.DataFrame:
    """Per job and gain: ``at_lower``, ``at_upper`` (within ``near`` of the box width from that bound)."""
    rows = []
    for r in df.to_dict("records"):
        space, lo, hi = box_of(r)
        names = names_of(r)
        u, ulo, uhi = coordinates([r[g] for g in names], lo, hi, space)
        width = uhi - ulo
        for k, g in enumerate(names):
            rows.append({"layout": r["layout"], "variant": r["variant"], "seed": r["seed"], "gain": g, "space": space,
                         "lower": lo[k], "upper": hi[k], "value": r[g], "at_lower": bool(u[k] - ulo[k] <= near * width[k]),
                         "at_upper": bool(uhi[k] - u[k] <= near * width[k])})
    return pd.DataFrame(rows)


def bounds_table(df: pd.DataFrame, layouts, near: float = NEAR) -> pd.DataFrame:
    """Per layout and gain: the searched box (space, bounds; 'mixed' if the jobs differ), the share of final gains
    within ``near`` of the lower and of the upper bound, and the count."""
    per = on_bounds(df, near)
    rows = []
    names = columns_of(pd.DataFrame(columns=list(per.gain.unique()) if len(per) else []))
    for lay in layouts:
        for g in names:
            s = per[(per.layout == lay) & (per.gain == g)]
            if s.empty:
                continue
            one = lambda c: s[c].iloc[0] if s[c].nunique() == 1 else "mixed"  # noqa: E731
            rows.append({"layout": lay, "gain": g, "space": one("space"), "lower": one("lower"), "upper": one("upper"),
                         "n": len(s), "at_lower": int(s.at_lower.sum()), "at_upper": int(s.at_upper.sum()),
                         "share_at_lower": float(s.at_lower.mean()), "share_at_upper": float(s.at_upper.mean())})
    return pd.DataFrame(rows)


def bounds_sentence(t: pd.DataFrame, majority: float = 0.5) -> str:
    """Which gain sits on which bound: every (gain, bound) held by more than ``majority`` of a layout's final gains."""
    if t.empty:
        return "No final gains."
    held = {}
    for r in t.itertuples():
        for side in ("lower", "upper"):
            share = getattr(r, f"share_at_{side}")
            if share > majority:
                held.setdefault((r.gain, side), []).append(f"{r.layout} {100 * share:.0f} %")
    if not held:
        return (f"No gain sits on a bound of the searched box in more than {100 * majority:.0f} % of a layout's final "
                f"gains (on a bound: within {100 * NEAR:g} % of the box width, in the search coordinates).")
    parts = [f"{g} on its {side} bound ({', '.join(v)})" for (g, side), v in held.items()]
    return ("On a bound of the searched box (within " + f"{100 * NEAR:g} % of its width, in the search coordinates) "
            "in most final gains of a layout: " + "; ".join(parts) + ": there the box, not J, decides that gain.")

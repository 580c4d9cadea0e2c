"""Generalisation report, README text generated from the numbers (numbers.py makes them)."""

from __future__ import annotations

import math
from collections import Counter

import pandas as pd

from ... import __version__
from ..core.style import LABEL
from ..core.tables import fmt
from .collect import mode_name
from .numbers import ALPHA

DIRECTION_KEYS = ("lower", "higher", "noise")


def pct(k: int, n: int, lo: float, hi: float) -> str:
    """``p % [lo, hi] (k/n)``."""
    if not n:
        return "– (no flights)"
    return f"{100 * k / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] ({k}/{n})"


def collision(r) -> str:
    return pct(int(r.collisions), int(r.flights), r.collision_low, r.collision_high)


def success(r) -> str:
    return pct(int(r.successes), int(r.flights), r.success_low, r.success_high)


def vlabel(v: str) -> str:
    return LABEL.get(v, v)


def direction(test_row) -> str:
    """lower / higher / noise: what a test row says about mode a (the robust one) against b."""
    if not (test_row.pairs and test_row.can_reach and math.isfinite(test_row.p_holm)) or test_row.effect == 0:
        return "noise"
    if test_row.p_holm >= ALPHA:
        return "noise"
    return "lower" if test_row.effect < 0 else "higher"


def comparison_lines(table: pd.DataFrame, comp: pd.DataFrame) -> tuple[list[str], dict[str, Counter]]:
    """One bullet per (family, variant, mode pair) with both tests, and the tally of their directions."""
    lines, tally = [], {"collision": Counter(), "J": Counter()}
    if comp.empty:
        return ["No variant was run in two tuning modes: nothing to compare."], tally
    t = table.set_index(["layout", "variant", "K"])
    for (lay, var, ka, kb), g in comp.groupby(["layout", "variant", "K_a", "K_b"], sort=False):
        ra, rb = t.loc[(lay, var, ka)], t.loc[(lay, var, kb)]
        mc = g[g.test.str.startswith("McNemar")].iloc[0]
        wx = g[g.test.str.startswith("Wilcoxon")].iloc[0]
        tally["collision"][direction(mc)] += 1
        tally["J"][direction(wx)] += 1
        lines.append(
            f"* `{lay}`, {vlabel(var)}: collision probability {mode_name(ka)} {collision(ra)} vs {mode_name(kb)} "
            f"{collision(rb)}; paired over {mc.pairs} (seed, scenario) pairs of {mc.seeds} seed(s): "
            f"{mc.only_a} collide only with K = {ka}, {mc.only_b} only with K = {kb} -> **{mc.verdict}**. "
            f"Held-out J median {fmt(ra.J_median, '.4g')} (IQR {fmt(ra.J_q25, '.4g')} – {fmt(ra.J_q75, '.4g')}) vs "
            f"{fmt(rb.J_median, '.4g')} (IQR {fmt(rb.J_q25, '.4g')} – {fmt(rb.J_q75, '.4g')}); K = {ka} lower in "
            f"{wx.only_a} of {wx.pairs} pairs, median difference {fmt(wx.get('median_diff', math.nan), '.4g')} -> "
            f"**{wx.verdict}**." + (f" ({mc.notes})" if mc.notes else ""))
    return lines, tally


def answer(tally: dict[str, Counter]) -> str:
    """The README's answer to: does robust tuning lower held-out collision probability and held-out J?"""
    def one(what: str, c: Counter) -> str:
        n = sum(c.values())
        if n == 0:
            return f"{what}: no comparison"
        if c["lower"] == n:
            return f"{what}: **yes**, significantly lower in all {n} comparison(s)"
        if c["higher"] == n:
            return f"{what}: **no, higher**: significantly higher in all {n} comparison(s)"
        if c["noise"] == n:
            return f"{what}: **not detectably**: every difference is within noise ({n} comparison(s))"
        return (f"{what}: **mixed**: significantly lower in {c['lower']}, significantly higher in {c['higher']}, "
                f"within noise in {c['noise']} of {n} comparisons")

    return ("Does robust tuning lower the held-out numbers compared with single-scenario tuning? "
            + one("collision probability", tally["collision"]) + "; " + one("held-out J", tally["J"]) + ".")


def reference_lines(table: pd.DataFrame) -> list[str]:
    """Per family: each reference's numbers and how its collision interval lies against every tuned row."""
    lines = []
    for lay in dict.fromkeys(table.layout):
        sub = table[table.layout == lay]
        tuned, refs = sub[sub.K > 0], sub[sub.K == 0]
        for r in refs.itertuples():
            below = [f"{vlabel(t.variant)} {t.mode}" for t in tuned.itertuples() if r.collision_high < t.collision_low]
            above = [f"{vlabel(t.variant)} {t.mode}" for t in tuned.itertuples() if r.collision_low > t.collision_high]
            overlap = len(tuned) - len(below) - len(above)
            rel = "; ".join(x for x in (
                f"collision interval below that of {', '.join(below)}" if below else "",
                f"above that of {', '.join(above)}" if above else "",
                f"overlapping that of {overlap} tuned row(s)" if overlap else "") if x)
            ratio = (f"; its median J is {r.J_median / tuned.J_median.median():.2g}x the tuned rows' median"
                     if len(tuned) and tuned.J_median.median() > 0 else "")
            lines.append(f"* `{lay}`, {r.variant} ({r.mode}): collision {collision(r)}, success {success(r)}, median "
                         f"J {fmt(r.J_median, '.4g')}, median min clearance {fmt(r.min_clearance_m_median, '.2f')} m"
                         f"{ratio}" + (f"; {rel}" if rel else "") + ".")
    return lines


def gap_lines(jobs: pd.DataFrame) -> list[str]:
    """Held-out median J against training J per mode (median over jobs of their ratio)."""
    out = []
    for (lay, K), g in jobs.groupby(["layout", "K"], sort=False):
        ratio = (g.J_median / g.train_J_median).median()
        out.append(f"* `{lay}`, {mode_name(K)}: held-out median J / training median J = {ratio:.2f} (median over "
                   f"{len(g)} job(s)); training objective median {fmt(g.train_objective.median(), '.4g')}.")
    return out


def design_line(jobs: list) -> str:
    """Whether the tuning modes differ only in K (training distribution, noise, aggregate; from evaluation.json)."""
    keys = ("distribution", "aggregate", "alpha", "position_noise", "attitude_noise", "swing_noise")
    by_k: dict[int, set] = {}
    for j in jobs:
        sc = j.evaluation.get("scenario") or {}
        by_k.setdefault(j.K, set()).add(tuple(sc.get(k) for k in keys))
    settings = set().union(*by_k.values()) if by_k else set()
    if len(by_k) < 2:
        return "Only one tuning mode is present."
    if len(settings) == 1:
        (one,) = settings
        d = dict(zip(keys, one))
        return (f"The tuning modes differ only in K: every job drew its training scenarios from its family "
                f"(distribution {d['distribution']}) with the same initial-state noise (position {d['position_noise']} "
                f"m, attitude {d['attitude_noise']} rad, swing {d['swing_noise']} rad) and the same aggregate "
                f"({d['aggregate']}, alpha {d['alpha']}; over one scenario any aggregate is that scenario's J).")
    differ = [k for i, k in enumerate(keys) if len({t[i] for t in settings}) > 1]
    return ("**The tuning modes differ in more than K**: also in " + ", ".join(differ) + " (see the provenance); "
            "a difference between them is not due to K alone.")


def provenance(jobs: list, roots: list[str]) -> list[str]:
    """The separate provenance block: commits, versions, config hashes, budgets, scenario and held-out settings."""
    commits = Counter(str(j.summary.get("git_commit")) for j in jobs)
    versions = Counter(str(j.summary.get("package_version")) for j in jobs)
    budgets = Counter(f"{j.summary.get('particles')} x {j.summary.get('iterations')}" for j in jobs)
    modes = Counter()
    for j in jobs:
        sc = j.evaluation.get("scenario") or {}
        modes[(j.K, f"distribution {sc.get('distribution')}, aggregate {sc.get('aggregate')} (alpha "
                    f"{sc.get('alpha')}), noise position {sc.get('position_noise')} m, attitude "
                    f"{sc.get('attitude_noise')} rad, swing {sc.get('swing_noise')} rad")] += 1
    held = Counter(f"{j.evaluation.get('held_out')} scenarios, seeds {j.evaluation.get('held_out_seeds')}, "
                   f"distribution {j.evaluation.get('distribution')}" for j in jobs)
    skip = ("variant=", "seed=", "layout=", "scenario.train=", "job.", "hydra")
    overrides = Counter(" ".join(o for o in (j.summary.get("overrides") or []) if not o.startswith(skip))
                        for j in jobs)
    mixed = " **(mixed code versions)**" if len(commits) > 1 or any(c.endswith("-dirty") for c in commits) else ""
    lines = ["---", "", "## Provenance", "",
             f"* built by `python -m pso_payload.report.generalise {' '.join(roots)} --out ...`, pso-payload "
             f"{__version__}, from the jobs' summary.json, evaluation.json and evaluation.parquet only;",
             "* jobs from commit(s): " + "; ".join(f"`{c}` ({n})" for c, n in commits.items()) + mixed + ";",
             "* package version(s) of the jobs: " + "; ".join(f"{v} ({n})" for v, n in versions.items()) + ";",
             f"* {len({j.summary.get('config_hash') for j in jobs})} distinct config hashes over {len(jobs)} jobs;",
             "* budget (particles x iterations): " + "; ".join(f"{b} ({n} jobs)" for b, n in budgets.items()) + ";",
             "* other overrides of the jobs: " + "; ".join(f"`{o or '(none)'}` ({n})" for o, n in overrides.items())
             + ";"]
    lines += [f"* training, K = {K}: {text} ({n} jobs);" for (K, text), n in sorted(modes.items())]
    lines += ["* held-out evaluation: " + "; ".join(f"{h} ({n} jobs)" for h, n in held.items()) + "."]
    return lines

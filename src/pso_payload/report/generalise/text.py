"""Generalisation report, README text generated from the numbers (numbers.py makes them).

Every generated line stays within core.lines.MAX_LINE characters (one sentence or one bullet per line; a line
that would be longer is split into sentences at its "; " joints). Findings: at most :data:`MAX_FINDINGS`.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

from ... import __version__
from ..core.lines import fit_sentences
from ..core.style import LABEL
from ..core.tables import fmt, rate_pct
from ..core.heldout import FINE_STATUS, change_line, flown_by
from .collect import mode_name
from .numbers import ALPHA, HAND_LABEL, ROBUST_TARGET, target_rows, training_rows, what

MAX_FINDINGS = 10


def plural(n: str) -> str:
    return "" if n == "1" else "s"


def vlabel(v: str) -> str:
    return LABEL.get(v, v)


def pct(k: int, n: int, lo: float, hi: float) -> str:
    """``p % [lo, hi] (k/n)``."""
    if not n:
        return "– (no flights)"
    return f"{rate_pct(k / n)} % [{rate_pct(lo)}, {rate_pct(hi)}] ({k}/{n})"


def pooled_rate(r, measure: str) -> str:
    """Pooled rate of a table row with its Wilson interval (delivery or collision)."""
    k = r.delivered if measure == "delivery" else r.collisions
    return pct(int(k), int(r.flights), getattr(r, f"{measure}_low"), getattr(r, f"{measure}_high"))


def seed_rate(r, measure: str) -> str:
    """Per-seed median [min–max] of a tuned row's rate (``%``)."""
    med, lo, hi = (100 * getattr(r, f"seed_{measure}_{s}") for s in ("median", "min", "max"))
    return f"{med:.0f} % [{lo:.0f}–{hi:.0f}]"


def _rows(table: pd.DataFrame, lay: str, var: str) -> tuple[list, object | None]:
    sub = table[table.layout == lay]
    tuned = [r for r in sub[(sub.variant == var) & (sub.K > 0)].itertuples()]
    hand = [r for r in sub[sub.variant == HAND_LABEL].itertuples()]
    return sorted(tuned, key=lambda r: -r.K), (hand[0] if hand else None)


def rates_sentence(table: pd.DataFrame, lay: str, var: str) -> list[str]:
    """Per-seed delivery and collision per tuning mode, next to the hand-set gains, for one family and variant."""
    tuned, hand = _rows(table, lay, var)
    seeds = sorted({int(r.jobs) for r in tuned})
    n = f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}-{seeds[-1]}"
    parts = []
    for m in ("delivery", "collision"):
        vals = [f"{r.mode} {seed_rate(r, m)}" for r in tuned]
        if hand is not None:
            vals.append(f"{HAND_LABEL} {100 * getattr(hand, f'{m}_rate'):.0f} %")
        parts.append(f"{m} " + ", ".join(vals))
    return fit_sentences(parts, f"`{lay}`, {vlabel(var)}, held-out rate per seed (median [min–max] of {n} seed{plural(n)}, "
                      f"{int(tuned[0].flights / max(tuned[0].jobs, 1))} scenarios each): ")


def tests_sentence(tests: pd.DataFrame, lay: str, var: str, measure: str) -> list[str]:
    """The per-seed tests of one family, variant and measure in one sentence."""
    g = tests[(tests.layout == lay) & (tests.variant == var) & (tests.measure == measure)]
    parts = []
    for r in g.itertuples():
        if r.significant and r.effect != 0:
            parts.append(f"{r.a} {what(measure, r.effect > 0)} than {r.b}, Holm p = {r.p_holm:.3g}")
        elif r.tested:
            parts.append(f"{r.a} vs {r.b} not separated, Holm p = {r.p_holm:.3g}")
        else:
            parts.append(f"{r.a} vs {r.b} not tested ({r.n_nonzero} of {r.seeds} seeds differ)")
    fam = int(g.family_tests.iloc[0]) if len(g) else 0
    how = f"per-seed Wilcoxon, Holm over {fam} tests" if fam else "no test possible (6 differing seeds needed)"
    return fit_sentences(parts, f"{measure.capitalize()} on `{lay}` ({vlabel(var)}), {how}: ")


def findings(table: pd.DataFrame, tests: pd.DataFrame, seeds: pd.DataFrame, held_out) -> list[str]:
    """At most ten sentences, each from the numbers: the unit, per family and variant the rates and the tests."""
    per_cell = sorted(set(seeds.groupby(["layout", "variant", "K"]).size()))
    n = f"{per_cell[0]}" if len(per_cell) == 1 else f"{per_cell[0]}-{per_cell[-1]}"
    out = [f"The tuning seed is the unit: {n} seed{plural(n)} per tuning mode, each flown on the same {held_out} held-out "
           f"scenarios of its family; the tests compare per-seed rates, the pooled flights are description only."]
    out += target_lines(seeds, tests)
    out += training_lines(seeds, held_out=False)  # the held-out split per group: the Answer section
    cells = list(dict.fromkeys(zip(seeds.layout, seeds.variant)))
    for lay, var in cells:
        out += rates_sentence(table, lay, var)
        if not tests.empty:
            for m in ("delivery", "collision"):
                out += tests_sentence(tests, lay, var, m)
    if len(out) > MAX_FINDINGS:
        out = out[:MAX_FINDINGS - 1] + ["Further families and variants: see the Answer section below."]
    return out


def target_lines(seeds: pd.DataFrame, tests: pd.DataFrame) -> list[str]:
    """One sentence per family, variant and robust mode: issue 19's target for robust tuning (numbers.target_rows),
    met or missed, with each of its four parts."""
    out = []
    d0, c0 = (round(100 * x) for x in ROBUST_TARGET)
    for r in target_rows(seeds, tests).itertuples():
        word = lambda ok: "yes" if ok else "no"  # noqa: E731
        more = {"better": "yes", "worse": "no, fewer"}.get  # else "not separated" / "not tested" as they are
        parts = [f"{'met' if r.met else 'missed'}: per-seed median delivery {100 * r.delivery_median:.0f} % "
                 f"(>= {d0} %: {word(r.delivery_ok)}), collision {100 * r.collision_median:.0f} % "
                 f"(<= {c0} %: {word(r.collision_ok)})",
                 f"delivers more than per-scenario tuning: {more(r.vs_per_scenario, r.vs_per_scenario)}, than the "
                 f"{HAND_LABEL}: {more(r.vs_hand_set, r.vs_hand_set)} (per-seed tests, Holm)",
                 f"{r.seeds_meeting} of {r.seeds} seeds within both rates"]
        out += fit_sentences(parts, head=f"Issue 19's target on `{r.layout}`, {vlabel(r.variant)} {r.mode}: ")
    return out


def training_lines(seeds: pd.DataFrame, held_out: bool = True) -> list[str]:
    """Per family, variant and robust mode whose seeds did not all deliver in training (numbers.training_rows): how
    many seeds' best gains delivered on all K training scenarios and on none, their training objectives, and their
    held-out rates: whether the tunings that never arrive are the optimiser stopping short (a higher objective
    than the arriving seeds) or the cost preferring them; ``held_out=False`` leaves out the groups' held-out rates."""
    out = []
    for r in training_rows(seeds).itertuples():
        if r.all == r.seeds:
            continue
        parts = [f"all {r.K} training flights delivered in {r.all} of {r.seeds} seeds, none in {r.none}"
                 + (f", some in {r.some}" if r.some else "")]
        if r.all and r.none:
            ratio = r.none_objective_median / r.all_objective_median
            parts.append(f"objective median {fmt(r.all_objective_median, '.3g')} vs {fmt(r.none_objective_median, '.3g')} "
                         + (f"({ratio:.1f}x: the seeds that never arrive stopped in a worse basin)" if ratio > 1
                            else f"({ratio:.2f}x: the cost prefers the gains that never arrive)"))
        held = [f"{100 * getattr(r, f'{n}_delivery_median'):.0f} % / {100 * getattr(r, f'{n}_collision_median'):.0f} % "
                f"({label})" for n, label in (("all", "seeds delivered in training"), ("none", "the seeds that never did"))
                if getattr(r, n)]
        if held and held_out:
            parts.append("held-out delivery / collision " + ", ".join(held))
        out += fit_sentences(parts, head=f"Training on `{r.layout}`, {vlabel(r.variant)} {r.mode}: ")
    return out


def answer_lines(table: pd.DataFrame, seeds: pd.DataFrame) -> list[str]:
    """Per family, variant and mode: delivery and collision (per seed and pooled); the hand-set gains once per family."""
    lines = []
    cells = list(dict.fromkeys(zip(seeds.layout, seeds.variant)))
    for lay in dict.fromkeys(c[0] for c in cells):
        hand = None
        for var in (v for l, v in cells if l == lay):
            tuned, hand = _rows(table, lay, var)
            for r in tuned:
                lines.append(f"* `{lay}`, {vlabel(var)}, {r.mode}: delivered per seed {seed_rate(r, 'delivery')} "
                             f"({r.jobs} seeds), pooled {pooled_rate(r, 'delivery')}; collision per seed "
                             f"{seed_rate(r, 'collision')}, pooled {pooled_rate(r, 'collision')}.")
        if hand is not None:
            lines.append(f"* `{lay}`, {HAND_LABEL}: delivered {pooled_rate(hand, 'delivery')}, collision "
                         f"{pooled_rate(hand, 'collision')} (the same scenarios for every seed).")
    return lines


def test_lines(tests: pd.DataFrame) -> list[str]:
    """One bullet per per-seed test, and the power note under it where the test cannot reach significance."""
    if tests.empty:
        return ["No test: no job."]
    lines = []
    for r in tests.itertuples():
        lines.append(f"* `{r.layout}`, {vlabel(r.variant)}, {r.measure}, {r.a} vs {r.b}: per-seed median "
                     f"{100 * r.median_a:.0f} % vs {100 * r.median_b:.0f} % ({r.seeds} seeds: a higher in {r.a_higher},"
                     f" lower in {r.a_lower}, tied in {r.ties}) -> **{r.verdict.split('; ')[0]}**.")
        if r.tested:
            lines.append(f"  * {r.method}; W = {fmt(r.statistic, '.4g')}, p = {fmt(r.p, '.3g')}, r = {r.effect:+.2f}.")
        if not r.can_reach and r.power_note:
            lines.append(f"  * {r.power_note}.")
        if r.notes:
            lines.append(f"  * not paired: {r.notes}.")
    return lines


def pooled_lines(pool: pd.DataFrame) -> list[str]:
    """The scenario-level counts per mode pair (description: no test)."""
    lines = []
    for r in pool.itertuples():
        lines.append(f"* `{r.layout}`, {vlabel(r.variant)}, {r.a} vs {r.b}, {r.pairs} (seed, scenario) pairs of "
                     f"{r.seeds} seeds: collide only with K = {r.K_a} {r.collision_only_a}, only with K = {r.K_b} "
                     f"{r.collision_only_b}; delivered only with K = {r.K_a} {r.delivery_only_a}, only with K = "
                     f"{r.K_b} {r.delivery_only_b}; K = {r.K_a} lower J in {r.J_a_lower} (median difference "
                     f"{fmt(r.J_median_diff, '.4g')}).")
    return lines


def reference_lines(table: pd.DataFrame) -> list[str]:
    """Per family: each reference's pooled numbers (the same scenarios as every job of the family)."""
    return [f"* `{r.layout}`, {r.variant} ({r.mode}): delivered {pooled_rate(r, 'delivery')}, collision "
            f"{pooled_rate(r, 'collision')}, median J {fmt(r.J_median, '.4g')}, median min clearance "
            f"{fmt(r.min_clearance_m_median, '.2f')} m." for r in table[table.K == 0].itertuples()]


def gap_lines(jobs: pd.DataFrame) -> list[str]:
    """Held-out median J against training J per mode (median over jobs of their ratio)."""
    out = []
    for (lay, K), g in jobs.groupby(["layout", "K"], sort=False):
        ratio = (g.J_median / g.train_J_median).median()
        out.append(f"* `{lay}`, {mode_name(K)}: held-out median J / training median J = {ratio:.2f} (median over "
                   f"{len(g)} job(s)); training objective median {fmt(g.train_objective.median(), '.4g')}.")
    return out


def status_line(per_job: pd.DataFrame, flights: pd.DataFrame) -> list[str]:
    """Which status the rates count, and the per-scenario horizon where the evaluation records it."""
    fine = int((per_job.status_column == FINE_STATUS).sum())
    n = len(per_job)
    out = [f"Delivered = status `reached` (at the target, no failure); counted with the 1 ms status "
           f"(`{FINE_STATUS}`) in {fine} of {n} jobs" + (", with the 10 ms `status` in the others (older "
                                                         "evaluations)." if fine < n else ".")]
    out += change_line(flights)
    if "horizon_s" in flights and flights.horizon_s.notna().any():
        h = flights.horizon_s.to_numpy(float)
        out.append(f"Held-out horizon per scenario: median {np.nanmedian(h):.0f} s ({np.nanmin(h):.0f}-"
                   f"{np.nanmax(h):.0f} s).")
    return out


def design_lines(jobs: list) -> list[str]:
    """Whether the tuning modes differ only in K (training distribution, noise, aggregate; from evaluation.json)."""
    keys = ("distribution", "aggregate", "alpha", "position_noise", "attitude_noise", "swing_noise")
    by_k: dict[int, set] = {}
    for j in jobs:
        sc = j.evaluation.get("scenario") or {}
        by_k.setdefault(j.K, set()).add(tuple(sc.get(k) for k in keys))
    settings = set().union(*by_k.values()) if by_k else set()
    if len(by_k) < 2:
        return ["Only one tuning mode is present."]
    if len(settings) == 1:
        (one,) = settings
        d = dict(zip(keys, one))
        return [f"The tuning modes differ only in K: every job drew its training scenarios from its family "
                f"(distribution {d['distribution']}) with the same initial-state noise (position "
                f"{d['position_noise']} m, attitude {d['attitude_noise']} rad, swing {d['swing_noise']} rad).",
                f"They share the aggregate ({d['aggregate']}, alpha {d['alpha']}; over one scenario any aggregate is "
                "that scenario's J)."]
    differ = [k for i, k in enumerate(keys) if len({t[i] for t in settings}) > 1]
    return ["**The tuning modes differ in more than K**: also in " + ", ".join(differ) + " (see the provenance); "
            "a difference between them is not due to K alone."]


def provenance(jobs: list, roots: list[str]) -> list[str]:
    """The separate provenance block: commits, versions, config hashes, budgets, scenario and held-out settings."""
    commits = Counter(str(j.summary.get("git_commit")) for j in jobs)
    flown = Counter(flown_by(j.evaluation) for j in jobs)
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
             "* held-out evaluations flown by commit(s): " + "; ".join(f"`{c}` ({n})" for c, n in flown.items())
             + ";",
             "* package version(s) of the jobs: " + "; ".join(f"{v} ({n})" for v, n in versions.items()) + ";",
             f"* {len({j.summary.get('config_hash') for j in jobs})} distinct config hashes over {len(jobs)} jobs;",
             "* budget (particles x iterations): " + "; ".join(f"{b} ({n} jobs)" for b, n in budgets.items()) + ";",
             "* other overrides of the jobs: " + "; ".join(f"`{o or '(none)'}` ({n})" for o, n in overrides.items())
             + ";"]
    lines += [f"* training, K = {K}: {text} ({n} jobs);" for (K, text), n in sorted(modes.items())]
    lines += ["* held-out evaluation: " + "; ".join(f"{h} ({n} jobs)" for h, n in held.items()) + "."]
    return lines


ALPHA_TEXT = f"{ALPHA:g}"

"""Planners report: ``python -m pso_payload.report.planners SWEEP_DIR ... --out reports/planners``.

Reads the jobs' ``summary.json`` and held-out evaluations (planners/collect.py), computes per family and
planner delivery, collision, swing failures and delivery time with the paired test against the paper's
leader (planners/numbers.py), and writes into ``--out`` (atomically): ``README.md`` (Findings first, generated
from the numbers), the table ``planners`` (Markdown, CSV, LaTeX), ``not_used``, ``fields.png/.pdf`` (one
held-out field per family, the paper's and the best planner's flights, re-flown) and ``tradeoff.png/.pdf``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from ...sim.tuned import TUNABLE
from ..core import cli
from ..core.heldout import change_line
from ..core.jobs import ReportInputError, rel_path
from ..core.lines import fit_sentences, wrap_markdown
from ..core.output import atomic_dir
from ..core.tables import fmt, pct, rate, write_table
from ..core.templates import render
from .collect import find_flights
from .figures import fields_figure, tradeoff_figure
from .numbers import best_planner, shortfalls, table


def findings(rows: pd.DataFrame) -> list[str]:
    """Plain sentences from the numbers: per family the paper's leader, the best planner, the target."""
    out = []
    for layout in sorted(rows.layout.unique()):
        fam = rows[rows.layout == layout].set_index("planner")
        parts = []
        for planner, r in fam.iterrows():
            parts.append(f"{planner} delivers {pct(r.delivered_rate)} and collides in {pct(r.collisions_rate)} "
                         f"({outcomes(r)}, n = {int(r.n)})")
        out += fit_sentences(parts, head=f"On held-out `{layout}` fields ")
        best = best_planner(rows, layout)
        r = fam.loc[best]
        short = shortfalls(r)
        verdict = "meets" if not short else "misses"
        test = ""
        if best != "paper" and not math.isnan(r.p):
            test = (f"; against the paper's leader on the same scenarios it delivers where the paper's does not in "
                    f"{int(r.b)} and the reverse in {int(r.c)} (McNemar exact p = {r.p:.3g}, Holm {r.p_holm:.3g})")
        out.append(f"The best planner on `{layout}` is {best}; it {verdict} the issue's target (delivery >= 95 %, "
                   f"collision <= 1 %, no swing failure){': ' + ', '.join(short) if short else ''}{test}.")
        out.append(best_detail(fam, best, layout))
    return out


def outcomes(r) -> str:
    """The failures and other outcomes of one row besides collisions, e.g. "25 swing failures, 3 timeouts"."""
    parts = [f"{int(r.swing)} swing failure{'s' if r.swing != 1 else ''}"]
    for what, one, many in (("timeouts", "timeout", "timeouts"), ("stuck", "stuck", "stuck"),
                            ("diverged", "diverged", "diverged")):
        k = int(getattr(r, what, 0))
        if k or what == "timeouts":
            parts.append(f"{k} {one if k == 1 else many}")
    return ", ".join(parts)


def best_detail(fam: pd.DataFrame, best: str, layout: str) -> str:
    """The best planner per seed (its range over the seeds) and its delivery time against the paper's leader's."""
    r = fam.loc[best]

    def span(lo: float, hi: float) -> str:
        return f"{pct(lo)} on every seed" if lo == hi else f"{pct(lo)} to {pct(hi)}"

    seeds = (f"Per seed ({int(r.seeds)} seeds, {int(r.n) // max(int(r.seeds), 1)} held-out scenarios each), {best} on "
             f"`{layout}` delivers {span(r.delivered_seed_min, r.delivered_seed_max)} and collides in "
             f"{span(r.collisions_seed_min, r.collisions_seed_max)}")
    mine = fmt(r.delivery_time_median_s, ".1f")
    if best == "paper":
        return seeds + f"; median delivery time {mine} s."
    if "paper" not in fam.index:
        return seeds + f"; median delivery time {mine} s (no paper's leader to compare with)."
    p = fam.loc["paper"]
    theirs = ("the paper's leader delivers none to compare with" if not math.isfinite(p.delivery_time_median_s)
              else f"the paper's leader {fmt(p.delivery_time_median_s, '.1f')} s on the flights it delivers")
    return seeds + f"; median delivery time {mine} s ({theirs})."


def shown(rows: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame({
        "family": rows.layout, "planner": rows.planner, "seeds": rows.seeds,
        "delivered [95 % CI]": [rate(r.delivered, r.n, r.delivered_lo, r.delivered_hi) for r in rows.itertuples()],
        "collision [95 % CI]": [rate(r.collisions, r.n, r.collisions_lo, r.collisions_hi) for r in rows.itertuples()],
        "swing failures [95 % CI]": [rate(r.swing, r.n, r.swing_lo, r.swing_hi) for r in rows.itertuples()],
        "timeout / stuck / diverged": [f"{int(r.timeouts)} / {int(r.stuck)} / {int(r.diverged)}"
                                       for r in rows.itertuples()],
        "delivery time median [s]": [fmt(x, ".1f") for x in rows.delivery_time_median_s],
        "vs paper b / c": [("–" if r.planner == "paper" else f"{int(r.b)} / {int(r.c)}") for r in rows.itertuples()],
        "McNemar p (Holm)": [("–" if math.isnan(r.p) else f"{r.p:.3g} ({r.p_holm:.3g})") for r in rows.itertuples()],
        "tuned parameters (median over seeds)": tuned_text(rows),
    })


def tuned_text(rows: pd.DataFrame) -> list[str]:
    """Per row the medians of the planner parameters its jobs tuned (sim/tuned.py units), "–" for none."""
    cols = [c for c in rows.columns if c.endswith("_median") and c[:-len("_median")] in TUNABLE]
    out = []
    for r in rows.to_dict("records"):
        parts = [f"{c[:-7]} {fmt(r[c], '.3g')} {TUNABLE[c[:-7]][2]}" for c in cols if not math.isnan(r[c])]
        out.append(", ".join(parts) or "–")
    return out


def provenance(flights: pd.DataFrame, dirs) -> list[str]:
    """The provenance block: the report's command, and per job property (commit, version, budget, K) the job counts."""
    jobs = flights.groupby("path").first()

    def counts(col: str) -> str:
        return "; ".join(f"`{v}` ({n})" for v, n in jobs[col].value_counts().sort_index().items())

    commits = jobs.git_commit.unique()
    mixed = len(commits) > 1 or any(str(c).endswith("-dirty") for c in commits)
    return [f"* built by `python -m pso_payload.report.planners {' '.join(map(str, dirs))} --out ...`, from the "
            "jobs' summary.json, evaluation.json and evaluation.parquet only;",
            "* jobs from commit(s): " + counts("git_commit") + (" **(mixed code versions)**" if mixed else "") + ";",
            "* held-out evaluations flown by commit(s): " + counts("evaluation_commit") + ";",
            "* package version(s) of the jobs: " + counts("package_version") + ";",
            "* budget per job: " + "; ".join(f"{p} x {i} ({n})" for (p, i), n in
                                             jobs.groupby(["particles", "iterations"]).size().items())
            + "; K = " + counts("train_scenarios") + "."]


def build_planners_report(dirs, out, figures: bool = True) -> dict:
    flights, not_used = find_flights(dirs)
    if not len(flights):
        raise ReportInputError(f"no evaluated job under {', '.join(map(str, dirs))}")
    rows = table(flights)
    picks = {}
    for layout in sorted(rows.layout.unique()):
        fam = flights[flights.layout == layout]
        seed = int(fam.seed.min())
        chosen = ["paper", best_planner(rows, layout)]
        picks[layout] = [(p, fam[(fam.planner == p) & (fam.seed == seed)].path.iloc[0])
                         for p in dict.fromkeys(chosen) if len(fam[(fam.planner == p) & (fam.seed == seed)])]
    with atomic_dir(out) as tmp:
        md = write_table(tmp, "planners", rows, shown(rows), "Held-out outcome per family and planner")
        nu = pd.DataFrame(not_used)
        nu.to_csv(tmp / "not_used.csv", index=False)
        field_lines = fields_figure(tmp, {k: [(p, _abs(d, dirs)) for p, d in v] for k, v in picks.items()}) \
            if figures else []
        tradeoff_figure(tmp, rows)
        text = render(__file__, "README.md.j2", findings=findings(rows), table=md, n_flights=len(flights),
                      n_jobs=flights.path.nunique(), n_not_used=len(not_used), fields=field_lines,
                      held_out=int(flights.groupby("path").size().min()), changes=change_line(flights),
                      provenance=provenance(flights, [rel_path(Path(d)) for d in dirs]))
        (tmp / "README.md").write_text(wrap_markdown(text))
    return {"rows": len(rows), "jobs": int(flights.path.nunique()), "not_used": len(not_used)}


def _abs(rel: str, dirs):
    """A job directory from its report path (core.jobs.rel_path: relative to the cwd when below it)."""
    from pathlib import Path

    p = Path(rel)
    return p if p.is_absolute() else Path.cwd() / p


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report.planners", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep or job directories (summary.json found recursively)")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/planners")
    a = ap.parse_args(argv)

    def build() -> str:
        info = build_planners_report(a.dirs, a.out)
        return f"planners report {a.out}: {info['jobs']} jobs, {info['not_used']} not used, {info['rows']} rows"

    return cli.run(ap.prog, build)


if __name__ == "__main__":
    raise SystemExit(main())

"""Paper report: ``python -m pso_payload.report SWEEP_DIR [SWEEP_DIR ...] --out reports/NAME [--best-known FILE]``.

Reads only what the jobs wrote (``summary.json`` and the Parquet files, see ``pipeline/jobdir.py``); it
never reruns a simulation. Writes, into ``--out`` (built in a temporary directory next to it and
renamed into place, so a failed report never leaves a half-written one):

* ``fig3_convergence_<layout>``: global-best J [m s^2] against iteration, every run (thin) and the
  median over seeds (thick), the excess over the best known J* (log), and the success rate (share
  of runs within 0.1 % of J*) against iteration; ``fig4_xy_<layout>``: x-y paths of (a) the
  quadrotor and (b) the payload for one representative seed per variant (the median-J seed), fixed
  obstacles grey, moving ones at their initial (pink) and final (purple) positions, and one zoomed
  panel per flight at its closest approach (grazed obstacle marked, moving obstacles where they are
  then); ``fig5_payload_error_<layout>`` and ``fig6_quad_error_<layout>``: position error in x, y, z
  against time, per-axis convergence judged relative to each axis's initial error. PNG and PDF.
* tables ``results`` (optimality gap, success rate with its Wilson interval, J's numerical error,
  speed-floor share, pruning, clearance against the margin, every final-flight status counted:
  reached, timeout, collision, diverged, stuck, swing), ``layouts`` (J* per layout and where it
  comes from, the speed floor), ``gains``, ``stats`` (with numerical error and power), ``jobs`` and
  ``not_used`` as Markdown, CSV and LaTeX;
* ``README.md``: every figure and table with text generated from the numbers (what matches the
  paper, what does not, where the variants cannot be told apart), and ``SUMMARY.md``: the headline
  numbers per layout, short enough to paste into the project README;
* ``PROVENANCE.md`` and ``provenance.csv``: what changes between two runs of the same experiment
  (the code commits of the report and of the jobs, the jobs' wall times). Every other file is
  reproducible byte for byte from the same results (tests/report/test_report.py), so a committed
  report only changes where its results do.

Best known J* per layout (report/core/best_known.py): the smaller of the reference optimum
(``--best-known FILE`` as written by ``pipelines/reference.py``; default ``reference/best_known.json``
next to the report directory, i.e. ``reports/reference/best_known.json`` for ``--out reports/paper``,
if it exists) and the best J of any run in the report; the text says which, and when a run beat the
reference.

Jobs: every ``summary.json`` under the given directories; a job directory (Hydra's ``.hydra/``)
without one, a failed job (``complete: false``), a complete job with a missing output file, a
duplicate (same variant, layout and seed found twice: the newest is used) and a job a sweep's
``multirun.yaml`` asked for but that has no directory are all listed in ``not_used``, never
dropped silently; so is a job whose files do not match its manifest, or are unreadable (``corrupt``,
every bad file named). Jobs of one table cell that differ in any setting but the seed are an error
naming the keys (report/core/jobs.py, report/core/settings.py).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ... import __version__
from ...pipeline.provenance import source_commit
from ..core import best_known as ref
from ..core import cli
from ..core import delivery as dl
from ..core.bounds import NEAR, bounds_sentence, bounds_table
from ..core.lines import MAX_LINE, wrap_markdown
from ..core.jobs import rel_path
from ..core.output import atomic_dir
from ..core.settings import settings, settings_across_cells
from ..core.gain_columns import columns_of
from ..core.style import GAINS, IN_PAPER, LABEL, layouts_of, variants_of
from ..core.tables import fmt, markdown, write_table
from ..core.templates import render
from .collect import Inputs, Job, discover, jobs_frame, load, not_used_frame, representative
from .fig3 import fig3
from .fig4 import fig4
from .fig_errors import fig_errors
from .findings import findings, findings_table, large_error_detail, split_sentence
from .numbers import STATUS_LEGEND, gains_table, layouts_table, results_table, stats_table, wall_times
from .show import show_bounds, show_gains, show_layouts, show_results, show_stats, show_wall_times
from .summary import SUMMARY_FILE, narrative_gains, narrative_stats, summary_against_paper, summary_md
from .text import narrative_layout

PROVENANCE = "PROVENANCE.md"
LITERAL_TESTS = "tests/sim/test_regression.py, tests/pipeline/test_paper_literal.py"
JOB_COLUMNS = ["layout", "variant", "seed", "status", "status_fine_step", "J", "J_rel_error", "J_plant_rel_error",
               "floor_share", "settling_time_s", "min_clearance_m", "collision_margin_m", "max_swing_rad", "final_error_m",
               "pruned_evaluations", *GAINS, "path"]


def build_report(roots, out, best_known: str | os.PathLike | None = None) -> dict:
    """Build the whole report into ``out`` (atomically); returns a small summary of what was written.

    ``best_known``: a reference-optimum file (``python -m pso_payload.report.reference``); default:
    ``reference/best_known.json`` next to ``out`` if it exists, else J* is the best run of the report."""
    out = Path(out)
    file = Path(best_known) if best_known is not None else ref.default_file(out)
    reference = ref.read_best_known(file) if file is not None else None
    inp = load(discover(roots))
    with atomic_dir(out) as tmp:
        info = write(inp, tmp, reference, rel_path(file) if file is not None else None)
    return info


def same_obstacles(jobs: list[Job]) -> bool:
    cols = ["cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s"]
    first = jobs[0].obstacles[cols].to_numpy(float)
    return all(j.obstacles[cols].shape == first.shape and np.allclose(j.obstacles[cols].to_numpy(float), first)
               for j in jobs[1:])


def cell(v) -> str:
    """A table cell for people: '–' for a missing value, 5 for 5.0."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def commits(df: pd.DataFrame) -> pd.Series:
    return df["git_commit"].map(lambda c: c if isinstance(c, str) and c else "unknown")


def setting_line(jobs: list[Job]) -> str:
    """Which of the two settings the jobs ran: the paper taken literally or the safety-aware benchmark."""
    kinds = sorted({(str(j.summary.get("cost", "not recorded")), j.summary.get("collision_margin_m"))
                    for j in jobs}, key=str)
    if len(kinds) != 1:
        return ("**Setting:** mixed: " + "; ".join(f"cost `{k}`, margin {m} m" for k, m in kinds)
                + " **(the jobs do not share one setting)**.")
    kind, margin = kinds[0]
    if margin is None:
        return f"**Setting:** cost `{kind}`; the jobs do not record their collision margin (written before it was)."
    if kind == "time" and not margin:
        return ("**Setting:** the paper taken literally (J alone, no collision margin: `experiment=paper_literal`), "
                f"whose flights are bitwise those of the project's first version ({LITERAL_TESTS}).")
    name = ("the delivery-first benchmark (a payload not delivered at the horizon is a failure" if kind == "delivery"
            else "the safety-aware benchmark (")
    name += ", " if kind == "delivery" else ""
    return (f"**Setting:** {name}cost `{kind}`, collision margin {margin:g} m; docs/model.md "
            "§8-§14), not the paper's literal experiment: that is `experiment=paper_literal`, whose flights are "
            f"bitwise those of the project's first version ({LITERAL_TESTS}), so the earlier literal results stay "
            "reachable.")


def header(inp: Inputs, df: pd.DataFrame) -> dict:
    """The facts of the README's opening paragraphs (code versions, budget, settings, variants)."""
    budget = df.groupby(["particles", "iterations", "dt_s", "horizon_s"], dropna=False).size()
    present = variants_of(df)
    ours = [LABEL.get(v, v) for v in present if v in IN_PAPER]
    base = [LABEL.get(v, v) for v in present if v not in IN_PAPER]
    return {"versions": len(df.assign(git_commit=commits(df)).groupby(["package_version", "git_commit"],
                                                                      dropna=False).size()),
            "budgets": [f"{p} particles x {i} iterations, dt {d} s, horizon {h} s ({n} jobs)"
                        for (p, i, d, h), n in budget.items()],
            "differ": settings_across_cells(inp.jobs),  # within a cell only the seed differs (settings.check_cells)
            "setting": setting_line(inp.jobs),
            "variants": ([", ".join(ours) + " (the paper's)"] if ours else [])
            + ([", ".join(base) + " (baselines, **not in the paper**; dashed lines in the figures)"] if base else [])}


def tables_of(df, res, lays, gains, stats, bounds) -> list[tuple]:
    """(stem, numbers, shown, caption) of the result tables."""
    n_per = "; ".join(f"{r.layout}: {seeds(r)} seeds per variant" for r in lays.itertuples())
    tol = f"{100 * ref.TOLERANCE:g}"
    return [("results", res, show_results(res), "Results per layout and variant (final flight of the best gains; "
             "median over seeds, IQR = 25th - 75th percentile; gap = (J - J*) / J*; success = J within "
             f"{tol} % of J*, 95 % Wilson interval; J rel. error = |J - J(dt = 1 ms, no early "
             "stop)| / J(1 ms); speed floor share = J_floor / eq (24) part of J; pruned flights: their J is a lower "
             "bound, never used as a value). " + STATUS_LEGEND),
            ("layouts", lays, show_layouts(lays), "Per layout: the best known J* and where it comes from, the "
             "best run of this report, and the speed floor (J of the ideal straight flight at the leader's "
             "limits) as a share of the eq (24) part of J."),
            ("gains", gains, show_gains(gains), "Optimised gains per variant (mean ± std over seeds) and the "
             "paper's §IV values."),
            ("bounds", bounds, show_bounds(bounds), "Final gains on a bound of the searched box, per layout and gain: "
             f"the share within {100 * NEAR:g} % of the box width from the lower / from the upper bound, measured "
             "in the search coordinates (log10 of the gain for the log space; jobs without the fields searched "
             "linear on [0.001, 1])."),
            ("stats", stats, show_stats(stats) if len(stats) else stats,
             f"Paired comparisons over seeds ({n_per}). Wilcoxon signed-rank on the non-zero differences (test: exact, "
             "or with tied |d| scipy's exact permutation test (n <= 13) or normal approximation; zeros dropped and "
             "counted), Holm within each scope and value; "
             "r = rank-biserial of a - b, negative = a lower; settling time of a flight that never settled = the "
             "horizon. Numerical error (J only) = the larger of the two variants' median relative errors of J "
             "times the larger median: a smaller |median(a - b)| is within numerical error and not ranked. Can "
             "reach significance: the smallest exact p at n non-zero pairs, 2/2^n, is below 0.05/j, the most "
             "lenient Holm step open to it (j = m, the tested comparisons of the scope, minus the others that can "
             "pass the steps before it: 0.05/m if none can, 0.05 if all can).")]


def layout_section(out: Path, inp: Inputs, lay: str, df, res, lays, stats, best, file) -> dict:
    """Figures 3-6 of one layout and the numbers and sentences of its README section."""
    sub = df[df.layout == lay]
    groups = {v: [j for j in inp.jobs if j.key[0] == lay and j.key[1] == v] for v in variants_of(sub)}
    reps = {v: next(j for j in groups[v] if j.key[2] == representative(sub, lay, v)) for v in groups}
    names = [f"fig3_convergence_{lay}", f"fig4_xy_{lay}", f"fig5_payload_error_{lay}", f"fig6_quad_error_{lay}"]
    f3 = fig3(out, names[0], lay, groups, best[lay].J_star)
    f4 = fig4(out, names[1], lay, reps)
    s5 = fig_errors(out, names[2], lay, reps, "payload", "Fig. 5: payload position error")
    s6 = fig_errors(out, names[3], lay, reps, "quad", "Fig. 6: quadrotor position error (to its final reference)")
    return {"layout": lay, "names": names, "f3": f3, "f4": f4,
            "narrative": narrative_layout(lay, sub, res[res.layout == lay], stats, f3, f4, s5, s6, best[lay],
                                          lays.set_index("layout").loc[lay], file),
            "alts": [f"Fig. {k}, layout {lay}" for k in (3, 4, 5, 6)],
            "reps": ", ".join(f"{LABEL.get(v, v)} seed {j.summary['seed']} (J = {j.summary['J']:.1f}, median of "
                              f"{len(groups[v])})" for v, j in reps.items()),
            "same": same_obstacles([j for js in groups.values() for j in js])}


def write(inp: Inputs, out: Path, reference: dict | None = None, file: str | None = None) -> dict:
    df = jobs_frame(inp) if inp.jobs else pd.DataFrame(columns=["layout", "variant", "seed", "J", "objective"])
    command = (f"python -m pso_payload.report {' '.join(rel_path(r) for r in inp.roots)}"
               + (f" --best-known {file}" if file else ""))
    tables, sections, summary, found, found_table, honest, bounds_line = [], [], [], [], "", {}, ""
    if len(df):
        ours = {lay: settings(j.dir, j.summary) for lay in layouts_of(df)
                for j in [next(j for j in inp.jobs if j.key[0] == lay)]}
        best = ref.best_known(df, reference, file, ours)
        res = results_table(df, inp.not_used, {lay: b.J_star for lay, b in best.items()})
        lays, gains, stats = layouts_table(df, best), gains_table(df), stats_table(df)
        layouts = layouts_of(df)
        bounds = bounds_table(df, layouts)
        tables = tables_of(df, res, lays, gains, stats, bounds)
        sections = [layout_section(out, inp, lay, df, res, lays, stats, best, file) for lay in layouts]
        f3s = {s["layout"]: s["f3"] for s in sections}
        honest = dl.honesty(df)
        found, found_table = findings(res, layouts, stats, f3s, honest, bounds, df), markdown(findings_table(res))
        bounds_line = bounds_sentence(bounds)
        summary = [*summary_against_paper(layouts, res, lays, stats, f3s), *narrative_gains(gains),
                   *narrative_stats(stats)]
        (out / SUMMARY_FILE).write_text(wrap_markdown(summary_md(layouts, res, lays, stats, f3s, command, df, found,
                                                                 found_table)))
    cols = [*JOB_COLUMNS[:-1], *(c for c in columns_of(df) if c not in JOB_COLUMNS), JOB_COLUMNS[-1]]  # + tuned
    jobs_num = df[[c for c in cols if c in df]] if len(df) else df
    jobs_shown = jobs_num.copy()
    for c in jobs_shown.columns:
        if jobs_shown[c].dtype.kind == "f":
            jobs_shown[c] = [fmt(x, ".6g") for x in jobs_shown[c]]
    nu = not_used_frame(inp)
    tables += [("jobs", jobs_num, jobs_shown, "Every job used (values as in its summary.json)."),
               ("not_used", nu, nu.map(cell), "Jobs not used: missing, failed, incomplete outputs, corrupt (files do "
                "not match their manifest) or duplicates.")]
    written = []
    for stem, num, shown, cap in tables:
        body = write_table(out, stem, num, shown, cap)
        cut = False
        if _widest(body) > MAX_LINE:  # the README shows its cells cut, if that fits; the table file has them whole
            short = markdown(shown.map(lambda v: v if len(str(v)) <= CELL else str(v)[:CELL - 1] + "…"))
            body, cut = (short, True) if _widest(short) <= MAX_LINE else (body, False)
        written.append({"stem": stem, "caption": cap, "wide": _widest(body) > MAX_LINE and len(shown) > 0,
                        "cut": cut, "body": body if len(shown) else "(none)\n"})
    kinds = pd.Series([r["kind"] for r in inp.not_used]).value_counts().to_dict()
    (out / "README.md").write_text(wrap_markdown(render(
        __file__, "README.md.j2", command=command, provenance=PROVENANCE, file=file, n_jobs=len(df),
        h=header(inp, df) if len(df) else None, reference_file=ref.REFERENCE_FILE, tolerance=f"{100 * ref.TOLERANCE:g}",
        kinds=", ".join(f"{n} {k}" for k, n in kinds.items()), sections=sections, summary=summary,
        summary_file=SUMMARY_FILE, tables=written, findings=found, findings_table=found_table, honest=honest,
        honest_detail=large_error_detail(honest) if honest else "",
        honest_split=split_sentence(honest) if honest else "",
        bounds_line=bounds_line, bounds_body=next((t["body"] for t in written if t["stem"] == "bounds"), ""))))
    write_provenance(out, df)
    return {"jobs": len(df), "not_used": len(inp.not_used), "figures": [n for s in sections for n in s["names"]],
            "tables": [t["stem"] for t in written]}


CELL = 80  # a cell of a table too wide for the README is cut to this many characters there


def _widest(md: str) -> int:
    return max((len(x) for x in md.splitlines()), default=0)


def seeds(r) -> str:
    return f"{r.seeds_min}" if r.seeds_min == r.seeds_max else f"{r.seeds_min}-{r.seeds_max}"


def write_provenance(out: Path, df: pd.DataFrame) -> None:
    """PROVENANCE.md and provenance.csv: what changes between two runs of the same experiment (code commits, wall
    times), kept out of the other files so that those are reproducible byte for byte."""
    cols = ["path", "layout", "variant", "seed", "package_version", "git_commit", "wall_time_s"]
    jobs = df[[c for c in cols if c in df]].copy() if len(df) else pd.DataFrame(columns=cols)
    versions, walls = [], ""
    if len(df):
        jobs["git_commit"] = commits(df)
        versions = [f"pso-payload {v} at commit `{c}` ({n} jobs)"
                    for (v, c), n in jobs.groupby(["package_version", "git_commit"], dropna=False).size().items()]
        walls = markdown(show_wall_times(wall_times(df)))
    shown = jobs.assign(wall_time_s=[fmt(x, ".2f") for x in jobs["wall_time_s"]]) if len(jobs) else jobs
    jobs.to_csv(out / "provenance.csv", index=False)
    (out / PROVENANCE).write_text(render(__file__, "PROVENANCE.md.j2", version=__version__,
                                         commit=source_commit() or "unknown", versions=versions, wall_times=walls,
                                         jobs=markdown(shown) if len(shown) else "(none)\n"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep (or job) directories; summary.json files are found recursively")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/paper")
    ap.add_argument("--best-known", metavar="FILE", help="reference optima (python -m pso_payload.report.reference's "
                    f"best_known.json); default: {ref.REFERENCE_FILE} next to the report directory if it exists, else "
                    "the best run")
    a = ap.parse_args(argv)

    def build() -> str:
        info = build_report(a.dirs, a.out, a.best_known)
        return (f"report {a.out}: {info['jobs']} jobs used, {info['not_used']} not used (listed), "
                f"{len(info['figures'])} figures, {len(info['tables'])} tables")

    return cli.run(ap.prog, build)


if __name__ == "__main__":
    raise SystemExit(main())

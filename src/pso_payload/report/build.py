"""Report stage: ``python -m pso_payload.report SWEEP_DIR [SWEEP_DIR ...] --out reports/NAME [--best-known FILE]``.

Reads only what the jobs wrote (``summary.json`` and the Parquet files, see ``tracking.py``); it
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

Best known J* per layout (report/reference.py): the smaller of the reference optimum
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
naming the keys (report/inputs.py).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..pipeline.provenance import source_commit
from . import reference as ref
from .figures import fig_errors
from .figures_fig3 import fig3
from .figures_fig4 import fig4
from .inputs import (  # noqa: F401  (file names and errors re-exported for callers)
    CONVERGENCE, GAINS, GRAZE_M, IN_PAPER, LABEL, OBSTACLES, ORDER, PAPER_GAINS, SETTLE_BAND_M, SUMMARY, TRAJECTORY, Inputs, Job,
    ReportInputError, rel_path, discover, layouts_of, load, not_used_frame, settings, settings_across_cells,
    variants_of,
)
from .output import atomic_dir
from .tables import (  # noqa: F401  (markdown, latex re-exported)
    FLIGHT_STATUSES, STATUS_LEGEND, fmt, gains_table, jobs_frame, latex, layouts_table, markdown, representative,
    results_table, sig, stats_table, wall_times, write_table,
)
from .tables_show import show_gains, show_layouts, show_results, show_stats, show_wall_times
from .text import narrative_layout
from .text_summary import SUMMARY_FILE, narrative_gains, narrative_stats, summary_against_paper, summary_md


# --------------------------------------------------------------------------- the report


def _same_obstacles(jobs: list[Job]) -> bool:
    cols = ["cx_m", "cy_m", "hx_m", "hy_m", "r_m", "vx_m_s", "vy_m_s"]
    ref = jobs[0].obstacles[cols].to_numpy(float)
    return all(j.obstacles[cols].shape == ref.shape and np.allclose(j.obstacles[cols].to_numpy(float), ref)
               for j in jobs[1:])


PROVENANCE = "PROVENANCE.md"


def build_report(roots, out, best_known: str | os.PathLike | None = None) -> dict:
    """Build the whole report into ``out`` (atomically); returns a small summary of what was written.

    ``best_known``: a reference-optimum file (pipelines/reference.py); default: ``reference/best_known.json``
    next to ``out`` if it exists, else J* is the best run of the report."""
    out = Path(out)
    file = Path(best_known) if best_known is not None else ref.default_file(out)
    reference = ref.read_best_known(file) if file is not None else None
    inp = load(discover(roots))
    with atomic_dir(out) as tmp:
        info = _write(inp, tmp, reference, rel_path(file) if file is not None else None)
    return info


def _cell(v) -> str:
    """A table cell for people: '–' for a missing value, 5 for 5.0."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def _commits(df: pd.DataFrame) -> pd.Series:
    return df["git_commit"].map(lambda c: c if isinstance(c, str) and c else "unknown")


def _command(inp: Inputs, file: str | None) -> str:
    return (f"python -m pso_payload.report {' '.join(rel_path(r) for r in inp.roots)}"
            + (f" --best-known {file}" if file else ""))


LITERAL_TESTS = "tests/sim/test_reference.py, tests/pipeline/test_paper_literal.py"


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
    return (f"**Setting:** the safety-aware benchmark (cost `{kind}`, collision margin {margin:g} m; docs/model.md "
            "§8-§12), not the paper's literal experiment: that is `experiment=paper_literal`, whose flights are "
            f"bitwise those of the project's first version ({LITERAL_TESTS}), so the earlier literal results stay "
            "reachable.")


def _write(inp: Inputs, out: Path, reference: dict | None = None, file: str | None = None) -> dict:
    df = jobs_frame(inp) if inp.jobs else pd.DataFrame(columns=["layout", "variant", "seed", "J", "objective"])
    command = _command(inp, file)
    md: list[str] = ["# pso-payload report", ""]
    md += [f"Built by `{command}` from the jobs' files only "
           "(no simulation rerun). Which code made the jobs and this report, and how long the jobs took, is in "
           f"[{PROVENANCE}]({PROVENANCE}); every other file here is the same byte for byte when the same results are "
           "reported again.", ""]
    if len(df):
        ver = df.assign(git_commit=_commits(df)).groupby(["package_version", "git_commit"], dropna=False).size()
        if len(ver) > 1:
            md += [f"**Mixed code versions:** the jobs come from {len(ver)} code versions (see {PROVENANCE}); jobs "
                   "resume by config hash, not by commit: delete the sweep directory to rerun everything on one commit.",
                   ""]
        budget = df.groupby(["particles", "iterations", "dt_s", "horizon_s"], dropna=False).size()
        differ = settings_across_cells(inp.jobs)  # within a cell nothing differs but the seed (inputs.check_cells)
        md += ["**Budget:** " + "; ".join(f"{p} particles x {i} iterations, dt {d} s, horizon {h} s ({n} jobs)"
                                          for (p, i, d, h), n in budget.items())
               + (" **(mixed budgets: the comparison mixes different settings)**" if len(budget) > 1 else "")
               + (". Every job of a table cell has the same settings (all but the seed); **settings that differ "
                  "between cells:** " + " | ".join(differ) if differ else
                  ". Every job has the same settings except seed, variant and layout") + ".", ""]
        md += [setting_line(inp.jobs), ""]
        present = variants_of(df)
        ours = [LABEL.get(v, v) for v in present if v in IN_PAPER]
        base = [LABEL.get(v, v) for v in present if v not in IN_PAPER]
        md += ["**Variants:** " + "; ".join(([", ".join(ours) + " (the paper's)"] if ours else []) + (
            [", ".join(base) + " (baselines, **not in the paper**; dashed lines in the figures)"] if base else []))
               + ".", ""]
        md += ["**Best known J\\* per layout:** " + (f"the reference optima in `{file}`, or the best run of this report "
               "where one is lower" if file else "no reference-optimum file (`--best-known`, default "
               f"`{ref.REFERENCE_FILE}` next to the report directory): the best J of any run in this report")
               + f". A run succeeds when its J is within {100 * ref.TOLERANCE:g} % of J*; its optimality gap is "
               "(J - J*) / J*. J is in m s^2 throughout.", ""]
    kinds = pd.Series([r["kind"] for r in inp.not_used]).value_counts().to_dict()
    md += [f"**Jobs:** {len(df)} used; " + (", ".join(f"{n} {k}" for k, n in kinds.items()) or "none failed or missing")
           + " (listed under *Jobs not used*).", ""]

    written = {"figures": [], "tables": []}
    tables = []
    if len(df):
        ours = {lay: settings(next(j for j in inp.jobs if j.key[0] == lay)) for lay in layouts_of(df)}
        best = ref.best_known(df, reference, file, ours)
        res = results_table(df, inp.not_used, {lay: b.J_star for lay, b in best.items()})
        lays = layouts_table(df, best)
        gains = gains_table(df)
        stats = stats_table(df)
        n_per = "; ".join(f"{r.layout}: {_seeds(r)} seeds per variant" for r in lays.itertuples())
        tables = [("results", res, show_results(res), "Results per layout and variant (final flight of the best gains; "
                   "median over seeds, IQR = 25th - 75th percentile; gap = (J - J*) / J*; success = J within "
                   f"{100 * ref.TOLERANCE:g} % of J*, 95 % Wilson interval; J rel. error = |J - J(dt = 1 ms, no early "
                   "stop)| / J(1 ms); speed floor share = J_floor / eq (24) part of J; pruned flights: their J is a lower "
                   "bound, never used as a value). " + STATUS_LEGEND),
                  ("layouts", lays, show_layouts(lays), "Per layout: the best known J* and where it comes from, the "
                   "best run of this report, and the speed floor (J of the ideal straight flight at the leader's "
                   "limits) as a share of the eq (24) part of J."),
                  ("gains", gains, show_gains(gains), "Optimised gains per variant (mean ± std over seeds) and the "
                   "paper's §IV values."),
                  ("stats", stats, show_stats(stats) if len(stats) else stats,
                   f"Paired comparisons over seeds ({n_per}). Wilcoxon signed-rank, Holm within each scope and value; "
                   "r = rank-biserial of a - b, negative = a lower; settling time of a flight that never settled = the "
                   "horizon. Numerical error (J only) = the larger of the two variants' median relative errors of J "
                   "times the larger median: a smaller |median(a - b)| is within numerical error and not ranked. Can "
                   "reach significance: the smallest exact p at n pairs, 2/2^n, is below 0.05/m (Holm over the m "
                   "tested comparisons of the scope).")]
        f3s = {}
        for lay in layouts_of(df):
            sub = df[df.layout == lay]
            groups = {v: [j for j in inp.jobs if j.key[0] == lay and j.key[1] == v] for v in variants_of(sub)}
            reps = {v: next(j for j in groups[v] if j.key[2] == representative(sub, lay, v)) for v in groups}
            names = [f"fig3_convergence_{lay}", f"fig4_xy_{lay}", f"fig5_payload_error_{lay}", f"fig6_quad_error_{lay}"]
            f3s[lay] = f3 = fig3(out, names[0], lay, groups, best[lay].J_star)
            f4 = fig4(out, names[1], lay, reps)
            s5 = fig_errors(out, names[2], lay, reps, "payload", "Fig. 5: payload position error")
            s6 = fig_errors(out, names[3], lay, reps, "quad", "Fig. 6: quadrotor position error (to its final reference)")
            written["figures"] += names
            same = _same_obstacles([j for js in groups.values() for j in js])
            reps_txt = ", ".join(f"{LABEL.get(v, v)} seed {j.summary['seed']} (J = {j.summary['J']:.1f}, median of "
                                 f"{len(groups[v])})" for v, j in reps.items())
            md += [f"## Layout `{lay}`", "",
                   *narrative_layout(lay, sub, res[res.layout == lay], stats, f3, f4, s5, s6, best[lay],
                                     lays.set_index("layout").loc[lay], file), "",
                   f"Representative (median-J) seeds in Figs. 4-6: {reps_txt}.", ""]
            if not same:
                md += [f"**Warning:** the jobs on layout `{lay}` do not all have the same obstacles (layout overrides?); "
                       "Fig. 4 shows those of the first representative job.", ""]
            moving = (f" Moving obstacles at t = 0 (pink) and at t = {f4['t_final']:.1f} s, the end of the longest "
                      "plotted flight (purple)." if f4["any_moving"] else " The layout has no moving obstacles.")
            caps = [f"Fig. 3: (a) global-best J [m s^2] against iteration, every run (thin) and the median over seeds "
                    f"(thick){', log scale' if f3['log'] else ''}; (b) the same minus J* = {f3['j_star']:.1f} m s^2, "
                    f"the best known J on this layout, on a log axis; (c) share of runs whose global best is within "
                    f"{100 * ref.TOLERANCE:g} % of J*, against iteration.",
                    "Fig. 4: x-y plane, (a) quadrotor and (b) payload (x: the closest approach). Fixed obstacles grey."
                    + moving + " Below: each flight at its closest approach (where its running minimum clearance last "
                    "falls), the grazed obstacle hatched red with the collision margin dashed, every obstacle where it "
                    "is at that moment, the quadrotor (dot), cable and payload (square) then.",
                    "Fig. 5: payload position error (target - payload) in x, y, z; dotted: ±5 % of each axis's initial "
                    "error, vertical lines: the time after which the error stays inside.",
                    "Fig. 6: quadrotor position error to its final reference (target raised by the cable length); "
                    "dotted and vertical lines as in Fig. 5."]
            for name, cap in zip(names, caps):
                md += [f"![{cap}]({name}.png)", "", f"*{cap}* ([PDF]({name}.pdf))", ""]
        layouts = layouts_of(df)
        md += ["## Summary against the paper", "", *summary_against_paper(layouts, res, lays, stats, f3s),
               *narrative_gains(gains), *narrative_stats(stats), "",
               f"Headline numbers per layout: [{SUMMARY_FILE}]({SUMMARY_FILE}).", ""]
        (out / SUMMARY_FILE).write_text(summary_md(layouts, res, lays, stats, f3s, command))
    job_cols = ["layout", "variant", "seed", "status", "J", "J_rel_error", "floor_share", "settling_time_s",
                "min_clearance_m", "collision_margin_m", "max_swing_rad", "final_error_m", "pruned_evaluations", *GAINS,
                "path"]
    jobs_num = df[[c for c in job_cols if c in df]] if len(df) else df
    jobs_shown = jobs_num.copy()
    for c in jobs_shown.columns:
        if jobs_shown[c].dtype.kind == "f":
            jobs_shown[c] = [fmt(x, ".6g") for x in jobs_shown[c]]
    nu = not_used_frame(inp)
    tables += [("jobs", jobs_num, jobs_shown, "Every job used (values as in its summary.json)."),
               ("not_used", nu, nu.map(_cell), "Jobs not used: missing, failed, incomplete outputs, corrupt (files do "
               "not match their manifest) or duplicates.")]
    md += ["## Tables", ""]
    for stem, num, shown, cap in tables:
        body = write_table(out, stem, num, shown, cap)
        written["tables"].append(stem)
        md += [f"### {stem}", "", cap + f" ([CSV]({stem}.csv), [LaTeX]({stem}.tex))", "",
               body if len(shown) else "(none)\n", ""]
    (out / "README.md").write_text("\n".join(md))
    write_provenance(out, inp, df)
    return {"jobs": len(df), "not_used": len(inp.not_used), **written}


def _seeds(r) -> str:
    return f"{r.seeds_min}" if r.seeds_min == r.seeds_max else f"{r.seeds_min}-{r.seeds_max}"


def write_provenance(out: Path, inp: Inputs, df: pd.DataFrame) -> None:
    """PROVENANCE.md and provenance.csv: what changes between two runs of the same experiment (code commits, wall
    times), kept out of the other files so that those are reproducible byte for byte."""
    md = ["# Provenance", "", "What differs between two runs of the same experiment; the other files of this report "
          "are identical byte for byte when the same results are reported again.", "",
          f"Report code: pso-payload {__version__}, commit `{source_commit() or 'unknown'}`.", ""]
    cols = ["path", "layout", "variant", "seed", "package_version", "git_commit", "wall_time_s"]
    jobs = df[[c for c in cols if c in df]].copy() if len(df) else pd.DataFrame(columns=cols)
    if len(df):
        jobs["git_commit"] = _commits(df)
        ver = jobs.groupby(["package_version", "git_commit"], dropna=False).size()
        md += ["Code version of the jobs: " + "; ".join(f"pso-payload {v} at commit `{c}` ({n} jobs)"
                                                       for (v, c), n in ver.items()) + ".", ""]
        walls = wall_times(df)
        md += ["## Wall time", "", "Per job, as measured by the job (`wall_time_s` in its summary.json), on whatever "
               "machine and load it ran.", "", markdown(show_wall_times(walls)), ""]
    shown = jobs.assign(wall_time_s=[fmt(x, ".2f") for x in jobs["wall_time_s"]]) if len(jobs) else jobs
    md += ["## Jobs", "", markdown(shown) if len(shown) else "(none)\n", ""]
    jobs.to_csv(out / "provenance.csv", index=False)
    (out / PROVENANCE).write_text("\n".join(md))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="sweep (or job) directories; summary.json files are found recursively")
    ap.add_argument("--out", required=True, help="report directory, e.g. reports/paper")
    ap.add_argument("--best-known", metavar="FILE", help="reference optima (pipelines/reference.py's best_known.json); "
                    f"default: {ref.REFERENCE_FILE} next to the report directory if it exists, else the best run")
    a = ap.parse_args(argv)
    try:
        info = build_report(a.dirs, a.out, a.best_known)
    except ReportInputError as exc:
        print(f"pso_payload.report: error: {exc}", file=sys.stderr)
        return 2
    print(f"report {a.out}: {info['jobs']} jobs used, {info['not_used']} not used (listed), "
          f"{len(info['figures'])} figures, {len(info['tables'])} tables")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

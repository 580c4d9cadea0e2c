"""Report stage: a report built from a small real sweep, its reliability rules, and the statistics.

The module fixture runs the real job pipeline (``python -m pso_payload.run -m experiment=quick``,
6 particles x 3 iterations) for classic and SAPSO on seeds 0 and 1, plus one job that fails (an
infeasible layout override), then builds one report from both sweep directories.
"""

from __future__ import annotations

import json
import math
import re
import warnings
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from pso_payload.report.core import stats as rs
from pso_payload.report.core.jobs import NEEDED, ReportInputError
from pso_payload.report.core.lines import unwrap_markdown
from pso_payload.report.core.style import GAINS
from pso_payload.report.core.tables import latex, markdown, sig
from pso_payload.report.paper import build as rp
from pso_payload.report.paper import text as rt
from pso_payload.report.paper.collect import Job
from pso_payload.report.paper.numbers import FLIGHT_STATUSES

RUN = [sys.executable, "-m", "pso_payload.run", "-m", "experiment=quick", "job.record=false", "job.progress=false"]
FIGS = tuple(f"{f}_{lay}" for lay in ("paper", "sparse")
             for f in ("fig3_convergence", "fig4_xy", "fig5_payload_error", "fig6_quad_error"))
TABLES = ("results", "layouts", "gains", "stats", "jobs", "not_used")


def _sweep(out: Path, *overrides: str, status: int = 0) -> None:
    proc = subprocess.run([*RUN, *overrides, f"hydra.sweep.dir={out}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == status, proc.stderr[-3000:]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    _sweep(root / "sweep", "variant=classic,sapso", "seed=0,1")
    _sweep(root / "sparse", "variant=classic,sapso", "seed=0,1", "layout=sparse")
    _sweep(root / "failed", "variant=classic", "seed=5", "layout.n_static=300", "layout.max_tries=3", status=1)
    (root / "sweep" / "killed_job" / ".hydra").mkdir(parents=True)  # a job that never wrote its summary
    return root


@pytest.fixture(scope="module")
def report(sweep):
    out = sweep / "reports" / "test"
    info = rp.build_report([sweep / "sweep", sweep / "sparse", sweep / "failed"], out)
    return out, info


def _summaries(root: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(root.rglob("summary.json"))]


def test_every_figure_and_table_file_exists(report):
    out, info = report
    assert sorted(info["figures"]) == sorted(FIGS)
    for stem in FIGS:
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
    for stem in TABLES:
        for ext in ("md", "csv", "tex"):
            assert (out / f"{stem}.{ext}").stat().st_size > 0, f"{stem}.{ext}"
        assert r"\begin{tabular}" in (out / f"{stem}.tex").read_text()
    assert not list(out.parent.glob(".tmp-*")), "temporary build directory left behind"


def test_table_values_equal_the_summaries(sweep, report):
    out, _ = report
    done = pd.DataFrame([s for d in ("sweep", "sparse") for s in _summaries(sweep / d) if s["complete"]])
    assert len(done) == 8 and set(done.layout) == {"paper", "sparse"}
    res = pd.read_csv(out / "results.csv").set_index(["layout", "variant"])
    gains = pd.read_csv(out / "gains.csv").set_index(["layout", "variant"])
    jobs = pd.read_csv(out / "jobs.csv")
    md = (out / "results.md").read_text()
    for key, g in done.groupby(["layout", "variant"]):
        assert res.loc[key, "J_median"] == pytest.approx(float(np.median(g["J"])), rel=1e-12)
        assert f"{np.median(g['J']):.1f}" in md
        assert res.loc[key, "n"] == len(g)
        for status in ("reached", "timeout", "collision", "diverged", "stuck", "swing"):  # counted separately
            assert res.loc[key, status] == int((g["status"] == status).sum()), status
        assert res.loc[key, list(FLIGHT_STATUSES)].sum() == len(g)
        k = pd.DataFrame(list(g["gains"]))
        for name in GAINS:
            assert gains.loc[key, f"{name}_mean"] == pytest.approx(k[name].mean(), rel=1e-12)
            assert gains.loc[key, f"{name}_std"] == pytest.approx(k[name].std(ddof=1), rel=1e-12)
    assert gains.loc[("paper", "sapso"), "k_my_paper"] == 0.0646 and gains.loc[("paper", "sapso"), "k_mz_paper"] == 0.065
    merged = jobs.merge(done[["layout", "variant", "seed", "J"]], on=["layout", "variant", "seed"], suffixes=("", "_s"))
    assert len(merged) == 8 and (merged["J"] == merged["J_s"]).all()  # the CSV round-trips full precision
    st = pd.read_csv(out / "stats.csv")
    assert set(st.family) == {"paper", "sparse", "all layouts"}
    pooled = st[(st.family == "all layouts") & (st.value == "J")].iloc[0]
    assert pooled.n == 4 and not pooled.tested and pooled.note == "n/a (n = 4)"  # 2 layouts x 2 seeds, paired


def test_failed_and_missing_jobs_are_listed(sweep, report):
    out, _ = report
    nu = pd.read_csv(out / "not_used.csv")
    failed = nu[nu.kind == "failed"]
    assert len(failed) == 1 and failed.iloc[0].seed == 5 and "random_layout" in failed.iloc[0].reason
    assert (nu.kind == "missing").sum() == 1 and nu[nu.kind == "missing"].iloc[0].path.endswith("killed_job")
    readme = unwrap_markdown((out / "README.md").read_text())
    assert "1 failed" in readme and "1 missing" in readme and "random_layout" in readme
    res = pd.read_csv(out / "results.csv").set_index(["layout", "variant"])
    assert res.loc[("paper", "classic"), "failed_or_missing_jobs"] == 1  # the failed job is counted, not dropped


def test_readme_shows_every_figure_and_table_and_the_code_version(sweep, report):
    out, _ = report
    readme = unwrap_markdown((out / "README.md").read_text())
    for stem in FIGS:
        assert f"]({stem}.png)" in readme and f"({stem}.pdf)" in readme
    for stem in TABLES:
        assert f"({stem}.csv)" in readme and f"({stem}.tex)" in readme
    commits = {s["git_commit"] for s in _summaries(sweep) if s["complete"]}
    prov = (out / "PROVENANCE.md").read_text()
    assert all(c in prov for c in commits) and "(PROVENANCE.md)" in readme
    walls = pd.read_csv(out / "provenance.csv")
    done = [s for s in _summaries(sweep) if s["complete"]]
    assert sorted(walls["wall_time_s"]) == pytest.approx(sorted(s["wall_time_s"] for s in done), rel=1e-12)
    for status in ("reached", "timeout", "collision", "diverged", "stuck", "swing"):
        assert status in (out / "results.md").read_text()  # each counted, and its meaning given
    assert "timeout = the horizon ended the flight before the payload settled" in readme
    assert not re.search(r"\bok\b|\bnan\b", readme, re.I)
    assert "not reproduced" in readme or "reproduced" in readme  # gain sentence generated
    assert "n/a (n = 2)" in readme  # two seeds: too few for a test, said so


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = k / n
    centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def test_gap_success_error_floor_pruning_and_clearance_equal_a_direct_computation(sweep, report):
    """Issue 8.5: the success rate and optimality gap (and the other new columns) from the files only."""
    out, _ = report
    done = pd.DataFrame([dict(s, dir=str(p.parent)) for d in ("sweep", "sparse") for p in sorted((sweep / d).rglob(
        "summary.json")) for s in [json.loads(p.read_text())] if s["complete"]])
    res = pd.read_csv(out / "results.csv").set_index(["layout", "variant"])
    lays = pd.read_csv(out / "layouts.csv").set_index("layout")
    for lay, g_lay in done.groupby("layout"):
        j_star = g_lay["objective"].min()
        best = g_lay.loc[g_lay["objective"].idxmin()]
        assert lays.loc[lay, "J_star"] == j_star and lays.loc[lay, "J_star_source"] == "runs"
        assert lays.loc[lay, "best_run_floor_share"] == best["floor_share"] and lays.loc[lay, "J_floor"] == best["J_floor"]
        assert lays.loc[lay, "floor_share_median"] == pytest.approx(np.median(g_lay["floor_share"]), rel=1e-12)
        for var, g in g_lay.groupby("variant"):
            r = res.loc[(lay, var)]
            gap = (g["objective"] - j_star) / j_star
            assert r.J_star == j_star and r.gap_median == pytest.approx(np.median(gap), rel=1e-12, abs=1e-15)
            k = int((g["objective"] <= j_star * 1.001).sum())
            assert r.successes == k and r.success_rate == k / len(g)
            assert (r.success_low, r.success_high) == pytest.approx(_wilson(k, len(g)), abs=1e-12)
            direct = (g["J"] - g["J_fine_step"]).abs() / g["J_fine_step"]
            np.testing.assert_allclose(direct, g["J_fine_step_rel_error"], rtol=1e-12)  # the column is what it says
            assert r.J_rel_error_median == pytest.approx(np.median(g["J_fine_step_rel_error"]), rel=1e-12)
            assert r.J_rel_error_max == g["J_fine_step_rel_error"].max()
            assert r.floor_share_median == pytest.approx(np.median(g["floor_share"]), rel=1e-12)
            assert r.floor_share_layout_best == best["floor_share"]
            assert r.pruned_evaluations == g["pruned_evaluations"].sum()
            assert r.pruned_share == pytest.approx(g["pruned_evaluations"].sum() / g["evaluations"].sum(), rel=1e-12)
            assert r.pruned_steps_share == pytest.approx(g["pruned_flight_steps"].sum() / g["flight_steps"].sum())
            conv = sum(int(pd.read_parquet(Path(d) / "convergence.parquet")["pruned"].sum()) for d in g["dir"])
            assert conv == r.pruned_evaluations  # the per-iteration counts agree with the summaries
            assert r.below_margin == int((g["min_clearance_m"] < g["collision_margin_m"]).sum())
            assert r.min_clearance_m_min == g["min_clearance_m"].min()
    readme = unwrap_markdown((out / "README.md").read_text())
    assert "the best J of any run in this report" in readme and "within 0.1 % of J*" in readme
    assert "**Pruning**" in readme and "**Speed floor.**" in readme and "**Power.** 2 seeds per variant" in readme
    summary = unwrap_markdown((out / "SUMMARY.md").read_text())
    assert len(summary.splitlines()) <= 30 and not re.search(r"\bnan\b", summary, re.I)
    for lay in ("paper", "sparse"):
        done = [s for s in _summaries(sweep) if s["complete"] and s["layout"] == lay]
        reached = sum(s.get("status_fine_step", s["status"]) == "reached" for s in done)  # the 1 ms status counts
        assert (f"**`{lay}`** (2 seeds x 2 variants): delivered (1 ms status reached): {reached} of "
                f"{len(done)}") in summary
        assert f"J* = {lays.loc[lay, 'J_star']:.1f} m s^2 (best run, no reference)" in summary
        assert ("(**none**: every J here" in summary.split(f"**`{lay}`**")[1].split("\n")[0]) == (reached == 0)
    st = pd.read_csv(out / "stats.csv")
    assert {"numerical_error", "within_error", "can_reach", "power_note"} <= set(st.columns)
    assert not st["can_reach"].any()  # two seeds can never reach significance: said per comparison
    assert "paper: 2 seeds per variant; sparse: 2 seeds per variant" in (out / "stats.md").read_text()


def test_a_reference_file_gives_j_star_and_a_run_that_beats_it_is_said(sweep, report, tmp_path):
    out, _ = report
    lays = pd.read_csv(out / "layouts.csv").set_index("layout")
    runs = lays["J_star"].to_dict()
    root = tmp_path / "reports"
    (root / "reference").mkdir(parents=True)
    f = root / "reference" / "best_known.json"
    f.write_text(json.dumps({"command": "test", "layouts": {"paper": {"J": 0.9 * runs["paper"], "variant": "de",
                                                                        "seed": 0}, "sparse": {"J": 1.1 * runs["sparse"]}}}))
    rp.build_report([sweep / "sweep", sweep / "sparse"], root / "paper")  # the default: reference/ next to the report
    got = pd.read_csv(root / "paper" / "layouts.csv").set_index("layout")
    assert got.loc["paper", "J_star"] == 0.9 * runs["paper"] and got.loc["paper", "J_star_source"] == "reference"
    assert got.loc["sparse", "J_star"] == runs["sparse"] and bool(got.loc["sparse", "run_beat_reference"])
    res = pd.read_csv(root / "paper" / "results.csv")
    assert (res[res.layout == "paper"].successes == 0).all()  # 10 % below every run: nothing within 0.1 %
    readme = unwrap_markdown((root / "paper" / "README.md").read_text())
    assert "**beat** the reference optimum in" in readme and "best_known.json" in readme
    assert "(reference)" in (root / "paper" / "SUMMARY.md").read_text()
    proc = subprocess.run([sys.executable, "-m", "pso_payload.report", str(sweep / "sweep"), "--out",
                           str(tmp_path / "cli"), "--best-known", str(tmp_path / "none.json")], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "none.json" in proc.stderr and not (tmp_path / "cli").exists()


RELATIVE = [Path("jobs/sweep"), Path("jobs/failed")]  # job paths in the report are relative to the working directory


@pytest.fixture(scope="module")
def relative_report(sweep, tmp_path_factory):
    """Copies of the sweep and the failed job under jobs/ and their report, built from the directory above them
    (the relative paths RELATIVE): (that directory, every file of the report). Read only: tests copy the jobs."""
    base = tmp_path_factory.mktemp("relative")
    for d in ("sweep", "failed"):
        shutil.copytree(sweep / d, base / "jobs" / d)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(base)
        rp.build_report(RELATIVE, base / "a")
    return base, _all_files(base / "a")


def test_the_report_never_reads_particle_fitness(relative_report, tmp_path, monkeypatch):
    """Pruned flights' J in particles.parquet are lower bounds: no number of the report may come from them."""
    base, a = relative_report
    src = tmp_path / "jobs"
    shutil.copytree(base / "jobs", src)
    monkeypatch.chdir(tmp_path)
    from pso_payload.pipeline.jobfiles import write_manifest

    for p in src.rglob("particles.parquet"):  # every fitness replaced (a consistent, resealed job)
        parts = pd.read_parquet(p)
        parts["fitness"] = -1e300
        parts["pruned"] = True
        parts.to_parquet(p)
        m = json.loads((p.parent / "manifest.json").read_text())
        write_manifest(p.parent, m["files"], m.get("config_hash"))
    rp.build_report(RELATIVE, tmp_path / "b")
    assert _all_files(tmp_path / "b") == a


def _copy(sweep: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(sweep / "sweep", dst)
    return dst


def _rewrite_summary(path: Path, s: dict) -> None:
    """Replace a job's summary.json and reseal its manifest (as a job that wrote it would)."""
    from pso_payload.pipeline.jobfiles import write_manifest

    path.write_text(json.dumps(s))
    if (path.parent / "manifest.json").exists():
        write_manifest(path.parent, json.loads((path.parent / "manifest.json").read_text())["files"], s.get("config_hash"))


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    for i in (len(data) // 4, len(data) // 2, 3 * len(data) // 4):  # three flipped bytes, same size
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_damaged_jobs_are_listed_not_used_and_the_report_goes_on(sweep, tmp_path):
    src = _copy(sweep, tmp_path)
    sparse = tmp_path / "sparse"
    shutil.copytree(sweep / "sparse", sparse)
    conv = src / "seed=1,variant=sapso" / "convergence.parquet"
    conv.write_bytes(conv.read_bytes()[: len(conv.read_bytes()) // 2])  # truncated
    many = src / "seed=0,variant=classic"  # several bad files: every one is named
    _flip(many / "trajectory.parquet")
    (many / "convergence.parquet").unlink()
    (many / "obstacles.parquet").write_bytes(b"")
    (src / "seed=0,variant=sapso" / "summary.json").write_text("[1, 2]")  # valid JSON, not an object
    killed = src / "seed=1,variant=classic"
    for f in ("manifest.json", "summary.json"):  # killed while being redone
        (killed / f).unlink()
    out = tmp_path / "rep"
    info = rp.build_report([src, sparse], out)
    assert info["jobs"] == 4  # the sparse ones; no damaged job is used
    jobs = pd.read_csv(out / "jobs.csv")
    assert set(jobs.layout) == {"sparse"}
    nu = pd.read_csv(out / "not_used.csv")
    row = {Path(p).name: r for p, r in zip(nu.path, nu.itertuples())}
    assert row["seed=1,variant=sapso"].kind == "corrupt" and "convergence.parquet" in row["seed=1,variant=sapso"].reason
    reason = row["seed=0,variant=classic"].reason
    for text in ("trajectory.parquet: SHA-256 differs", "convergence.parquet: missing", "obstacles.parquet: 0 bytes"):
        assert text in reason, reason
    bad = row["seed=0,variant=sapso"]
    assert bad.kind == "corrupt" and "not a JSON object" in bad.reason
    assert (bad.variant, bad.seed) == ("sapso", 0)  # from the job's .hydra/config.yaml
    k = nu[(nu.variant == "classic") & (nu.seed == 1)]
    assert len(k) == 1 and k.iloc[0].kind == "missing"  # the killed job: listed once, with its key
    csv = (out / "not_used.csv").read_text()
    assert ",classic,1," in csv and ".0," not in csv  # seeds print as integers
    assert "| 1 |" in (out / "not_used.md").read_text()


def test_jobs_of_one_cell_with_different_settings_are_refused(sweep, tmp_path):
    from pso_payload.pipeline.jobfiles import write_manifest

    src = _copy(sweep, tmp_path)

    def set_stop_hold(job: str, value: float) -> None:  # as if rerun with sim.stop_hold=value (resealed)
        d = src / job
        s = json.loads((d / "summary.json").read_text())
        s["config"]["sim"]["stop_hold"] = value
        (d / "summary.json").write_text(json.dumps(s))
        write_manifest(d, json.loads((d / "manifest.json").read_text())["files"], s["config_hash"])

    for job in ("seed=0,variant=classic", "seed=1,variant=classic"):
        set_stop_hold(job, 3.0)  # a whole cell at 3.0: allowed, and said in the budget line
    out = tmp_path / "rep"
    rp.build_report([src], out)
    readme = unwrap_markdown((out / "README.md").read_text())
    assert "settings that differ between cells:** sim.stop_hold: 3.0 (paper/classic); 2.0 (paper/sapso)" in readme
    (out / "marker").write_text("old report")
    set_stop_hold("seed=1,variant=classic", 2.0)  # now the classic cell pools 3.0 with 2.0: refused
    with pytest.raises(ReportInputError, match=r"classic: sim\.stop_hold = 3\.0 \(seed 0\), 2\.0 \(seed 1\)"):
        rp.build_report([src], out)
    assert (out / "marker").read_text() == "old report"  # atomic: the failed build changed nothing
    assert not list(tmp_path.glob(".tmp-*"))
    proc = subprocess.run([sys.executable, "-m", "pso_payload.report", str(src), "--out", str(tmp_path / "cli")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "sim.stop_hold" in proc.stderr and not (tmp_path / "cli").exists()


def test_job_in_the_sweep_definition_without_directory_is_missing(sweep, tmp_path):
    src = _copy(sweep, tmp_path)
    shutil.rmtree(src / "seed=0,variant=classic")
    shutil.rmtree(src / "killed_job")
    out = tmp_path / "rep"
    info = rp.build_report([src], out)
    nu = pd.read_csv(out / "not_used.csv")
    assert info["jobs"] == 3
    row = nu[(nu.kind == "missing") & (nu.variant == "classic") & (nu.seed == 0)]
    assert len(row) == 1 and "multirun.yaml" in row.iloc[0].reason


def test_different_obstacles_on_one_layout_are_flagged(sweep, tmp_path):
    src = _copy(sweep, tmp_path)
    path = src / "seed=0,variant=sapso" / "obstacles.parquet"
    obs = pd.read_parquet(path)
    obs["cx_m"] += 1.0
    obs.to_parquet(path)
    from pso_payload.pipeline.jobfiles import write_manifest

    files = json.loads((path.parent / "manifest.json").read_text())["files"]  # a consistent job, other obstacles
    write_manifest(path.parent, files, None)
    rp.build_report([src], tmp_path / "rep")
    assert "do not all have the same obstacles" in (tmp_path / "rep" / "README.md").read_text()


def test_rebuild_replaces_the_old_report(sweep, tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "stale.png").write_text("from an older report")
    rp.build_report([sweep / "sweep"], out)
    assert not (out / "stale.png").exists() and (out / "README.md").is_file()


def _all_files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_the_report_is_reproducible_byte_for_byte_apart_from_its_provenance(relative_report, tmp_path, monkeypatch):
    base, a = relative_report  # built earlier, in another directory, from the same job files at the same paths
    src = tmp_path / "jobs"
    shutil.copytree(base / "jobs", src)
    monkeypatch.chdir(tmp_path)
    rp.build_report(RELATIVE, tmp_path / "b")
    b = _all_files(tmp_path / "b")
    assert a == b  # same job files, same report: every file, the provenance block included
    for p in src.rglob("summary.json"):  # the same results again, from other code and with other wall times
        s = json.loads(p.read_text())
        s.update(wall_time_s=(s.get("wall_time_s") or 0) * 1.7 + 3.0, git_commit="f" * 40 + "-dirty")
        _rewrite_summary(p, s)
    rp.build_report(RELATIVE, tmp_path / "c")
    c = _all_files(tmp_path / "c")
    provenance = {"PROVENANCE.md", "provenance.csv"}
    assert set(a) == set(c) and provenance <= set(a)
    changed = sorted(name for name in a if a[name] != c[name])
    assert changed == sorted(provenance), changed
    assert "f" * 40 + "-dirty" in c["PROVENANCE.md"].decode()


def test_one_seed_per_variant_and_unknown_commits(sweep, tmp_path, monkeypatch):
    src = tmp_path / "one"
    for d in ("seed=0,variant=classic", "seed=0,variant=sapso"):
        shutil.copytree(sweep / "sweep" / d, src / d)
    for p in src.rglob("summary.json"):  # as written by a non-editable install without a recorded commit
        s = json.loads(p.read_text())
        s["git_commit"] = None
        _rewrite_summary(p, s)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # e.g. numpy's "All-NaN slice encountered"
        rp.build_report([src], tmp_path / "rep")
    text = (tmp_path / "rep" / "README.md").read_text() + (tmp_path / "rep" / "PROVENANCE.md").read_text()
    assert "at commit `unknown` (2 jobs)" in text and not re.search(r"\bnan\b", text, re.I)


def test_jobs_written_before_the_new_summary_keys_still_report(sweep, tmp_path):
    src = tmp_path / "old"
    shutil.copytree(sweep / "sweep", src)
    new_keys = ("version", "objective", "J_fine_step", "J_fine_step_rel_error", "fine_step_s", "J_time", "barrier_s",
                "J_floor", "floor_share", "flight_steps", "pruned_flight_steps", "pruned_evaluations",
                "collision_margin_m")  # a version-1 summary of a job written before these keys existed
    for p in src.rglob("summary.json"):
        s = json.loads(p.read_text())
        _rewrite_summary(p, {k: v for k, v in s.items() if k not in new_keys})
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        rp.build_report([src], tmp_path / "rep")
    readme = unwrap_markdown((tmp_path / "rep" / "README.md").read_text())
    assert "**Speed floor.** Not recorded by these jobs." in readme and "**Pruning.** Not recorded" in readme
    assert "final flights pass within 5 cm of an obstacle" in readme  # no margin recorded: the grazing count
    assert not re.search(r"\bnan\b", readme + (tmp_path / "rep" / "SUMMARY.md").read_text(), re.I)
    res = pd.read_csv(tmp_path / "rep" / "results.csv")
    done = [json.loads(p.read_text()) for p in src.rglob("summary.json")]
    assert res["J_star"].iloc[0] == min(s["J"] for s in done)  # J stands in for the objective


def test_fig3_claims_are_checked_one_by_one():
    fin = {"classic": 30.0, "tviw": 10.0, "sapso": 20.0}
    text = rt.fig3_claims(fin, ["classic", "tviw", "sapso"])
    assert text == ("classic PSO ends highest among the PSO variants (as the paper says); SAPSO does not end lowest "
                    "(PSO-TVIW does) (unlike the paper): one of the two claims holds on the medians (whether the seeds "
        "separate them: the paired tests)")
    assert rt.fig3_claims({"classic": 30.0, "tviw": 20.0, "sapso": 10.0}, ["classic", "tviw", "sapso"]).endswith(
        "both claims hold on the medians (whether the seeds separate them: the paired tests)")
    assert rt.fig3_claims({"classic": 5.0, "tviw": 20.0, "sapso": 10.0}, ["classic", "tviw", "sapso"]).endswith(
        "neither claim holds on the medians (whether the seeds separate them: the paired tests)")
    assert "matches" not in text


def test_significant_digits():
    assert [sig(x) for x in (0.000123456, 0.0, 0.012345, 12.345, 4567.8, float("nan"))] == [
        "0.000123", "0", "0.0123", "12.3", "4568", "–"]


# --------------------------------------------------------------------------- statistics


def test_holm_hand_computed():
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> running max 0.06
    np.testing.assert_allclose(rs.holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(rs.holm([0.5, 0.6]), [1.0, 1.0])  # capped at 1
    out = rs.holm([0.02, math.nan, 0.01])  # NaN (not tested) is not counted in m
    assert math.isnan(out[1]) and out[0] == pytest.approx(0.02) and out[2] == pytest.approx(0.02)


def test_rank_biserial_known_values():
    assert rs.rank_biserial([1.0, 2.0, 3.0, -0.5]) == pytest.approx(0.8)  # ranks 2+3+4 vs 1
    assert rs.rank_biserial([1.0, 2.0, -3.0]) == pytest.approx(0.0)
    assert rs.rank_biserial([-1.0, -2.0]) == -1.0
    assert math.isnan(rs.rank_biserial([0.0, 0.0]))


def test_identical_samples_are_not_significant():
    a = np.random.default_rng(1).normal(size=10)
    t = rs.paired_test(a, a.copy())
    assert t.tested and t.p == 1.0 and t.effect == 0.0 and t.median_diff == 0.0


def test_shifted_sample_is_significant_after_holm_and_noise_is_not():
    rng = np.random.default_rng(2)
    seeds = np.arange(12)
    base = rng.normal(100.0, 5.0, size=12)
    rows = [{"seed": s, "variant": "classic", "J": base[i] + 20 + rng.normal(0, 1)} for i, s in enumerate(seeds)]
    rows += [{"seed": s, "variant": "tviw", "J": base[i] + rng.normal(0, 1)} for i, s in enumerate(seeds)]
    rows += [{"seed": s, "variant": "sapso", "J": base[i] + rng.normal(0, 1)} for i, s in enumerate(seeds)]
    t = rs.compare_variants(pd.DataFrame(rows), "J", ["classic", "tviw", "sapso"], pair_on=("seed",))
    t = t.set_index(["a", "b"])
    np.testing.assert_allclose(t["p_holm"], rs.holm(t["p"]))
    for b in ("tviw", "sapso"):
        r = t.loc[("classic", b)]
        assert r.significant and r.p_holm < 0.01 and r.effect == 1.0 and r.a_lower == 0
        assert "classic higher than " + b in r.verdict
    noise = t.loc[("tviw", "sapso")]
    assert not noise.significant and "not significant" in noise.verdict
    a = pd.DataFrame(rows).pivot(index="seed", columns="variant", values="J")
    assert t.loc[("classic", "tviw"), "p"] == pytest.approx(sps.wilcoxon(a["classic"], a["tviw"]).pvalue)


def test_too_few_pairs_are_not_tested():
    t = rs.paired_test([1.0, 2.0, 3.0], [2.0, 3.0, 4.5])
    assert not t.tested and math.isnan(t.p) and t.note == "n/a (n = 3)" and t.effect == -1.0
    df = pd.DataFrame({"seed": [0, 1, 0, 1], "variant": ["a", "a", "b", "b"], "J": [1.0, 2.0, 3.0, 4.0]})
    row = rs.compare_variants(df, "J", ["a", "b"], pair_on=("seed",)).iloc[0]
    assert row.verdict.startswith("not tested: n/a (n = 2); cannot reach significance at n = 2") and not row.significant
    assert not row.can_reach and "2/2^2 = 0.5" in row.power_note


def test_table_writers_escape():
    df = pd.DataFrame({"a_b": ["x|y"], "c": ["1 ± 2 %"]})
    assert "x\\|y" in markdown(df)
    tex = latex(df, "cap_1", "t")
    assert r"a\_b" in tex and r"1 $\pm$ 2 \%" in tex and r"\caption{cap\_1}" in tex


def test_file_names_are_the_writers():
    from pso_payload.pipeline import jobdir as jd
    from pso_payload.sim.gains import GAIN_NAMES

    assert tuple(NEEDED) == (jd.CONVERGENCE, jd.TRAJECTORY, jd.OBSTACLES)
    assert GAINS == GAIN_NAMES


def test_thesetting_line_says_which_of_the_two_settings_the_jobs_ran(report, tmp_path):
    out, _ = report
    assert ("**Setting:** the delivery-first benchmark (a payload not delivered at the horizon is a failure, cost "
            "`delivery`, collision margin 0.5 m" in unwrap_markdown((out / "README.md").read_text()))
    assert "safety-aware benchmark (cost `safe`, collision margin 0.5 m" in rp.setting_line([Job(tmp_path, {
        "cost": "safe", "collision_margin_m": 0.5})])
    job = lambda cost, margin: Job(tmp_path, {"cost": cost, "collision_margin_m": margin})  # noqa: E731
    assert "the paper taken literally" in rp.setting_line([job("time", 0.0), job("time", 0.0)])
    assert "safety-aware benchmark (cost `time`, collision margin 0.3 m" in rp.setting_line([job("time", 0.3)])
    assert "do not share one setting" in rp.setting_line([job("safe", 0.5), job("time", 0.0)])
    assert "do not record their collision margin" in rp.setting_line([job("safe", None)])

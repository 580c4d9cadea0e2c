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

from pso_payload.report import build as rp
from pso_payload.report import stats as rs
from pso_payload.report import text as rt

RUN = [sys.executable, "-m", "pso_payload.run", "-m", "experiment=quick", "job.record=false", "job.progress=false"]
FIGS = tuple(f"{f}_{lay}" for lay in ("paper", "sparse")
             for f in ("fig3_convergence", "fig4_xy", "fig5_payload_error", "fig6_quad_error"))
TABLES = ("results", "gains", "stats", "jobs", "not_used")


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
        assert res.loc[key, list(rp.FLIGHT_STATUSES)].sum() == len(g)
        k = pd.DataFrame(list(g["gains"]))
        for name in rp.GAINS:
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
    readme = (out / "README.md").read_text()
    assert "1 failed" in readme and "1 missing" in readme and "random_layout" in readme
    res = pd.read_csv(out / "results.csv").set_index(["layout", "variant"])
    assert res.loc[("paper", "classic"), "failed_or_missing_jobs"] == 1  # the failed job is counted, not dropped


def test_readme_shows_every_figure_and_table_and_the_code_version(sweep, report):
    out, _ = report
    readme = (out / "README.md").read_text()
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
    assert "timeout = no failure, but the horizon" in readme
    assert not re.search(r"\bok\b|\bnan\b", readme, re.I)
    assert "not reproduced" in readme or "reproduced" in readme  # gain sentence generated
    assert "n/a (n = 2)" in readme  # two seeds: too few for a test, said so


def _copy(sweep: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(sweep / "sweep", dst)
    return dst


@pytest.mark.parametrize("name", ["convergence.parquet", "trajectory.parquet", "obstacles.parquet", "summary.json"])
def test_corrupted_file_is_an_error_naming_it_and_keeps_the_old_report(sweep, tmp_path, name):
    src = _copy(sweep, tmp_path)
    out = tmp_path / "rep"
    rp.build_report([src], out)
    (out / "marker").write_text("old report")
    bad = src / "seed=1,variant=sapso" / name
    bad.write_bytes(bad.read_bytes()[: len(bad.read_bytes()) // 2])
    with pytest.raises(rp.ReportInputError, match=str(bad).replace("[", r"\[")):
        rp.build_report([src], out)
    assert (out / "marker").read_text() == "old report"  # atomic: the failed build changed nothing
    assert not list(tmp_path.glob(".tmp-*"))
    proc = subprocess.run([sys.executable, "-m", "pso_payload.report", str(src), "--out", str(tmp_path / "cli")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and str(bad) in proc.stderr and not (tmp_path / "cli").exists()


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


def test_the_report_is_reproducible_byte_for_byte_apart_from_its_provenance(sweep, tmp_path, monkeypatch):
    src = tmp_path / "jobs"
    for d in ("sweep", "failed"):
        shutil.copytree(sweep / d, src / d)
    monkeypatch.chdir(tmp_path)  # job paths in the report are relative to the working directory
    rp.build_report([Path("jobs/sweep"), Path("jobs/failed")], tmp_path / "a")
    rp.build_report([Path("jobs/sweep"), Path("jobs/failed")], tmp_path / "b")
    a, b = _all_files(tmp_path / "a"), _all_files(tmp_path / "b")
    assert a == b  # same job files, same report: every file, the provenance block included
    for p in src.rglob("summary.json"):  # the same results again, from other code and with other wall times
        s = json.loads(p.read_text())
        s.update(wall_time_s=(s.get("wall_time_s") or 0) * 1.7 + 3.0, git_commit="f" * 40 + "-dirty")
        p.write_text(json.dumps(s))
    rp.build_report([Path("jobs/sweep"), Path("jobs/failed")], tmp_path / "c")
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
        p.write_text(json.dumps(s))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # e.g. numpy's "All-NaN slice encountered"
        rp.build_report([src], tmp_path / "rep")
    text = (tmp_path / "rep" / "README.md").read_text() + (tmp_path / "rep" / "PROVENANCE.md").read_text()
    assert "at commit `unknown` (2 jobs)" in text and not re.search(r"\bnan\b", text, re.I)


def test_fig3_claims_are_checked_one_by_one():
    fin = {"classic": 30.0, "tviw": 10.0, "sapso": 20.0}
    text = rt.fig3_claims(fin, ["classic", "tviw", "sapso"])
    assert text == ("classic PSO ends highest among the PSO variants (as the paper says); SAPSO does not end lowest "
                    "(PSO-TVIW does) (unlike the paper): one of the two claims holds")
    assert rt.fig3_claims({"classic": 30.0, "tviw": 20.0, "sapso": 10.0}, ["classic", "tviw", "sapso"]).endswith(
        "both claims hold")
    assert rt.fig3_claims({"classic": 5.0, "tviw": 20.0, "sapso": 10.0}, ["classic", "tviw", "sapso"]).endswith(
        "neither claim holds")
    assert "matches" not in text


def test_significant_digits():
    assert [rp.sig(x) for x in (0.000123456, 0.0, 0.012345, 12.345, 4567.8, float("nan"))] == [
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
    assert row.verdict == "not tested: n/a (n = 2)" and not row.significant


def test_table_writers_escape():
    df = pd.DataFrame({"a_b": ["x|y"], "c": ["1 ± 2 %"]})
    assert "x\\|y" in rp.markdown(df)
    tex = rp.latex(df, "cap_1", "t")
    assert r"a\_b" in tex and r"1 $\pm$ 2 \%" in tex and r"\caption{cap\_1}" in tex


def test_file_names_are_the_writers():
    from pso_payload.pipeline import tracking as tk

    assert (rp.SUMMARY, rp.CONVERGENCE, rp.TRAJECTORY, rp.OBSTACLES) == (tk.SUMMARY, tk.CONVERGENCE, tk.TRAJECTORY,
                                                                          tk.OBSTACLES)
    assert rp.GAINS == tk.GAIN_COLUMNS

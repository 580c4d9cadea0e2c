"""Generalisation report (issue 9 items 4 and 6): its numbers against the job files, the paired tests on synthetic
data with known answers, the generated README's direction, the not-used list (the study end to end:
tests/pipeline/test_studies.py)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sst

from pso_payload.pipeline import evaluate as ev
from pso_payload.pipeline import jobdir as jd
from pso_payload.pipeline import jobfiles as tk
from pso_payload.report.core.jobs import ReportInputError
from pso_payload.report.core.stats import holm, mcnemar_exact
from pso_payload.report.generalise import build as G
from pso_payload.report.generalise import numbers as GS
from pso_payload.report.generalise.collect import find_jobs
from pso_payload.sim.scenario_draws import HELD_OUT_BASE
from pso_payload.sim.gains import GAIN_NAMES

NOISE = {"distribution": "family", "train": 8, "aggregate": "cvar", "alpha": 0.75, "position_noise": 0.3,
         "attitude_noise": 0.05, "swing_noise": 0.1, "held_out": 100}


def write_job(root: Path, layout: str, variant: str, K: int, seed: int, tuned_coll, tuned_J, ref_coll=None,
              ref_J=None, evaluated: bool = True, commit: str = "abc1234") -> Path:
    """A synthetic complete job with its held-out evaluation (M = len(tuned_coll)), files as the pipeline writes them."""
    m = len(tuned_coll)
    ref_coll = np.zeros(m, bool) if ref_coll is None else np.asarray(ref_coll, bool)
    ref_J = np.full(m, 5e4) if ref_J is None else np.asarray(ref_J, float)
    d = root / f"layout={layout},scenario.train={K},seed={seed},variant={variant}"
    d.mkdir(parents=True)
    gains = {g: 0.1 + 0.01 * i + 0.001 * seed + 0.0001 * K for i, g in enumerate(GAIN_NAMES)}
    train_J = [1e4 + 100 * k + seed for k in range(K)]
    summary = {"variant": variant, "seed": seed, "layout": layout, "complete": True, "status": "reached",
               "gains": gains, "J": train_J[0], "objective": float(np.mean(sorted(train_J)[-2:])) if K > 1 else train_J[0],
               "train_scenarios": K, "config_hash": f"h{layout}{variant}{K}{seed}", "git_commit": commit,
               "package_version": "0.1.0", "particles": 50, "iterations": 100,
               "overrides": ["experiment=paper", "scenario=robust", f"scenario.train={K}", f"seed={seed}"]}
    if K > 1:
        summary.update(train_J=train_J, train_status=["reached"] * K, train_seeds=list(range(K)))
    tk.write_json(d / jd.SUMMARY, summary)
    tk.write_table(d / jd.CONVERGENCE, tk.table({"iteration": np.arange(1), "gbest": np.array([summary["objective"]])}))
    for name in (jd.TRAJECTORY, jd.PARTICLES, jd.OBSTACLES):  # not read by this report, but every job has them
        tk.write_table(d / name, tk.table({"t_s": np.zeros(1)}))
    tk.write_manifest(d, [jd.SUMMARY, *jd.OUTPUTS], summary["config_hash"])  # as the job writes it, last
    if not evaluated:
        return d
    seeds = HELD_OUT_BASE + np.arange(m)
    st = lambda c: np.where(np.asarray(c, bool), "collision", "reached")  # noqa: E731
    who = {"tuned": (np.asarray(tuned_J, float), st(tuned_coll)), "hand_set": (ref_J, st(ref_coll)),
           "paper_sapso": (ref_J * 2, st(ref_coll))}
    cols = {"scenario_seed": np.repeat(seeds, 3), "gains": np.tile(np.array(list(who), dtype=object), m)}
    cols["J"] = np.column_stack([who[w][0] for w in who]).reshape(-1)
    cols["min_clearance_m"] = np.where(np.column_stack([who[w][1] for w in who]).reshape(-1) == "collision", 0.4,
                                       0.8 + 0.001 * np.arange(3 * m))
    for c in ("settling_time_s", "max_swing_rad", "final_error_m", "t_end_s"):
        cols[c] = np.ones(3 * m)
    cols["status"] = np.column_stack([who[w][1] for w in who]).reshape(-1).astype(object)
    tk.write_table(d / ev.EVALUATION, tk.table(cols, {"job": d.name}, units=True))
    out = {"job": str(d), "variant": variant, "seed": seed, "layout": layout, "train_scenarios": K,
           "scenario": {**NOISE, "train": K}, "distribution": "family", "held_out": m,
           "held_out_seeds": [int(seeds[0]), int(seeds[-1])], "train_J": summary["objective"],
           "config_hash": summary["config_hash"], "tuned_gains": gains,
           "evaluation_sha256": hashlib.sha256((d / ev.EVALUATION).read_bytes()).hexdigest()}
    for w, (J, s) in who.items():
        out[w] = ev.statistics(J, s)
    tk.write_json(d / ev.EVALUATION_SUMMARY, out)
    return d


def coll(m: int, idx) -> np.ndarray:
    c = np.zeros(m, bool)
    c[list(idx)] = True
    return c


@pytest.fixture()
def robust_better(tmp_path):
    """Robust K = 8 collides in 2 of 100 scenarios per seed, per-scenario K = 1 in 30, with higher J; 3 seeds."""
    rng = np.random.default_rng(0)
    root = tmp_path / "sweep"
    for seed in range(3):
        base = rng.uniform(3e4, 6e4, 100)
        write_job(root, "paper", "classic", 8, seed, coll(100, [seed, 50 + seed]), base)
        write_job(root, "paper", "classic", 1, seed, coll(100, range(seed, seed + 30)), base * 1.3 + 1e3)
    return root


def test_table_numbers_equal_the_job_files(robust_better, tmp_path, monkeypatch):
    G.build_generalise_report([robust_better], tmp_path / "rep")
    table = pd.read_csv(tmp_path / "rep" / "generalisation.csv")
    flights = pd.concat([pd.read_parquet(p).assign(K=int(p.parent.name.split("scenario.train=")[1].split(",")[0]))
                         for p in sorted(robust_better.rglob(ev.EVALUATION))])
    for K in (1, 8):
        row = table[(table.K == K) & (table.variant == "classic")].iloc[0]
        t = flights[(flights.K == K) & (flights.gains == "tuned")]
        k, n = int((t.status == "collision").sum()), len(t)
        assert (row.flights, row.collisions) == (n, k) == (300, 6 if K == 8 else 90)
        assert row.collision_probability == k / n
        assert (row.collision_low, row.collision_high) == pytest.approx(ev.wilson(k, n), abs=0, rel=0)
        assert row.J_median == float(np.median(t.J)) and row.J_q75 == float(np.percentile(t.J, 75))
        assert row.successes == n - k and (row.success_low, row.success_high) == ev.wilson(n - k, n)
        assert row.seed_collision_min == row.seed_collision_max == (0.02 if K == 8 else 0.30)
    ref = table[table.variant == "hand-set gains"]
    assert len(ref) == 1 and ref.iloc[0].flights == 100 and ref.iloc[0].collisions == 0  # once per family
    # the intervals come from pipeline.evaluate.wilson (statistics() calls it)
    monkeypatch.setattr(ev, "wilson", lambda k, n, z=ev.Z95: (0.123, 0.456))
    jobs, _ = find_jobs([robust_better])
    patched = GS.summary_table(jobs)
    assert set(patched.collision_low) == {0.123} and set(patched.success_high) == {0.456}


def test_mcnemar_exact_known_values():
    p, pmin = mcnemar_exact(2, 10)
    assert p == pytest.approx(2 * (1 + 12 + 66) / 2 ** 12, rel=1e-12) and pmin == pytest.approx(2 / 2 ** 12)
    assert mcnemar_exact(0, 5) == (pytest.approx(0.0625), pytest.approx(0.0625))  # d = 5 can never reach 0.05
    assert mcnemar_exact(3, 3)[0] == pytest.approx(1.0) and mcnemar_exact(0, 0) == (1.0, 1.0)


def test_paired_comparison_on_known_discordant_pairs(tmp_path):
    root = tmp_path / "sweep"
    rng = np.random.default_rng(1)
    # seed 0: both collide in 0-4 (concordant), only robust in 5-6, only per-scenario in 10-15; seed 1: only per-scenario
    # in 20-23. Discordant: b = 2 (robust only), c = 10 (per-scenario only)
    J0, J1 = rng.uniform(1e4, 2e4, 40), rng.uniform(1e4, 2e4, 40)
    write_job(root, "static", "cmaes", 8, 0, coll(40, [0, 1, 2, 3, 4, 5, 6]), J0)
    write_job(root, "static", "cmaes", 1, 0, coll(40, [0, 1, 2, 3, 4, *range(10, 16)]), J0 + rng.normal(500, 300, 40))
    write_job(root, "static", "cmaes", 8, 1, coll(40, []), J1)
    write_job(root, "static", "cmaes", 1, 1, coll(40, range(20, 24)), J1 + rng.normal(500, 300, 40))
    jobs, not_used = find_jobs([root])
    assert len(jobs) == 4 and not not_used
    c = GS.comparisons(jobs).set_index("test")
    mc = c.loc["McNemar exact (collision)"]
    assert (mc.pairs, mc.seeds, mc.only_a, mc.only_b, mc.discordant) == (80, 2, 2, 10, 12)
    assert mc.p == pytest.approx(sst.binomtest(2, 12, 0.5).pvalue) and mc.p == pytest.approx(158 / 4096)
    wx = c.loc["Wilcoxon signed-rank (held-out J)"]
    jobs_by = {(j.K, j.seed): j for j in jobs}
    a = np.concatenate([jobs_by[(8, s)].rows("tuned").J for s in (0, 1)])
    b = np.concatenate([jobs_by[(1, s)].rows("tuned").J for s in (0, 1)])
    assert wx.p == pytest.approx(sst.wilcoxon(a, b).pvalue) and wx.only_a == int(np.sum(a < b))
    np.testing.assert_allclose(c.p_holm.to_numpy(), holm(c.p.to_numpy()))  # Holm over the family's two tests
    assert mc.verdict.startswith("robust (K = 8) collides less (significant") == (mc.p_holm < 0.05)
    # a per-scenario job on other held-out scenarios (different references) is not paired
    d = write_job(tmp_path / "other", "static", "cmaes", 1, 2, coll(40, []), J0, ref_J=np.full(40, 7e4))
    write_job(tmp_path / "other", "static", "cmaes", 8, 2, coll(40, []), J0)
    jobs2, _ = find_jobs([root, d.parent])
    c2 = GS.comparisons(jobs2)
    assert c2.pairs.max() == 80 and "seed 2: the two jobs' held-out scenarios differ" in c2.notes.iloc[0]


def test_too_few_discordant_pairs_say_so(tmp_path):
    root = tmp_path / "sweep"
    J = np.linspace(1e4, 2e4, 20)
    write_job(root, "paper", "classic", 8, 0, coll(20, []), J)
    write_job(root, "paper", "classic", 1, 0, coll(20, [1, 2, 3]), J + 1.0)
    mc = GS.comparisons(find_jobs([root])[0]).iloc[0]
    assert mc.discordant == 3 and not mc.can_reach
    assert "no outcome could reach p < 0.05 (smallest possible p = 0.25)" in mc.verdict
    assert "robust (K = 8) collides less in these data" in mc.verdict


def readme(root, out) -> str:
    G.build_generalise_report([root], out)
    return (out / "README.md").read_text()


def test_readme_states_the_direction_the_numbers_show(robust_better, tmp_path):
    text = readme(robust_better, tmp_path / "better")
    assert "collision probability: **yes**, significantly lower in all 1 comparison(s)" in text
    assert "held-out J: **yes**, significantly lower" in text
    assert "**robust (K = 8) collides less (significant, Holm p = " in text
    assert "2 % [1, 4] (6/300)" in text and "30 % [25, 35] (90/300)" in text  # intervals of the pooled flights
    assert "The tuning modes differ only in K" in text
    # robust no better: same collisions in random scenarios, J differing by noise only
    rng = np.random.default_rng(5)
    root = tmp_path / "same"
    for seed in range(3):
        base = rng.uniform(3e4, 6e4, 100)
        write_job(root, "paper", "classic", 8, seed, rng.random(100) < 0.1, base + rng.normal(0, 50, 100))
        write_job(root, "paper", "classic", 1, seed, rng.random(100) < 0.1, base + rng.normal(0, 50, 100))
    text = readme(root, tmp_path / "same-rep")
    c = pd.read_csv(tmp_path / "same-rep" / "comparisons.csv")
    assert not c.significant.any()
    assert "collision probability: **not detectably**" in text and "held-out J: **not detectably**" in text
    assert text.count("within noise") >= 2
    # robust worse
    root = tmp_path / "worse"
    for seed in range(3):
        base = rng.uniform(3e4, 6e4, 100)
        write_job(root, "paper", "classic", 1, seed, coll(100, [seed]), base)
        write_job(root, "paper", "classic", 8, seed, coll(100, range(40)), base * 1.5)
    text = readme(root, tmp_path / "worse-rep")
    assert "collision probability: **no, higher**" in text and "per-scenario (K = 1) collides less (significant" in text


def test_jobs_without_evaluation_are_listed_as_not_used(robust_better, tmp_path):
    root = robust_better
    write_job(root, "paper", "de", 8, 0, coll(100, []), np.ones(100), evaluated=False)
    stale = write_job(root, "paper", "sapso", 8, 0, coll(100, []), np.ones(100))
    (stale / ev.EVALUATION).write_bytes((stale / ev.EVALUATION).read_bytes() + b"x")  # not the table described
    other = write_job(root, "paper", "tviw", 8, 0, coll(100, []), np.ones(100))
    s = json.loads((other / jd.SUMMARY).read_text())
    s["config_hash"] = "changed"
    (other / jd.SUMMARY).write_text(json.dumps(s))
    tk.write_manifest(other, [jd.SUMMARY, *jd.OUTPUTS], "changed")  # a rerun job (new manifest) whose evaluation is stale
    damaged = write_job(root, "paper", "cmaes", 8, 0, coll(100, []), np.ones(100))
    (damaged / jd.SUMMARY).write_text((damaged / jd.SUMMARY).read_text().replace('"seed": 0', '"seed": 7'))
    failed = root / "failed"
    failed.mkdir()
    (failed / jd.SUMMARY).write_text(json.dumps({"variant": "classic", "seed": 9, "layout": "paper", "complete": False,
                                                "error": "ConfigError: boom"}))
    (root / "killed" / ".hydra").mkdir(parents=True)
    text = readme(root, tmp_path / "rep")
    nu = pd.read_csv(tmp_path / "rep" / "not_used.csv")
    assert len(nu) == 6 and set(nu.kind) == {"not evaluated", "failed", "missing", "corrupt"}
    assert "no summary.json" in nu[nu.kind == "missing"].reason.iloc[0]
    nu = nu[nu.kind != "missing"]
    why = dict(zip(nu.variant, nu.reason))
    assert "no held-out evaluation" in why["de"] and "SHA-256" in why["sapso"] and "config hash" in why["tviw"]
    assert "boom" in why["classic"] and "summary.json" in why["cmaes"]  # the damaged file named
    assert "6 jobs used, 6 not used" in text and "no held-out evaluation (evaluation.json and evaluation.parquet" in text
    assert len(pd.read_csv(tmp_path / "rep" / "jobs.csv")) == 6
    assert (tmp_path / "rep" / "generalise.png").stat().st_size > 0 and (tmp_path / "rep" / "generalise.pdf").is_file()
    only = tmp_path / "only"
    write_job(only, "paper", "classic", 1, 0, coll(4, []), np.ones(4), evaluated=False)
    with pytest.raises(ReportInputError, match="no complete job with a held-out evaluation"):
        G.build_generalise_report([only], tmp_path / "none")
    assert not (tmp_path / "none").exists()


def test_provenance_block_is_last_and_names_the_commits(robust_better, tmp_path):
    write_job(robust_better, "paper", "cmaes", 8, 0, coll(100, []), np.ones(100), commit="def5678-dirty")
    text = readme(robust_better, tmp_path / "rep")
    head, prov = text.split("\n---\n\n## Provenance\n", 1)
    assert "`abc1234` (6)" in prov and "`def5678-dirty` (1)" in prov and "**(mixed code versions)**" in prov
    assert "50 x 100 (7 jobs)" in prov and "`experiment=paper scenario=robust` (7)" in prov
    assert "abc1234" not in head

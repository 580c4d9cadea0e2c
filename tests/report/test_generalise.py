"""Generalisation report (issue 9 items 4 and 6, issue 25 item 5, issue 23 item 3): its numbers against the job
files, the per-seed tests (the seed is the unit; pooled flights are description) on synthetic data with known
answers, the 1 ms status counted where present, Findings first, the 300-character rule, the not-used list (the
study end to end: tests/pipeline/test_studies.py)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import evaluate as ev
from pso_payload.pipeline import jobdir as jd
from pso_payload.pipeline import jobfiles as tk
from pso_payload.report.core.jobs import ReportInputError
from pso_payload.report.core.stats import holm, mcnemar_exact, wilson
from pso_payload.report.generalise import build as G
from pso_payload.report.generalise import numbers as GS
from pso_payload.report.generalise.collect import find_jobs
from pso_payload.sim.scenario_draws import HELD_OUT_BASE
from pso_payload.sim.gains import GAIN_NAMES

NOISE = {"distribution": "family", "train": 8, "aggregate": "cvar", "alpha": 0.75, "position_noise": 0.3,
         "attitude_noise": 0.05, "swing_noise": 0.1, "held_out": 100}


def write_job(root: Path, layout: str, variant: str, K: int, seed: int, tuned_coll, tuned_J, ref_coll=None,
              ref_J=None, evaluated: bool = True, commit: str = "abc1234", tuned_status=None, fine_status=None,
              ref_status=None, train_status=None, objective=None, planner=None, plant_status=None) -> Path:
    """A synthetic complete job with its held-out evaluation (M = len(tuned_coll)), files as the pipeline writes them.
    ``tuned_status`` / ``ref_status``: statuses instead of collision-or-reached; ``fine_status``: a
    ``status_fine_step`` column (tuned flights; the references keep their status); ``plant_status``: likewise a
    ``status_fine_plant`` column (only the plant at 1 ms); ``planner``: the resolved
    ``config.planner`` written into the summary (none: the paper's leader)."""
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
    if objective is not None:
        summary["objective"] = float(objective)
    if planner is not None:
        summary["config"] = {"planner": planner}
    if K > 1:
        summary.update(train_J=train_J, train_status=list(train_status or ["reached"] * K), train_seeds=list(range(K)))
    tk.write_json(d / jd.SUMMARY, summary)
    tk.write_table(d / jd.CONVERGENCE, tk.table({"iteration": np.arange(1), "gbest": np.array([summary["objective"]])}))
    for name in (jd.TRAJECTORY, jd.PARTICLES, jd.OBSTACLES):  # not read by this report, but every job has them
        tk.write_table(d / name, tk.table({"t_s": np.zeros(1)}))
    tk.write_manifest(d, [jd.SUMMARY, *jd.OUTPUTS], summary["config_hash"])  # as the job writes it, last
    if not evaluated:
        return d
    seeds = HELD_OUT_BASE + np.arange(m)
    st = lambda c: np.where(np.asarray(c, bool), "collision", "reached")  # noqa: E731
    tuned_st = st(tuned_coll) if tuned_status is None else np.asarray(tuned_status, object)
    ref_st = st(ref_coll) if ref_status is None else np.asarray(ref_status, object)
    who = {"tuned": (np.asarray(tuned_J, float), tuned_st), "hand_set": (ref_J, ref_st),
           "paper_sapso": (ref_J * 2, ref_st)}
    cols = {"scenario_seed": np.repeat(seeds, 3), "gains": np.tile(np.array(list(who), dtype=object), m)}
    cols["J"] = np.column_stack([who[w][0] for w in who]).reshape(-1)
    cols["min_clearance_m"] = np.where(np.column_stack([who[w][1] for w in who]).reshape(-1) == "collision", 0.4,
                                       0.8 + 0.001 * np.arange(3 * m))
    for c in ("settling_time_s", "max_swing_rad", "final_error_m", "t_end_s"):
        cols[c] = np.ones(3 * m)
    cols["status"] = np.column_stack([who[w][1] for w in who]).reshape(-1).astype(object)
    if fine_status is not None:
        cols["status_fine_step"] = np.column_stack([np.asarray(fine_status, object), ref_st, ref_st]).reshape(-1)
    if plant_status is not None:
        cols["status_fine_plant"] = np.column_stack([np.asarray(plant_status, object), ref_st, ref_st]).reshape(-1)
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


def statuses(m: int, collide=(), short=()) -> np.ndarray:
    """M statuses: ``collision`` at ``collide``, ``timeout`` (left short: not delivered) at ``short``, else reached."""
    s = np.full(m, "reached", dtype=object)
    s[list(short)] = "timeout"
    s[list(collide)] = "collision"
    return s


SEEDS = 10


def write_ten_seeds(root: Path) -> Path:
    """10 seeds per mode on `paper`, M = 50. Robust (K = 8): seed s collides in 1 + s % 2 scenarios, times out in 2;
    per-scenario (K = 1): collides in 10 + s, times out in 5; hand-set gains: collide in 2, time out in 40."""
    rng = np.random.default_rng(3)
    m = 50
    hand = statuses(m, collide=[0, 1], short=range(10, 50))
    for seed in range(SEEDS):
        base = rng.uniform(3e4, 6e4, m)
        write_job(root, "paper", "classic", 8, seed, coll(m, []), base, ref_status=hand,
                  tuned_status=statuses(m, collide=range(1 + seed % 2), short=[40, 41]))
        write_job(root, "paper", "classic", 1, seed, coll(m, []), base * 1.3 + 1e3, ref_status=hand,
                  tuned_status=statuses(m, collide=range(5, 15 + seed), short=range(30, 35)))
    return root


@pytest.fixture()
def ten_seeds(tmp_path):
    """The ten-seed jobs (:func:`write_ten_seeds`) of one test, which may add jobs to them."""
    return write_ten_seeds(tmp_path / "sweep")


@pytest.fixture(scope="module")
def ten_seeds_report(tmp_path_factory):
    """The ten-seed jobs and their report, built once for the tests that only read both: (jobs, report, README)."""
    base = tmp_path_factory.mktemp("ten_seeds")
    root = write_ten_seeds(base / "sweep")
    return root, base / "rep", readme(root, base / "rep")


def per_seed(root: Path, K: int, what: str) -> np.ndarray:
    """Per-seed rate of ``what`` (a status) of the tuned flights of the K jobs, read from the files, by seed."""
    out = {}
    for p in root.rglob(ev.EVALUATION):
        if f"scenario.train={K}," in p.parent.name:
            t = pd.read_parquet(p)
            t = t[t.gains == "tuned"]
            st = t.status_fine_step if "status_fine_step" in t else t.status
            out[int(p.parent.name.split("seed=")[1].split(",")[0])] = float(np.mean(st == what))
    return np.array([out[s] for s in sorted(out)])


def test_table_numbers_equal_the_job_files(ten_seeds_report):
    ten_seeds, rep, _ = ten_seeds_report
    table = pd.read_csv(rep / "generalisation.csv")
    flights = pd.concat([pd.read_parquet(p).assign(K=int(p.parent.name.split("scenario.train=")[1].split(",")[0]))
                         for p in sorted(ten_seeds.rglob(ev.EVALUATION))])
    for K in (1, 8):
        row = table[(table.K == K) & (table.variant == "classic")].iloc[0]
        t = flights[(flights.K == K) & (flights.gains == "tuned")]
        k, d, n = int((t.status == "collision").sum()), int((t.status == "reached").sum()), len(t)
        assert (row.flights, row.collisions) == (n, k) and n == 500
        assert row.collision_rate == k / n and row.delivered == d and row.delivery_rate == d / n
        assert (row.collision_low, row.collision_high) == wilson(k, n)  # core.stats.wilson: the one implementation
        assert (row.delivery_low, row.delivery_high) == wilson(d, n)
        assert row.J_median == float(np.median(t.J)) and row.J_q75 == float(np.percentile(t.J, 75))
        rates = per_seed(ten_seeds, K, "collision")
        assert (row.seed_collision_median, row.seed_collision_min, row.seed_collision_max) == \
            (float(np.median(rates)), rates.min(), rates.max())
    ref = table[table.variant == "hand-set gains"]
    assert len(ref) == 1 and ref.iloc[0].flights == 50 and ref.iloc[0].delivered == 8  # once per family
    seeds = pd.read_csv(rep / "seeds.csv")
    assert len(seeds) == 2 * SEEDS and set(seeds.hand_set_delivery_rate) == {8 / 50}
    np.testing.assert_array_equal(seeds[seeds.K == 8].sort_values("seed").delivery_rate,
                                  per_seed(ten_seeds, 8, "reached"))


def test_the_seed_is_the_unit_of_the_headline_test(ten_seeds_report):
    """The headline p is the exact Wilcoxon test on the 10 per-seed rates (p >= 2/2^10), Holm over the family; the
    pooled scenario-level McNemar p (1000 pairs treated as independent: about 1e-60) appears nowhere."""
    ten_seeds, rep, text = ten_seeds_report
    c = pd.read_csv(rep / "comparisons.csv")
    # robust collides in 2 of 50 on half the seeds, as the hand-set gains do: 5 of 10 seeds differ, no test
    assert len(c) == 6 and set(c.seeds) == {SEEDS} and set(c.family_tests) == {5} and c.tested.sum() == 5
    for measure, status in (("delivery", "reached"), ("collision", "collision")):
        a, b = per_seed(ten_seeds, 8, status), per_seed(ten_seeds, 1, status)
        row = c[(c.measure == measure) & (c.K_a == 8) & (c.K_b == 1)].iloc[0]
        assert (np.sign(a - b) == (1 if measure == "delivery" else -1)).all()  # every seed the same way:
        assert row.p == pytest.approx(2 / 2 ** SEEDS)  # the smallest p 10 seeds allow, whatever the 500 flights say
        assert row.method == "exact permutation (tied |d|) on 10 non-zero of 10"  # rates of 50 flights tie
    np.testing.assert_allclose(c.p_holm, holm(c.p))
    assert c.p_holm.min() >= 2 / 2 ** SEEDS
    # the same data pooled over 10 seeds x 50 scenarios, as the former report tested them
    pool = pd.read_csv(rep / "pooled.csv").iloc[0]
    p_pooled = mcnemar_exact(int(pool.collision_only_a), int(pool.collision_only_b))[0]
    assert p_pooled < 1e-20 and f"{p_pooled:.3g}" not in text and "p_holm" not in pool.index
    findings = text.split("## Findings\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert findings[0].startswith("The tuning seed is the unit: 10 seeds per tuning mode")
    dl = next(x for x in findings if x.startswith("Delivery on `paper`"))
    hp = c[(c.measure == "delivery") & (c.K_a == 8) & (c.K_b == 1)].p_holm.iloc[0]
    assert f"robust (K = 8) delivers more than per-scenario (K = 1), Holm p = {hp:.3g}" in dl
    col = next(x for x in findings if x.startswith("Collision on `paper`"))
    assert "robust (K = 8) collides less than per-scenario (K = 1)" in col
    assert "robust (K = 8) vs hand-set gains not tested (5 of 10 seeds differ)" in col
    assert "robust (K = 8) delivers more than hand-set gains" in dl  # 0.93 per seed against 0.16
    rates = next(x for x in findings if "held-out rate per seed" in x)
    # robust: 46 or 47 of 50 delivered; per-scenario: 35 - seed; hand-set gains: 8 of 50
    assert "delivery robust (K = 8) 93 % [92–94], per-scenario (K = 1) 61 % [52–70], hand-set gains 16 %" in rates
    assert "collision robust (K = 8) 3 % [2–4], per-scenario (K = 1) 29 % [20–38], hand-set gains 4 %." in rates
    # the Answer states delivery and collision per mode, next to the hand-set gains
    answer = text.split("## Answer\n", 1)[1].split("## Pooled", 1)[0]
    assert "* `paper`, classic PSO, robust (K = 8): delivered per seed 93 % [92–94] (10 seeds), pooled 93 % " in answer
    assert "* `paper`, hand-set gains: delivered 16 % [8, 29] (8/50), collision 4 % [1, 13] (2/50)" in answer
    assert "## Pooled over seeds and scenarios (description, no test)" in text


def test_findings_come_first_and_no_generated_line_is_longer_than_300(ten_seeds_report, tmp_path):
    text = ten_seeds_report[2]
    assert text.split("\n\n")[1] == "## Findings"
    findings = text.split("## Findings\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert 1 <= len(findings) <= 10
    long = [x for x in text.splitlines() if len(x) > 300 and not x.startswith("|")]
    assert not long, long
    # many families and variants: still at most ten, the last one pointing on
    rng = np.random.default_rng(0)
    root = tmp_path / "many"
    for lay in ("paper", "static", "dense"):
        for var in ("classic", "cmaes"):
            for seed in range(6):
                for K in (1, 8):
                    write_job(root, lay, var, K, seed, rng.random(30) < 0.2, rng.uniform(1e4, 2e4, 30))
    text = readme(root, tmp_path / "many-rep")
    findings = text.split("## Findings\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert len(findings) == 10 and findings[-1].startswith("Further families and variants")
    assert not [x for x in text.splitlines() if len(x) > 300 and not x.startswith("|")]


def test_the_1ms_status_is_counted_where_present(tmp_path):
    """A flight reached at 10 ms that collides at 1 ms counts as a collision; without the column, status counts."""
    m = 20
    root = tmp_path / "fine"
    for seed in range(6):
        write_job(root, "paper", "classic", 8, seed, coll(m, []), np.ones(m), fine_status=statuses(m, collide=[0, 1]))
    old = tmp_path / "old"
    for seed in range(6):
        write_job(old, "paper", "classic", 8, seed, coll(m, []), np.ones(m))
    new_t = GS.summary_table(find_jobs([root])[0]).iloc[0]
    old_t = GS.summary_table(find_jobs([old])[0]).iloc[0]
    assert (new_t.collisions, new_t.delivered) == (12, 108) and (old_t.collisions, old_t.delivered) == (0, 120)
    text = readme(root, tmp_path / "rep")
    assert "counted with the 1 ms status (`status_fine_step`) in 6 of 6 jobs." in text
    assert "in 0 of 6 jobs, with the 10 ms `status` in the others" in readme(old, tmp_path / "rep-old")


def test_the_1ms_status_changes_are_split_into_integration_and_sampling(tmp_path):
    """The report counts the held-out flights whose status changes at 1 ms and, where the evaluation re-flew them
    with only the plant at 1 ms, how many of those change there too (the rest: the controllers' sampling)."""
    m = 20
    root = tmp_path / "split"
    for seed in range(6):  # tuned: flights 0, 1 collide at 1 ms; with the plant alone only flight 0 (and 5, unchanged)
        write_job(root, "paper", "classic", 8, seed, coll(m, []), np.ones(m), fine_status=statuses(m, collide=[0, 1]),
                  plant_status=statuses(m, collide=[0], short=[5]))
    text = readme(root, tmp_path / "rep")
    n = 6 * 3 * m  # every job's 3 gain vectors x M scenarios
    assert (f"Of the {n} held-out flights flown again at dt = 1 ms, 12 (3.3 %) end with another status there than at "
            "the jobs' dt") in text
    assert f"with only the plant at 1 ms (the controllers at the jobs' dt) 12 of the {n} flights that recorded it " \
           "do, 6 of the 12 changed ones among them: the other 6 change with the controllers' sampling" in text
    old = tmp_path / "old"
    for seed in range(6):
        write_job(old, "paper", "classic", 8, seed, coll(m, []), np.ones(m), fine_status=statuses(m, collide=[3]))
    text = readme(old, tmp_path / "rep-old")
    assert "6 (1.7 %) end with another status" in text and "only the plant at 1 ms: not recorded" in text


def test_power_notes_follow_holm_on_six_seeds(tmp_path):
    """6 seeds, robust always better: each raw p = 2/2^6 = 0.03125 < 0.05, but Holm over the family's 6 tests can
    never go below 6 x 0.03125: the verdict says not separated and the note names Holm's threshold, 0.05/6."""
    m = 30
    root = tmp_path / "six"
    for seed in range(6):
        write_job(root, "paper", "classic", 8, seed, coll(m, []), np.ones(m), ref_status=statuses(m, short=range(m)),
                  tuned_status=statuses(m, collide=[seed % 3], short=[29]))
        write_job(root, "paper", "classic", 1, seed, coll(m, []), np.ones(m), ref_status=statuses(m, short=range(m)),
                  tuned_status=statuses(m, collide=range(5 + seed), short=[29]))
    c = GS.seed_tests(find_jobs([root])[0])
    row = c[(c.measure == "collision") & (c.K_b == 1)].iloc[0]
    assert row.p == pytest.approx(0.03125) and row.p_holm >= 0.05 and not row.significant and not row.can_reach
    assert "not below 0.05/6 = 0.00833" in row.power_note and "Holm over 6 comparisons" in row.power_note
    assert row.verdict.startswith("not separated: robust (K = 8) collides less in these data, Holm p = ")


def test_too_few_seeds_say_so(tmp_path):
    root = tmp_path / "sweep"
    J = np.linspace(1e4, 2e4, 20)
    for seed in range(3):
        write_job(root, "paper", "classic", 8, seed, coll(20, []), J)
        write_job(root, "paper", "classic", 1, seed, coll(20, [1, 2, 3]), J + 1.0)
    c = GS.seed_tests(find_jobs([root])[0])
    row = c[(c.measure == "collision") & (c.K_b == 1)].iloc[0]
    assert row.seeds == 3 and not row.tested and not row.can_reach
    assert row.verdict == "not tested: only 3 of 3 seeds differ (6 needed); robust (K = 8) collides less in these data"
    assert "cannot reach significance at n = 3" in row.power_note
    same = c[(c.measure == "collision") & (c.K_a == 8) & (c.K_b == 0)].iloc[0]
    assert same.verdict == "no difference: the same rate on every one of 3 seeds"


def test_pooled_counts_and_unpaired_seeds(tmp_path):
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
    pool = GS.pooled(jobs).iloc[0]
    assert (pool.pairs, pool.seeds, pool.collision_only_a, pool.collision_only_b) == (80, 2, 2, 10)
    assert (pool.delivery_only_a, pool.delivery_only_b) == (10, 2)
    # a per-scenario job on other held-out scenarios (different references) is not paired
    d = write_job(tmp_path / "other", "static", "cmaes", 1, 2, coll(40, []), J0, ref_J=np.full(40, 7e4))
    write_job(tmp_path / "other", "static", "cmaes", 8, 2, coll(40, []), J0)
    jobs2, _ = find_jobs([root, d.parent])
    c2 = GS.seed_tests(jobs2)
    row = c2[c2.K_b == 1].iloc[0]
    assert row.seeds == 2 and "seed 2: the two jobs' held-out scenarios differ" in row.notes
    assert set(c2[c2.K_b == 0].seeds) == {3}  # against the hand-set gains every seed counts (its own scenarios)


def test_mcnemar_exact_known_values():
    p, pmin = mcnemar_exact(2, 10)
    assert p == pytest.approx(2 * (1 + 12 + 66) / 2 ** 12, rel=1e-12) and pmin == pytest.approx(2 / 2 ** 12)
    assert mcnemar_exact(0, 5) == (pytest.approx(0.0625), pytest.approx(0.0625))  # d = 5 can never reach 0.05
    assert mcnemar_exact(3, 3)[0] == pytest.approx(1.0) and mcnemar_exact(0, 0) == (1.0, 1.0)


def readme(root, out) -> str:
    G.build_generalise_report([root], out)
    return (out / "README.md").read_text()


def test_readme_states_the_direction_the_numbers_show(tmp_path):
    rng = np.random.default_rng(5)
    root = tmp_path / "same"  # robust no better: the same collision chance, J differing by noise only
    for seed in range(SEEDS):
        base = rng.uniform(3e4, 6e4, 100)
        write_job(root, "paper", "classic", 8, seed, rng.random(100) < 0.1, base + rng.normal(0, 50, 100))
        write_job(root, "paper", "classic", 1, seed, rng.random(100) < 0.1, base + rng.normal(0, 50, 100))
    text = readme(root, tmp_path / "same-rep")
    c = pd.read_csv(tmp_path / "same-rep" / "comparisons.csv")
    modes = c[c.K_b == 1]
    assert not modes.significant.any() and set(modes.direction) == {"not separated"}
    assert "robust (K = 8) vs per-scenario (K = 1) not separated, Holm p = " in text
    root = tmp_path / "worse"
    for seed in range(SEEDS):
        base = rng.uniform(3e4, 6e4, 100)
        write_job(root, "paper", "classic", 1, seed, coll(100, [seed]), base)
        write_job(root, "paper", "classic", 8, seed, coll(100, range(40 + seed)), base * 1.5)
    text = readme(root, tmp_path / "worse-rep")
    assert "robust (K = 8) collides more than per-scenario (K = 1), Holm p = " in text
    assert "robust (K = 8) delivers less than per-scenario (K = 1), Holm p = " in text


def test_jobs_without_evaluation_are_listed_as_not_used(ten_seeds, tmp_path):
    root = ten_seeds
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
    assert "20 jobs used, 6 not used" in text and "no held-out evaluation (evaluation.json and evaluation.parquet" in text
    assert len(pd.read_csv(tmp_path / "rep" / "jobs.csv")) == 20
    assert (tmp_path / "rep" / "generalise.png").stat().st_size > 0 and (tmp_path / "rep" / "generalise.pdf").is_file()
    only = tmp_path / "only"
    write_job(only, "paper", "classic", 1, 0, coll(4, []), np.ones(4), evaluated=False)
    with pytest.raises(ReportInputError, match="no complete job with a held-out evaluation"):
        G.build_generalise_report([only], tmp_path / "none")
    assert not (tmp_path / "none").exists()


def test_provenance_block_is_last_and_names_the_commits(ten_seeds, tmp_path):
    d = write_job(ten_seeds, "paper", "cmaes", 8, 0, coll(50, []), np.ones(50), commit="def5678-dirty")
    s = json.loads((d / ev.EVALUATION_SUMMARY).read_text())
    tk.write_json(d / ev.EVALUATION_SUMMARY, {**s, "evaluation_commit": "fff0000"})  # re-flown by other code
    text = readme(ten_seeds, tmp_path / "rep")
    head, prov = text.split("\n---\n\n## Provenance\n", 1)
    assert "`abc1234` (20)" in prov and "`def5678-dirty` (1)" in prov and "**(mixed code versions)**" in prov
    flown = next(x for x in prov.splitlines() if x.startswith("* held-out evaluations flown by commit(s): "))
    assert "`not recorded` (20)" in flown and "`fff0000` (1)" in flown
    assert "50 x 100 (21 jobs)" in prov and "`experiment=paper scenario=robust` (21)" in prov
    assert "abc1234" not in head


def _target_line(text: str) -> str:
    lines = [x for x in text.split("## Findings\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
             if x.startswith("Issue 19's target")]
    assert len(lines) == 1, lines
    return lines[0]


def test_issue_19_target_met_is_said_with_its_numbers(ten_seeds, tmp_path):
    """ten_seeds: robust delivers 92-94 % per seed (median 93 %), collides 2-4 % (median 3 %), significantly more
    deliveries than per-scenario tuning (52-70 %) and the hand-set gains (16 %): met, on 10 of 10 seeds."""
    line = _target_line(readme(ten_seeds, tmp_path / "rep"))
    assert line.startswith("Issue 19's target on `paper`, classic PSO robust (K = 8): met: per-seed median delivery "
                           "93 % (>= 80 %: yes), collision 3 % (<= 5 %: yes)")
    assert "per-scenario tuning: yes, than the hand-set gains: yes" in line and "10 of 10 seeds" in line
    t = GS.target_rows(pd.read_csv(tmp_path / "rep" / "seeds.csv"), pd.read_csv(tmp_path / "rep" / "comparisons.csv"))
    r = t.iloc[0]
    assert (r.K, r.seeds, r.seeds_meeting, bool(r.met)) == (8, SEEDS, SEEDS, True)
    assert r.delivery_median == float(np.median(per_seed(ten_seeds, 8, "reached")))
    assert r.collision_median == float(np.median(per_seed(ten_seeds, 8, "collision")))


def test_issue_19_target_missed_names_each_part(tmp_path):
    """Robust tuning that times out in 15 of 50 and collides in 3-4 (62-64 % delivered, 6-8 % collide): missed on both rates;
    it still delivers more than the hand-set gains; against per-scenario tuning (the same delivery) not separated."""
    root = tmp_path / "sweep"
    m = 50
    hand = statuses(m, collide=[0, 1], short=range(10, 50))
    for seed in range(SEEDS):
        base = np.linspace(3e4, 6e4, m)
        write_job(root, "static", "classic", 8, seed, coll(m, []), base, ref_status=hand,
                  tuned_status=statuses(m, collide=range(3 + seed % 2), short=range(20, 35)))
        write_job(root, "static", "classic", 1, seed, coll(m, []), base, ref_status=hand,
                  tuned_status=statuses(m, collide=range(3 + (seed + 1) % 2), short=range(20, 35)))
    line = _target_line(readme(root, tmp_path / "rep"))
    assert line.startswith("Issue 19's target on `static`, classic PSO robust (K = 8): missed: per-seed median "
                           "delivery 63 % (>= 80 %: no), collision 7 % (<= 5 %: no)"), line
    assert "per-scenario tuning: not separated, than the hand-set gains: yes" in line and "0 of 10 seeds" in line


def test_tradeoff_figure_and_delivery_times(ten_seeds, tmp_path):
    G.build_generalise_report([ten_seeds], tmp_path / "rep")
    assert (tmp_path / "rep" / "tradeoff.png").stat().st_size > 0 and (tmp_path / "rep" / "tradeoff.pdf").is_file()
    assert "![held-out delivery against collision" in (tmp_path / "rep" / "README.md").read_text()
    seeds = pd.read_csv(tmp_path / "rep" / "seeds.csv")
    assert set(seeds.delivery_time_median_s) == {1.0}  # write_job: every settling time is 1 s
    # a job whose delivered flights settle at known times: the median over the delivered ones only
    root = tmp_path / "times"
    d = write_job(root, "paper", "classic", 8, 0, coll(6, [0]), np.full(6, 3e4))
    t = pd.read_parquet(d / ev.EVALUATION)
    t.loc[t.gains == "tuned", "settling_time_s"] = [np.nan, 10.0, 20.0, 30.0, 40.0, np.inf]
    tk.write_table(d / ev.EVALUATION, tk.table({c: t[c].to_numpy() for c in t.columns}, {"job": d.name}, units=True))
    s = json.loads((d / ev.EVALUATION_SUMMARY).read_text())
    s["evaluation_sha256"] = hashlib.sha256((d / ev.EVALUATION).read_bytes()).hexdigest()
    tk.write_json(d / ev.EVALUATION_SUMMARY, s)
    G.build_generalise_report([root], tmp_path / "rep2")
    assert pd.read_csv(tmp_path / "rep2" / "seeds.csv").delivery_time_median_s.item() == 25.0


@pytest.mark.parametrize("stuck_objective, why", [(2.4e5, "the seeds that never arrive stopped in a worse basin"),
                                                  (5e3, "the cost prefers the gains that never arrive")])
def test_training_outcome_separates_a_basin_that_never_arrives(tmp_path, stuck_objective, why):
    """Robust seeds 0-3 deliver on all 8 training scenarios (objective 1.9e4-2.2e4), 4-8 on none (stuck), 9 on 4:
    the Findings say how many seeds arrived in training and compare their objectives (which the optimiser saw); the
    Answer section adds each group's held-out rates. With every seed arriving in training (ten_seeds) no such line."""
    root = tmp_path / "sweep"
    m = 20
    hand = statuses(m, collide=[0], short=range(5, 20))
    for seed in range(SEEDS):
        arrive = seed < 4
        train = ["reached"] * 8 if arrive else ["stuck"] * 8 if seed < 9 else ["reached", "stuck"] * 4
        obj = 1.9e4 + 1e3 * seed if arrive else stuck_objective + seed
        tuned = statuses(m, collide=range(2 + seed % 3)) if arrive else statuses(m, collide=[0], short=range(1, m))
        write_job(root, "paper", "classic", 8, seed, coll(m, []), np.full(m, 3e4), ref_status=hand, tuned_status=tuned,
                  train_status=train, objective=obj)
        write_job(root, "paper", "classic", 1, seed, coll(m, []), np.full(m, 4e4), ref_status=hand,
                  tuned_status=statuses(m, collide=range(10)))
    text = readme(root, tmp_path / "rep")
    findings = text.split("## Findings")[1].split("## What was run")[0]
    objective = {s: json.loads((p / jd.SUMMARY).read_text())["objective"] for s, p in
                 ((int(p.name.split("seed=")[1].split(",")[0]), p) for p in root.glob("*scenario.train=8*"))}
    lo, hi = np.median([objective[s] for s in range(4)]), np.median([objective[s] for s in range(4, 9)])
    head = "Training on `paper`, classic PSO robust (K = 8): "
    line = next(x for x in findings.splitlines() if x.startswith(head))
    assert line == (f"{head}all 8 training flights delivered in 4 of 10 seeds, none in 5, some in 1; objective median "
                    f"{lo:.3g} vs {hi:.3g} ({hi / lo:.{1 if hi > lo else 2}f}x: {why}).")
    rates = {s: per_seed(root, 8, w) for s, w in (("d", "reached"), ("c", "collision"))}
    held = next(x for x in text.splitlines() if x.startswith(head + "held-out"))
    assert held == (f"{head}held-out delivery / collision {100 * np.median(rates['d'][:4]):.0f} % / "
                    f"{100 * np.median(rates['c'][:4]):.0f} % (seeds delivered in training), "
                    f"{100 * np.median(rates['d'][4:9]):.0f} % / {100 * np.median(rates['c'][4:9]):.0f} % "
                    "(the seeds that never did).")
    assert held not in findings  # the held-out split is in the Answer section only


def test_no_training_line_when_every_seed_arrived_in_training(ten_seeds_report):
    _, _, text = ten_seeds_report
    assert "Training on" not in text and "What the tunings reached" not in text


def test_the_report_names_its_leader_and_takes_one_planner(tmp_path):
    """The leader a job flew (its resolved config.planner) is named under Findings; jobs of the paper's leader and
    of planner=all are neither merged as duplicates nor pooled: the report stops before writing anything."""
    all_on = {"whole_body": True, "cbf": True, "shaper": "zv", "tune": []}
    root = tmp_path / "all"
    for seed in range(3):
        for K in (1, 8):
            write_job(root, "paper", "classic", K, seed, coll(20, [seed]), np.full(20, 1e4 + seed), planner=all_on)
    text = readme(root, tmp_path / "rep")
    assert "\n\nLeader: `all`, whole-body clearance, a CBF safety filter and a ZV input shaper" in text
    assert "at n = 0" not in text  # collisions identical (none) on every seed: no difference, no power note
    assert set(pd.read_csv(tmp_path / "rep" / "jobs.csv").planner) == {"all"}
    paper = tmp_path / "paper"
    write_job(paper, "paper", "classic", 8, 0, coll(20, []), np.full(20, 1e4))  # no config: the paper's leader
    assert "\n\nLeader: `paper`, the paper's IAPF leader (§III.A.1); the" in readme(paper, tmp_path / "rep_paper")
    with pytest.raises(ReportInputError, match=r"more than one planner .*\(all: 6 jobs, paper: 1 jobs\)"):
        G.build_generalise_report([root, paper], tmp_path / "mixed")
    assert not (tmp_path / "mixed").exists()

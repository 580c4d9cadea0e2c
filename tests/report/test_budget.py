"""Budget study (issue 10 item 3): the numbers on synthetic jobs, and the budget study (conf/study/budget.yaml) end to end at a
tiny budget (experiment=quick: 6 particles, budgets 6 and 24 evaluations, 2 seeds, classic + CMA-ES read
as prefixes of one long job, LHS with one job per budget)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from pso_payload.optim.base import Budget
from pso_payload.optim.registry import make_config, optimise
from pso_payload.pipeline import config as C
from pso_payload.report.budget import build as B
from pso_payload.report.budget import numbers as BN
from pso_payload.report.budget.text import pick_at
from pso_payload.report.core.jobs import ReportInputError
from pso_payload.report.core.lines import long_lines, unwrap_markdown
from pso_payload.report.core.stats import wilson
from pso_payload.report.core.style import LABEL
from scipy import stats as sst



def job(variant, seed, curve, particles=10, iterations=None, layout="paper", path=None):
    curve = np.asarray(curve, float)
    return {"layout": layout, "variant": variant, "seed": seed, "particles": particles,
            "iterations": iterations or len(curve), "gbest": curve, "path": path or f"{variant}-{seed}-{len(curve)}",
            "git_commit": "abc"}


# --------------------------------------------------------------------------- numbers on synthetic jobs


def test_prefix_variants_give_every_smaller_budget_and_others_only_their_own():
    jobs = [job("classic", 0, [9, 8, 7, 6]), job("tviw", 0, [9, 8, 7, 5]), job("tviw", 0, [9, 4], path="short"),
            job("cmaes", 0, [9, 3], iterations=4)]  # CMA-ES stopped early after 2 of 4 calls
    df = BN.best_at_budgets(jobs, [10, 20, 40]).set_index(["variant", "evaluations"])
    assert df.loc[("classic", 10), "J"] == 9 and df.loc[("classic", 20), "J"] == 8 and df.loc[("classic", 40), "J"] == 6
    assert df.loc[("classic", 20), "source"] == "prefix of a 40-evaluation job"
    assert df.loc[("tviw", 20), "J"] == 4 and df.loc[("tviw", 40), "J"] == 5 and ("tviw", 10) not in df.index
    assert df.loc[("cmaes", 40), "J"] == 3 and df.loc[("cmaes", 20), "J"] == 3 and df.loc[("cmaes", 10), "J"] == 9
    assert df.loc[("cmaes", 40), "calls_made"] == 2 < df.loc[("cmaes", 40), "calls_budget"]


def test_an_own_job_wins_over_a_prefix_and_duplicates_are_listed():
    nu = []
    jobs = [job("classic", 0, [9, 8, 7, 6]), job("classic", 0, [9, 5], path="own"),
            job("classic", 0, [9, 5], path="own-again")]
    df = BN.best_at_budgets(jobs, [20, 40], nu).set_index("evaluations")
    assert df.loc[20, "source"] == "own job" and df.loc[20, "path"] == "own"
    assert len(nu) == 1 and nu[0]["path"] == "own-again" and "duplicate" in nu[0]["reason"]


def test_success_rate_wilson_interval_and_evaluations_needed():
    rows = [{"layout": "paper", "variant": v, "seed": s, "evaluations": b, "J": J, "source": "own job", "path": "",
             "calls_made": 1, "calls_budget": 1}
            for v, b, Js in (("classic", 10, [100.0, 100.05, 101, 102]), ("classic", 20, [100.0, 100.09, 100.1, 100.2]),
                             ("lhs", 10, [103, 104, 105, 106]), ("lhs", 20, [100.01, 103, 104, 105]))
            for s, J in enumerate(Js)]
    df = pd.DataFrame(rows)
    jstar, source = BN.best_known(df, None)
    assert jstar == {"paper": 100.0} and "best J of any run" in source
    res = BN.summarise(df, jstar).set_index(["variant", "evaluations"])
    assert res.loc[("classic", 10), "successes"] == 2  # 100 and 100.05 are within 0.1 % of 100; 101 is not
    assert res.loc[("classic", 20), "successes"] == 3 and res.loc[("lhs", 20), "successes"] == 1
    k, n, z = 3, 4, 1.959963984540054
    p = k / n
    centre, half = (p + z * z / (2 * n)) / (1 + z * z / n), z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert res.loc[("classic", 20), "wilson_low"] == pytest.approx(centre - half, rel=1e-9)
    assert res.loc[("classic", 20), "wilson_high"] == pytest.approx(centre + half, rel=1e-9)
    assert res.loc[("classic", 10), "J_median"] == pytest.approx(100.525)
    need = BN.evaluations_needed(res.reset_index(), targets=(0.5, 0.75)).set_index("variant")
    assert need.loc["classic", "evaluations_for_0.5"] == 10 and need.loc["classic", "evaluations_for_0.75"] == 20
    assert math.isnan(need.loc["lhs", "evaluations_for_0.5"])


def test_best_known_file_is_used_and_checked(tmp_path):
    df = pd.DataFrame({"layout": ["paper", "dense"], "J": [5.0, 6.0]})
    f = tmp_path / "ref.json"
    f.write_text(json.dumps({"paper": 4.0, "dense": 5.5}))
    jstar, source = BN.best_known(df, str(f))
    assert jstar == {"paper": 4.0, "dense": 5.5} and "ref.json" in source and "except" not in source
    f.write_text(json.dumps({"paper": 4.0, "dense": 7.0}))  # a run beat the reference on dense: J* is that run
    jstar, source = BN.best_known(df, str(f))
    assert jstar == {"paper": 4.0, "dense": 6.0} and "**beat** the reference optimum" in source.split("`dense`:")[1]
    f.write_text(json.dumps({"paper": 4.0}))  # no reference for dense: its J* is the study's best run, said so
    jstar, source = BN.best_known(df, str(f))
    assert jstar == {"paper": 4.0, "dense": 6.0}
    assert "no reference optimum for this layout" in source.split("`dense`:")[1]
    assert "is the reference optimum in" in source.split("`paper`:")[1]
    f.write_text("{not json")
    with pytest.raises(ReportInputError, match="ref.json"):
        BN.best_known(df, str(f))


def test_a_reference_of_another_problem_is_not_the_budget_studys_j_star(tmp_path):
    """A best-known entry computed with other settings (e.g. the cost before issue 19) must not be J*."""
    job = tmp_path / "job"
    job.mkdir()
    (job / "summary.json").write_text(json.dumps({"variant": "classic", "seed": 0, "layout": "paper", "J": 5.0}))
    (job / ".hydra").mkdir()
    (job / ".hydra" / "config.yaml").write_text("cost:\n  name: delivery\nvariant:\n  name: classic\n")
    df = pd.DataFrame({"layout": ["paper"], "variant": ["classic"], "seed": [0], "J": [5.0], "path": [str(job)]})
    f = tmp_path / "ref.json"
    f.write_text(json.dumps({"layouts": {"paper": {"J": 4.0, "config": {"cost": {"name": "safe"}}}}}))
    jstar, source = BN.best_known(df, str(f))
    assert jstar == {"paper": 5.0} and "is not used, it may be another problem" in source and "cost.name" in source
    f.write_text(json.dumps({"layouts": {"paper": {"J": 4.0, "config": {"cost": {"name": "delivery"}}}}}))
    assert BN.best_known(df, str(f))[0] == {"paper": 4.0}


def _res(rates: dict[str, tuple[int, int]], layout="paper", budget=5000, delivered: dict | None = None):
    """Budget rows: variant -> (successes, runs); ``delivered``: variant -> (delivered, runs with a flight)."""
    rows = []
    for v, (k, n) in rates.items():
        lo, hi = wilson(k, n)
        dk, dn = (delivered or {}).get(v, (k, n))
        dlo, dhi = wilson(dk, dn)
        rows.append({"layout": layout, "variant": v, "evaluations": budget, "n": n, "successes": k,
                     "success_rate": k / n, "wilson_low": lo, "wilson_high": hi, "J_median": 1.0 + (n - k),
                     "J_star": 1.0, "delivered": dk, "n_status": dn, "delivery_rate": dk / dn if dn else math.nan,
                     "delivery_low": dlo, "delivery_high": dhi})
    return pd.DataFrame(rows)


def test_the_pick_names_a_winner_only_when_fishers_test_separates_it():
    clear = "\n".join(pick_at(_res({"cmaes": (20, 20), "classic": (0, 20)}), 5000))
    assert "**Pick at 5,000: CMA-ES (baseline)**." in clear and "separated from every other by Fisher's exact" in clear
    assert "* CMA-ES (baseline, not in the paper): success 20/20 = 100 % [84, 100]" in clear
    close = "\n".join(pick_at(_res({"cmaes": (6, 10), "classic": (4, 10)}), 5000))
    p = sst.fisher_exact([[6, 4], [4, 6]]).pvalue
    assert f"Fisher's exact test (Holm over 1) separates it from none of the other 1 (Holm p >= {p:.3g})" in close
    assert "(or classic PSO: Fisher's exact test does not separate them from it, n = 10 runs)" in close
    both = pd.concat([_res({"cmaes": (6, 10), "classic": (1, 10)}), _res({"cmaes": (4, 10), "classic": (0, 10)}, "dense")])
    pooled = "\n".join(pick_at(both, 5000))
    assert "pooled over `dense`, `paper`" in pooled and "10/20 = 50 %" in pooled
    assert "no optimiser reached J* in any run" in "\n".join(pick_at(_res({"lhs": (0, 10)}), 5000)) and "not in this study" in pick_at(both, 20000)[0]


def test_separation_rests_on_a_test_not_on_overlapping_intervals():
    """8/10 against 2/10: the Wilson intervals overlap ([49, 94] and [6, 51]; the former text said 'the study does
    not separate them'), Fisher's exact test does (p = 0.023)."""
    r = _res({"de": (8, 10), "classic": (2, 10)})
    (lo8, _), (_, hi2) = wilson(8, 10), wilson(2, 10)
    assert lo8 < hi2  # overlapping
    text = "\n".join(pick_at(r, 5000))
    p = sst.fisher_exact([[8, 2], [2, 8]]).pvalue
    assert p < 0.05 and f"separated from every other by Fisher's exact test (Holm over 1), Holm p <= {p:.3g}" in text
    assert "**Pick at 5,000: DE (baseline)**." in text and "does not separate" not in text and "overlap" not in text


def test_a_tie_at_the_top_is_named_not_ranked():
    """Five optimisers at 10/10 (`sparse` in issue 25.7): no 'highest: DE', the five are named together."""
    r = _res({v: (10, 10) for v in ("de", "classic", "sapso", "tviw", "cmaes")} | {"random": (3, 10)})
    text = "\n".join(pick_at(r, 5000))
    assert "share the highest success rate, 10/10" in text
    assert all(LABEL[v] in text.split("share the highest")[0] for v in ("de", "classic", "sapso", "tviw", "cmaes"))
    assert "has the highest" not in text and "ranks first" not in text
    assert "**Pick at 5,000: " in text and "random search" not in text.split("**Pick at 5,000: ")[1].split("**")[0]


def test_findings_first_and_lines_within_300_characters():
    from pso_payload.report.budget.text import findings

    names = ("classic", "tviw", "sapso", "de", "cmaes", "random", "lhs", "ngopt")
    res = pd.concat([_res({v: (i % 3, 10) for i, v in enumerate(names)}, lay, b,
                          delivered={v: (10 - i, 10) if b == 5000 else (0, 0) for i, v in enumerate(names)})
                     for lay in ("paper", "static") for b in (5000, 20000)], ignore_index=True)
    f = findings(res, 5000, 0.001)
    assert 4 <= len(f) <= 10 and all(len(x) <= 300 for x in f)
    assert f[0].startswith("At 5,000 evaluations on `paper` (n = 10 runs each), success = J within 0.1 % of J*: ")
    assert "classic PSO, DE (baseline) and Latin hypercube (baseline) share the highest success rate, 2/10" not in f[0]
    assert "share the highest success rate, 2/10" in f[0]  # sapso, random (i % 3 == 2)
    dl = next(x for x in f if x.startswith("Delivered at 5,000 on `paper`"))
    assert "10/10 classic PSO; 9/10 PSO-TVIW" in dl
    assert any("not known for" in x and "(no flight at 20,000)" in x for x in f)


# --------------------------------------------------------------------------- end to end


def budget_study(*flags: str, **settings) -> list[str]:
    """``python -m pso_payload.study budget --set KEY=VALUE ...``."""
    return [sys.executable, "-m", "pso_payload.study", "budget", *flags,
            *(a for k, v in settings.items() for a in ("--set", f"{k}={v}"))]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("budget")
    cmd = budget_study(experiment="quick", particles=6, budgets="6,24", paper_budget=6, seeds=2, layouts="paper",
                       variants="classic,cmaes,lhs", workers=1, sweep_dir=root / "sweeps", out=root / "report")
    p = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return root, p.stdout


def test_pipeline_prints_its_cost_and_writes_the_report(study):
    root, out = study
    assert "budget study: 8 jobs, 156 closed-loop flights" in out  # ((classic + CMA-ES) x 24 + LHS x (6 + 24)) x 2 seeds
    rep = root / "report"
    for name in ("README.md", "budget_paper.png", "budget_paper.pdf", "budget_results.csv", "evaluations_needed.md",
                 "runs.csv", "not_used.csv"):
        assert (rep / name).is_file(), name
    assert sorted(p.name for p in (root / "sweeps").iterdir()) == ["budgets", "prefix"]
    summaries = [json.loads(p.read_text()) for p in (root / "sweeps").rglob("summary.json")]
    assert len(summaries) == 8 and all(s["complete"] for s in summaries)
    assert {(s["variant"], s["iterations"]) for s in summaries} == {("classic", 4), ("cmaes", 4), ("lhs", 1), ("lhs", 4)}


def test_the_prefix_value_is_the_short_job_bitwise(study):
    root, _ = study
    runs = pd.read_csv(root / "report" / "runs.csv")
    row = runs[(runs.variant == "classic") & (runs.seed == 0) & (runs.evaluations == 6)].iloc[0]
    assert row.source == "prefix of a 24-evaluation job"
    spec = C.build(C.compose(["experiment=quick", "variant=classic", "budget.iterations=1", "seed=0"]))
    from pso_payload.sim.fitness import make_fitness

    fit = make_fitness(spec.scenario(), setup=spec.setup(), gain_bounds=spec.space.gain_bounds)
    short = optimise(make_config("classic"), spec.space.wrap(fit), spec.space.box(), Budget(6, 1),
                     np.random.default_rng(0))  # the job's search space (optim.*)
    assert float(row.J) == short.best_fitness  # the CSV keeps full precision


def test_report_numbers_equal_the_job_files_and_the_readme_answers(study):
    root, _ = study
    runs = pd.read_csv(root / "report" / "runs.csv")
    res = pd.read_csv(root / "report" / "budget_results.csv")
    assert len(runs) == 12 and set(runs.evaluations) == {6, 24}
    jstar = runs.J.min()
    for (v, b), g in runs.groupby(["variant", "evaluations"]):
        r = res[(res.variant == v) & (res.evaluations == b)].iloc[0]
        assert r.J_median == pytest.approx(g.J.median(), rel=1e-12) and r.n == 2
        assert r.successes == int((g.J <= jstar * 1.001).sum())
    readme = unwrap_markdown((root / "report" / "README.md").read_text())
    text = (root / "report" / "README.md").read_text()
    assert not [n for n, _ in long_lines(text) if not text.split("\n")[n - 1].startswith("|")]  # prose <= 300
    assert "best J of any run in this study" in readme and "## Which optimiser to pick" in readme
    assert "* **6 evaluations**" in readme and "* **24 evaluations**" in readme
    assert "CMA-ES (baseline, not in the paper)" in readme and "budget_paper.png" in readme


def test_report_with_a_best_known_file(study, tmp_path):
    root, _ = study
    ref = tmp_path / "best.json"
    ref.write_text(json.dumps({"paper": 1.0}))  # far below every run: nothing succeeds
    out = tmp_path / "rep"
    assert B.main([str(root / "sweeps"), "--out", str(out), "--budgets", "6,24", "--best-known", str(ref),
                   "--paper-budget", "6"]) == 0
    res = pd.read_csv(out / "budget_results.csv")
    assert (res.successes == 0).all() and (res.J_star == 1.0).all()
    assert "the reference optimum in" in unwrap_markdown((out / "README.md").read_text())
    assert B.main([str(tmp_path / "nothing"), "--out", str(out)]) == 2


def test_reuse_runs_only_what_is_not_there_with_the_same_config(study, tmp_path):
    """--reuse: identical-config jobs are read, not rerun; a new seed runs; a tampered job is not trusted."""
    root, _ = study
    shutil.copytree(root / "sweeps", tmp_path / "old")
    tampered = next(p.parent for p in (tmp_path / "old" / "prefix").rglob("summary.json")
                    if json.loads(p.read_text())["variant"] == "cmaes" and json.loads(p.read_text())["seed"] == 1)
    (tampered / "summary.json").write_text((tampered / "summary.json").read_text().replace('"J"', '"J" ', 1))
    cmd = budget_study("--reuse", str(tmp_path / "old"), experiment="quick", particles=6, budgets="6,24",
                       paper_budget=6, seeds=3, layouts="paper", variants="classic,cmaes,lhs", workers=1,
                       sweep_dir=tmp_path / "new", out=tmp_path / "report")
    p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert "reused: 7 complete jobs of identical config" in p.stdout  # 8 old jobs, one tampered
    # run: seed 2 of every job (classic 24, CMA-ES 24, LHS 6 + 24) and the tampered CMA-ES seed 1
    assert "budget study: 5 jobs, 102 closed-loop flights" in p.stdout
    new = {(s["variant"], s["seed"], s["iterations"]) for s in
           (json.loads(f.read_text()) for f in (tmp_path / "new").rglob("summary.json"))}
    assert new == {("classic", 2, 4), ("cmaes", 2, 4), ("lhs", 2, 1), ("lhs", 2, 4), ("cmaes", 1, 4)}
    runs = pd.read_csv(tmp_path / "report" / "runs.csv")
    first = pd.read_csv(root / "report" / "runs.csv")
    assert len(runs) == 18 and set(runs.seed) == {0, 1, 2}
    key = ["variant", "seed", "evaluations"]
    both = runs.merge(first, on=key, suffixes=("", "_first"))
    assert len(both) == 12 and (both.J == both.J_first).all()  # reused or rerun, the same J bitwise


def test_a_damaged_job_is_not_used_and_named(study, tmp_path):
    root, _ = study
    shutil.copytree(root / "sweeps", tmp_path / "s")
    conv = next((tmp_path / "s" / "prefix").rglob("convergence.parquet"))
    conv.write_bytes(conv.read_bytes()[:-10])  # truncated
    assert B.main([str(tmp_path / "s"), "--out", str(tmp_path / "rep"), "--budgets", "6,24",
                   "--paper-budget", "6"]) == 0
    nu = pd.read_csv(tmp_path / "rep" / "not_used.csv")
    bad = nu[nu.reason.str.startswith("corrupt: ", na=False)]
    assert len(bad) == 1 and "convergence.parquet" in bad.reason.iloc[0]
    assert len(pd.read_csv(tmp_path / "rep" / "runs.csv")) == 10  # 12 values less the damaged job's two budgets


def test_many_reused_job_directories_are_counted_in_the_header():
    from pso_payload.report.budget.text import shown_roots

    assert shown_roots(["a/prefix", "a/budgets"]) == "a/prefix a/budgets"
    roots = ["m/budget/prefix", "m/budget/ngopt"] + [f"m/paper/others/layout=static,seed={i},variant=de" for i in range(9)]
    assert shown_roots(roots) == "m/budget/prefix m/budget/ngopt m/paper/others/<9 job directories>"


def test_a_budget_not_run_below_the_first_success_makes_it_an_upper_bound():
    """TVIW has no run at 20: its 100 % at 40 is '≤ 40 (20 not run)'; classic, run at every budget, reaches it at 20."""
    from pso_payload.report.budget.build import show_needed
    from pso_payload.report.budget.text import readme

    res = pd.concat([_res({"classic": (0, 10), "tviw": (0, 10), "ngopt": (0, 10)}, budget=10),
                     _res({"classic": (10, 10), "ngopt": (0, 10)}, budget=20),
                     _res({"classic": (10, 10), "tviw": (10, 10), "ngopt": (0, 10)}, budget=40),
                     _res({"classic": (10, 10), "tviw": (10, 10)}, budget=80)], ignore_index=True)
    res["J_q25"] = res["J_q75"] = res["J_median"]
    res["stopped_early"] = res["from_prefix"] = 0
    need = BN.evaluations_needed(res, targets=(0.5,)).set_index("variant")
    assert need.loc["classic", "not_run_below_0.5"] == "" and need.loc["tviw", "not_run_below_0.5"] == "20"
    shown = show_needed(need.reset_index(), (0.5,)).set_index("variant")["evaluations for 50 % success"]
    assert shown["classic PSO"] == "20" and shown["PSO-TVIW"] == "≤ 40 (20 not run)" and shown["NGOpt (baseline)"] == "> 40"
    picks = "\n".join(pick_at(res, 80))
    assert "no run at this budget: NGOpt (baseline, not in the paper) (not ranked)" in picks
    assert "no run at this budget" not in "\n".join(pick_at(res, 40))
    df = pd.DataFrame({"J": [1.0]})
    text = readme(res, need.reset_index(), df, [{"git_commit": "abc"}], [], {"paper": 1.0}, "x", 0.001, (0.5,), [],
                  {"evaluations_needed": "", "budget_results": "", "not_used": ""}, ["d"], 10)
    assert "PSO-TVIW on `paper` has no run at 20" in text and "NGOpt (baseline) on `paper` has no run at 80" in text
    assert "only an upper bound (marked ≤)" in text and "MetaModel" not in text  # NGOpt's gap is above its runs
    assert "* `paper`, 50 %: classic PSO 20, PSO-TVIW ≤ 40; never within the study: NGOpt (baseline)." in text
    source = "; ".join(f"`layout{i}`: J* = 1.0 m s^2 is the best J of any run in this report, DE seed {i} "
                       "(no reference optimum for this layout in `reports/reference/best_known.json`)" for i in range(4))
    text = readme(res, need.reset_index(), df, [{"git_commit": "abc"}], [], {"paper": 1.0}, source, 0.001, (0.5,), [],
                  {"evaluations_needed": "", "budget_results": "", "not_used": ""}, ["d"], 10)
    lines = text.split("\n")
    assert not [n for n, _ in long_lines(text) if not lines[n - 1].startswith("|")]  # prose wrapped at 300 characters
    assert source in unwrap_markdown(text)  # and it reads as the same sentence


def test_report_budgets_reads_a_budget_only_the_prefix_variants_ran(study, tmp_path):
    """--report-budgets 6,24 with --budgets 24: classic and CMA-ES give 6 from their 24-evaluation jobs, LHS
    (no 6-evaluation job left) is listed as not run there."""
    root, _ = study
    shutil.copytree(root / "sweeps", tmp_path / "sweeps")
    for s in list((tmp_path / "sweeps" / "budgets").rglob("summary.json")):
        if json.loads(s.read_text())["iterations"] == 1:
            shutil.rmtree(s.parent)
    cmd = budget_study("--skip-sweep", experiment="quick", particles=6, budgets=24, report_budgets="6,24",
                       paper_budget=6, seeds=2, layouts="paper", variants="classic,cmaes,lhs",
                       sweep_dir=tmp_path / "sweeps", out=tmp_path / "rep")
    p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    runs = pd.read_csv(tmp_path / "rep" / "runs.csv")
    assert set(runs[runs.evaluations == 6].variant) == {"classic", "cmaes"} and len(runs) == 10
    readme = unwrap_markdown((tmp_path / "rep" / "README.md").read_text())
    assert "Latin hypercube (baseline) on `paper` has no run at 6" in readme and "were not run in this study" in readme

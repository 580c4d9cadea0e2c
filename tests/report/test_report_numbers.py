"""The paper report's new numbers on synthetic data (issue 8 items 4-7): numerical error, power, the
best known J, relative per-axis convergence and the closest approach of Fig. 4."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from pso_payload.report.core import best_known as ref
from pso_payload.report.core import stats as rs
from pso_payload.report.core.jobs import ReportInputError
from pso_payload.report.paper import fig_errors as rf
from pso_payload.report.paper import text as rt
from pso_payload.report.paper.collect import Job
from pso_payload.report.paper.fig4 import closest_approach, fig4


# --------------------------------------------------------------------------- within numerical error


def _pairs(delta: float, n: int = 8) -> pd.DataFrame:
    base = 1000.0 + 10.0 * np.arange(n)
    rows = [{"seed": s, "variant": "a", "J": base[s]} for s in range(n)]
    rows += [{"seed": s, "variant": "b", "J": base[s] + delta * (1 + 0.01 * s)} for s in range(n)]  # b higher always
    return pd.DataFrame(rows)


def test_a_difference_below_the_numerical_error_is_not_ranked_and_one_above_is():
    df = _pairs(delta=0.5)  # b - a ~ 0.5 m s^2 in every pair: the Wilcoxon test alone calls it significant
    err = {"a": 1e-3, "b": 2e-3}  # 0.2 % of ~1045 = ~2.1 > 0.5
    row = rs.compare_variants(df, "J", ["a", "b"], pair_on=("seed",), rel_error=err).iloc[0]
    assert row.tested and row.significant  # the test itself sees a difference ...
    assert row.within_error and row.verdict.startswith("within numerical error") and "lower" not in row.verdict
    assert row.numerical_error == pytest.approx(2e-3 * max(abs(row.median_a), abs(row.median_b)))
    far = rs.compare_variants(_pairs(delta=5.0), "J", ["a", "b"], pair_on=("seed",), rel_error=err).iloc[0]
    assert not far.within_error and far.significant and far.verdict.startswith("a lower than b (significant")
    none = rs.compare_variants(df, "J", ["a", "b"], pair_on=("seed",)).iloc[0]  # no error known: ranked as before
    assert not none.within_error and math.isnan(none.numerical_error) and "a lower than b" in none.verdict


def test_fig3_sentences_say_within_numerical_error_instead_of_matches():
    fin = {"classic": 100.06, "tviw": 100.0, "sapso": 90.0}
    tie = lambda a, b: {a, b} == {"classic", "tviw"}  # noqa: E731  (the paired rule of the stats table: paired_rule)
    text = rt.fig3_claims(fin, ["classic", "tviw", "sapso"], tie)
    assert "classic PSO ends highest among the PSO variants (within numerical error of PSO-TVIW" in text
    assert "SAPSO ends lowest (as the paper says)" in text
    assert text.endswith("one claim holds on the medians, one is within numerical error")
    clear = rt.fig3_claims(fin, ["classic", "tviw", "sapso"], lambda a, b: False)
    assert clear.endswith("both claims hold on the medians (whether the seeds separate them: the paired tests)")
    ranking = rt.fig3_ranking(fin, tie)
    assert ranking.startswith("SAPSO 90.0, PSO-TVIW 100.0 (+11.1 %), classic PSO 100.1 (+11.2 %)")
    assert rt.fig3_ranking({"a": 100.0, "b": 100.05}, lambda a, b: True).endswith("within numerical error of a)")


# --------------------------------------------------------------------------- power


def test_power_note_uses_the_smallest_exact_p_against_holm():
    ok, note = rs.power_note(5, 1)
    assert not ok and "n = 5" in note and "0.0625" in note  # n = 5 cannot reach 0.05
    assert rs.power_note(6, 1)[0]  # 2/64 = 0.031 < 0.05
    ok, note = rs.power_note(8, 15)  # 2/256 = 0.0078 > 0.05/15 = 0.0033
    assert not ok and "0.05/15" in note
    assert rs.power_note(10, 15)[0]  # 2/1024 = 0.00195 < 0.0033
    # the bound is scipy's exact p when every pair points the same way
    assert sps.wilcoxon(np.arange(1.0, 6.0), np.zeros(5), method="exact").pvalue == pytest.approx(rs.min_p(5))
    forced = rs.compare_variants(_pairs(5.0, n=5), "J", ["a", "b"], pair_on=("seed",), min_pairs=5).iloc[0]
    assert forced.tested and forced.p == pytest.approx(0.0625) and not forced.can_reach
    assert not forced.significant and "cannot reach significance at n = 5" in forced.verdict


# --------------------------------------------------------------------------- best known J, gap, success


def test_best_known_takes_the_smaller_of_reference_and_runs_and_says_which(tmp_path):
    df = pd.DataFrame({"layout": ["paper"] * 3 + ["dense"] * 2, "variant": ["classic", "de", "de", "classic", "de"],
                       "seed": [0, 0, 1, 0, 0], "objective": [100.0, 100.05, 101.0, 50.0, 49.0]})
    f = tmp_path / "best_known.json"
    f.write_text(json.dumps({"command": "x", "layouts": {"paper": {"J": 99.0, "variant": "cmaes", "seed": 0,
                                                                     "evaluations": 100000}, "dense": {"J": 49.5}}}))
    bk = ref.best_known(df, ref.read_best_known(f))
    assert bk["paper"].J_star == 99.0 and bk["paper"].source == "reference" and not bk["paper"].beaten
    assert "CMA-ES (baseline), seed 0, 100000 evaluations" in bk["paper"].sentence("ref.json")
    assert bk["dense"].J_star == 49.0 and bk["dense"].beaten and "**beat**" in bk["dense"].sentence("ref.json")
    assert bk["dense"].best_run == "DE (baseline) seed 0"
    alone = ref.best_known(df, None)
    assert alone["paper"].J_star == 100.0 and "best J of any run" in alone["paper"].sentence(None)
    np.testing.assert_allclose(ref.gap([100.0, 100.05, 101.0], 100.0), [0.0, 5e-4, 1e-2])
    assert list(ref.success([100.0, 100.05, 100.1001, 101.0], 100.0)) == [True, True, False, False]


def test_best_known_file_formats_and_errors(tmp_path):
    f = tmp_path / "plain.json"
    f.write_text(json.dumps({"paper": 4.0}))  # the budget report's {layout: J}
    assert ref.read_best_known(f) == {"paper": {"J": 4.0}}
    f.write_text("[1, 2]")
    with pytest.raises(ReportInputError, match="not a best-known file"):
        ref.read_best_known(f)
    with pytest.raises(ReportInputError, match="missing.json"):
        ref.read_best_known(tmp_path / "missing.json")
    (tmp_path / "reports" / "reference").mkdir(parents=True)
    assert ref.default_file(tmp_path / "reports" / "paper") is None
    (tmp_path / "reports" / "reference" / "best_known.json").write_text("{}")
    assert ref.default_file(tmp_path / "reports" / "paper") == (tmp_path / "reports" / "reference" /
                                                                "best_known.json").resolve()


def test_success_curve_counts_runs_within_tolerance_per_iteration():
    curves = np.array([[110.0, 100.2, 100.05], [120.0, 120.0, 100.0], [130.0, 101.0, 101.0]])
    np.testing.assert_allclose(ref.success_curve(curves, 100.0), [0.0, 0.0, 2 / 3])


# --------------------------------------------------------------------------- Figs 5-6: relative convergence


def _trajectory(t, ex, ey, ez, who="payload") -> pd.DataFrame:
    return pd.DataFrame({"t_s": t, f"{who}_err_x_m": ex, f"{who}_err_y_m": ey, f"{who}_err_z_m": ez})


def test_axis_convergence_is_relative_to_each_axis_initial_error():
    t = np.arange(0.0, 60.0, 0.01)
    ex = 40.0 * np.exp(-t / 5.0)  # within 5 % (2 m) after 5 ln 20 = 14.98 s
    ey = 20.0 * np.exp(-t / 10.0)  # within 1 m after 10 ln 20 = 29.96 s
    # |e_z(0)| = 1 m < 5 % of |e(0)| = 44.7 m: tiny, judged against 2.24 m (not 5 cm); out of it until t = 3 s
    ez = np.where(t < 2.0, 1.0, np.where(t < 3.0, 3.0, 0.0))
    c = rf.axis_convergence(_trajectory(t, ex, ey, ez), "payload")
    assert c["x"] == pytest.approx(5 * math.log(20), abs=0.011) and c["y"] == pytest.approx(10 * math.log(20), abs=0.011)
    norm = math.sqrt(40 ** 2 + 20 ** 2 + 1)
    assert c["tiny"] == ["z"] and c["band"]["z"] == pytest.approx(0.05 * norm) and c["band"]["x"] == pytest.approx(2.0)
    assert c["band"]["y"] == pytest.approx(1.0)
    assert c["z"] == pytest.approx(3.0)
    # an absolute 0.25 m band would have called z (smallest initial error) fastest; relative, x is faster than y
    assert c["x"] < c["y"]
    stay = rf.axis_convergence(_trajectory(t, ex, np.full_like(t, 5.0), ez), "payload")
    assert math.isnan(stay["y"]) and stay["band"]["y"] == pytest.approx(0.25)  # never leaves 5 m: never converges
    zero = rf.axis_bands([0.0, 0.0, 0.0])
    assert zero == ({"x": 0.0, "y": 0.0, "z": 0.0}, ["x", "y", "z"])
    assert rf.time_within(t, np.zeros_like(t), 0.0) == 0.0


# --------------------------------------------------------------------------- Fig. 4: closest approach


def _job(moving: bool) -> Job:
    obs = pd.DataFrame({"index": [0, 1], "kind": ["box", "cylinder"], "cx_m": [10.0, 0.0], "cy_m": [0.0, 20.0],
                        "hx_m": [1.0, 0.0], "hy_m": [1.0, 0.0], "r_m": [0.0, 1.0], "z_lo_m": [-30.0, -30.0],
                        "z_hi_m": [0.0, 0.0], "vx_m_s": [0.0, 0.2 if moving else 0.0], "vy_m_s": [0.0, 0.0],
                        "moving": [False, moving]})
    t = np.linspace(0.0, 20.0, 201)
    x = t.copy()  # along y = 3 past the box at x = 10 (faces at y = +-1): 2 m from its face at x in [9, 11]
    quad = np.stack([x, np.full_like(x, 3.0), np.full_like(x, -10.75)], axis=1)
    tr = {"t_s": t, "quad_x_m": quad[:, 0], "quad_y_m": quad[:, 1], "quad_z_m": quad[:, 2]}
    for k in range(3):
        for i, a in enumerate("xyz"):
            tr[f"link{k + 1}_{a}_m"] = quad[:, i] + (0.25 * (k + 1) if a == "z" else 0.0)
    for i, a in enumerate("xyz"):
        tr[f"payload_{a}_m"] = tr[f"link3_{a}_m"]
        tr[f"payload_err_{a}_m"] = tr[f"quad_err_{a}_m"] = np.zeros_like(t)
    d_box = np.hypot(np.maximum(np.abs(x - 10.0) - 1.0, 0.0), 2.0) - 0.25
    tr["clearance_m"] = np.minimum.accumulate(np.minimum(d_box, 10.0))
    summary = {"seed": 0, "start": [0.0, 0.0, 0.0], "target": [20.0, 3.0, -10.0], "collision_margin_m": 0.5,
               "config": {"vehicle": {"body_radius": 0.25, "payload_radius": 0.05}}}
    return Job(dir=None, summary=summary, trajectory=pd.DataFrame(tr), obstacles=obs)


def test_closest_approach_names_the_grazed_obstacle_the_part_and_the_moment():
    ca = closest_approach(_job(moving=False))
    assert ca["obstacle"] == 0 and ca["kind"] == "box" and not ca["moving"]
    assert ca["part"] == "quadrotor"  # 2 - 0.25 beats the cable (2.0) and the payload (2 - 0.05)
    assert ca["t"] == pytest.approx(9.0) and ca["clearance"] == pytest.approx(1.75)  # last decrease of the running min
    assert ca["geometric"] == pytest.approx(ca["clearance"], abs=1e-9)
    flat = _job(moving=False)
    flat.trajectory["clearance_m"] = 10.0
    assert closest_approach(flat) is None  # never below the cap: no closest approach to show


def test_fig4_draws_a_zoom_and_no_moving_legend_on_a_static_layout(tmp_path):
    info = fig4(tmp_path, "f4", "synthetic", {"classic": _job(moving=False)})
    assert not info["any_moving"] and not any("moving" in lab for lab in info["legend"])
    assert "grazed obstacle" in info["legend"] and info["closest"]["classic"]["obstacle"] == 0
    moving = fig4(tmp_path, "f4m", "synthetic", {"classic": _job(moving=True), "de": _job(moving=True)})
    assert moving["any_moving"] and any(lab.startswith("moving, initial") for lab in moving["legend"])
    for stem in ("f4", "f4m"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000 and (tmp_path / f"{stem}.pdf").stat().st_size > 1000


def test_a_reference_computed_with_other_settings_is_flagged(tmp_path):
    def job(d, dt, particles):
        d.mkdir(parents=True)
        cfg = {"sim": {"dt": dt, "horizon": 60.0}, "pso": {"particles": particles}, "variant": {"name": "de"},
               "seed": 0}
        (d / "summary.json").write_text(json.dumps({"variant": "de", "seed": 0, "layout": "paper", "complete": True,
                                                    "gains": {"k_mx": 0.1}, "config": cfg}))
        return Job(d, json.loads((d / "summary.json").read_text()))

    from pso_payload.report.core.settings import settings

    j = job(tmp_path / "ours", 0.01, 50)
    ours = settings(j.dir, j.summary)
    f = tmp_path / "reports" / "reference" / "best_known.json"
    f.parent.mkdir(parents=True)
    job(tmp_path / "multirun" / "same", 0.01, 100)  # another budget only: the same problem
    job(tmp_path / "multirun" / "other", 0.005, 100)
    assert ref.settings_check({"job": "multirun/same"}, f, ours) == ""  # found relative to the repository root
    note = ref.settings_check({"job": "multirun/other"}, f, ours)
    assert note.startswith("**computed with other settings**") and "sim.dt = 0.005 there, 0.01 here" in note
    assert "pso." not in note
    assert "not checked" in ref.settings_check({"job": "multirun/gone"}, f, ours)
    df = pd.DataFrame({"layout": ["paper"], "variant": ["classic"], "seed": [0], "objective": [10.0]})
    bk = ref.best_known(df, {"paper": {"J": 9.0, "job": "multirun/other"}}, f, {"paper": ours})
    assert "**computed with other settings**" in bk["paper"].sentence("best_known.json")
    # a reference of another problem is not J*: the best run of the report is, and the sentence says why
    assert bk["paper"].J_star == 10.0 and bk["paper"].source == "runs" and not bk["paper"].beaten
    assert "(J = 9.0) is not used, it may be another problem" in bk["paper"].sentence("best_known.json")
    same = ref.best_known(df, {"paper": {"J": 9.0, "job": "multirun/same"}}, f, {"paper": ours})
    assert same["paper"].J_star == 9.0 and same["paper"].source == "reference"
    gone = ref.best_known(df, {"paper": {"J": 9.0, "job": "multirun/gone"}}, f, {"paper": ours})
    assert gone["paper"].J_star == 10.0 and "not checked" in gone["paper"].settings_note  # a job that cannot be found
    by_hand = ref.best_known(df, {"paper": {"J": 9.0}}, f, {"paper": ours})  # a J* given by hand: used, said so
    assert by_hand["paper"].J_star == 9.0 and "given by hand" in by_hand["paper"].sentence("best_known.json")


def test_a_reference_carries_its_settings_so_no_job_directory_is_needed(tmp_path):
    """best_known.json entries with ``config`` are checked without the job directory (a fresh clone, issue 23.6)."""
    from pso_payload.report.core.settings import flat

    ours = flat({"sim": {"dt": 0.01, "horizon": 60.0}, "layout": {"name": "paper"}})
    f = tmp_path / "reports" / "reference" / "best_known.json"
    same = {"job": "multirun/gone", "config": {"sim": {"dt": 0.01, "horizon": 60.0}, "layout": {"name": "paper"},
                                               "seed": 3}}
    assert ref.settings_check(same, f, ours) == ""
    other = {"job": "multirun/gone", "config": {"sim": {"dt": 0.005, "horizon": 60.0}, "layout": {"name": "paper"}}}
    assert "sim.dt = 0.005 there, 0.01 here" in ref.settings_check(other, f, ours)
    assert "not checked" in ref.settings_check({"job": "multirun/gone"}, f, ours)  # an old file: no config



def test_one_wilson_interval_for_reports_and_evaluations_equal_to_scipys():
    """The reports and evaluation.json use one formula (pipeline.evaluate.wilson), and it is scipy's Wilson interval."""
    from pso_payload.pipeline import evaluate as ev

    assert rs.wilson(3, 7) == ev.wilson(3, 7)
    for n in range(1, 61):
        for k in range(n + 1):
            lo, hi = rs.wilson(k, n)
            ci = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
            assert abs(lo - ci.low) < 4e-16 and abs(hi - ci.high) < 4e-16, (k, n)
            assert lo <= k / n <= hi and (lo == 0.0) == (k == 0) and (hi == 1.0) == (k == n)
    assert all(math.isnan(x) for x in rs.wilson(0, 0))


def test_a_rate_near_0_or_100_percent_is_not_rounded_onto_it():
    """A Wilson bound of 0/1000 is 0.38 %, not 0; of 1000/1000 99.62 %, not 100: whole percent elsewhere."""
    from pso_payload.report.core.tables import rate, rate_pct

    assert rate(0, 1000, *rs.wilson(0, 1000)) == "0/1000 = 0 % [0, 0.4]"
    assert rate(1000, 1000, *rs.wilson(1000, 1000)) == "1000/1000 = 100 % [99.6, 100]"
    assert rate(1, 1000, *rs.wilson(1, 1000)) == "1/1000 = 0.1 % [0.02, 0.6]"
    assert rate(5, 10, *rs.wilson(5, 10)) == "5/10 = 50 % [24, 76]"  # whole percent between 1 and 99
    assert (rate_pct(0.0), rate_pct(1.0), rate_pct(0.99996), rate_pct(0.0996)) == ("0", "100", "99.9", "10")

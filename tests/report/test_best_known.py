"""J* when a run beats the reference: the sentence says whether the lead is larger than the run's own J error."""

import math

import pandas as pd

from pso_payload.report.core.best_known import best_known


def _runs(err):
    return pd.DataFrame({"layout": ["paper", "paper"], "variant": ["cmaes", "de"], "seed": [10, 3],
                         "objective": [12363.2, 12366.9], "J_rel_error": [err, 0.001]})


def test_a_lead_within_the_runs_numerical_error_is_said_to_be_one():
    ref = {"paper": {"J": 12366.8, "variant": "de", "seed": 0, "evaluations": 100000}}
    b = best_known(_runs(0.0349), ref)["paper"]
    assert b.beaten and b.J_star == 12363.2 and b.source == "runs" and b.best_run_error == 0.0349
    text = b.sentence("reports/reference/best_known.json")
    assert "**beat**" in text and "by 0.0291 %" in text
    assert "smaller than that run's own J error against dt = 1 ms (3.49 %)" in text and "within numerical error" in text


def test_a_lead_larger_than_the_error_or_an_unknown_error_says_nothing_more():
    ref = {"paper": {"J": 12500.0}}
    for err in (0.0001, math.nan):
        b = best_known(_runs(err), ref)["paper"]
        text = b.sentence(None)
        assert b.beaten and "**beat**" in text and "numerical error" not in text
    no_column = _runs(0.0349).drop(columns="J_rel_error")
    b = best_known(no_column, {"paper": {"J": 12366.8}})["paper"]
    assert math.isnan(b.best_run_error) and "numerical error" not in b.sentence(None)

"""The paper report answers the delivery question first (issue 19 items 1, 5, 7; issue 23 item 3; issue 25 items
3, 4, 7), on a fake study written by hand (fake_study.py): classic PSO times out everywhere, PSO-TVIW delivers in
some runs, SAPSO and DE deliver; one SAPSO flight fails at dt = 1 ms; classic's k_mx sits on the lower bound."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from fake_study import fake_study
from pso_payload.report.core import bounds as cb
from pso_payload.report.core import delivery as dl
from pso_payload.report.core import stats as rs
from pso_payload.report.core.lines import MAX_LINE, long_lines, unwrap_markdown, wrap_markdown
from pso_payload.report.core.stats import wilson
from pso_payload.report.paper import build as rp
from pso_payload.report.paper import findings as pf
from pso_payload.report.paper import text as rt
from pso_payload.report.paper.findings import MAX_SENTENCES, fit

SEEDS = 8
GAINS = {"k_mx": 0.2, "k_my": 0.2, "k_mz": 0.2, "k_tx": 0.05, "k_ty": 0.05, "k_tz": 0.05}


def _runs(variant: str, layout: str) -> list[dict]:
    out = []
    for s in range(SEEDS):
        if variant == "classic":  # never arrives; k_mx at the old box's lower bound (no box fields: linear [0.001, 1])
            r = {"objective": 200.0 + s, "status": "timeout", "min_clearance_m": 0.5, "J_fine_step_rel_error": 0.02,
                 "gains": {**GAINS, "k_mx": 0.001 + 0.005}}
        elif variant == "tviw":  # arrives (and settles) in 3 of 8 runs
            r = {"objective": 150.0 + s, "status": "reached" if s < 3 else "timeout", "min_clearance_m": 0.6}
        elif variant == "sapso":
            r = {"objective": 100.0, "status": "reached", "status_fine_step": "reached", "J_fine_step": 100.0,
                 "min_clearance_m": 0.7 + 0.01 * s}
            if layout == "paper" and s == 7:  # reached at 10 ms, swing at 1 ms: counted as a failure
                r.update(status_fine_step="swing", J_fine_step=500.0, J_fine_step_rel_error=0.8)
        else:
            r = {"objective": 100.0, "status": "reached", "min_clearance_m": 0.9}
        out.append({"gains": GAINS, "evaluations": 5000, **r})  # the paper's budget: issue 19's target applies
    return out


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("findings")
    spec = {(lay, v): _runs(v, lay) for lay in ("paper", "sparse") for v in ("classic", "tviw", "sapso", "de")}
    fake_study(root / "jobs", spec)
    out = root / "report"
    rp.build_report([root / "jobs"], out)
    return out


def _findings(readme: str) -> list[str]:
    block = readme.split("## Findings\n\n")[1].split("\n\n")[0]
    return [x[2:] for x in unwrap_markdown(block).split("\n") if x.startswith("* ")]


def test_the_readme_opens_with_findings_and_no_line_is_over_300_characters(study):
    readme = (study / "README.md").read_text()
    assert readme.index("## Findings") < readme.index("## Setting") < readme.index("## Layout `paper`")
    assert long_lines(readme) == [] and long_lines((study / "SUMMARY.md").read_text()) == []
    found = _findings(readme)
    assert 1 <= len(found) <= MAX_SENTENCES and all(len(x) <= MAX_LINE for x in found)
    assert found[0] == "Delivered the payload (1 ms status reached) in every run on every layout: DE (baseline) (16/16)."
    assert found[1] == ("Delivered in some runs but not all (delivered/runs per layout): PSO-TVIW paper 3/8, sparse 3/8; "
                        "SAPSO paper 7/8, sparse 8/8.")
    assert found[2] == "Delivered in no run: classic PSO (0/16: 16 timeout)."
    assert found[3] == ("Issue 19's target on `paper` (each PSO variant delivers in at least 90 % of its runs, 18 of "
                        "20): missed by classic PSO, PSO-TVIW and SAPSO: classic PSO 0/8 (needs 8); PSO-TVIW 3/8 "
                        "(needs 8); SAPSO 7/8 (needs 8).")
    assert found[4] == ("Highest success rate against J* (within 0.1 %, 1 ms status counted, 95 % Wilson): paper: "
                        "DE (baseline) 8/8 = 100 % [68, 100]; sparse: tied at 8/8 = 100 % [68, 100]: SAPSO and DE "
                        "(baseline).")
    assert any(x.startswith("Flown again at dt = 1 ms, 1 of 16 final flights change status (reached -> swing: 1)")
               for x in found)
    # classic's 16 flights and SAPSO's swing flight have J errors above 1 %: 17 of the 32 that recorded one
    assert any(re.search(r"\d+ of \d+ final flights have a J error above 1 % against dt = 1 ms \(issue 19's "
                         r"target, at most 1 % of them: missed\)", x) for x in found), found
    assert found[-1].startswith("No gain sits on a bound of the searched box in more than 50 %")  # classic's k_mx: 25 %


def test_the_delivery_target_counts_the_runs_each_pso_variant_needs():
    from pso_payload.report.paper.findings import target_sentence

    res = pd.DataFrame({"layout": ["paper"] * 4 + ["sparse"], "variant": ["classic", "tviw", "sapso", "de", "classic"],
                        "n": [20, 20, 19, 20, 20], "delivered": [18, 20, 17, 0, 0]})
    df = pd.DataFrame({"layout": res.layout, "variant": res.variant, "evaluations": 5000})  # one job per cell suffices
    assert target_sentence(res, df) == ("Issue 19's target on `paper` (each PSO variant delivers in at least 90 % of its "
                                    "runs, 18 of 20): missed by SAPSO: classic PSO 18/20 (needs 18); PSO-TVIW 20/20 "
                                    "(needs 18); SAPSO 17/19 (needs 18).")  # ceil(0.9 x 19) = 18: one short
    res.loc[2, "delivered"] = 18
    assert target_sentence(res, df).startswith("Issue 19's target on `paper` (each PSO variant delivers in at least 90 % "
                                               "of its runs, 18 of 20): met: ")  # DE's 0/20 does not count: not a PSO
    assert target_sentence(res[res.layout == "sparse"], df) is None
    quick = df.assign(evaluations=np.where(df.variant == "tviw", 18, 5000))  # one PSO run at another budget
    assert target_sentence(res, quick) is None  # the target is about the paper's budget: not claimed either way


def test_the_findings_table_counts_delivery_and_success_with_wilson_intervals(study):
    readme = (study / "README.md").read_text()
    lo, hi = wilson(7, 8)
    row = f"| paper | SAPSO | 7/8 = 88 % [{100 * lo:.0f}, {100 * hi:.0f}] | 7/8 = 88 % [{100 * lo:.0f}, {100 * hi:.0f}] |"
    assert row in readme  # the flight that swings at 1 ms is neither delivered nor a success
    assert "| paper | classic PSO | 0/8 = 0 % [0, 32] | 0/8 = 0 % [0, 32] | 104 % | 0 |" in readme
    assert "| paper | PSO-TVIW | 3/8 = 38 % [14, 69] | 0/8 = 0 % [0, 32] |" in readme
    res = pd.read_csv(study / "results.csv").set_index(["layout", "variant"])
    assert res.loc[("paper", "sapso"), "delivered"] == 7 and res.loc[("paper", "sapso"), "reached"] == 8
    assert res.loc[("paper", "sapso"), "changed_at_fine_step"] == 1 and res.loc[("paper", "sapso"), "counted_swing"] == 1


def test_gains_on_the_bounds_are_a_table_and_a_sentence(study):
    readme = (study / "README.md").read_text()
    section = readme.split("## Gains on the bounds\n\n")[1].split("\n## ")[0]
    assert "k_mx on its lower bound" not in section  # classic only: 8 of 32 final gains per layout, not most
    assert "| paper | 32 | linear [0.001, 1] | 25.0 % / 0 % |" in section
    t = pd.read_csv(study / "bounds.csv").set_index(["layout", "gain"])
    assert t.loc[("paper", "k_mx"), "at_lower"] == 8 and t.loc[("paper", "k_my"), "at_lower"] == 0


def test_a_gain_on_a_bound_is_measured_in_the_search_coordinates():
    rows = [{"layout": "paper", "variant": "de", "seed": s, **GAINS, "k_mx": 1.1e-4, "k_tz": 9.0,
             "search_space": "log", "gain_lower": 1e-4, "gain_upper": [10.0] * 6} for s in range(3)]
    t = cb.bounds_table(pd.DataFrame(rows), ["paper"]).set_index("gain")
    assert t.loc["k_mx", "share_at_lower"] == 1.0  # log10: 0.04 decades of 5 from the bound, inside 1 %
    assert t.loc["k_tz", "share_at_upper"] == 1.0 and t.loc["k_tx", "share_at_lower"] == 0.0
    lin = cb.bounds_table(pd.DataFrame([{**r, "search_space": "linear"} for r in rows]), ["paper"]).set_index("gain")
    assert lin.loc["k_tz", "share_at_upper"] == 0.0  # 9 of [1e-4, 10] is 10 % from the upper bound in gain units
    assert cb.bounds_sentence(t.reset_index()).endswith(
        "k_mx on its lower bound (paper 100 %); k_tz on its upper bound (paper 100 %): there the box, not J, decides "
        "that gain.")
    with pytest.raises(ValueError, match="search_space: 'cubic', allowed: log, linear"):
        cb.box_of({"search_space": "cubic"})


def test_the_1_ms_status_counts_and_old_jobs_fall_back_to_the_status():
    df = pd.DataFrame({"status": ["reached", "timeout", "reached", "reached"],
                       "status_fine_step": ["swing", "reached", None, "reached"],
                       "objective": [100.0, 130.0, 100.05, 100.0], "J_ref": [400.0, 100.02, np.nan, 100.3],
                       "J_rel_error": [0.75, 0.3, np.nan, 0.003]})
    assert list(dl.delivered(df)) == [False, True, True, True]
    assert list(dl.succeeded(df, 100.0)) == [False, True, True, True]  # the 1 ms J where the status changed
    h = dl.honesty(df)
    assert (h["changed"], h["recorded"], h["large_error"], h["error_known"]) == (2, 3, 2, 3)
    assert h["how"] == {"reached -> swing": 1, "timeout -> reached": 1}
    # the flights above 1 % by their counted status, and the share among the delivered flights alone
    assert h["large_by_status"] == {"reached": 1, "swing": 1}
    assert (h["delivered_known"], h["delivered_large"]) == (2, 1)
    assert pf.large_error_detail(h) == (" (by status: reached 1, swing 1; among the 2 delivered flights 1 (50.0 %); "
                                        "1 of them ended early by a failure, whose J holds the error from that moment "
                                        "for the rest of the horizon, so a failure declared at another time at 1 ms "
                                        "moves J)")
    calm = dl.honesty(df.assign(J_rel_error=[0.001, 0.3, np.nan, 0.003]))
    assert pf.large_error_detail(calm) == " (by status: reached 1; among the 2 delivered flights 1 (50.0 %))"
    assert pf.large_error_detail(dl.honesty(df.assign(J_rel_error=0.0))) == ""


# --------------------------------------------------------------------------- one rule for numerical error (25.3)


def test_the_fig3_claims_use_the_paired_rule_of_the_stats_table():
    n = 20
    rows = []
    for s in range(n):  # classic and SAPSO differ by 1e-5 per pair, within J's error; TVIW far below both
        rows += [{"seed": s, "variant": "sapso", "J": 1000.0 + 10 * s}, {"seed": s, "variant": "classic",
                 "J": 1000.0 + 10 * s + (1e-5 if s < 6 else -1e-5)}, {"seed": s, "variant": "tviw", "J": 500.0 + s}]
    st = rs.compare_variants(pd.DataFrame(rows), "J", ["classic", "tviw", "sapso"], pair_on=("seed",), family="L",
                             rel_error={"classic": 1e-3, "sapso": 1e-3, "tviw": 1e-3})
    fin = {"classic": 1229.8, "sapso": 1000.0, "tviw": 600.0}  # the medians differ by 229.8, far above the error
    tie = rt.paired_rule(st, "L")
    assert tie("classic", "sapso") and not tie("classic", "tviw")
    text = rt.fig3_claims(fin, ["classic", "tviw", "sapso"], tie)
    assert text.startswith("classic PSO ends highest among the PSO variants (within numerical error of SAPSO: cannot "
                           "be told apart); SAPSO does not end lowest (PSO-TVIW does) (unlike the paper)")
    assert "SAPSO 1000.0 (+66.7 %)" in rt.fig3_ranking(fin, tie) and "within numerical error of PSO-TVIW" not in \
        rt.fig3_ranking(fin, tie)
    same = rt.fig3_claims({"classic": 5.0, "sapso": 5.0, "tviw": 1.0}, ["classic", "tviw", "sapso"])
    assert same.startswith("classic PSO ends highest among the PSO variants (within numerical error of SAPSO")


# --------------------------------------------------------------------------- ties, small samples, pooled medians


def test_ties_are_named_not_ranked():
    r = pd.DataFrame({"successes": [10, 10, 4], "n": [10, 10, 10], "success_rate": [1.0, 1.0, 0.4]},
                     index=["de", "cmaes", "random"])
    assert rt.highest(r) == "Tied highest at 10/10: DE (baseline) and CMA-ES (baseline) (no one variant is highest)"
    assert rt.highest(r.drop("cmaes")) == "Highest: DE (baseline)"


def test_settling_claims_say_how_many_seeds_settled(study):
    readme = (study / "README.md").read_text()
    paper = readme.split("## Layout `paper`")[1].split("## Layout `sparse`")[0]
    assert "classic PSO never settled (0/8)" in paper and "PSO-TVIW 30.00 s (3/8)" in paper
    assert "the median of PSO-TVIW rests on fewer than 6 settled seeds" in paper  # classic has none: "never settled"
    assert "Tied highest" not in paper and "Highest: DE (baseline)" in paper
    assert "Tied highest at 8/8: SAPSO and DE (baseline) (no one variant is highest)" in readme.split(
        "## Layout `sparse`")[1]


def test_summary_medians_are_pooled_over_all_flights(study):
    summary = (study / "SUMMARY.md").read_text()
    paper = next(x for x in unwrap_markdown(summary).splitlines() if x.startswith("* **`paper`**"))
    pooled = np.median([0.5] * 8 + [0.6] * 8 + [0.7 + 0.01 * s for s in range(8)] + [0.9] * 8)
    per_variant = np.median([0.5, 0.6, np.median([0.7 + 0.01 * s for s in range(8)]), 0.9])
    assert pooled != per_variant and f"(pooled over the 32 flights) median {pooled:.3f} m" in paper
    assert summary.index("**Findings**") < summary.index("| layout | optimiser |") < summary.index("**Per layout**")


def test_fit_cuts_a_long_list_and_counts_the_rest():
    s = fit("Head: ", [f"item {k} " + "x" * 40 for k in range(20)])
    assert len(s) <= MAX_LINE and re.search(r"and \d+ more \(tables below\)\.$", s)
    assert fit("Head: ", ["a", "b"]) == "Head: a; b."


def test_wrap_keeps_list_items_and_tables():
    line = "* " + " ".join(["word"] * 100) + " * not a list 1. nor a number"
    out = wrap_markdown(line, 80).split("\n")
    assert all(len(x) <= 80 for x in out) and all(x.startswith("  ") for x in out[1:])
    assert not any(re.match(r"^\s*([*+-]|\d+[.)])\s", x) for x in out[1:])
    table = "| " + " | ".join(["cell"] * 100) + " |"
    assert wrap_markdown(table, 80) == table and math.isfinite(len(table))


def test_the_error_split_is_not_claimed_for_jobs_that_did_not_record_it(study):
    readme = unwrap_markdown((study / "README.md").read_text())
    assert "These jobs did not record J with the plant alone at 1 ms" in readme


def test_the_error_split_counts_the_integration_share_from_the_recorded_columns():
    """3 flights above 1 % against everything at 1 ms; with the plant alone at 1 ms one of them (2.5 %) and one
    other flight changes status; a job without the columns is not counted in the split."""
    df = pd.DataFrame({
        "status": ["reached", "reached", "timeout", "reached", "reached"],
        "status_fine_step": ["reached", "reached", "timeout", "reached", None],
        "J_rel_error": [0.05, 0.03, 0.02, 0.001, 0.002],
        "J_plant_rel_error": [0.025, 0.0001, 0.00002, 0.0003, np.nan],
        "status_fine_plant": ["reached", "reached", "swing", "reached", None],
        "objective": [1.0] * 5,
    })
    h = dl.honesty(df)
    assert (h["large_error"], h["plant_known"], h["plant_large"], h["plant_changed"]) == (3, 4, 1, 1)
    assert h["plant_max"] == 0.025
    s = pf.split_sentence(h)
    assert "1 of 4 final flights have a J error above 1 % (largest 2.50 %) and 1 end with another status" in s
    assert h["sampling_only"] == 2
    assert "2 of the 3 flights above 1 % against everything at 1 ms are not above it here" in s
    h0 = dl.honesty(df.assign(J_rel_error=0.001))  # no flight above 1 % against everything at 1 ms
    assert h0["sampling_only"] == 0 and "are not above it here" not in pf.split_sentence(h0)

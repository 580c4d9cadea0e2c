"""The planners report's ranking: the best planner of a family by rates (not counts, since planners may have
different numbers of evaluated seeds), one that meets issue 20's target first."""

from __future__ import annotations

import pandas as pd

from pso_payload.report.planners.numbers import best_planner, meets_target


def _row(planner, n, delivered, collisions, swing, layout="dense"):
    return {"layout": layout, "planner": planner, "n": n, "delivered": delivered, "collisions": collisions,
            "swing": swing, "delivered_rate": delivered / n, "collisions_rate": collisions / n,
            "swing_rate": swing / n}


def test_best_by_rate_not_count():
    # the partial planners study of 2026-12-17: cbf 174/200 delivered, all 97/100 (one seed evaluated)
    rows = pd.DataFrame([_row("paper", 200, 0, 23, 4), _row("cbf", 200, 174, 0, 25), _row("all", 100, 97, 1, 0)])
    assert best_planner(rows, "dense") == "all"


def test_target_first_then_collisions():
    rows = pd.DataFrame([_row("a", 100, 99, 2, 0), _row("b", 100, 95, 1, 0), _row("c", 100, 95, 0, 0),
                         _row("d", 100, 100, 0, 1)])
    assert [meets_target(r) for r in rows.to_dict("records")] == [False, True, True, False]
    assert best_planner(rows, "dense") == "c"  # meets it, same delivery as b, fewer collisions
    assert best_planner(rows.iloc[[0, 3]], "dense") == "d"  # neither meets it: the highest delivery rate
    assert best_planner(rows, "paper") is None


def test_target_edges():
    assert meets_target(_row("x", 100, 95, 1, 0))  # 95 % and 1 % are inside the target
    assert not meets_target(_row("x", 100, 94, 0, 0))
    assert not meets_target(_row("x", 100, 96, 2, 0))
    assert not meets_target(_row("x", 100, 100, 0, 1))


def test_shortfalls_name_each_missed_criterion():
    from pso_payload.report.planners.numbers import shortfalls

    assert shortfalls(_row("x", 100, 95, 1, 0)) == []
    assert shortfalls(_row("x", 200, 174, 0, 25)) == ["delivery 87.0 % < 95 %", "25 swing failures"]
    assert shortfalls(_row("x", 200, 82, 51, 1)) == ["delivery 41.0 % < 95 %", "collision 25.5 % > 1 %",
                                                     "1 swing failure"]


def test_table_counts_every_outcome_apart():
    from pso_payload.report.planners.numbers import table

    st = ["reached"] * 5 + ["collision"] * 2 + ["swing", "timeout", "timeout", "stuck", "diverged"]
    flights = pd.DataFrame({"layout": "dense", "planner": "cbf", "seed": 0, "path": "j",
                            "scenario_seed": range(len(st)), "status_used": st, "settling_time_s": 30.0})
    r = table(flights).iloc[0]
    assert (r.n, r.delivered, r.collisions, r.swing, r.timeouts, r.stuck, r.diverged) == (12, 5, 2, 1, 2, 1, 1)
    assert r.delivered + r.collisions + r.swing + r.timeouts + r.stuck + r.diverged == r.n


def test_per_seed_ranges_and_delivery_time_against_the_paper():
    from pso_payload.report.planners.build import best_detail
    from pso_payload.report.planners.numbers import table

    rows = []
    for seed, (n_ok, n_coll) in enumerate([(97, 0), (97, 1)]):  # all: 97 % on each seed, 0 and 1 collision
        st = ["reached"] * n_ok + ["collision"] * n_coll + ["timeout"] * (100 - n_ok - n_coll)
        rows += [{"planner": "all", "seed": seed, "scenario_seed": k, "status_used": s,
                  "settling_time_s": 30.0 + seed} for k, s in enumerate(st)]
        rows += [{"planner": "paper", "seed": seed, "scenario_seed": k, "status_used": "stuck" if k else "reached",
                  "settling_time_s": 40.0} for k in range(100)]
    flights = pd.DataFrame(rows).assign(layout="dense", path=lambda d: d.planner + d.seed.astype(str))
    t = table(flights)
    r = t[t.planner == "all"].iloc[0]
    assert (r.delivered_seed_min, r.delivered_seed_max, r.collisions_seed_min, r.collisions_seed_max) == \
        (0.97, 0.97, 0.0, 0.01)
    line = best_detail(t.set_index("planner"), "all", "dense")
    assert line == ("Per seed (2 seeds, 100 held-out scenarios each), all on `dense` delivers 97.0 % on every seed "
                    "and collides in 0 % to 1.00 %; median delivery time 30.5 s (the paper's leader 40.0 s on the "
                    "flights it delivers).")


def test_provenance_names_the_jobs_commits_and_flags_mixed_code():
    from pso_payload.report.planners.build import provenance

    flights = pd.DataFrame({"path": ["a", "a", "b", "c"], "git_commit": ["x1", "x1", "x1", "y2"],
                            "evaluation_commit": ["z3", "z3", "not recorded", "z3"],
                            "package_version": "0.1.0", "particles": "20", "iterations": "20", "train_scenarios": "8"})
    lines = provenance(flights, ["multirun/planners"])
    assert lines[0].startswith("* built by `python -m pso_payload.report.planners multirun/planners --out ...`")
    assert lines[1] == "* jobs from commit(s): `x1` (2); `y2` (1) **(mixed code versions)**;"
    assert lines[2] == "* held-out evaluations flown by commit(s): `not recorded` (1); `z3` (2);"  # per job, not flight
    assert lines[4] == "* budget per job: 20 x 20 (3); K = `8` (3)."
    one = provenance(flights[flights.path != "c"], ["m"])
    assert one[1] == "* jobs from commit(s): `x1` (2);"

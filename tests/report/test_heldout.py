"""core/heldout.py: the counted status of a held-out flight and the split of its 1 ms status changes, shared by the
generalisation and planners reports."""

from __future__ import annotations

import pandas as pd

from pso_payload.report.core.heldout import NOT_RECORDED, change_line, flown_by, status_used


def test_the_1ms_status_is_counted_only_where_it_was_recorded():
    f = pd.DataFrame({"status": ["reached", "collision", "timeout", "reached"],
                      "status_fine_step": ["collision", None, "", "reached"]})
    # a missing or empty 1 ms status (an older evaluation) is no status: the 10 ms one is counted there
    assert list(status_used(f)) == ["collision", "collision", "timeout", "reached"]
    assert list(status_used(f.drop(columns="status_fine_step"))) == list(f.status)


def test_change_line_splits_the_changes_into_integration_and_sampling():
    f = pd.DataFrame({"status": ["reached"] * 4 + ["collision"],
                      "status_fine_step": ["collision", "timeout", "reached", "reached", "collision"],
                      "status_fine_plant": ["collision", "reached", "reached", "reached", "collision"]})
    (line,) = change_line(f)
    assert line.startswith("Of the 5 held-out flights flown again at dt = 1 ms, 2 (40 %) end with another status")
    assert "1 of the 5 flights that recorded it do, 1 of the 2 changed ones among them: the other 1 change with " \
           "the controllers' sampling" in line
    (old,) = change_line(f.drop(columns="status_fine_plant"))
    assert old.endswith("with only the plant at 1 ms: not recorded by these evaluations.")
    assert change_line(f.drop(columns=["status_fine_step", "status_fine_plant"])) == []
    # a small share keeps two significant digits (1 of 12,000 is not "0.0 %")
    one = pd.DataFrame({"status": ["reached"] * 12000, "status_fine_step": ["collision"] + ["reached"] * 11999})
    assert "1 (0.0083 %) end with another status" in change_line(one)[0]


def test_flown_by_names_the_evaluating_commit_or_says_it_is_not_recorded():
    assert flown_by({"evaluation_commit": "abc"}) == "abc"
    assert flown_by({}) == flown_by({"evaluation_commit": None}) == NOT_RECORDED

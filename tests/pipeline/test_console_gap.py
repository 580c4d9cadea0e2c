"""The end-of-run summary gives each job's gap to the layout's best known J and whether it delivered (issue 23.2)."""

import json
from pathlib import Path

from pso_payload.pipeline import best_known
from pso_payload.pipeline import console as sm
from pso_payload.pipeline.jobdir import JobSummary

CONFIG = {"sim": {"dt": 0.01}, "layout": {"name": "paper"}, "variant": {"name": "classic"}, "budget": {"particles": 50},
          "seed": 0}


def row(job, J, status="reached", config=CONFIG, layout="paper", status_fine_step=None):
    s = JobSummary(layout=layout, J=J, objective=J, status=status, complete=True, config=config,
                   status_fine_step=status_fine_step)
    return sm.Row(job, Path(job), status, True, None, False, s)


def reference_file(tmp_path, entry_config):
    f = tmp_path / "best_known.json"
    entry = {"J": 10000.0, **({"config": entry_config} if entry_config is not None else {})}
    f.write_text(json.dumps({"layouts": {"paper": entry}}))
    return f


def test_the_gap_and_delivery_per_job(tmp_path):
    ref = best_known.problem({**CONFIG, "variant": {"name": "de"}, "seed": 7})  # another optimiser: the same problem
    f = reference_file(tmp_path, ref)
    other = {**CONFIG, "sim": {"dt": 0.005}}
    rows = [row("a", 33400.0, status="timeout"), row("b", 10050.0), row("c", 10050.0, config=other),
            row("d", 10010.0, status_fine_step="swing"), row("e", 5.0, layout="dense")]
    text = sm.render(rows, tmp_path, "multirun", reference=f)
    lines = {ln.split()[0]: ln for ln in text.splitlines() if ln.startswith("  ") and ln.split()[0] in "abcde"}
    assert " no " in lines["a"] and "+234 %" in lines["a"]
    assert " yes " in lines["b"] and "+0.5 %" in lines["b"]
    assert "+0.5 %" not in lines["c"]  # J* of other settings: no gap
    assert "no (at 1 ms: swing)" in lines["d"]
    assert "%" not in lines["e"]  # no J* for the layout
    assert f"J* the best known J of the layout in {f}" in text
    assert "J* was found with other settings" in text


def test_a_file_without_settings_marks_the_gap_unchecked(tmp_path):
    text = sm.render([row("a", 12000.0)], tmp_path, "run", reference=reference_file(tmp_path, None))
    assert "+20 % (?)" in text and "does not record the settings" in text


def test_no_or_broken_file_shows_no_gap(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    for f in (tmp_path / "missing.json", bad):
        text = sm.render([row("a", 12000.0)], tmp_path, "run", reference=f)
        assert "no best known J" in text and "%" not in text.split("gap to J*:")[0].splitlines()[-1]

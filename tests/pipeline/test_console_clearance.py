"""The end-of-run summary says whether every final flight kept the collision margin (pipeline/console.py)."""

from pathlib import Path

from pso_payload.pipeline import console as sm
from pso_payload.pipeline.jobdir import JobSummary


def row(job, clear, margin=0.5, complete=True, status="reached"):
    return sm.Row(job, Path(job), status, complete, None, False,
                  JobSummary(min_clearance_m=clear, collision_margin_m=margin, complete=complete))


def test_every_flight_kept_the_margin():
    lines = sm.clearance_lines([row("a", 0.62), row("b", 1.9)])
    assert lines == ["clearance: every final flight kept the collision margin (sim.collision_margin = 0.5 m); "
                     "smallest clearance 0.62 m"]


def test_a_flight_below_the_margin_is_named():
    lines = sm.clearance_lines([row("a", 0.62), row("b", 0.31, status="collision"), row("c", None, complete=False)])
    assert lines == ["clearance: 1 of 2 final flight(s) came closer than the collision margin (0.5 m): b (they collided)"]


def test_nothing_flown_says_nothing():
    assert sm.clearance_lines([row("c", None, complete=False)]) == []


def test_every_status_meaning_names_real_config_keys():
    """The legends the runs table, the end-of-run summary and the report print name keys that exist."""
    import re

    from omegaconf import OmegaConf

    from pso_payload.pipeline.config import compose
    from pso_payload.pipeline.console import STATUS_MEANING
    from pso_payload.sim.settings import STATUS

    cfg = compose([])
    for status, text in STATUS_MEANING.items():
        for key in re.findall(r"\b(?:sim|planner|cost|pso|layout|vehicle)\.[a-z_]+", text):
            assert OmegaConf.select(cfg, key) is not None, (status, key)
    assert set(STATUS) <= set(STATUS_MEANING)  # every flight status is explained
    assert "sim.swing_limit" in STATUS_MEANING["swing"]

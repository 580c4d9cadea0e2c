"""The end-of-run summary says whether every final flight kept the collision margin (pipeline/summary.py)."""

from pso_payload.pipeline import summary as sm


def row(job, clear, margin=0.5, complete=True, status="reached"):
    return {"job": job, "complete": complete, "status": status, "min_clearance_m": clear, "collision_margin_m": margin}


def test_every_flight_kept_the_margin():
    lines = sm.clearance_lines([row("a", 0.62), row("b", 1.9)])
    assert lines == ["clearance: every final flight kept the collision margin (sim.collision_margin = 0.5 m); "
                     "smallest clearance 0.62 m"]


def test_a_flight_below_the_margin_is_named():
    lines = sm.clearance_lines([row("a", 0.62), row("b", 0.31, status="collision"), row("c", None, complete=False)])
    assert lines == ["clearance: 1 of 2 final flight(s) came closer than the collision margin (0.5 m): b (they collided)"]


def test_nothing_flown_says_nothing():
    assert sm.clearance_lines([row("c", None, complete=False)]) == []

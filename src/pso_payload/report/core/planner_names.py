"""Which leader (planner, conf/planner/) a job flew, for the reports (issue 20): a name from its resolved config.

``paper`` with every option off (the paper's IAPF leader, §III.A.1), ``all`` with the three options of issue 20
on (whole-body clearance, CBF safety filter, ZV input shaper), else the options on joined by ``+``; ``_tuned``
appended when the job tuned planner parameters beside the six gains (``planner.tune``). A job whose summary
carries no resolved config (synthetic or older jobs) flew the paper's leader.
"""

from __future__ import annotations

DESCRIPTION = {"paper": "the paper's IAPF leader (§III.A.1)",
               "all": "whole-body clearance, a CBF safety filter and a ZV input shaper (issue 20, docs/model.md §16)"}


def planner_name(planner: dict) -> str:
    """The planner's name from its config keys (module docstring)."""
    on = [name for name, value in (("whole_body", planner.get("whole_body")), ("cbf", planner.get("cbf")),
                                   ("zv", planner.get("shaper") == "zv")) if value]
    name = "paper" if not on else "all" if len(on) == 3 else "+".join(on)
    return f"{name}_tuned" if planner.get("tune") else name


def job_planner(summary: dict) -> str:
    """The planner name of one job's summary.json (its ``config.planner``; ``paper`` without one)."""
    return planner_name(((summary.get("config") or {}).get("planner")) or {})


def describe(name: str) -> str:
    """``name`` with what it is, for a sentence."""
    return f"`{name}`, {DESCRIPTION[name]}" if name in DESCRIPTION else f"`{name}`, planner options of conf/planner/"

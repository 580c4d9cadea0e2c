"""Named settings: the paper's experiment taken literally, as this project first rebuilt it.

``paper_literal()`` is the setting of ``experiment=paper_literal`` (conf/experiment/paper_literal.yaml):
no collision margin, no swing limit, no ground, the paper's J alone (cost=time), the leader at
2 m/s and 2 m/s^2 with the field evaluated at the leader, early stop at 5 cm / 5 cm/s, a fixed 80 s horizon. It
reproduces the previous reports/paper bitwise (tests/sim/test_regression.py) and its numbers within
their numerical error. The defaults (the dataclasses' own) are the safety-aware benchmark;
docs/model.md says what changed and why.
"""

from __future__ import annotations

from .closed_loop import Setup
from .control import ControlParams
from .cost import CostConfig
from .leader import LeaderParams
from .plant import VehicleParams
from .sim_config import SimConfig

LITERAL_SIM = dict(collision_margin=0.0, swing_limit=float("inf"), ground=False, stop_radius=0.05, stop_speed=0.05,
                   horizon_mode="fixed", horizon=80.0)
LITERAL_PLANNER = dict(v_max=2.0, a_max=2.0, feedback="leader")
LITERAL_COST = dict(kind="time")


def paper_literal(**sim_overrides) -> Setup:
    """The literal paper setting (see the module docstring); ``sim_overrides`` replace SimConfig fields."""
    return Setup(vehicle=VehicleParams(), control=ControlParams(), planner=LeaderParams(**LITERAL_PLANNER),
                 sim=SimConfig(**{**LITERAL_SIM, **sim_overrides}), cost=CostConfig(**LITERAL_COST))

"""The search space per dimension (issue 20 item 2): the six gains and tuned planner parameters (cbf_gamma
[1/s], cbf_margin [m]) each on its own box, in the same space; the unit-box round trip holds per dimension."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pso_payload.optim.space import SearchSpace

SIX_LOG = ((1e-4,) * 6, (10.0,) * 6)
TUNED = ((0.05, 0.01), (50.0, 2.0))  # cbf_gamma, cbf_margin (conf/planner/cbf_tuned.yaml)


def _space(kind):
    return SearchSpace(kind, SIX_LOG[0] + TUNED[0], SIX_LOG[1] + TUNED[1], dims=8)


@settings(max_examples=200, deadline=None)
@given(kind=st.sampled_from(["log", "linear"]), u=st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8))
def test_unit_round_trip_per_dimension(kind, u):
    s = _space(kind)
    u = np.array([u])
    g = s.from_unit(u)
    lo, hi = s.gain_bounds
    assert np.all(g >= lo) and np.all(g <= hi)  # each column inside its own box
    np.testing.assert_allclose(s.to_unit(g), u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.from_unit(s.to_unit(g)), g, rtol=1e-12, atol=0)


@settings(max_examples=100, deadline=None)
@given(kind=st.sampled_from(["log", "linear"]), k=st.integers(0, 7))
def test_the_unit_boxs_faces_are_each_dimensions_bounds_exactly(kind, k):
    s = _space(kind)
    lo, hi = s.gain_bounds
    u = np.full((1, 8), 0.5)
    u[0, k] = 0.0
    assert s.from_unit(u)[0, k] == lo[k]
    u[0, k] = 1.0
    assert s.from_unit(u)[0, k] == hi[k]


def test_log_is_per_dimension_log10_of_its_own_box():
    s = _space("log")
    np.testing.assert_allclose(s.box()[6], np.log10([0.05, 50.0]))
    np.testing.assert_allclose(s.box()[7], np.log10([0.01, 2.0]))
    mid = s.from_unit(np.full((1, 8), 0.5))[0]  # the middle of a log box is the geometric mean of its bounds
    np.testing.assert_allclose(mid[6:], np.sqrt(np.array(TUNED[0]) * np.array(TUNED[1])), rtol=1e-12)

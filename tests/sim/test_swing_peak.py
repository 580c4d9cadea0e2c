"""steps.below_peak: the kernels skip a step's swing atan2 only where it certainly is no new peak (docs/model.md §15)."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from pso_payload.sim.steps import SWING_MARGIN, below_peak

legs = st.floats(0.0, 3.0, allow_nan=False)
down = st.floats(1e-6, 3.0, allow_nan=False)


@settings(max_examples=2000, deadline=None)
@given(h=legs, v=down, hp=legs, vp=down)
def test_a_skipped_swing_is_never_above_the_peak(h, v, hp, vp):
    if below_peak(h, v, hp, vp):
        assert math.atan2(h, v) <= math.atan2(hp, vp)


@settings(max_examples=500, deadline=None)
@given(hp=st.floats(1e-3, 3.0), vp=st.floats(1e-3, 3.0), shrink=st.floats(0.0, 1.0))
def test_only_a_clear_margin_skips(hp, vp, shrink):
    """A swing within the margin of the peak (by tan) is computed; one clearly below it is skipped."""
    h = hp * (1.0 - shrink * SWING_MARGIN * 0.5)
    assert not below_peak(h, vp, hp, vp)
    assert below_peak(hp * (1.0 - 1e-6), vp, hp, vp)


def test_at_or_above_the_horizontal_or_without_a_peak_nothing_is_skipped():
    assert not below_peak(0.1, 0.0, 1.0, 1.0)  # the payload level with the quadrotor
    assert not below_peak(0.1, -0.5, 1.0, 1.0)  # above it
    assert not below_peak(0.1, 1.0, 1.0, -1.0)  # the peak above the horizontal
    assert not below_peak(0.0, 1.0, 0.0, 1.0)  # the flight's start: no peak yet (0, 1)
    assert not below_peak(math.nan, 1.0, 1.0, 1.0)

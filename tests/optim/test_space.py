"""optim.space.SearchSpace: the box, the two transforms, validation, the wrapped fitness and the result in gains."""

from __future__ import annotations

import numpy as np
import pytest

from pso_payload.optim.base import Budget, Evaluation
from pso_payload.optim.registry import VARIANTS, optimise
from pso_payload.optim.space import SearchSpace

LOWER = (1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3)
UPPER = (10.0, 10.0, 1.0, 30.0, 30.0, 30.0)


def test_log_box_is_log10_of_the_gain_box():
    s = SearchSpace("log", LOWER, UPPER)
    np.testing.assert_array_equal(s.box(), np.log10(np.column_stack([LOWER, UPPER])))
    assert s.box()[0].tolist() == [-4.0, 1.0] and s.box().shape == (6, 2)


def test_scalar_bounds_apply_to_every_gain():
    s = SearchSpace("log", 0.001, 1.0)
    assert s.lower == (0.001,) * 6 and s.upper == (1.0,) * 6
    assert s.box().tolist() == [[-3.0, 0.0]] * 6


def test_round_trip():
    rng = np.random.default_rng(3)
    s = SearchSpace("log", LOWER, UPPER)
    b = s.box()
    z = rng.uniform(b[:, 0], b[:, 1], size=(200, 6))
    g = s.to_gains(z)
    assert np.all(g >= np.array(LOWER)) and np.all(g <= np.array(UPPER))
    np.testing.assert_allclose(s.to_search(g), z, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s.to_gains(s.to_search(g)), g, rtol=1e-14)
    # a gain of 0.01 is z = -2, one decade is one unit of z
    np.testing.assert_allclose(s.to_gains(np.full((1, 6), -2.0)), 0.01, rtol=1e-15)


def test_box_corners_map_onto_the_gain_box_exactly():
    s = SearchSpace("log", (0.0003,) * 6, (4.3,) * 6)  # 10**log10(x) misses these by an ulp unclipped
    g = s.to_gains(s.box().T)
    assert g[0].tolist() == [0.0003] * 6 and g[1].tolist() == [4.3] * 6


def test_a_point_outside_the_box_stays_outside():
    s = SearchSpace("log", 0.001, 1.0)
    assert s.to_gains(np.full((1, 6), 0.5))[0, 0] == pytest.approx(10 ** 0.5)  # not hidden by the clip


def test_linear_is_the_identity_without_arithmetic():
    s = SearchSpace("linear", 0.001, 1.0)
    z = np.random.default_rng(0).uniform(0.001, 1.0, (5, 6))
    assert s.to_gains(z) is z and s.to_search(z) is z
    assert s.box().tolist() == [[0.001, 1.0]] * 6


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="cube"), r"space must be one of \('log', 'linear'\), got 'cube'"),
    (dict(kind="log", lower=0.0), r"lower must be > 0 for space 'log'"),
    (dict(kind="log", lower=(0.1, 0.1, -1, 0.1, 0.1, 0.1)), r"lower must be > 0"),
    (dict(lower=1.0, upper=1.0), r"lower must be < upper .* dimension\(s\) \[0, 1, 2, 3, 4, 5\]"),
    (dict(lower=(0.001,) * 5), r"lower must be one number \(every gain\) or a list of 6, got 5"),
    (dict(upper=float("inf")), r"upper must hold finite real numbers"),
    (dict(upper=float("nan")), r"upper must hold finite real numbers"),
    (dict(lower="a"), r"lower must hold finite real numbers"),
])
def test_validation_names_the_key(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SearchSpace(**kwargs)


def test_linear_box_may_include_zero():
    assert SearchSpace("linear", 0.0, 1.0).box()[0].tolist() == [0.0, 1.0]


class Recorder:
    """A bounded fitness of gains that records what it was called with."""

    accepts_bound = True

    def __init__(self):
        self.calls = []

    def __call__(self, g, bound=None):
        self.calls.append((g.copy(), None if bound is None else bound.copy()))
        f = np.sum((np.log10(g) + 2.0) ** 2, axis=1)  # minimum at g = 0.01 for every gain
        if bound is None:
            return f
        over = f > bound
        return Evaluation(values=np.where(over, bound + 1.0, f), exact=~over)


def test_wrapped_fitness_takes_search_coordinates_and_keeps_the_bound_protocol():
    s = SearchSpace("log", 1e-4, 10.0)
    inner = Recorder()
    fit = s.wrap(inner)
    assert fit.accepts_bound is True
    assert s.wrap(lambda g: g.sum(axis=1)).accepts_bound is False
    z = np.full((2, 6), -2.0)
    out = fit(z, bound=np.array([1.0, 1.0]))
    np.testing.assert_allclose(inner.calls[0][0], 0.01)
    assert inner.calls[0][1].tolist() == [1.0, 1.0] and out.exact.all()


@pytest.mark.parametrize("variant", [v for v in VARIANTS if v != "ngopt"])
def test_every_optimiser_searches_the_log_box_and_reports_gains(variant):
    s = SearchSpace("log", 1e-4, 10.0)
    inner = Recorder()
    r = s.result_in_gains(optimise(variant, s.wrap(inner), s.box(), Budget(8, 6), np.random.default_rng(0)))
    asked = np.concatenate([c[0] for c in inner.calls])
    lo, hi = s.gain_bounds
    assert np.all(asked >= lo) and np.all(asked <= hi)
    # the result's points are the gains the fitness was asked (gain units), the best one among them
    np.testing.assert_allclose(r.positions.reshape(-1, 6), asked, rtol=1e-15)
    assert any(np.array_equal(r.best_position, a) for a in asked)
    assert np.sum((np.log10(r.best_position) + 2.0) ** 2) == pytest.approx(r.best_fitness, rel=1e-12)
    assert np.all(r.best_position > lo) and np.all(r.best_position < hi)


def test_log_space_finds_a_small_optimum_that_linear_space_misses():
    """The reason for the log space: an optimum at 0.001-0.01 in a box up to 1, on the same budget."""
    def f(g):
        return np.sum((np.log10(g) - np.log10([0.002, 0.002, 0.3, 0.05, 0.05, 0.05])) ** 2, axis=1)

    res = {}
    for kind in ("log", "linear"):
        s = SearchSpace(kind, 0.001, 1.0)
        res[kind] = s.result_in_gains(optimise("classic", s.wrap(f), s.box(), Budget(20, 30),
                                               np.random.default_rng(0))).best_fitness
    assert res["log"] < 0.01 < res["linear"]


def test_linear_result_is_the_unwrapped_run_bitwise():
    s = SearchSpace("linear", 0.001, 1.0)
    inner = Recorder()
    a = optimise("sapso", s.wrap(inner), s.box(), Budget(8, 6), np.random.default_rng(1))
    b = optimise("sapso", Recorder(), np.array([[0.001, 1.0]] * 6), Budget(8, 6), np.random.default_rng(1))
    assert s.result_in_gains(a) is a
    for k in ("positions", "fitness", "exact", "gbest", "best_position", "diversity"):
        assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), k

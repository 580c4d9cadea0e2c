"""Tests for pso_payload.obstacles: numba kernels vs numpy, analytic cases, gradients, segments."""

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pso_payload.sim.obstacles import (
    BOX,
    CYLINDER,
    PACKED_COLUMNS,
    SEGMENT_TOL,
    Obstacles,
    distances,
    min_distance,
    segment_distance,
    signed_distance,
)

coord = st.floats(-20.0, 20.0, allow_nan=False)
size = st.floats(0.3, 6.0)


@st.composite
def obstacle(draw):
    """One random box or cylinder (possibly moving, arbitrary z range)."""
    z_lo = draw(st.floats(-30.0, 5.0))
    z = (z_lo, z_lo + draw(size) * 3)
    c = (draw(coord), draw(coord))
    v = (draw(st.floats(-0.5, 0.5)), draw(st.floats(-0.5, 0.5)))
    if draw(st.booleans()):
        return Obstacles.box(c, (draw(size), draw(size)), z, v)
    return Obstacles.cylinder(c, draw(size), z, v)


point = st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-40, 15))
times = st.floats(0.0, 20.0)


def sd(obs, p, t=0.0, k=0):
    return signed_distance(obs.packed(), k, t, *map(float, p))


def test_packed_layout():
    o = Obstacles.concat(Obstacles.box((1, 2), (3, 4), (-30, 0), (0.1, 0.2)), Obstacles.cylinder((5, 6), 7))
    p = o.packed()
    assert PACKED_COLUMNS == ("kind", "cx", "cy", "hx", "hy", "r", "z_lo", "z_hi", "vx", "vy")
    assert p.shape == (2,) and p.dtype.names == PACKED_COLUMNS
    assert p.dtype["kind"] == np.int64 and all(p.dtype[c] == np.float64 for c in PACKED_COLUMNS[1:])
    assert tuple(p[0].tolist()) == (BOX, 1, 2, 3, 4, 0, -30, 0, 0.1, 0.2)
    assert tuple(p[1].tolist()) == (CYLINDER, 5, 6, 0, 0, 7, -30, 0, 0, 0)
    assert o.n == 2 and list(o.moving) == [True, False] and list(o.static) == [False, True]
    assert Obstacles.empty().packed().shape == (0,)
    assert Obstacles.concat(Obstacles.empty(), o).n == 2


def test_frozen_and_read_only():
    o = Obstacles.box((0, 0), (1, 1))
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.center = np.zeros((1, 2))
    with pytest.raises(ValueError):
        o.center[0, 0] = 5.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(kind=[2]), "kind"),
        (dict(center=[[0.0, 0.0, 0.0]]), "center"),
        (dict(half=[[0.0, 1.0]]), "half"),
        (dict(kind=[CYLINDER], radius=[-1.0]), "radius"),
        (dict(z=[[0.0, -30.0]]), "z"),
        (dict(velocity=[[np.nan, 0.0]]), "velocity"),
        (dict(radius=[1.0, 2.0]), "radius"),
    ],
)
def test_validation_names_field(kwargs, field):
    base = dict(kind=[BOX], center=[[0.0, 0.0]], half=[[1.0, 1.0]], radius=[0.0], z=[[-30.0, 0.0]],
                velocity=[[0.0, 0.0]])
    base.update(kwargs)
    with pytest.raises(ValueError, match=f"Obstacles.{field}"):
        Obstacles(**base)


def test_box_analytic():
    o = Obstacles.box((10, 20), (2, 3), (-30, 0))  # x in [8,12], y in [17,23], z in [-30,0]
    np.testing.assert_allclose(sd(o, (10, 20, -35)), (5, 0, 0, -1))  # above the top face
    np.testing.assert_allclose(sd(o, (10, 20, 1.5)), (1.5, 0, 0, 1))  # below the ground face
    np.testing.assert_allclose(sd(o, (15, 20, -10)), (3, 1, 0, 0))  # side face
    np.testing.assert_allclose(sd(o, (15, 27, -10)), (5, 0.6, 0.8, 0))  # vertical edge
    np.testing.assert_allclose(sd(o, (13, 25, -32)), (3, 1 / 3, 2 / 3, -2 / 3))  # corner
    np.testing.assert_allclose(sd(o, (10, 20, -15)), (-2, 1, 0, 0))  # centre: nearest faces x
    np.testing.assert_allclose(sd(o, (9, 18.5, -29.5)), (-0.5, 0, 0, -1))  # inside, near top
    np.testing.assert_allclose(sd(o, (12, 20, -10))[0], 0.0)  # on the surface


def test_cylinder_analytic():
    o = Obstacles.cylinder((0, 0), 2.0, (-20, 0))
    np.testing.assert_allclose(sd(o, (3, 4, -10)), (3, 0.6, 0.8, 0))  # radial
    np.testing.assert_allclose(sd(o, (1, 0, -23)), (3, 0, 0, -1))  # top cap
    np.testing.assert_allclose(sd(o, (0, 0, -23)), (3, 0, 0, -1))  # on the axis, above
    np.testing.assert_allclose(sd(o, (5, 0, -24)), (5, 0.6, 0, -0.8))  # rim
    np.testing.assert_allclose(sd(o, (0.5, 0, -10)), (-1.5, 1, 0, 0))  # inside, radial nearest
    np.testing.assert_allclose(sd(o, (0, 0, -19)), (-1, 0, 0, -1))  # inside, cap nearest
    r = sd(o, (0, 0, -10))  # on the axis, centre: any unit direction, never NaN
    assert r[0] == pytest.approx(-2.0) and np.all(np.isfinite(r)) and np.linalg.norm(r[1:]) == pytest.approx(1)


@settings(max_examples=300, deadline=None)
@given(obstacle(), point, times)
def test_numba_matches_numpy(o, p, t):
    d_np = distances(o, t, np.array([p]))[0, 0]
    assert sd(o, p, t)[0] == pytest.approx(d_np, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(obstacle(), point, times)
def test_gradient_is_unit_and_finite(o, p, t):
    r = np.array(sd(o, p, t))
    assert np.all(np.isfinite(r))
    assert np.linalg.norm(r[1:]) == pytest.approx(1.0, abs=1e-12)


def _medial_gap(o, p, t):
    """How far p is from the interior medial set (inf outside, where d is C1)."""
    pk = o.packed()[0]
    c = o.centers_at(t)[0]
    dx, dy = p[0] - c[0], p[1] - c[1]
    zc = 0.5 * (pk["z_lo"] + pk["z_hi"])
    qz = abs(p[2] - zc) - 0.5 * (pk["z_hi"] - pk["z_lo"])
    if pk["kind"] == BOX:
        q = sorted([abs(dx) - pk["hx"], abs(dy) - pk["hy"], qz])
        return min(q[2] - q[1], abs(dx), abs(dy), abs(p[2] - zc)) if q[2] < 0 else np.inf
    rho = np.hypot(dx, dy)
    return min(abs(rho - pk["r"] - qz), rho, abs(p[2] - zc)) if max(rho - pk["r"], qz) < 0 else np.inf


@settings(max_examples=300, deadline=None)
@given(obstacle(), point, times)
def test_gradient_matches_finite_difference(o, p, t):
    p = np.array(p)
    d = sd(o, p, t)
    # outside, d is C1 with curvature <= 1/d: keep |d| away from 0 so the FD error h/|d| is small
    assume(abs(d[0]) > 0.05 and _medial_gap(o, p, t) > 1e-3)
    h = 1e-7
    fd = [(sd(o, p + h * e, t)[0] - sd(o, p - h * e, t)[0]) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(d[1:], fd, atol=1e-5)


@settings(max_examples=150, deadline=None)
@given(obstacle(), point, point, times)
def test_segment_distance_vs_dense_sampling(o, a, b, t):
    a, b = np.array(a), np.array(b)
    d = segment_distance(o.packed(), 0, t, *a, *b)
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    dense = distances(o, t, a + s * (b - a))[:, 0]
    spacing = np.linalg.norm(b - a) / 20000  # dense sampling itself is within spacing/2 of the minimum
    assert d <= dense[0] + 1e-12 and d <= dense[-1] + 1e-12
    assert d <= dense.min() + SEGMENT_TOL + 1e-9
    assert d >= dense.min() - 0.5 * spacing - 1e-9


def test_segment_distance_analytic():
    o = Obstacles.box((10, 0), (2, 2), (-30, 0))
    pk = o.packed()
    assert segment_distance(pk, 0, 0.0, 0, -10, -5, 0, 10, -5) == pytest.approx(8.0, abs=SEGMENT_TOL)
    assert segment_distance(pk, 0, 0.0, 0, 0, -5, 20, 0, -5) == pytest.approx(-2.0, abs=SEGMENT_TOL)
    assert segment_distance(pk, 0, 0.0, 3, 3, -5, 3, 3, -5) == pytest.approx(np.hypot(5, 1))  # degenerate


@settings(max_examples=100, deadline=None)
@given(obstacle(), point, times)
def test_moving_obstacle_moves_by_v_t(o, p, t):
    p = np.array(p)
    shifted = p + np.r_[o.velocity[0] * t, 0.0]
    np.testing.assert_allclose(o.centers_at(t), o.center + o.velocity * t)
    assert sd(o, shifted, t)[0] == pytest.approx(sd(o, p, 0.0)[0], abs=1e-9)
    assert distances(o, t, shifted[None])[0, 0] == pytest.approx(distances(o, 0.0, p[None])[0, 0], abs=1e-9)


def test_min_distance():
    o = Obstacles.concat(Obstacles.box((10, 0), (1, 1)), Obstacles.cylinder((0, 5), 1.0, velocity=(0.0, 0.5)),
                         Obstacles.cylinder((-6, 0), 2.0))
    rng = np.random.default_rng(0)
    pts = rng.uniform(-15, 15, (50, 3))
    for t in (0.0, 7.0):
        ref = distances(o, t, pts)
        for p, row in zip(pts, ref):
            d, k = min_distance(o.packed(), t, *p)
            assert d == pytest.approx(row.min(), abs=1e-9) and row[k] == pytest.approx(d, abs=1e-9)
    assert min_distance(Obstacles.empty().packed(), 0.0, 0.0, 0.0, 0.0) == (np.inf, -1)
    assert distances(Obstacles.empty(), 0.0, pts).shape == (50, 0)

"""Tests for pso_payload.layouts: named layouts, determinism, clearance, obstruction, validation."""

from collections import deque

import numpy as np
import pytest

from pso_payload.sim.layouts import (
    LAYOUTS,
    PAPER_TARGET,
    LayoutParams,
    Scenario,
    layout_params,
    make_layout,
    random_layout,
    xy_gap,
)
from pso_payload.sim.obstacles import Obstacles, distances

E3 = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def scenarios():
    return {name: make_layout(name) for name in LAYOUTS}


def key_points(sc):
    return np.array([sc.start, sc.start - 0.75 * E3, sc.target, sc.target - 0.75 * E3])


def test_layout_names():
    assert set(LAYOUTS) >= {"paper", "sparse", "dense", "static"}


@pytest.mark.parametrize("name", LAYOUTS)
def test_named_layout_builds_with_expected_counts(name, scenarios):
    sc, p = scenarios[name], layout_params(name)
    assert isinstance(sc, Scenario) and sc.name == name and sc.seed is not None
    np.testing.assert_array_equal(sc.start, [0, 0, 0])
    np.testing.assert_array_equal(sc.target, [45, 60, -10])
    assert sc.obstacles.n == p.n_static + p.n_moving
    assert sc.obstacles.static.sum() == p.n_static and sc.obstacles.moving.sum() == p.n_moving
    np.testing.assert_array_equal(sc.obstacles.z, np.tile([-30.0, 0.0], (sc.obstacles.n, 1)))


def test_layout_characters(scenarios):
    paper = scenarios["paper"].obstacles
    assert 12 <= paper.static.sum() <= 16 and 4 <= paper.moving.sum() <= 8
    assert scenarios["sparse"].obstacles.n <= 8
    assert scenarios["dense"].obstacles.n >= 30 and layout_params("dense").min_separation >= 4.0
    assert scenarios["static"].obstacles.moving.sum() == 0


@pytest.mark.parametrize("name", LAYOUTS)
def test_deterministic_per_seed(name, scenarios):
    np.testing.assert_array_equal(make_layout(name).obstacles.packed(), scenarios[name].obstacles.packed())
    np.testing.assert_array_equal(make_layout(name, seed=5).obstacles.packed(),
                                  make_layout(name, seed=5).obstacles.packed())
    other = make_layout(name, seed=12345).obstacles.packed()
    assert other.shape != scenarios[name].obstacles.packed().shape or \
        not np.array_equal(other, scenarios[name].obstacles.packed())


@pytest.mark.parametrize("name", LAYOUTS)
@pytest.mark.parametrize("seed", [None, 1, 2])
def test_clearance_and_separation(name, seed):
    sc, p = make_layout(name, seed=seed), layout_params(name)
    o = sc.obstacles
    assert np.all(distances(o, 0.0, key_points(sc)) > max(p.clearance, 2.0))
    pk = o.packed()
    gaps = [xy_gap(pk[i], pk[j]) for i in range(o.n) for j in range(i)]
    assert min(gaps) >= p.min_separation
    # moving obstacles keep clear of the target during the horizon
    ts = np.linspace(0.0, p.moving_horizon, 241)
    tgt = key_points(sc)[2:]
    for t in ts:
        assert np.all(distances(o, t, tgt)[:, o.moving] > p.clearance - 1e-9)


def test_moving_speeds_in_paper_range():
    for seed in range(5):
        o = make_layout("paper", seed=seed).obstacles
        speed = np.linalg.norm(o.velocity[o.moving], axis=1)
        assert np.all((speed >= 0.001) & (speed <= 0.5))
        np.testing.assert_array_equal(o.velocity[o.static], 0.0)
    heading = np.arctan2(o.velocity[o.moving, 1], o.velocity[o.moving, 0])
    assert np.ptp(heading) > 0.5  # random headings, not one direction


@pytest.mark.parametrize("seed", [None, 0, 1, 2, 3])
def test_paper_straight_line_obstructed(seed):
    sc = make_layout("paper", seed=seed)
    s = np.linspace(0.0, 1.0, 3001)[:, None]
    for a, b in ((sc.start, sc.target), (sc.start - 0.75 * E3, sc.target - 0.75 * E3)):
        d = distances(sc.obstacles, 0.0, a + s * (b - a)).min(axis=0)
        assert np.sum((d < 0) & sc.obstacles.static) >= 2


def _connected_xy(sc, inflate=1.5, h=0.5, pad=15.0):
    """Grid BFS at t = 0: can a disc of radius `inflate` go from start to target in x-y?"""
    (x0, x1), (y0, y1) = sc.region
    x0, y0 = min(x0, sc.start[0], sc.target[0]) - pad, min(y0, sc.start[1], sc.target[1]) - pad
    x1, y1 = max(x1, sc.start[0], sc.target[0]) + pad, max(y1, sc.start[1], sc.target[1]) + pad
    xs, ys = np.arange(x0, x1, h), np.arange(y0, y1, h)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, -5.0)])
    free = (distances(sc.obstacles, 0.0, pts).min(axis=1, initial=np.inf) > inflate).reshape(gx.shape)
    idx = lambda p: (int(round((p[0] - x0) / h)), int(round((p[1] - y0) / h)))  # noqa: E731
    s, g = idx(sc.start), idx(sc.target)
    assert free[s] and free[g]
    seen, queue = {s}, deque([s])
    while queue:
        i, j = queue.popleft()
        if (i, j) == g:
            return True
        for n in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1] and free[n] and n not in seen:
                seen.add(n)
                queue.append(n)
    return False


@pytest.mark.parametrize("name", LAYOUTS)
def test_free_corridor_exists(name, scenarios):
    assert _connected_xy(scenarios[name])


def test_blocked_corridor_is_detected():
    wall = Obstacles.box((22.5, 30.0), (1.0, 200.0))
    sc = Scenario("wall", (0, 0, 0), PAPER_TARGET, wall)
    assert not _connected_xy(sc)


def test_xy_gap_exact():
    box = Obstacles.box((0, 0), (1, 2)).packed()[0]
    box2 = Obstacles.box((5, 7), (1, 1)).packed()[0]
    cyl = Obstacles.cylinder((6, 0), 2.0).packed()[0]
    cyl2 = Obstacles.cylinder((6, 8), 1.0).packed()[0]
    assert xy_gap(box, box2) == pytest.approx(5.0)  # corner to corner: (3, 4)
    assert xy_gap(box, cyl) == pytest.approx(3.0) == xy_gap(cyl, box)
    assert xy_gap(cyl, cyl2) == pytest.approx(5.0)
    assert xy_gap(box, Obstacles.box((1, 1), (1, 1)).packed()[0]) < 0


def test_scenario_rejects_obstacle_on_target():
    obs = Obstacles.concat(Obstacles.cylinder((20, 20), 2.0), Obstacles.box((44, 59), (3, 3)))
    with pytest.raises(ValueError, match=r"obstacle 1 .*payload target \[45\.0, 60\.0, -10\.0\]"):
        Scenario("bad", (0, 0, 0), PAPER_TARGET, obs)


def test_scenario_checks_quadrotor_start_and_margin():
    above = Obstacles.box((0, 0), (3, 3), z=(-30.0, -2.5))  # 2.5 m over the payload, 1.75 m over the quad
    with pytest.raises(ValueError, match=r"obstacle 0 is 1\.750 m from the quadrotor start"):
        Scenario("quad", (0, 0, 0), PAPER_TARGET, above)
    Scenario("ok", (0, 0, 0), PAPER_TARGET, above, margin=1.0)  # fine with a smaller margin
    near = Obstacles.cylinder((3.5, 0), 2.0)  # 1.5 m from the start, horizontally
    with pytest.raises(ValueError, match="obstacle 0 is 1.500 m"):
        Scenario("near", (0, 0, 0), PAPER_TARGET, near)


@pytest.mark.parametrize("field, bad", [("start", (0, 0)), ("target", (45, np.nan, -10)), ("target", (1, 2, np.inf))])
def test_scenario_rejects_bad_points(field, bad):
    kw = dict(start=(0, 0, 0), target=PAPER_TARGET)
    kw[field] = bad
    with pytest.raises(ValueError, match=f"Scenario.{field}"):
        Scenario("bad", obstacles=Obstacles.empty(), **kw)


@pytest.mark.parametrize(
    "field, bad",
    [("n_static", -1), ("n_moving", 1.5), ("n_blockers", 99), ("box_fraction", 1.5), ("box_half", (0.0, 1.0)),
     ("radius", (3.0, 1.0)), ("speed", (-0.1, 0.5)), ("z", (0.0, -30.0)), ("region", ((5, 1), (0, 1))),
     ("min_separation", -1.0), ("clearance", np.nan), ("moving_horizon", -5.0), ("max_tries", 0)],
)
def test_bad_params_name_the_parameter(field, bad):
    with pytest.raises(ValueError, match=f"LayoutParams.{field} must"):
        LayoutParams(**{field: bad})


def test_unknown_layout_lists_valid_ones():
    for call in (lambda: make_layout("nope"), lambda: layout_params("nope")):
        with pytest.raises(ValueError) as err:
            call()
        assert "'nope'" in str(err.value) and all(n in str(err.value) for n in LAYOUTS)
    with pytest.raises(ValueError, match="bogus"):
        make_layout("paper", bogus=1)


def test_overrides_and_random_layout():
    sc = make_layout("paper", n_moving=0, target=(40, 50, -8))
    assert sc.obstacles.moving.sum() == 0 and sc.target.tolist() == [40, 50, -8]
    p = LayoutParams(n_static=4, n_moving=2)
    a = random_layout(p, np.random.default_rng(9), (0, 0, 0), PAPER_TARGET)
    b = random_layout(p, np.random.default_rng(9), (0, 0, 0), PAPER_TARGET)
    assert a.name == "random"
    np.testing.assert_array_equal(a.obstacles.packed(), b.obstacles.packed())
    crowded = LayoutParams(n_static=60, n_moving=0, region=((10, 20), (10, 20)), max_tries=50)
    with pytest.raises(RuntimeError, match="could not place obstacle .* max_tries = 50"):
        random_layout(crowded, np.random.default_rng(0), (0, 0, 0), PAPER_TARGET)

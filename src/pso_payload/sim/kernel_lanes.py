"""The lane kernel (issue 21, docs/model.md §15): :func:`kernel.fly_batch` with LANES flights per thread
flying side by side, their plant steps one vectorised call (plant_lanes.py).

Same arguments and results as ``kernel.fly_batch``. Each lane flies one flight through the named steps of
steps.py exactly as :func:`kernel.fly` does (same calls, same order, same arithmetic); only the RK4 step of
the lanes is one ``plant_lanes.rk4_lanes_<n>`` call, which gives each lane bitwise ``plant.rk4_step``'s
result. So every output is bitwise the scalar kernel's (tests/sim/test_lanes.py). ``fly``'s locals live in
a named record per lane (:data:`LANE_DTYPE`), its arrays in one row per lane, its state in a column of the lane
plant's own flat arrays (no copy in or out of the plant step). A lane whose flight ends (failed, pruned, settled,
horizon) takes the batch's next flight at once; once none is left, the flying lanes move to the first columns
and the lane step advances only those (rounded up to a multiple of VECTOR). Each thread's share takes its flights
one at a time, in the batch's order (flight f = (j, i) = (f // N, f % N)), from one counter the shares share
(atomic.fetch_add), whenever one of its lanes is free: a thread whose flights end early takes more, so the
threads finish together (a fixed split, flights c, c + C, ... to share c, left one of two threads flying 64 % of
the steps of bench_closed_loop's batch). Which lane or thread flies a flight changes none of its arithmetic, so the
results do not depend on it. The lane functions themselves are in lane_steps.py.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from .atomic import fetch_add
from .lane_steps import LANE_DTYPE, after_plant, before_plant, begin, finish
from .plant_lanes import LANES, rk4_lanes_3
from .steps import flight_consts, planner_rows

VECTOR = 4  # lanes per AVX2 vector of float64: the lane step runs the flying lanes rounded up to a multiple
LANE_LINKS = 3  # the link count plant_lanes has a lane step for (plant_lanes.GENERATED)


def lanes_fly(n: int) -> bool:
    """Whether flights with n links fly the lane kernel (a lane step is generated for them)."""
    return n == LANE_LINKS


def shares_for(flights: int) -> int:
    """Shares of a batch of ``flights``: one per numba thread, at most one per flight."""
    return max(1, min(numba.get_num_threads(), flights))


@njit(cache=True, error_model="numpy", inline="always")
def _lane_arrays(P, l):
    """Lane l's rows of the per-lane arrays P (lane_steps' ``A``)."""
    lead, F, integ, key_q, key_f, spd, work, hist, ref0, ref, key_c = P
    return (lead[l], F[l], integ[l], key_q[l], key_f[l], spd[l], work[l], hist[l], ref0[l], ref[l], key_c[l])


@njit(cache=True, error_model="numpy", _nrt=True)
def _start(l, taken, total, N, lanes, X2, U, P, gains, p, obs, n_obs, start, target, init, dist, horizon,
           bound, slot, rec, out, consts):
    """Lane l takes the batch's next flights from the shared counter ``taken`` (taken[0]: the flights taken so
    far) until one flies past its first step; whether lane l flies (False: no flight left)."""
    while True:
        fl = fetch_add(taken, 0, 1)
        if fl >= total:
            return False
        ln = lanes[l]
        s = X2[:, l]
        begin(ln, fl, N, s, _lane_arrays(P, l), gains, start, target, init, horizon, bound, slot, obs, n_obs, p)
        j = ln.j
        if before_plant(ln, l, s, P[0][l], P, U, gains[ln.i], p, obs[j, :n_obs[j]], target[j], dist, rec, consts):
            return True
        finish(ln, p, out[j, ln.i])


@njit(cache=True, error_model="numpy", _nrt=True)
def _move(a, b, lanes, X2, U, P):
    """Lane a's flight moves to the empty lane b: its record, state column, plant inputs and per-lane rows."""
    lanes[b] = lanes[a]
    lanes[a].flight = -1
    X2[:, b] = X2[:, a]
    for r in range(7):
        U[r * LANES + b] = U[r * LANES + a]
    lead, F, integ, key_q, key_f, spd, work, hist, ref0, ref, key_c = P
    lead[b] = lead[a]
    F[b] = F[a]
    integ[b] = integ[a]
    key_q[b] = key_q[a]
    key_f[b] = key_f[a]
    spd[b] = spd[a]
    work[b] = work[a]
    hist[b] = hist[a]
    ref0[b] = ref0[a]
    ref[b] = ref[a]
    key_c[b] = key_c[a]


@njit(cache=True, error_model="numpy", _nrt=True)
def _compact(lanes, nl, X2, U, P):
    """Move the flying lanes of lanes 0..nl-1 into the first columns (the lane plant steps only those)."""
    lo = 0
    hi = nl - 1
    while True:
        while lo < hi and lanes[lo].flight >= 0:
            lo += 1
        while hi > lo and lanes[hi].flight < 0:
            hi -= 1
        if lo >= hi:
            return
        _move(hi, lo, lanes, X2, U, P)


@njit(cache=True, error_model="numpy")
def _share(taken, gains, p, obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out):
    """The flights this share takes from the counter ``taken``, LANES at a time: the lanes' arrays, allocated here,
    then :func:`_fly`. The lanes' states live in the lane plant's flat arrays (entry j of lane l at j LANES + l; each
    step writes the other of two and the two swap), so that no step copies them."""
    n = p.vehicle.n
    m = 18 + 6 * n
    L = LANES
    Kmax = obs.shape[1]
    lanes = np.zeros(L, dtype=LANE_DTYPE)
    for l in range(L):
        lanes[l].flight = -1
    X = np.zeros(m * L)
    Y = np.zeros(m * L)
    cbf_rows, shaper_rows = planner_rows(Kmax, p)
    P = (np.zeros((L, 6)), np.zeros((L, 3)), np.zeros((L, 3)), np.zeros((L, Kmax)), np.zeros((L, Kmax)),
         np.zeros((L, Kmax)), np.zeros((L, cbf_rows, 4)), np.zeros((L, shaper_rows, 9)), np.zeros((L, 9)),
         np.zeros((L, 9)), np.zeros((L, Kmax)))  # lead, F, integ, key_q, key_f, spd, work, hist, ref0, ref, key_c
    _fly(taken, lanes, X, Y, np.zeros(7 * L), P, gains, p, obs, n_obs, start, target, init, dist, horizon, bound, slot,
         rec, out, flight_consts(p))


@njit(cache=True, error_model="numpy", _nrt=False)
def _fly(taken, lanes, X, Y, U, P, gains, p, obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out,
         consts):
    """:func:`_share`'s flights in its arrays; the flying lanes are kept in the first columns (_compact). Compiled
    without reference counting (docs/architecture.md): the row views a lane step takes (about ten a lane and step)
    then cost nothing, and every array lives in ``_share`` until this returns; a callee that allocates
    (:func:`_start`) compiles with reference counting of its own."""
    veh = p.vehicle
    N = gains.shape[0]
    total = np.int64(start.shape[0] * N)
    L = LANES
    X2 = X.reshape((18 + 6 * veh.n, L))  # (state entry, lane) views of the flat arrays (a view: no allocation)
    Y2 = Y.reshape((18 + 6 * veh.n, L))
    lead = P[0]
    sub = p.substeps
    h = p.sim.dt / sub  # the plant's step [s]
    cos_tilt = math.cos(p.sim.tilt_limit)
    active = 0
    for l in range(L):  # lanes fill in order: the flying ones are the first
        flies = _start(l, taken, total, N, lanes, X2, U, P, gains, p, obs, n_obs, start, target, init, dist,
                       horizon, bound, slot, rec, out, consts)
        active += flies
    while active > 0:
        # the flying lanes are 0..active-1; the plant runs them rounded up to whole vectors of VECTOR lanes (the
        # columns past them hold stale states; their results are not read)
        nl = active
        for _ in range(sub):  # p.substeps RK4 steps of dt / p.substeps, the inputs held (1 in every job)
            rk4_lanes_3(X, U, veh, h, Y, min(L, (nl + VECTOR - 1) // VECTOR * VECTOR))
            X, Y = Y, X
            X2, Y2 = Y2, X2
        for l in range(nl):
            ln = lanes[l]
            j = ln.j
            s = X2[:, l]
            lead_l = lead[l]
            tg = target[j]
            if after_plant(ln, s, lead_l, p, tg, cos_tilt) and before_plant(
                    ln, l, s, lead_l, P, U, gains[ln.i], p, obs[j, :n_obs[j]], tg, dist, rec, consts):
                continue
            finish(ln, p, out[j, ln.i])
            active -= 1
            flies = _start(l, taken, total, N, lanes, X2, U, P, gains, p, obs, n_obs, start, target, init, dist,
                           horizon, bound, slot, rec, out, consts)
            active += flies
        if active < nl:
            _compact(lanes, nl, X2, U, P)


@njit(cache=True, error_model="numpy")
def fly_lanes(gains, params, obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out, shares):
    """kernel.fly_batch (its arguments, then ``shares``; the same results) in lanes: ``shares`` shares
    (:func:`shares_for`) flown in parallel, each taking flights from one counter, allocated here."""
    _fly_shares(np.zeros(1, dtype=np.int64), gains, params, obs, n_obs, start, target, init, dist, horizon, bound,
                slot, rec, out, shares)


@njit(cache=True, parallel=True, error_model="numpy")
def _fly_shares(taken, gains, params, obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out, shares):
    """:func:`fly_lanes`' shares, one per thread; ``taken`` (zero): the counter they take their flights from (an
    argument, not allocated in this parallel function: numba's parfor pass reads such a local's value after the
    loop as if the loop had not written it)."""
    for c in prange(shares):
        _share(taken, gains, params[0], obs, n_obs, start, target, init, dist, horizon, bound, slot, rec, out)

"""Obstacles: tall vertical prisms (axis-aligned boxes, vertical cylinders), static or moving.

Frame: x, y horizontal, z DOWN (e3 = gravity), so altitude is -z and the ground is z = 0.
An obstacle spans z in [z_lo, z_hi] (e.g. [-30, 0]: 30 m tall, standing on the ground) and
its x-y centre moves at constant horizontal velocity: c(t) = c0 + v t.

Hot loops use the packed (K,) structured array (dtype ``OBSTACLE_DTYPE``: named fields
``kind, cx, cy, hx, hy, r, z_lo, z_hi, vx, vy``) with the numba kernels ``signed_distance``,
``segment_distance`` and ``min_distance`` (scalar, no allocation). ``distances`` is an
independent numpy implementation for tests and figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

BOX = 0
CYLINDER = 1
PACKED_COLUMNS = ("kind", "cx", "cy", "hx", "hy", "r", "z_lo", "z_hi", "vx", "vy")
# one record per obstacle for the kernels: kind (BOX / CYLINDER), x-y centre at t = 0 [m], box
# half-extents [m], cylinder radius [m], z range (z down) [m], x-y velocity [m/s]
OBSTACLE_DTYPE = np.dtype([("kind", np.int64)] + [(c, np.float64) for c in PACKED_COLUMNS[1:]])
SEGMENT_TOL = 1e-5  # [m]: collisions and clearances need no better (lead: 1e-7 cost ~35 calls per segment)
_INVPHI = 0.6180339887498949  # 1 / golden ratio
CULL_EPS = 1e-9  # relative safety margin of the obstacle cull's bounds (cull_key; ~1e5 x the rounding it covers)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Obstacles:
    """K obstacles as arrays. Sizes in m, velocity in m/s; see module docstring."""

    kind: np.ndarray  # (K,) int, BOX or CYLINDER
    center: np.ndarray  # (K, 2) x-y centre at t = 0 [m]
    half: np.ndarray  # (K, 2) box half-extents [m] (ignored for cylinders)
    radius: np.ndarray  # (K,) cylinder radius [m] (0 for boxes)
    z: np.ndarray  # (K, 2) [z_lo, z_hi] [m], z down
    velocity: np.ndarray  # (K, 2) [m/s]

    def __post_init__(self) -> None:
        kind = np.asarray(self.kind)
        if kind.ndim != 1:
            raise ValueError(f"Obstacles.kind must have shape (K,), got {kind.shape}")
        if kind.size and not np.all((kind == BOX) | (kind == CYLINDER)):
            raise ValueError(f"Obstacles.kind values must be {BOX} (box) or {CYLINDER} (cylinder), got {np.unique(kind)}")
        k = kind.shape[0]
        object.__setattr__(self, "kind", _ro(kind.astype(np.int64)))
        shapes = {"center": (k, 2), "half": (k, 2), "radius": (k,), "z": (k, 2), "velocity": (k, 2)}
        for name, shape in shapes.items():
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != shape:
                raise ValueError(f"Obstacles.{name} must have shape {shape} (K = {k} from kind), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"Obstacles.{name} must be finite, got {a}")
            object.__setattr__(self, name, _ro(a))
        box, cyl = self.kind == BOX, self.kind == CYLINDER
        if np.any(self.half[box] <= 0):
            raise ValueError(f"Obstacles.half must be > 0 for boxes, got {self.half[box]}")
        if np.any(self.radius[cyl] <= 0):
            raise ValueError(f"Obstacles.radius must be > 0 for cylinders, got {self.radius[cyl]}")
        if np.any(self.z[:, 0] >= self.z[:, 1]):
            raise ValueError(f"Obstacles.z must satisfy z_lo < z_hi (z down, e.g. [-30, 0]), got {self.z}")

    @property
    def n(self) -> int:
        """Number of obstacles K."""
        return int(self.kind.shape[0])

    @property
    def moving(self) -> np.ndarray:
        """(K,) bool, True where velocity != 0."""
        return np.any(self.velocity != 0.0, axis=1)

    @property
    def static(self) -> np.ndarray:
        """(K,) bool, True where velocity == 0."""
        return ~self.moving

    def packed(self) -> np.ndarray:
        """(K,) structured array of OBSTACLE_DTYPE records for the numba kernels."""
        out = np.zeros(self.n, dtype=OBSTACLE_DTYPE)
        out["kind"] = self.kind
        out["cx"], out["cy"] = self.center[:, 0], self.center[:, 1]
        out["hx"], out["hy"] = self.half[:, 0], self.half[:, 1]
        out["r"] = self.radius
        out["z_lo"], out["z_hi"] = self.z[:, 0], self.z[:, 1]
        out["vx"], out["vy"] = self.velocity[:, 0], self.velocity[:, 1]
        return out

    def centers_at(self, t: float) -> np.ndarray:
        """(K, 2) x-y centres at time t [s]."""
        return self.center + self.velocity * t

    @staticmethod
    def empty() -> Obstacles:
        """No obstacles (K = 0)."""
        z2 = np.zeros((0, 2))
        return Obstacles(np.zeros(0, np.int64), z2, z2, np.zeros(0), z2, z2)

    @staticmethod
    def concat(*parts: Obstacles) -> Obstacles:
        """Concatenate obstacle sets in order (``concat(a, b)``)."""
        if not parts:
            return Obstacles.empty()
        return Obstacles(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                           ("kind", "center", "half", "radius", "z", "velocity")))

    @staticmethod
    def box(center, half, z=(-30.0, 0.0), velocity=(0.0, 0.0)) -> Obstacles:
        """One axis-aligned box: x-y centre, x-y half-extents [m], z range, velocity [m/s]."""
        return Obstacles(np.array([BOX]), [center], [half], [0.0], [z], [velocity])

    @staticmethod
    def cylinder(center, radius, z=(-30.0, 0.0), velocity=(0.0, 0.0)) -> Obstacles:
        """One vertical cylinder: x-y centre, radius [m], z range, velocity [m/s]."""
        return Obstacles(np.array([CYLINDER]), [center], [[0.0, 0.0]], [radius], [z], [velocity])


@njit(cache=True, fastmath=False, error_model="numpy")
def _sdf2(qa, qb):
    """Signed distance and gradient for a 2-D 'rectangle' given q = |p - c| - h per axis."""
    if qa > 0.0 or qb > 0.0:
        oa = max(qa, 0.0)
        ob = max(qb, 0.0)
        d = np.sqrt(oa * oa + ob * ob)
        return d, oa / d, ob / d
    if qa >= qb:
        return qa, 1.0, 0.0
    return qb, 0.0, 1.0


@njit(cache=True, fastmath=False, error_model="numpy")
def _sgn(x):
    return 1.0 if x >= 0.0 else -1.0


@njit(cache=True, fastmath=False, error_model="numpy", _nrt=False)
def signed_distance(packed, k, t, px, py, pz):
    """Signed distance [m] from (px, py, pz) to obstacle k (record ``packed[k]``) at time t [s], and its unit gradient.

    Negative inside. Exact for 3-D boxes and finite vertical cylinders (caps and rims).
    Returns (d, gx, gy, gz); on a medial set a consistent unit direction is chosen.
    """
    o = packed[k]
    dx = px - (o.cx + o.vx * t)
    dy = py - (o.cy + o.vy * t)
    zc = 0.5 * (o.z_lo + o.z_hi)
    dz = pz - zc
    qz = abs(dz) - 0.5 * (o.z_hi - o.z_lo)
    sz = _sgn(dz)
    if o.kind == BOX:
        qx = abs(dx) - o.hx
        qy = abs(dy) - o.hy
        if qx > 0.0 or qy > 0.0 or qz > 0.0:
            ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
            d = np.sqrt(ox * ox + oy * oy + oz * oz)
            return d, _sgn(dx) * ox / d, _sgn(dy) * oy / d, sz * oz / d
        if qx >= qy and qx >= qz:
            return qx, _sgn(dx), 0.0, 0.0
        if qy >= qz:
            return qy, 0.0, _sgn(dy), 0.0
        return qz, 0.0, 0.0, sz
    rho = np.sqrt(dx * dx + dy * dy)
    if rho > 0.0:
        ux, uy = dx / rho, dy / rho
    else:
        ux, uy = 1.0, 0.0
    d, gr, gz = _sdf2(rho - o.r, qz)
    return d, gr * ux, gr * uy, gz * sz


@njit(cache=True, fastmath=False, error_model="numpy", _nrt=False)
def lower_bound(packed, k, t, px, py):
    """Cheap lower bound [m] on the distance from any point above (px, py) to obstacle k at t.

    |p_xy - c(t)| minus the footprint's bounding radius; the hot loops skip an obstacle with it.
    """
    o = packed[k]
    dx = px - (o.cx + o.vx * t)
    dy = py - (o.cy + o.vy * t)
    if o.kind == BOX:
        rb = np.sqrt(o.hx * o.hx + o.hy * o.hy)
    else:
        rb = o.r
    return np.sqrt(dx * dx + dy * dy) - rb


@njit(cache=True, error_model="numpy")
def cull_speeds(obs):
    """Per obstacle the bound |v_x| + |v_y| [m/s] on how fast its lower bound can change (cull_key's ``spd``)."""
    spd = np.empty(obs.shape[0])
    for j in range(obs.shape[0]):
        spd[j] = abs(obs[j].vx) + abs(obs[j].vy)
    return spd


@njit(cache=True, fastmath=False, error_model="numpy")
def cull_key(obs, j, t, px, py, lb, spd, travel):
    """The cull key of obstacle j from its exact ``lower_bound`` ``lb`` at (px, py) and time t (docs/model.md §15).

    Until the key is refreshed, ``key - spd t - travel`` (``spd`` = |v_x| + |v_y| of the obstacle, ``travel`` =
    the L1 path length of the point so far) stays at or below the lower_bound the kernel would compute at any
    later point and time: |p_xy - c(t)| is 1-Lipschitz in p and moves by at most |v| per second, and the
    margin (CULL_EPS times the magnitudes involved, ~1e5 times their rounding errors) covers the rounding of
    both lower_bound evaluations and of this bookkeeping. Every skip test is monotone in the bound, so a test
    the bound passes the exact lower_bound passes too: a culled obstacle is one the exact loop skips.
    """
    o = obs[j]
    mag = abs(px) + abs(py) + abs(o.cx) + abs(o.cy) + spd * t + abs(o.hx) + abs(o.hy) + o.r + abs(lb)
    return lb - CULL_EPS * (1.0 + 2.0 * mag + travel + spd * t) + travel + spd * t


@njit(cache=True, fastmath=False, error_model="numpy")
def _sd(packed, k, t, ax, ay, az, bx, by, bz, s):
    return signed_distance(packed, k, t, ax + s * (bx - ax), ay + s * (by - ay), az + s * (bz - az))[0]


@njit(cache=True, fastmath=False, error_model="numpy", _nrt=False)
def segment_distance(packed, k, t, ax, ay, az, bx, by, bz):
    """Minimum signed distance [m] from segment a-b to obstacle k at time t [s].

    Golden-section search on s in [0, 1] (the signed distance to a convex set is convex along
    a line), stopped when the bracket is shorter than SEGMENT_TOL metres; since d is
    1-Lipschitz the result is within SEGMENT_TOL of the true minimum and never above either
    endpoint value. Cost: 2 + ceil(log(L / 1e-7) / 0.481) kernel calls, ~40 for L = 100 m.
    """
    da = _sd(packed, k, t, ax, ay, az, bx, by, bz, 0.0)
    db = _sd(packed, k, t, ax, ay, az, bx, by, bz, 1.0)
    best = min(da, db)
    length = np.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2)
    if length <= SEGMENT_TOL:
        return best
    lo, hi = 0.0, 1.0
    c = hi - _INVPHI * (hi - lo)
    e = lo + _INVPHI * (hi - lo)
    fc = _sd(packed, k, t, ax, ay, az, bx, by, bz, c)
    fe = _sd(packed, k, t, ax, ay, az, bx, by, bz, e)
    while (hi - lo) * length > SEGMENT_TOL:
        if fc <= fe:
            hi, e, fe = e, c, fc
            c = hi - _INVPHI * (hi - lo)
            fc = _sd(packed, k, t, ax, ay, az, bx, by, bz, c)
        else:
            lo, c, fc = c, e, fe
            e = lo + _INVPHI * (hi - lo)
            fe = _sd(packed, k, t, ax, ay, az, bx, by, bz, e)
    return min(best, fc, fe)


@njit(cache=True, fastmath=False, error_model="numpy")
def min_distance(packed, t, px, py, pz):
    """Smallest signed distance [m] over all obstacles at time t and its index (inf, -1 if K = 0)."""
    best = np.inf
    kbest = -1
    for k in range(packed.shape[0]):
        d = signed_distance(packed, k, t, px, py, pz)[0]
        if d < best:
            best = d
            kbest = k
    return best, kbest


def distances(obstacles: Obstacles, t: float, points: np.ndarray) -> np.ndarray:
    """(P, K) signed distances [m] from points (P, 3) to each obstacle at time t [s] (numpy)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    c = obstacles.centers_at(t)
    d = p[:, None, :2] - c[None, :, :]  # (P, K, 2)
    zc = obstacles.z.mean(axis=1)
    hz = 0.5 * (obstacles.z[:, 1] - obstacles.z[:, 0])
    qz = np.abs(p[:, None, 2] - zc[None, :]) - hz[None, :]
    q_box = np.abs(d) - obstacles.half[None, :, :]  # (P, K, 2)
    q_cyl = np.linalg.norm(d, axis=2) - obstacles.radius[None, :]
    is_box = (obstacles.kind == BOX)[None, :]
    q_box = np.concatenate([q_box, qz[..., None]], axis=2)
    q_cyl = np.stack([q_cyl, qz], axis=2)
    out_box = np.linalg.norm(np.maximum(q_box, 0.0), axis=2) + np.minimum(q_box.max(axis=2), 0.0)
    out_cyl = np.linalg.norm(np.maximum(q_cyl, 0.0), axis=2) + np.minimum(q_cyl.max(axis=2), 0.0)
    return np.where(is_box, out_box, out_cyl)

"""Writes plant_lanes.py: plant.rk4_step for LANES flights at once, as straight-line code LLVM vectorises.

``python -m pso_payload.sim.lanes_source > src/pso_payload/sim/plant_lanes.py`` (tests/sim/test_lanes.py
checks the committed file is this module's output). For each generated n the step is one loop over the
first L <= LANES lanes whose body is the whole RK4 step of one lane with every loop over links unrolled: the
state, the four stages, the tensions and the projection are local scalars, the lane's state is read once and
written once. The loop reads one flat array and writes another at constant offsets (row j of lane l at
j LANES + l), so LLVM's loop vectoriser needs one aliasing check between the arrays and runs 4 lanes per
AVX2 op. Its trip count L is a runtime value: a loop whose trip count LLVM knows to be below 16 is not
vectorised at all (the first version, 8 lanes in a constant loop, ran scalar).
Every lane goes through the operations of :func:`plant.derivative`, :func:`plant.project` and
:func:`plant.rk4_step` in the same order (no fastmath: vectorising does not reassociate), so each lane's
result is bitwise the scalar step's (docs/model.md §15).
"""

from __future__ import annotations

import re

LANES = 16  # flights a lane step can advance at once: four AVX2 vectors of float64
GENERATED = (3,)  # link counts with a lane step (the paper's n = 3); other n fly the scalar kernel
INPUTS = ("f", "tx", "ty", "tz", "fdx", "fdy", "fdz")  # U's rows: thrust [N], torque [N m], F_dis [N]


def _derivative(n: int, s: list[str], d: str) -> tuple[list[str], list[str]]:
    """Lines of plant.derivative from the state names ``s`` into names ``d0, d1, ...`` (temporaries ``d_*``);
    returns (lines, the name of each derivative entry)."""
    iq, iw, iR, iO = 6, 6 + 3 * n, 6 + 6 * n, 15 + 6 * n
    t = d + "_"
    out: dict[int, str] = {0: f"{d}0", 1: f"{d}1", 2: f"{d}2"}  # copies: the stage's input names are reused
    a = [f"{d}0 = {s[3]}", f"{d}1 = {s[4]}", f"{d}2 = {s[5]}", f"{t}b3x = {s[iR + 2]}", f"{t}b3y = {s[iR + 5]}", f"{t}b3z = {s[iR + 8]}",
         f"{t}F0x = -f * {t}b3x + fdx", f"{t}F0y = -f * {t}b3y + fdy", f"{t}F0z = mq * g - f * {t}b3z + fdz"]
    for i in range(n):  # the tridiagonal system of the tensions: diagonal, right-hand side, off-diagonal
        mprev = "mq" if i == 0 else f"m{i - 1}"
        wx, wy, wz = s[iw + 3 * i: iw + 3 * i + 3]
        a.append(f"{t}dg{i} = -(1.0 / m{i} + 1.0 / {mprev})")
        a.append(f"{t}r{i} = -l{i} * ({wx} * {wx} + {wy} * {wy} + {wz} * {wz})")
        if i == 0:
            qx, qy, qz = s[iq: iq + 3]
            a.append(f"{t}r0 -= ({qx} * (f * {t}b3x - fdx) + {qy} * (f * {t}b3y - fdy) + {qz} * (f * {t}b3z - fdz)) / mq")
        if i < n - 1:
            q = s[iq + 3 * i: iq + 3 * i + 6]
            a.append(f"{t}of{i} = ({q[0]} * {q[3]} + {q[1]} * {q[4]} + {q[2]} * {q[5]}) / m{i}")
    for i in range(1, n):  # Thomas algorithm
        a += [f"{t}mm = {t}of{i - 1} / {t}dg{i - 1}", f"{t}dg{i} -= {t}mm * {t}of{i - 1}", f"{t}r{i} -= {t}mm * {t}r{i - 1}"]
    a.append(f"{t}T{n - 1} = {t}r{n - 1} / {t}dg{n - 1}")
    for i in range(n - 2, -1, -1):
        a.append(f"{t}T{i} = ({t}r{i} - {t}of{i} * {t}T{i + 1}) / {t}dg{i}")
    a += [f"{t}apx = ({t}F0x + {t}T0 * {s[iq]}) / mq", f"{t}apy = ({t}F0y + {t}T0 * {s[iq + 1]}) / mq",
          f"{t}apz = ({t}F0z + {t}T0 * {s[iq + 2]}) / mq", f"{d}3 = {t}apx", f"{d}4 = {t}apy", f"{d}5 = {t}apz"]
    out.update({3: f"{d}3", 4: f"{d}4", 5: f"{d}5"})
    for i in range(n):  # accelerations of the masses, then omega_i' and q_i'
        qx, qy, qz = s[iq + 3 * i: iq + 3 * i + 3]
        wx, wy, wz = s[iw + 3 * i: iw + 3 * i + 3]
        if i < n - 1:
            tn, (nx, ny, nz) = f"{t}T{i + 1}", s[iq + 3 * i + 3: iq + 3 * i + 6]
        else:
            tn, nx, ny, nz = "0.0", "0.0", "0.0", "0.0"  # plant.derivative's Tn = 0.0 and n = 0 below the payload
        jw, jq = iw + 3 * i, iq + 3 * i
        a += [f"{t}ax = (-{t}T{i} * {qx} + {tn} * {nx}) / m{i}", f"{t}ay = (-{t}T{i} * {qy} + {tn} * {ny}) / m{i}",
              f"{t}az = g + (-{t}T{i} * {qz} + {tn} * {nz}) / m{i}",
              f"{t}ddx = ({t}ax - {t}apx) / l{i}", f"{t}ddy = ({t}ay - {t}apy) / l{i}", f"{t}ddz = ({t}az - {t}apz) / l{i}",
              f"{d}{jw} = {qy} * {t}ddz - {qz} * {t}ddy", f"{d}{jw + 1} = {qz} * {t}ddx - {qx} * {t}ddz",
              f"{d}{jw + 2} = {qx} * {t}ddy - {qy} * {t}ddx",
              f"{d}{jq} = {wy} * {qz} - {wz} * {qy}", f"{d}{jq + 1} = {wz} * {qx} - {wx} * {qz}",
              f"{d}{jq + 2} = {wx} * {qy} - {wy} * {qx}",
              f"{t}apx = {t}ax", f"{t}apy = {t}ay", f"{t}apz = {t}az"]
        for c in range(3):
            out[jw + c], out[jq + c] = f"{d}{jw + c}", f"{d}{jq + c}"
    ox, oy, oz = s[iO: iO + 3]
    for r in range(3):  # R' = R hat(Omega), row by row
        A, B, C = s[iR + 3 * r: iR + 3 * r + 3]
        j = iR + 3 * r
        a += [f"{d}{j} = {B} * {oz} - {C} * {oy}", f"{d}{j + 1} = {C} * {ox} - {A} * {oz}",
              f"{d}{j + 2} = {A} * {oy} - {B} * {ox}"]
        for c in range(3):
            out[j + c] = f"{d}{j + c}"
    a += [f"{d}{iO} = (tx - ({oy} * Jz * {oz} - {oz} * Jy * {oy})) / Jx",
          f"{d}{iO + 1} = (ty - ({oz} * Jx * {ox} - {ox} * Jz * {oz})) / Jy",
          f"{d}{iO + 2} = (tz - ({ox} * Jy * {oy} - {oy} * Jx * {ox})) / Jz"]
    for c in range(3):
        out[iO + c] = f"{d}{iO + c}"
    return a, [out[j] for j in range(18 + 6 * n)]


def _project(n: int) -> list[str]:
    """Lines of plant.project on the state names s0, s1, ..."""
    iq, iw, iR = 6, 6 + 3 * n, 6 + 6 * n
    a = []
    for i in range(n):
        qx, qy, qz = (f"s{iq + 3 * i + c}" for c in range(3))
        wx, wy, wz = (f"s{iw + 3 * i + c}" for c in range(3))
        a += [f"inv = 1.0 / np.sqrt({qx} * {qx} + {qy} * {qy} + {qz} * {qz})", f"{qx} *= inv", f"{qy} *= inv",
              f"{qz} *= inv", f"dd = {wx} * {qx} + {wy} * {qy} + {wz} * {qz}", f"{wx} -= dd * {qx}",
              f"{wy} -= dd * {qy}", f"{wz} -= dd * {qz}"]
    R = [f"s{iR + c}" for c in range(9)]
    return a + [
        f"c0x = {R[0]}", f"c0y = {R[3]}", f"c0z = {R[6]}", "inv = 1.0 / np.sqrt(c0x * c0x + c0y * c0y + c0z * c0z)",
        "c0x *= inv", "c0y *= inv", "c0z *= inv", f"c1x = {R[1]}", f"c1y = {R[4]}", f"c1z = {R[7]}",
        "dd = c0x * c1x + c0y * c1y + c0z * c1z", "c1x -= dd * c0x", "c1y -= dd * c0y", "c1z -= dd * c0z",
        "inv = 1.0 / np.sqrt(c1x * c1x + c1y * c1y + c1z * c1z)", "c1x *= inv", "c1y *= inv", "c1z *= inv",
        f"{R[0]} = c0x", f"{R[3]} = c0y", f"{R[6]} = c0z", f"{R[1]} = c1x", f"{R[4]} = c1y", f"{R[7]} = c1z",
        f"{R[2]} = c0y * c1z - c0z * c1y", f"{R[5]} = c0z * c1x - c0x * c1z", f"{R[8]} = c0x * c1y - c0y * c1x",
    ]


def step_source(n: int) -> str:
    """The source of ``rk4_lanes_<n>(X, U, veh, dt, Y, L)``: Y = one plant.rk4_step of the first L lanes of X."""
    m = 18 + 6 * n
    ind = " " * 8
    head = [
        "@njit(cache=True, error_model=\"numpy\")",
        f"def rk4_lanes_{n}(X, U, veh, dt, Y, L):",
        f"    \"\"\"plant.rk4_step (eqs 1-3, RK4 then projection) of the first L <= {LANES} lanes of X into Y, n = {n} links.",
        "",
        f"    X, Y: ({m} x {LANES},) flat, state entry j of lane l at j * {LANES} + l (plant.slices' layout);",
        f"    U: (7 x {LANES},) flat, the lanes' inputs [f, tau_x, tau_y, tau_z, F_dis] (zero-order hold);",
        "    veh: a VehicleParams record; dt [s]. Y may not be X.\"\"\"",
        "    mq = veh.m_q", "    Jx = veh.inertia[0]", "    Jy = veh.inertia[1]", "    Jz = veh.inertia[2]", "    g = veh.g",
    ]
    for i in range(n):
        head += [f"    m{i} = veh.link_masses[{i}]", f"    l{i} = veh.link_lengths[{i}]"]
    head.append("    for l in range(L):")
    body = [f"{nm} = U[{r * LANES} + l]" for r, nm in enumerate(INPUTS)]
    body += [f"s{j} = X[{j * LANES} + l]" for j in range(m)]
    s = [f"s{j}" for j in range(m)]
    tmp = [f"t{j}" for j in range(m)]
    lines, k1 = _derivative(n, s, "ka")
    # a stage's input only where the derivative reads it (not the position: the dynamics do not depend on it)
    reads = [j for j in range(m) if re.search(rf"\bt{j}\b", "\n".join(_derivative(n, tmp, "k")[0]))]
    body += lines + [f"t{j} = s{j} + 0.5 * dt * {k1[j]}" for j in reads]
    lines, k2 = _derivative(n, tmp, "kb")
    body += lines + [f"t{j} = s{j} + 0.5 * dt * {k2[j]}" for j in reads]
    lines, k3 = _derivative(n, tmp, "kc")
    body += lines + [f"t{j} = s{j} + dt * {k3[j]}" for j in reads]
    lines, k4 = _derivative(n, tmp, "kd")
    body += lines + [f"s{j} += dt / 6.0 * ({k1[j]} + 2.0 * {k2[j]} + 2.0 * {k3[j]} + {k4[j]})" for j in range(m)]
    body += _project(n) + [f"Y[{j * LANES} + l] = s{j}" for j in range(m)]
    return "\n".join(head + [ind + b for b in body]) + "\n"


def module_source() -> str:
    """The whole of plant_lanes.py."""
    parts = [
        '"""Generated by ``python -m pso_payload.sim.lanes_source`` (do not edit): plant.rk4_step for LANES lanes at',
        "once, for the link counts in GENERATED (lanes_source.py says how and why; tests/sim/test_lanes.py checks",
        'this file is current and each lane bitwise the scalar step)."""',
        "",
        "import numpy as np",
        "from numba import njit",
        "",
        f"LANES = {LANES}",
        f"GENERATED = {GENERATED!r}",
    ]
    for n in GENERATED:
        parts += ["", "", step_source(n).rstrip("\n")]
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    print(module_source(), end="")

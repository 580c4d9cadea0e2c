"""Named records the numba kernels read, built in one place from the parameter dataclasses.

The kernels never index packed parameter arrays by position: they read ``veh.link_lengths[i]``,
``sim.settle_radius``, ``pos.lam[0]``. Each record is a numpy structured scalar (numba types it
as a ``Record`` with named, typed fields; structured arrays, unlike tuples holding arrays, also
pass into ``prange`` loops). :func:`kernel_params` nests the six of them into one record
(``p.vehicle``, ``p.position``, ``p.attitude``, ``p.leader``, ``p.sim``, ``p.cost``). The derived
quantities (total mass, cable length, thrust limit) are computed here exactly as the kernel
used to (left-to-right sums), so results stay bitwise identical.
"""

from __future__ import annotations

import numpy as np

F8, I8, B1 = np.float64, np.int64, np.bool_


def vehicle_dtype(n: int) -> np.dtype:
    """Quadrotor and cable (plant.VehicleParams) plus derived totals; SI units."""
    return np.dtype([
        ("m_q", F8),  # [kg]
        ("inertia", F8, (3,)),  # diagonal J [kg m^2]
        ("g", F8),  # [m/s^2]
        ("n", I8),  # links
        ("link_masses", F8, (n,)),  # [kg], last = payload
        ("link_lengths", F8, (n,)),  # [m]
        ("total_mass", F8),  # M_T = m_q + sum m_i [kg]
        ("cable_length", F8),  # L = sum l_i [m]
        ("f_max", F8),  # thrust limit [N]
        ("body_radius", F8),  # [m]
        ("payload_radius", F8),  # [m]
    ], align=True)


POSITION_DTYPE = np.dtype([  # position_control.PositionControlParams
    ("lam", F8, (3,)),  # Lambda [1/s]
    ("k_switch", F8, (3,)),  # K [m/s^2]
    ("phi", F8, (3,)),  # boundary layer [m/s]
    ("max_tilt", F8),  # [rad]
], align=True)

ATTITUDE_DTYPE = np.dtype([  # attitude_control.AttitudeControlParams
    ("kp", F8, (3,)),
    ("kd", F8, (3,)),
    ("ki", F8, (3,)),
    ("integral_limit", F8),  # [rad s]
    ("inertia_scaling", B1),  # tau = J U (True) or tau = U
], align=True)

LEADER_DTYPE = np.dtype([  # leader.LeaderParams
    ("rho0", F8),  # [m]
    ("n_exp", F8),
    ("damping", F8),  # [1/s]
    ("v_max", F8),  # [m/s]
    ("a_max", F8),  # [m/s^2]
    ("rho_min", F8),  # [m]
    ("stuck_speed", F8),  # [m/s]
    ("stuck_time", F8),  # [s]
    ("stuck_radius", F8),  # [m]
    ("feedback", I8),  # where the field is evaluated: 0 the leader, 1 the payload estimated from the vehicle
], align=True)

COST_DTYPE = np.dtype([  # cost.CostConfig
    ("kind", I8),  # 0 time (eq 24), 1 safe (+ clearance barrier)
    ("band", F8),  # [m]
    ("swing_band", F8),  # [rad]
    ("weight", F8),  # [m s]
], align=True)

SIM_DTYPE = np.dtype([  # settings.SimConfig
    ("dt", F8),  # [s]
    ("horizon", F8),  # [s]
    ("stop_radius", F8),  # [m]
    ("stop_speed", F8),  # [m/s]
    ("stop_hold", F8),  # [s]
    ("settle_radius", F8),  # [m]
    ("tilt_limit", F8),  # [rad]
    ("position_limit", F8),  # [m]
    ("clearance_cap", F8),  # [m]
    ("penalty_scale", F8),
    ("collision_margin", F8),  # [m]
    ("swing_limit", F8),  # [rad]
    ("ground_tolerance", F8),  # [m]
    ("record_every", I8),  # the stride actually used (SimConfig.record_stride)
    ("early_stop", B1),
    ("ground", B1),
], align=True)


def params_dtype(n: int) -> np.dtype:
    """The nested record of everything a flight reads besides the gains and the scenario."""
    return np.dtype([("vehicle", vehicle_dtype(n)), ("position", POSITION_DTYPE), ("attitude", ATTITUDE_DTYPE),
                     ("leader", LEADER_DTYPE), ("sim", SIM_DTYPE), ("cost", COST_DTYPE)], align=True)


def _fill(rec, values: dict) -> None:
    for name, value in values.items():
        rec[name] = value


def vehicle_record(v) -> np.void:
    rec = np.zeros((), dtype=vehicle_dtype(v.n))
    total = float(v.m_q)
    for m in v.link_masses:  # the kernel's order of summation
        total += float(m)
    cable = 0.0
    for li in v.link_lengths:
        cable += float(li)
    _fill(rec, dict(m_q=v.m_q, inertia=v.inertia, g=v.g, n=v.n, link_masses=v.link_masses,
                    link_lengths=v.link_lengths, total_mass=total, cable_length=cable,
                    f_max=float(v.max_thrust_to_weight) * total * float(v.g), body_radius=v.body_radius,
                    payload_radius=v.payload_radius))
    return rec[()]


def position_record(p) -> np.void:
    rec = np.zeros((), dtype=POSITION_DTYPE)
    _fill(rec, dict(lam=p.lam, k_switch=p.k_switch, phi=p.phi, max_tilt=p.max_tilt))
    return rec[()]


def attitude_record(a) -> np.void:
    rec = np.zeros((), dtype=ATTITUDE_DTYPE)
    _fill(rec, dict(kp=a.kp, kd=a.kd, ki=a.ki, integral_limit=a.integral_limit,
                    inertia_scaling=a.scaling == "inertia"))
    return rec[()]


def leader_record(p) -> np.void:
    rec = np.zeros((), dtype=LEADER_DTYPE)
    _fill(rec, {name: getattr(p, name) for name in LEADER_DTYPE.names if name != "feedback"})
    rec["feedback"] = FEEDBACK_CODES[p.feedback]
    return rec[()]


FEEDBACK_CODES = {"leader": 0, "vehicle": 1}
COST_CODES = {"time": 0, "safe": 1}


def cost_record(c) -> np.void:
    rec = np.zeros((), dtype=COST_DTYPE)
    _fill(rec, dict(kind=COST_CODES[c.kind], band=c.band, swing_band=c.swing_band, weight=c.weight))
    return rec[()]


def sim_record(s) -> np.void:
    rec = np.zeros((), dtype=SIM_DTYPE)
    _fill(rec, {name: getattr(s, name) for name in SIM_DTYPE.names if name != "record_every"})
    rec["record_every"] = s.record_stride
    return rec[()]


def kernel_params(vehicle, control, planner, sim, cost) -> np.ndarray:
    """(1,) array of :func:`params_dtype` from the dataclasses (kernels read element 0)."""
    out = np.zeros(1, dtype=params_dtype(vehicle.n))
    out[0]["cost"] = cost_record(cost)
    out[0]["vehicle"] = vehicle_record(vehicle)
    out[0]["position"] = position_record(control.position)
    out[0]["attitude"] = attitude_record(control.attitude)
    out[0]["leader"] = leader_record(planner)
    out[0]["sim"] = sim_record(sim)
    return out

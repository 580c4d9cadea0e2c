"""Study (not a timed benchmark): RK4 accuracy of the plant at dt = 10 ms over 5 s of hard swinging, three ways.

    python benchmarks/study_integrator.py

The tension form as the simulator runs it (stages as they are), the same with every RK4 stage
projected onto the manifold first (q normalised, omega made perpendicular; and each alone), and the
mass-matrix form of eqs (4)-(12); errors are the largest point-position error against DOP853
(rtol = atol = 1e-12) after 5 s. docs/model.md §1 quotes the output.
"""
import numpy as np
from scipy.integrate import solve_ivp
from pso_payload.sim.plant import VehicleParams, derivative, hanging_state, slices, project
from pso_payload.sim.plant_massmatrix import point_positions, massmatrix_accelerations

params = VehicleParams(); n = params.n; sl = slices(n); veh = params.record()
def swinging_state(rng, swing=0.8, rate=3.0):
    s = hanging_state(params, np.zeros(3))
    q = np.array([[np.sin(swing * a), 0.0, np.cos(swing * a)] for a in rng.uniform(0.5, 1.0, n)])
    for i in range(n):
        ang = rng.uniform(0, 2*np.pi); c, sn = np.cos(ang), np.sin(ang)
        q[i] = [c*q[i,0], sn*q[i,0], q[i,2]]
    w = rate * rng.normal(size=(n, 3)); w -= np.sum(w * q, axis=1)[:, None] * q
    s[sl["q"]] = q.ravel(); s[sl["w"]] = w.ravel(); s[sl["v"]] = rng.normal(size=3)
    return s
f = params.total_mass * params.g; tau = (0.0, 0.0, 0.0)
def rhs(_t, y):
    ds = np.zeros_like(y); derivative(y, f, *tau, 0.0, 0.0, 0.0, veh, ds, np.zeros(3*n), np.zeros(3*n)); return ds
def rhs_mm(y):
    a, wd, Od = massmatrix_accelerations(params, y, f, tau)
    ds = np.zeros_like(y)
    q = y[sl["q"]].reshape(n, 3); w = y[sl["w"]].reshape(n, 3); R = y[sl["R"]].reshape(3, 3); Om = y[sl["Omega"]]
    ds[0:3] = y[3:6]; ds[3:6] = a; ds[sl["q"]] = np.cross(w, q).ravel(); ds[sl["w"]] = wd.ravel()
    ds[sl["R"]] = (R @ np.array([[0, -Om[2], Om[1]], [Om[2], 0, -Om[0]], [-Om[1], Om[0], 0]])).ravel(); ds[sl["Omega"]] = Od
    return ds
def rk4(y, dt, steps, mode):
    y = y.copy()
    for _ in range(steps):
        def F(z):
            if mode == "mm": return rhs_mm(z)
            zz = z.copy()
            if mode == "proj": project(zz, n)
            return rhs(0, zz)
        k1 = F(y); k2 = F(y + 0.5*dt*k1); k3 = F(y + 0.5*dt*k2); k4 = F(y + dt*k3)
        y = y + dt/6*(k1 + 2*k2 + 2*k3 + k4); project(y, n)
    return y
rng = np.random.default_rng(0)
for trial in range(3):
    s0 = swinging_state(rng)
    ref = solve_ivp(rhs, (0, 5.0), s0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    pr = point_positions(params, ref)
    out = []
    for dt in (0.01, 0.005):
        row = []
        for mode in ("raw", "proj", "mm"):
            y = rk4(s0, dt, int(round(5.0/dt)), mode)
            row.append(np.max(np.linalg.norm(point_positions(params, y) - pr, axis=1)))
        out.append(row)
    print(f"trial {trial}: dt=10ms raw {out[0][0]*100:.3f} cm, proj {out[0][1]*100:.3f} cm, mass-matrix {out[0][2]*100:.3f} cm | dt=5ms raw {out[1][0]*100:.4f}, proj {out[1][1]*100:.4f}, mm {out[1][2]*100:.4f} cm")
print("variants")
def rk4v(y, dt, steps, mode):
    y = y.copy()
    for _ in range(steps):
        def F(z):
            zz = z.copy()
            q = zz[sl["q"]].reshape(n, 3); w = zz[sl["w"]].reshape(n, 3)
            if mode in ("qn", "both"):
                q /= np.linalg.norm(q, axis=1)[:, None]
            if mode in ("wp", "both"):
                qh = q / np.linalg.norm(q, axis=1)[:, None]
                w -= np.sum(w * qh, axis=1)[:, None] * qh
            zz[sl["q"]] = q.ravel(); zz[sl["w"]] = w.ravel()
            return rhs(0, zz)
        k1 = F(y); k2 = F(y + 0.5*dt*k1); k3 = F(y + 0.5*dt*k2); k4 = F(y + dt*k3)
        y = y + dt/6*(k1 + 2*k2 + 2*k3 + k4); project(y, n)
    return y
rng = np.random.default_rng(0)
for trial in range(2):
    s0 = swinging_state(rng)
    ref = solve_ivp(rhs, (0, 5.0), s0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    pr = point_positions(params, ref)
    print(trial, {m: round(100*np.max(np.linalg.norm(point_positions(params, rk4v(s0, 0.01, 500, m)) - pr, axis=1)), 3) for m in ("none", "qn", "wp", "both")})

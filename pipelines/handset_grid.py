"""The hand-set reference gains of the held-out evaluation: equal gains on a coarse grid over 24 family draws
(paper and dense, training seeds 0-11); prints success and failure shares per vector (docs/model.md §11).

    python pipelines/handset_grid.py
"""
import numpy as np, itertools
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.scenario_draws import ScenarioConfig, draw
from pso_payload.sim.plant import VehicleParams
V = VehicleParams()
cfg = ScenarioConfig(distribution="family")
scs = [draw(fam, s, cfg, V) for fam in ("paper", "dense") for s in range(12)]
km, kt = (0.1, 0.3, 0.6, 1.0), (0.05, 0.1, 0.2, 0.4)
G = np.array([[a, a, a, b, b, b] for a, b in itertools.product(km, kt)])
r = simulate(scs, G)
st = np.array(r.status_names).reshape(r.J.shape)
for i, g in enumerate(G):
    ok = (st[:, i] == "reached").mean()
    fails = np.isin(st[:, i], ["collision", "diverged", "stuck", "swing"]).mean()
    print(g[[0, 3]], "reached %.2f failed %.2f" % (ok, fails), "median J %.0f" % np.median(r.J[:, i]), dict(zip(*np.unique(st[:, i], return_counts=True))))

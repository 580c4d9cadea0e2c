"""What each re-flight of the held-out evaluation costs (pipeline/evaluate.py): CPU time of the same held-out flights
at the job's dt (10 ms), again at dt = 1 ms (sim.assess.fine_step_setup, counted) and with only the plant at 1 ms
(sim.assess.fine_plant_setup, not counted).

    python benchmarks/evaluation_cost.py [--scenarios 30] [--family paper] [--runs 3]

The evaluation's three gain vectors (a tuned `paper` optimum, the hand-set and the paper's SAPSO gains) on M held-out
draws of the family, default settings; median (range) of ``--runs`` runs each, numba's default threads.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pso_payload.pipeline.evaluate import HAND_SET, PAPER_SAPSO
from pso_payload.sim.assess import fine_plant_setup, fine_step_setup
from pso_payload.sim.closed_loop import Setup, simulate
from pso_payload.sim.plant import VehicleParams
from pso_payload.sim.scenario_draws import ScenarioConfig, held_out

TUNED = [0.00656, 0.0216, 0.515, 1.01, 4.35, 3.06]  # a tuned paper-budget optimum (docs/model.md §13)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=30)
    ap.add_argument("--family", default="paper")
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    scenarios = held_out(a.family, ScenarioConfig(), VehicleParams(), a.scenarios)
    G = np.array([TUNED, HAND_SET, PAPER_SAPSO])
    setup = Setup()
    times = {}
    cases = (("10 ms", setup), ("1 ms", fine_step_setup(setup)), ("plant alone at 1 ms", fine_plant_setup(setup)))
    for name, st in cases:
        simulate(scenarios[:1], G[:1], setup=st, gain_bounds=(1e-4, 10.0))  # compile / load the kernels
        ts = []
        for _ in range(a.runs):
            t0 = time.process_time()
            simulate(scenarios, G, setup=st, gain_bounds=(1e-4, 10.0))
            ts.append(time.process_time() - t0)
        times[name] = float(np.median(ts))
        print(f"{name}: {np.median(ts):.2f} s CPU ({min(ts):.2f}-{max(ts):.2f}, {a.runs} runs), "
              f"{a.scenarios} x {len(G)} flights on '{a.family}' draws")
    extra = times["plant alone at 1 ms"] / (times["10 ms"] + times["1 ms"])
    print(f"the plant-only re-flight adds {100 * extra:.0f} % to the evaluation's flight time")


if __name__ == "__main__":
    main()

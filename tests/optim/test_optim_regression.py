"""Bitwise regression of every optimiser: each run equals the digests stored before a refactor.

``tests/data/optim_regression.json`` holds, per (variant, fitness, seed), the SHA-256 of every
array of the OptimResult (positions, fitness, exact mask, gbest and the other per-iteration
columns), the best point and value, the evaluation and NaN counts and ``info``. The fitnesses are
tiny: a rugged sphere, the same with bounds (a pruned value comes back as a lower bound), one
with a non-finite value in every batch, and one that is never finite. A change that moves a
single bit of any optimiser's decisions or record fails here; a deliberate one needs new digests
(``python tests/optim/test_optim_regression.py --write``) and a reason in the commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from pso_payload.optim.base import Budget, Evaluation
from pso_payload.optim.ngopt import import_nevergrad
from pso_payload.optim.pso import PSOConfig
from pso_payload.optim.cmaes import CMAESConfig
from pso_payload.optim.registry import VARIANTS, optimise

STORED = Path(__file__).resolve().parents[1] / "data" / "optim_regression.json"
BOX = np.array([[0.001, 1.0], [0.001, 1.0], [-2.0, 3.0], [0.0, 0.5]])
SEEDS = (0, 7)


def rugged(x):
    return np.sum((x - 0.3) ** 2, axis=1) + 0.05 * np.sin(20 * x).sum(axis=1) + 1.0


class Bounded:
    """``rugged`` with bounds: a value above its bound comes back as a lower bound between the two."""

    accepts_bound = True

    def __call__(self, x, bound=None):
        f = rugged(x)
        if bound is None:
            return f
        over = f > bound
        return Evaluation(values=np.where(over, bound + 0.5 * (f - bound), f), exact=~over)


def holes(x):
    f = rugged(x)
    f[int(1e3 * x[0, 0]) % len(f)] = np.nan
    return f


FITNESSES = {"rugged": rugged, "bounded": Bounded(), "holes": holes, "never": lambda x: np.full(len(x), np.inf)}
CONFIGS = {v: v for v in VARIANTS}
CONFIGS.update({"tviw_printed_reflect": PSOConfig(variant="tviw", tviw_schedule="printed", boundary="reflect"),
                "sapso_random": PSOConfig(variant="sapso", boundary="random"),
                "cmaes_ipop": CMAESConfig(restarts=3), "cmaes_bipop": CMAESConfig(restarts=4, restart_mode="bipop")})
BUDGETS = {"ngopt": Budget(particles=7, iterations=2)}  # NGOpt chooses MetaModel here: at most 15 points (D = 4)


def digest(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def compute(name: str, fit: str, seed: int) -> dict:
    budget = BUDGETS.get(name, Budget(particles=12, iterations=15))
    r = optimise(CONFIGS[name], FITNESSES[fit], BOX, budget, np.random.default_rng(seed))
    out = {k: digest(getattr(r, k)) for k in ("best_position", "gbest", "mean_fitness", "best_fitness_iter", "w",
                                               "c1", "c2", "mean_abs_velocity", "diversity", "positions", "fitness",
                                               "exact")}
    out.update(best_fitness=repr(r.best_fitness), evaluations=r.evaluations, nan_count=r.nan_count,
               variant=r.variant, info=json.loads(json.dumps(r.info, default=str)))
    return out


CASES = [(n, f, s) for n in CONFIGS for f in FITNESSES for s in SEEDS]


@pytest.fixture(scope="module")
def stored():
    return json.loads(STORED.read_text())


@pytest.mark.parametrize("name,fit,seed", CASES)
def test_optimiser_is_bitwise_identical_to_the_stored_digests(name, fit, seed, stored):
    if name == "ngopt":
        pytest.importorskip("nevergrad")
    assert compute(name, fit, seed) == stored[f"{name}/{fit}/{seed}"]


if __name__ == "__main__" and "--write" in sys.argv:
    import_nevergrad()
    STORED.write_text(json.dumps({f"{n}/{f}/{s}": compute(n, f, s) for n, f, s in CASES}, indent=1, sort_keys=True)
                      + "\n")
    print(f"wrote {len(CASES)} digests to {STORED}")

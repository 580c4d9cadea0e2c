"""CMA-ES baseline (``variant=cmaes``, not in the paper): pycma's ask/tell on the same budget and record.

Search space. pycma runs in the unit cube [0, 1]^D; a point u is evaluated at
``clip(low + u (high - low), low, high)`` (the clip only guards round-off). The unit cube makes
one isotropic ``sigma0`` mean the same fraction of every parameter's range. Bounds are pycma's
``BoundaryHandler = BoundTransform`` on [0, 1]: every solution ``ask`` returns is already
inside the box (a piecewise linear-quadratic, periodic map of the unbounded genotype), so the
fitness is called only at feasible points and its values reach pycma unchanged. BoundPenalty,
pycma's alternative, evaluates a repaired point and adds a penalty to its f-value, which would
make the values pycma ranks differ from the recorded fitness.

Settings. ``popsize = budget.particles`` (50 for the paper's budget), ``x0`` = the relative
position of the initial mean in every range (0.5 = the box centre), ``sigma0`` = initial step
size as a fraction of the range (0.25: pycma's advice is about a quarter of the domain width;
x0 +- 2 sigma0 spans the box). Everything else is pycma's default, no ``maxfevals``:
the budget is enforced here, so a run's trajectory does not depend on the total budget.

Seeding. Each pycma run gets ``randn = numpy.random.RandomState(s).randn`` with an integer ``s``
drawn from the Generator passed in, and ``seed = nan`` (pycma then leaves numpy's global random
state alone). pycma's own ``seed=s`` draws the same numbers from the global state, so a run
here is bitwise the run ``cma.CMAEvolutionStrategy(x0, sigma0, {"seed": s, ...})`` gives
(``tests/optim/test_baselines.py``). The seeds are in ``OptimResult.info["runs"]``.

Budget. One fitness call evaluates ``budget.particles`` points. A generation of ``popsize =
m * particles`` points (IPOP and BIPOP restarts multiply it) is evaluated in m consecutive calls
and told to pycma as a whole. The run stops after exactly ``budget.iterations`` calls; a
generation cut by the end of the budget has its evaluated points counted (gbest) but is not
told. When pycma's own termination criteria stop a run (``es.stop()``), the next restart starts
if ``restarts`` allow; otherwise the optimiser stops early and the result holds the calls made
(``evaluations < particles * iterations``; ``info["stopped_early"]``).

Restarts (``restarts`` > 0). ``restart_mode="ipop"``: restart r has popsize ``2^r particles``
(pycma's ``incpopsize = 2``) and sigma0. ``"bipop"``: pycma's ``fmin`` BIPOP rule: after the
first run, a small-population run (popsize ``particles * 2^(r_large)^(U^2)``, sigma0 ``* 0.01^U``,
maxiter half the large runs' evaluations over its popsize) whenever the small runs have used
fewer evaluations than the large ones, else the next doubled large-population run. The
small popsize is rounded *up* to a multiple of ``particles`` so that every call stays a full
batch (pycma's fmin rounds down to any integer). Every restart starts from a uniform random
mean in the box (Auger-Hansen IPOP; pycma's fmin would reuse x0). U, the restart means and the
seeds come from the Generator passed in.

No pruning: CMA-ES ranks every candidate of a generation (weights by rank, the step-size path
needs the whole ordering), so it needs every exact value and passes no bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import Ask, Budget, Callback, Fitness, OptimResult, check_choice, check_count, check_real, minimise

RESTART_MODES = ("ipop", "bipop")
INCPOPSIZE = 2  # pycma's IPOP factor


@dataclass(frozen=True)
class CMAESConfig:
    """pycma CMA-ES in the unit cube; popsize = budget.particles."""

    variant: str = "cmaes"
    sigma0: float = 0.25  # initial step size, fraction of each parameter's range
    x0: float = 0.5  # initial mean, relative position in each range (0.5 = box centre)
    restarts: int = 0  # IPOP/BIPOP restarts within the budget (0 = none)
    restart_mode: str = "ipop"  # ipop | bipop

    def __post_init__(self):
        check_choice("variant", self.variant, ("cmaes",))
        check_real("sigma0", self.sigma0, 0.0, 1.0, low_open=True)
        check_real("x0", self.x0, 0.0, 1.0)
        check_count("restarts", self.restarts, low=0)
        check_choice("restart_mode", self.restart_mode, RESTART_MODES)


def check_budget(config: CMAESConfig, budget: Budget) -> None:
    """pycma needs a population of at least 2 (its recombination weights)."""
    if budget.particles < 2:
        raise ValueError(f"particles must be >= 2 for variant 'cmaes' (pycma), got {budget.particles}")


def cma_options(popsize: int, seed: int, maxiter: float | None = None) -> dict:
    """The pycma options of one run (documented in the module docstring)."""
    import cma

    opts = {"popsize": popsize, "bounds": [0.0, 1.0], "BoundaryHandler": cma.BoundTransform, "seed": math.nan,
            "randn": np.random.RandomState(seed).randn, "verbose": -9, "verb_log": 0, "verb_disp": 0}
    if maxiter is not None:
        opts["maxiter"] = maxiter
    return opts


def unit_to_box(u: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Points of the unit cube (N, D) -> the box (clip guards round-off)."""
    low, high = bounds[:, 0], bounds[:, 1]
    return np.clip(low + u * (high - low), low, high)


class _Plan:
    """Popsize, sigma0, mean and maxiter of each run (first run, then IPOP or BIPOP restarts)."""

    def __init__(self, config: CMAESConfig, particles: int, d: int, rng: np.random.Generator):
        self.config, self.particles, self.d, self.rng = config, particles, d, rng
        self.runs = 0
        self.large = 0  # restarts in the large-population regime
        self.evals = {"small": 0, "large": 0}

    def next(self) -> dict | None:
        cfg, n = self.config, self.particles
        r = self.runs
        if r > cfg.restarts:
            return None
        self.runs += 1
        seed = int(self.rng.integers(1, 2**32))
        if r == 0:  # counts as "small" for BIPOP's budget accounting (as in pycma's fmin)
            return dict(popsize=n, sigma0=cfg.sigma0, x0=np.full(self.d, cfg.x0), seed=seed, regime="small",
                        maxiter=None)
        x0 = self.rng.random(self.d)
        if cfg.restart_mode == "ipop" or self.evals["small"] >= max(1, self.evals["large"]):
            self.large += 1
            return dict(popsize=n * INCPOPSIZE ** self.large, sigma0=cfg.sigma0, x0=x0, seed=seed, regime="large",
                        maxiter=None)
        u_sigma, u_pop = self.rng.random(), self.rng.random()
        pop = int(n * (INCPOPSIZE ** self.large) ** (u_pop ** 2))
        pop = n * math.ceil(pop / n)  # full batches only
        return dict(popsize=pop, sigma0=cfg.sigma0 * 0.01 ** u_sigma, x0=x0, seed=seed, regime="small",
                    maxiter=max(1.0, 0.5 * self.evals["large"] / pop))


class CMASearch:
    """pycma runs (restarts as planned) as one ask/tell optimiser (base.minimise): a generation of
    ``popsize`` points is asked in batches of ``particles`` and told to pycma once it is complete."""

    def __init__(self, config: CMAESConfig, bounds: np.ndarray, budget: Budget, rng: np.random.Generator):
        self.bounds, self.n, self.iterations = bounds, budget.particles, budget.iterations
        self.plan = _Plan(config, budget.particles, bounds.shape[0], rng)
        self.runs, self.calls = [], 0
        self.es = self.spec = None
        self.parts = []  # the batches of the current generation not asked yet
        self.u, self.costs = None, []

    @property
    def info(self) -> dict:
        return {"bounds_handling": "BoundTransform on the unit cube", "runs": self.runs,
                "stopped_early": self.calls < self.iterations}

    def _start(self) -> bool:
        """The next run of the plan; False if there is none."""
        import cma

        spec = self.plan.next()
        if spec is None:
            return False
        self.spec = spec
        self.es = cma.CMAEvolutionStrategy(spec["x0"], spec["sigma0"],
                                           cma_options(spec["popsize"], spec["seed"], spec["maxiter"]))
        record = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in spec.items()}
        record.update(first_call=self.calls, generations=0, stop=None, calls=0)
        self.runs.append(record)
        return True

    def stop(self) -> bool:
        if self.parts:
            return False
        if self.es is None and not self._start():
            return True
        while stop := self.es.stop():  # pycma's termination criteria: the next run, if any
            self.runs[-1]["stop"] = {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in stop.items()}
            self.plan.evals[self.spec["regime"]] += self.runs[-1]["calls"] * self.n
            if not self._start():
                return True
        self.u = self.es.ask()
        self.parts = np.split(unit_to_box(np.asarray(self.u, dtype=float), self.bounds), self.spec["popsize"] // self.n)
        self.costs = []
        return False

    def ask(self) -> Ask:
        return Ask(self.parts.pop(0))

    def tell(self, cost: np.ndarray, exact: np.ndarray) -> None:
        self.calls += 1
        self.runs[-1]["calls"] += 1
        self.costs.append(cost)
        if not self.parts:  # the generation is complete (one cut by the end of the budget is never told)
            self.es.tell(self.u, np.concatenate(self.costs).tolist())
            self.runs[-1]["generations"] += 1


def run(config: CMAESConfig, fitness: Fitness, bounds: np.ndarray, budget: Budget, rng: np.random.Generator,
        callback: Callback | None = None) -> OptimResult:
    """pycma CMA-ES (restarts as configured) for at most ``budget.iterations`` calls of ``budget.particles`` points."""
    check_budget(config, budget)
    return minimise("cmaes", CMASearch(config, bounds, budget, rng), fitness, bounds, budget, callback)

"""What a study's planned jobs cost, in closed-loop flights (printed before anything runs).

A job of ``budget.particles`` x ``budget.iterations`` evaluations on K training scenarios
(``scenario.train``) flies evaluations x K flights in its optimiser (a K-scenario evaluation is K
flights in one kernel call); then its best gains are re-flown with recording and once more at
dt = 1 ms (about :data:`FINE_DT_FLIGHTS` flights' worth, no early stop) per training scenario;
the held-out evaluation flies M scenarios x 3 gain vectors per job.
"""

from __future__ import annotations

from collections import Counter

from .spec import Study, Sweep, describe, job_budget

FINE_DT_FLIGHTS = 10  # the 1 ms assessment flight is ~10 flights at 10 ms
HELD_OUT_GAINS = 3  # tuned, hand-set and the paper's gains


def lines(study: Study, sweeps: list[Sweep]) -> tuple[list[str], int]:
    """The plan, one line per sweep and per (evaluations, K), and the total number of closed-loop flights."""
    out: list[str] = []
    tuning = extra = jobs = 0
    for sw in sweeps:
        out.append(describe(sw))
        groups: Counter = Counter()
        for job in sw.jobs():
            p, k, train = job_budget(job, sw.fixed)
            groups[(p * k, train)] += 1
        for (evals, train), n in groups.items():
            out.append(f"  {n} jobs x {evals:,} evaluations x {train} scenario(s) = {n * evals * train:,} flights")
            tuning += n * evals * train
            extra += n * train * (2 + FINE_DT_FLIGHTS)
            jobs += n
    held = 0
    ev = study.cfg.get("evaluate")
    if ev:
        held = jobs * int(ev["scenarios"]) * HELD_OUT_GAINS
        out.append(f"held-out evaluation: {jobs} jobs x {ev['scenarios']} scenarios x {HELD_OUT_GAINS} gain vectors = "
                   f"{held:,} flights")
    out.append(f"re-flights and the 1 ms assessment of the best gains: ~{extra:,} flight-equivalents")
    out.append(f"{study.name} study: {jobs} jobs, {tuning:,} closed-loop flights in the optimisers, "
               f"~{tuning + held + extra:,} in all")
    return out, tuning + held + extra

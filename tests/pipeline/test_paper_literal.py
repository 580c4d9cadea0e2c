"""experiment=paper_literal reproduces the first version's results (commit 3f46e09) bitwise at a small budget.

The values below are that commit's `python -m pso_payload.run -m variant=classic,de experiment=quick`
(6 particles x 3 iterations, dt 10 ms, horizon 60 s), read from its summary.json files; today's
code with `experiment=paper_literal` and the same budget must give the same J and gains exactly.
At the paper budget the same holds flight by flight (tests/sim/test_regression.py); the previous
reports/paper numbers are therefore reproduced exactly, far inside J's numerical error.
"""

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J

OLD = {  # variant: (J, gains k_mx .. k_tz), commit 3f46e09
    "classic": (27869.899772087705, (0.2611196050832749, 0.33941553895916743, 0.017384718022150553,
                                     0.19620570026714604, 0.6063725663072775, 0.5401349492058787)),
    "de": (20756.98919595139, (0.6373247256341329, 0.18022640144058594, 0.43595027806888925, 0.5096291164704153,
                               0.9020147997002077, 0.805688813471912)),
}
GAINS = ("k_mx", "k_my", "k_mz", "k_tx", "k_ty", "k_tz")


@pytest.mark.parametrize("variant", sorted(OLD))
def test_paper_literal_reproduces_the_first_version(tmp_path, variant):
    cfg = C.compose([f"variant={variant}", "experiment=paper_literal", "budget.particles=6", "budget.iterations=3",
                     "sim.horizon=60", "sim.dt=0.01", "job.record=false", "job.progress=false"])
    s = J.run_job(cfg, tmp_path)
    assert s.complete, s.error
    want_J, want_gains = OLD[variant]
    assert s.J == want_J
    assert tuple(s.gains[g] for g in GAINS) == want_gains
    assert s.status == "reached"  # the first version's "ok", settled at the target

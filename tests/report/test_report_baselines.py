"""Issue 10 item 4: ``python -m pso_payload.run -m variant=classic,tviw,sapso,de,cmaes,random,lhs`` runs (quick
budget) and the paper report shows every variant, the baselines marked as not in the paper, while the
sentences about the paper's claims compare the paper's three variants only."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from pso_payload.report.core.lines import unwrap_markdown
from pso_payload.report.core.style import LABEL, LINESTYLE
from pso_payload.report.paper import build as rp

ALL = ("classic", "tviw", "sapso", "de", "cmaes", "random", "lhs")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("baselines")
    p = subprocess.run([sys.executable, "-m", "pso_payload.run", "-m", "experiment=quick", "job.record=false",
                        "job.progress=false", "variant=" + ",".join(ALL), "seed=0,1", f"hydra.sweep.dir={root / 'sweep'}"],
                       capture_output=True, text=True, timeout=600, cwd=root)
    assert p.returncode == 0, p.stderr[-3000:]
    out = root / "report"
    rp.build_report([root / "sweep"], out)
    return out


def test_every_variant_is_in_every_table(report):
    for stem in ("results", "gains", "jobs"):
        assert set(pd.read_csv(report / f"{stem}.csv").variant) == set(ALL), stem
    st = pd.read_csv(report / "stats.csv")
    assert set(st.a) | set(st.b) == set(ALL)
    md = (report / "results.md").read_text()
    assert all(LABEL[v] in md for v in ALL)
    readme = unwrap_markdown((report / "README.md").read_text())
    success = next(line for line in readme.splitlines() if line.startswith("* **Success rate**"))
    pruning = next(line for line in readme.splitlines() if line.startswith("* **Pruning**"))
    for v in ALL:  # every variant in the success-rate sentence, the pruning sentence and the closest approaches
        assert f"{LABEL[v]} " in success and LABEL[v] in pruning
    assert "None pruned: " in pruning and "CMA-ES (baseline)" in pruning.split("None pruned: ")[1]  # ranks all: unpruned
    assert set(pd.read_csv(report / "results.csv").query("variant == 'cmaes'").pruned_evaluations) == {0}


def test_baselines_are_marked_not_in_the_paper(report):
    readme = unwrap_markdown((report / "README.md").read_text())
    assert ("**Variants:** classic PSO, PSO-TVIW, SAPSO (the paper's); DE (baseline), CMA-ES (baseline), random search "
            "(baseline), Latin hypercube (baseline) (baselines, **not in the paper**; dashed lines in the figures).") in readme
    assert "Baselines (not in the paper) against the best PSO variant" in readme
    for v in ("de", "cmaes", "random", "lhs"):
        assert f"{LABEL[v]} ends at" in readme and LINESTYLE[v] == "--"
    assert "closest of the paper's variants" in readme and all(LINESTYLE[v] == "-" for v in ("classic", "tviw", "sapso"))
    assert (report / "fig3_convergence_paper.png").is_file() and (report / "fig4_xy_paper.png").is_file()

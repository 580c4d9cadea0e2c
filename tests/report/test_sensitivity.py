"""Which gains matter (issue 19 item 2): the reference report flies each layout's best known gains with one gain at
a time x 0.9 and x 1.1, with the best job's own settings, and says which gains the flight depends on."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import jobdir as jd
from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline.config import compose, config_hash, resolved_config
from pso_payload.report.core.jobs import ReportInputError
from pso_payload.report.reference import sensitivity as sens
from pso_payload.report.reference.build import main as reference
from pso_payload.sim.closed_loop import simulate
from pso_payload.sim.gains import GAIN_NAMES

GAINS = (0.3, 0.3, 0.3, 0.05, 0.05, 0.05)


def _job(d, overrides=("layout=paper", "sim.horizon=40")) -> dict:
    """A complete reference job whose summary carries a real resolved config (only the flight's files are fake)."""
    cfg = compose(list(overrides))
    s = {"version": 2, "complete": True, "variant": "de", "seed": 0, "layout": "paper", "status": "timeout",
         "gains": dict(zip(GAIN_NAMES, GAINS)), "J": 1.0, "objective": 1.0, "best_fitness": 1.0, "evaluations": 10,
         "min_clearance_m": 1.0, "git_commit": "abc", "config": resolved_config(cfg), "config_hash": config_hash(cfg)}
    d.mkdir(parents=True)
    jf.write_json(d / jd.SUMMARY, s)
    jf.write_table(d / jd.CONVERGENCE, jf.table({"iteration": np.arange(1), "gbest": np.array([1.0])}))
    for name in (jd.TRAJECTORY, jd.PARTICLES, jd.OBSTACLES):
        jf.write_table(d / name, jf.table({"t_s": np.zeros(1)}))
    jf.write_manifest(d, [jd.SUMMARY, *jd.OUTPUTS], s["config_hash"])
    return s


def test_each_gain_is_flown_at_0_9_and_1_1_with_the_jobs_settings(tmp_path):
    s = _job(tmp_path / "job")
    t = sens.sensitivity(s, "job")
    assert len(t) == 13 and list(t.gain[:3]) == ["(best gains)", "k_mx", "k_mx"]
    spec = sens.job_spec(s, "job")
    assert spec.sim.horizon == 40.0  # the job's own settings, not the defaults
    G = np.tile(GAINS, (3, 1))
    G[1, 3] *= 0.9
    G[2, 3] *= 1.1
    direct = simulate(spec.training_scenarios()[0], G, setup=spec.setup())
    got = t.set_index(["gain", "factor"])
    assert got.loc[("(best gains)", 1.0), "J"] == direct.J[0]
    assert got.loc[("k_tx", 0.9), "J"] == direct.J[1] and got.loc[("k_tx", 1.1), "J"] == direct.J[2]
    assert got.loc[("k_tx", 0.9), "value"] == pytest.approx(0.045)
    assert got.loc[("k_tx", 1.1), "J_change"] == pytest.approx((direct.J[2] - direct.J[0]) / direct.J[0])
    assert not t.outside_box.any()  # every perturbed gain is inside [0.001, 1]


def test_the_sentence_names_the_gains_the_flight_depends_on():
    rows = [{"layout": "paper", "gain": "(best gains)", "factor": 1.0, "value": np.nan, "J": 100.0,
             "status": "reached", "J_change": 0.0, "outside_box": False}]
    change = {"k_mx": (0.001, 0.002), "k_my": (0.0, 0.0), "k_mz": (0.0, 0.0), "k_tx": (0.05, -0.03),
              "k_ty": (0.004, 0.0), "k_tz": (0.0, 0.0)}
    for g, (lo, hi) in change.items():
        for f, c in ((0.9, lo), (1.1, hi)):
            rows.append({"layout": "paper", "gain": g, "factor": f, "value": 0.1 * f, "J": 100.0 * (1 + c),
                         "status": "swing" if g == "k_ty" and f == 0.9 else "reached", "J_change": c,
                         "outside_box": False})
    t = pd.DataFrame(rows)
    assert sens.depends_on(t) == (["k_tx", "k_ty"], ["k_mx", "k_my", "k_mz", "k_tz"])  # k_ty: its status changes
    text = sens.sentence("paper", t)
    assert text.startswith("`paper` (best known J 100.0, reached): the flight depends on k_tx, k_ty")
    assert "hardly on k_mx, k_my, k_mz, k_tz" in text and "largest change: k_tx x 0.9, J +5.00 % (reached)" in text


def test_the_reference_report_writes_the_table_and_refuses_an_altered_config(tmp_path):
    _job(tmp_path / "ref" / "de", ("layout=paper",))  # the default settings: the only ones the reference counts
    out = tmp_path / "reports" / "reference"
    assert reference([str(tmp_path / "ref"), "--layouts", "paper", "--out", str(out)]) == 0
    csv = pd.read_csv(out / "sensitivity.csv")
    assert len(csv) == 13 and set(csv.status) <= {"reached", "timeout", "collision", "diverged", "stuck", "swing"}
    readme = (out / "README.md").read_text()
    assert "## Which gains matter" in readme and "| paper | k_tz | 0.05 |" in readme
    assert "* `paper` (best known J " in readme and max(map(len, readme.splitlines())) <= 300
    s = dict(_job(tmp_path / "other"), config_hash="0" * 16)
    with pytest.raises(ReportInputError, match="altered"):
        sens.job_spec(s, "other")

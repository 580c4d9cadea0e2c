"""optim.* (the search space) through the config and one job: composed defaults, validation naming the key,
a job in log space writing gains (gain units, inside the gain box) everywhere."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline.jobdir import CONVERGENCE, PARTICLES, SUMMARY
from pso_payload.pipeline.schema import check_key
from pso_payload.sim.gains import GAIN_NAMES

QUICK = ["experiment=quick", "job.record=false", "job.progress=false"]


def test_default_config_searches_log10_of_the_gains():
    spec = C.build(C.compose())
    assert spec.space.kind == "log"
    assert spec.space.lower == (1e-4,) * 6 and spec.space.upper == (10.0,) * 6  # docs/model.md §13
    lo, hi = spec.space.gain_bounds
    np.testing.assert_array_equal(spec.space.box(), np.log10(np.column_stack([lo, hi])))


def test_paper_literal_searches_the_gains_on_the_papers_box():
    spec = C.build(C.compose(["experiment=paper_literal"]))
    assert spec.space.kind == "linear"
    assert spec.space.box().tolist() == [[0.001, 1.0]] * 6


def test_scalar_or_six_bounds():
    spec = C.build(C.compose(["optim.lower=[1e-4,1e-4,1e-3,1e-3,1e-3,1e-3]", "optim.upper=5"]))
    assert spec.space.lower == (1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3) and spec.space.upper == (5.0,) * 6


@pytest.mark.parametrize("overrides, match", [
    (["optim.lower=0"], r"^optim\.lower must be > 0 for space 'log'"),
    (["optim.lower=2", "optim.upper=1"], r"^optim\.lower must be < upper"),
    (["optim.lower=[0.001,0.001]"], r"^optim\.lower must be one number \(every gain\) or a list of 6, got 2"),
    (["optim.upper=inf"], r"^optim\.upper must hold finite real numbers"),
])
def test_bad_box_fails_naming_the_key(overrides, match):
    with pytest.raises(C.ConfigError, match=match):
        C.build(C.compose(overrides))


def test_linear_box_from_zero_is_allowed():
    assert C.build(C.compose(["optim.space=linear", "optim.lower=0"])).space.lower == (0.0,) * 6


def test_space_outside_the_choices_names_them():
    with pytest.raises(Exception) as info:
        C.compose(["optim.space=cube"])
    exc, text = info.value, []
    while exc is not None:  # Hydra wraps OmegaConf's message
        text.append(str(exc))
        exc = exc.__cause__
    assert "Invalid value 'cube'" in "\n".join(text) and "log, linear" in "\n".join(text)


def test_unknown_optim_key_suggests_the_close_one():
    with pytest.raises(C.ConfigError, match=r"did you mean 'optim.space'"):
        check_key("optim.spaces")
    check_key("optim.lower")


def test_a_config_without_the_node_is_the_old_linear_search():
    """A job directory written before issue 19 has no optim.* node: it searched the gains on [0.001, 1]."""
    from omegaconf import OmegaConf

    c = OmegaConf.to_container(C.compose(QUICK), resolve=True)
    del c["optim"]
    spec = C.build(OmegaConf.create(c))
    assert spec.space.kind == "linear" and spec.space.box().tolist() == [[0.001, 1.0]] * 6


def test_log_space_job_writes_gain_units_inside_the_box(tmp_path):
    lower, upper = [1e-4, 1e-4, 1e-3, 1e-3, 1e-3, 1e-3], [10.0, 10.0, 1.0, 30.0, 30.0, 30.0]
    cfg = C.compose([*QUICK, f"optim.lower={lower}", f"optim.upper={upper}", "variant=random"])
    s = J.run_job(cfg, tmp_path)
    assert s.complete, s.error
    d = json.loads((tmp_path / SUMMARY).read_text())
    assert (d["search_space"], d["gain_lower"], d["gain_upper"]) == ("log", lower, upper)
    best = np.array([d["gains"][g] for g in GAIN_NAMES])
    assert np.all(best >= lower) and np.all(best <= upper)
    parts = pd.read_parquet(tmp_path / PARTICLES)
    G = parts[list(GAIN_NAMES)].to_numpy()
    assert np.all(G >= lower) and np.all(G <= upper)
    # gain units: random search is uniform in log10(gain): of 18 draws some k_tx exceed 1, some k_mx lie below 1e-3
    assert np.any(G[:, 3] > 1.0) and np.any(G[:, 0] < 1e-3)
    # the summary's best gains are the particle row with the best exact fitness, the same numbers
    row = parts.loc[parts.fitness[~parts.pruned].idxmin()]
    assert [row[g] for g in GAIN_NAMES] == best.tolist()
    assert d["best_fitness"] == pd.read_parquet(tmp_path / CONVERGENCE).gbest.iloc[-1] == row.fitness


def test_linear_job_is_the_job_without_a_space(tmp_path):
    """optim.space=linear on [0.001, 1] is the run of the gains themselves: the default config's J and gains
    equal a direct optimise() on the gain box with the same fitness and seed."""
    from pso_payload.optim.registry import optimise
    from pso_payload.sim.fitness import make_fitness

    ov = [*QUICK, "optim.space=linear", "optim.lower=0.001", "optim.upper=1.0"]
    s = J.run_job(C.compose(ov), tmp_path)
    spec = C.build(C.compose(ov))
    fit = make_fitness(spec.training_scenarios(), setup=spec.setup())
    r = optimise(spec.optimiser, fit, np.array([[0.001, 1.0]] * 6), spec.budget, np.random.default_rng(spec.seed))
    assert [s.gains[g] for g in GAIN_NAMES] == r.best_position.tolist() and s.best_fitness == r.best_fitness
    assert s.search_space == "linear" and s.gain_lower == [0.001] * 6

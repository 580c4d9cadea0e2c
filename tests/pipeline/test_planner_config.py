"""Planner options of issue 20 in the config: every preset composes and builds, planner=paper is the default
planner, bad values fail before anything runs naming the key and what is allowed (exit 2 on the CLI)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest
from hydra.errors import HydraException

from pso_payload.pipeline import config as C
from pso_payload.sim.leader import LeaderParams


@pytest.mark.parametrize("preset, want", [
    ("paper", {}), ("whole_body", {"whole_body": True}), ("cbf", {"cbf": True}), ("zv", {"shaper": "zv"}),
    ("all", {"whole_body": True, "cbf": True, "shaper": "zv"}),
])
def test_each_planner_preset_composes_and_builds(preset, want):
    spec = C.build(C.compose([f"planner={preset}"]))
    assert spec.planner == dataclasses.replace(LeaderParams(), **want)


def test_paper_literal_keeps_every_option_off():
    p = C.build(C.compose(["experiment=paper_literal"])).planner
    assert (p.whole_body, p.cbf, p.shaper) == (False, False, "none")
    with_options = C.build(C.compose(["experiment=paper_literal", "planner=all"])).planner
    assert with_options.cbf and with_options.feedback == "leader"  # the experiment's own planner keys stay


@pytest.mark.parametrize("override, key", [("planner.cbf_gamma=-1", "planner.cbf_gamma"),
                                           ("planner.cbf_gamma=0", "planner.cbf_gamma"),
                                           ("planner.cbf_gamma=1000", "planner.cbf_gamma"),
                                           ("planner.cbf_margin=-0.1", "planner.cbf_margin")])
def test_bad_planner_values_fail_in_build_naming_the_key(override, key):
    with pytest.raises(C.ConfigError) as e:
        C.build(C.compose([override]))
    assert key in str(e.value)


def test_unknown_shaper_fails_at_compose_with_the_allowed_names():
    with pytest.raises(HydraException) as e:
        C.compose(["planner.shaper=zvd"])
    msg, exc = "", e.value
    while exc is not None:
        msg, exc = msg + str(exc), exc.__cause__
    assert "planner.shaper" in msg and "none" in msg and "zv" in msg


@pytest.mark.parametrize("override", ["planner.cbf_gamma=-1", "planner.shaper=zvd"])
def test_bad_planner_values_exit_2_before_anything_runs(tmp_path, override):
    p = subprocess.run([sys.executable, "-m", "pso_payload.run", override, "job.record=false"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert override.split("=")[0] in p.stderr
    assert not (tmp_path / "outputs").exists()

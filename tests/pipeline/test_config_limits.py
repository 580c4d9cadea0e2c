"""Inputs that mean nothing are refused by config.build, before anything runs, naming the key, the value
and the allowed range (issue 14, item 6); a job that is refused writes no output file."""

from __future__ import annotations

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline.jobdir import SUMMARY

QUICK = ["experiment=quick", "job.progress=false"]


@pytest.mark.parametrize("override, expected", [
    ("sim.gust_std=inf", ["sim.gust_std", "finite", ">= 0", "got inf"]),
    ("sim.gust_std=nan", ["sim.gust_std", "got nan"]),
    ("sim.gust_std=40", ["sim.gust_std", "40 N", "f_max = 27.59 N", "[0, 27.59] N"]),
    ("sim.force_dis=[1e300,0,0]", ["sim.force_dis", "1e+300 N", "maximum thrust", "[0, 27.59] N"]),
    ("sim.torque_dis=[0,0,50]", ["sim.torque_dis", "50 N m", "vehicle.body_radius", "[0, 6.898] N m"]),
    ("sim.penalty_scale=inf", ["sim.penalty_scale", "[0, 1e+06]", "got inf"]),
    ("sim.penalty_scale=-1", ["sim.penalty_scale", "[0, 1e+06]"]),
    ("layout.target=[40,40,50]", ["layout.target", "below the ground", "z <= 0"]),
    ("layout.start=[0,0,2]", ["layout.start", "below the ground", "z <= 0"]),
    ("layout.target=[20000,0,-5]", ["layout.target", "sim.position_limit = 10000 m"]),
    ("layout.target=[5000,5000,-5]", ["sim.horizon = 60 s", "7071 m", "planner.v_max = 2 m/s", "sim.horizon >= 3537 s"]),
    ("sim.horizon=0.05", ["sim.horizon = 0.05 s", "75.66 m", "sim.horizon >= 38.83 s"]),  # (at 2 m/s, 2 m/s^2)
    ("layout.target=[0,0,0]", ["layout.start [0.0, 0.0, 0.0] and layout.target [0.0, 0.0, 0.0] are 0 m apart",
                               "sim.settle_radius"]),
    ("seed=100000000000000000000000", ["seed must be an integer in [0, 2**63 - 1]", "100000000000000000000000"]),
    ("layout.seed=-3", ["layout.seed", "[0, 2**63 - 1]", "-3"]),
    ("sim.disturbance_seed=-1", ["sim.disturbance_seed", "[0, 2**63 - 1]", "-1"]),
    ("sim.dt=1e-7", ["estimated 1.14e+10 flight steps", "sim.horizon / sim.dt 6e+08", "job.max_flight_steps = 1e+09"]),
    ("job.max_flight_steps=0", ["job.max_flight_steps", ">= 1 or null"]),
])
def test_meaningless_input_is_refused_naming_key_value_and_range(override, expected):
    limits = ["planner.v_max=2.0", "planner.a_max=2.0", "sim.horizon_mode=fixed", "sim.horizon=60"]  # the numbers below
    with pytest.raises(C.ConfigError) as e:
        C.build(C.compose([*QUICK, *limits, override]))
    for text in expected:
        assert text in str(e.value), str(e.value)


def test_the_flight_step_limit_is_an_explicit_override():
    spec = C.build(C.compose([*QUICK, "sim.dt=1e-7", "job.max_flight_steps=null"]))
    assert spec.sim.steps == 600_000_000
    C.build(C.compose([*QUICK, "budget.particles=50", "budget.iterations=100"]))  # a paper-sized job is far below it
    C.build(C.compose(["experiment=paper"]))
    C.build(C.compose(["planner=printed", "sim.horizon=1"]))  # no speed or acceleration limit: any horizon


@pytest.mark.parametrize("override, expected", [
    ("sim.horizon_mode=auto", ["sim.horizon_mode", "('fixed', 'scenario')", "'auto'"]),
    ("sim.horizon_factor=0.5", ["sim.horizon_factor", "[1, 100]", "0.5"]),
    ("sim.horizon_settle=-2", ["sim.horizon_settle", "[0, 1e4]", "-2"]),
])
def test_horizon_settings_are_refused_naming_the_key(override, expected):
    with pytest.raises(C.ConfigError) as e:
        C.build(C.compose([*QUICK, override]))
    for text in expected:
        assert text in str(e.value), str(e.value)


def test_the_horizon_check_follows_the_mode():
    far = ["planner.v_max=2.0", "planner.a_max=2.0", "layout.target=[5000,5000,-5]", "job.max_flight_steps=null"]
    with pytest.raises(C.ConfigError, match="sim.horizon = 60 s is shorter"):
        C.build(C.compose([*QUICK, *far, "sim.horizon_mode=fixed"]))
    spec = C.build(C.compose([*QUICK, *far]))  # scenario: the horizon grows with the distance
    T = spec.sim.horizon_for(5000 * 2**0.5, 2.0, 2.0)
    assert T == pytest.approx(2.0 * C.min_flight_time(5000 * 2**0.5, 2.0, 2.0) + 10.0, abs=0.1)
    with pytest.raises(C.ConfigError, match="sim.horizon_settle"):  # no limits and no settle time: no horizon
        C.build(C.compose([*QUICK, "planner=printed", "sim.horizon_settle=0"]))


def test_min_flight_time():
    assert C.min_flight_time(76.0, 2.0, 2.0) == pytest.approx(76.0 / 2.0 + 1.0)  # cruise at v_max
    assert C.min_flight_time(1.0, 2.0, 2.0) == pytest.approx(2.0 * (1.0 / 2.0) ** 0.5)  # never reaches v_max
    assert C.min_flight_time(10.0, 2.0, float("inf")) == pytest.approx(5.0)
    assert C.min_flight_time(10.0, float("inf"), float("inf")) == 0.0


def test_a_refused_job_writes_no_output(tmp_path):
    s = J.run_job(C.compose([*QUICK, "layout.target=[40,40,50]"]), tmp_path)
    assert s.status == "failed" and "layout.target" in s.error and "below the ground" in s.error
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", SUMMARY]


def test_a_job_too_large_for_memory_is_refused_before_it_allocates(tmp_path):
    """job.max_memory (issue 24.9): 1e8 particles are refused naming the estimate and the key; a limit is honoured."""
    from pso_payload.pipeline import memory

    with pytest.raises(C.ConfigError, match=r"job\.max_memory") as info:
        C.build(C.compose(["experiment=quick", "budget.particles=100000000", "budget.iterations=1",
                           "job.max_flight_steps=null"]))
    assert "GiB" in str(info.value) and "budget.particles 100000000" in str(info.value)
    C.build(C.compose(["experiment=quick", "budget.particles=100000", "budget.iterations=1"]))  # ~0.5 GiB: fine
    with pytest.raises(C.ConfigError, match=r"more than job\.max_memory = 0\.1 GiB"):
        C.build(C.compose(["experiment=quick", "budget.particles=100000", "budget.iterations=1", "job.max_memory=0.1"]))
    for bad in ("0", "-1", "inf"):
        with pytest.raises(C.ConfigError, match=r"job\.max_memory must be a number > 0"):
            C.build(C.compose(["experiment=quick", f"job.max_memory={bad}"]))
    # the estimate is an upper bound of what was measured (peak RSS, /usr/bin/time -f %M, docs/pipeline.md)
    for particles, iterations, measured_kb in ((2000, 2, 308764), (40000, 6, 403084), (160000, 2, 510292)):
        assert memory.estimate(particles, iterations) > measured_kb * 1024
    assert memory.limit_bytes(None, physical=10 * 2**30) == 8 * 2**30
    assert memory.limit_bytes(None, physical=float("nan")) == float("inf")


def test_the_memory_limit_is_checked_by_the_command_before_anything_is_written(tmp_path, run_cli):
    p = run_cli(["experiment=quick", "budget.particles=100000000", "job.max_flight_steps=null",
                 "hydra.run.dir=out"], cwd=tmp_path, timeout=120)
    assert p.returncode == 2 and "job.max_memory" in p.stderr and not (tmp_path / "out").exists()

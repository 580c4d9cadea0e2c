"""The flight journal (pipeline/journal.py, ``job.journal``): a run killed mid-way and run again is the uninterrupted
run bit for bit and flies only what the kill lost; a torn, corrupted or foreign journal is never trusted."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from pso_payload.optim.base import Budget, Evaluation
from pso_payload.optim.registry import VARIANTS, make_config, optimise
from pso_payload.pipeline import journal as jr
from pso_payload.pipeline.jobdir import CONVERGENCE, MANIFEST, PARTICLES, TRAJECTORY, read_summary

BOUNDS = np.array([[-2.0, 3.0]] * 4)
HEAD = jr.header("cfg", "code", 8, 4)


class Killed(Exception):
    """The process dies here (the fault injected)."""


class Bowl:
    """A bounded fitness with step counters like the closed loop's: a shifted sphere; above its bound a point's
    value is only the lower bound bound + 1 (a pruned flight)."""

    accepts_bound = True

    def __init__(self, die_at: int | None = None):
        self.calls = self.steps = self.pruned_steps = 0
        self.die_at = die_at

    def __call__(self, x, bound=None):
        if self.die_at is not None and self.calls == self.die_at:
            raise Killed
        self.calls += 1
        v = np.sum((x - 0.7) ** 2, axis=1) + 1.0
        steps = (100 * v).astype(np.int64)
        self.steps += int(steps.sum())
        if bound is None:
            return v
        pruned = v > bound + 1.0
        self.pruned_steps += int(steps[pruned].sum())
        return Evaluation(np.where(pruned, bound + 1.0, v), ~pruned)


def _run(variant, fitness, seed=0, budget=Budget(8, 6)):
    return optimise(make_config(variant), fitness, BOUNDS, budget, np.random.default_rng(seed))


def _same(a, b):
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.fitness, b.fitness, equal_nan=True)
    assert np.array_equal(a.exact, b.exact) and np.array_equal(a.gbest, b.gbest)
    assert np.array_equal(a.best_position, b.best_position) and a.best_fitness == b.best_fitness


@pytest.mark.parametrize("variant", VARIANTS)
def test_a_killed_run_run_again_is_the_uninterrupted_run_bit_for_bit(variant, tmp_path):
    budget = Budget(3, 5) if variant == "ngopt" else Budget(8, 6)  # NGOpt: a budget its choice runs at (ngopt.py)
    head = jr.header("cfg", "code", budget.particles, 4)
    ref_fit = Bowl()
    ref = _run(variant, ref_fit, budget=budget)
    path = tmp_path / jr.JOURNAL
    dying = Bowl(die_at=3)
    with pytest.raises(Killed), jr.JournalFitness(dying, path, head, counters=dying) as f:
        _run(variant, f, budget=budget)
    again = Bowl()
    with jr.JournalFitness(again, path, head, counters=again) as f:
        assert f.status == "replay" and f.journalled == 3
        res = _run(variant, f, budget=budget)
    _same(res, ref)
    assert f.replayed == 3 and again.calls == ref_fit.calls - 3  # only the batches after the kill are flown
    assert (again.steps, again.pruned_steps) == (ref_fit.steps, ref_fit.pruned_steps)  # the journal's counts added
    batches, _, status = jr.load(path, head)  # the journal now holds the whole run
    assert status == "replay" and len(batches) == ref.fitness.shape[0]
    assert all(np.array_equal(b.x, x) for b, x in zip(batches, ref.positions))


def _journal(path, batches=4, seed=0):
    fit = Bowl()
    with jr.JournalFitness(fit, path, HEAD, counters=fit) as f:
        _run("classic", f, seed=seed, budget=Budget(8, batches))
    return fit


def test_a_torn_or_corrupted_tail_ends_the_journal_at_the_last_whole_batch(tmp_path):
    path = tmp_path / jr.JOURNAL
    _journal(path)
    data = path.read_bytes()
    batches, offsets, _ = jr.load(path, HEAD)
    assert len(batches) == 4 and offsets[-1] == len(data)
    path.write_bytes(data[:-5])  # killed while writing the last batch
    assert len(jr.load(path, HEAD)[0]) == 3
    bad = bytearray(data)
    bad[offsets[2] + 20] ^= 0x40  # one bit of batch 2's points
    path.write_bytes(bytes(bad))
    assert len(jr.load(path, HEAD)[0]) == 2
    fit = Bowl()
    with jr.JournalFitness(fit, path, HEAD, counters=fit) as f:  # resumes from the 2 good batches, rewrites the rest
        res = _run("classic", f, budget=Budget(8, 4))
    assert f.replayed == 2 and fit.calls == 2
    assert path.read_bytes() == data  # the same journal as the uninterrupted run's
    _same(res, _run("classic", Bowl(), budget=Budget(8, 4)))


@pytest.mark.parametrize("field,value", [("config_hash", "other"), ("code", "edited"), ("particles", 9)])
def test_a_journal_of_another_config_code_or_shape_is_not_replayed(tmp_path, field, value):
    path = tmp_path / jr.JOURNAL
    _journal(path)
    head = {**HEAD, field: value}
    fit = Bowl()
    with jr.JournalFitness(fit, path, head, counters=fit) as f:
        assert f.status == f"discarded: written with another {field}" and f.journalled == 0
        _run("classic", f, budget=Budget(8, 4))
    assert f.replayed == 0 and fit.calls == 4
    assert jr.load(path, head)[2] == "replay" and jr.load(path, HEAD)[2].startswith("discarded")  # rewritten


def test_a_run_that_asks_other_points_cuts_the_journal_there(tmp_path):
    path = tmp_path / jr.JOURNAL
    _journal(path, seed=0)
    fit = Bowl()
    with jr.JournalFitness(fit, path, HEAD, counters=fit) as f:
        res = _run("classic", f, seed=1, budget=Budget(8, 4))  # another seed: the first batch differs
        assert f.status == "replay cut at batch 0: the run asked other points"
    assert f.replayed == 0 and fit.calls == 4
    batches = jr.load(path, HEAD)[0]
    assert [b.k for b in batches] == [0, 1, 2, 3] and all(np.array_equal(b.x, x) for b, x in zip(batches, res.positions))


def test_garbage_is_no_journal(tmp_path):
    path = tmp_path / jr.JOURNAL
    path.write_bytes(os.urandom(300))
    assert jr.load(path, HEAD)[2] in ("discarded: no whole header", "discarded: unreadable header")
    path.write_bytes(b"")
    assert jr.load(path, HEAD)[2] == "discarded: no whole header"


def test_the_code_fingerprint_follows_the_flight_code(tmp_path):
    pkg = tmp_path / "pso_payload"
    for sub in ("sim", "optim", "pipeline", "report"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "a.py").write_text("x = 1\n")
    before = jr.code_fingerprint(pkg)
    (pkg / "report" / "a.py").write_text("x = 2\n")  # a report change does not touch a flight
    assert jr.code_fingerprint(pkg) == before
    for sub in ("sim", "optim", "pipeline"):  # the flights, the optimisers, the config -> scenario mapping
        (pkg / sub / "a.py").write_text("x = 3\n")
        assert jr.code_fingerprint(pkg) != before, sub
        (pkg / sub / "a.py").write_text("x = 1\n")
    assert jr.code_fingerprint(pkg) == before


# --------------------------------------------------------------------------- end to end: kill -9, run again


def test_a_job_killed_mid_run_resumes_from_its_journal_and_writes_the_uninterrupted_outputs(tmp_path):
    args = ["experiment=quick", "job.progress=false", "job.record=false", "budget.particles=10",
            "budget.iterations=30"]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    cmd = [sys.executable, "-m", "pso_payload.run", *args]
    proc = subprocess.Popen([*cmd, f"hydra.run.dir={killed}"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    path = killed / jr.JOURNAL
    deadline = time.monotonic() + 180
    while proc.poll() is None and time.monotonic() < deadline:  # kill -9 once a few iterations are journalled
        if path.exists() and path.stat().st_size > 5 * (10 * 6 * 8 + 10 * 8 + 10 * 9 + 40):
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / MANIFEST).exists(), "the job finished before it could be killed; make it longer"
    p = subprocess.run([*cmd, f"hydra.run.dir={killed}"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    s = read_summary(killed)
    assert s.complete and 5 <= s.journal_replayed < 30, s.journal_replayed
    assert f"{s.journal_replayed} of 30 iterations replayed from the journal of a killed run" in p.stdout + p.stderr
    assert not path.exists()  # removed once the outputs are complete
    p = subprocess.run([*cmd, "job.journal=false", f"hydra.run.dir={whole}"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    w = read_summary(whole)
    assert w.journal_replayed is None and w.config_hash == s.config_hash
    for name in (PARTICLES, CONVERGENCE, TRAJECTORY):
        a, b = pq.read_table(killed / name), pq.read_table(whole / name)
        assert a.schema.equals(b.schema, check_metadata=True) and a.num_rows == b.num_rows, name
        for col in a.column_names:  # bit for bit (NaN where NaN)
            x, y = (t[col].to_numpy(zero_copy_only=False) for t in (a, b))
            assert (x.tobytes() == y.tobytes()) if x.dtype.kind == "f" else (x == y).all(), (name, col)
    times = {"wall_time_s", "fitness_time_s", "optimiser_time_s", "optimise_time_s", "replay_time_s",
             "parquet_time_s", "recording_time_s", "journal_replayed", "overrides"}
    a, b = s.to_dict(), w.to_dict()
    assert {k: v for k, v in a.items() if k not in times} == {k: v for k, v in b.items() if k not in times}

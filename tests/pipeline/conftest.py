"""Shared test helpers: a job directory written by hand (no flight), complete by the rules of pipeline/jobdir.py;
a separate process holding a job directory's lock; a ``python -m`` command of the package run in a subprocess."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pso_payload.pipeline import jobfiles as jf
from pso_payload.pipeline.jobdir import CONVERGENCE, OUTPUTS, SUMMARY


def write_job(d: Path, summary: dict, seal: bool = True) -> Path:
    """``summary`` as ``d/summary.json`` (JSON as given); when ``seal``, the outputs (a convergence.parquet whose
    final gbest is the summary's ``J``, placeholders for the others) and the manifest, as a finished job leaves them."""
    d.mkdir(parents=True, exist_ok=True)
    (d / SUMMARY).write_text(json.dumps(summary))
    if seal:
        J = summary.get("J")
        pq.write_table(pa.table({"gbest": np.array([np.nan if J is None else J], dtype=np.float64)}), d / CONVERGENCE)
        for name in OUTPUTS:
            if name != CONVERGENCE:
                (d / name).write_bytes(b"placeholder")
        jf.write_manifest(d, [SUMMARY, *OUTPUTS], summary.get("config_hash"))
    return d


@pytest.fixture
def fake_job():
    return write_job


HOLD = """import sys, time
from pso_payload.pipeline.locks import JobLock
lock = JobLock(sys.argv[1], sys.argv[2] or None).acquire()
print("locked", flush=True)
time.sleep(120)
"""


@contextlib.contextmanager
def hold_lock(directory: Path, config_hash: str | None = None):
    """A separate process holding the job lock of ``directory`` (for the config ``config_hash``, if given)."""
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(directory), config_hash or ""], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "locked"
        yield p
    finally:
        p.kill()
        p.wait()


@pytest.fixture
def lock_holder():
    return hold_lock


def run_module(args, cwd, timeout=300, module="pso_payload.run") -> subprocess.CompletedProcess:
    """``python -m <module> <args>`` in ``cwd``, output captured as text."""
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="session")
def run_cli():
    return run_module

"""Shared test helpers: a job directory written by hand (no flight), complete by the rules of pipeline/jobdir.py."""

from __future__ import annotations

import json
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

"""pipelines/reference.py: the best known J per layout counts only intact jobs with the default settings."""
import importlib.util
from pathlib import Path

from pso_payload.pipeline.config import compose, resolved_config
from pso_payload.sim.settings import GAIN_NAMES

ROOT = Path(__file__).resolve().parents[2]


def _pipeline():
    spec = importlib.util.spec_from_file_location("reference_pipeline", ROOT / "pipelines" / "reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _job(fake_job, d: Path, J: float, overrides: list[str]) -> Path:
    cfg = resolved_config(compose(overrides))
    s = {"layout": cfg["layout"]["name"], "variant": cfg["variant"]["name"], "seed": cfg["seed"], "J": J,
         "objective": J, "gains": {g: 0.5 for g in GAIN_NAMES}, "evaluations": 100, "status": "reached", "min_clearance_m": 0.6,
         "git_commit": "abc", "complete": True, "config": cfg}
    return fake_job(d, s)


def test_only_intact_default_setting_jobs_count(tmp_path, fake_job):
    ref = _pipeline()
    _job(fake_job, tmp_path / "ref" / "a", 12.0, ["layout=paper", "variant=de", "pso.particles=100", "seed=0"])
    _job(fake_job, tmp_path / "also" / "b", 11.0, ["layout=paper", "variant=cmaes", "pso.iterations=40", "seed=3"])
    _job(fake_job, tmp_path / "also" / "c", 5.0, ["layout=paper", "variant=de", "planner.feedback=leader"])  # other settings
    bad = _job(fake_job, tmp_path / "also" / "d", 1.0, ["layout=paper", "variant=de"])
    (bad / "summary.json").write_text((bad / "summary.json").read_text().replace('"J": 1.0', '"J": 0.5'))  # tampered
    best, notes = ref.best_known([tmp_path / "ref"], ["paper"])
    assert best["paper"]["J"] == 12.0 and notes == []
    best, notes = ref.best_known([tmp_path / "ref", tmp_path / "also"], ["paper"])
    assert best["paper"]["J"] == 11.0 and best["paper"]["variant"] == "cmaes"  # not 5.0 (settings), not 0.5 (manifest)
    assert len(notes) == 1 and "1 job(s)" in notes[0] and "settings other than the defaults" in notes[0]

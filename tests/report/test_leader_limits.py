"""Leader-limit report (issue 23 item 3, issue 25 item 7): Findings first, generated from the numbers, delivery with
its Wilson interval counted with the 1 ms status, ties named and n stated, no prose line over 300 characters."""

from __future__ import annotations

from pso_payload.report.core.stats import wilson
from pso_payload.report.leader_limits.build import main as leader_limits

from test_study_reports import job


def sweep(tmp_path, fine=None):
    root = tmp_path / "leader_limits"
    for v, J in ((2.0, 500.0), (3.0, 400.0), (4.0, 400.0), (5.0, 900.0)):
        for seed in (0, 1):
            extra = {"status_fine_step": fine} if fine and v == 3.0 and seed == 1 else {}
            job(root / f"v={v},seed={seed}", J, {"planner": {"v_max": v}}, seed=seed, J_time=J, J_floor=J / 2,
                floor_share=0.5, max_swing_rad=0.5, status="timeout" if v == 5.0 else "reached", **extra)
    for fb, J in (("vehicle", 90.0), ("leader", 100.0)):
        for seed in (0, 1):
            job(tmp_path / "leader_limits_feedback" / f"{fb}{seed}", J + seed, {"planner": {"feedback": fb}}, seed=seed)
    return root


def readme(tmp_path, fine=None) -> str:
    out = tmp_path / "report"
    assert leader_limits([str(sweep(tmp_path, fine)), "--out", str(out), "--command", "x"]) == 0
    return (out / "README.md").read_text()


def test_findings_first_with_delivery_ties_and_n(tmp_path):
    text = readme(tmp_path)
    assert text.startswith("# Leader-limit study\n\n## Findings\n\n")
    findings = text.split("## Findings\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    lo, hi = wilson(2, 2)
    assert findings[0] == (f"Delivered (final flight reached, n = 2 seeds per limit): 2/2 at 2, 3 and 4 m/s (Wilson 95 % "
                           f"[{100 * lo:.0f}, {100 * hi:.0f} %]); 0/2 at 5 m/s (Wilson 95 % [0, 66 %]).")
    assert findings[1] == "The lowest median best J, 400, is at 3 and 4 m/s (tied); a median of 2 seeds, too few for a test between limits."
    assert "in 2 of 2 seeds (median 90 against 100); n = 2, too few for a test." in findings[-1]
    assert len(findings) <= 10 and not [x for x in text.splitlines() if len(x) > 300 and not x.startswith("|")]
    assert "| 3 | 400 | 200 | 0.50 | 28.6 | 0.80 | 30.0 | reached 2 | 2/2 [34, 100 %] |" in text


def test_the_1ms_status_is_counted(tmp_path):
    text = readme(tmp_path, fine="collision")
    assert "| 3 | 400 | 200 | 0.50 | 28.6 | 0.80 | 30.0 | reached 1, collision 1 | 1/2 [9, 91 %] |" in text
    assert "1/2 at 3 m/s" in text and "The lowest median best J, 400, is at 3 and 4 m/s (tied)" in text


def test_the_readme_names_the_jobs_commits_and_flags_a_mix(tmp_path):
    assert "Jobs from commit(s): `abc` (12)." in readme(tmp_path)  # 8 speed-limit jobs + 4 feedback jobs
    root = sweep(tmp_path / "mixed")
    job(root / "v=6,seed=0", 300.0, {"planner": {"v_max": 6.0}}, git_commit="def", J_time=300.0, J_floor=150.0,
        floor_share=0.5)
    out = tmp_path / "mixed_report"
    assert leader_limits([str(root), "--out", str(out), "--command", "x"]) == 0
    text = (out / "README.md").read_text()
    assert "Jobs from commit(s): `abc` (12); `def` (1). **Mixed code versions.**" in text
    assert "git_commit" not in (out / "leader_limits.csv").read_text()  # the numbers only

"""Figures that separate (issue 23 item 4): a variant has one colour, line style and marker in every figure of
every report (core/style.py), and curves that coincide stay visible and are named in the panel (core/figures.py).

Every report's figures are built on fake studies written by hand (fake_study.py; the generalisation jobs of
test_generalise.py) and kept open (``pyplot.close`` is held off) so their artists can be read: a variant's own
curve carries the gid ``variant=<name>``, its other marks ``variant-aux=<name>``."""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib import colors as mcolors
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from fake_study import fake_study
from test_generalise import coll, write_job
from pso_payload.report.budget import build as B
from pso_payload.report.core import figures as F
from pso_payload.report.core import style as S
from pso_payload.report.generalise import build as G
from pso_payload.report.paper import build as P
from pso_payload.report.paper.collect import Job
from pso_payload.report.paper.fig3 import fig3
from pso_payload.report.paper.fig4 import fig4

PAPER_VARIANTS = ("classic", "tviw", "sapso", "de", "cmaes", "lhs")
GAINS = {"k_mx": 0.2, "k_my": 0.2, "k_mz": 0.2, "k_tx": 0.05, "k_ty": 0.05, "k_tz": 0.05}
SRC = Path(F.__file__).resolve().parents[1]


@contextlib.contextmanager
def _held_open():
    """Figures stay open after save_figure; yields a function that returns the open ones (closed at the end)."""
    plt = F.pyplot()
    close = plt.close
    close("all")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plt, "close", lambda *a, **k: None)
        try:
            yield lambda: [plt.figure(n) for n in plt.get_fignums()]
        finally:
            close("all")


@pytest.fixture()
def keep_open():
    with _held_open() as figures:
        yield figures


def _hex(c) -> str:
    return mcolors.to_hex(c)


def _tagged(fig):
    """(kind, variant, artist) of every tagged artist outside the legends, and the untagged Line2Ds."""
    in_legend = {id(o) for leg in fig.findobj(Legend) for o in leg.findobj()}
    tagged, untagged = [], []
    for a in fig.findobj(lambda o: isinstance(o, (Line2D, Patch))):
        if id(a) in in_legend:
            continue
        gid = a.get_gid() or ""
        m = re.fullmatch(r"variant(-aux)?=(\w+)", gid)
        if m:
            tagged.append(("aux" if m.group(1) else "primary", m.group(2), a))
        elif isinstance(a, Line2D):
            untagged.append(a)
    return tagged, untagged


def _notes(fig) -> list[str]:
    return [leg.get_title().get_text() for leg in fig.findobj(Legend) if leg.get_gid() == F.NOTE]


def _paper_runs(variant: str) -> list[dict]:
    if variant in ("classic", "tviw", "sapso"):  # the three PSO variants on one curve, every run timing out
        return [{"objective": 300.0, "status": "timeout", "gains": GAINS} for _ in range(3)]
    if variant == "de":  # the only variant that reaches J* (in one of three runs)
        return [{"objective": 100.0 + 50.0 * (s > 0), "gains": GAINS} for s in range(3)]
    return [{"objective": 150.0 + s, "gains": GAINS} for s in range(3)]


def _generalise_jobs(root: Path) -> Path:
    m = 20
    for seed in range(3):
        for var, scale in (("classic", 1.0), ("cmaes", 1.1)):
            J = np.linspace(3e4, 6e4, m) * scale + 100 * seed
            write_job(root, "paper", var, 8, seed, coll(m, [0]), J)
            write_job(root, "paper", var, 1, seed, coll(m, range(5 + seed)), J * 1.4)
    return root


@pytest.fixture(scope="module")
def every_report(tmp_path_factory):
    """The figures of the paper, budget and generalisation reports on fake studies (the leader-limit and reference
    reports draw none): {report: [figures]}."""
    tmp_path = tmp_path_factory.mktemp("every_report")
    with _held_open() as keep_open:
        jobs = fake_study(tmp_path / "paper_jobs", {("paper", v): _paper_runs(v) for v in PAPER_VARIANTS})
        P.build_report([jobs], tmp_path / "paper")
        out = {"paper": keep_open()}
        B.build_budget_report([jobs], tmp_path / "budget", [10, 50])
        out["budget"] = [f for f in keep_open() if f not in out["paper"]]
        G.build_generalise_report([_generalise_jobs(tmp_path / "gen_jobs")], tmp_path / "generalise")
        out["generalise"] = [f for f in keep_open() if f not in out["paper"] + out["budget"]]
        yield out


def test_a_variant_has_one_colour_line_style_and_marker_in_every_figure_of_every_report(every_report):
    assert [len(v) for v in every_report.values()] == [4, 1, 2]  # Figs 3-6; the budget layout; generalise + tradeoff
    seen: dict[str, set] = {}
    for report, figs in every_report.items():
        for fig in figs:
            tagged, untagged = _tagged(fig)
            assert tagged, f"{report}: a figure draws no variant"
            for kind, var, a in tagged:
                st = S.style(var)
                colour = _hex(a.get_color() if isinstance(a, Line2D) else a.get_facecolor())
                assert colour == _hex(st["color"]), (report, var, kind)
                if kind == "primary" and isinstance(a, Line2D):
                    ls = a.get_linestyle()
                    assert a.get_marker() == st["marker"] and ls in (st["ls"], "None"), (report, var, ls)
                    seen.setdefault(var, set()).add((colour, a.get_marker(), ls if ls != "None" else st["ls"]))
            variant_colours = {_hex(c) for c in S.COLOR.values()}
            stray = [a for a in untagged if _hex(a.get_color()) in variant_colours]
            assert not stray, f"{report}: a mark in a variant's colour that names no variant: {stray}"
    assert set(seen) == set(PAPER_VARIANTS)
    assert all(len(s) == 1 for s in seen.values()), seen  # the same in every figure
    markers = [next(iter(s))[1] for s in seen.values()]
    assert len(set(markers)) == len(markers)  # and no two variants share a marker


def test_no_figure_module_picks_its_own_colours():
    modules = ["paper/fig3.py", "paper/fig4.py", "paper/fig_errors.py", "budget/build.py", "generalise/build.py"]
    for m in modules:
        code = (SRC / m).read_text()
        assert not re.search(r"tab:\w+|[\"']#[0-9a-fA-F]{6}[\"']|[\"']C\d[\"']", code), m
    assert set(S.MARKER) == set(S.COLOR) == set(S.LINESTYLE)


def test_the_three_pso_medians_that_coincide_are_named_and_each_stays_visible(every_report):
    fig = every_report["paper"][0]  # Fig. 3
    notes = _notes(fig)
    assert len(notes) == 3  # one per panel: (a) and (b) the PSO variants and CMA-ES / LHS; (c) the 0 % line
    assert all("classic PSO" in n.replace("\n", " ") for n in notes)
    c = notes[2].replace("\n  ", " ")
    assert "every variant but DE (baseline) stays at 0 %" in c
    ax = fig.axes[0]
    wanted = {f"variant={v}" for v in ("classic", "tviw", "sapso")}
    pso = {a.get_gid(): a for a in ax.get_lines() if a.get_gid() in wanted}
    assert len(pso) == 3
    lines = [pso[f"variant={v}"] for v in ("classic", "tviw", "sapso")]
    assert len({a.get_marker() for a in lines}) == 3  # distinct markers
    widths = [a.get_linewidth() for a in lines]
    assert widths[0] > widths[1] > widths[2]  # widest first, the next ones on top: every colour shows
    assert lines[0].get_zorder() < lines[1].get_zorder() < lines[2].get_zorder()


def _conv_job(curve) -> Job:
    curve = np.asarray(curve, float)
    return Job(dir=None, summary={}, convergence=pd.DataFrame({"iteration": np.arange(len(curve)), "gbest": curve}))


def test_fig3_two_identical_curves_are_named_and_different_ones_are_not(tmp_path, keep_open):
    down = 100.0 + 500.0 * np.linspace(1.0, 0.0, 40) ** 2
    info = fig3(tmp_path, "same", "synthetic", {"classic": [_conv_job(down)] * 2, "sapso": [_conv_job(down)] * 2,
                                                "de": [_conv_job(0.9 * down)] * 2}, j_star=50.0)
    fig = keep_open()[-1]
    assert info["coincide"]["a"] == [["classic", "sapso"]]
    note = _notes(fig)[0]
    assert "classic PSO and SAPSO" in note and "DE" not in note
    a, b = (next(x for x in fig.axes[0].get_lines() if x.get_gid() == f"variant={v}") for v in ("classic", "sapso"))
    assert a.get_marker() != b.get_marker()
    assert a.get_markevery() != b.get_markevery()  # 40 points: the markers sit at staggered positions
    differ = fig3(tmp_path, "differ", "synthetic", {"classic": [_conv_job(down)], "sapso": [_conv_job(down * 1.01)]},
                  j_star=50.0)
    fig = keep_open()[-1]
    assert differ["coincide"] == {"a": [], "b": [], "c": [["classic", "sapso"]]}  # both never within 0.1 % of J*
    assert len(_notes(fig)) == 1 and "every variant stays at 0 %" in _notes(fig)[0].replace("\n  ", " ")
    assert not any("DE" in n for n in _notes(fig))


def _flight(shift: float = 0.0) -> Job:
    t = np.linspace(0.0, 20.0, 81)
    x, y = t / 2.0, 3.0 + shift * np.sin(t / 3.0)
    tr = {"t_s": t, "quad_x_m": x, "quad_y_m": y, "quad_z_m": np.full_like(t, -2.0), "payload_x_m": x,
          "payload_y_m": y, "payload_z_m": np.full_like(t, -1.0)}
    tr["clearance_m"] = np.minimum.accumulate(np.hypot(np.maximum(np.abs(x - 5.0) - 1.0, 0.0), y - 1.0) - 0.25)
    obs = pd.DataFrame({"index": [0], "kind": ["box"], "cx_m": [5.0], "cy_m": [0.0], "hx_m": [1.0], "hy_m": [1.0],
                        "r_m": [0.0], "vx_m_s": [0.0], "vy_m_s": [0.0], "moving": [False]})
    return Job(dir=None, summary={"seed": 0, "start": [0.0, 3.0, -2.0], "target": [10.0, 3.0, -2.0]},
               trajectory=pd.DataFrame(tr), obstacles=obs)


def test_fig4_paths_that_coincide_are_named_and_drawn_apart(tmp_path, keep_open):
    same = fig4(tmp_path, "same", "synthetic", {"tviw": _flight(), "sapso": _flight(), "de": _flight(1.0)})
    fig = keep_open()[-1]
    assert same["coincide"] == {"quad": [["tviw", "sapso"]], "payload": [["tviw", "sapso"]]}
    notes = _notes(fig)
    assert len(notes) == 2 and all("PSO-TVIW and SAPSO" in n and "DE" not in n for n in notes)
    tv, sa = (next(x for x in fig.axes[0].get_lines() if x.get_gid() == f"variant={v}") for v in ("tviw", "sapso"))
    assert tv.get_marker() != sa.get_marker() and tv.get_markevery() != sa.get_markevery()
    assert tv.get_linewidth() > sa.get_linewidth()
    assert len(fig.axes) == 5  # (a), (b) and a zoom per flight at its closest approach
    for a in fig.findobj(Line2D):  # the zooms too: every variant in its own style
        if (a.get_gid() or "").startswith("variant="):
            st = S.style(a.get_gid().split("=")[1])
            got = (_hex(a.get_color()), a.get_marker(), a.get_linestyle())
            assert got == (_hex(st["color"]), st["marker"], st["ls"])
    differ = fig4(tmp_path, "differ", "synthetic", {"tviw": _flight(), "sapso": _flight(0.05)})
    assert differ["coincide"] == {"quad": [], "payload": []} and _notes(keep_open()[-1]) == []


def test_the_budget_figure_names_the_zero_line_and_the_curves_that_coincide(tmp_path, keep_open):
    ev = [500, 1000, 2000]
    rows = [{"layout": "paper", "variant": v, "evaluations": e, "n": 5, "J_median": J, "success_rate": r,
             "wilson_low": 0.0, "wilson_high": min(r + 0.3, 1.0), "J_star": 90.0}
            for v, Js, rs in (("classic", [300, 200, 150], [0, 0, 0]), ("sapso", [300, 200, 150], [0, 0, 0]),
                              ("de", [250, 120, 95], [0, 0.2, 0.4]))
            for e, J, r in zip(ev, Js, rs)]
    B.figure(tmp_path, "paper", pd.DataFrame(rows), 1e-3)
    fig = keep_open()[-1]
    a, b = (ax_notes for ax_notes in _notes(fig))
    assert "classic PSO and SAPSO" in a and "DE" not in a
    assert "every variant but DE (baseline) stays at 0 %: classic PSO and SAPSO" in b.replace("\n  ", " ")


def test_relative_difference_and_coincidence_thresholds():
    x = np.arange(4)
    assert F.rel_diff([0, 0], [0, 0]) == 0.0 and F.rel_diff([1.0], [np.inf]) == np.inf
    assert F.rel_diff([1, 2], [1, 2, 3]) == np.inf and F.rel_diff([1, np.nan], [1, 2]) == np.inf
    assert F.rel_diff([1e4, 1.0], [1e4, 1.5]) == pytest.approx(0.5 / 1e4)  # linear: against the curve's scale
    assert F.rel_diff([1e4, 1.0], [1e4, 1.5], log=True) == pytest.approx(0.5 / 1.5)  # log: point by point
    base = np.array([100.0, 50.0, 20.0, 10.0])
    near = {"classic": (x, base), "tviw": (x, base * (1 + 0.5e-3)), "sapso": (x, base * (1 + 2e-3))}
    assert F.coinciding(near) == [["classic", "tviw"]]
    assert F.coinciding({"classic": (x, base), "tviw": (x + 1, base)}) == []  # other x values: not the same curve

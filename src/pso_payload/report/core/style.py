"""How the reports show the optimisers: labels, colours, line styles, markers and the order of variants and
layouts; the colours of the scene (obstacles, start, target, references). Every figure of every report takes its
styles from here (tests/report/test_figure_styles.py checks that a variant looks the same in all of them)."""

import pandas as pd

from ...optim.registry import REGISTRY
from ...optim.registry import VARIANTS as ORDER  # report order = the optimisers' order
from ...sim.gains import GAIN_NAMES as GAINS  # noqa: F401  (the gains' names, for the study reports)

LABEL = {name: e.label for name, e in REGISTRY.items()}
COLOR = {"classic": "tab:blue", "tviw": "tab:orange", "sapso": "tab:green", "de": "tab:gray", "cmaes": "tab:red",
         "random": "tab:brown", "lhs": "tab:purple", "ngopt": "tab:olive"}
# the paper's variants solid, the baselines (not in the paper) dashed, in every figure
LINESTYLE = {name: "-" if e.in_paper else "--" for name, e in REGISTRY.items()}
# one filled marker per variant (so an open one can mean "robust" or "collision"): curves that coincide stay apart
MARKER = {"classic": "o", "tviw": "s", "sapso": "^", "de": "D", "cmaes": "v", "random": "P", "lhs": "X", "ngopt": "h"}
IN_PAPER = tuple(name for name, e in REGISTRY.items() if e.in_paper)
UNKNOWN = dict(color="k", ls=":", marker="*")  # a variant the registry does not know

# the scene: not an optimiser, so no variant's colour
REFERENCE_COLOR = "0.6"  # hand-set and paper gains in the generalisation report
FIXED = dict(fc="0.7", ec="0.4")
TARGET_REGION = dict(fc="#fdf2c0", ec="#b7950b", lw=0.8, ls="--")  # an issue's target corner in a trade-off plot
MOVING_T0 = dict(fc="#f7a8d0", ec="#d0508f")
MOVING_END = dict(fc="#8e44ad", ec="#5b2c6f")
GRAZED = dict(fc="none", ec="red", lw=2.0, hatch="///")
START = dict(marker="s", color="k", ls="none", ms=7)
TARGET = dict(marker="*", color="red", ls="none", ms=13)


def style(variant: str) -> dict:
    """The variant's colour, line style and marker as matplotlib keywords (``color``, ``ls``, ``marker``)."""
    if variant not in COLOR:
        return dict(UNKNOWN)
    return dict(color=COLOR[variant], ls=LINESTYLE[variant], marker=MARKER[variant])


def label(variant) -> str:
    """The variant's label (its name if it has none)."""
    return LABEL.get(variant, variant)


def variant_rank(variant: str) -> int:
    """Position of a variant in the report order (unknown ones last)."""
    return ORDER.index(variant) if variant in ORDER else len(ORDER)


def variants_of(df: pd.DataFrame) -> list[str]:
    present = set(df["variant"])
    return [v for v in ORDER if v in present] + sorted(present - set(ORDER))


def layouts_of(df: pd.DataFrame) -> list[str]:
    present = set(df["layout"])
    return (["paper"] if "paper" in present else []) + sorted(present - {"paper"})

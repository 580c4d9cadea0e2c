"""How the reports show the optimisers: labels, colours, line styles and the order of variants and layouts."""

import pandas as pd

from ...optim.registry import REGISTRY
from ...optim.registry import VARIANTS as ORDER  # report order = the optimisers' order
from ...sim.gains import GAIN_NAMES as GAINS  # noqa: F401  (the gains' names, for the study reports)

LABEL = {name: e.label for name, e in REGISTRY.items()}
COLOR = {"classic": "tab:blue", "tviw": "tab:orange", "sapso": "tab:green", "de": "tab:gray", "cmaes": "tab:red",
         "random": "tab:brown", "lhs": "tab:purple", "ngopt": "tab:olive"}
# the paper's variants solid, the baselines (not in the paper) dashed, in every figure
LINESTYLE = {name: "-" if e.in_paper else "--" for name, e in REGISTRY.items()}
IN_PAPER = tuple(name for name, e in REGISTRY.items() if e.in_paper)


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

"""Statistics that say exactly what they computed (issue 25 items 1, 2 and 6): power under Holm, effect signs
that follow the sentence, the Wilcoxon mode stated."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pso_payload.report.core import stats as rs
from pso_payload.report.paper import text as rt


# --------------------------------------------------------------------------- effect signs (25.2)


def _two(lower: str, higher: str, n: int = 10) -> pd.DataFrame:
    rows = [{"seed": s, "variant": lower, "J": 100.0 + s} for s in range(n)]
    rows += [{"seed": s, "variant": higher, "J": 110.0 + 1.1 * s} for s in range(n)]
    return pd.DataFrame(rows)


def test_the_effect_in_a_sentence_is_r_of_its_first_minus_its_second_variant():
    st = rs.compare_variants(_two("tviw", "classic"), "J", ["classic", "tviw"], pair_on=("seed",), family="L")
    assert st.iloc[0].a == "classic" and st.iloc[0].effect == 1.0  # the table's order: classic - tviw
    assert "r = -1.00" in rt.stat_phrase(st, "L", "J", "tviw", "classic")  # "PSO-TVIW vs classic": tviw lower
    assert "r = +1.00" in rt.stat_phrase(st, "L", "J", "classic", "tviw")

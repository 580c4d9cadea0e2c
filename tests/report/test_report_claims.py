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


# --------------------------------------------------------------------------- the Wilcoxon mode (25.6)


def test_wilcoxon_is_exact_on_the_non_zero_differences_and_says_so():
    rank = np.arange(1.0, 23.0)
    neg = np.isin(rank, [22, 21, 20, 3])  # rank sum of the negatives: W = 66
    d = np.concatenate([np.where(neg, -rank, rank), np.zeros(3)])  # n = 25 with 3 zeros
    t = rs.paired_test(d, np.zeros(25))
    assert t.n == 25 and t.n_nonzero == 22 and t.statistic == 66.0
    assert round(t.p, 4) == 0.0501  # exact on the 22 non-zero differences; scipy's default here gives 0.0495
    assert t.method == "exact on 22 non-zero of 25 (3 zeros dropped)"
    st = rs.compare_variants(pd.DataFrame({"seed": [*range(25)] * 2, "variant": ["a"] * 25 + ["b"] * 25,
                                           "J": [*(100.0 + d)] + [100.0] * 25}), "J", ["a", "b"], pair_on=("seed",),
                             family="L")
    assert "(Wilcoxon exact on 22 non-zero of 25 (3 zeros dropped), Holm p = 0.0501" in rt.stat_phrase(
        st, "L", "J", "a", "b")
    tied = rs.paired_test(np.array([1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -7.0]), np.zeros(8))
    assert tied.method == "exact permutation (tied |d|) on 8 non-zero of 8"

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


# --------------------------------------------------------------------------- power under Holm (25.1)


def _family(seeds: dict[str, int], n: int = 20) -> pd.DataFrame:
    """Variant k is higher than variant k - 1 in every pair (by k); a variant with fewer seeds has NaN J on the rest."""
    rows = [{"seed": s, "variant": v, "J": 100.0 + 10.0 * k + s if s < seeds.get(v, n) else np.nan}
            for k, v in enumerate(["a", "b", "c", "d", "e", "f"]) for s in range(n)]
    return pd.DataFrame(rows)


def test_holm_makes_a_p_above_alpha_over_m_significant_and_the_power_note_agrees():
    st = rs.compare_variants(_family({"f": 9}), "J", list("abcdef"), pair_on=("seed",), family="L")
    assert len(st) == 15 and st.tested.all()
    f = st[st.b == "f"]  # n = 9: raw p = 2/2^9 = 0.0039, above 0.05/15 = 0.0033, the old "needed" threshold
    assert (f.n_nonzero == 9).all() and np.allclose(f.p, 2 / 2 ** 9) and (f.p > 0.05 / 15).all()
    assert f.significant.all() and f.can_reach.all() and (f.power_note == "").all()  # Holm: 0.0039 x 5 ... x 1
    assert not f.verdict.str.contains("cannot reach").any()
    power = rt.narrative_power("L", st, 9)
    assert "needed" not in power and "its first step needs the smallest p below 0.05/15 = 0.00333" in power
    assert "its last step a p below 0.05" in power and "so 15 of 15 comparisons can reach significance" in power


def test_cannot_reach_says_which_holm_threshold_it_misses():
    st = rs.compare_variants(_family({v: 9 for v in "abcdef"}, n=9), "J", list("abcdef"), pair_on=("seed",))
    assert not st.can_reach.any() and not st.significant.any()  # no p below 0.05/15: Holm's first step fails
    assert st.power_note.iloc[0] == ("cannot reach significance at n = 9: smallest exact p = 2/2^9 = 0.00391, not "
                                     "below 0.05/15 = 0.00333, the most lenient Holm step open to it (Holm over 15 "
                                     "comparisons, at most 0 of the others can pass the steps before it)")
    assert rs.holm_steps([1e-6, 1e-6, 2 / 2 ** 6]) == [2, 2, 1]  # 0.031 < 0.05 last: can reach
    assert rs.holm_steps([1e-6, 2 / 2 ** 6, 2 / 2 ** 6]) == [3, 2, 2]  # two at 0.031 need 0.05/2 ahead: cannot
    assert rs.power_note(6, 2, 3) == (False, "cannot reach significance at n = 6: smallest exact p = 2/2^6 = "
                                      "0.0312, not below 0.05/2 = 0.025, the most lenient Holm step open to it (Holm "
                                      "over 3 comparisons, at most 1 of the others can pass the steps before it)")
    assert rs.power_note(5) == (False, "cannot reach significance at n = 5: smallest exact p = 2/2^5 = 0.0625, not "
                                "below alpha = 0.05")

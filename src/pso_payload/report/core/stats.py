"""Statistics of the reports: paired comparisons of the variants over seeds (and layouts), Holm's correction,
Wilson intervals (the one implementation of every report: :func:`wilson`), McNemar's exact test, Fisher's exact
test of two success counts (the budget study) and ties named instead of ranked (:func:`top_tied`).

The paper shows one run per variant. Here every variant is run on the same seeds (the seed drives
the optimiser only; the obstacle field is fixed per layout), so two variants are compared on
*pairs* (same layout, same seed) with the Wilcoxon signed-rank test, a matched-pairs
rank-biserial correlation as the effect size, and Holm's step-down correction over every
comparison of one family (one layout, or all layouts pooled).

Conventions (also written into the report):

* ``d = a - b`` per pair (for J: negative = ``a`` better).
* rank-biserial ``r = (R+ - R-) / (R+ + R-)`` over the non-zero ``|d|`` ranks, in [-1, 1];
  ``r = -1``: ``a`` lower in every pair; 0: no tendency.
* The Wilcoxon test runs on the non-zero differences (zeros dropped and counted), exact unless tied
  ``|d|`` force scipy's permutation test or normal approximation; the ``method`` field says which.
* A two-sided exact Wilcoxon test on ``n`` non-zero pairs cannot give p < 0.05 below
  ``n = 6`` (its smallest p is ``2 / 2**n``: 0.0625 at n = 5), so below :data:`MIN_PAIRS` no
  p-value is reported ("n/a (n = k)"), only the effect size and the median difference.
* **Power.** A comparison on n non-zero pairs can be significant for some data only if its smallest
  exact p, ``2 / 2**n``, is below the most lenient Holm threshold open to it: ``alpha / j`` with j = m
  (the tested comparisons of the family) minus the others that can pass Holm's steps before it
  (:func:`holm_steps`): ``alpha`` itself if all can, ``alpha / m`` (the first step) if none can; every row
  says whether it can (``can_reach``) and, if not, which threshold its n misses (``power_note``).
* **Numerical error.** J is computed at dt = 10 ms with an early stop; each job measures its own
  relative error against dt = 1 ms without early stop (``J_rel_error``). A comparison whose
  ``|median(a - b)|`` is below ``max(err_a, err_b) * max(|median a|, |median b|)`` (err = the median
  relative error of each variant's jobs in the family) is **within numerical error**: its verdict
  does not rank the two, whatever the test says.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ...pipeline.evaluate import wilson as evaluation_wilson

ALPHA = 0.05
MIN_PAIRS = 6  # smallest n whose two-sided exact Wilcoxon p can fall below 0.05


def holm(pvalues) -> np.ndarray:
    """Holm step-down adjusted p-values (same order as the input); NaN entries stay NaN and are not counted.

    Sorted ascending ``p_(1) <= ... <= p_(m)``: ``adj_(i) = max_{j <= i} min(1, (m - j + 1) p_(j))``.
    """
    p = np.asarray(pvalues, dtype=np.float64)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for rank, idx in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[idx]))
        out[idx] = running
    return out


def rank_biserial(d) -> float:
    """Matched-pairs rank-biserial correlation of differences ``d`` (zeros dropped); NaN if all are zero."""
    d = np.asarray(d, dtype=np.float64)
    d = d[d != 0]
    if d.size == 0:
        return math.nan
    ranks = stats.rankdata(np.abs(d))
    plus, minus = ranks[d > 0].sum(), ranks[d < 0].sum()
    return float((plus - minus) / (plus + minus))


@dataclass(frozen=True)
class PairedTest:
    n: int  # pairs
    n_nonzero: int  # pairs with a != b (the Wilcoxon sample)
    median_a: float
    median_b: float
    median_diff: float  # median of a - b
    a_lower: int  # pairs with a < b
    statistic: float  # Wilcoxon W (NaN when not tested)
    p: float  # two-sided (NaN when not tested)
    effect: float  # rank-biserial r of a - b
    tested: bool
    note: str  # "" or why no p-value
    method: str  # how p was computed (:func:`wilcoxon_nonzero`), "" when not tested


def paired_test(a, b, min_pairs: int = MIN_PAIRS) -> PairedTest:
    """Two-sided Wilcoxon signed-rank test of paired samples ``a``, ``b`` (NaN pairs must be removed first)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples need equal 1-D shapes, got {a.shape} and {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("paired samples must be finite (drop incomplete pairs first)")
    d = a - b
    n, nz = d.size, int(np.count_nonzero(d))
    common = dict(n=n, n_nonzero=nz, median_a=_median(a), median_b=_median(b), median_diff=_median(d),
                  a_lower=int((d < 0).sum()), effect=rank_biserial(d) if nz else 0.0)
    if nz == 0 and n >= min_pairs:
        return PairedTest(statistic=0.0, p=1.0, tested=True, note="identical in every pair", method="", **common)
    if nz < min_pairs:
        return PairedTest(statistic=math.nan, p=math.nan, tested=False, note=f"n/a (n = {nz})", method="", **common)
    w, p, method = wilcoxon_nonzero(d)
    return PairedTest(statistic=w, p=p, tested=True, note="", method=method, **common)


def wilcoxon_nonzero(d) -> tuple[float, float, str]:
    """(W, two-sided p, method) of the Wilcoxon signed-rank test on the non-zero differences of ``d``.

    Zeros are dropped first (Wilcoxon's own rule), so scipy never switches silently away from the exact
    null distribution because of them. Without tied ``|d|`` the test is exact; with ties no exact
    signed-rank table applies and scipy's choice is taken and named: an exact permutation test over
    all 2^n sign flips (n <= 13) or the normal approximation. The method string says which, with the
    count of zeros dropped (e.g. "exact on 22 non-zero of 25 (3 zeros dropped)")."""
    d = np.asarray(d, dtype=np.float64)
    nz = d[d != 0]
    ties = np.unique(np.abs(nz)).size < nz.size
    res = stats.wilcoxon(nz, alternative="two-sided", method="auto" if ties else "exact")
    how = ("exact" if not ties else "exact permutation (tied |d|)" if nz.size <= 13
           else "normal approximation (tied |d|)")
    zeros = d.size - nz.size
    dropped = f" ({zeros} zero{'' if zeros == 1 else 's'} dropped)" if zeros else ""
    return float(res.statistic), float(res.pvalue), f"{how} on {nz.size} non-zero of {d.size}{dropped}"


def min_p(n: int) -> float:
    """Smallest two-sided p of an exact Wilcoxon signed-rank test on ``n`` non-zero pairs: 2 / 2^n (1 for n = 0)."""
    return min(1.0, 2.0 / 2.0 ** n) if n > 0 else 1.0


def holm_steps(min_ps, alpha: float = ALPHA) -> list[int]:
    """For each test of one Holm family, given the smallest p its sample allows (``min_p``): the divisor ``j`` of
    the most lenient Holm threshold ``alpha / j`` it can face, whatever the data.

    Holm's step k compares the k-th smallest p with ``alpha / (m - k + 1)`` and stops at the first failure. A
    test's step comes after those of the tests ahead of it; the most others can be ahead of it is the longest run,
    smallest ``min_p`` first, that passes steps 1, 2, ... (c of them), so ``j = m - c``: 1 when every other test
    can pass before it (alpha itself), m when none can (Holm's first step, so a family where no ``min_p`` is
    below ``alpha / m`` can reach no significance at all). ``min_p < alpha / j`` is necessary for significance,
    and sufficient when every comparison's pairs all point one way (each at its ``min_p``)."""
    q = [float(x) for x in min_ps]
    m = len(q)
    steps = []
    for i in range(m):
        others = sorted(q[:i] + q[i + 1:])
        c = 0
        while c < len(others) and others[c] < alpha / (m - c):
            c += 1
        steps.append(m - c)
    return steps


def power_note(n: int, step: int = 1, m: int = 1, alpha: float = ALPHA) -> tuple[bool, str]:
    """(can reach significance, why not) for a test on ``n`` non-zero pairs whose most lenient Holm threshold is
    ``alpha / step`` (:func:`holm_steps`) in a family of ``m`` tests."""
    p, thr = min_p(n), alpha / step
    if p < thr:
        return True, ""
    head = f"cannot reach significance at n = {n}: smallest exact p = 2/2^{n} = {p:.3g}"
    if step == 1:
        return False, f"{head}, not below alpha = {alpha:g}"
    return False, (f"{head}, not below {alpha:g}/{step} = {thr:.3g}, the most lenient Holm step open to it (Holm "
                   f"over {m} comparisons, at most {m - step} of the others can pass the steps before it)")


def numerical_error(median_a: float, median_b: float, err_a: float, err_b: float) -> float:
    """J's numerical error of a comparison: the larger relative error times the larger |median| (NaN if unknown)."""
    errs = [e for e in (err_a, err_b) if e is not None and math.isfinite(e)]
    if not errs:
        return math.nan
    return max(errs) * max(abs(median_a), abs(median_b))


def _median(x) -> float:
    x = np.asarray(x, dtype=np.float64)
    return float(np.median(x)) if x.size else math.nan


def compare_variants(df: pd.DataFrame, value: str, variants, pair_on=("layout", "seed"),
                     family: str = "all", min_pairs: int = MIN_PAIRS, alpha: float = ALPHA,
                     rel_error: dict[str, float] | None = None) -> pd.DataFrame:
    """Every pair of ``variants`` on column ``value`` of ``df`` (one row per job), paired on ``pair_on``.

    Rows with a NaN ``value`` are dropped pair-wise. Holm's correction runs over the tested rows of
    this table (one family). ``rel_error``: variant -> relative numerical error of ``value`` (J's
    ``J_rel_error``, median over the variant's jobs); comparisons below it are "within numerical
    error". Returns one row per pair with :class:`PairedTest` fields, ``p_holm``, ``significant``,
    ``numerical_error``, ``within_error``, ``can_reach``, ``power_note`` and a plain-words ``verdict``.
    """
    key = list(pair_on)
    wide = df.pivot_table(index=key, columns="variant", values=value, aggfunc="first")
    rows = []
    for va, vb in itertools.combinations([v for v in variants if v in wide.columns], 2):
        both = wide[[va, vb]].dropna()
        t = paired_test(both[va].to_numpy(), both[vb].to_numpy(), min_pairs=min_pairs)
        rows.append({"family": family, "value": value, "a": va, "b": vb, **asdict(t)})
    out = pd.DataFrame(rows, columns=["family", "value", "a", "b", *PairedTest.__dataclass_fields__])
    out["p_holm"] = holm(out["p"].to_numpy()) if len(out) else []
    out["significant"] = out["p_holm"] < alpha
    err = rel_error or {}
    out["numerical_error"] = [numerical_error(r.median_a, r.median_b, err.get(r.a, math.nan), err.get(r.b, math.nan))
                              for r in out.itertuples()]
    out["within_error"] = [bool(abs(d) < e) if math.isfinite(e) else False
                           for d, e in zip(out["median_diff"], out["numerical_error"])]
    tested = out[out["tested"]] if len(out) else out
    steps = dict(zip(tested.index, holm_steps([min_p(n) for n in tested["n_nonzero"]], alpha)))
    power = [power_note(r.n_nonzero, steps.get(r.Index, 1), len(tested), alpha) for r in out.itertuples()]
    out["can_reach"] = [ok for ok, _ in power]
    out["power_note"] = [note for _, note in power]
    out["verdict"] = [_verdict(r, alpha) for r in out.itertuples()]
    return out


def _verdict(r, alpha: float) -> str:
    weak = f"; {r.power_note}" if not r.can_reach else ""
    if r.tested and r.n_nonzero == 0:
        return "no difference (identical in every pair)"
    if r.within_error:
        return (f"within numerical error (|median(a - b)| = {abs(r.median_diff):.3g} < {r.numerical_error:.3g}): "
                "not ranked")
    if not r.tested:
        return f"not tested: {r.note}{weak}"
    if r.p_holm < alpha:
        side = "lower" if r.effect < 0 else "higher"  # the direction the ranks (and the test) see
        return f"{r.a} {side} than {r.b} (significant, Holm p = {r.p_holm:.3g})"
    return f"not significant (Holm p = {r.p_holm:.3g}){weak}"


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials (NaN, NaN for n = 0): the project's one formula,
    ``pipeline.evaluate.wilson``, which writes the held-out intervals into evaluation.json (within 4e-16 of
    scipy's ``binomtest(k, n).proportion_ci(method="wilson")``: tests/report/test_report_numbers.py)."""
    return evaluation_wilson(k, n)


def fisher_exact(k_a: int, n_a: int, k_b: int, n_b: int) -> float:
    """Two-sided p of Fisher's exact test of k_a / n_a against k_b / n_b (independent runs; 1 if either n is 0)."""
    if min(n_a, n_b) <= 0:
        return 1.0
    if not (0 <= k_a <= n_a and 0 <= k_b <= n_b):
        raise ValueError(f"fisher_exact needs 0 <= k <= n, got {k_a}/{n_a} and {k_b}/{n_b}")
    table = [[int(k_a), int(n_a - k_a)], [int(k_b), int(n_b - k_b)]]
    return float(stats.fisher_exact(table, alternative="two-sided").pvalue)


def top_tied(items, key, best=max) -> list:
    """The items sharing the best ``key`` value (all of them when tied): a ranking names the tie instead of
    picking one of equal values (``best``: max or min); [] for no items."""
    items = list(items)
    if not items:
        return []
    top = best(key(x) for x in items)
    return [x for x in items if key(x) == top]


def mcnemar_exact(b: int, c: int) -> tuple[float, float]:
    """(two-sided exact McNemar p, smallest p possible with b + c discordant pairs); (1, 1) without any."""
    n = int(b) + int(c)
    if n == 0:
        return 1.0, 1.0
    return float(stats.binomtest(int(b), n, 0.5).pvalue), min_p(n)

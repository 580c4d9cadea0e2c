"""Paper report, **Findings**: the opening of README.md and SUMMARY.md (issue 19 item 7, issue 23 item 3).

At most :data:`MAX_SENTENCES` plain sentences, each generated from the results table (delivery and success counted
with each final flight's 1 ms status, core/delivery.py), the stats table (the paired rule for "within numerical
error") and the gains-on-bounds table; then one table, optimiser x layout. No sentence is longer than
:data:`core.lines.MAX_LINE`: a list that would be is cut, with the count of what is left in the tables below.
"""

from __future__ import annotations

import math

import pandas as pd

from ..core.bounds import bounds_sentence
from ..core.lines import MAX_LINE
from ..core.style import label
from ..core.tables import pct, rate
from .summary import separated
from .text import PSO, claims_verdict, judge_claims, names, paired_rule, top_success

MAX_SENTENCES = 10
FAILURE_WORDS = ("collision", "diverged", "stuck", "swing", "timeout")
DELIVERY_TARGET = ("paper", 0.9)  # issue 19: on `paper`, each PSO variant delivers in >= 18 of its 20 runs (90 %)
TARGET_EVALUATIONS = 5000  # ... at the paper's budget (§IV: 50 particles x 100 iterations)
ERROR_TARGET = 0.01  # issue 19 item 5: at most 1 % of final flights with a J error above 1 %


def fit(head: str, items: list[str], tail: str = ".", sep: str = "; ", limit: int = MAX_LINE - 2) -> str:
    """``head`` + as many ``items`` as fit in ``limit`` characters + ``tail``; the rest counted ('and 3 more')."""
    out = []
    for k, item in enumerate(items):
        left = len(items) - k - 1
        more = f"{sep}and {left} more (tables below)" if left else ""
        if len(head + sep.join([*out, item]) + more + tail) > limit:
            return head + sep.join(out) + f"{sep if out else ''}and {len(items) - k} more (tables below)" + tail
        out.append(item)
    return head + sep.join(out) + tail


def _layout_word(layouts: list[str]) -> str:
    return "in every run on every layout" if len(layouts) > 1 else "in every run"


def delivery_sentences(res: pd.DataFrame, layouts: list[str]) -> list[str]:
    """Which optimiser delivers (1 ms status reached) in every run, in some, in none."""
    per = res.groupby("variant", sort=False).agg(k=("delivered", "sum"), n=("n", "sum"))
    order = list(dict.fromkeys(res["variant"]))
    all_ = [v for v in order if per.loc[v, "k"] == per.loc[v, "n"]]
    none = [v for v in order if per.loc[v, "k"] == 0]
    some = [v for v in order if v not in all_ and v not in none]
    ways = res.groupby("variant", sort=False)[[f"counted_{s}" for s in FAILURE_WORDS]].sum()

    def why(v: str) -> str:
        w = ways.loc[v]
        return ", ".join(f"{int(w[f'counted_{s}'])} {s}" for s in FAILURE_WORDS if w[f"counted_{s}"])

    def where(v: str) -> str:
        r = res[res.variant == v]
        return ", ".join(f"{x.layout} {int(x.delivered)}/{int(x.n)}" for x in r.itertuples())

    out = []
    if all_:
        out.append(fit(f"Delivered the payload (1 ms status reached) {_layout_word(layouts)}: ",
                       [f"{label(v)} ({int(per.loc[v, 'k'])}/{int(per.loc[v, 'n'])})" for v in all_]))
    if some:
        out.append(fit("Delivered in some runs but not all (delivered/runs per layout): ",
                       [f"{label(v)} {where(v)}" for v in some]))
    if none:
        out.append(fit("Delivered in no run: ", [f"{label(v)} (0/{int(per.loc[v, 'n'])}: {why(v)})" for v in none]))
    return out


def target_sentence(res: pd.DataFrame, df: pd.DataFrame) -> str | None:
    """Issue 19's delivery target on its layout (:data:`DELIVERY_TARGET`): per PSO variant its delivered runs
    against the ceil(90 %) of its runs it needs, met or missed; None without a PSO run on that layout, or when
    its runs (``df``: one row per job) did not all have the paper's budget (:data:`TARGET_EVALUATIONS`), which the
    target is about (a 6 x 3 quick run that misses it says nothing about it)."""
    lay, share = DELIVERY_TARGET
    r = res[(res.layout == lay) & res.variant.isin(PSO)]
    runs = df[(df.layout == lay) & df.variant.isin(PSO)]
    if not len(r) or not (runs.evaluations == TARGET_EVALUATIONS).all():
        return None
    need = {x.variant: math.ceil(share * int(x.n) - 1e-9) for x in r.itertuples()}
    met = [x.variant for x in r.itertuples() if int(x.delivered) >= need[x.variant]]
    missed = [x.variant for x in r.itertuples() if x.variant not in met]
    verdict = "met" if not missed else f"missed by {names(missed)}"
    return fit(f"Issue 19's target on `{lay}` (each PSO variant delivers in at least {100 * share:.0f} % of its runs, "
               f"18 of 20): {verdict}: ", [f"{label(x.variant)} {int(x.delivered)}/{int(x.n)} (needs {need[x.variant]})"
                                            for x in r.itertuples()])


def success_sentence(res: pd.DataFrame, layouts: list[str]) -> str:
    """The highest success rate against J* per layout, ties named."""
    items = []
    for lay in layouts:
        r = res[res.layout == lay].set_index("variant")
        top = top_success(r)
        if not top:
            items.append(f"{lay}: no run within 0.1 %")
            continue
        k = rate(*r.loc[top[0], ["successes", "n", "success_low", "success_high"]])
        items.append(f"{lay}: {names(top)} {k}" if len(top) == 1 else f"{lay}: tied at {k}: {names(top)}")
    return fit("Highest success rate against J* (within 0.1 %, 1 ms status counted, 95 % Wilson): ", items)


def claims_sentence(layouts: list[str], stats: pd.DataFrame, f3s: dict) -> str | None:
    """What the paper's two Fig. 3 claims came to on each layout (the paired rule decides ties)."""
    items = []
    for lay in layouts:
        fin = f3s[lay]["final_median"]
        pso = [v for v in PSO if v in fin]
        if "classic" in pso and len(pso) > 1:
            held = [h for _, h, _ in judge_claims(fin, pso, paired_rule(stats, lay))]
            one = {True: "the first holds", False: "the first does not hold", None: "within numerical error"}[held[0]]
            items.append(f"{lay}: {claims_verdict(held) or one}")
    if not items:
        return None
    return fit("The paper's Fig. 3 claims (classic PSO ends highest, SAPSO lowest): ", items)


def separated_sentence(layouts: list[str], stats: pd.DataFrame) -> str:
    """The pairs the seeds separate on J (significant after Holm and outside numerical error), per layout."""
    items = []
    for lay in layouts:
        t = separated(stats, lay)
        pairs = [f"{label(x.a if x.effect < 0 else x.b)} < {label(x.b if x.effect < 0 else x.a)}" for x in t.itertuples()]
        m = int(((stats.family == lay) & (stats.value == "J")).sum())
        items.append(f"{lay}: " + (", ".join(pairs) if 0 < len(pairs) <= 3 else "none" if not pairs
                                   else f"{len(pairs)} of {m} pairs"))
    return fit("Told apart by the paired tests on J (Holm p < 0.05 and outside numerical error): ", items)


def within_sentence(layouts: list[str], stats: pd.DataFrame) -> str:
    """The pairs within numerical error by the paired rule, per layout (not ranked anywhere in the report)."""
    items = []
    for lay in layouts:
        t = stats[(stats.family == lay) & (stats.value == "J") & stats.within_error]
        pairs = [f"{label(x.a)} vs {label(x.b)}" for x in t.itertuples()]
        items.append(f"{lay}: " + ((", ".join(pairs) or "none") if len(pairs) <= 3 else f"{len(pairs)} pairs"))
    return fit("Within numerical error (|median of the paired differences| below J's error; not ranked): ", items)


def large_error_detail(h: dict) -> str:
    """`` (by status: ...; among the delivered flights k of n)`` for the flights above 1 % (empty for none)."""
    by = h.get("large_by_status") or {}  # empty when no flight is above 1 %
    if not by:
        return ""
    failed = sum(v for k, v in by.items() if k not in ("reached", "timeout"))
    why = (f"; {failed} of them ended early by a failure, whose J holds the error from that moment for the rest of "
           f"the horizon, so a failure declared at another time at 1 ms moves J" if failed else "")
    n = h.get("delivered_known", 0)
    among = (f"; among the {n} delivered flights {h['delivered_large']} ({100 * h['delivered_large'] / n:.1f} %)"
             if n else "")
    return " (by status: " + ", ".join(f"{k} {v}" for k, v in by.items()) + among + why + ")"


def split_sentence(h: dict) -> str:
    """Where the J errors come from: the same flights with the plant alone at 1 ms (the controllers and the leader
    still sampled at the job's dt), i.e. the integration's share; the rest is the controllers' sampling, which the
    target counts too (docs/model.md §10)."""
    n = h.get("plant_known", 0)
    if not n:
        return ("These jobs did not record J with the plant alone at 1 ms (written before J_fine_plant), so the "
                "split of the error between the integration and the controllers' sampling is not in this report "
                "(benchmarks/study_control_rate.py measures it from the same jobs).")
    k, top = h["plant_large"], h["plant_max"]
    moved = h.get("plant_changed", 0)
    rest = h.get("sampling_only", 0)
    tail = (f"; {rest} of the {h['large_error']} flights above 1 % against everything at 1 ms are not above it here: "
            f"their error is the controllers' and the leader's sampling at the job's step, which a faster controller "
            f"changes, and the target counts them, as the paper's control laws are continuous (docs/model.md §10)"
            if rest > 0 else "")
    return (f"With the plant alone at 1 ms (the controllers and the leader still sampled at the job's step, the "
            f"integration's share of the error), {k} of {n} final flights have a J error above 1 % (largest "
            f"{pct(top)}) and {moved} end with another status{tail}.")


def honesty_sentence(h: dict) -> str:
    """How many final flights changed status at 1 ms, and how many have a J error above 1 %."""
    if h["error_known"]:
        ok = h["large_error"] <= ERROR_TARGET * h["error_known"]
        err = (f"{h['large_error']} of {h['error_known']} final flights have a J error above 1 % against dt = 1 ms "
               f"(issue 19's target, at most {100 * ERROR_TARGET:.0f} % of them: {'met' if ok else 'missed'})")
    else:
        err = "no job recorded J at 1 ms"
    if not h["recorded"]:
        return (f"No job recorded its status at dt = 1 ms (written before status_fine_step): the rates count the "
                f"status at the job's own step; {err}.")
    how = ", ".join(f"{k}: {v}" for k, v in h["how"].items())
    return fit(f"Flown again at dt = 1 ms, {h['changed']} of {h['recorded']} final flights change status"
               + (f" ({how})" if how else "") + ", counted with their 1 ms status in every rate; ", [err])


def findings(res: pd.DataFrame, layouts: list[str], stats: pd.DataFrame, f3s: dict, honest: dict,
             bounds: pd.DataFrame, df: pd.DataFrame) -> list[str]:
    """The Findings sentences, at most :data:`MAX_SENTENCES` (``df``: the jobs, one row each)."""
    target = target_sentence(res, df)
    out = [*delivery_sentences(res, layouts), *([target] if target else []), success_sentence(res, layouts)]
    claims = claims_sentence(layouts, stats, f3s)
    out += [claims] if claims else []
    out += [separated_sentence(layouts, stats), within_sentence(layouts, stats), honesty_sentence(honest)]
    out.append(bounds_sentence(bounds))
    return out[:MAX_SENTENCES]


def findings_table(res: pd.DataFrame) -> pd.DataFrame:
    """Optimiser x layout: delivered, success against J* (each k/n with its 95 % Wilson interval), median gap."""
    return pd.DataFrame({
        "layout": res.layout, "optimiser": res.variant.map(label),
        "delivered [95 % Wilson]": [rate(k, n, lo, hi) for k, n, lo, hi in
                                    zip(res.delivered, res.n, res.delivered_low, res.delivered_high)],
        "success vs J* [95 % Wilson]": [rate(k, n, lo, hi) for k, n, lo, hi in
                                        zip(res.successes, res.n, res.success_low, res.success_high)],
        "median gap to J*": [pct(x) for x in res.gap_median],
        "changed status at 1 ms": res.changed_at_fine_step,
    })


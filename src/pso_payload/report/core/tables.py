"""Table formatting and writing for every report: numbers as text (``fmt``, ``sig``, ``pct``, ``rate``) and one
table as CSV (full precision), Markdown and LaTeX (the formatted view)."""

import math
from pathlib import Path

import pandas as pd


def fmt(x, spec: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def sig(x, digits: int = 3) -> str:
    """``digits`` significant digits without an exponent for metre-scale values (0.000123, 12.3, 4570)."""
    if x is None or not math.isfinite(float(x)):
        return "–"
    x = float(x)
    if x == 0:
        return "0"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(x))))
    return f"{x:.{decimals}f}"


def pct(x, digits: int = 3) -> str:
    """A fraction as a percentage with ``digits`` significant digits ('–' if missing)."""
    if x is None or not math.isfinite(float(x)):
        return "–"
    return "0 %" if x == 0 else f"{sig(100 * float(x), digits)} %"


def rate_pct(x: float) -> str:
    """A rate or an interval bound (a fraction) in percent: whole numbers, except within 1 % of 0 or 100 %, where
    rounding would print 0 or 100 for a value that is not (the Wilson upper bound of 0/1000 is 0.38 %: ``0.4``)."""
    p = 100 * float(x)
    if p in (0.0, 100.0) or 1 <= p <= 99:
        return f"{p:.0f}"
    return f"{p:.1g}" if p < 1 else f"{min(p, 99.9):.1f}"


def rate(k: int, n: int, lo: float, hi: float) -> str:
    """``k/n = p % [lo, hi]`` (a success rate with its 95 % Wilson interval, as :func:`rate_pct`)."""
    k, n = int(k), int(n)
    if not n:
        return "–"
    return f"{k}/{n} = {rate_pct(k / n)} % [{rate_pct(lo)}, {rate_pct(hi)}]"


def markdown(df: pd.DataFrame) -> str:
    cells = [[str(c) for c in df.columns]] + [[str(v).replace("|", "\\|") for v in r] for r in df.itertuples(index=False)]
    line = lambda r: "| " + " | ".join(r) + " |"  # noqa: E731
    return "\n".join([line(cells[0]), "|" + "|".join("---" for _ in df.columns) + "|", *map(line, cells[1:])]) + "\n"


TEX_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
               "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "±": r"$\pm$", "–": "--",
               "≤": r"$\le$", "…": r"\dots{}", "§": r"\S{}"}


def latex(df: pd.DataFrame, caption: str, label: str) -> str:
    esc = lambda v: "".join(TEX_ESCAPES.get(ch, ch) for ch in str(v))  # noqa: E731
    head = " & ".join(esc(c) for c in df.columns) + r" \\"
    body = [" & ".join(esc(v) for v in r) + r" \\" for r in df.itertuples(index=False)]
    return "\n".join([r"\begin{table}[ht]", r"\centering", rf"\caption{{{esc(caption)}}}", rf"\label{{tab:{label}}}",
                      r"\begin{tabular}{" + "l" * len(df.columns) + "}", r"\hline", head, r"\hline", *body, r"\hline",
                      r"\end{tabular}", r"\end{table}", ""])


def write_table(out: Path, stem: str, numeric: pd.DataFrame, shown: pd.DataFrame, caption: str) -> str:
    """CSV = full-precision numbers; Markdown and LaTeX = the formatted view. Returns the Markdown."""
    numeric.to_csv(out / f"{stem}.csv", index=False)
    md = markdown(shown)
    (out / f"{stem}.md").write_text(f"{caption}\n\n{md}")
    (out / f"{stem}.tex").write_text(latex(shown, caption, stem))
    return md

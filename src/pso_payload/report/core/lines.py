"""Markdown lines a person can read: no line of a report over :data:`MAX_LINE` characters (issue 23 item 3).

:func:`wrap_markdown` breaks a long prose line at a space into lines that render as the same paragraph or list
item (a continuation is indented like the item's text, and never starts with a character that would open a new
block: a list marker, a heading, a quote, a table row). Table rows and fenced code are left alone: a table
whose rows are too long belongs in its own file, linked from the report (:func:`long_lines` finds them).
"""

from __future__ import annotations

import re

MAX_LINE = 300
_ITEM = re.compile(r"^(\s*)([*+-] |\d+[.)] )?")
_UNSAFE = re.compile(r"^([*+\-#>|=`~]|\d+[.)](\s|$))")


def _wrap_line(line: str, width: int) -> list[str]:
    m = _ITEM.match(line)
    indent = " " * len(m.group(0))
    out, rest = [], line
    while len(rest) > width:
        cut = -1
        for i in range(min(width, len(rest) - 1), len(indent), -1):
            if rest[i] == " " and rest[i + 1:].strip() and not _UNSAFE.match(rest[i + 1:]):
                cut = i
                break
        if cut < 0:
            break  # one word longer than the line (a URL): left as it is
        out.append(rest[:cut].rstrip())
        rest = indent + rest[cut + 1:].lstrip()
    out.append(rest)
    return out


def wrap_markdown(text: str, width: int = MAX_LINE) -> str:
    """``text`` with every prose line longer than ``width`` wrapped (module docstring); the same rendering."""
    out, fenced = [], False
    for line in text.split("\n"):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if fenced or len(line) <= width or line.lstrip().startswith("|"):
            out.append(line)
        else:
            out.extend(_wrap_line(line, width))
    return "\n".join(out)


def unwrap_markdown(text: str) -> str:
    """The inverse of :func:`wrap_markdown` for reading: every continuation line joined to the line it continues
    (a non-blank line after a non-blank prose line that does not open a block)."""
    out: list[str] = []
    for line in text.split("\n"):
        prev = out[-1] if out else ""
        opens = _UNSAFE.match(line.lstrip()) or line.lstrip().startswith("!")
        if line.strip() and prev.strip() and not opens and not prev.lstrip().startswith(("|", "#", "```", "![")):
            out[-1] = prev.rstrip() + " " + line.strip()
        else:
            out.append(line)
    return "\n".join(out)


def long_lines(text: str, width: int = MAX_LINE) -> list[tuple[int, int]]:
    """(line number, length) of every line longer than ``width``."""
    return [(i + 1, len(x)) for i, x in enumerate(text.split("\n")) if len(x) > width]


def fit_sentences(parts: list[str], head: str = "", limit: int = MAX_LINE) -> list[str]:
    """``head`` + the parts joined by "; " as one sentence, or several (one per line, each repeating ``head``)
    where that would be longer than ``limit``; [] without parts."""
    out: list[str] = []
    cur: list[str] = []
    for p in parts:
        if cur and len(head + "; ".join([*cur, p]) + ".") > limit:
            out.append(head + "; ".join(cur) + ".")
            cur = []
        cur.append(p)
    return out + [head + "; ".join(cur) + "."] if cur else out

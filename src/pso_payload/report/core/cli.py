"""The reports' command lines: a build whose input error is printed as ``<prog>: error: ...`` (exit status 2)."""

import sys
from collections.abc import Callable

from .jobs import ReportInputError


def run(prog: str, build: Callable[[], str]) -> int:
    """Call ``build`` (it builds a report and returns the line to print): 0, or 2 with its ReportInputError."""
    try:
        line = build()
    except ReportInputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(line)
    return 0

"""The reports' command lines: a build whose input error is printed as ``<prog>: error: ...`` (exit status 2).

A file-system error while writing (a full disk, a read-only directory) is one line on stderr, exit status 1,
and the previous report stays as it was (core/output.atomic_dir); SIGTERM stops a build like Ctrl-C, so its
temporary directory is removed on the way out (exit status 143)."""

import signal
import sys
from collections.abc import Callable

from .jobs import ReportInputError


def _terminated(signum, frame):
    raise SystemExit(143)


def run(prog: str, build: Callable[[], str]) -> int:
    """Call ``build`` (it builds a report and returns the line to print): 0, 2 with its ReportInputError, 1 with an
    OSError (one line)."""
    old = signal.signal(signal.SIGTERM, _terminated)
    try:
        line = build()
    except ReportInputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"{prog}: error: could not write the report: {exc.strerror or exc}{where}; the previous report is "
              "unchanged", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, old)
    print(line)
    return 0

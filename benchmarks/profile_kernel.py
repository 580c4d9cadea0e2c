"""Where the flight kernel's time goes, per compiled function (issue 21): a sampling profile with Linux perf.

    python benchmarks/profile_kernel.py [--kernel lanes|scalar] [--seconds 20] [--flights 200] [--threads 1]
                                        [--planner NAME]

Runs itself under ``perf record -e cpu-clock`` (a software event, so it works in a VM without hardware
counters) with an empty numba cache: the names of the JIT-compiled functions come from their assembly, which
numba keeps only for code it compiled in the process (the compile takes about a minute). The child writes
``/tmp/perf-<pid>.map`` (perf's map of JIT code: start, size, name) for every function of the kernel's library,
flies the batch of bench_closed_loop.py (uniform random gains on `paper`) for ``--seconds``, and the parent
prints each function's share of the samples in JIT code and libm, i.e. of the kernel's own time (compilation,
Python and the rest excluded). Numba's reference-count calls (NRT_incref / NRT_decref) show as functions of
their own. bench_breakdown.py times the kernel's named steps instead; this one also sees what they call.
``--planner NAME`` flies the leader of ``conf/planner/NAME.yaml`` (e.g. ``all``: issue 20's options) instead of
the default one. Needs ``perf`` on PATH (Debian: linux-perf).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def demangle(name: str) -> str:
    """numba's mangled name (``_ZN11pso_payload3sim5steps16clearance_culledB3v19...``) -> its dotted path
    (pso_payload.sim.steps.clearance_culled)."""
    if not name.startswith("_ZN"):
        return name
    s, parts = name[3:], []
    while s and s[0].isdigit():
        k = re.match(r"\d+", s).group()
        s = s[len(k):]
        parts.append(s[: int(k)])
        s = s[int(k):]
    return ".".join(parts) if parts else name


def write_map(disp, path: str) -> int:
    """perf's JIT map for every function of ``disp``'s compiled libraries; returns the number of functions."""
    syms = {}
    for ov in disp.overloads.values():
        lib = ov.library
        for name in re.findall(r"^\s*\.type\s+([^,]+),@function", lib.get_asm_str(), re.M):
            try:
                addr = lib.get_pointer_to_function(name)
            except Exception:  # a declaration without code in this library
                addr = 0
            if addr:
                syms[addr] = demangle(name)
    addrs = sorted(syms)
    with open(path, "w") as f:
        for i, a in enumerate(addrs):
            size = min(addrs[i + 1] - a, 1 << 20) if i + 1 < len(addrs) else 1 << 16
            f.write(f"{a:x} {size:x} {syms[a]}\n")
    return len(addrs)


def planner(name: str):
    """leader.LeaderParams of conf/planner/NAME.yaml (its keys are LeaderParams fields)."""
    import yaml

    from pso_payload.sim.leader import LeaderParams

    path = HERE.parent / "src" / "pso_payload" / "conf" / "planner" / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in path.parent.glob("*.yaml"))
        sys.exit(f"profile_kernel.py: --planner must be one of {names}, got {name!r}")
    return LeaderParams(**(yaml.safe_load(path.read_text()) or {}))


def child(args) -> None:
    sys.path.insert(0, str(HERE))
    import numba
    import numpy as np
    from bench_closed_loop import SCENARIO

    from pso_payload.sim import kernel, kernel_lanes
    from pso_payload.sim.closed_loop import simulate

    numba.set_num_threads(args.threads)
    gains = np.random.default_rng(0).uniform(0.001, 1.0, (args.flights, 6))
    lp = planner(args.planner)
    simulate(SCENARIO, gains[:2], kernel=args.kernel, planner=lp)
    disp = kernel_lanes.fly_lanes if args.kernel == "lanes" else kernel.fly_batch
    n = write_map(disp, f"/tmp/perf-{os.getpid()}.map")
    print(f"{n} functions in the perf map", file=sys.stderr)
    t0 = time.perf_counter()
    rounds = 0
    while time.perf_counter() - t0 < args.seconds:
        simulate(SCENARIO, gains, kernel=args.kernel, planner=lp)
        rounds += 1
    print(f"{rounds} batches of {args.flights} flights in {time.perf_counter() - t0:.1f} s", file=sys.stderr)


def report(data: str) -> list[tuple[float, str, str]]:
    """(share of the kernel's samples [%], library, function) from ``perf report``, JIT code and libm only."""
    out = subprocess.run(["perf", "report", "-i", data, "--stdio", "--sort", "dso,symbol"], capture_output=True,
                         text=True, check=True).stdout
    rows = []
    for line in out.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+(\S.*?)\s+\[\.\]\s+(\S+)", line)
        if m and ("JIT" in m.group(2) or "libm" in m.group(2)):
            rows.append((float(m.group(1)), "libm" if "libm" in m.group(2) else "JIT", m.group(3)))
    total = sum(r[0] for r in rows)
    return [(100 * p / total, lib, name) for p, lib, name in rows] if total else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kernel", choices=("lanes", "scalar"), default="lanes")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--planner", default="default", help="a conf/planner file (default: the default leader)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args)
        return
    if shutil.which("perf") is None:
        sys.exit("profile_kernel.py: needs perf on PATH (apt-get install linux-perf)")
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"))
        cmd = ["perf", "record", "-q", "-e", "cpu-clock", "-F", "2000", "-o", data, "--", sys.executable,
               __file__, "--child", "--kernel", args.kernel, "--seconds", str(args.seconds), "--flights",
               str(args.flights), "--threads", str(args.threads), "--planner", args.planner]
        subprocess.run(cmd, env=env, check=True)
        rows = report(data)
    planner(args.planner)  # a bad name fails here, before perf runs
    print(f"{args.kernel} kernel, {args.flights} flights on 'paper', planner={args.planner}, {args.threads} numba "
          f"thread(s): share of the "
          f"samples in JIT code and libm")
    for share, lib, name in rows[: args.top]:
        print(f"{share:6.1f} %  {lib:4}  {name}")
    libm = sum(s for s, lib, _ in rows if lib == "libm")
    nrt = sum(s for s, _, n in rows if n.startswith("NRT_"))
    print(f"libm {libm:.1f} %, numba's reference counts (NRT_*) {nrt:.1f} %")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Run a command; print its wall time and how much of the machine other processes used meanwhile.

Waits first (up to BENCH_WAIT_QUIET seconds, default 180) for the machine to be idle.

    scripts/bench/measure.py LABEL -- command args...
"""

from __future__ import annotations

import subprocess
import sys
import time

from common import OtherWork, wait_quiet


def main() -> int:
    if "--" not in sys.argv:
        print(__doc__, file=sys.stderr)
        return 2
    i = sys.argv.index("--")
    label = " ".join(sys.argv[1:i])
    cmd = sys.argv[i + 1:]
    print(f"   {label}: {wait_quiet()}", flush=True)
    mon = OtherWork()
    t0 = time.perf_counter()
    rc = subprocess.call(cmd)
    dt = time.perf_counter() - t0
    other = mon.fraction()
    note = "" if other < 0.03 else "  WARNING: figures disturbed by other work"
    print(f"   {label}: wall time {dt:.1f} s, exit status {rc}; other processes used "
          f"{other:.1%} of the machine meanwhile{note}", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())

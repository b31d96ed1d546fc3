"""Shared pieces of the sweep benchmarks: paths, the benchmark subset, medians, machine facts.

The subset is the one every Python benchmark uses: the paper's light load (Fh = 0.3, Fm = 0.1,
eps = 0.1, b = 0.5, omega = 1), 20 values of xi evenly spaced in 0.01..0.2 (9 chaotic, 11
periodic with the package's classifier), initial condition (0, 0), the package's default
transient (2000 periods) and kept periods (256)."""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPTS = os.path.dirname(HERE)
ROOT = os.path.dirname(SCRIPTS)
if SCRIPTS not in sys.path:
    sys.path.insert(0, SCRIPTS)

import numpy as np  # noqa: E402

from gearpair.driver import LIGHT  # noqa: E402
from gearpair.sweep import DEFAULT_KEEP, DEFAULT_TRANSIENT  # noqa: E402

FMU = os.path.join(ROOT, "target", "fmu", "GearPair.fmu")
LOAD = dict(LIGHT)
SUBSET_XI = [float(x) for x in np.linspace(0.01, 0.2, 20)]
TRANSIENT = DEFAULT_TRANSIENT
KEEP = DEFAULT_KEEP
PERIODS = TRANSIENT + KEEP


def median(xs) -> float:
    return float(statistics.median(xs))


def spread(xs) -> str:
    """min..max of the samples, for the printout."""
    return f"[{min(xs):.4g}..{max(xs):.4g}]"


def _cpu_times():
    with open("/proc/stat") as f:
        fields = [float(v) for v in f.readline().split()[1:]]
    idle = fields[3] + fields[4]
    return sum(fields), idle


class OtherWork:
    """How much of the machine other processes used while this process (and its children) ran:
    total busy CPU time from /proc/stat minus our own (os.times, children included once reaped),
    as a fraction of all cores over the wall time. A figure taken while this is above a few
    per cent is suspect."""

    def __init__(self):
        self.total0, self.idle0 = _cpu_times()
        self.own0 = sum(os.times()[:4])
        self.wall0 = time.time()

    def fraction(self) -> float:
        total1, idle1 = _cpu_times()
        tick = os.sysconf("SC_CLK_TCK")
        busy = ((total1 - self.total0) - (idle1 - self.idle0)) / tick
        own = sum(os.times()[:4]) - self.own0
        wall = time.time() - self.wall0
        return max(0.0, busy - own) / (wall * (os.cpu_count() or 1)) if wall > 0 else 0.0


_monitor: OtherWork | None = None


def cpu_busy(seconds: float = 1.0) -> float:
    """Fraction of all cores busy (any process) over the next ``seconds``."""
    t0, i0 = _cpu_times()
    time.sleep(seconds)
    t1, i1 = _cpu_times()
    return 0.0 if t1 == t0 else 1.0 - (i1 - i0) / (t1 - t0)


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(cmd) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unavailable"


def machine_lines() -> list[str]:
    import fmpy
    import scipy

    return [
        (f"machine: {os.cpu_count()} cores (nproc), {cpu_model()}, {platform.machine()}, "
         f"Linux {platform.release()}"),
        (f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
         f"fmpy {fmpy.__version__}; {_version(['rustc', '-V'])}"),
    ]


def wait_quiet(max_wait: float | None = None, below: float = 0.05) -> str:
    """Wait (up to BENCH_WAIT_QUIET seconds, default 180) until other processes leave the machine
    idle for 2 s; returns a note for the printout."""
    if max_wait is None:
        max_wait = float(os.environ.get("BENCH_WAIT_QUIET", "180"))
    t0 = time.time()
    while True:
        busy = cpu_busy(2.0)
        waited = time.time() - t0
        if busy < below:
            return f"machine idle after {waited:.0f} s of waiting"
        if waited >= max_wait:
            return f"machine still {busy:.0%} busy after {waited:.0f} s of waiting"


def header(title: str, busy_warn: float = 0.1) -> None:
    """Print the benchmark's title, the machine, and how busy the machine was just before."""
    print(f"== {title}")
    for line in machine_lines():
        print("   " + line)
    print("   " + wait_quiet())
    busy = cpu_busy(1.0)
    load1 = os.getloadavg()[0]
    note = "" if busy < busy_warn else "  WARNING: other work is running, figures are suspect"
    print(f"   before the run: {busy:.0%} of all cores busy, load average {load1:.2f}{note}")
    sys.stdout.flush()
    global _monitor
    _monitor = OtherWork()


def footer() -> None:
    from gearpair.parallel import shutdown_pools

    shutdown_pools()  # reap the kept pool's workers: their time is ours, not other processes'
    other = _monitor.fraction() if _monitor else float("nan")
    note = "" if other < 0.03 else "  WARNING: figures disturbed by other work"
    print(f"   other processes used {other:.1%} of the machine during the run{note}")
    sys.stdout.flush()


def subset_label() -> str:
    return (f"light load (Fh={LOAD['Fh']}, Fm={LOAD['Fm']}, eps={LOAD['eps']}, b={LOAD['b']}), "
            f"{len(SUBSET_XI)} xi in {SUBSET_XI[0]:g}..{SUBSET_XI[-1]:g}, IC (0,0), "
            f"{TRANSIENT} transient + {KEEP} kept periods")

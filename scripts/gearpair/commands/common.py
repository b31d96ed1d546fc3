"""What the subcommands share: one-line errors, argument types, option groups (model
parameters, periods, parallel execution, output prefix) and the writer of a study's files."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..driver import LOADS, InputError, default_fmu_path
from ..output import Result, write_csv, write_json

PROG = "gearpair"
#: xi of the studies around one point: where attractors coexist (REPRODUCTION.md)
STUDY_XI = {"light": 0.11, "heavy": 0.032}


class UsageError(InputError):
    """Bad command-line input: one line on stderr, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``gearpair sweep: error: ...``) and exit code 2."""

    def error(self, message: str) -> Any:   # argparse's own signature returns NoReturn
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions kept as written; '(default: ...)' added where there is a real default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        if "%(default)" in h or action.default in (None, False, argparse.SUPPRESS) or \
                not action.option_strings or isinstance(action.default, list):
            return h
        return h + " (default: %(default)s)"


# ------------------------------------------------------------------------------------------
# argument types
def count(lo: int = 1) -> Callable[[str], int]:
    """An integer of at least ``lo``."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if n < lo:
            raise argparse.ArgumentTypeError(f"{n} is below the minimum {lo}")
        return n
    return parse


def number(text: str) -> float:
    """A finite float."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def assignment(text: str) -> tuple[str, str]:
    """``name=value``."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not name=value")
    return name.strip(), value.strip()


def parse_ics(text: str) -> list[tuple[float, float]]:
    """'x0,v0;x0,v0' or a grid 'grid:xmin:xmax:nx:vmin:vmax:nv'."""
    usage = "expected 'x0,v0' or 'x0,v0;x0,v0;...' or 'grid:xmin:xmax:nx:vmin:vmax:nv'"
    try:
        if text.startswith("grid:"):
            a = text.split(":")[1:]
            if len(a) != 6:
                raise ValueError
            nx, nv = int(a[2]), int(a[5])
            if nx < 1 or nv < 1:
                raise ValueError
            xs = np.linspace(float(a[0]), float(a[1]), nx)
            vs = np.linspace(float(a[3]), float(a[4]), nv)
            out = [(float(x), float(v)) for x in xs for v in vs]
        else:
            out = []
            for item in text.split(";"):
                if not item.strip():
                    continue
                parts = item.split(",")
                if len(parts) != 2:
                    raise ValueError
                out.append((float(parts[0]), float(parts[1])))
        if not out or not all(math.isfinite(u) for ic in out for u in ic):
            raise ValueError
        return out
    except ValueError:
        raise UsageError(f"malformed --ic {text!r}: {usage}") from None


def one_ic(text: str) -> tuple[float, float]:
    """The one initial condition of ``--ic``."""
    ics = parse_ics(text)
    if len(ics) != 1:
        raise UsageError(f"--ic needs one initial condition 'x0,v0' here, got {len(ics)}")
    return ics[0]


def check_range(option: str, rng: Sequence[float] | None) -> None:
    """LO < HI for a ``LO HI`` option (None: not given)."""
    if rng is not None and not rng[0] < rng[1]:
        raise UsageError(f"{option} needs LO < HI, got {rng[0]:g} {rng[1]:g}")


# ------------------------------------------------------------------------------------------
# option groups
def add_fmu(p: argparse.ArgumentParser) -> None:
    """--fmu."""
    p.add_argument("--fmu", default=default_fmu_path(),
                   help="path of GearPair.fmu (or set GEARPAIR_FMU)")


def add_model(p: argparse.ArgumentParser) -> None:
    """--fmu, --load and the model parameters (named options and --set name=value)."""
    add_fmu(p)
    p.add_argument("--load", choices=sorted(LOADS), default="light",
                   help="base parameters: light (Fh = 0.3) or heavy (Fh = 0.1), Fm = 0.1, "
                        "eps = 0.1, b = 0.5")
    for name, what in (("eps", "stiffness fluctuation"), ("b", "half backlash"),
                       ("Fm", "mean load"), ("Fh", "excitation amplitude (overrides --load)"),
                       ("omega", "mesh frequency ratio (default 1)"),
                       ("phi", "transmission-error phase (default 0)")):
        p.add_argument(f"--{name}", type=number, default=None, help=what)
    p.add_argument("--set", action="append", type=assignment, default=None,
                   metavar="NAME=VALUE",
                   help="any model parameter, e.g. --set stepsPerPeriod=400 --set "
                        "locateContacts=false (repeatable)")
    p.add_argument("--steps", type=int, default=None,
                   help="stepsPerPeriod, RK4 sub-steps per mesh period (default 200)")
    p.add_argument("--plain-rk4", action="store_true",
                   help="locateContacts=false: plain RK4 as in the paper")


def add_periods(p: argparse.ArgumentParser, transient: int, keep: int,
                cont: int | None = None) -> None:
    """--transient, --keep, --full-transient (and --transient-cont for continuation)."""
    p.add_argument("--transient", type=count(0), default=transient,
                   help="transient periods dropped")
    p.add_argument("--keep", type=count(8), default=keep, help="kept periods")
    p.add_argument("--full-transient", action="store_true",
                   help="run every transient to its end (by default a transient ends early "
                        "once the orbit repeats to 1e-6 of its size with a negative exponent: "
                        "the class does not change with more periods)")
    if cont is not None:
        p.add_argument("--transient-cont", type=count(0), default=cont,
                       help="periods dropped after each continuation step")


def add_parallel(p: argparse.ArgumentParser) -> None:
    """--workers, --scheduler, --no-progress."""
    p.add_argument("--workers", type=count(1), default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address, e.g. tcp://host:8786 (workers need the "
                        "package installed: pip install ./scripts)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_out(p: argparse.ArgumentParser, default: str) -> None:
    """-o/--out PREFIX."""
    p.add_argument("-o", "--out", default=None, metavar="PREFIX",
                   help=f"write PREFIX.json, PREFIX.csv and PREFIX.png (default: {default})")


# ------------------------------------------------------------------------------------------
# running
def require_fmu(args: argparse.Namespace) -> str:
    """``--fmu``, which must exist."""
    fmu: str = args.fmu
    if not os.path.isfile(fmu):
        raise UsageError(f"FMU not found: {fmu} (build it with ./scripts/build-fmu, or pass "
                         "--fmu / set GEARPAIR_FMU)")
    return fmu


def progress(args: argparse.Namespace) -> bool:
    """Show a progress bar (not --no-progress)."""
    return not getattr(args, "no_progress", False)


def model_params(args: argparse.Namespace) -> dict[str, Any]:
    """The paper's load case, then the named options, then --set name=value: checked against
    the FMU's model description (names, types) and by the FMU itself (ranges, stability), here,
    before any work goes to worker processes."""
    from ..parallel import get_driver
    from ..sweep import validate

    fmu = require_fmu(args)
    p: dict[str, Any] = dict(LOADS[args.load])
    for name in ("xi", "eps", "b", "Fm", "Fh", "omega", "phi"):
        v = getattr(args, name, None)
        if v is not None:
            p[name] = v
    if getattr(args, "steps", None) is not None:
        p["stepsPerPeriod"] = args.steps
    if getattr(args, "plain_rk4", False):
        p["locateContacts"] = False
    for name, value in getattr(args, "set", None) or []:
        p[name] = value
    params = get_driver(fmu).check_parameters(p)
    validate(fmu, params)
    return params


def out_prefix(args: argparse.Namespace, default: str) -> str:
    """``-o PREFIX`` or ``default``; its directory is made."""
    prefix: str = args.out or default
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    return prefix


def write_study(prefix: str, result: Result, columns: Sequence[str],
                rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """PREFIX.json (the envelope) and PREFIX.csv (``rows`` with the declared ``columns``)."""
    return [write_json(prefix + ".json", result), write_csv(prefix + ".csv", rows, columns)]

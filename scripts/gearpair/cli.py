"""The ``gearpair`` command: one subcommand per study (``gearpair SUBCOMMAND --help``).

Each subcommand lives in its own module, ``gearpair.commands.<name>``, and is registered by one
line of :data:`SUBCOMMANDS` below; the summary of ``gearpair --help`` is made from that table.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from .commands import Command
from .commands.common import PROG, Formatter, Parser
from .driver import FMUError, InputError

#: the subcommands, in the order of ``gearpair --help``: gearpair.commands.<name>.COMMAND
SUBCOMMANDS = (
    "sweep",
    "point",
    "response",
    "basins",
    "map",
    "orbits",
    "curves",
    "reproduce",
    "report",
    "drivetrain",
    "cross-check",
)

DESCRIPTION = """\
Analyses of the GearPair FMU (a spur-gear pair with backlash), the drivetrain systems and the
FMI Cross-Check tree. Every study writes a JSON envelope {meta, records} and a CSV (see
docs/COMMANDS.md, Result files).

Model parameters: --set name=value (repeatable) for any parameter of the FMU (xi, eps, b, Fm,
Fh, omega, phi, stepsPerPeriod, locateContacts); --load sets the paper's base case first."""

EPILOG = """\
examples:
  gearpair sweep --load light --n 401 -o results/sweep-light.json --png results/b.png
  gearpair point --load heavy --xi 0.032 --png results/p.png
  gearpair response --load heavy --xi 0.032
  gearpair basins --load light --xi 0.11 --grid 101
  gearpair map --load light --x xi --y omega --nx 200 --ny 200 --scheduler tcp://host:8786
  gearpair orbits --load light --zoom 0.104 0.118
  gearpair curves --load light --param xi --range 0.09 0.13 --param2 Fh --range2 0.2 0.4
  gearpair reproduce --out results
  gearpair drivetrain run target/fmu/ssp/Drivetrain.ssp --csv dt.csv --png dt.png
  gearpair cross-check --out cross-check"""


def command(name: str) -> Command:
    """The :class:`Command` of a subcommand name."""
    module = importlib.import_module(f"{__package__}.commands.{name.replace('-', '_')}")
    found = getattr(module, "COMMAND", None)
    if not isinstance(found, Command):
        raise TypeError(f"{module.__name__} defines no COMMAND = Command(...)")
    return found


def build_parser() -> Parser:
    """The whole command line."""
    ap = Parser(prog=PROG, description=DESCRIPTION, epilog=EPILOG, formatter_class=Formatter)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="SUBCOMMAND",
                            title="subcommands (gearpair SUBCOMMAND --help)")
    for name in SUBCOMMANDS:
        c = command(name)
        p = sub.add_parser(name, help=c.help, description=c.description or c.help,
                           formatter_class=Formatter)
        c.add_arguments(p)
        p.set_defaults(func=c.run)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; bad input is one line on stderr and exit code 2."""
    from .parallel import WorkerSetupError

    try:
        args = build_parser().parse_args(argv)
        status: int = args.func(args)
        return status
    except (InputError, FMUError, WorkerSetupError) as e:
        msg = " ".join(str(e).split())           # one line
        if not msg.startswith(PROG):
            msg = f"{PROG}: error: {msg}"
        print(msg, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


"""``gearpair drivetrain``: the drivetrain systems (SSP) and the start-up example
(:mod:`drivetrain.ssp`; ``python -m drivetrain.ssp`` is the same command)."""

from __future__ import annotations

import argparse

from . import Command
from .common import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    from drivetrain.ssp import add_subcommands

    add_subcommands(p)


def run(args: argparse.Namespace) -> int:
    from drivetrain.ssp import ERRORS

    try:
        status: int = args.handler(args)
    except ERRORS as e:
        raise UsageError(f"gearpair drivetrain {args.command}: error: {e}") from None
    return status


COMMAND = Command("drivetrain co-simulations: run, example, compare, early-return on an SSP "
                  "system; startup without one", add_arguments, run)

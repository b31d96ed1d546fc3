"""The subcommands of ``gearpair``: one module each, registered in :data:`gearpair.cli.SUBCOMMANDS`.

A subcommand module ``gearpair.commands.<name>`` (dashes in the name as underscores) defines
``COMMAND = Command(help, add_arguments, run)``: ``help`` is its line in ``gearpair --help``
(``description``, if given, the longer text of ``gearpair <name> --help``),
``add_arguments(parser)`` declares its options, ``run(args)`` does the work and returns the exit
status. Shared option groups, argument types
and the result writer are in :mod:`gearpair.commands.common`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """One subcommand: its one-line help, its options and what it runs."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    description: str | None = None

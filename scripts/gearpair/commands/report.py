"""``gearpair report``: REPRODUCTION.md again from a results directory."""

from __future__ import annotations

import argparse
import os

from . import Command
from .common import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results", help="results directory")


def run(args: argparse.Namespace) -> int:
    from ..report import write_report

    if not os.path.isdir(args.out):
        raise UsageError(f"no results directory {args.out} (run gearpair reproduce first)")
    for cid, _, _, verdict, _ in write_report(args.out):
        print(f"{cid:4s} {verdict}")
    return 0


COMMAND = Command("regenerate REPRODUCTION.md from a results directory", add_arguments, run)

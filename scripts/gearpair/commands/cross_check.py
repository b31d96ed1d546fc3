"""``gearpair cross-check``: the FMI Cross-Check tree of every FMU built, validated."""

from __future__ import annotations

import argparse

from . import Command
from .common import UsageError, progress


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..driver import default_fmu_dir

    p.add_argument("--out", default="cross-check",
                   help="directory of the tree (its fmus/ is replaced)")
    p.add_argument("--fmu-dir", default=default_fmu_dir(),
                   help="the FMI 2.0 FMUs (*.fmu) and, in fmi3/, the FMI 3.0 ones (or set "
                        "GEARPAIR_FMU_DIR)")
    p.add_argument("--no-validate", action="store_true",
                   help="do not check the tree with fmpy's cross-check validation")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from ..cross_check import build, validate

    try:
        written = build(args.fmu_dir, args.out, progress(args))
    except FileNotFoundError as e:
        raise UsageError(str(e)) from None
    print(f"wrote {len(written)} model directories under {args.out}/fmus")
    if args.no_validate:
        return 0
    count, problems = validate(args.out)
    print(f"validated {count} model directories: {len(problems)} problems")
    for problem in problems:
        print(problem)
    return 1 if problems else 0


COMMAND = Command("the FMI Cross-Check tree of every FMU built, with reference results, "
                  "validated", add_arguments, run,
                  description="the FMI Cross-Check tree fmus/<2.0|3.0>/<cs|me>/linux64/<tool>/"
                              "<version>/<Model>/ of every FMU built and interface it has "
                              "(the FMU, reference result, options, input signals, ReadMe), "
                              "checked with fmpy's cross-check validation")

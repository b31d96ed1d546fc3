#!/usr/bin/env python3
"""Are two results directories the same results? Every JSON file of one is in the other, and
everything in it but ``meta`` (which holds the command, the time of the run and its seconds) is
equal: every record, every number to the bit (JSON writes the shortest text that reads back as
the same double). Stricter than ``gearpair.compare`` (classes and verdicts only): the check that
a change of speed changed no result.

    .venv/bin/python scripts/bench/same_results.py DIR_A DIR_B

Prints the first differences and exits 1 if there are any.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any


def differences(a: Any, b: Any, where: str, out: list[str]) -> None:
    if type(a) is not type(b):
        out.append(f"{where}: {a!r} vs {b!r}")
    elif isinstance(a, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                out.append(f"{where}/{key}: only in {'the second' if key in b else 'the first'}")
            else:
                differences(a[key], b[key], f"{where}/{key}", out)
    elif isinstance(a, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} vs {len(b)} entries")
        for i, (x, y) in enumerate(zip(a, b)):
            differences(x, y, f"{where}[{i}]", out)
    elif a != b:
        out.append(f"{where}: {a!r} vs {b!r}")


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    first, second = sys.argv[1:]
    names = sorted(n for n in set(os.listdir(first)) | set(os.listdir(second))
                   if n.endswith(".json"))
    out: list[str] = []
    records = 0
    for name in names:
        paths = [os.path.join(d, name) for d in (first, second)]
        if not all(os.path.isfile(p) for p in paths):
            out.append(f"{name}: only in one directory")
            continue
        a, b = (json.load(open(p)) for p in paths)
        a.pop("meta", None)
        b.pop("meta", None)
        records += len(a.get("records", []))
        differences(a, b, name, out)
    print(f"{len(names)} JSON files, {records} records compared: {len(out)} differences")
    for line in out[:20]:
        print("   " + line)
    return 1 if out else 0


if __name__ == "__main__":
    sys.exit(main())

"""How much of a source tree repeats itself: the share of code lines that stand in a run of six or
more consecutive lines found again elsewhere (in the same file or another one).

Lines are compared after folding white space; blank lines, comment-only lines and lone
punctuation (``}``, ``);``, ...) are not code lines and neither count nor break a run. Rust files
only (``*.rs``); ``#[cfg(test)]`` modules count like the rest of a file.

    python3 scripts/bench/duplication.py src tests      # one line per folder
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict
from pathlib import Path

RUN = 6
_PUNCTUATION = re.compile(r"^[\s{}()\[\];,.]*$")


def code_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, normalised text) of the code lines of one file."""
    out = []
    for number, raw in enumerate(path.read_text(errors="replace").splitlines(), 1):
        text = " ".join(raw.split())
        if not text or text.startswith("//") or _PUNCTUATION.match(text):
            continue
        out.append((number, text))
    return out


def repeated_share(folder: Path) -> tuple[int, int]:
    """(code lines in repeated runs, all code lines) of the Rust files below `folder`."""
    files = {p: code_lines(p) for p in sorted(folder.rglob("*.rs"))}
    places: dict[tuple[str, ...], list[tuple[Path, int]]] = defaultdict(list)
    for path, lines in files.items():
        texts = [t for _, t in lines]
        for i in range(len(texts) - RUN + 1):
            places[tuple(texts[i:i + RUN])].append((path, i))
    covered: dict[Path, set[int]] = defaultdict(set)
    for where in places.values():
        if len(where) < 2:
            continue
        for path, i in where:
            covered[path].update(range(i, i + RUN))
    total = sum(len(lines) for lines in files.values())
    return sum(len(s) for s in covered.values()), total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    args = parser.parse_args()
    for folder in args.folders:
        repeated, total = repeated_share(folder)
        share = 100.0 * repeated / total if total else 0.0
        print(f"{folder}: {repeated} of {total} code lines in repeated runs of {RUN}+ "
              f"({share:.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

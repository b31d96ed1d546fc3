"""Lines per model folder under src/models, unit tests not counted.

Every line of every file in a model's folder (code, comments, the variables table and the FMU's
documentation) except `tests.rs` and an inline `#[cfg(test)] mod tests { ... }` at the end of a
file. The files are rustfmt-formatted (`scripts/test` checks it), so the counts are comparable.

Usage: .venv/bin/python scripts/bench/model_lines.py [ROOT]  (ROOT defaults to src/models)
"""

from __future__ import annotations

import sys
from pathlib import Path

INLINE_TESTS = "#[cfg(test)]\nmod tests {"


def non_test_lines(folder: Path) -> int:
    """The lines of `folder`'s files, without their unit tests."""
    total = 0
    for path in sorted(folder.iterdir()):
        if not path.is_file() or path.name == "tests.rs":
            continue
        text = path.read_text()
        cut = text.find(INLINE_TESTS)
        total += (text if cut < 0 else text[:cut]).count("\n")
    return total


def main(argv: list[str]) -> None:
    root = Path(argv[1] if len(argv) > 1 else "src/models")
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        print(f"{folder.name:12s} {non_test_lines(folder):5d}")


if __name__ == "__main__":
    main(sys.argv)

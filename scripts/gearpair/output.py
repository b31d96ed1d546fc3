"""Result files: JSON (the whole result, re-readable) and CSV (one row per record, for
spreadsheets and other tools). Both are written atomically (a ``.part`` file renamed)."""

from __future__ import annotations

import csv
import json
import math
import os
from typing import Any, Iterable, Sequence


def _ensure_dir(path: str) -> None:
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)


def write_json(path: str, data: Any) -> str:
    """``data`` as compact JSON (NaN allowed, as Python's json writes it)."""
    _ensure_dir(path)
    tmp = path + ".part"
    with open(tmp, "w") as f:
        # dumps, not dump: json.dump streams through the pure-Python encoder (10x slower).
        f.write(json.dumps(data, separators=(",", ":"), allow_nan=True))
    os.replace(tmp, path)
    return path


def read_json(path: str) -> Any:
    with open(path) as f:
        return json.load(f)


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    if isinstance(v, (list, tuple)):
        return " ".join(str(_cell(u)) for u in v)
    if v is None:
        return ""
    return v


def write_csv(path: str, rows: Iterable[dict], columns: Sequence[str]) -> str:
    """One line per row with the given columns (missing values empty, lists space-separated)."""
    _ensure_dir(path)
    tmp = path + ".part"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in columns])
    os.replace(tmp, path)
    return path


def read_csv(path: str) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))

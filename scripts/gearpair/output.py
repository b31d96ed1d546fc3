"""Result files of every study: one envelope, strict JSON, CSV with declared columns, one loader.

Every JSON result file is an *envelope*::

    {"meta": {"study": "sweep", "command": "gearpair sweep --load heavy ...",
              "params": {...model parameters...}, "fmu": "/path/GearPair.fmu",
              "fmu_sha256": "...", "package_version": "0.1.0", "created": "...Z", ...},
     "records": [{...}, ...],
     ...further sections of some studies (basins: "attractors"; orbits: "events", ...)}

``meta`` says what produced the file (:func:`study_meta`), ``records`` holds one entry per
computed item (parameter point, grid point, branch point, communication point). The JSON is
strict (RFC 8259): a missing, NaN or infinite number is ``null``, never a bare ``NaN``. The CSV
next to it has a header of the study's declared columns (``CSV_COLUMNS`` of its module) and one
line per record: missing numbers empty, lists space-separated, booleans ``true``/``false``. Both
are written atomically (a temporary file in the same directory, renamed over the target), so a
reader never sees half a file. :func:`load` reads either kind back into an envelope.
"""

from __future__ import annotations

import csv
import datetime
import hashlib
import json
import math
import os
import shlex
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import IO, Any

#: a result: {"meta": {...}, "records": [...], ...}
Result = dict[str, Any]
#: one record of a result (JSON data: its values are numbers, strings, lists, dicts, None)
Record = dict[str, Any]

_CHECKSUMS: dict[tuple[str, int, int], str] = {}


def sha256_file(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file (hex), computed once per path, size and modification time."""
    st = os.stat(path)
    key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
    if key not in _CHECKSUMS:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _CHECKSUMS[key] = h.hexdigest()
    return _CHECKSUMS[key]


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command that is running, as a shell would take it (``gearpair sweep --n 9``;
    ``python -m gearpair ...`` for the package run as a module)."""
    argv = list(sys.argv if argv is None else argv)
    if not argv:
        return ""
    program = os.path.basename(argv[0]) or "python"
    if program == "__main__.py":
        program = "python -m " + os.path.basename(os.path.dirname(os.path.abspath(argv[0])))
        return program + (" " + shlex.join(argv[1:]) if argv[1:] else "")
    return shlex.join([program, *argv[1:]])


def study_meta(study: str, fmu: str | os.PathLike[str] | None, params: Mapping[str, Any],
               **fields: Any) -> dict[str, Any]:
    """The ``meta`` of a result: which study, the command line, the model parameters, the FMU
    and its SHA-256, the package version, when; then the study's own ``fields``."""
    from . import __version__

    path = os.path.abspath(fmu) if fmu is not None else None
    meta: dict[str, Any] = {
        "study": study, "command": command_line(), "params": dict(params), "fmu": path,
        "fmu_sha256": sha256_file(path) if path and os.path.isfile(path) else None,
        "package_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}
    meta.update(fields)
    return meta


def envelope(meta: Mapping[str, Any], records: Iterable[Any], **sections: Any) -> Result:
    """``{"meta": meta, "records": [...], **sections}``."""
    return {"meta": dict(meta), "records": list(records), **sections}


def check_envelope(result: Any) -> Result:
    """``result`` if it is an envelope (a dict with a dict ``meta`` and a list ``records``),
    else ValueError."""
    if not (isinstance(result, dict) and isinstance(result.get("meta"), dict)
            and isinstance(result.get("records"), list)):
        raise ValueError("a result must be {'meta': {...}, 'records': [...], ...}")
    return result


def plain(value: Any, without: tuple[str, ...] = ()) -> Any:
    """``value`` as JSON data: NaN and infinities -> None, numpy scalars and arrays -> Python
    numbers and lists, tuples -> lists, complex -> [re, im], mapping keys -> text as
    ``json.dumps`` writes them (True -> "true", None -> "null", others ``str``). ``without``:
    mapping keys left out, at any depth."""
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, (str, bool, int)):
        return value
    if isinstance(value, Mapping):
        return {_key(k): plain(v, without) for k, v in value.items() if k not in without}
    if isinstance(value, (list, tuple)):
        return [plain(v, without) for v in value]
    if isinstance(value, complex):
        return [plain(value.real), plain(value.imag)]
    tolist = getattr(value, "tolist", None)          # numpy scalars and arrays
    if callable(tolist):
        return plain(tolist(), without)
    raise TypeError(f"cannot write {type(value).__name__} to JSON: {value!r}")


def _key(key: Any) -> str:
    """A mapping key as JSON text, spelled as ``json.dumps`` spells the keys it takes."""
    if key is None or isinstance(key, bool):
        return json.dumps(key)
    return str(key)


@contextmanager
def _atomic(path: str | os.PathLike[str], newline: str | None = None) -> Iterator[IO[str]]:
    """A text file that replaces ``path`` when the block ends without an exception."""
    target = os.path.abspath(path)
    os.makedirs(os.path.dirname(target), exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(target),
                               prefix=f".{os.path.basename(target)}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as f:
            yield f
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise


def write_json(path: str | os.PathLike[str], result: Result) -> str:
    """Write an envelope as compact strict JSON (see the module docstring); returns ``path``."""
    text = to_json(check_envelope(result))
    with _atomic(path) as f:
        f.write(text)
    return str(path)


def to_json(data: Any) -> str:
    """``data`` as compact strict JSON, the text of ``json.dumps(plain(data))``.

    First without ``plain``'s walk through every value (for the reproduction's 33 MB of
    records it took half the writing time): the encoder takes what JSON has and hands the rest
    (numpy arrays and integers, complex numbers) to ``plain``. Data it refuses (a NaN or an
    infinity, which ``plain`` makes null; a key it cannot write) takes the walk."""
    try:
        return json.dumps(data, separators=(",", ":"), allow_nan=False, default=plain)
    except (TypeError, ValueError):
        return json.dumps(plain(data), separators=(",", ":"), allow_nan=False)


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(float(value))          # numpy's own repr is "np.float64(...)"
    if isinstance(value, (list, tuple)):
        return " ".join(_cell(v) for v in value)
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return _cell(tolist())
    return str(value)


def write_csv(path: str | os.PathLike[str], rows: Iterable[Mapping[str, Any]],
              columns: Sequence[str]) -> str:
    """One line per row with the declared ``columns`` (cells as in the module docstring; a
    column a row lacks is empty); returns ``path``."""
    with _atomic(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in columns])
    return str(path)


def _number(text: str) -> int | float | None:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def parse_cell(text: str) -> Any:
    """A CSV cell back as a value: "" -> None, true/false -> bool, a number -> int or float,
    space-separated numbers -> a list of them, anything else -> the text."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    parts = text.split(" ")
    numbers = [_number(p) for p in parts]
    if any(n is None for n in numbers):
        return text
    return numbers[0] if len(numbers) == 1 else numbers


def read_json(path: str | os.PathLike[str]) -> Any:
    """A JSON file as it is (files of older versions with bare NaN are read too)."""
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def read_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a CSV result, cells parsed with :func:`parse_cell`."""
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: parse_cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def load(path: str | os.PathLike[str]) -> Result:
    """Any result file back as an envelope: a JSON file as written (older files without an
    envelope are wrapped: their content becomes ``meta``, or ``records`` if it is a list), a
    CSV file as ``{"meta": {"columns": [...], "source": path}, "records": [rows]}``."""
    if str(path).lower().endswith(".csv"):
        with open(path, newline="", encoding="utf-8") as f:
            columns = next(csv.reader(f), [])
        return envelope({"columns": columns, "source": os.path.abspath(path)}, read_csv(path))
    data = read_json(path)
    if isinstance(data, dict) and isinstance(data.get("records"), list):
        data.setdefault("meta", {})
        return check_envelope(data)
    if isinstance(data, list):
        return envelope({"source": os.path.abspath(path)}, data)
    return envelope(data if isinstance(data, dict) else {"value": data}, [])

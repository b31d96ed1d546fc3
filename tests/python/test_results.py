"""The result files every study writes (``gearpair.output``): the envelope, strict JSON, CSV with
declared columns, atomic writes, and the loader that reads both back (and older files)."""

import json
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair.output import check_envelope, envelope, load, study_meta, write_csv, write_json  # noqa: E402


def _refuse(name):
    raise ValueError(f"not strict JSON: {name}")


def test_json_is_strict_nan_and_infinities_are_null(tmp_path):
    path = tmp_path / "r.json"
    write_json(path, envelope({"x": math.nan}, [{"a": math.inf, "b": [1.5, -math.inf],
                                                  "c": float("nan")}]))
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text, parse_constant=_refuse)
    assert data == {"meta": {"x": None}, "records": [{"a": None, "b": [1.5, None], "c": None}]}


def test_numpy_values_are_written_as_plain_numbers(tmp_path):
    path = tmp_path / "r.json"
    rec = {"f": np.float64(0.1), "i": np.int64(3), "b": np.bool_(True),
           "a": np.array([[1.0, np.nan], [2.0, 3.0]]), "t": (1, 2), "z": 1 + 2j}
    write_json(path, envelope({}, [rec]))
    got = json.loads(path.read_text(), parse_constant=_refuse)["records"][0]
    assert got == {"f": 0.1, "i": 3, "b": True, "a": [[1.0, None], [2.0, 3.0]], "t": [1, 2],
                   "z": [1.0, 2.0]}


def test_both_ways_of_writing_give_the_same_text_and_keys_are_spelled_as_json_does(tmp_path):
    """A result without NaN is written by the encoder directly, one with a NaN through the walk
    of every value: the same text apart from the NaN, and keys spelled as JSON spells them."""
    keys = {True: 1, None: 2, 7: 3, 0.5: 4, "s": 6}
    texts = []
    for last in (1.0, math.nan):
        path = tmp_path / "r.json"
        write_json(path, envelope({}, [{"k": keys, "a": np.array([1.5, 2.5]), "last": last}]))
        texts.append(path.read_text())
    assert texts[0].replace('"last":1.0', '"last":null') == texts[1]
    got = json.loads(texts[0])["records"][0]["k"]
    assert got == {"true": 1, "null": 2, "7": 3, "0.5": 4, "s": 6}
    # a key the encoder refuses (a numpy integer) is written as its text by the walk
    write_json(tmp_path / "r.json", envelope({}, [{np.int64(8): 5}]))
    assert json.loads((tmp_path / "r.json").read_text())["records"] == [{"8": 5}]


def test_only_envelopes_are_written(tmp_path):
    for bad in ({"records": []}, {"meta": {}}, {"meta": [], "records": []}, [1, 2]):
        with pytest.raises(ValueError, match="meta"):
            write_json(tmp_path / "r.json", bad)
    assert not os.listdir(tmp_path)
    assert check_envelope({"meta": {}, "records": [], "attractors": []})


def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path):
    path = tmp_path / "r.json"
    write_json(path, envelope({"run": 1}, []))
    with pytest.raises(TypeError, match="object"):
        write_json(path, envelope({"run": 2}, [object()]))
    with pytest.raises(ZeroDivisionError):
        write_csv(tmp_path / "r.csv", ({"a": 1 / 0} for _ in range(1)), ["a"])
    assert json.loads(path.read_text())["meta"] == {"run": 1}
    assert sorted(os.listdir(tmp_path)) == ["r.json"]


def test_csv_has_the_declared_columns_and_loads_back_typed(tmp_path):
    rows = [{"value": 0.1, "n": 3, "class": "P2", "ok": True, "ic": [0.0, -1.5],
             "missing": None, "nan": math.nan, "text": "quasi-periodic, 2 curves",
             "extra": "not a column"},
            {"value": 1e-300, "n": -7, "class": "chaos", "ok": False, "ic": [2.5, 1e20],
             "nan": np.float64(np.inf), "text": "no impact"}]
    columns = ("value", "n", "class", "ok", "ic", "missing", "nan", "text")
    path = write_csv(tmp_path / "r.csv", rows, columns)
    with open(path) as f:
        assert f.readline().strip() == ",".join(columns)
    got = load(path)
    assert got["meta"]["columns"] == list(columns)
    assert got["records"] == [
        {"value": 0.1, "n": 3, "class": "P2", "ok": True, "ic": [0.0, -1.5], "missing": None,
         "nan": None, "text": "quasi-periodic, 2 curves"},
        {"value": 1e-300, "n": -7, "class": "chaos", "ok": False, "ic": [2.5, 1e20],
         "missing": None, "nan": None, "text": "no impact"}]


def test_load_reads_envelopes_and_wraps_older_files(tmp_path):
    new = tmp_path / "new.json"
    write_json(new, envelope({"study": "sweep"}, [{"x": 1}], attractors=[{"id": 0}]))
    assert load(new) == {"meta": {"study": "sweep"}, "records": [{"x": 1}],
                         "attractors": [{"id": 0}]}
    old_spots = tmp_path / "spots.json"          # before the envelope: no meta, no records
    old_spots.write_text('{"load": "light", "spots": {"0.11": {"runs": []}}}')
    assert load(old_spots) == {"meta": {"load": "light", "spots": {"0.11": {"runs": []}}},
                               "records": []}
    old_sweep = tmp_path / "sweep.json"           # bare NaN, as the package wrote before
    old_sweep.write_text('{"records": [{"lyapunov": NaN}]}')
    got = load(old_sweep)
    assert got["meta"] == {} and math.isnan(got["records"][0]["lyapunov"])
    listed = tmp_path / "list.json"
    listed.write_text("[1, 2]")
    assert load(listed)["records"] == [1, 2]


def test_study_meta_names_the_fmu_by_its_checksum(tmp_path):
    import hashlib

    from gearpair import __version__

    fmu = tmp_path / "M.fmu"
    fmu.write_bytes(b"not really an FMU")
    meta = study_meta("sweep", fmu, {"xi": 0.1}, n_values=3)
    assert meta["fmu_sha256"] == hashlib.sha256(b"not really an FMU").hexdigest()
    assert meta["fmu"] == str(fmu) and meta["params"] == {"xi": 0.1} and meta["n_values"] == 3
    assert meta["package_version"] == __version__ and meta["created"].endswith("Z")
    assert study_meta("x", None, {})["fmu_sha256"] is None

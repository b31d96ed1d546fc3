"""The command line end to end: small sweeps, a point and a small reproduce run."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PNG = b"\x89PNG\r\n\x1a\n"


def gearpair(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "scripts"))
    p = subprocess.run([sys.executable, "-m", "gearpair", *args], cwd=cwd or ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == PNG and os.path.getsize(path) > 10_000


def test_sweep_writes_json_and_png(tmp_path, fmu_path):
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    text = gearpair("sweep", "--fmu", str(fmu_path), "--load", "heavy", "--n", "6",
                    "--range", "0.02", "0.2", "--transient", "500", "--keep", "64",
                    "--workers", "2", "--no-progress", "-o", str(out), "--png", str(png))
    assert "6 records" in text
    data = json.loads(out.read_text())
    recs = data["records"]
    assert len(recs) == 6 and data["meta"]["mode"] == "fixed"
    for r in recs:
        assert {"xi", "class", "lyapunov", "poincare", "mode", "initial_condition"} <= set(r)
        assert r["initial_condition"] == [0.0, 0.0]
        assert len(r["poincare"]) == 64 and all(len(p) == 2 for p in r["poincare"])
    assert recs[-1]["class"] == "P1"
    assert is_png(png)


def test_sweep_other_parameter_continuation(tmp_path, fmu_path):
    out = tmp_path / "fh.json"
    gearpair("sweep", "--fmu", str(fmu_path), "--param", "Fh", "--xi", "0.16", "--range",
             "0.1", "0.3", "--n", "5", "--mode", "updown", "--transient", "500", "--keep", "64",
             "--transient-cont", "200", "--no-progress", "-o", str(out))
    recs = json.loads(out.read_text())["records"]
    assert sorted({r["mode"] for r in recs}) == ["down", "up"] and len(recs) == 10
    assert all(r["param"] == "Fh" and r["params"]["xi"] == 0.16 for r in recs)


def test_point_writes_four_panels(tmp_path, fmu_path):
    png, out = tmp_path / "p.png", tmp_path / "p.json"
    text = gearpair("point", "--fmu", str(fmu_path), "--load", "heavy", "--xi", "0.032",
                    "--transient", "2000", "--png", str(png), "-o", str(out))
    assert "P3" in text
    assert is_png(png)
    d = json.loads(out.read_text())
    assert d["class"] == "P3" and len(d["spectrum"]["amplitude"]) > 100


def test_reproduce_small(tmp_path, fmu_path):
    """The whole pipeline on a coarse grid (the real run uses >= 400 values)."""
    out = tmp_path / "results"
    gearpair("reproduce", "--fmu", str(fmu_path), "--out", str(out), "--n", "9",
             "--n-extra", "3", "--transient", "600", "--keep", "128", "--no-progress")
    for load in ("light", "heavy"):
        d = json.loads((out / f"sweep-{load}.json").read_text())
        assert len(d["records"]) == 9
        assert {r["mode"] for r in d["records"]} == {"fixed"}
        assert is_png(out / f"bifurcation-{load}.png")
        assert is_png(out / f"bifurcation-{load}-continuation.png")
    for name in ("point-light-xi0.113.png", "point-heavy-xi0.032.png"):
        assert is_png(out / name)
    md = (out / "REPRODUCTION.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and "**" in ln]
    assert len(rows) == 22
    assert "check failed" not in md
    assert all(any(v in r for v in ("**reproduced**", "**partly**", "**not reproduced**"))
               for r in rows)
    # the report regenerates from the data alone
    text = gearpair("report", "--out", str(out))
    assert text.count("\n") == 22


def test_missing_fmu_is_a_clear_error(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "scripts"))
    p = subprocess.run([sys.executable, "-m", "gearpair", "point", "--fmu",
                        str(tmp_path / "none.fmu"), "--xi", "0.1"], env=env,
                       capture_output=True, text=True)
    assert p.returncode == 2 and "build-fmu" in p.stderr

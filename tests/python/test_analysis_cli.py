"""The command line end to end: small sweeps, a point and a small reproduce run."""
import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PNG = b"\x89PNG\r\n\x1a\n"
ENSEMBLE = os.path.join(ROOT, "target", "fmu", "fmi3", "GearPairEnsemble.fmu")
sys.path.insert(0, os.path.join(ROOT, "scripts"))


def gearpair(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "scripts"))
    p = subprocess.run([sys.executable, "-m", "gearpair", *args], cwd=cwd or ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == PNG and os.path.getsize(path) > 10_000


def _refuse(name):
    raise ValueError(f"not strict JSON: {name}")


def strict_envelope(path, study, fmu):
    """The file parsed by a strict JSON parser (no NaN/Infinity), checked to be an envelope
    whose meta names the study, the command, the FMU and its SHA-256 and the package version."""
    import hashlib

    from gearpair import __version__

    with open(path) as f:
        data = json.loads(f.read(), parse_constant=_refuse)
    meta = data["meta"]
    assert isinstance(data["records"], list)
    assert meta["study"] == study and meta["package_version"] == __version__
    assert meta["command"].startswith("python -m gearpair") and isinstance(meta["params"], dict)
    with open(fmu, "rb") as f:
        assert meta["fmu_sha256"] == hashlib.sha256(f.read()).hexdigest()
    return data


def csv_matches_records(path, data, key):
    """The CSV loads back (gearpair.output.load) with one row per record, values equal."""
    from gearpair.output import load

    rows = load(path)["records"]
    assert len(rows) == len(data["records"])
    assert [r[key] for r in rows] == [r[key] for r in data["records"]]


@pytest.mark.parametrize("fmu", ["ensemble", "single"])
def test_sweep_writes_json_and_png(tmp_path, fmu_path, fmu):
    fmu_path = ENSEMBLE if fmu == "ensemble" else fmu_path
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    text = gearpair("sweep", "--fmu", str(fmu_path), "--load", "heavy", "--n", "6",
                    "--range", "0.02", "0.2", "--transient", "500", "--keep", "64",
                    "--workers", "2", "--no-progress", "-o", str(out), "--png", str(png))
    assert "6 records" in text
    data = strict_envelope(out, "sweep", fmu_path)
    recs = data["records"]
    assert len(recs) == 6 and data["meta"]["mode"] == "fixed"
    for r in recs:
        assert {"xi", "class", "lyapunov", "poincare", "mode", "initial_condition"} <= set(r)
        assert r["initial_condition"] == [0.0, 0.0]
        assert len(r["poincare"]) == 64 and all(len(p) == 2 for p in r["poincare"])
    assert recs[-1]["class"] == "P1"
    assert is_png(png)


def test_sweep_other_parameter_continuation(tmp_path):
    out = tmp_path / "fh.json"
    gearpair("sweep", "--fmu", ENSEMBLE, "--param", "Fh", "--xi", "0.16", "--range",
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
    d = strict_envelope(out, "point", fmu_path)
    assert len(d["records"]) == 1 and d["meta"]["initial_condition"] == [0.0, 0.0]
    assert d["records"][0]["class"] == "P3" and len(d["records"][0]["spectrum"]["amplitude"]) > 100


#: a coarse grid (the real run uses >= 400 values), every study of the real run
SMALL = ("--n", "9", "--n-extra", "3", "--transient", "600", "--keep", "128", "--no-progress")


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory, fmu_path):
    """The small reproduction on the ensemble FMU (the default) and on the single FMI 2.0
    GearPair FMU: their results directories."""
    out = {}
    for name, fmu in (("ensemble", ENSEMBLE), ("single", str(fmu_path))):
        out[name] = tmp_path_factory.mktemp(f"reproduce-{name}") / "results"
        gearpair("reproduce", "--fmu", fmu, "--out", str(out[name]), *SMALL)
    return out


def test_the_reproduction_on_the_ensemble_has_the_single_fmus_classes_and_verdicts(
        reproduced):
    """Every class of every study (both sweeps, continuation, initial conditions, phases, the
    short-transient sweep, the spot points and all their evidence runs) and every verdict of
    the report are those of the run on the single GearPair FMU (scripts/bench/ensemble_bench.py
    compares the full-size reproduction the same way)."""
    from collections import Counter

    from gearpair.compare import classes, differences, verdicts

    per_file = Counter(key.split("[")[0] for key in classes(reproduced["ensemble"]))
    loads = ("light", "heavy")
    assert set(per_file) == {f"sweep-{load}{study}.json" for load in loads for study in
                             ("", "-short", "-phases", "-ics", "-continuation")} | {
                                 f"spots-{load}.json" for load in loads}
    for load in loads:   # one class per value of --n 9; the continuation up and down
        assert per_file[f"sweep-{load}.json"] == per_file[f"sweep-{load}-short.json"] == 9
        assert per_file[f"sweep-{load}-continuation.json"] == 18
    assert sum(per_file.values()) == 479   # this grid's count (the spot points' evidence runs)
    assert len(verdicts(reproduced["ensemble"])) == 22
    assert differences(reproduced["ensemble"], reproduced["single"]) == []


def test_reproduce_small(reproduced):
    """The whole pipeline on a coarse grid, on the ensemble FMU."""
    out, fmu_path = reproduced["ensemble"], ENSEMBLE
    studies = {"run-info.json": "reproduce", "spots-light.json": "reproduce: spot points",
               "spots-heavy.json": "reproduce: spot points"}
    for name in sorted(os.listdir(out)):
        if name.endswith(".json"):
            strict_envelope(out / name, studies.get(name, "sweep"), fmu_path)
    for load in ("light", "heavy"):
        d = json.loads((out / f"sweep-{load}.json").read_text())
        csv_matches_records(out / f"sweep-{load}.csv", d, "lyapunov")
        assert len(d["records"]) == 9
        assert {r["mode"] for r in d["records"]} == {"fixed"}
        # the initial-condition sweep's points from (0, 0) are the paper sweep's (taken from
        # it, not run again: every xi of --n-extra 3 is one of --n 9), marked mode "ics"
        ics = json.loads((out / f"sweep-{load}-ics.json").read_text())["records"]
        paper = {r["value"]: r for r in d["records"]}
        shared = [r for r in ics if r["initial_condition"] == [0.0, 0.0]]
        assert len(ics) == 3 * 9 and len(shared) == 3
        assert {r["mode"] for r in ics} == {"ics"}
        own = ("mode", "poincare", "poincare_stored")
        for r in shared:
            q = paper[r["value"]]
            assert {k: v for k, v in r.items() if k not in own} == \
                {k: v for k, v in q.items() if k not in own}
            assert r["poincare"] == q["poincare"][-len(r["poincare"]):]
        assert is_png(out / f"bifurcation-{load}.png")
        assert is_png(out / f"bifurcation-{load}-continuation.png")
        rows = (out / f"sweep-{load}.csv").read_text().splitlines()
        assert len(rows) == 10 and rows[0].startswith("mode,param,value")
    for name in ("point-light-xi0.113.png", "point-heavy-xi0.032.png"):
        assert is_png(out / name)
    md = (out / "REPRODUCTION.md").read_text()
    glance = md.split("## Claims at a glance")[1].split("##")[0]
    rows = [ln for ln in glance.splitlines() if ln.startswith("| ") and "**" in ln]
    assert len(rows) == 22
    assert "check failed" not in md and "no data" not in glance
    assert all(any(v in r for v in ("**reproduced**", "**partly", "**not reproduced**"))
               for r in rows)
    # the main figures are embedded next to the paper's figure numbers, details collapsed
    for fig, name in ((3, "bifurcation-light.png"), (8, "bifurcation-heavy-zoom.png"),
                      (11, "point-heavy-xi0.032.png")):
        assert f"Fig. {fig}" in md and f'src="{name}"' in md and is_png(out / name)
    assert md.count("<details>") >= 4
    # the table's default entry for a spot point is the figure's run
    spots = {r["xi"]: r for r in json.loads((out / "spots-heavy.json").read_text())["records"]}
    spots = spots[0.032]
    default = [r for r in spots["runs"] if r["tag"] == "default"]
    assert len(default) == 1 and default[0]["keep"] == 1024
    # the report regenerates from the data alone, and the files give the report that the
    # reproduction wrote from what it kept of them (reproduce._Writer.json)
    text = gearpair("report", "--out", str(out))
    assert text.count("\n") == 22
    assert (out / "REPRODUCTION.md").read_text() == md


def gearpair_fails(*args):
    """Run a command that must fail on bad input: exit code 2, one line on stderr, no
    traceback, nothing computed. Returns the message."""
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "scripts"))
    p = subprocess.run([sys.executable, "-m", "gearpair", *args], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert "Traceback" not in p.stderr and "BrokenProcessPool" not in p.stderr
    return lines[0]


def test_missing_fmu_is_a_clear_error(tmp_path):
    msg = gearpair_fails("point", "--fmu", str(tmp_path / "none.fmu"), "--xi", "0.1")
    assert "build-fmu" in msg


@pytest.mark.parametrize("args,expected", [
    # the FMU's own range checks, through the fmi2 logger callback
    (["point", "--xi", "-0.1"], "xi = -0.1 is below its minimum 0"),
    (["map", "--x", "xi", "--x-range", "-0.05", "0.1", "--nx", "2", "--ny", "2"],
     "xi = -0.05 is below its minimum 0"),
    (["sweep", "--steps", "0", "--n", "3"], "stepsPerPeriod = 0 is below its minimum 1"),
    (["response", "--set", "stepsPerPeriod=0"], "stepsPerPeriod = 0 is below its minimum 1"),
    (["basins", "--set", "eps=1.5"], "eps = 1.5 is above its maximum 0.999"),
    # names and types checked against the model description
    (["sweep", "--set", "zeta=0.1"], "unknown parameter 'zeta'"),
    (["point", "--xi", "0.1", "--set", "locateContacts=maybe"], "must be true or false"),
    (["map", "--set", "stepsPerPeriod=2.5"], "must be an integer"),
    (["point", "--xi", "0.1", "--set", "xi"], "is not name=value"),
    # options
    (["sweep", "--param", "Fh", "--n", "3"], "--range LO HI is required"),
    (["sweep", "--range", "0.1"], "expected 2 arguments"),
    (["response", "--range", "2.0", "1.0"], "needs LO < HI"),
    (["sweep", "--n", "0"], "0 is below the minimum 1"),
    (["basins", "--grid", "0"], "0 is below the minimum 1"),
    (["point", "--xi", "0.1", "--ic", "1,2,3"], "malformed --ic"),
    (["sweep", "--mode", "ics", "--ic", "grid:0:1:x:0:1:2"], "malformed --ic"),
    (["response", "--ic", "0,0;1,1"], "one initial condition"),
    (["response", "--samples", "7"], "must divide stepsPerPeriod"),
    (["map", "--x", "omega", "--y", "omega"], "must be different"),
    (["report", "--out", "/nonexistent/results"], "no results directory"),
    ([], "required: SUBCOMMAND"),
])
def test_bad_input_is_a_one_line_error(args, expected, capsys):
    """In-process (fast): the same main() as the command; exit code 2 and one stderr line."""
    from gearpair.cli import main

    assert main(args) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and not out, err
    assert expected in lines[0] and lines[0].startswith("gearpair")


def test_bad_input_through_the_command_and_worker_processes():
    """The same as a separate process, with the work going to 2 worker processes."""
    msg = gearpair_fails("sweep", "--range", "-0.1", "0.2", "--n", "3", "--workers", "2")
    assert "xi = -0.1 is below its minimum 0" in msg


#: every subcommand the issue tracker promises (issue 20: "every one listed in gearpair --help";
#: curves: issue 19)
SUBCOMMANDS = {"sweep", "point", "response", "basins", "map", "orbits", "curves", "reproduce",
               "report", "drivetrain", "cross-check"}


def test_help_is_plain_text_with_defaults():
    for cmd in ([], ["sweep"], ["response"], ["basins"], ["map"], ["orbits"]):
        out = gearpair(*cmd, "--help")
        assert "\x1b[" not in out and "usage: gearpair" in out
        if cmd:
            assert "(default: " in out and "(default: None)" not in out
    assert "(default: 171)" in gearpair("response", "--help")


def test_help_lists_every_subcommand_with_its_line():
    """``gearpair --help`` names each subcommand in its summary, with a line of help; each one's
    own --help works, and so does each drivetrain command's."""
    out = gearpair("--help")
    summary = out.split("subcommands")[1].split("examples:")[0]
    listed = {line.split()[0] for line in summary.splitlines()
              if line.startswith("    ") and not line.startswith("     ")}
    assert listed == SUBCOMMANDS, listed
    for name in SUBCOMMANDS:
        assert f"usage: gearpair {name}" in gearpair(name, "--help")
    for name in ("run", "example", "compare", "early-return", "startup"):
        assert f"usage: gearpair drivetrain {name}" in gearpair("drivetrain", name, "--help")


@pytest.mark.parametrize("fmu", ["ensemble", "single"])
def test_response_basins_and_map_write_json_csv_png(tmp_path, fmu_path, fmu):
    fmu_path = ENSEMBLE if fmu == "ensemble" else fmu_path
    f = str(fmu_path)
    text = gearpair("response", "--fmu", f, "--load", "heavy", "--range", "0.8", "1.2", "--n",
                    "3", "--transient", "500", "--transient-cont", "100", "--keep", "32",
                    "--workers", "1", "--no-progress", "-o", str(tmp_path / "r"))
    assert "omega = 1, up:" in text and "omega = 1, down:" in text
    text += gearpair("basins", "--fmu", f, "--load", "heavy", "--grid", "3", "--max-periods",
                     "1000", "--workers", "1", "--no-progress", "-o", str(tmp_path / "b"))
    assert "A1: P" in text
    text += gearpair("map", "--fmu", f, "--load", "light", "--x", "xi", "--y", "Fh", "--nx", "2",
                     "--ny", "2", "--transient", "200", "--keep", "32", "--workers", "1",
                     "--no-progress", "-o", str(tmp_path / "m"))
    for prefix, n, study in (("r", 6, "response"), ("b", 9, "basins"), ("m", 4, "map")):
        d = strict_envelope(tmp_path / f"{prefix}.json", study, fmu_path)
        assert len(d["records"]) == n and d["meta"]["params"]
        rows = (tmp_path / f"{prefix}.csv").read_text().splitlines()
        assert len(rows) == n + 1 and "class" in rows[0]
        csv_matches_records(tmp_path / f"{prefix}.csv", d, "class")
        assert is_png(tmp_path / f"{prefix}.png")


def test_the_package_runs_without_the_test_set():
    """The runtime set (requirements.txt) has no scipy or pytest: the package must not need
    them. They are blocked in a fresh interpreter that imports every module and classifies."""
    code = ("import sys; sys.modules['scipy'] = None; sys.modules['pytest'] = None\n"
            "import numpy as np\n"
            "from gearpair import (basins, classify, cli, compare, continuation, cross_check,"
            " driver, ensemble, figures, lockstep, maps, orbits, output, parallel, point,"
            " report, reproduce, response, shooting, stages, sweep)\n"
            "cli.build_parser()   # imports every subcommand's module, drivetrain's too\n"
            "th = 2 * np.pi * 0.618034 * np.arange(256)\n"
            "c = classify.classify(np.c_[np.cos(th), np.sin(th)], 0.0, 1e-3)\n"
            "assert c.cls == 'quasi-periodic' and c.curves == 1 and c.clusters == 1\n"
            "print('ok')\n")
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "scripts"))
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stdout + p.stderr

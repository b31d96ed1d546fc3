"""The FMI Cross-Check tree (``gearpair cross-check``): the layout an exporting tool submits,
for every FMU built and every interface it declares, checked with fmpy's own cross-check
validation (``fmpy.cross_check.validate_vendor_repo``), and the two interfaces' references
against each other with fmpy's comparison of a result with a reference."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu
from fmpy.util import read_ref_opt_file

from conftest import FMU_PATH, ROOT

#: the FMUs under test: the FMI 2.0 ones next to GearPair.fmu, the FMI 3.0 ones in its fmi3/
FMU_DIR = Path(os.environ.get("GEARPAIR_FMU_DIR") or FMU_PATH.parent)
INTERFACES = {"cs": "coSimulation", "me": "modelExchange"}


def built_fmus() -> list[Path]:
    fmus = sorted(FMU_DIR.glob("*.fmu")) + sorted((FMU_DIR / "fmi3").glob("*.fmu"))
    if not fmus:
        pytest.fail(f"no FMUs in {FMU_DIR}; build them with ./scripts/build-fmu", pytrace=False)
    return fmus


def cross_check(out: Path, fmu_dir: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "scripts"))
    return subprocess.run([sys.executable, "-m", "gearpair", "cross-check", "--out", str(out),
                           "--fmu-dir", str(fmu_dir), "--no-progress"], env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cross-check")
    proc = cross_check(out, FMU_DIR)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert ": 0 problems" in proc.stdout
    return out


def model_dirs(tree: Path) -> list[Path]:
    return sorted(p for p in (tree / "fmus").glob("*/*/*/*/*/*") if p.is_dir())


def test_fmpy_finds_no_problem_in_the_tree(tree: Path) -> None:
    """fmpy's validate_vendor_repo over the whole tree: zero problems. It checks the FMI 1.0 and
    2.0 directories only (it skips others), so each FMI 3.0 directory also goes through its
    per-directory check, validate_test_fmu."""
    count, results, problems = validate_repo(str(tree))
    assert problems == [] and results == 0
    assert count == len(model_dirs(tree))
    fmi3 = [d for d in model_dirs(tree) if d.parts[-6] == "3.0"]
    assert fmi3
    for d in fmi3:
        assert validate_test_fmu(str(d)) == [], d


def test_every_fmu_and_interface_has_its_directory_with_every_file(tree: Path) -> None:
    expected = set()
    for fmu in built_fmus():
        md = read_model_description(str(fmu), validate=False)
        tool = "-".join(md.generationTool.split()[:-1])
        version = md.generationTool.split()[-1]
        # the rules' CSV holds scalar signals: GearPairEnsemble's array inputs are held at
        # their start values and need no _in.csv
        has_inputs = any(v.causality == "input" and not v.dimensions for v in md.modelVariables)
        for interface, attribute in INTERFACES.items():
            if getattr(md, attribute) is None:
                continue
            d = tree / "fmus" / md.fmiVersion / interface / "linux64" / tool / version / fmu.stem
            expected.add(d)
            assert (d / f"{fmu.stem}.fmu").read_bytes() == fmu.read_bytes()
            for suffix in ("_ref.csv", "_ref.opt"):
                assert (d / f"{fmu.stem}{suffix}").stat().st_size > 0
            assert (d / f"{fmu.stem}_in.csv").is_file() == has_inputs
            readme = (d / "ReadMe.md").read_text()
            assert fmu.stem in readme and md.fmiVersion in readme
    assert set(model_dirs(tree)) == expected
    # both FMI versions and both interfaces of every model are there
    assert {d.parts[-6] for d in expected} == {"2.0", "3.0"}
    assert {d.parts[-5] for d in expected} == {"cs", "me"}


def test_references_cover_the_options_and_the_outputs(tree: Path) -> None:
    """Each reference starts at StartTime, ends at StopTime, records every scalar output of the
    model, and its inputs table starts and ends there too (the rules' 9.1.4)."""
    for d in model_dirs(tree):
        model = d.name
        opt = read_ref_opt_file(str(d / f"{model}_ref.opt"))
        ref = np.genfromtxt(d / f"{model}_ref.csv", delimiter=",", names=True, deletechars="")
        assert ref["time"][0] == opt["StartTime"] and ref["time"][-1] == pytest.approx(
            opt["StopTime"], rel=1e-12)
        assert 200 <= len(ref) <= 1001
        md = read_model_description(str(d / f"{model}.fmu"), validate=False)
        outputs = [v.name for v in md.modelVariables if v.causality == "output"
                   and not v.dimensions]
        assert sorted(ref.dtype.names[1:]) == sorted(outputs)
        assert np.all(np.isfinite(np.array(ref.tolist(), dtype=float)))
        inputs = d / f"{model}_in.csv"
        if inputs.is_file():
            table = np.genfromtxt(inputs, delimiter=",", names=True, deletechars="")
            assert table["time"][0] == opt["StartTime"]
            assert table["time"][-1] == pytest.approx(opt["StopTime"], rel=1e-12)


def test_co_simulation_and_model_exchange_references_agree(tree: Path) -> None:
    """The FMU's own Co-Simulation solver and CVode on its Model Exchange equations give the
    same continuous outputs within the cross-check's epsilon band (fmpy's validate_result, both
    ways), for every model and FMI version: what an importer of either interface is held to."""
    compared = 0
    for cs in (d for d in model_dirs(tree) if d.parts[-5] == "cs"):
        me = Path(*cs.parts[:-5], "me", *cs.parts[-4:])
        if not me.is_dir():
            continue
        model = cs.name
        md = read_model_description(str(cs / f"{model}.fmu"), validate=False)
        continuous = ["time"] + [v.name for v in md.modelVariables if v.causality == "output"
                                 and v.variability == "continuous" and not v.dimensions]
        opt = read_ref_opt_file(str(cs / f"{model}_ref.opt"))
        a, b = (np.genfromtxt(x / f"{model}_ref.csv", delimiter=",", names=True,
                              deletechars="")[continuous] for x in (cs, me))
        assert validate_result(a, b, opt["StartTime"], opt["StopTime"]) is None, cs
        assert validate_result(b, a, opt["StartTime"], opt["StopTime"]) is None, cs
        compared += 1
    assert compared == len(model_dirs(tree)) // 2


def test_the_tree_follows_the_fmus_found(tmp_path: Path) -> None:
    """No list of models: a build directory with other FMUs gives a tree of just those (here one
    FMI 2.0 FMU and an FMI 3.0 one under a name the package has never heard of, whose inputs
    are then held at their start values)."""
    src = tmp_path / "fmus-in"
    (src / "fmi3").mkdir(parents=True)
    shutil.copy(FMU_DIR / "Shaft.fmu", src / "Shaft.fmu")
    shutil.copy(FMU_DIR / "fmi3" / "Load.fmu", src / "fmi3" / "Flywheel.fmu")
    out = tmp_path / "tree"
    proc = cross_check(out, src)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "wrote 4 model directories" in proc.stdout and ": 0 problems" in proc.stdout
    assert sorted((d.parts[-6], d.parts[-5], d.name) for d in model_dirs(out)) == [
        ("2.0", "cs", "Shaft"), ("2.0", "me", "Shaft"), ("3.0", "cs", "Flywheel"),
        ("3.0", "me", "Flywheel")]
    readme = (model_dirs(out)[-1] / "ReadMe.md").read_text()
    assert "driveTorque held at its start value 0" in readme
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = cross_check(tmp_path / "none", empty)
    assert proc.returncode == 2 and "no FMUs in" in proc.stderr
    assert proc.stderr.count("\n") == 1

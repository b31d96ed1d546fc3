"""A hostile or buggy importer through ctypes, on the packed FMUs (issue "Trust the boundary").

Each test is a reproducer that the FMUs before the redesign got wrong (run them against another
build with GEARPAIR_FMU=<dir>/GearPair.fmu): a step of minutes accepted, an infinite output
returned with fmi2OK, an unstable sub-step accepted, a communication point 0.5 off accepted at
t = 1e9, a step that never moves time, a partly written array from a refused fmi2GetReal, the
standard category logAll refused, a freed FMU-state or instance handle accepted again, two threads
crashing the process. Scenarios that could hang or crash the interpreter run in a child process;
its timeout only guards the test suite against a hang (the assertion is the status returned).
The same cases are also tested in Rust (tests/hostile.rs), and under valgrind
(tests/c/memcheck_driver.c: a logger freeing its instance during the call).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from test_fmu_misuse_ctypes import Fmu, fmi2String, ints, load_library, reals, vrs

from conftest import FMU_PATH, require_fmu

HERE = Path(__file__).resolve().parent
XI, EPS, OMEGA, STEPS, X, V = 1, 2, 6, 8, 12, 13
T = 2 * math.pi


def _fmu(tmp_path: Path, name: str = "GearPair"):
    """The library and GUID of a packed FMU."""
    path = FMU_PATH.parent / f"{name}.fmu"
    require_fmu()
    md = read_model_description(str(path))
    unzipdir = Path(extract(str(path), unzipdir=str(tmp_path / name)))
    lib = load_library(unzipdir / "binaries" / "linux64" / f"{name}.so")
    return lib, md.guid.encode(), md


def _initialized(lib, guid, *, start: float = 0.0, stop: float | None = None,
                 reals_init: dict[int, float] | None = None,
                 ints_init: dict[int, int] | None = None) -> tuple[Fmu, int]:
    """An instance out of initialization; the status of fmi2ExitInitializationMode."""
    fmu = Fmu(lib, guid)
    fmu.ok("fmi2SetupExperiment", 0, 0.0, start, int(stop is not None), stop or 0.0)
    fmu.ok("fmi2EnterInitializationMode")
    for vr, value in (reals_init or {}).items():
        assert fmu.set_real(vr, value) == 0
    for vr, value in (ints_init or {}).items():
        assert lib.fmi2SetInteger(fmu.c, vrs(vr), 1, ints(value)) == 0
    return fmu, lib.fmi2ExitInitializationMode(fmu.c)


def _last_error(fmu: Fmu) -> str:
    errors = [m for s, _, m in fmu.log if s >= 3]
    return errors[-1] if errors else ""


def _in_child(tmp_path: Path, body: str, timeout: float = 120.0) -> dict:
    """Run `body` (Python, with `lib`, `guid`, `vrs`, `reals`, `ints` and `Fmu` defined) in a
    child process; it prints a JSON result. A crash or hang is a result too."""
    script = textwrap.dedent(f"""
        import json, sys, math, threading
        sys.path.insert(0, {str(HERE)!r})
        from pathlib import Path
        from fmpy import extract, read_model_description
        from test_fmu_misuse_ctypes import Fmu, load_library, vrs, reals, ints
        path = {str(FMU_PATH)!r}
        md = read_model_description(path)
        unzipdir = Path(extract(path, unzipdir={str(tmp_path / 'child')!r}))
        lib = load_library(unzipdir / 'binaries' / 'linux64' / 'GearPair.so')
        guid = md.guid.encode()
    """) + textwrap.dedent(body)
    try:
        run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"outcome": "hang"}
    if run.returncode != 0:
        return {"outcome": "crash", "code": run.returncode, "stderr": run.stderr[-2000:]}
    return json.loads(run.stdout.strip().splitlines()[-1])


# ---- bounded work ------------------------------------------------------------------------------

def test_a_step_of_hours_is_refused_at_once(tmp_path: Path) -> None:
    """omega = 1e6, stepsPerPeriod = 100000, a step of 2 pi: 1e11 sub-steps (about 1.5 h) were
    accepted; a step of 1e9 at the defaults (about 30 min) too. Both are refused now, naming the
    longest allowed step."""
    result = _in_child(tmp_path, """
        out = {}
        f = Fmu(lib, guid)
        f.ok('fmi2EnterInitializationMode')
        assert f.set_real(6, 1e6) == 0
        assert lib.fmi2SetInteger(f.c, vrs(8), 1, ints(100000)) == 0
        f.ok('fmi2ExitInitializationMode')
        out['fast'] = lib.fmi2DoStep(f.c, 0.0, 2 * math.pi, 1)
        out['fast_message'] = f.log[-1][2] if f.log else ''
        g = Fmu(lib, guid)
        g.ok('fmi2EnterInitializationMode'); g.ok('fmi2ExitInitializationMode')
        out['long'] = lib.fmi2DoStep(g.c, 0.0, 1e9, 1)
        out['outcome'] = 'returned'
        print(json.dumps(out))
    """, timeout=60)
    assert result["outcome"] == "returned", result
    assert result["fast"] == 3 and result["long"] == 3
    assert "take steps of at most" in result["fast_message"]


# ---- finite outputs and stable sub-steps -------------------------------------------------------

def test_motor_refuses_a_stall_torque_that_overflows(tmp_path: Path) -> None:
    """Motor with stallTorque = 1e308 returned torque = -inf with fmi2OK at speed 1e12: the value
    is refused now (and a torque could not overflow within the limits)."""
    lib, guid, md = _fmu(tmp_path, "Motor")
    fmu = Fmu(lib, guid)
    status = fmu.set_real(1, 1e308)
    assert status == 3 and "stallTorque" in _last_error(fmu)


@pytest.mark.parametrize("reals_init, steps, words", [
    ({}, 1, "use stepsPerPeriod >= 3"),
    ({OMEGA: 2e-5}, 200, "no stepsPerPeriod up to 100000 is stable"),
    ({XI: 1e6}, 200, "no stepsPerPeriod up to 100000 is stable"),
], ids=["stepsPerPeriod-1", "omega-2e-5", "xi-1e6"])
def test_unstable_sub_steps_are_refused(tmp_path: Path, reals_init, steps, words) -> None:
    """Values for which RK4 is unstable were accepted (a mesh force of 1e145 with fmi2OK): now
    fmi2ExitInitializationMode refuses them, with the limit and a value that works."""
    lib, guid, _ = _fmu(tmp_path)
    fmu, status = _initialized(lib, guid, reals_init=reals_init, ints_init={STEPS: steps})
    assert status == 3
    assert words in _last_error(fmu) and "RK4 is stable up to" in _last_error(fmu)


def test_torsional_refuses_a_step_size_near_the_mesh_period(tmp_path: Path) -> None:
    """GearPairTorsional with stepSize 4e-4 s (backlash 0, ch 0: the mesh force reached 1e145
    with fmi2OK): refused, with the largest stable step."""
    lib, guid, md = _fmu(tmp_path, "GearPairTorsional")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = Fmu(lib, guid)
    fmu.ok("fmi2EnterInitializationMode")
    for name, value in [("backlash", 0.0), ("ch", 0.0), ("stepSize", 4e-4), ("omega1", 100.0)]:
        assert fmu.set_real(vr[name], value) == 0
    assert lib.fmi2ExitInitializationMode(fmu.c) == 3
    assert "use stepSize <=" in _last_error(fmu)


def test_an_overflowing_step_is_undone(tmp_path: Path) -> None:
    """Undamped parametric resonance (stiffness pumped at twice the natural frequency): the
    step that overflows is refused and undone; the instance goes on."""
    lib, guid, _ = _fmu(tmp_path)
    fmu, status = _initialized(lib, guid, reals_init={XI: 0.0, EPS: 0.999, OMEGA: 2.0, X: 1.0})
    assert status == 0
    before = fmu.real(X)
    assert lib.fmi2DoStep(fmu.c, 0.0, 1000 * math.pi, 1) == 3
    assert "undone" in _last_error(fmu)
    assert fmu.real(X) == before and fmu.time() == 0.0
    assert lib.fmi2DoStep(fmu.c, 0.0, 10 * math.pi, 1) == 0


# ---- time ---------------------------------------------------------------------------------------

def test_time_checks_follow_the_sub_step(tmp_path: Path) -> None:
    """At t = 1e9 a communication point 0.5 off was accepted; with start time 1e300 steps
    returned fmi2OK and time never moved; the stop time 100 could be exceeded by 1e-5."""
    lib, guid, _ = _fmu(tmp_path)
    far, status = _initialized(lib, guid, start=1e9)
    assert status == 0
    assert lib.fmi2DoStep(far.c, 1e9 + 0.5, 1.0, 1) == 3
    assert "does not match the instance time" in _last_error(far)
    endless, status = _initialized(lib, guid, start=1e300)
    assert status == 3 and "cannot resolve the sub-step" in _last_error(endless)
    stop, status = _initialized(lib, guid, stop=100.0)
    assert status == 0
    assert lib.fmi2DoStep(stop.c, 0.0, 100.0 * (1 + 1e-7), 1) == 3
    assert "after stopTime" in _last_error(stop)


# ---- smaller items ------------------------------------------------------------------------------

def test_a_refused_get_writes_nothing(tmp_path: Path) -> None:
    """fmi2GetReal with one unknown reference among good ones wrote the good ones first."""
    lib, guid, _ = _fmu(tmp_path)
    fmu, _ = _initialized(lib, guid)
    out = reals(-7.0, -7.0, -7.0)
    assert lib.fmi2GetReal(fmu.c, vrs(XI, 9999, X), 3, out) == 3
    assert list(out) == [-7.0, -7.0, -7.0]


def test_standard_log_categories_are_accepted(tmp_path: Path) -> None:
    """logAll and the other standard categories were refused as unknown."""
    lib, guid, md = _fmu(tmp_path)
    declared = {c.name for c in md.logCategories}
    assert {"logAll", "logEvents", "logStatusWarning", "logStatusError",
            "logStatusFatal"} <= declared
    fmu = Fmu(lib, guid)
    for name in [b"logAll", b"logEvents", b"logStatusDiscard", b"logNonlinearSystems"]:
        assert lib.fmi2SetDebugLogging(fmu.c, 1, 1, (fmi2String * 1)(name)) == 0, name


# ---- handles ------------------------------------------------------------------------------

def test_freed_handles_are_refused_after_new_ones_are_made(tmp_path: Path) -> None:
    """A freed FMU state whose address a new state reused was accepted again; a second
    fmi2FreeInstance of a freed instance whose address was reused freed the live one. Run in a
    child: on the old FMU the second case is a use after free."""
    result = _in_child(tmp_path, """
        out = {'outcome': 'returned'}
        f = Fmu(lib, guid)
        f.ok('fmi2EnterInitializationMode'); f.ok('fmi2ExitInitializationMode')
        from test_fmu_misuse_ctypes import fmi2FMUstate
        from ctypes import byref
        accepted = 0
        for _ in range(50):
            s = fmi2FMUstate(); f.ok('fmi2GetFMUstate', byref(s)); stale = s.value
            f.ok('fmi2FreeFMUstate', byref(s))
            n = fmi2FMUstate(); f.ok('fmi2GetFMUstate', byref(n))
            accepted += lib.fmi2SetFMUstate(f.c, fmi2FMUstate(stale)) == 0
        out['stale_state_accepted'] = accepted
        a = Fmu(lib, guid); old = a.c; a.free()
        b = Fmu(lib, guid)
        out['reused'] = b.c == old
        lib.fmi2FreeInstance(old)
        b.ok('fmi2EnterInitializationMode')
        out['b_alive'] = lib.fmi2ExitInitializationMode(b.c) == 0
        print(json.dumps(out))
    """)
    assert result["outcome"] == "returned", result
    assert result["stale_state_accepted"] == 0
    assert not result["reused"] and result["b_alive"]


def test_two_threads_on_one_instance_are_refused_not_run(tmp_path: Path) -> None:
    """Threads stepping, resetting, saving and reading one instance at once: every call runs alone
    or is refused with fmi2Error, never a crash or fmi2Fatal. (Timing decides whether a race is
    hit here; tests/hostile.rs holds one thread inside its call with a barrier, so its second
    thread's refusal is deterministic.)"""
    result = _in_child(tmp_path, """
        f = Fmu(lib, guid)
        f.ok('fmi2EnterInitializationMode'); f.ok('fmi2ExitInitializationMode')
        from test_fmu_misuse_ctypes import fmi2FMUstate
        from ctypes import byref
        statuses = []
        def work(kind):
            for k in range(300):
                if kind == 0:
                    s = fmi2FMUstate()
                    statuses.append(lib.fmi2GetFMUstate(f.c, byref(s)))
                    statuses.append(lib.fmi2FreeFMUstate(f.c, byref(s)))
                elif kind == 1:
                    # a long step (20000 sub-steps) while other threads reset the instance
                    statuses.append(lib.fmi2DoStep(f.c, 0.0, 200 * math.pi, 1))
                    statuses.append(lib.fmi2Reset(f.c))
                    lib.fmi2EnterInitializationMode(f.c); lib.fmi2ExitInitializationMode(f.c)
                else:
                    out = reals(0.0)
                    statuses.append(lib.fmi2GetReal(f.c, vrs(12), 1, out))
        threads = [threading.Thread(target=work, args=(i % 3,)) for i in range(6)]
        [t.start() for t in threads]; [t.join() for t in threads]
        print(json.dumps({'outcome': 'returned', 'statuses': sorted(set(statuses))}))
    """)
    assert result["outcome"] == "returned", result
    assert set(result["statuses"]) <= {0, 3}


# ---- saved states: constant-time lookup --------------------------------------------------------

def _instructions(exe: Path, so: Path, guid: str, n: int, out: Path) -> int:
    """Instructions executed (valgrind callgrind's total Ir) by state_handles for n states."""
    run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                          str(exe), str(so), guid, str(n)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert f"{n} states, 0 failed calls" in run.stdout
    totals = [line for line in out.read_text().splitlines() if line.startswith("totals:")]
    return int(totals[0].split()[1])


def test_saving_many_states_costs_linear_work(tmp_path: Path) -> None:
    """40 000 live states took 0.55 s to make (each new handle was checked against a list of all
    of them: quadratic). Counted in instructions (callgrind: deterministic, not a timing), 8000
    states must cost about 4 times 2000 states, not 16 times."""
    require_fmu()
    exe = tmp_path / "state_handles"
    gcc = subprocess.run(["gcc", "-std=c11", "-O1", "-Wall", "-Werror", "-o", str(exe),
                          str(HERE.parent / "c" / "state_handles.c"), "-ldl"],
                         capture_output=True, text=True)
    assert gcc.returncode == 0, gcc.stderr
    md = read_model_description(str(FMU_PATH))
    so = Path(extract(str(FMU_PATH), unzipdir=str(tmp_path / "fmu"))) / "binaries" / "linux64" \
        / "GearPair.so"
    small = _instructions(exe, so, md.guid, 2000, tmp_path / "small.out")
    large = _instructions(exe, so, md.guid, 8000, tmp_path / "large.out")
    print(f"instructions: 2000 states {small}, 8000 states {large}, ratio {large / small:.2f}")
    assert large / small < 6.0

"""The ensemble FMU ``target/fmu/fmi3/GearPairEnsemble.fmu`` through fmpy (issue 18): many GearPair
trajectories ("lanes") in one FMI 3.0 Co-Simulation instance.

Expected values come from the single FMI 2.0 GearPair FMU (well tested on its own), started with
each lane's values and stepped the same way: every lane must equal it bit for bit, the
state-transition matrix locals and the Poincaré arrays included. Lanes are drawn from both paper
sweeps (light load Fh = 0.3 and heavy load Fh = 0.1: contacts on both flanks, chaos, periodic
orbits), plus a grazing start, plain RK4, another phase and a late Lyapunov start.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from conftest import ROOT, GearPair

T = 2.0 * math.pi
ENSEMBLE = ROOT / "target" / "fmu" / "fmi3" / "GearPairEnsemble.fmu"
GEARPAIR2 = ROOT / "target" / "fmu" / "GearPair.fmu"
GEARPAIR3 = ROOT / "target" / "fmu" / "fmi3" / "GearPair.fmu"
#: the variables all lanes share (scalars): the sub-step grid, and the independent variable
SHARED = {"time", "omega", "stepsPerPeriod"}
#: what the ensemble adds to GearPair's variables
ADDED = {"lanes", "poincareCapacity", "active", "poincareCount", "poincareTime", "poincareX",
         "poincareV", "poincareLyapunovSum", "samplesPerPeriod"}
#: every output and local the lanes are compared on after each step
COMPARED = ("x", "v", "a", "meshForce", "contact", "lyapunov", "der(x)", "der(v)", "tangentX",
            "tangentV", "der(tangentX)", "der(tangentV)", "gapDrive", "gapBack")
TRANSITION = ("stmXX", "stmXV", "stmVX", "stmVV", "stmExponent")
LIGHT = {"Fh": 0.3, "Fm": 0.1, "eps": 0.1, "b": 0.5}
HEAVY = {"Fh": 0.1, "Fm": 0.1, "eps": 0.1, "b": 0.5}
#: lanes from both paper sweeps (light 0.05: chaos; the others periodic, with contacts on one or
#: both flanks), initial conditions off (0, 0), a grazing start (x just inside the clearance,
#: moving out, no damping, no forcing), plain RK4, another phase, a late Lyapunov start
LANES = [dict(LIGHT, xi=xi) for xi in (0.01, 0.05, 0.11, 0.113, 0.16)] + \
        [dict(HEAVY, xi=xi) for xi in (0.01, 0.021, 0.032, 0.16)] + [
    dict(LIGHT, xi=0.11, x=-1.5, v=1.5),
    dict(HEAVY, xi=0.032, x=2.0, v=-2.0),
    {"xi": 0.0, "eps": 0.0, "Fh": 0.0, "Fm": -1.0, "x": 0.4999, "v": 0.1},
    dict(LIGHT, xi=0.05, locateContacts=False),
    dict(LIGHT, xi=0.07, phi=0.4),
    dict(HEAVY, xi=0.03, lyapunovStart=7.5 * T),
]


def require(path) -> str:
    if not path.is_file():
        pytest.fail(f"{path} does not exist; build it with ./scripts/build-fmu", pytrace=False)
    return str(path)


class Ensemble:
    """One FMU3Slave of GearPairEnsemble with arrays by name and a recorded log."""

    def __init__(self, unzipdir: str, lanes: int, capacity: int = 64) -> None:
        md = read_model_description(unzipdir, validate=False)
        self.vars = {v.name: v for v in md.modelVariables}
        self.log: list[str] = []

        def logger(env, status, category, message) -> None:  # noqa: ANN001
            self.log.append((message or b"").decode())

        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier="GearPairEnsemble", instanceName="ensemble")
        self.fmu.instantiate(logMessage=logger)
        self.lanes, self.capacity = lanes, capacity
        self.set(lanes=lanes, poincareCapacity=capacity)

    def length(self, name: str) -> int:
        dims = self.vars[name].dimensions
        return 1 if not dims else self.lanes * (self.capacity if len(dims) == 2 else 1)

    def set(self, **values) -> None:
        for name, value in values.items():
            var = self.vars[name]
            setter = {"Float64": self.fmu.setFloat64, "Int32": self.fmu.setInt32,
                      "Boolean": self.fmu.setBoolean, "UInt64": self.fmu.setUInt64}[var.type]
            setter([var.valueReference], list(value) if isinstance(value, list) else [value])

    def get(self, name: str) -> np.ndarray:
        var = self.vars[name]
        getter = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32,
                  "Boolean": self.fmu.getBoolean, "UInt64": self.fmu.getUInt64}[var.type]
        return np.array(getter([var.valueReference], nValues=self.length(name)))

    def records(self, name: str) -> np.ndarray:
        """A Poincaré array as (lanes, capacity)."""
        return self.get(name).reshape(self.lanes, self.capacity)

    def start(self, lanes: list[dict]) -> None:
        """Every lane's values (the model's start values where a lane gives none), then
        initialisation at t = 0."""
        names = {n for lane in lanes for n in lane}
        for name in sorted(names):
            values = [lane.get(name, _start(self.vars[name])) for lane in lanes]
            self.set(**{name: values})
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        self.fmu.freeInstance()


def _start(var) -> float | bool:  # noqa: ANN001
    return var.start.lower() == "true" if var.type == "Boolean" else float(var.start)


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str]:
    """(the ensemble, the FMI 2.0 GearPair), each extracted once."""
    return (extract(require(ENSEMBLE), unzipdir=str(tmp_path_factory.mktemp("ensemble"))),
            extract(require(GEARPAIR2), unzipdir=str(tmp_path_factory.mktemp("gearpair2"))))


@pytest.fixture
def ensemble(unzipped) -> Iterator:
    """A factory of ensemble instances (freed at the end of the test)."""
    made: list[Ensemble] = []

    def make(lanes: int, capacity: int = 64) -> Ensemble:
        made.append(Ensemble(unzipped[0], lanes, capacity))
        return made[-1]

    yield make
    for inst in made:
        inst.free()


@pytest.fixture
def single(unzipped) -> Iterator:
    """A factory of started FMI 2.0 GearPair instances with a lane's values."""
    md = read_model_description(unzipped[1], validate=False)
    made: list[GearPair] = []

    def make(values: dict) -> GearPair:
        gp = GearPair(unzipped[1], md, name=f"single{len(made)}")
        made.append(gp)
        gp.initialize(**values)
        return gp

    yield make
    for gp in made:
        gp.free()


# ---- the model description ----------------------------------------------------------------

def test_the_ensemble_validates_and_serves_gearpairs_variables_as_lane_arrays() -> None:
    """fmpy validates the ensemble; it has every variable of the FMI 3.0 GearPair FMU with the
    same value reference, causality, variability and start value, each an array over the
    lanes except the time and the sub-step grid (omega, stepsPerPeriod), plus its own
    structural parameters, the active input and the Poincaré records (lanes x capacity); it is
    Co-Simulation only."""
    assert validate_fmu(require(ENSEMBLE)) == []
    md = read_model_description(require(ENSEMBLE))
    single3 = {v.name: v for v in read_model_description(require(GEARPAIR3)).modelVariables}
    ens = {v.name: v for v in md.modelVariables}
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == "GearPairEnsemble"
    assert md.modelExchange is None
    assert set(ens) == set(single3) | ADDED
    lanes_vr = ens["lanes"].valueReference
    capacity_vr = ens["poincareCapacity"].valueReference
    for name, a in single3.items():
        b = ens[name]
        assert (a.valueReference, a.causality, a.variability, a.start) == \
            (b.valueReference, b.causality, b.variability, b.start), name
        dims = [d.valueReference for d in b.dimensions]
        assert dims == ([] if name in SHARED else [lanes_vr]), name
    assert ens["lanes"].causality == ens["poincareCapacity"].causality == "structuralParameter"
    samples = ens["samplesPerPeriod"]
    assert (samples.causality, samples.start, samples.dimensions) == \
        ("structuralParameter", "1", []), "period ends by default, a scalar"
    assert (ens["active"].causality, ens["active"].start) == ("input", "true")
    for name in ("poincareTime", "poincareX", "poincareV", "poincareLyapunovSum"):
        assert [d.valueReference for d in ens[name].dimensions] == [lanes_vr, capacity_vr]


# ---- every lane is the single FMU ---------------------------------------------------------

def test_every_lane_equals_the_single_fmu_bit_for_bit(ensemble, single) -> None:
    """Lanes of both paper sweeps, a grazing start, plain RK4, another phase and a late
    Lyapunov start, stepped over 30 periods in one call, an off-grid stretch and 15 period ends
    more: after each step every output and local of every lane (the state-transition matrix of
    the step included) is that of the single FMI 2.0 FMU started with the lane's values and
    given the same steps, and the Poincaré arrays are its x and v at each period end (stepped
    from period end to period end) bit for bit, with Lyapunov sums whose quotient by the
    elapsed time is its exponent."""
    n = len(LANES)
    inst = ensemble(n, capacity=40)
    inst.start(LANES)
    same_steps = [single(lane) for lane in LANES]
    per_period = [single(lane) for lane in LANES]
    steps = [(0.0, 30 * T), (30 * T, T / 7), (30 * T + T / 7, 15 * T - T / 7)]
    period_ends = {0: range(1, 31), 2: range(31, 46)}
    for k, (t, dt) in enumerate(steps):
        inst.fmu.doStep(t, dt)
        for gp in same_steps:
            gp.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        for name in COMPARED + TRANSITION:
            got = inst.get(name)
            expected = np.array([gp.get(name) for gp in same_steps], dtype=got.dtype)
            assert np.array_equal(got.view(np.uint8), expected.view(np.uint8)), (k, name)
        count = inst.get("poincareCount")
        assert count.tolist() == [len(period_ends.get(k, ()))] * n
        if k not in period_ends:
            for gp in per_period:
                gp.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            continue
        ends = period_ends[k]
        times, x, v, sums = (inst.records(name)[:, :len(ends)] for name in (
            "poincareTime", "poincareX", "poincareV", "poincareLyapunovSum"))
        assert np.allclose(times, np.array(ends) * T, rtol=1e-15, atol=0.0)
        for lane, gp in enumerate(per_period):
            expected_x, expected_v, lyapunov = [], [], []
            for j in ends:        # up to each period end (the first from the step's start)
                begin = max(t, (j - 1) * T)
                gp.slave.doStep(currentCommunicationPoint=begin,
                                communicationStepSize=j * T - begin)
                expected_x.append(gp.get("x"))
                expected_v.append(gp.get("v"))
                lyapunov.append(gp.get("lyapunov"))
            assert np.array_equal(x[lane], expected_x), lane
            assert np.array_equal(v[lane], expected_v), lane
            start = LANES[lane].get("lyapunovStart", 0.0)
            elapsed = np.maximum(times[lane] - start, 0.0)
            assert np.allclose(sums[lane], np.array(lyapunov) * elapsed, rtol=1e-12,
                               atol=1e-12), lane
    assert inst.log == [], inst.log


def lane_bits(unzipdir: str) -> dict[str, list[str]]:
    """Every lane's outputs after 40 periods of 60 lanes (the lanes above, four times: 7 full
    lockstep chunks of 8 and one of 4), and its Poincaré x, as the bits of each value in hex."""
    lanes = LANES * 4
    inst = Ensemble(unzipdir, len(lanes), capacity=40)
    try:
        inst.start(lanes)
        inst.fmu.doStep(0.0, 40 * T)
        names = ("x", "v", "lyapunov", "contact", "meshForce", "tangentX", "tangentV")
        bits = {name: [value.tobytes().hex() for value in inst.get(name)] for name in names}
        bits["poincareX"] = [value.tobytes().hex() for value in inst.get("poincareX")]
        return bits
    finally:
        inst.free()


def test_the_baseline_loop_gives_the_bits_of_the_loop_for_this_cpu(unzipped) -> None:
    """The ensemble's lockstep loop has a baseline (SSE2) copy and an AVX2 copy, chosen once per
    process (AVX2 where the CPU has it, unless GEARPAIR_ISA=baseline). This process uses the one
    for this CPU; a second process, told to use the baseline, gives every lane the same bits."""
    here = lane_bits(unzipped[0])
    code = ("import json, sys; sys.path.insert(0, sys.argv[1]); "
            "from test_fmu_ensemble import lane_bits; print(json.dumps(lane_bits(sys.argv[2])))")
    env = dict(os.environ, GEARPAIR_ISA="baseline")
    p = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), unzipped[0]],
                       env=env, capture_output=True, text=True, timeout=120, check=False)
    assert p.returncode == 0, p.stderr
    baseline = json.loads(p.stdout.splitlines()[-1])
    assert baseline == here
    # The run is not trivial: some lanes are in contact, and the orbits differ.
    assert len(set(here["x"])) > 10 and len(set(here["contact"])) > 1


def test_an_inactive_lane_waits_and_goes_on_as_if_it_had_not(ensemble, single) -> None:
    """A lane set inactive for 10 whole periods is not integrated (its state and tangent vector
    stay), the others go on; active again, it continues from where it waited: its next
    Poincaré points are those of the single FMU that never waited, bit for bit (the forcing
    phase repeats every period)."""
    lanes = [dict(LIGHT, xi=0.05), dict(HEAVY, xi=0.032), dict(LIGHT, xi=0.16),
             dict(HEAVY, xi=0.01)]
    inst = ensemble(4, capacity=20)
    inst.start(lanes)
    inst.fmu.doStep(0.0, 5 * T)
    waiting = {name: inst.get(name)[1] for name in ("x", "v", "tangentX", "tangentV")}
    inst.set(active=[True, False, True, True])
    inst.fmu.doStep(5 * T, 10 * T)
    for name, value in waiting.items():
        assert inst.get(name)[1] == value, name
    assert inst.get("poincareCount")[[0, 2, 3]].tolist() == [10, 10, 10]
    inst.set(active=[True, True, True, True])
    inst.fmu.doStep(15 * T, 12 * T)
    for lane, values in enumerate(lanes):
        gp = single(values)
        skip = 10 if lane == 1 else 0      # the periods it waited
        expected = [gp.step_periods(1)[-1] for _ in range(27 - skip)][-12:]
        got = np.c_[inst.records("poincareX")[lane, :12], inst.records("poincareV")[lane, :12]]
        assert np.array_equal(got, np.array(expected)), lane


# ---- structural parameters ----------------------------------------------------------------

def test_lanes_and_capacity_are_set_before_initialization_only(unzipped) -> None:
    """lanes and poincareCapacity may be set in Instantiated and ConfigurationMode (the arrays
    then have that many elements); in initialization they are refused with a message that says
    where they may be set, and nothing changes; lanes = 0 is below its minimum."""
    inst = Ensemble(unzipped[0], lanes=3, capacity=5)
    try:
        assert inst.get("xi").tolist() == [0.05] * 3
        inst.fmu.enterConfigurationMode()
        inst.set(lanes=2)
        inst.fmu.exitConfigurationMode()
        inst.lanes = 2
        assert inst.get("xi").tolist() == [0.05] * 2 and inst.get("active").tolist() == [1, 1]
        inst.fmu.enterInitializationMode(startTime=0.0)
        for name in ("lanes", "poincareCapacity"):
            with pytest.raises(FMICallException):
                inst.set(**{name: 4})
            assert any(m.startswith("fmi3SetUInt64: ") and "structural parameter" in m and
                       "ConfigurationMode" in m for m in inst.log), inst.log
        assert inst.get("lanes").tolist() == [2]
        assert inst.get("poincareCapacity").tolist() == [5]
    finally:
        inst.free()
    bad = Ensemble(unzipped[0], lanes=1)
    try:
        with pytest.raises(FMICallException):
            bad.set(lanes=0)
        assert any("lanes" in m and "minimum" in m for m in bad.log), bad.log
    finally:
        bad.free()


def test_a_step_past_the_capacity_keeps_the_last_period_ends(ensemble, single) -> None:
    """With more period ends in a step than poincareCapacity the arrays hold the last ones (the
    count says how many), zeros past the count; the next step's records replace them."""
    inst = ensemble(2, capacity=50)
    lanes = [dict(LIGHT, xi=0.11), dict(HEAVY, xi=0.16)]
    inst.start(lanes)
    inst.fmu.doStep(0.0, 120 * T)
    assert inst.get("poincareCount").tolist() == [50, 50]
    assert np.allclose(inst.records("poincareTime")[0], np.arange(71, 121) * T, rtol=1e-15)
    for lane, values in enumerate(lanes):
        expected = np.array(single(values).step_periods(120)[-50:])
        assert np.array_equal(inst.records("poincareX")[lane], expected[:, 0])
    inst.fmu.doStep(120 * T, 2 * T)
    assert inst.get("poincareCount").tolist() == [2, 2]
    assert np.allclose(inst.records("poincareTime")[1, :2], [121 * T, 122 * T], rtol=1e-15)
    assert np.all(inst.records("poincareX")[:, 2:] == 0.0)


def test_a_refused_value_names_the_lane_and_changes_nothing(ensemble) -> None:
    """An out-of-range value in one lane's element is refused with a message naming the element
    (the lane); the other lanes' values stay as they were."""
    inst = ensemble(3)
    inst.start([dict(LIGHT, xi=0.05), dict(LIGHT, xi=0.1), dict(LIGHT, xi=0.16)])
    with pytest.raises(FMICallException):
        inst.set(xi=[0.05, -0.1, 0.2])
    assert any("element 1" in m and "xi = -0.1" in m for m in inst.log), inst.log
    assert inst.get("xi").tolist() == [0.05, 0.1, 0.16]


def test_structural_parameters_come_before_the_arrays_they_size() -> None:
    """Every Dimension names a variable declared before it in ModelVariables: the Reference
    FMUs' fmusim resolves it while reading and crashed (a NULL variable) when lanes came after
    the arrays; the standard leaves the order free, so the FMU takes the order every importer
    reads."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(require(ENSEMBLE)) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    declared: set[str] = set()
    dimensions = 0
    for variable in root.find("ModelVariables"):
        for dimension in variable.iter("Dimension"):
            reference = dimension.get("valueReference")
            if reference is not None:
                dimensions += 1
                assert reference in declared, (variable.get("name"), reference)
        declared.add(variable.get("valueReference"))
    assert dimensions > 10

"""Co-Simulation results stay bit for bit what they were before the layered redesign.

``golden/cosim.json`` holds x, v, a, meshForce, contact, lyapunov (GearPair), every output of
GearPairTorsional and Motor's torque, as IEEE-754 bit patterns, for call sequences that cover
grid-aligned and off-grid communication points, plain RK4, other omega/phi/stepsPerPeriod, and
tunable parameters and inputs changed between steps. It was recorded by the FMUs of commit 539cebd
(``golden/record.py --write``). Correctness is proven elsewhere (reference integrator, closed form,
energy); this test proves that restructuring the code did not move a single bit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "golden"))

import record  # noqa: E402

GOLDEN = json.loads(record.GOLDEN.read_text())


@pytest.mark.parametrize("case", record.CASES, ids=lambda c: f"{c[0]}/{c[1]}")
def test_cosimulation_matches_the_golden_copy_bit_for_bit(case, fmu_path):
    fmu, name, start, steps, outputs = case
    rows = record.run_case(Path(fmu_path).parent, fmu, start, steps, outputs)
    expected = GOLDEN[f"{fmu}/{name}"]
    assert len(rows) == len(expected)
    for k, (got, want) in enumerate(zip(rows, expected)):
        assert got == want, f"{fmu}/{name}: communication point {k} differs: {got} != {want}"

"""Eight instances in eight threads give bit-identical results to a serial run (issue 4,
no global mutable state).

Each thread creates its own fmpy FMU2Slave instance from the one extracted FMU directory (the same
loaded GearPair.so), with its own xi (light and heavy load, chaotic and periodic regimes, so that
any interference would be amplified), and steps it period by period; fmpy calls the FMU through
ctypes, which releases the GIL for the duration of every foreign call, so the sub-steps of the
eight instances really run at the same time. Inside each run an FMU state is taken half-way,
restored at the end and the second half re-run, then one long doStep of 20,000 periods runs (where
the eight instances integrate in parallel for the longest), and the instance is reset and re-run
briefly, so that state handling and reset run concurrently as well. The recorded trajectories
(bit patterns of x, v, contact and lyapunov after every period) must equal those of the same eight
runs done one after the other.
"""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path

from fmpy.model_description import ModelDescription

from conftest import BASE_PARAMS, GearPair

#: (xi, Fh) per thread
CASES: list[tuple[float, float]] = [(0.01, 0.3), (0.05, 0.3), (0.11, 0.3), (0.16, 0.3),
                                    (0.01, 0.1), (0.021, 0.1), (0.032, 0.1), (0.16, 0.1)]
PERIODS = 3000
AFTER_RESET = 50
LONG_CALL_PERIODS = 20_000

Trajectory = tuple[tuple[int, ...], ...]


def _bits(value: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", value))[0]


def run_case(unzipdir: Path, md: ModelDescription, index: int,
             barrier: threading.Barrier | None = None,
             windows: dict[int, tuple[float, float]] | None = None) -> Trajectory:
    """One instance of case ``index``: PERIODS periods, a state round trip, a reset and re-run.

    Returns the bit patterns of (x, v, contact, lyapunov) after every period, then (x, v, lyapunov)
    after one long doStep of LONG_CALL_PERIODS periods, then after every period past the reset.
    """
    xi, fh = CASES[index]
    params = {**BASE_PARAMS, "xi": xi, "Fh": fh, "lyapunovStart": 100.0}
    gp = GearPair(unzipdir, md, name=f"thread{index}")
    try:
        gp.initialize(**params)
        refs = [gp.vr("x"), gp.vr("v"), gp.vr("lyapunov")]
        contact = [gp.vr("contact")]
        slave, period = gp.slave, gp.period
        if barrier is not None:
            barrier.wait(timeout=60)
        started = time.perf_counter()
        rows: list[tuple[int, ...]] = []
        state = None
        for k in range(PERIODS):
            if k == PERIODS // 2:
                state = slave.getFMUstate()
            slave.doStep(currentCommunicationPoint=k * period, communicationStepSize=period)
            x, v, lyap = slave.getReal(refs)
            rows.append((_bits(x), _bits(v), slave.getInteger(contact)[0], _bits(lyap)))
        slave.setFMUstate(state)
        for k in range(PERIODS // 2, PERIODS):
            slave.doStep(currentCommunicationPoint=k * period, communicationStepSize=period)
        replay = tuple(_bits(value) for value in slave.getReal(refs))
        assert replay[:2] == rows[-1][:2] and replay[2] == rows[-1][3], (
            f"case {index}: restoring the half-way state did not reproduce the run")
        slave.freeFMUstate(state)
        # one long call: here the eight instances integrate truly in parallel, GIL released
        slave.doStep(currentCommunicationPoint=PERIODS * period,
                     communicationStepSize=LONG_CALL_PERIODS * period)
        rows.append(tuple(_bits(value) for value in slave.getReal(refs)))
        slave.reset()
        gp.initialize(**params)
        for k in range(AFTER_RESET):
            slave.doStep(currentCommunicationPoint=k * period, communicationStepSize=period)
            x, v, lyap = slave.getReal(refs)
            rows.append((_bits(x), _bits(v), _bits(lyap)))
        if windows is not None:
            windows[index] = (started, time.perf_counter())
        return tuple(rows)
    finally:
        gp.free()


def test_eight_threads_equal_the_serial_run(unzipdir: Path,
                                            model_description: ModelDescription) -> None:
    """The same eight runs, one after the other and then all at once in threads: identical bits."""
    serial = [run_case(unzipdir, model_description, i) for i in range(len(CASES))]
    # different parameters must give different trajectories, or the comparison proves nothing
    assert len({run[-1] for run in serial}) == len(CASES)

    results: dict[int, Trajectory] = {}
    errors: dict[int, BaseException] = {}
    windows: dict[int, tuple[float, float]] = {}
    barrier = threading.Barrier(len(CASES))

    def work(index: int) -> None:
        try:
            results[index] = run_case(unzipdir, model_description, index, barrier, windows)
        except BaseException as error:  # re-raised in the main thread below
            errors[index] = error
            barrier.abort()

    threads = [threading.Thread(target=work, args=(i,), name=f"gearpair-{i}")
               for i in range(len(CASES))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=300)
    assert not any(thread.is_alive() for thread in threads), "a thread hung"
    if errors:
        index, error = next(iter(errors.items()))
        raise AssertionError(f"thread {index} failed: {error!r}") from error

    # the threads really overlapped in time
    assert max(start for start, _ in windows.values()) < min(end for _, end in windows.values())
    for i, case in enumerate(CASES):
        if results[i] != serial[i]:
            first = next(k for k, (a, b) in enumerate(zip(results[i], serial[i])) if a != b)
            raise AssertionError(f"case {i} (xi, Fh) = {case}: the threaded run differs from the "
                                 f"serial one from row {first} on")

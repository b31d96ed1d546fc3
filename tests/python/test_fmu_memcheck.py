"""valgrind memcheck over a C importer of the packaged GearPair.so (issue 4).

``tests/c/memcheck_driver.c`` is compiled with gcc into a temporary directory and run under
``valgrind --tool=memcheck --leak-check=full``. The driver dlopen()s the FMU's shared library,
keeps 50 instances alive at once, initialises and steps them, gets, sets, serializes and
deserializes FMU states (also across instances, and leaves some for fmi2FreeInstance to free),
resets, makes deliberate misuse calls that log through a real C-variadic logger (vsnprintf), and
frees everything. Required: exit status 0 (every check of the driver held), 0 valgrind errors, and
0 bytes definitely and indirectly lost.

valgrind and gcc are part of the project's machine (see the environment notes); when one is
missing the test fails and says so, it never skips. A self-check compiles the driver with a leak on
purpose and proves that the harness reports it.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from fmpy.model_description import ModelDescription

DRIVER_SOURCE = Path(__file__).resolve().parents[1] / "c" / "memcheck_driver.c"
INSTANCES = 50
PERIODS = 60
VALGRIND_FLAGS = ["--tool=memcheck", "--leak-check=full",
                  "--errors-for-leak-kinds=definite,indirect", "--error-exitcode=99"]


def require_tool(name: str, package: str) -> str:
    """Absolute path of a command; fails the test (never skips) when it is not installed."""
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is not installed but this test needs it; install it with "
                    f"`apt-get install {package}`.", pytrace=False)
    return path


@dataclass
class MemcheckSummary:
    """The numbers of a valgrind memcheck log."""

    errors: int
    definitely_lost: int
    indirectly_lost: int
    all_freed: bool
    log: str


def _bytes(log: str, kind: str) -> int | None:
    match = re.search(rf"{kind}: ([\d,]+) bytes", log)
    return int(match.group(1).replace(",", "")) if match else None


def parse_memcheck(log: str) -> MemcheckSummary:
    """Parse ERROR SUMMARY and LEAK SUMMARY (or "All heap blocks were freed") of a memcheck log."""
    errors = re.search(r"ERROR SUMMARY: ([\d,]+) errors", log)
    assert errors, f"no ERROR SUMMARY in the valgrind log:\n{log[-3000:]}"
    all_freed = "All heap blocks were freed -- no leaks are possible" in log
    definite, indirect = _bytes(log, "definitely lost"), _bytes(log, "indirectly lost")
    if not all_freed:
        assert definite is not None and indirect is not None, (
            f"neither a LEAK SUMMARY nor 'All heap blocks were freed' in the log:\n{log[-3000:]}")
    return MemcheckSummary(errors=int(errors.group(1).replace(",", "")),
                           definitely_lost=definite or 0, indirectly_lost=indirect or 0,
                           all_freed=all_freed, log=log)


def compile_driver(out_dir: Path, *defines: str) -> Path:
    """gcc the driver into ``out_dir`` (warnings are errors)."""
    gcc = require_tool("gcc", "gcc")
    exe = out_dir / "memcheck_driver"
    command = [gcc, "-std=c11", "-D_GNU_SOURCE", *(f"-D{d}" for d in defines), "-O1", "-g",
               "-Wall", "-Wextra", "-Werror", "-pthread", "-o", str(exe), str(DRIVER_SOURCE),
               "-ldl", "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, f"gcc failed:\n{' '.join(command)}\n{result.stderr}"
    return exe


def run_memcheck(exe: Path, so: Path, guid: str, log_file: Path
                 ) -> tuple[subprocess.CompletedProcess[str], MemcheckSummary]:
    """Run the driver under valgrind memcheck; its output and the parsed valgrind log."""
    valgrind = require_tool("valgrind", "valgrind")
    result = subprocess.run([valgrind, *VALGRIND_FLAGS, f"--log-file={log_file}", str(exe),
                             str(so), guid, str(INSTANCES), str(PERIODS)],
                            capture_output=True, text=True, timeout=300)
    return result, parse_memcheck(log_file.read_text())


@pytest.fixture(scope="module")
def so(unzipdir: Path) -> Path:
    """The FMU's shared library."""
    path = unzipdir / "binaries" / "linux64" / "GearPair.so"
    assert path.is_file(), f"{path} is missing from the FMU"
    return path


def test_driver_under_memcheck_has_no_errors_and_no_leaks(
        so: Path, model_description: ModelDescription, tmp_path: Path) -> None:
    """50 instances through their whole life cycle: 0 errors, 0 bytes definitely/indirectly lost."""
    exe = compile_driver(tmp_path)
    result, summary = run_memcheck(exe, so, model_description.guid, tmp_path / "memcheck.log")
    tail = summary.log[-4000:]
    assert result.returncode == 0, (
        f"the driver exited with {result.returncode} (99 = valgrind found errors or leaks)\n"
        f"stdout: {result.stdout}\nstderr: {result.stderr[-3000:]}\nvalgrind:\n{tail}")
    assert f"{INSTANCES} instances, {PERIODS} periods" in result.stdout, result.stdout
    assert "0 failed checks" in result.stdout, result.stdout
    assert summary.errors == 0, f"valgrind reported {summary.errors} errors:\n{tail}"
    assert summary.all_freed or (summary.definitely_lost == 0 and summary.indirectly_lost == 0), (
        f"leaks: definitely lost {summary.definitely_lost} bytes, indirectly lost "
        f"{summary.indirectly_lost} bytes:\n{tail}")
    print(f"memcheck: {summary.errors} errors, definitely lost {summary.definitely_lost} B, "
          f"indirectly lost {summary.indirectly_lost} B, all freed: {summary.all_freed}")


def test_the_harness_detects_a_leak(so: Path, model_description: ModelDescription,
                                    tmp_path: Path) -> None:
    """Self-check: the same driver with 100 bytes lost on purpose is caught (exit 99, 100 bytes
    definitely lost), so a passing run above means something."""
    exe = compile_driver(tmp_path, "MEMCHECK_SELFTEST_LEAK")
    result, summary = run_memcheck(exe, so, model_description.guid, tmp_path / "leak.log")
    assert result.returncode == 99, (result.returncode, summary.log[-3000:])
    assert summary.definitely_lost == 100 and not summary.all_freed, summary.log[-3000:]
    assert summary.errors >= 1


def test_parse_memcheck_reads_both_kinds_of_summary() -> None:
    """The parser understands a leak summary and the no-leak sentence."""
    leaky = ("==1== ERROR SUMMARY: 2 errors from 2 contexts (suppressed: 0 from 0)\n"
             "==1==    definitely lost: 1,024 bytes in 1 blocks\n"
             "==1==    indirectly lost: 16 bytes in 1 blocks\n")
    summary = parse_memcheck(leaky)
    assert (summary.errors, summary.definitely_lost, summary.indirectly_lost,
            summary.all_freed) == (2, 1024, 16, False)
    clean = ("==1== All heap blocks were freed -- no leaks are possible\n"
             "==1== ERROR SUMMARY: 0 errors from 0 contexts (suppressed: 0 from 0)\n")
    assert parse_memcheck(clean).all_freed

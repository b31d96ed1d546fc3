"""The shipped shared libraries load where users are: glibc 2.17 (manylinux2014) and no more,
stripped, and with no local build paths (issue "Loads where users are").

Every ``*.fmu`` in ``target/fmu/`` (and ``target/fmu/fmi3/`` once FMI 3.0 FMUs are packed there;
``$GEARPAIR_FMU_DIR`` replaces ``target/fmu``) is opened and each Linux library under
``binaries/`` is checked with a small pure-Python ELF reader (``elf_reader.py``):

* (a) no symbol version newer than manylinux2014 allows: GLIBC 2.17, GLIBCXX 3.4.19, CXXABI
  1.3.7, GCC 4.8.0 (PEP 599); no other kind of version (e.g. GLIBC_ABI_DT_RELR, glibc 2.36);
  only libraries that every glibc system has (DT_NEEDED), no RPATH/RUNPATH;
* (b) no local build path: the repository, $HOME, $CARGO_HOME, ``.cargo/registry``, ...;
* (c) stripped: no ``.symtab``, no debug sections;
* and it still loads: ctypes dlopen()s it and ``fmi2GetVersion`` returns "2.0".

``./scripts/build-fmu`` makes such libraries (cargo-zigbuild for x86_64-unknown-linux-gnu.2.17,
profile ``fmu``); a plain ``cargo build --release`` library fails (a), (b) and (c).
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from elf_reader import ElfInfo, read_elf

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = Path(os.environ.get("GEARPAIR_FMU_DIR") or ROOT / "target" / "fmu")
FMUS = sorted([*FMU_DIR.glob("*.fmu"), *FMU_DIR.glob("fmi3/*.fmu")])

#: PEP 599 (manylinux2014): the newest symbol version of each kind
MAX_VERSIONS = {"GLIBC": (2, 17), "GLIBCXX": (3, 4, 19), "CXXABI": (1, 3, 7), "GCC": (4, 8, 0)}
VERSION = re.compile(r"(GLIBC|GLIBCXX|CXXABI|GCC)_(\d+(?:\.\d+)*)")
#: the versions of a kind that are not numbers but are old enough (CXXABI_TM_1 is GCC 4.7)
OLD_ENOUGH = {"CXXABI_TM_1"}
#: the libraries of glibc and GCC's runtime that every manylinux2014 system has
SYSTEM_LIBRARIES = {
    "libc.so.6", "libm.so.6", "libdl.so.2", "libpthread.so.0", "librt.so.1", "libutil.so.1",
    "libresolv.so.2", "libnsl.so.1", "ld-linux-x86-64.so.2", "libgcc_s.so.1", "libstdc++.so.6",
}


def too_new(version: str) -> str | None:
    """Why a symbol version is beyond manylinux2014, or None when it is fine."""
    if version in OLD_ENOUGH:
        return None
    match = VERSION.fullmatch(version)
    if match is None:
        return "not a GLIBC/GLIBCXX/CXXABI/GCC version that manylinux2014 knows"
    kind, number = match.group(1), tuple(int(p) for p in match.group(2).split("."))
    limit = MAX_VERSIONS[kind]
    if number > limit:
        return f"newer than {kind}_{'.'.join(map(str, limit))}"
    return None


def local_paths() -> list[bytes]:
    """Paths of this machine that a shipped binary must not contain."""
    paths = {str(ROOT), os.path.realpath(ROOT)}
    home = os.environ.get("HOME", "")
    if home.strip("/"):
        paths |= {home.rstrip("/") + "/", os.path.realpath(home).rstrip("/") + "/"}
    if os.environ.get("CARGO_HOME"):
        paths.add(os.environ["CARGO_HOME"])
    return sorted({p.encode() for p in paths}) + [b".cargo/registry", b".cargo/git", b".rustup/"]


def path_hits(data: bytes, needles: list[bytes]) -> list[str]:
    """The printable strings of ``data`` that contain one of ``needles`` (deduplicated)."""
    hits = []
    for needle in needles:
        for m in re.finditer(re.escape(needle), data):
            start, end = m.start(), m.end()
            while start > 0 and 0x20 <= data[start - 1] < 0x7F:
                start -= 1
            while end < len(data) and 0x20 <= data[end] < 0x7F:
                end += 1
            hits.append(data[start:end].decode("ascii"))
    return sorted(set(hits))


@dataclass
class Library:
    """One shared library of an FMU: its archive name and its bytes."""

    name: str
    data: bytes = field(repr=False)


def libraries(fmu: Path) -> list[Library]:
    """Every Linux shared library in the FMU."""
    with zipfile.ZipFile(fmu) as z:
        return [Library(f"{fmu.name}:{n}", z.read(n)) for n in z.namelist()
                if n.startswith("binaries/") and n.endswith(".so")]


def glibc_problems(info: ElfInfo) -> list[str]:
    problems = []
    for library, version in info.version_needs:
        why = too_new(version)
        if why:
            users = sorted(s for s, v in info.symbol_versions.items() if v == version)
            problems.append(f"{version} ({library}; {why}): {', '.join(users) or '?'}")
    for library in info.needed:
        if library not in SYSTEM_LIBRARIES:
            problems.append(f"needs {library}, which is not a manylinux2014 system library")
    problems += [f"RPATH/RUNPATH {r!r}" for r in info.rpaths]
    return problems


def newest_glibc(info: ElfInfo) -> str:
    versions = [v for _, v in info.version_needs if v.startswith("GLIBC_")]
    return max(versions, key=lambda v: tuple(int(p) for p in v[6:].split(".")), default="none")


@pytest.fixture(scope="module", params=FMUS or [None], ids=lambda p: p.name if p else "none")
def shipped(request: pytest.FixtureRequest) -> list[Library]:
    """The Linux libraries of one FMU."""
    if request.param is None:
        pytest.fail(f"no .fmu in {FMU_DIR} or {FMU_DIR / 'fmi3'}: run ./scripts/build-fmu first",
                    pytrace=False)
    found = libraries(request.param)
    assert found, f"{request.param.name} has no binaries/*/*.so"
    return found


def test_symbol_versions_are_at_most_manylinux2014(shipped: list[Library]) -> None:
    """(a) GLIBC <= 2.17 (GLIBCXX, CXXABI, GCC likewise), only system libraries, no RPATH."""
    for lib in shipped:
        info = read_elf(lib.data)
        assert info.version_needs, f"{lib.name}: no .gnu.version_r (not dynamically linked?)"
        problems = glibc_problems(info)
        assert not problems, f"{lib.name} needs more than manylinux2014 (glibc 2.17):\n  " + \
            "\n  ".join(problems)
        print(f"{lib.name}: newest {newest_glibc(info)}; needs {', '.join(info.needed)}")


def test_no_local_build_paths(shipped: list[Library]) -> None:
    """(b) nothing of the build machine: repository, $HOME, $CARGO_HOME, .cargo/registry."""
    for lib in shipped:
        hits = path_hits(lib.data, local_paths())
        assert not hits, f"{lib.name} contains local build paths:\n  " + "\n  ".join(hits[:20])


def test_stripped(shipped: list[Library]) -> None:
    """(c) no static symbol table and no debug information."""
    for lib in shipped:
        extra = [s for s in read_elf(lib.data).section_names
                 if s == ".symtab" or s.startswith((".debug", ".zdebug", ".gnu_debuglink"))]
        assert not extra, f"{lib.name} is not stripped: {', '.join(extra)}"


def test_still_loads_and_answers(shipped: list[Library], tmp_path: Path) -> None:
    """dlopen() works on this machine and fmi2GetVersion answers "2.0"."""
    for lib in shipped:
        path = tmp_path / Path(lib.name).name
        path.write_bytes(lib.data)
        dll = ctypes.CDLL(str(path))
        dll.fmi2GetVersion.restype = ctypes.c_char_p
        dll.fmi2GetTypesPlatform.restype = ctypes.c_char_p
        assert dll.fmi2GetVersion() == b"2.0", lib.name
        assert dll.fmi2GetTypesPlatform() == b"default", lib.name


# --- the checks themselves -----------------------------------------------------------------

def test_version_limits() -> None:
    assert too_new("GLIBC_2.17") is None and too_new("GLIBC_2.2.5") is None
    assert too_new("GLIBC_2.18") and too_new("GLIBC_2.35") and too_new("GLIBC_3.0")
    assert too_new("GLIBCXX_3.4.19") is None and too_new("GLIBCXX_3.4.20")
    assert too_new("CXXABI_1.3.7") is None and too_new("CXXABI_1.3.8")
    assert too_new("GCC_4.8.0") is None and too_new("GCC_7.0.0") and too_new("GCC_4.9.0")
    assert too_new("CXXABI_TM_1") is None
    assert too_new("GLIBC_ABI_DT_RELR") and too_new("GLIBC_PRIVATE")


def test_path_hits_finds_whole_strings() -> None:
    data = b"\x00\x01/root/.cargo/registry/src/x-1.0/src/lib.rs\x00ok\x00"
    assert path_hits(data, [b".cargo/registry"]) == ["/root/.cargo/registry/src/x-1.0/src/lib.rs"]
    assert path_hits(data, [b"/work/elsewhere"]) == []


def test_elf_reader_agrees_with_readelf(shipped: list[Library], tmp_path: Path) -> None:
    """The pure-Python reader sees the same version needs, NEEDED and sections as binutils'
    readelf (binutils comes with gcc, which the project's machine has)."""
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.fail("readelf is not installed (apt-get install binutils)", pytrace=False)
    for lib in shipped[:1]:
        path = tmp_path / "lib.so"
        path.write_bytes(lib.data)
        info = read_elf(lib.data)
        out = subprocess.run([readelf, "-W", "-V", "-d", "-S", "--dyn-syms", str(path)],
                             capture_output=True, text=True, check=True,
                             env={**os.environ, "LANG": "C"}).stdout
        needs = sorted({v for v in re.findall(r"Name: (\S+)\s+Flags", out)})
        assert sorted({v for _, v in info.version_needs}) == needs, lib.name
        assert info.needed == re.findall(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", out), lib.name
        for section in info.section_names[1:]:
            assert f" {section} " in out, (lib.name, section)
        und = dict(re.findall(r"\bUND (\S+?)@(\S+?)(?: \(\d+\))?$", out, re.M))
        assert {s: v for s, v in und.items() if not v.startswith("@")} == info.symbol_versions, \
            lib.name

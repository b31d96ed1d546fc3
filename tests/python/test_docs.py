"""Documentation that cannot rot.

* README.md is a front door: at most 200 lines, the two commands and the four quick starts;
* its shell and Python code blocks run as written, in a fresh virtual environment made here
  (``pip install`` of the pinned runtime set and of the package from a copy of ``scripts/``: no
  ``PYTHONPATH``, no source tree on the path), in a working directory whose ``target/fmu`` is the
  built FMUs, with ``QUICK=1``, the variable the blocks document for short runs; every file a
  block says it writes is there afterwards;
* every relative link (Markdown links and images, HTML ``src``/``href``) of README.md and the
  pages under docs/ resolves: the file exists and a ``#anchor`` names a heading of it;
* no page mentions ``PYTHONPATH``, and every page of docs/ starts by saying what it is for.

The fresh environment needs the package index (or pip's cache) for the pinned packages.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import FMU_PATH, ROOT

README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: the pages checked: the README, docs/*.md and the reproduction report snapshot
PAGES = [README, *sorted(DOCS.glob("*.md")), DOCS / "reproduction" / "REPRODUCTION.md"]
QUICK_STARTS = ("The two commands", "Use the FMU in an FMI tool", "Drive it from fmpy",
                "Run the analyses", "Simulate a drivetrain")
RUNNABLE = {"sh": "bash", "bash": "bash", "python": "python"}
FENCE = re.compile(r"^```(\w*)\s*$")


def code_blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of every fenced block."""
    blocks, lang, lines = [], None, []
    for line in text.splitlines():
        m = FENCE.match(line)
        if m and lang is None:
            lang, lines = m.group(1), []
        elif line.startswith("```") and lang is not None:
            blocks.append((lang, "\n".join(lines) + "\n"))
            lang = None
        elif lang is not None:
            lines.append(line)
    assert lang is None, "an unclosed code block"
    return blocks


def prose(text: str) -> list[str]:
    """The lines outside fenced code blocks."""
    out, inside = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
        elif not inside:
            out.append(line)
    return out


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as dashes."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading anchor of a page (a repeated heading gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for line in prose(page.read_text()):
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        out.add(base if n == 0 else f"{base}-{n}")
        seen[base] = n + 1
    return out


def links(page: Path) -> list[str]:
    """Link targets outside code blocks and inline code: Markdown and HTML."""
    text = "\n".join(prose(page.read_text()))
    text = re.sub(r"`[^`\n]*`", "", text)
    found = re.findall(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text)
    found += re.findall(r"""(?:src|href)=["']([^"']+)["']""", text)
    return found


def test_readme_is_a_front_door() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines"
    headings = [ln[3:] for ln in prose(README.read_text()) if ln.startswith("## ")]
    for wanted in QUICK_STARTS:
        assert wanted in headings, (wanted, headings)
    long = [i + 1 for i, ln in enumerate(lines) if len(ln) > 200]
    assert not long, f"README.md lines over 200 characters: {long}"


def test_no_page_needs_pythonpath() -> None:
    for page in PAGES:
        assert "PYTHONPATH" not in page.read_text(), page


def test_every_docs_page_says_what_it_is_for() -> None:
    for page in sorted(DOCS.glob("*.md")):
        paragraphs = page.read_text().split("\n\n")
        assert paragraphs[0].startswith("# "), page
        assert paragraphs[1].startswith("What this page is for: "), page


def test_every_relative_link_resolves() -> None:
    broken, checked = [], 0
    for page in PAGES:
        for target in links(page):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):        # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            checked += 1
            if not dest.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)
    assert checked > 40          # the pages do link: the check is not vacuous


# ---- the README's code blocks -------------------------------------------------------------
@pytest.fixture(scope="module")
def fresh_checkout(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A working directory with a fresh .venv (the pinned runtime set and the package installed
    from a copy of scripts/) and target/fmu -> the built FMUs."""
    fmu_dir = FMU_PATH.parent
    for needed in (fmu_dir / "GearPair.fmu", fmu_dir / "fmi3" / "GearPair.fmu",
                   fmu_dir / "ssp" / "Drivetrain.ssp"):
        if not needed.is_file():
            pytest.fail(f"{needed} does not exist; build the FMUs with ./scripts/build-fmu",
                        pytrace=False)
    work = tmp_path_factory.mktemp("readme")
    src = work.parent / f"{work.name}-package"
    shutil.copytree(ROOT / "scripts", src, ignore=shutil.ignore_patterns(
        "__pycache__", "build", "*.egg-info", "bench", ".mypy_cache"))
    (work / "target").mkdir()
    (work / "target" / "fmu").symlink_to(fmu_dir.resolve())
    venv = work / ".venv"
    env = _clean_env()
    for command in ([sys.executable, "-m", "venv", str(venv)],
                    [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "-r",
                     str(ROOT / "scripts" / "requirements.txt")],
                    [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet",
                     "--no-deps", "--no-build-isolation", str(src)]):
        p = subprocess.run(command, env=env, cwd=work, capture_output=True, text=True,
                           timeout=900)
        assert p.returncode == 0, p.stdout + p.stderr
    assert (venv / "bin" / "gearpair").is_file()
    return work


def _clean_env() -> dict[str, str]:
    """This environment without anything that would point into the source tree or at the FMUs:
    the blocks must find everything as a user's shell would."""
    drop = {"PYTHONPATH", "GEARPAIR_FMU", "GEARPAIR_FMU_DIR", "VIRTUAL_ENV", "PYTHONHOME"}
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if not p.startswith(str(ROOT)))
    return env


def written_files(code: str) -> list[str]:
    """The files a shell block says it writes (-o, --csv, --png; -o PREFIX of a study writes
    PREFIX.json)."""
    joined = code.replace("\\\n", " ")
    return re.findall(r"(?:^|\s)(?:-o|--out|--csv|--png)\s+(\S+)", joined)


def _refuse(name: str) -> None:
    raise ValueError(f"not strict JSON: {name}")


def test_readme_code_blocks_run_as_written(fresh_checkout: Path) -> None:
    blocks = [(lang, code) for lang, code in code_blocks(README.read_text())
              if lang in RUNNABLE]
    assert sum(lang == "python" for lang, _ in blocks) >= 1
    assert sum(lang == "sh" for lang, _ in blocks) >= 2
    env = dict(_clean_env(), QUICK="1")
    for i, (lang, code) in enumerate(blocks):
        if lang == "python":
            script = fresh_checkout / f"block{i}.py"
            script.write_text(code)
            command = [str(fresh_checkout / ".venv" / "bin" / "python"), str(script)]
        else:
            command = ["bash", "-euo", "pipefail", "-c", code]
        p = subprocess.run(command, env=env, cwd=fresh_checkout, capture_output=True,
                           text=True, timeout=900)
        assert p.returncode == 0, f"block {i} ({lang}):\n{code}\n{p.stdout}\n{p.stderr}"
        for name in written_files(code) if lang != "python" else []:
            path = fresh_checkout / name
            if not path.suffix:                    # a study's -o PREFIX
                path = path.with_suffix(".json")
            assert path.is_file() and path.stat().st_size > 0, (name, code)
            if path.suffix == ".json":
                meta = json.loads(path.read_text(), parse_constant=_refuse)["meta"]
                assert meta["command"].startswith("gearpair "), meta["command"]
                assert meta["fmu_sha256"], path
        if lang == "python":
            assert "largest Lyapunov exponent" in p.stdout, p.stdout

"""The classes and verdicts of two results directories of ``gearpair reproduce``, compared: the
check that a change of how the runs are made (the ensemble FMU against the single GearPair FMU,
a new driver, another schedule) left the science alone.

Every record with a motion class in every JSON file (the sweeps, the continuation, the initial
conditions, the phases, the spot points and their evidence runs) is compared by where it is in
its file, and every claim's verdict of the report (``report.evaluate``) by the claim.
"""

from __future__ import annotations

import json
import os
from typing import Any

from .report import Data, evaluate


def classes(out: str) -> dict[str, str]:
    """The class of every record in the JSON files of ``out``, by file and place in it."""
    found: dict[str, str] = {}

    def walk(node: Any, where: str) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("class"), str):
                found[where] = node["class"]
            for key, value in node.items():
                walk(value, f"{where}/{key}")
        elif isinstance(node, list):
            for i, value in enumerate(node):
                walk(value, f"{where}[{i}]")

    for name in sorted(os.listdir(out)):
        if name.endswith(".json"):
            with open(os.path.join(out, name)) as f:
                walk(json.load(f).get("records", []), name)
    return found


def verdicts(out: str) -> dict[str, str]:
    """The report's verdict of every claim (``report.evaluate`` on the data in ``out``)."""
    return {cid: verdict for cid, _, _, verdict, _ in evaluate(Data(out))}


def differences(a: str, b: str) -> list[str]:
    """Where two results directories differ in a class or a verdict (one line each; empty:
    none)."""
    out = []
    for what, got in (("class", (classes(a), classes(b))), ("verdict", (verdicts(a),
                                                                         verdicts(b)))):
        first, second = got
        for key in sorted(set(first) | set(second)):
            if first.get(key) != second.get(key):
                out.append(f"{what} of {key}: {first.get(key)} vs {second.get(key)}")
    return out

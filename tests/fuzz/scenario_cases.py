"""Mutated scenarios: each case is one bundled scenario with one value changed (a type swap, an
extreme, a deletion) or one ``extends`` trick, written as TOML into a case folder. The list is a
function of the seed only."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
BASES = {
    "coast": SCENARIOS / "pslv_c25_coast.toml",
    "window": SCENARIOS / "pslv_c25_window.toml",
    "kalpana": SCENARIOS / "kalpana1_launch_window.toml",
    "training": SCENARIOS / "training" / "outlier_burst.toml",
}

DELETE = object()
TYPE_SWAPS: list[Any] = ["x", 1, 1.5, True, [1, 2], {"a": 1}, [], {}]
EXTREMES: list[Any] = [
    0,
    -1,
    0.0,
    -0.0,
    1e-300,
    -1e-300,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    2**63,
    -(2**63) - 1,
    10**30,
    "",
    "x" * 5000,
    "\x1b[31mred",
    "9999-12-31T23:59:59Z",
    "2262-04-12T00:00:00Z",
    [0] * 100_000,
    [math.nan, math.inf, -math.inf],
]
EXTENDS_TRICKS = [
    "absolute_bundled",  # allowed: the bundled tree
    "absolute_outside",
    "dotdot_escape",
    "cycle",
    "self",
    "dev_zero",
    "null_byte",
    "missing",
    "empty",
    "a_folder",
    "not_a_string",
    "too_deep",
    "proc_self",
    "control_chars",
]


def toml_value(value: Any) -> str:
    """Any value as one line of TOML (tables as inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string: \uXXXX escapes are the same
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    if hasattr(value, "isoformat"):
        return value.isoformat()
    raise TypeError(type(value))


def toml_text(doc: dict) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in doc.items())


def _leaves(value: Any, at: tuple = ()) -> list[tuple]:
    """Every path into ``value`` (tables, lists and their items, scalars)."""
    out = [at] if at else []
    if isinstance(value, dict):
        for k, v in value.items():
            out += _leaves(v, (*at, k))
    elif isinstance(value, list) and len(value) <= 50:
        for i, v in enumerate(value):
            out += _leaves(v, (*at, i))
    return out


def _set(doc: Any, path: tuple, new: Any) -> None:
    for key in path[:-1]:
        doc = doc[key]
    if new is DELETE:
        del doc[path[-1]]
    else:
        doc[path[-1]] = new


def _load(base: str) -> dict:
    doc = tomllib.loads(BASES[base].read_text(encoding="utf-8"))
    if "extends" in doc:  # the training files name their base relative to their folder
        doc["extends"] = str((BASES[base].parent / doc["extends"]).resolve())
    return doc


@dataclass(frozen=True)
class ScenarioCase:
    id: str
    base: str
    kind: str  # type | extreme | delete | extends
    path: tuple
    value: Any  # the new value (DELETE for a deletion), or the extends trick's name

    def write(self, folder: Path) -> Path:
        """The case's files in ``folder``; returns the file to validate."""
        folder.mkdir(parents=True, exist_ok=True)
        top = folder / "case.toml"
        if self.kind == "extends":
            doc = {"extends": _extends_target(self.value, folder, top), "name": "fuzz_case"}
            if self.path:  # the trick plus one override of a valid base
                doc[self.path[0]] = self.path[1]
            if self.value == "not_a_string":
                doc["extends"] = 5
            top.write_text(toml_text(doc), encoding="utf-8")
            return top
        doc = _load(self.base)
        _set(doc, self.path, DELETE if self.value is DELETE else copy.deepcopy(self.value))
        top.write_text(toml_text(doc), encoding="utf-8")
        return top


def _extends_target(trick: str, folder: Path, top: Path) -> str:
    coast = str(BASES["coast"])
    if trick == "absolute_bundled":
        return coast
    if trick == "absolute_outside":
        outside = folder.parent / f"{folder.name}_outside.toml"
        outside.write_text(BASES["coast"].read_text(encoding="utf-8"), encoding="utf-8")
        return str(outside)
    if trick == "dotdot_escape":
        return "../" * 12 + "etc/passwd"
    if trick == "cycle":
        (folder / "a.toml").write_text('extends = "b.toml"\n', encoding="utf-8")
        (folder / "b.toml").write_text('extends = "a.toml"\n', encoding="utf-8")
        return "a.toml"
    if trick == "self":
        return top.name
    if trick == "dev_zero":
        return "/dev/zero"
    if trick == "null_byte":
        return "a\0b.toml"
    if trick == "missing":
        return "missing.toml"
    if trick == "empty":
        return ""
    if trick == "a_folder":
        (folder / "sub").mkdir(exist_ok=True)
        return "sub"
    if trick == "too_deep":
        previous = coast
        for level in range(6):
            (folder / f"l{level}.toml").write_text(
                f"extends = {json.dumps(previous)}\n", encoding="utf-8"
            )
            previous = f"l{level}.toml"
        return previous
    if trick == "proc_self":
        return "/proc/self/environ"
    if trick == "control_chars":
        return "\x1b[2J\x07.toml"
    return coast  # not_a_string: replaced after


def scenario_cases(seed: int, n: int) -> list[ScenarioCase]:
    """``n`` cases: every extends trick (alone and with one override), then single-value
    mutations drawn with ``numpy.random.default_rng(seed)`` over the four bases."""
    rng = np.random.default_rng(seed)
    cases: list[ScenarioCase] = []
    for trick in EXTENDS_TRICKS:
        cases.append(ScenarioCase(f"extends-{trick}", "coast", "extends", (), trick))
        cases.append(
            ScenarioCase(
                f"extends-{trick}-override",
                "coast",
                "extends",
                ("coast", {"end_s": float(rng.choice([-1.0, 1e308, 605.0]))}),
                trick,
            )
        )
    leaves = {base: _leaves(_load(base)) for base in BASES}
    kinds = ["type", "extreme", "extreme", "delete"]
    while len(cases) < n:
        base = str(rng.choice(list(BASES)))
        path = leaves[base][int(rng.integers(len(leaves[base])))]
        kind = kinds[int(rng.integers(len(kinds)))]
        if kind == "type":
            value = TYPE_SWAPS[int(rng.integers(len(TYPE_SWAPS)))]
        elif kind == "extreme":
            value = EXTREMES[int(rng.integers(len(EXTREMES)))]
        else:
            value = DELETE
        shown = "del" if value is DELETE else repr(value)[:24]
        where = ".".join(map(str, path))
        cases.append(
            ScenarioCase(f"{len(cases):03d}-{base}-{kind}-{where}={shown}", base, kind, path, value)
        )
    return cases

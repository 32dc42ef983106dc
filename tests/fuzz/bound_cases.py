"""Scenarios at their bounds, to be RUN (issue #12): each case is one of the fuzz suite's short
scenarios (:data:`BASES`) with one bounded number set to its bound, or just inside it for a
strict one. The bounds are read from the scenario models themselves (pydantic's ``ge`` / ``gt``
/ ``le`` / ``lt`` and :func:`~ops_replay.scenario.fields.at_most`), plus the bounds that
validators compute from several fields (sample and step counts, vector norms, floors) — those
listed by hand in :func:`_derived`, each at the value that puts its count or norm on the bound.
The whole list is a function of the bases only; the suite runs every derived case and a seeded
selection of the declared ones (:mod:`.test_fuzz_bounds`)."""

from __future__ import annotations

import copy
import math
import types
import typing
from dataclasses import dataclass
from datetime import date, timedelta
from pathlib import Path
from typing import Any

import annotated_types
from pydantic import AfterValidator, BaseModel
from pydantic.fields import FieldInfo

from ops_replay.scenario import fields as F
from ops_replay.scenario import kalpana as K
from ops_replay.scenario import pslv_coast as C
from ops_replay.scenario import pslv_window as W
from ops_replay.scenario.loading import read_scenario_table

from .cases import MAX_LINE, run_case
from .harness import run_many
from .scenario_cases import toml_text

HERE = Path(__file__).resolve().parent
BASES = {
    "coast": HERE / "short_coast.toml",
    "window": HERE / "short_window.toml",
    "kalpana": HERE / "short_kalpana.toml",
}
MODELS: dict[str, type[BaseModel]] = {
    "coast": C.Scenario,
    "window": W.PslvWindowScenario,
    "kalpana": K.KalpanaScenario,
}
INSIDE = 1e-6
"""How far inside a strict bound (``gt`` / ``lt``) a case goes, relative to the bound (to its
millionth of 1e-3 at least: ``gt = 0`` becomes 1e-9)."""


@dataclass(frozen=True)
class BoundCase:
    id: str
    base: str
    path: tuple  # into the scenario's table, extends merged
    value: Any
    bound: str  # what bound the value sits on, for messages
    heavy: bool = False  # a size bound: a run at it costs seconds (see test_fuzz_bounds)

    def doc(self) -> dict:
        doc = base_doc(self.base)
        target = doc
        for key in self.path[:-1]:
            target = target[key]
        target[self.path[-1]] = copy.deepcopy(self.value)
        return doc

    def write(self, folder: Path) -> Path:
        """The case's scenario file in ``folder`` (created); returns its path."""
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "case.toml"
        path.write_text(toml_text(self.doc()), encoding="utf-8")
        return path


_DOCS: dict[str, dict] = {}


def base_doc(base: str) -> dict:
    """The base scenario's table with its extends chain merged (a fresh copy)."""
    if base not in _DOCS:
        _DOCS[base], _ = read_scenario_table(BASES[base])
    return copy.deepcopy(_DOCS[base])


# --- the bounds the models declare -----------------------------------------------------------


def _constraints(metadata: list) -> dict[str, float]:
    """``{"ge"|"gt"|"le"|"lt": bound}`` from pydantic metadata (``at_most`` is ``le``)."""
    out: dict[str, float] = {}
    for m in metadata:
        if isinstance(m, FieldInfo):
            out |= _constraints(m.metadata)
        elif isinstance(m, annotated_types.Ge):
            out["ge"] = m.ge
        elif isinstance(m, annotated_types.Gt):
            out["gt"] = m.gt
        elif isinstance(m, annotated_types.Le):
            out["le"] = m.le
        elif isinstance(m, annotated_types.Lt):
            out["lt"] = m.lt
        elif isinstance(m, AfterValidator) and hasattr(m.func, "at_most"):
            out["le"] = m.func.at_most
    return out


def _field_type(tp: Any, metadata: list, path: tuple) -> tuple[Any, dict[str, float]] | None:
    """The (type, constraints) of the leaf ``path`` leads to from ``tp``; None if it leads
    nowhere the models describe."""
    metadata = list(metadata)
    while typing.get_origin(tp) is typing.Annotated:
        tp, *more = typing.get_args(tp)
        metadata += more
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if arg is not type(None):
                got = _field_type(arg, metadata, path)
                if got is not None:
                    return got
        return None
    if not path:
        return tp, _constraints(metadata)
    key, rest = path[0], path[1:]
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        info = tp.model_fields.get(key) if isinstance(key, str) else None
        return None if info is None else _field_type(info.annotation, info.metadata, rest)
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is list and isinstance(key, int):
        return _field_type(args[0], [], rest)
    if origin is dict and isinstance(key, str):
        return _field_type(args[1], [], rest)
    return None


def _leaves(value: Any, at: tuple = ()) -> list[tuple[tuple, Any]]:
    """(path, number) of every number in the table; of a list of tables, the first item's."""
    if isinstance(value, dict):
        return [x for k, v in value.items() for x in _leaves(v, (*at, k))]
    if isinstance(value, list):
        if value and all(isinstance(v, dict) for v in value):
            return _leaves(value[0], (*at, 0))
        return [x for i, v in enumerate(value) for x in _leaves(v, (*at, i))]
    if isinstance(value, int | float) and not isinstance(value, bool):
        return [(at, value)]
    return []


def _inside(bound: float, direction: int) -> float:
    return bound + direction * INSIDE * max(abs(bound), 1e-3)


def _declared(base: str) -> list[BoundCase]:
    out = []
    for path, value in _leaves(base_doc(base)):
        got = _field_type(MODELS[base], [], path)
        if got is None:
            continue
        tp, bounds = got
        for kind, bound in sorted(bounds.items()):
            if tp is int or (isinstance(value, int) and float(bound).is_integer()):
                new: Any = int(bound) + {"gt": 1, "lt": -1}.get(kind, 0)
            elif kind in ("ge", "le"):
                new = float(bound)
            else:
                new = _inside(bound, 1 if kind == "gt" else -1)
            out.append(_case(base, path, new, f"{kind} {bound:g}"))
    return out


# --- the bounds validators compute ------------------------------------------------------------


def _scaled(vector: list[float], norm: float) -> list[float]:
    length = math.sqrt(sum(x * x for x in vector))
    return [x * norm / length for x in vector]


def _derived(base: str) -> list[BoundCase]:
    doc = base_doc(base)
    out: list[BoundCase] = []

    def add(path: tuple, value: Any, bound: str, heavy: bool = False) -> None:
        out.append(_case(base, path, value, bound, heavy))

    if base in ("coast", "window"):
        r, v = doc["burnout_state"]["r_m"], doc["burnout_state"]["v_m_s"]
        # just inside: a norm computed from the scaled components may round across the bound
        up, down = 1.0 + INSIDE, 1.0 - INSIDE
        add(("burnout_state", "r_m"), _scaled(r, F.POLAR_RADIUS_M * up), "|r| = polar radius")
        add(("burnout_state", "r_m"), _scaled(r, C.MAX_RADIUS_M * down), "|r| = 1e9 m")
        add(("burnout_state", "v_m_s"), _scaled(v, C.MIN_SPEED_M_S * up), "|v| = 100 m/s")
        add(("burnout_state", "v_m_s"), _scaled(v, C.MAX_SPEED_M_S * down), "|v| = 20 km/s")
        add(("visibility", "edge_tolerance_s"), 1e-6, "floor 1e-6 s")
    if base == "coast":
        coast = doc["coast"]
        span = coast["end_s"] - coast["start_s"]
        rate = coast["sample_rate_hz"]
        add(("extrapolation", "step_s"), span / C.MAX_STEPS, "extrapolation steps", True)
        add(("coast", "end_s"), coast["start_s"] + C.MAX_SAMPLES / rate, "coast samples", True)
        add(("coast", "end_s"), C.MAX_FLIGHT_S, "flight time")
        rate_at_bound = min(C.MAX_SAMPLE_RATE_HZ, C.MAX_SAMPLES / span)
        add(("coast", "sample_rate_hz"), rate_at_bound, "sample rate", True)
    if base == "window":
        burn = doc["burn"]
        first = date.fromisoformat(doc["window"]["first_date"])
        days = (date.fromisoformat(doc["window"]["last_date"]) - first).days + 1
        end = max(burn["separation_s"], burn["ignition_search_max_s"]) + burn["post_separation_s"]
        per_day = end - doc["burnout_state"]["t_s"]
        add(("burn", "sample_step_s"), days * per_day / W.MAX_TRAJECTORY_SAMPLES, "samples", True)
        add(("burn", "aop_tolerance_deg"), 1e-10, "floor 1e-10 deg")
        add(("ships", "sample_step_s"), 0.01, "floor 0.01 s")
        margin = doc["ships"]["margin_window_s"]
        add(("ships", "sample_step_s"), margin / ((W.MAX_EVENT_SAMPLES - 1) // 2), "event samples")
        add(("ships", "grid_step_deg"), _grid_step_for(doc, W.MAX_CELLS), "cells a box", True)
        last = (first + timedelta(days=W.MAX_DAYS - 1)).isoformat()
        add(("window", "last_date"), last, "launch days", True)
    if base == "kalpana":
        scan = doc["year_scan"]
        span = scan["search_end_min_of_day"] - scan["search_start_min_of_day"]
        add(
            ("year_scan", "candidate_step_min"),
            span / (K.MAX_CANDIDATES / scan["days"] - 1),
            "candidates",
        )
        model = K.KalpanaScenario.validate_file(doc, BASES[base], "")
        per_step = (model.period_s() + 120.0 * doc["eclipse"]["search_half_span_min"]) / (
            K.MAX_SENSOR_SAMPLES
        )
        candidates = scan["days"] * (span / scan["candidate_step_min"] + 1)
        add(("sensor", "step_s"), candidates * per_step, "sensor samples", True)
        per_candidate = model.period_s() + 120.0 * doc["eclipse"]["search_half_span_min"]
        wanted = K.MAX_SENSOR_SAMPLES * doc["sensor"]["step_s"] / per_candidate
        add(
            ("year_scan", "candidate_step_min"),
            span / (wanted / scan["days"] - 1),
            "sensor samples (candidates)",
            True,
        )
    return out


def _grid_step_for(doc: dict, cells: int) -> float:
    """The smallest grid step at which no box has more than ``cells`` cells (bisection on the
    model's own count, :meth:`~ops_replay.scenario.pslv_window.ShipsSpec.cells`)."""
    spec = W.ShipsSpec.model_validate(doc["ships"])
    lo, hi = 1e-4, 5.0
    for _ in range(60):
        mid = (lo + hi) / 2
        trial = spec.model_copy(update={"grid_step_deg": mid})
        if max(trial.cells(b) for b in spec.terminals) <= cells:
            hi = mid
        else:
            lo = mid
    return hi


def _case(base: str, path: tuple, value: Any, bound: str, heavy: bool = False) -> BoundCase:
    where = ".".join(map(str, path))
    shown = f"{value:.6g}" if isinstance(value, float) else str(value)[:24]
    return BoundCase(f"{base}-{where}={shown}", base, path, value, bound, heavy)


def bound_cases() -> list[BoundCase]:
    """Every case of every base, in a fixed order (declared bounds, then derived ones)."""
    cases: list[BoundCase] = []
    seen: set[str] = set()
    for base in BASES:
        for case in (*_declared(base), *_derived(base)):
            if case.id not in seen:
                seen.add(case.id)
                cases.append(case)
    return cases


def derived_cases() -> list[BoundCase]:
    """The cases of the bounds validators compute (sizes, norms, floors), every base; a size
    case replaces a declared one of the same id (it is heavy)."""
    derived = {c.id: c for base in BASES for c in _derived(base)}
    return [derived.get(c.id, c) for c in bound_cases() if c.id in derived]


def run_bound_cases(cases: list[BoundCase], folder) -> list[tuple]:
    """Each case's file written under ``folder`` and run (:func:`.cases.run_case`), two at a
    time; (path, result) per case."""
    jobs, where = [], []
    for i, case in enumerate(cases):
        path = case.write(folder / f"{i:03d}")
        jobs.append((run_case, (str(path), str(folder / f"{i:03d}" / "out"))))
        where.append(path)
    return list(zip(where, run_many(jobs), strict=True))


def check_run(case: BoundCase, path, got: dict) -> None:
    """Exit 0 with a finite summary and nothing on stderr, or exit 2 with one line naming the
    file and nothing written; no traceback, timeout or memory failure."""
    assert got["outcome"] == "exit", (case.bound, got)
    err = got["err"]
    assert "Traceback" not in err, err
    assert got["code"] in (0, 2), err
    if got["code"] == 0:
        assert err == "", err
        assert got["summaries"] == 1, got["written"]
        assert got["non_finite"] == [], got["non_finite"]
    else:
        lines = err.splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith(f"ops-replay: {path}: "), lines[0]
        assert len(lines[0]) <= MAX_LINE, len(lines[0])
        assert got["written"] == [], got["written"]  # refused before any output

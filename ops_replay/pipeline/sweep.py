"""Sweeps (issue #15 §3): ``ops-replay sweep SCENARIO --over KEY=v1,v2,… [--over …]
[--runs N]`` runs the scenario — and, with ``--runs``, its Monte Carlo — for every combination
of the swept values, on the campaign engine, and writes one table (a row per combination with
its key figures) and one recording of the figures against the combinations.

A KEY is a dotted path into the scenario's table as the file states it with its ``extends``
chain merged (``tracking.sigma_az_mrad``, ``burn.truth_thrust_error_fraction``,
``epoch.liftoff_utc``); an integer part indexes an array of tables (``stations.6.lat_deg``).
Each value is read as a TOML value (``1e-7``, ``true``, ``"2013-11-06T09:08:00Z"``), else as a
string. Everything is checked before anything runs, in one line naming the key: the key must
name a value the scenario has (not a table), each value must pass the study's schema on its
own, and every combination must pass it too; at most :data:`MAX_COMBINATIONS` combinations
(counted before any is made) and :data:`MAX_CAMPAIGN_RUNS` Monte Carlo runs in all.

Each combination's scenario keeps the file's name and seed (the same random draws for every
combination: common random numbers, so differences are the swept values'), and its hash is
the file's with the combination appended.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import math
import tomllib
from collections.abc import Callable
from fnmatch import fnmatch
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError, ScenarioError, UserError
from ..products.sweep import SweepProducts
from . import numeric_boundary, run_info, study_of

MAX_COMBINATIONS = 10_000
MAX_VALUES = 1_000
MAX_CAMPAIGN_RUNS = 1_000_000

# The key figures of a Monte Carlo (montecarlo.json), as glob patterns on the dotted keys of its
# numbers; a run's are its study's (``sweep_figures`` in the registry).
MC_FIGURES = (
    "filters.*.*.pos_rms_m",
    "filters.*.*.vel_rms_m_s",
    "filters.*.*.nis_mean",
    "filters.*.*.nees_pos_mean",
    "filters.*.*.inside_3sigma.*",
    "filters.*.*.consistency.*.frac_inside",
)
_NOT_FIGURES = ("schema_version", "seed")


class SweepError(UserError):
    """A sweep refused before it starts (one line naming the key; exit 2)."""


def parse_over(items: list[str]) -> list[tuple[str, list[Any]]]:
    """``KEY=v1,v2,…`` items → [(key, values)], each key once, each list non-empty; the count
    of combinations bounded before any is formed."""
    out: list[tuple[str, list[Any]]] = []
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise SweepError(f"--over: expected KEY=V1,V2,... (got {item!r})")
        if any(k == key for k, _ in out):
            raise SweepError(f"--over {key}: the key is given twice")
        parts = text.split(",")
        if len(parts) > MAX_VALUES:
            raise SweepError(f"--over {key}: {len(parts):,} values; at most {MAX_VALUES:,} per key")
        values = [_value(key, p) for p in parts]
        if len(set(map(repr, values))) != len(values):
            raise SweepError(f"--over {key}: a value is given twice ({text!r})")
        out.append((key, values))
    count = math.prod(len(v) for _, v in out)
    if count > MAX_COMBINATIONS:
        shape = " × ".join(f"{len(v):,}" for _, v in out)
        raise SweepError(
            f"--over: {count:,} combinations ({shape}) exceed the bound of "
            f"{MAX_COMBINATIONS:,} combinations a sweep"
        )
    return out


def _value(key: str, text: str) -> Any:
    text = text.strip()
    if not text:
        raise SweepError(f"--over {key}: an empty value")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _locate(data: Any, key: str) -> tuple[Any, str | int]:
    """The container holding ``key``'s last part, and that part; a key the scenario does not
    state as a value is refused naming what is there."""
    parts = key.split(".")
    node = data
    for depth, part in enumerate(parts):
        here = ".".join(parts[:depth]) or "the scenario"
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise SweepError(
                    f"--over {key}: {here} is a list of {len(node)} tables; expected an index "
                    f"0 to {len(node) - 1} (got {part!r})"
                )
            index: str | int = int(part)
        elif isinstance(node, dict):
            if part not in node:
                known = ", ".join(sorted(node)[:12])
                raise SweepError(f"--over {key}: not a key of the scenario ({here} has {known})")
            index = part
        else:
            raise SweepError(f"--over {key}: {here} is a value, not a table")
        if depth == len(parts) - 1:
            leaf = node[index]
            if isinstance(leaf, dict) or (
                isinstance(leaf, list) and leaf and isinstance(leaf[0], dict)
            ):
                raise SweepError(f"--over {key}: names a table, not a value")
            return node, index
        node = node[index]
    raise AssertionError("unreachable")


def variants(path: Path, over: list[tuple[str, list[Any]]], seed: int | None = None):
    """Every combination's validated scenario, in product order (the last key fastest);
    anything refused names the key (and the value, and what the schema expected)."""
    from pydantic import ValidationError

    from ..scenario import loading
    from ..scenario.messages import describe_errors

    data, raw = loading.read_scenario_table(path)
    model = loading._study_model(data.get("study"))
    for key, _ in over:
        _locate(data, key)
    base_sha = hashlib.sha256(raw).hexdigest()

    def build(assign: list[tuple[str, Any]]):
        d = copy.deepcopy(data)
        for key, value in assign:
            node, index = _locate(d, key)
            node[index] = value
        tag = "\0".join(f"{k}={v!r}" for k, v in assign).encode()
        sha = hashlib.sha256(raw + b"\0sweep\0" + tag).hexdigest()
        try:
            sc = model.validate_file(d, Path(path), sha if assign else base_sha)
        except ValidationError as err:
            shown = ", ".join(f"{k}={v!r}" for k, v in assign)
            raise SweepError(f"{path}: --over {shown}: {describe_errors(err, model)}") from None
        return sc.with_seed(seed) if seed is not None else sc

    for key, values in over:  # each value alone first: the one-line error names its key
        for value in values:
            build([(key, value)])
    keys = [k for k, _ in over]
    return keys, [
        (combo, build(list(zip(keys, combo, strict=True))))
        for combo in itertools.product(*(v for _, v in over))
    ]


def flat_numbers(tree: Any, prefix: str = "") -> dict[str, float]:
    """Every number (not a bool) of a JSON-like tree under its dotted key; lists are left out."""
    out: dict[str, float] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out |= flat_numbers(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        out[prefix] = float(tree)
    return out


def select(numbers: dict[str, float | None], patterns: tuple[str, ...] | None) -> dict:
    if patterns is None:
        return {k: v for k, v in numbers.items() if k not in _NOT_FIGURES}
    return {k: v for k, v in numbers.items() if any(fnmatch(k, p) for p in patterns)}


def _null_leaves(tree: Any, prefix: str = "") -> list[str]:
    if isinstance(tree, dict):
        return [
            k
            for key, v in tree.items()
            for k in _null_leaves(v, f"{prefix}.{key}" if prefix else key)
        ]
    return [prefix] if tree is None else []


def run_figures(sc) -> dict[str, float | None]:
    """One combination's run: the study's products built (no output written) and its key
    figures (``None`` where the summary has none)."""
    study = study_of(sc)
    products = numeric_boundary(sc, study.load("build"))
    summary = products.summary.model_dump()
    numbers: dict[str, float | None] = dict(flat_numbers(summary))
    numbers |= {k: None for k in _null_leaves(summary)}
    return select(numbers, study.sweep_figures)


def execute_sweep(
    scenario: str | None,
    over_items: list[str],
    out_dir: Path,
    seed: int | None = None,
    runs: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
) -> int:
    """The ``sweep`` command: checks everything, then runs every combination on the engine and
    writes ``<out>/<name>/sweep.parquet`` and ``<out>/<name>_sweep.rrd``."""
    from ..report.progress import progress_bar, say
    from ..scenario import DEFAULT_SCENARIO_PATH
    from ..sinks.atomic import check_output_folder, check_output_path
    from ..sinks.rerun.sweep import write_recording
    from ..sinks.tables_sweep import write_sweep_table
    from .engine import open_engine

    path = Path(scenario) if scenario is not None else DEFAULT_SCENARIO_PATH
    over = parse_over(over_items)
    if seed is not None and not 0 <= seed <= 2**63 - 1:
        raise ScenarioError(f"--seed: expected an integer from 0 to 2**63 - 1 (got {seed})")
    keys, combos = variants(path, over, seed)
    first = combos[0][1]
    if runs is not None:
        study = study_of(first)
        if study.montecarlo_summary is None:
            raise SweepError(
                f"{path}: --runs: a Monte Carlo runs on pslv_coast scenarios; this one is "
                f"study {first.study!r}"
            )
        if len(combos) * runs > MAX_CAMPAIGN_RUNS:
            raise SweepError(
                f"--runs: {len(combos):,} combinations × {runs:,} runs = "
                f"{len(combos) * runs:,} runs exceed the bound of {MAX_CAMPAIGN_RUNS:,}"
            )
        for _, sc in combos:
            if sc.tracking is None:
                raise SweepError(f"{path}: --runs: the scenario has no [tracking] table")
    out_dir = Path(out_dir)
    rrd_path = out_dir / f"{first.name}_sweep.rrd"
    table_dir = out_dir / first.name
    check_output_path(rrd_path)
    check_output_folder(table_dir)

    rows: list[dict[str, float | None]] = []
    total = len(combos) * (1 + (runs or 0))
    with open_engine(workers, scheduler, say=None if quiet else say) as engine:
        with progress_bar(total, quiet=quiet, unit="runs") as advance:
            rows = _run_all(engine, combos, runs, advance)
    columns = sorted({k for r in rows for k in r})
    figures = {c: np.array([_num(r.get(c)) for r in rows]) for c in columns}
    info = run_info(first, 0)
    products = SweepProducts(info, tuple(keys), tuple(tuple(c) for c, _ in combos), figures, runs)
    try:
        table = write_sweep_table(products, table_dir)
        write_recording(products, rrd_path)
    except OSError as err:
        raise OutputError(f"{out_dir}: cannot write the sweep: {err.strerror or err}") from err
    if not quiet:
        print(
            f"sweep of {first.name}: {len(combos):,} combinations of {', '.join(keys)}"
            + (f", {runs:,} Monte Carlo runs each" if runs else "")
            + f"; wrote {table} and {rrd_path}"
        )
    return 0


def _num(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def _run_all(engine, combos, runs: int | None, advance: Callable[..., None]) -> list[dict]:
    """Each combination's run on the engine (a window of them in flight, results in order),
    then — with ``runs`` — each one's Monte Carlo, its batches on the same engine."""
    rows: list[dict | None] = [None] * len(combos)
    pending: dict[Any, int] = {}
    window = 2 * max(engine.workers, 1) + 1

    def what(h) -> str:
        return _label(combos[pending[h]][0])

    def collect(handles) -> None:
        for h in handles:
            i = pending.pop(h)
            figures = engine.result(h, f"combination {i + 1} ({_label(combos[i][0])})")
            rows[i] = {f"run.{k}": v for k, v in figures.items()}
            engine.release(h)
            advance("runs")

    for i, (_, sc) in enumerate(combos):
        pending[engine.submit(run_figures, sc, label="run")] = i
        while len(pending) >= window:
            collect(engine.wait_any(list(pending), what))
    while pending:
        collect(engine.wait_any(list(pending), what))
    if runs:
        from .montecarlo import run_campaign

        for i, (_, sc) in enumerate(combos):
            mc = run_campaign(sc, runs, engine=engine, progress=lambda k: advance("montecarlo", k))
            numbers: dict[str, float | None] = dict(flat_numbers(mc.summary.model_dump()))
            numbers |= {k: None for k in _null_leaves(mc.summary.model_dump())}
            rows[i] |= {f"mc.{k}": v for k, v in select(numbers, MC_FIGURES).items()}
    return [r or {} for r in rows]


def _label(combo: tuple) -> str:
    return ", ".join(repr(v) for v in combo)

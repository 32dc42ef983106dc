"""Reading a scenario file: TOML, ``extends`` with its merge, the schema chosen by ``study``,
the chain's SHA-256, and :func:`load_scenario`, which returns the validated scenario or raises a
one-line :class:`~ops_replay.errors.ScenarioError`."""

from __future__ import annotations

import hashlib
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ops_replay import studies
from ops_replay.errors import ScenarioError

from .fields import ScenarioFile
from .messages import describe_errors

__all__ = [
    "DEFAULT_SCENARIO_PATH",
    "MAX_EXTENDS_DEPTH",
    "MAX_SCENARIO_BYTES",
    "load_scenario",
    "read_scenario_table",
]

_DEFAULT_NAME = "pslv_c25_coast.toml"


def _default_scenario_path() -> Path:
    here = Path(__file__).resolve()
    source_tree = here.parents[2] / "scenarios" / _DEFAULT_NAME  # editable install / checkout
    if source_tree.exists():
        return source_tree
    bundled = here.parents[1] / "_scenarios" / _DEFAULT_NAME  # wheel: force-included by hatchling
    return bundled if bundled.exists() else source_tree


DEFAULT_SCENARIO_PATH: Path = _default_scenario_path()
"""The bundled PSLV-C25 long-coast scenario."""


# --- the schema of a study ---------------------------------------------------------------------


# Every study's scenario model, "module:Class", imported only when a file declares that study
# (so validating one study never imports another's code).
def _study_model(study: Any) -> type[ScenarioFile]:
    """The scenario model of the file's ``study``, from the study registry; a missing or
    unknown study falls back to the default study's model, whose ``study`` field then reports
    what was expected."""
    entry = studies.get(study) or studies.STUDIES[studies.DEFAULT_STUDY]
    return entry.load("scenario")


# --- the file and its extends chain ------------------------------------------------------------


MAX_SCENARIO_BYTES = 1024 * 1024
"""The largest scenario file read (1 MiB; the bundled ones are under 20 kB)."""


def _read_bytes(path: str | Path) -> bytes:
    """The bytes of a regular file of at most :data:`MAX_SCENARIO_BYTES`; a device, FIFO,
    directory or larger file is refused before anything is read (``/dev/zero`` never
    fills memory, a FIFO never blocks)."""
    shown = str(path)
    if "\0" in shown:
        raise ScenarioError(f"{shown!r}: cannot read scenario: a file name has no NUL character")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as err:
        raise ScenarioError(f"{shown}: cannot read scenario: {err.strerror or err}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ScenarioError(
                f"{shown}: cannot read scenario: expected a regular file "
                "(not a directory, device or pipe)"
            )
        if info.st_size > MAX_SCENARIO_BYTES:
            raise ScenarioError(
                f"{shown}: cannot read scenario: expected a file of at most "
                f"{MAX_SCENARIO_BYTES} bytes (1 MiB; it has {info.st_size})"
            )
        raw = b""
        while len(raw) <= MAX_SCENARIO_BYTES and (chunk := os.read(fd, 1 << 16)):
            raw += chunk
    finally:
        os.close(fd)
    if len(raw) > MAX_SCENARIO_BYTES:  # grew while read
        raise ScenarioError(
            f"{shown}: cannot read scenario: expected a file of at most "
            f"{MAX_SCENARIO_BYTES} bytes (1 MiB)"
        )
    return raw


def _read_toml(path: str | Path) -> tuple[dict[str, Any], bytes]:
    shown = str(path)
    raw = _read_bytes(path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ScenarioError(
            f"{shown}: cannot read scenario: not UTF-8 text "
            f"(byte 0x{raw[err.start]:02x} at offset {err.start})"
        ) from None
    try:
        return tomllib.loads(text), raw
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{shown}: not valid TOML: {err}") from None


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Tables merge key by key, recursively; anything else (numbers, strings, arrays — arrays of
    tables included) in ``over`` replaces the base's value."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


MAX_EXTENDS_DEPTH = 4
"""The longest ``extends`` chain: a file, its base, and up to 3 more bases."""


def extends_roots(top: Path) -> list[Path]:
    """The folders a chain starting at ``top`` may take its bases from (the ``extends``
    rule): the folder of ``top`` (the file named on the command line) and below; the nearest
    enclosing folder named ``scenarios`` (a project's scenario tree), and below; and the
    bundled scenarios of ops-replay (``scenarios/``), and below."""
    here = top.resolve().parent
    roots = [here]
    for folder in (here, *here.parents):
        if folder.name == "scenarios":
            roots.append(folder)
            break
    roots.append(DEFAULT_SCENARIO_PATH.resolve().parent)
    return roots


def _extends_target(path: Path, base_name: str, roots: list[Path]) -> Path:
    """The base file ``extends = base_name`` in ``path`` names (relative to ``path``'s
    folder, or absolute), if it resolves inside one of ``roots``; else a one-line error."""
    if "\0" in base_name or not base_name.strip():
        raise ScenarioError(
            f"{path}: extends: expected a scenario file name without NUL or control "
            f"characters (got {base_name!r})"
        )
    base_path = path.parent / base_name
    try:
        resolved = base_path.resolve()
    except (OSError, RuntimeError, ValueError) as err:
        raise ScenarioError(f"{path}: extends: cannot resolve {base_name!r}: {err}") from None
    if not any(resolved.is_relative_to(root) for root in roots):
        raise ScenarioError(
            f"{path}: extends: expected a file inside {' or '.join(str(r) for r in roots)} "
            f"(the scenario's folder, its scenarios tree or the bundled scenarios; "
            f"got {base_name!r}, which is {resolved})"
        )
    return base_path


def _resolve_extends(
    path: Path,
    data: dict[str, Any],
    raw: bytes,
    depth: int = 0,
    chain: tuple[Path, ...] = (),
    roots: list[Path] | None = None,
) -> tuple[dict[str, Any], bytes]:
    """A variant scenario names its base with ``extends = "base.toml"`` (relative to the
    variant's folder, inside the folders of :func:`extends_roots`) and states only what
    differs; tables merge key by key, except those it lists in ``replace = ["expect", ...]``,
    which it states whole. The bytes hashed are the whole chain's. A chain is at most
    :data:`MAX_EXTENDS_DEPTH` bases long and has no cycle."""
    roots = roots if roots is not None else extends_roots(path)
    chain = (*chain, path.resolve())
    base_name = data.pop("extends", None)
    replace = data.pop("replace", [])
    if base_name is None:
        if replace:
            raise ScenarioError(f"{path}: replace: expected only with extends")
        return data, raw
    if not (isinstance(replace, list) and all(isinstance(k, str) for k in replace)):
        raise ScenarioError(f"{path}: replace: expected a list of table names (got {replace!r})")
    if not isinstance(base_name, str):
        raise ScenarioError(f"{path}: extends: expected a scenario file name (got {base_name!r})")
    base_path = _extends_target(path, base_name, roots)
    if base_path.resolve() in chain:
        cycle = " -> ".join(p.name for p in (*chain, base_path.resolve()))
        raise ScenarioError(f"{path}: extends: expected no cycle of extends (got {cycle})")
    if depth >= MAX_EXTENDS_DEPTH:
        raise ScenarioError(
            f"{path}: extends: expected at most {MAX_EXTENDS_DEPTH} levels of extends "
            f"(the chain {' -> '.join(p.name for p in chain)} goes on to {base_name!r})"
        )
    base, base_raw = _read_toml(base_path)
    base, base_raw = _resolve_extends(base_path, base, base_raw, depth + 1, chain, roots)
    for key in replace:
        base.pop(key, None)
    return _merge(base, data), base_raw + b"\0" + raw


def read_scenario_table(path: str | Path) -> tuple[dict[str, Any], bytes]:
    """The file's table with its ``extends`` chain merged (what the schema validates) and the
    bytes hashed for :attr:`~ops_replay.scenario.fields.ScenarioFile.sha256`."""
    data, raw = _read_toml(path)
    return _resolve_extends(Path(path), data, raw)


def load_scenario(path: str | Path) -> ScenarioFile:
    """Read, parse and validate a scenario file; any problem is a one-line ScenarioError."""
    shown = str(path)
    data, raw = read_scenario_table(path)
    model = _study_model(data.get("study") if isinstance(data, dict) else None)
    try:
        scenario = model.validate_file(data, Path(path), hashlib.sha256(raw).hexdigest())
    except ValidationError as err:
        raise ScenarioError(f"{shown}: {describe_errors(err, model)}") from None
    _check_expect_keys(scenario, shown)
    return scenario


def _check_expect_keys(
    scenario: ScenarioFile, shown: str, tables: tuple[str, ...] | None = None
) -> None:
    """Every ``[expect]`` / ``[expect_montecarlo]`` key names a number of the study's summary
    schema (its typed summary model), checked before anything runs: a typo is bad input, never
    a pass or a failure found after a whole run. With ``tables``, only those tables, and their
    keys' station, filter, chain and model names against the scenario's own."""
    from ..products.summary import require_expect_keys

    study = studies.STUDIES[scenario.study]
    names = scenario.expect_names() if tables is not None else None
    for table, part in study.expect_tables():
        bounds = getattr(scenario, table, None)
        if bounds and (tables is None or table in tables):
            require_expect_keys(study.load(part), bounds, shown, table, names)


def require_bound_names(
    scenario: ScenarioFile, tables: tuple[str, ...] = ("expect", "expect_montecarlo")
) -> None:
    """The station, filter, chain and model names of ``tables``' keys are the scenario's own,
    or one :class:`ScenarioError` naming each that is not — for ``validate`` and, before the
    work, for a ``--check`` run of the table it will check. Not at load: a scenario that
    ``extends`` another with fewer filters inherits bounds it cannot delete, which only matter
    when they are checked."""
    _check_expect_keys(scenario, str(scenario.path), tables)

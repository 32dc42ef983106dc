"""Pipelines: a study's products built from its scenario, handed to its sinks.

:func:`execute` runs any study of the registry (:mod:`ops_replay.studies`): the study's
``build`` makes the products, and :func:`run_study` — the one sequence every run and replay
goes through — writes ``<out>/<name>/`` tables and ``<out>/<name>.rrd``, prints the study's
summary, optionally streams to a viewer, and checks the scenario's ``[expect]`` bounds.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from .. import studies
from ..errors import OutputError, ScenarioError, UserError
from ..products import RunInfo
from ..products.summary import RunOutputs, non_finite_keys
from ..scenario import require_bound_names

DEFAULT_PORT = 9876


def study_of(sc: Any) -> studies.Study:
    """The registry entry of the scenario's study (the scenario layer accepted it)."""
    study = studies.get(sc.study)
    if study is None:  # the scenario layer validates ``study``: this is a bug, not bad input
        raise LookupError(f"study {sc.study!r} is not in the registry")
    return study


def run_info(sc: Any, liftoff_utc_ns: int, theta0_rad: float | None = None) -> RunInfo:
    """The identity of one run of ``sc`` (its name, hash, seed, study), at its epoch; with the
    lift-off frame's sidereal angle kind, θ₀, Earth rate and GM where the scenario has them."""
    epoch = getattr(sc, "epoch", None)
    constants = getattr(sc, "constants", None)
    return RunInfo(
        scenario_name=sc.name,
        scenario_hash=sc.sha256,
        seed=sc.seed,
        liftoff_utc_ns=int(liftoff_utc_ns),
        description=sc.description,
        study=sc.study,
        sidereal_angle=getattr(epoch, "sidereal_angle", "gmst"),
        theta0_rad=None if theta0_rad is None else float(theta0_rad),
        earth_rate_rad_s=getattr(constants, "earth_rate_rad_s", None),
        mu_m3_s2=getattr(constants, "mu_m3_s2", None),
    )


def execute(
    sc: Any,
    out_dir: Path,
    viewer: str | None = None,
    port: int = DEFAULT_PORT,
    quiet: bool = False,
    check: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
) -> int:
    """Run ``sc``'s study; returns the process exit code (0, or 1 when ``check`` finds a
    violated ``[expect]`` bound). A study over many days (``Study.engine``) runs its per-day
    work on the campaign engine when ``workers`` (≥ 2) or ``scheduler`` asks for it (issue
    #15), else in this process: its at most 30 days (the bundled 23 solve in ≈ 1 s) never
    repay a local cluster's start-up (≈ 2 s) on a small machine. The other studies run here
    (with their own fork pool) and refuse those options."""
    study = study_of(sc)
    if check:
        require_bound_names(sc, ("expect",))
    if not study.engine and (workers is not None or scheduler is not None):
        flag = "--workers" if workers is not None else "--scheduler"
        raise UserError(
            f"{flag}: a {study.name} run has no campaign work to distribute (it uses this "
            "machine's cores by itself); expected it only with montecarlo, sweep or a "
            f"study over many days ({', '.join(studies.with_engine())})"
        )
    if not study.engine or (scheduler is None and (workers or 1) == 1):
        products = run_study(sc, out_dir, viewer=viewer, port=port, quiet=quiet)
    else:
        from functools import partial

        from ..report.progress import say
        from .engine import open_engine

        with open_engine(workers, scheduler, say=None if quiet else say) as engine:
            build = partial(study.load("build"), engine=engine)
            products = run_study(sc, out_dir, build=build, viewer=viewer, port=port, quiet=quiet)
    return check_expectations(sc, products.summary.model_dump(), quiet) if check else 0


def run_study(
    sc: Any,
    out_dir: Path,
    *,
    build: Callable[..., Any] | None = None,
    amend: Callable[[], dict[str, Any]] | None = None,
    viewer: str | None = None,
    port: int = DEFAULT_PORT,
    quiet: bool = False,
) -> Any:
    """What every run and replay does: build the products with a progress bar (``build``: the
    study's own unless given, e.g. a replay's processing of its capture), put the output paths
    (and the summary sections ``amend()`` returns) into the typed summary, write
    ``<out>/<name>/`` tables and ``<out>/<name>.rrd``, print the summary, then (if asked)
    stream to a viewer. Returns the products."""
    from ..report.progress import progress_bar
    from ..sinks.atomic import atomic_group, check_output_folder, check_output_path, in_group

    study = study_of(sc)
    build = build or study.load("build")
    write_tables = study.load("tables")
    write_recording = study.load("recording")
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"{out_dir}: cannot create the output directory: {err.strerror}") from err
    rrd_path = out_dir / f"{sc.name}.rrd"
    table_dir = out_dir / sc.name
    check_output_path(rrd_path)  # a symlink there: one line, exit 2, before any work
    check_output_folder(table_dir)
    with progress_bar(study.load("n_steps")(sc) + 2, quiet=quiet) as advance:
        products = numeric_boundary(sc, build, progress=advance)
        outputs = RunOutputs(rrd=str(rrd_path), tables=str(table_dir))
        summary = products.summary.replaced(outputs=outputs, **(amend() if amend else {}))
        bad = non_finite_keys(summary)
        if bad:  # nothing is written: a summary with NaN or inf would pass for a result
            more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
            raise ScenarioError(
                f"{sc.path}: the run gave a non-finite number for {bad[0]}{more} in "
                "summary.json; nothing was written (an input outside what the models hold?)"
            )
        products = replace(products, summary=summary)
        # The tables (polars, which releases the GIL) are written on a thread while this one
        # writes the recording: the two sinks read the same frozen products. They are one
        # atomic group: no file is named before all are complete, and a failure in either
        # sink (a numeric one is one line, exit 2) leaves none of them.
        from concurrent.futures import ThreadPoolExecutor

        existing = _folders(table_dir)
        try:
            with numeric_failures(sc, "while writing the outputs; nothing was written"):
                with atomic_group(), ThreadPoolExecutor(max_workers=1) as pool:
                    tables = pool.submit(in_group(write_tables, products, table_dir))
                    if viewer is None:
                        write_recording(products, rrd_path)
                    tables.result()  # re-raises the tables' failure
        except BaseException:
            _remove_new_empty_folders(table_dir, existing)  # its own (oem/, opm/), left empty
            raise
        advance("tables")
        advance("recording")
    if not quiet:
        study.load("printer")(products.summary.model_dump(), file=sys.stdout)
    if viewer is not None:  # streams to the viewer and writes the .rrd; "serve" blocks until ^C
        write_recording(products, rrd_path, viewer=viewer, port=port)
    return products


def _folders(folder: Path) -> set[str]:
    """The folders at and under ``folder`` now (none if it does not exist)."""
    import os

    if not folder.is_dir():
        return set()
    return {root for root, _d, _f in os.walk(folder, followlinks=False)}


def _remove_new_empty_folders(folder: Path, existing: set[str]) -> None:
    """After a failed write: remove the folders at and under ``folder`` that the run made
    (not in ``existing``) and that are empty, deepest first — never a file, never a folder
    that was there before."""
    import os

    if not folder.is_dir() or folder.is_symlink():
        return
    for root, _dirs, _files in os.walk(folder, topdown=False, followlinks=False):
        if root not in existing:
            with contextlib.suppress(OSError):
                os.rmdir(root)


_NUMERIC_LIBRARIES = ("numpy", "scipy")


def _raised_in_numeric_library(err: BaseException) -> bool:
    """Whether the innermost Python frame of ``err``'s traceback is numpy's or scipy's."""
    tb = err.__traceback__
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    return tb.tb_frame.f_globals.get("__name__", "").partition(".")[0] in _NUMERIC_LIBRARIES


@contextlib.contextmanager
def numeric_failures(sc: Any, where: str = "") -> Iterator[None]:
    """The numeric failures that bad input can still cause inside the block — the integrator
    giving up, a singular matrix, an overflow, a floating-point error, a ``ValueError`` raised
    by numpy or scipy — as one line naming the scenario (a ``ScenarioError``, exit 2); any
    other exception is a bug and keeps its traceback."""
    import numpy as np

    from ..core.dynamics import PropagationError

    try:
        yield
    except (
        PropagationError,
        np.linalg.LinAlgError,
        OverflowError,
        FloatingPointError,
        ValueError,
    ) as err:
        plain = not isinstance(err, PropagationError | np.linalg.LinAlgError)
        if isinstance(err, ValueError) and plain and not _raised_in_numeric_library(err):
            raise
        if isinstance(err, PropagationError):
            kind = "the trajectory could not be propagated"
        elif isinstance(err, np.linalg.LinAlgError):
            kind = "a matrix could not be inverted"
        elif isinstance(err, FloatingPointError):
            kind = "a floating-point operation failed"
        elif isinstance(err, OverflowError):
            kind = "a number overflowed"
        else:
            kind = "a numeric routine refused its input"
        raise ScenarioError(
            f"{sc.path}: {kind} ({type(err).__name__}: {err})"
            + (f" {where}" if where else "")
            + "; check the scenario's states, force model and sigmas"
        ) from None


def numeric_boundary(sc: Any, build: Callable[..., Any], **kwargs: Any) -> Any:
    """``build(sc, **kwargs)`` under :func:`numeric_failures`."""
    with numeric_failures(sc):
        return build(sc, **kwargs)


def check_expectations(sc: Any, summary: dict[str, Any], quiet: bool, table: str = "expect") -> int:
    """``--check``: the scenario's ``[expect]`` (or ``[expect_montecarlo]``) bounds against the
    summary; each violated bound printed on its own line (stderr); exit code 1 if any, else 0.
    A scenario without bounds is bad input for ``--check`` (exit 2): a check of nothing
    cannot fail."""
    from ..report.expect import report_expectations
    from . import expect

    bounds = getattr(sc, table, None) or {}
    if not bounds:
        raise ScenarioError(
            f"{sc.path}: {table}: expected a table of bounds for --check (the scenario has none)"
        )
    failures = expect.check(summary, bounds, source=str(sc.path), table=table)
    return report_expectations(failures, len(bounds), quiet)

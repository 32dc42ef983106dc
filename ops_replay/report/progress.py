"""The progress bar of a run's steps, or of a campaign's runs done / total (rich, on stderr),
and the engine's one line (:func:`say`)."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator


@contextlib.contextmanager
def progress_bar(
    total: int, quiet: bool = False, unit: str | None = None
) -> Iterator[Callable[..., None]]:
    """Yield ``advance(label, n=1)``; draws a bar on stderr unless quiet or stderr is not a
    terminal. With ``unit`` (e.g. ``"runs"``) the bar also shows ``done/total unit``."""
    if quiet or not sys.stderr.isatty():
        yield lambda _label, _n=1: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = [TextColumn("{task.description:<14}"), BarColumn()]
    if unit is not None:
        columns += [MofNCompleteColumn(), TextColumn(unit), TimeRemainingColumn()]
    with Progress(
        *columns,
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as prog:
        task = prog.add_task("running", total=total)

        def advance(label: str, n: int = 1) -> None:
            prog.update(task, advance=n, description=label)

        yield advance


def say(line: str) -> None:
    """One line of what the command is doing (the engine it runs on) on stderr."""
    print(line, file=sys.stderr, flush=True)

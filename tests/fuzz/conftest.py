"""The fuzz suite (issue #12 item 5): every test here is marked ``fuzz``; ``.ci/run`` runs it as
its own stage (``python -m pytest tests/fuzz -m fuzz``) and its other test stages skip it. The
seed is ``OPS_REPLAY_FUZZ_SEED`` (default :data:`DEFAULT_SEED`); the case lists are a function
of it. The outcome counts are printed at the end of the session."""

from __future__ import annotations

import os
from collections import Counter, defaultdict
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
DEFAULT_SEED = 20261217
SEED = int(os.environ.get("OPS_REPLAY_FUZZ_SEED", DEFAULT_SEED))
OUTCOMES: defaultdict[str, Counter] = defaultdict(Counter)


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.is_relative_to(HERE):
            item.add_marker(pytest.mark.fuzz)


def pytest_terminal_summary(terminalreporter) -> None:
    if not OUTCOMES:
        return
    terminalreporter.section(f"fuzz outcomes (seed {SEED})")
    for family, counts in OUTCOMES.items():
        shown = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
        terminalreporter.write_line(f"{family}: {sum(counts.values())} ({shown})")

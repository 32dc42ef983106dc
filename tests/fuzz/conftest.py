"""The fuzz suite (issue #12 item 5): every test here is marked ``fuzz``; ``.ci/run`` runs it as
its own stage (``python -m pytest tests/fuzz -m fuzz``) and its other test stages skip it. The
seed is ``OPS_REPLAY_FUZZ_SEED`` (default :data:`DEFAULT_SEED`); the case lists are a function
of it. The outcome counts are printed at the end of the session.

The families: mutated scenarios through ``validate`` (:mod:`.test_fuzz_scenarios`), scenarios
at their bounds through ``run`` (:mod:`.test_fuzz_bounds`), damaged captures through
``read_capture`` (:mod:`.test_fuzz_captures`) and through ``replay`` in a subprocess
(:mod:`.test_fuzz_replays`); the harness itself (:mod:`.test_fuzz_harness`). In-process cases
run in children of a fork server (:mod:`.harness`), never forked from this process.

The regression cases of issue #12 are not repeated here: each is a named test in
``tests/test_scenario_hostile.py`` (scenarios, replay options), ``tests/capture/test_losses.py``
and ``tests/capture/test_replay_losses.py`` (captures) and ``tests/test_atomic_outputs.py``;
every heavy size case of the bound runs is run by ``tests/acceptance/test_bounds_run.py``."""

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


SHORT_SCENARIO = HERE / "short_coast.toml"


@pytest.fixture(scope="session")
def fuzz_base(tmp_path_factory):
    """One fresh capture of :data:`SHORT_SCENARIO` (``capture`` in-process), re-chunked at
    16 KiB (about 30 chunks) with the project writer's layout; undamaged; and its digest."""
    import contextlib
    import io

    from ops_replay.cli import main
    from ops_replay.sinks.mcap_read import read_capture

    from ..capture.damage import rewrite
    from .cases import capture_digest

    folder = tmp_path_factory.mktemp("fuzz_base")
    fresh = folder / "fresh.mcap"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["capture", str(SHORT_SCENARIO), "--quiet", "--out", str(fresh)]) == 0
    base = rewrite(
        fresh, folder / "base.mcap", lambda _topic, m: (m.log_time, m.data), chunk_size=16 * 1024
    )
    capture = read_capture(base)
    assert not capture.damage.damaged, capture.damage
    return base, capture_digest(capture)

"""Scenarios at their bounds, RUN (issue #12): each case is one of the fuzz suite's short
scenarios with one bounded number at its bound or just inside it (see :mod:`.bound_cases`),
through ``ops-replay run`` in-process, in a child bounded to 20 s and 2 GB
(:func:`.harness.run_many`, two at a time). Each case exits 0 (a finite summary.json written)
or 2 with one line naming the case's file and nothing written; never a traceback, a hang or
a memory failure.

Every norm and floor and every cheap size case runs each time; of the heavy size cases (a run
at a size bound costs 3–9 s: samples, steps, days, cells, the sensor's samples) and of the
bounds the models declare field by field, a selection drawn with the seed, to keep the stage
within its budget. ``tests/acceptance/test_bounds_run.py`` runs every heavy case."""

from __future__ import annotations

import numpy as np
import pytest

from .bound_cases import BASES, BoundCase, bound_cases, check_run, derived_cases, run_bound_cases
from .conftest import OUTCOMES, SEED

N_HEAVY = 3
"""Heavy size cases per run (of 8), drawn with the seed."""
N_DECLARED = 12
"""Field-bound cases per run (of about 240), drawn with the seed."""


def _draw(rng, cases: list[BoundCase], n: int) -> list[BoundCase]:
    return [cases[i] for i in sorted(rng.choice(len(cases), n, replace=False).tolist())]


def _selected() -> list[BoundCase]:
    derived = derived_cases()
    declared = [c for c in bound_cases() if c.id not in {d.id for d in derived}]
    rng = np.random.default_rng(SEED + 2)
    light = [c for c in derived if not c.heavy]
    heavy = _draw(rng, [c for c in derived if c.heavy], N_HEAVY)
    return light + heavy + _draw(rng, declared, N_DECLARED)


CASES = _selected()


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> list[tuple]:
    got = run_bound_cases(CASES, tmp_path_factory.mktemp("fuzz_bounds"))
    for _, r in got:
        OUTCOMES["scenarios at their bounds (run)"][
            f"exit {r['code']}" if r["outcome"] == "exit" else r["outcome"]
        ] += 1
    return got


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c.id for c in CASES])
def test_a_scenario_at_its_bound_runs_or_is_refused_in_one_line(index, results) -> None:
    path, got = results[index]
    check_run(CASES[index], path, got)


def test_every_base_is_run() -> None:
    assert {c.base for c in CASES} == set(BASES)

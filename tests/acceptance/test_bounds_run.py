"""Every heavy size case of the fuzz suite's scenarios at their bounds (tests/fuzz/
bound_cases.py: coast samples, sample rate and extrapolation steps; the window's launch days,
cells per box and trajectory samples; KALPANA's Earth-sensor samples), run as the fuzz stage
runs its seeded few of them: exit 0 with a finite summary or one line and exit 2, within 20 s
and 2 GB each (issue #12)."""

from __future__ import annotations

import pytest

from tests.fuzz.bound_cases import check_run, derived_cases, run_bound_cases

pytestmark = pytest.mark.alone  # wall-time bounds: .ci/run runs it by itself

HEAVY = [c for c in derived_cases() if c.heavy]


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> list[tuple]:
    return run_bound_cases(HEAVY, tmp_path_factory.mktemp("bounds_run"))


def test_there_is_a_heavy_case_per_size_bound() -> None:
    assert len(HEAVY) == 8 and {c.base for c in HEAVY} == {"coast", "window", "kalpana"}


@pytest.mark.parametrize("index", range(len(HEAVY)), ids=[c.id for c in HEAVY])
def test_a_scenario_at_a_size_bound_runs_within_20_s_and_2_gb(index, results) -> None:
    path, got = results[index]
    check_run(HEAVY[index], path, got)

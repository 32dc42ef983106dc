"""Mutated scenarios through ``ops-replay validate`` in-process (see :mod:`.scenario_cases`):
each case exits 0 or 2; on 2 exactly one stderr line ``ops-replay: <file>: …`` that names a
file of the case, at most the capped length, no control character; never a traceback; each
case under 20 s and 2 GB (:func:`.harness.run_many`, two at a time)."""

from __future__ import annotations

import pytest

from .cases import MAX_LINE, validate_case
from .conftest import OUTCOMES, SEED
from .harness import run_many
from .scenario_cases import SCENARIOS, scenario_cases

N_SCENARIO_CASES = 320
CASES = scenario_cases(SEED, N_SCENARIO_CASES)


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> list[tuple]:
    folder = tmp_path_factory.mktemp("fuzz_scenarios")
    paths = [case.write(folder / f"{i:03d}") for i, case in enumerate(CASES)]
    got = run_many([(validate_case, (str(path),)) for path in paths])
    for r in got:
        OUTCOMES["scenario mutations (validate)"][
            f"exit {r['code']}" if r["outcome"] == "exit" else r["outcome"]
        ] += 1
    return list(zip(paths, got, strict=True))


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c.id for c in CASES])
def test_mutated_scenario_validates_or_is_refused_in_one_line(index, results) -> None:
    path, got = results[index]
    assert got["outcome"] == "exit", got
    err = got["err"]
    assert "Traceback" not in err, err
    assert got["code"] in (0, 2), err
    if got["code"] == 2:
        lines = err.splitlines()
        assert len(lines) == 1, err
        line = lines[0]
        assert line.startswith("ops-replay: "), line
        assert str(path.parent) in line or str(SCENARIOS) in line, line  # names the file
        assert len(line) <= MAX_LINE, len(line)
        assert not any(ord(ch) < 32 or ord(ch) == 127 for ch in line), repr(line)
    else:
        assert err == "", err

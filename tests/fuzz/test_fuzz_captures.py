"""Damaged captures read in-process with ``read_capture`` (see :mod:`.capture_cases`): each
case either raises the product's one-line ``CaptureError`` (a ``UserError``) or returns a
capture; a capture whose decoded content differs from the undamaged one's always reports the
damage (``damage.damaged``: lost rows, unverified checks, CRC errors, truncation…) — never
silently different. Each case under 20 s and 2 GB (:func:`.harness.run_many`, two at a time)."""

from __future__ import annotations

import pytest

from .capture_cases import capture_cases
from .cases import read_case
from .conftest import OUTCOMES, SEED
from .harness import run_many

N_CAPTURE_CASES = 330
_IDS = [f"case{i:03d}" for i in range(N_CAPTURE_CASES)]


@pytest.fixture(scope="module")
def results(fuzz_base, tmp_path_factory) -> list[tuple]:
    base, reference = fuzz_base
    folder = tmp_path_factory.mktemp("fuzz_captures")
    cases = capture_cases(base, SEED, N_CAPTURE_CASES)
    paths = [case.make(base, folder / f"{i:03d}.mcap") for i, case in enumerate(cases)]
    got = run_many([(read_case, (str(path),)) for path in paths])
    family = OUTCOMES["capture mutations (read_capture)"]
    for r in got:
        if r["outcome"] == "read":
            family[
                ("damage reported" if r["damaged"] else "clean")
                + (", same content" if r["digest"] == reference else ", content differs")
            ] += 1
        else:
            family[r["outcome"]] += 1
    return list(zip(cases, paths, got, strict=True))


@pytest.mark.parametrize("index", range(N_CAPTURE_CASES), ids=_IDS)
def test_damaged_capture_is_refused_or_reports_its_loss(index, results, fuzz_base):
    _, reference = fuzz_base
    case, path, got = results[index]
    assert got["outcome"] in ("read", "refused"), (case.id, got)
    if got["outcome"] == "refused":
        assert "\n" not in got["message"] and str(path) in got["message"], got
    else:
        assert got["damaged"] or got["digest"] == reference, f"silently different: {case.id}"

"""Where the reference data produced by others lives (``../shared/external/`` beside the
project: CCSDS blue books and examples, Orekit's test files, real W3B tracking; its README
names every origin). Tests read the files there and never copy them into the project.

``OPS_REPLAY_EXTERNAL`` overrides the folder. A missing folder fails the tests that need it
(it is not a skip: a check that did not run is not a pass)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _find() -> Path:
    env = os.environ.get("OPS_REPLAY_EXTERNAL")
    if env:
        return Path(env)
    for candidate in (ROOT.parent / "shared" / "external", Path("/work/shared/external")):
        if candidate.is_dir():
            return candidate
    return ROOT.parent / "shared" / "external"


EXTERNAL = _find()


def external(*parts: str) -> Path:
    """A file under the external folder; fails (not skips) the test when it is missing."""
    path = EXTERNAL.joinpath(*parts)
    if not path.exists():
        pytest.fail(
            f"reference data missing: {path} (set OPS_REPLAY_EXTERNAL to the shared/external "
            "folder)"
        )
    return path

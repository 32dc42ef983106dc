"""Full replays through the CLI (``python -m ops_replay replay --quiet``, a subprocess each,
two at a time) of twelve damaged captures, one of each kind of damage, and of the undamaged
one (the reference): exit 0, 2 or 3 only; no traceback; within 20 s and a peak RSS of 2 GB;
every number in ``summary.json`` finite; exit 3 names the loss on stderr; and exit 0 only with
the reference's figures (paths aside)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from .capture_cases import KINDS, capture_cases
from .conftest import OUTCOMES, SEED, SHORT_SCENARIO
from .harness import MEMORY_BOUND, TIME_BOUND_S

ROOT = Path(__file__).resolve().parents[2]
REPLAY_KINDS = [k for k in KINDS if k != "flip_header"][:12]  # 12 kinds, one case each


def _replay(capture: Path, out: Path) -> dict:
    """One replay in a subprocess: exit code, stderr, seconds, peak RSS (bytes)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "ops_replay", "replay", str(capture), "--quiet",
            "--scenario", str(SHORT_SCENARIO), "--out", str(out)]  # fmt: skip
    err_path = out.with_suffix(".stderr")
    t0 = time.monotonic()
    with err_path.open("w") as err:
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, env=env, cwd=ROOT)
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() - t0 > TIME_BOUND_S:
                proc.kill()
                os.wait4(proc.pid, 0)
                return {"code": "timeout", "stderr": err_path.read_text(), "rss": 0}
            time.sleep(0.05)
    proc.returncode = os.waitstatus_to_exitcode(status)
    summary = out / "fuzz_short_coast" / "summary.json"
    return {
        "code": proc.returncode,
        "stderr": err_path.read_text(),
        "seconds": time.monotonic() - t0,
        "rss": usage.ru_maxrss * 1024,
        "summary": json.loads(summary.read_text()) if summary.exists() else None,
    }


@pytest.fixture(scope="module")
def replays(fuzz_base, tmp_path_factory):
    base, _ = fuzz_base
    folder = tmp_path_factory.mktemp("fuzz_replays")
    cases = capture_cases(base, SEED, 5 * len(KINDS))
    chosen = [next(c for c in cases if c.kind == kind) for kind in REPLAY_KINDS]
    jobs = [("undamaged", base)] + [
        (c.id, c.make(base, folder / f"{i:02d}.mcap")) for i, c in enumerate(chosen)
    ]
    with ThreadPoolExecutor(2) as pool:
        got = list(pool.map(lambda job: _replay(job[1], folder / f"out{job[0][:3]}"), jobs))
    for r in got[1:]:
        OUTCOMES["full replays (CLI)"][f"exit {r['code']}"] += 1
    return dict(zip([j[0] for j in jobs], got, strict=True))


def _non_finite(value, at="") -> list[str]:
    if isinstance(value, float) and not math.isfinite(value):
        return [at]
    if isinstance(value, dict):
        return [x for k, v in value.items() for x in _non_finite(v, f"{at}.{k}")]
    if isinstance(value, list):
        return [x for i, v in enumerate(value) for x in _non_finite(v, f"{at}[{i}]")]
    return []


def _figures(summary: dict) -> dict:
    """The summary without what names files (paths, the capture's name)."""

    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k not in ("outputs", "capture")}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return strip(summary)


def test_undamaged_replay_is_the_reference(replays):
    ref = replays["undamaged"]
    assert ref["code"] == 0, ref["stderr"]
    assert ref["summary"] and not _non_finite(ref["summary"])


@pytest.mark.parametrize("kind", REPLAY_KINDS)
def test_damaged_replay_exits_0_2_3_and_never_lies(kind, replays):
    name = next(k for k in replays if k != "undamaged" and k.split("-")[1] == kind)
    got, ref = replays[name], replays["undamaged"]
    assert got["code"] in (0, 2, 3), (name, got["code"], got["stderr"])
    assert "Traceback" not in got["stderr"], got["stderr"]
    assert got["rss"] <= MEMORY_BOUND, got["rss"]
    if got["summary"] is not None:
        assert not _non_finite(got["summary"]), _non_finite(got["summary"])
    if got["code"] == 3:
        assert got["stderr"].strip(), "exit 3 names nothing"
    if got["code"] == 0:
        assert _figures(got["summary"]) == _figures(ref["summary"]), name

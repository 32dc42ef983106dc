"""Issue #12 item 2 through the CLI: losses named on stderr even with --quiet, exit 3, the
first chunk lost still replays the rest, a capture's scenario name is never a path."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ops_replay.sinks.mcap_capture import METADATA_NAME

from .damage import chunk_offsets

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "ops_replay", *map(str, args)],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=ROOT,
        timeout=300,
    )


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    path = tmp_path_factory.mktemp("cap") / "cap.mcap"
    assert (
        _cli("capture", ROOT / "scenarios/pslv_c25_coast.toml", "--quiet", "--out", path).returncode
        == 0
    )
    return path


def test_first_chunk_lost_replays_the_rest_with_exit_3(tmp_path, fresh):
    data = bytearray(fresh.read_bytes())
    offset, length = chunk_offsets(fresh)[0]
    data[offset + length - 50] ^= 0x04
    path = tmp_path / "first.mcap"
    path.write_bytes(bytes(data))
    res = _cli("replay", path, "--quiet", "--out", tmp_path / "o")
    assert res.returncode == 3, res.stderr
    assert "Traceback" not in res.stderr
    assert "lost: /sim/truth:" in res.stderr and "not made:" in res.stderr  # even --quiet
    s = json.loads((tmp_path / "o/pslv_c25_coast/summary.json").read_text())["replay"]
    assert s["damaged"] and s["lost"] and s["not_made"]
    assert all({"channel", "count", "t_first_s", "t_last_s"} <= set(x) for x in s["lost"])


def test_capture_scenario_name_is_never_a_path(tmp_path, fresh):
    from mcap.writer import Writer

    from ops_replay.sinks.mcap_read import scan_capture

    md = next(m for m in scan_capture(fresh).metadata if m.name == METADATA_NAME)
    md.metadata["scenario_name"] = "../../../../tmp/evil"  # a file outside the project
    (tmp_path / "evil.toml").write_text("not a scenario")
    evil = tmp_path / "evil.mcap"
    with evil.open("wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata(METADATA_NAME, dict(md.metadata))
        w.finish()
    res = _cli("replay", evil, "--quiet", "--out", tmp_path / "o")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "not a bundled scenario" in res.stderr and "--scenario" in res.stderr
    assert len(res.stderr.strip().splitlines()) <= 3

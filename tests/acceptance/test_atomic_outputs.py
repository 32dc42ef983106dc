"""Atomic outputs (issue #12 §3) through the CLI: ``run``, ``replay`` and ``capture`` killed
(SIGKILL) while writing leave, for each output, the previous complete file byte-identical (or
none) and no temporary; a paced live replay killed keeps the previous ``_live.rrd``, and one
interrupted (Ctrl-C, exit 130) renames what it streamed so far into place, complete.

Each killed command runs in a small driver (:data:`DRIVER`) that calls the CLI with a hook in
:mod:`ops_replay.sinks.atomic`: it records each output whose new content is complete and, in
``block`` mode, then waits forever — the test kills it there, when every writer has written all
its data but nothing has been renamed into place. In ``mark`` mode it only records.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ops_replay.sinks.rerun.read import read_store
from tests.conftest import REPO_ROOT

SCENARIO = REPO_ROOT / "scenarios" / "pslv_c25_coast.toml"
NAME = SCENARIO.stem
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "CI": "1"}

DRIVER = r"""
import sys, time
from pathlib import Path
from ops_replay.sinks import atomic
from ops_replay.cli import main

marks, mode = Path(sys.argv[1]), sys.argv[2]

def written(final):
    (marks / Path(final).name).touch()
    if mode == "block":
        while True:
            time.sleep(1)

atomic._written = written
sys.exit(main(sys.argv[3:]))
"""


def cli(*args: str) -> None:
    subprocess.run(
        [sys.executable, "-m", "ops_replay", *args],
        env=ENV,
        check=True,
        timeout=600,
        capture_output=True,
    )


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones included), by relative path."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() or p.is_symlink()
    }


def start_driver(tmp_path: Path, mode: str, *args: str) -> tuple[subprocess.Popen, Path]:
    marks = tmp_path / f"marks-{time.monotonic_ns()}"
    marks.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(marks), mode, *args],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return proc, marks


def wait_for(marks: Path, name: str | None, proc: subprocess.Popen, timeout_s=300.0) -> None:
    """Until ``name`` (any output if ``None``) is marked complete-but-unnamed."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        got = [p.name for p in marks.iterdir()]
        if (name in got) if name is not None else got:
            return
        assert proc.poll() is None, f"the driver ended (exit {proc.returncode}) before {name}"
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"no {name or 'output'} written in {timeout_s} s")


def kill_when_written(tmp_path: Path, *args: str) -> None:
    proc, marks = start_driver(tmp_path, "block", *args)
    wait_for(marks, None, proc)
    time.sleep(0.5)  # let every other writer reach its own hook too
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL


def assert_no_temporaries(folder: Path) -> None:
    left = [p.name for p in folder.rglob("*") if p.name.endswith(".tmp") or p.name[0] == "."]
    assert left == []


@pytest.fixture(scope="module")
def capture_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("capture") / "coast.mcap"
    cli("capture", str(SCENARIO), "--quiet", "--out", str(path))
    return path


def test_run_killed_while_writing_leaves_previous_outputs(tmp_path):
    out = tmp_path / "out"
    cli("run", str(SCENARIO), "--quiet", "--out", str(out))
    before = snapshot(out)
    assert f"{NAME}.rrd" in before and f"{NAME}/summary.json" in before
    kill_when_written(tmp_path, "run", str(SCENARIO), "--quiet", "--out", str(out))
    assert snapshot(out) == before  # every output byte-identical, nothing added
    assert_no_temporaries(out)


def test_run_killed_on_first_write_leaves_no_file(tmp_path):
    out = tmp_path / "out"
    kill_when_written(tmp_path, "run", str(SCENARIO), "--quiet", "--out", str(out))
    assert snapshot(out) == {}


def test_capture_killed_while_writing_leaves_previous_capture(tmp_path, capture_file):
    out = tmp_path / "coast.mcap"
    out.write_bytes(capture_file.read_bytes())
    kill_when_written(tmp_path, "capture", str(SCENARIO), "--quiet", "--out", str(out))
    assert out.read_bytes() == capture_file.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("marks-")) == [
        "coast.mcap"
    ]


def test_replay_killed_while_writing_leaves_previous_outputs(tmp_path, capture_file):
    out = tmp_path / "out"
    cli("replay", str(capture_file), "--quiet", "--out", str(out))
    before = snapshot(out)
    kill_when_written(tmp_path, "replay", str(capture_file), "--quiet", "--out", str(out))
    assert snapshot(out) == before
    assert_no_temporaries(out)


def test_live_replay_killed_keeps_previous_live_recording_interrupted_completes_it(
    tmp_path, capture_file
):
    """SIGKILL while streaming paced: the previous ``_live.rrd`` stays, byte-identical (the new
    one has no name yet). Ctrl-C while streaming: exit 130, and the part streamed so far is in
    place, complete (its footer read back), replacing the previous one."""
    out = tmp_path / "out"
    live = out / f"{NAME}_live.rrd"
    cli("replay", str(capture_file), "--quiet", "--speed", "max", "--out", str(out))
    previous = live.read_bytes()
    for sig in (signal.SIGKILL, signal.SIGINT):
        proc, marks = start_driver(
            tmp_path,
            "mark",
            "replay",
            str(capture_file),
            "--quiet",
            "--speed",
            "1",
            "--out",
            str(out),
        )
        wait_for(marks, f"{NAME}.rrd", proc)  # the recording is in place: streaming begins
        time.sleep(4.0)
        assert proc.poll() is None
        proc.send_signal(sig)
        code = proc.wait(timeout=60)
        assert_no_temporaries(out)
        if sig == signal.SIGKILL:
            assert code == -signal.SIGKILL
            assert live.read_bytes() == previous
        else:
            assert code == 130
            assert live.read_bytes() != previous
            read_store(live)  # raises on a truncated or footer-less recording

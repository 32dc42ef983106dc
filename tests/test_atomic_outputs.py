"""Atomic outputs (issue #12 §3), in-process: every writer renames a complete file into place,
an interrupted write leaves the previous file and no temporary, a symlink at an output path is
refused (one line, exit 2) and its target left unchanged. The killed-subprocess cases (run,
replay, capture, the live recording) are in ``tests/acceptance/test_atomic_outputs.py``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import polars as pl
import pytest

from ops_replay.errors import OutputError
from ops_replay.sinks import atomic
from ops_replay.sinks.atomic import atomic_file, atomic_path, output_folder, write_text
from ops_replay.sinks.json_file import write_json
from ops_replay.sinks.tables import write_frames
from tests.factories import make_coast_products


@pytest.fixture(params=["unnamed", "named"])
def mode(request, monkeypatch):
    """Both ways of writing: the unnamed O_TMPFILE file (where the filesystem has it) and the
    named-temporary fallback."""
    if request.param == "named":
        monkeypatch.setattr(atomic, "_unnamed_supported", lambda folder: False)
    return request.param


def names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_write_replaces_whole_file_and_leaves_no_temporary(tmp_path, mode):
    final = tmp_path / "a.json"
    final.write_text("old")
    write_text(final, "new")
    assert final.read_text() == "new"
    assert names(tmp_path) == ["a.json"]


def test_exception_mid_write_keeps_previous_file_and_no_temporary(tmp_path, mode):
    final = tmp_path / "a.bin"
    final.write_bytes(b"complete earlier file")
    with pytest.raises(KeyboardInterrupt), atomic_file(final) as f:
        f.write(b"half of a new")
        raise KeyboardInterrupt
    assert final.read_bytes() == b"complete earlier file"
    assert names(tmp_path) == ["a.bin"]


def test_exception_mid_write_of_a_new_file_leaves_nothing(tmp_path, mode):
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "t.parquet") as tmp:
        pl.DataFrame({"a": [1, 2, 3]}).write_parquet(tmp)
        raise RuntimeError("killed")
    assert names(tmp_path) == []


def test_the_unnamed_file_is_used_on_linux(tmp_path):
    """On this (Linux ext4/tmpfs) machine the writer never creates a named file while writing."""
    if not atomic._unnamed_supported(tmp_path):
        pytest.skip("O_TMPFILE files cannot be linked on this filesystem")
    with atomic_path(tmp_path / "x.rrd") as tmp:
        assert tmp.startswith("/proc/self/fd/")
        Path(tmp).write_bytes(b"abc")
        assert names(tmp_path) == []
    assert (tmp_path / "x.rrd").read_bytes() == b"abc"


def test_libraries_write_through_the_helper(tmp_path, mode):
    """polars and Rerun's file sink accept the helper's path (``/proc/self/fd/N`` or named)."""
    import rerun as rr

    from ops_replay.sinks.rerun.read import read_entity, read_store

    df = pl.DataFrame({"a": list(range(1000))})
    with atomic_path(tmp_path / "t.parquet") as tmp:
        df.write_parquet(tmp, statistics=False)
    assert pl.read_parquet(tmp_path / "t.parquet").equals(df)
    with atomic_path(tmp_path / "r.rrd") as tmp:
        rec = rr.RecordingStream("atomic-test", recording_id="r", send_properties=False)
        rec.set_sinks(rr.FileSink(tmp))
        for i in range(100):
            rec.log("x", rr.Scalars([float(i)]))
        rec.flush()
        rec.disconnect()
    read_store(tmp_path / "r.rrd")  # raises on a truncated or footer-less file
    assert len(read_entity(tmp_path / "r.rrd", "/x")) == 100
    assert names(tmp_path) == ["r.rrd", "t.parquet"]


def test_symlink_at_output_path_is_refused_and_its_target_unchanged(tmp_path, mode):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "summary.json"
    link.symlink_to(target)
    with pytest.raises(OutputError, match="is a symlink; refusing to write through it") as err:
        write_json(make_coast_products().summary, link)
    assert "\n" not in str(err.value)
    assert target.read_text() == "keep me"
    assert link.is_symlink()


def test_dangling_symlink_is_refused_and_nothing_created(tmp_path):
    link = tmp_path / "x.rrd"
    link.symlink_to(tmp_path / "elsewhere.rrd")
    with pytest.raises(OutputError, match="symlink"), atomic_file(link) as f:
        f.write(b"x")
    assert not (tmp_path / "elsewhere.rrd").exists()


def test_symlinked_tables_folder_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "pslv_c25_coast").symlink_to(elsewhere)
    with pytest.raises(OutputError, match="symlink"):
        write_frames({}, make_coast_products(), tmp_path / "out" / "pslv_c25_coast")
    assert names(elsewhere) == []
    with pytest.raises(OutputError, match="symlink"):
        output_folder(tmp_path / "out" / "pslv_c25_coast")


def test_stale_temporaries_of_dead_processes_are_swept(tmp_path, mode):
    """A named temporary left by a killed writer (the fallback, or the instant between link and
    rename) and the ``<name>.tmp`` of earlier versions go at the next write of that name; a
    live process's temporary and other files stay."""
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        check=True,
        capture_output=True,
        text=True,
    )
    dead_pid = int(dead.stdout)
    (tmp_path / f".truth.parquet.{dead_pid}.tmp").write_bytes(b"stale")
    (tmp_path / "truth.parquet.tmp").write_bytes(b"stale, earlier version")
    (tmp_path / f".truth.parquet.{os.getppid()}.tmp").write_bytes(b"a live writer's")
    (tmp_path / "notes.tmp").write_text("not ours")
    with atomic_path(tmp_path / "truth.parquet") as tmp:
        pl.DataFrame({"a": [1]}).write_parquet(tmp)
    assert names(tmp_path) == sorted(
        [f".truth.parquet.{os.getppid()}.tmp", "notes.tmp", "truth.parquet"]
    )


def test_cli_symlink_at_rrd_path_one_line_exit_2_before_work(tmp_path, scenario_path):
    """``run`` refuses a symlink at ``<out>/<name>.rrd`` with one line and exit 2 before the
    simulation starts; the link's target is unchanged and no tables are written."""
    target = tmp_path / "target.rrd"
    target.write_bytes(b"not to be overwritten")
    out = tmp_path / "out"
    out.mkdir()
    (out / "pslv_c25_coast.rrd").symlink_to(target)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "ops_replay",
            "run",
            str(scenario_path),
            "--quiet",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "is a symlink; refusing to write through it" in lines[0]
    assert target.read_bytes() == b"not to be overwritten"
    assert names(out) == ["pslv_c25_coast.rrd"]

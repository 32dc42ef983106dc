"""Atomic outputs (issue #12 §3), in-process: every writer renames a complete file into place,
an interrupted write leaves the previous file and no temporary, a symlink at an output path is
refused (one line, exit 2) and its target left unchanged. The killed-subprocess cases (run,
replay, capture, the live recording) are in ``tests/acceptance/test_atomic_outputs.py``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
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


# --- a group of files named together (issue #12: a failure in any sink leaves none) ----------


def test_group_names_nothing_until_it_ends(tmp_path, mode):
    from concurrent.futures import ThreadPoolExecutor

    (tmp_path / "b.json").write_text("previous b")
    with atomic.atomic_group():
        write_text(tmp_path / "a.json", "new a")
        with ThreadPoolExecutor(1) as pool:  # a thread given the group
            pool.submit(atomic.in_group(write_text, tmp_path / "b.json", "new b")).result()
        with atomic.atomic_group():  # an inner group commits into the outer one
            write_text(tmp_path / "c.json", "new c")
        # named fallback: the hidden temporaries exist meanwhile, never the final names
        visible = [n for n in names(tmp_path) if not atomic.is_temporary(n)]
        assert visible == ["b.json"] and (tmp_path / "b.json").read_text() == "previous b"
    assert [(tmp_path / n).read_text() for n in ("a.json", "b.json", "c.json")] == [
        "new a",
        "new b",
        "new c",
    ]
    assert names(tmp_path) == ["a.json", "b.json", "c.json"]


def test_group_failure_discards_every_file_and_keeps_the_previous_ones(tmp_path, mode):
    from concurrent.futures import ThreadPoolExecutor

    (tmp_path / "b.json").write_text("previous b")
    with pytest.raises(FloatingPointError), atomic.atomic_group():
        write_text(tmp_path / "a.json", "new a")
        with ThreadPoolExecutor(1) as pool:
            pool.submit(atomic.in_group(write_text, tmp_path / "b.json", "new b")).result()
        raise FloatingPointError("overflow encountered in multiply")
    assert names(tmp_path) == ["b.json"] and (tmp_path / "b.json").read_text() == "previous b"


def _numpy_floating_point_error():
    with np.errstate(all="raise"):
        return np.float64(1e308) * np.float64(10.0)


def _numpy_linalg_error():
    return np.linalg.inv(np.zeros((3, 3)))


def _numpy_overflow_error():
    return int(np.float64("inf"))


def _numpy_value_error():
    return np.linspace(0.0, 1.0, -1)  # raised inside numpy's own Python code


def _plain_value_error():
    raise ValueError("a bug in a sink, not bad input")


SHORT_SCENARIO = Path(__file__).resolve().parent / "fuzz" / "short_coast.toml"
SINK_MODULES = {
    "tables": ("ops_replay.sinks.tables", "write_tables"),
    "recording": ("ops_replay.sinks.rerun.coast", "write_recording"),
}


def _failing_sink(monkeypatch, which: str, fail) -> None:
    """The coast study's ``which`` sink writes all its files (inside the run's group), then
    hits ``fail``; the build is the synthetic factory coast (no simulation)."""
    import importlib

    module = importlib.import_module(SINK_MODULES[which][0])
    real = getattr(module, SINK_MODULES[which][1])

    def sink(*args, **kwargs):
        real(*args, **kwargs)
        fail()

    monkeypatch.setattr(module, SINK_MODULES[which][1], sink)
    monkeypatch.setattr(
        "ops_replay.pipeline.coast.build_products",
        lambda sc, progress=None: make_coast_products(tracking=True),
    )


@pytest.mark.parametrize(
    ("which", "fail", "error"),
    [
        ("tables", _numpy_floating_point_error, "FloatingPointError"),
        ("recording", _numpy_linalg_error, "LinAlgError"),
        ("tables", _numpy_overflow_error, "OverflowError"),
        ("recording", _numpy_value_error, "ValueError"),
    ],
)
def test_numeric_failure_in_a_sink_is_one_line_exit_2_and_names_nothing(
    tmp_path, monkeypatch, capsys, which, fail, error
):
    """A numeric failure while the sinks write (tables, summary.json, recording) is one line
    naming the scenario and the error, exit 2; no file of the run is left under its final name:
    a fresh output folder stays empty, an earlier run's complete outputs stay as they were."""
    from ops_replay.cli import main

    _failing_sink(monkeypatch, which, fail)
    fresh, earlier = tmp_path / "fresh", tmp_path / "earlier"
    (earlier / "fuzz_short_coast").mkdir(parents=True)
    (earlier / "fuzz_short_coast.rrd").write_bytes(b"earlier recording")
    (earlier / "fuzz_short_coast" / "summary.json").write_text("earlier summary")
    for out in (fresh, earlier):
        assert main(["run", str(SHORT_SCENARIO), "--quiet", "--out", str(out)]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1, lines
        assert lines[0].startswith(f"ops-replay: {SHORT_SCENARIO}: ") and error in lines[0]
        assert "while writing the outputs; nothing was written" in lines[0]
    assert names(fresh) == []
    assert names(earlier) == ["fuzz_short_coast", "fuzz_short_coast.rrd"]
    assert names(earlier / "fuzz_short_coast") == ["summary.json"]
    assert (earlier / "fuzz_short_coast.rrd").read_bytes() == b"earlier recording"
    assert (earlier / "fuzz_short_coast" / "summary.json").read_text() == "earlier summary"


def test_a_bug_in_a_sink_keeps_its_traceback_and_names_nothing(tmp_path, monkeypatch):
    """A ValueError that numpy or scipy did not raise is a bug, not bad input: it propagates
    (a traceback), and the run's files are discarded all the same."""
    from ops_replay.cli import main

    _failing_sink(monkeypatch, "tables", _plain_value_error)
    with pytest.raises(ValueError, match="a bug in a sink"):
        main(["run", str(SHORT_SCENARIO), "--quiet", "--out", str(tmp_path)])
    assert names(tmp_path) == []


def test_the_sinks_of_a_run_write_through_one_group(tmp_path, monkeypatch):
    """A run's sinks complete their files before any is named: at the moment each file is
    complete, no other file of the run is under its final name yet."""
    from ops_replay.cli import main

    _failing_sink(monkeypatch, "tables", lambda: None)
    seen = []
    monkeypatch.setattr(
        atomic, "_written", lambda final: seen.append((final.name, _files(tmp_path)))
    )
    assert main(["run", str(SHORT_SCENARIO), "--quiet", "--out", str(tmp_path)]) == 0
    assert {"summary.json", "fuzz_short_coast.rrd", "truth.parquet"} <= {n for n, _ in seen}
    assert all(files == [] for _, files in seen), seen
    assert "fuzz_short_coast.rrd" in names(tmp_path)


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())

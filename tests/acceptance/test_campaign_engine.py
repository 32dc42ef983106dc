"""The campaign engine (issue #15 §2) on real clusters: 1, 2 and 4 local workers give the same
montecarlo.json bit for bit; a scheduler and two worker processes started here (``dask
scheduler`` / ``dask worker``, all on 127.0.0.1) run it too, and still give it when one worker
is killed mid-campaign; with every worker gone the campaign fails in one line naming what is
not done; an unreachable scheduler is one line, exit 2, within the connect timeout; a sweep
writes its table and recording on the local cluster."""

from __future__ import annotations

import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ops_replay.cli import main
from ops_replay.pipeline import engine as engine_mod

pytestmark = pytest.mark.alone  # wall-time bounds: .ci/run runs it by itself

SHORT = Path(__file__).resolve().parents[1] / "campaign" / "short_pass.toml"
MC_JSON = "campaign_short_pass/montecarlo.json"


def _mc(out: Path, *extra: str, runs: int = 12) -> int:
    argv = ["montecarlo", str(SHORT), "--runs", str(runs), "--batch-runs", "2", "--quiet"]
    return main([*argv, "--out", str(out), *extra])


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("serial")
    assert _mc(out, "--workers", "1") == 0
    return (out / MC_JSON).read_bytes()


@pytest.mark.parametrize("workers", [2, 4])
def test_local_clusters_of_2_and_4_give_the_serial_bytes(serial, tmp_path, workers):
    assert _mc(tmp_path, "--workers", str(workers)) == 0
    assert (tmp_path / MC_JSON).read_bytes() == serial


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask() -> list[str]:
    exe = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
    return [exe]


@pytest.fixture
def cluster():
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: a killed worker stays
    dead), everything on 127.0.0.1; yields (address, [worker processes])."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen(
            [*_dask(), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--dashboard-address", "127.0.0.1:0"],
            **quiet,
        )
    ]  # fmt: skip
    workers = [
        subprocess.Popen(
            [*_dask(), "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-nanny",
             "--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"],
            **quiet,
        )
        for _ in range(2)
    ]  # fmt: skip
    procs += workers
    from distributed import Client

    try:
        with Client(address, timeout=60, set_as_default=False) as c:
            c.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _when_busy(address: str, then) -> threading.Thread:
    """Call ``then()`` once the scheduler has a task processing (polled from a client of its
    own), in a thread."""

    def watch():
        from distributed import Client

        with Client(address, timeout=30, set_as_default=False) as c:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                if any(c.processing().values()):
                    then()
                    return
                time.sleep(0.05)

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def test_a_scheduler_and_two_workers_survive_a_killed_worker(serial, cluster, tmp_path):
    address, workers = cluster
    watcher = _when_busy(address, lambda: workers[0].send_signal(signal.SIGKILL))
    assert _mc(tmp_path, "--scheduler", address) == 0
    watcher.join(timeout=5)
    assert workers[0].poll() is not None  # it was killed, the campaign went on without it
    assert (tmp_path / MC_JSON).read_bytes() == serial  # all 12 runs, the same figures


def test_a_campaign_whose_workers_all_die_fails_naming_what_is_lost(
    cluster, tmp_path, capsys, monkeypatch
):
    address, workers = cluster
    monkeypatch.setattr(engine_mod, "NO_WORKER_GRACE_S", 3.0)
    watcher = _when_busy(address, lambda: [w.send_signal(signal.SIGKILL) for w in workers])
    t0 = time.perf_counter()
    assert _mc(tmp_path, "--scheduler", address) == 2
    assert time.perf_counter() - t0 < 90
    watcher.join(timeout=5)
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "no worker for 3 s; not done: runs " in err and "nothing written" in err, err
    assert not (tmp_path / MC_JSON).exists()


def test_an_unreachable_scheduler_is_one_line_within_the_timeout(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    t0 = time.perf_counter()
    assert _mc(tmp_path, "--scheduler", address) == 2
    assert time.perf_counter() - t0 < engine_mod.CONNECT_TIMEOUT_S + 15
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler {address}: cannot reach" in err, err


def test_a_sweep_on_the_local_cluster_writes_its_table_and_recording(tmp_path):
    import polars as pl

    argv = ["sweep", str(SHORT), "--over", "tracking.sigma_az_mrad=0.5,2", "--runs", "4"]
    assert main([*argv, "--workers", "2", "--quiet", "--out", str(tmp_path)]) == 0
    df = pl.read_parquet(tmp_path / "campaign_short_pass" / "sweep.parquet")
    assert df["over.tracking.sigma_az_mrad"].to_list() == [0.5, 2.0]
    rms = df["run.filters.SHIP_FIJI.ekf.pos_rms_m"].to_list()
    assert rms[1] > rms[0]  # 4× the angle noise: a worse cross-range fix
    assert df["mc.filters.SHIP_FIJI.ekf.nis_mean"].null_count() == 0
    assert (tmp_path / "campaign_short_pass_sweep.rrd").stat().st_size > 0


def test_a_task_that_kills_every_worker_it_runs_on_is_lost_in_one_line():
    """The scheduler gives a task that takes its worker down with it ``allowed-failures`` more
    tries (here 1, so that the test takes seconds), then the engine names what is lost — the
    campaign does not wait for ever, nor come back smaller."""
    import os

    import dask.config

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        engine = engine_mod.DaskEngine(workers=2)
        try:
            h = engine.submit(os._exit, 1, label="batch")
            t0 = time.perf_counter()
            done = engine.wait_any([h], lambda _h: "batch 1")
            assert done == [h]
            with pytest.raises(engine_mod.CampaignError) as lost:
                engine.result(h, "batch 1 of 1 (runs 0-49)")
            assert time.perf_counter() - t0 < 60
        finally:
            engine.close()
    msg = str(lost.value)
    # allowed-failures 1: the first death and one retry
    assert msg.startswith("batch 1 of 1 (runs 0-49): lost — the workers running it died 2 times")
    assert "nothing was written" in msg and "\n" not in msg

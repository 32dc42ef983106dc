"""The per-term reruns of the orbit-tracking study run on the fork pool of
:func:`ops_replay.pipeline.tracking.parallel_map`: the per-term table must be the same numbers
whether they run serially (``OPS_REPLAY_WORKERS=1``) or on two forked workers. A short piece
of the real W3B arc (its first hour, converted at test time) keeps this fast."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from ops_replay.ccsds.tdm import read_tdm
from ops_replay.pipeline import tracking
from ops_replay.pipeline.orbit_tracking import TERMS, build_products
from ops_replay.scenario import load_scenario
from tests.conftest import REPO_ROOT
from tests.external import external


@pytest.fixture(scope="module")
def first_hour(tmp_path_factory) -> tuple[Path, Path]:
    spec = importlib.util.spec_from_file_location(
        "w3b_to_tdm", REPO_ROOT / "tools" / "w3b_to_tdm.py"
    )
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    src = external("tracking", "orekit_W3B", "W3B.aer").parent
    out = tmp_path_factory.mktemp("w3b_hour")
    _, toml = tool.convert(src, out)
    rows = [r for r in tool.read_measurements(src / "W3B.aer") if r[0] < "2010-11-02T04:00"]
    tdm = out / "hour.tdm"
    tdm.write_text(tool.tdm_text(rows, sorted({r[2] for r in rows})), encoding="utf-8")
    return tdm, toml


_RUN_FORKED = tracking._run_forked
_PIDS = "OPS_REPLAY_TEST_PIDS"


def _spy(i: int):
    """``tracking._run_forked``, noting the worker's process id (module level: pickled)."""
    with open(os.environ[_PIDS], "a", encoding="utf-8") as f:
        f.write(f"{os.getpid()}\n")
    return _RUN_FORKED(i)


def _term_table(tdm: Path, toml: Path) -> list[dict]:
    sc = load_scenario(toml)
    p = build_products(sc, tdm=read_tdm(tdm), tdm_path=tdm)
    return [r.model_dump() for r in p.summary.term_table]


def test_term_table_serial_equals_two_workers(first_hour, monkeypatch, tmp_path):
    tdm, toml = first_hour
    pids = tmp_path / "pids"
    monkeypatch.setenv(_PIDS, str(pids))
    monkeypatch.setattr(tracking, "_run_forked", _spy)
    monkeypatch.setenv("OPS_REPLAY_WORKERS", "1")
    serial = _term_table(tdm, toml)
    assert not pids.exists()  # serial: no worker ran
    monkeypatch.setenv("OPS_REPLAY_WORKERS", "2")
    forked = _term_table(tdm, toml)
    ran = pids.read_text(encoding="utf-8").split()
    assert len(ran) == len(TERMS) and os.getpid() not in map(int, ran)  # on forked workers
    assert [r["term"] for r in serial] == ["none", *TERMS]
    assert forked == serial  # exactly: the same floats, in the same order

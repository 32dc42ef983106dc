"""The acceptance tier: every test here is marked ``slow``, and the bundled scenarios that CI's
scenario loop runs are run at most once per test session and shared.

``bundled`` (session) gives the outputs of the commands listed in :data:`BUNDLED`, which are the
commands of the scenario loop in ``.ci/run``:

- when ``OPS_REPLAY_TEST_OUTPUTS`` names a directory (``.ci/run`` sets it to its artifacts after
  the loop has run), the outputs are read from there and nothing is run again; an output that
  is missing, or that was made from another scenario file or seed, is an error (the loop and
  this table disagree, or the directory is stale), never a silent re-run;
- otherwise (a developer's ``python -m pytest``) each command runs in-process the first time a
  test asks for it, into one session directory laid out as the loop lays out its artifacts.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT

HERE = Path(__file__).resolve().parent
OUTPUTS_ENV = "OPS_REPLAY_TEST_OUTPUTS"


@pytest.hookimpl(tryfirst=True)  # before -m "not slow" deselects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.is_relative_to(HERE):
            item.add_marker(pytest.mark.slow)


@dataclass(frozen=True)
class Command:
    """One command of the scenario loop: ``ops-replay <line> --quiet`` with ``{out}`` the
    artifacts directory; ``product`` the file it writes (relative to ``{out}``), whose presence
    and scenario identity (sha256 and seed of ``scenario``) are checked when shared; ``needs``
    a command that must have run first."""

    line: str
    product: str
    scenario: str | None = None
    needs: str | None = None


def _run(scenario: str, name: str, *, check: bool = True) -> Command:
    line = f"run {scenario}{' --check' if check else ''} --out {{out}}"
    return Command(line, f"{name}/summary.json", scenario)


COAST = "scenarios/pslv_c25_coast.toml"
TRAINING = "ins_failure_and_station_lost outlier_burst ps4_thrust_low radar_dropout_at_cpa".split()

# The scenario loop of .ci/run, command for command (keep the two in step: a command here that
# the loop does not run fails the acceptance tests in CI, saying so).
BUNDLED: dict[str, Command] = {
    "coast": _run(COAST, "pslv_c25_coast"),
    "coast_0p2mrad": _run("scenarios/pslv_c25_coast_0p2mrad.toml", "pslv_c25_coast_0p2mrad"),
    "to_separation": _run("scenarios/pslv_c25_to_separation.toml", "pslv_c25_to_separation"),
    **{f"training/{t}": _run(f"scenarios/training/{t}.toml", f"training_{t}") for t in TRAINING},
    "kalpana": _run("scenarios/kalpana1_launch_window.toml", "kalpana1_launch_window", check=False),
    "pslv_window": _run("scenarios/pslv_c25_window.toml", "pslv_c25_window", check=False),
    "capture": Command("capture --out {out}/pslv_c25_coast.mcap", "pslv_c25_coast.mcap"),
    "replay": Command(
        "replay {out}/pslv_c25_coast.mcap --check --out {out}/replay",
        "replay/pslv_c25_coast/summary.json",
        COAST,
        needs="capture",
    ),
    "live_replay": Command(
        "replay {out}/pslv_c25_coast.mcap --speed max --out {out}/live",
        "live/pslv_c25_coast_live.rrd",
        needs="capture",
    ),
    # Issue #13: the capture's radar streams (and telemetry) exported to CCSDS and replayed —
    # with the telemetry and the truth (from the MCAP replay's OEM) as OEMs, and bare.
    "export_tdm": Command(
        "export-tdm {out}/pslv_c25_coast.mcap --nav --out {out}/tdm/pslv_c25_coast.tdm",
        "tdm/pslv_c25_coast.tdm",
        needs="replay",
    ),
    "tdm_replay": Command(
        f"replay {{out}}/tdm/pslv_c25_coast.tdm --scenario {COAST} "
        "--nav ins={out}/tdm/pslv_c25_coast_ins.oem --nav gains={out}/tdm/pslv_c25_coast_gains.oem "
        "--reference {out}/replay/pslv_c25_coast/oem/truth.oem --out {out}/tdm_replay",
        "tdm_replay/pslv_c25_coast/summary.json",
        COAST,
        needs="export_tdm",
    ),
    "tdm_replay_bare": Command(
        f"replay {{out}}/tdm/pslv_c25_coast.tdm --scenario {COAST} --out {{out}}/tdm_bare",
        "tdm_bare/pslv_c25_coast/summary.json",
        COAST,
        needs="export_tdm",
    ),
    "montecarlo": Command(
        f"montecarlo {COAST} --runs 100 --check --out {{out}}",
        "pslv_c25_coast/montecarlo.json",
        COAST,
    ),
    # a one-key sweep of the radar's angle noise (issue #15 §3), serial: its recording is one
    # the viewer check opens
    "sweep": Command(
        f"sweep {COAST} --over tracking.sigma_az_mrad=0.5,1,2 --workers 1 --out {{out}}",
        "pslv_c25_coast/sweep.parquet",
        COAST,
    ),
}


class Bundled:
    """The outputs of :data:`BUNDLED`'s commands (see the module docstring)."""

    def __init__(self, out: Path, shared: bool) -> None:
        self.out = out
        self.shared = shared
        self._done: set[str] = set()

    def __call__(self, key: str) -> Path:
        """The ``{out}`` directory once ``key``'s command has run (or was found shared)."""
        cmd = BUNDLED[key]
        if key not in self._done:
            if cmd.needs is not None:
                self(cmd.needs)
            if self.shared:
                self._check_shared(key, cmd)
            else:
                self._execute(cmd)
            self._done.add(key)
        return self.out

    def summary(self, key: str) -> dict:
        """The JSON product of ``key``'s command (summary.json, montecarlo.json)."""
        return json.loads((self(key) / BUNDLED[key].product).read_text(encoding="utf-8"))

    def _execute(self, cmd: Command) -> None:
        from ops_replay.cli import main

        argv = [a.format(out=self.out) for a in cmd.line.split()]
        argv = [str(REPO_ROOT / a) if a.startswith("scenarios/") else a for a in argv]
        assert main([*argv, "--quiet"]) == 0, argv

    def _check_shared(self, key: str, cmd: Command) -> None:
        product = self.out / cmd.product
        if not product.is_file():
            pytest.fail(
                f"{OUTPUTS_ENV}={self.out}: no {cmd.product} — the scenario loop of .ci/run "
                f"does not run {key!r} as tests/acceptance/conftest.py's BUNDLED says"
            )
        if cmd.scenario is not None and product.suffix == ".json":
            from ops_replay.scenario import load_scenario

            sc = load_scenario(REPO_ROOT / cmd.scenario)
            made = json.loads(product.read_text(encoding="utf-8"))
            if (made.get("scenario_sha256"), made.get("seed")) != (sc.sha256, sc.seed):
                pytest.fail(f"{product}: made from another {cmd.scenario} or seed (stale)")


@pytest.fixture(scope="session")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> Bundled:
    shared = os.environ.get(OUTPUTS_ENV)
    if shared:
        return Bundled(Path(shared).resolve(), shared=True)
    return Bundled(tmp_path_factory.mktemp("bundled"), shared=False)


@pytest.fixture(scope="session")
def coast_products():
    """The default coast built in-process once for the session, its filters spread over two
    forked workers (``OPS_REPLAY_WORKERS=2``), for the tests that need the products object."""
    from ops_replay.pipeline.coast import build_products
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("OPS_REPLAY_WORKERS", "2")
        return build_products(load_scenario(DEFAULT_SCENARIO_PATH))


def expectation_failures(summary: dict, scenario: str, table: str = "expect") -> list[str]:
    """The scenario's ``[expect]`` (or ``[expect_montecarlo]``) bounds checked on a summary by
    the product's own checker — what ``--check`` does, without running the scenario again."""
    from ops_replay.pipeline import expect
    from ops_replay.scenario import load_scenario

    sc = load_scenario(REPO_ROOT / scenario)
    return expect.check(summary, getattr(sc, table), source=str(sc.path), table=table)

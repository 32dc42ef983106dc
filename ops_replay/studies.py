"""The study registry: every study ops-replay runs, one :class:`Study` entry each.

A scenario file names its study (``study = "pslv_coast"``); this table is the one place that
maps that name to what the study is made of — its scenario schema, the steps that build its
products, its sinks (tables + summary, Rerun recording), its terminal printer, its summary
model, and which commands besides ``run`` accept it. Adding a study is adding an entry here.

The parts are named as ``"module:attribute"`` and imported only when used (:meth:`Study.load`),
so importing the registry costs nothing and imports nothing of the package: the scenario layer
reads it to pick a schema, the pipeline and the CLI to run a study, without import cycles (an
import-linter contract keeps this module free of project imports).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

__all__ = ["DEFAULT_STUDY", "STUDIES", "Study", "accepting", "get", "names", "with_engine"]


@dataclass(frozen=True)
class Study:
    """One study: its name in scenario files and its parts, as ``"module:attribute"``."""

    name: str  # the scenario file's ``study``
    title: str  # one line for help texts and the README's table
    scenario: str  # the validated scenario model (pydantic), e.g. ``Scenario``
    build: str  # ``build_products(sc, progress=None) -> products`` (products.summary: dict)
    n_steps: str  # ``n_progress_steps(sc) -> int``: the progress bar's steps of ``build``
    tables: str  # ``write_tables(products, table_dir)``: Parquet tables + summary.json
    recording: str  # ``write_recording(products, rrd_path, *, viewer=None, port=…)``
    printer: str  # ``print_summary(summary: dict, file=…)``
    summary: str  # the typed summary model of summary.json
    montecarlo_summary: str | None = None  # … of montecarlo.json (``ops-replay montecarlo``)
    captures: bool = False  # ``capture``, ``replay`` and ``montecarlo`` accept it (radar
    # tracking and telemetry of a flight)
    sweep_figures: tuple[str, ...] | None = None  # ``sweep``'s key figures of a run: glob
    # patterns on the dotted keys of summary.json's numbers (None: every number)
    engine: bool = False  # its ``build`` takes ``engine=``: work over many days on the
    # campaign engine (issue #15); ``run`` then takes --workers / --scheduler
    tdm_replay: str | None = None  # ``replay FILE.tdm --scenario S`` of this study runs this
    # ``execute_tdm_replay(tdm, scenario, out, *, quiet, check) -> exit code`` instead

    def load(self, part: str) -> Any:
        """The object a part names (imported now)."""
        ref = getattr(self, part)
        module, _, attr = ref.partition(":")
        return getattr(importlib.import_module(module), attr)

    def expect_tables(self) -> list[tuple[str, str]]:
        """``(scenario table, summary part)`` for each table of bounds a scenario of this study
        may carry: ``[expect]`` on summary.json, ``[expect_montecarlo]`` on montecarlo.json."""
        tables = [("expect", "summary")]
        if self.montecarlo_summary is not None:
            tables.append(("expect_montecarlo", "montecarlo_summary"))
        return tables

    def accepts(self, command: str) -> bool:
        """Whether CLI ``command`` runs this study's scenarios."""
        return command == "run" or (self.captures and command in _CAPTURE_COMMANDS)


_CAPTURE_COMMANDS = frozenset({"capture", "replay", "montecarlo"})

_REGISTRY: tuple[Study, ...] = (
    Study(
        name="pslv_coast",
        title="PSLV-C25 long coast (and flight to separation): truth, TRAJEX, visibility, "
        "radar filters, antenna pointing",
        scenario="ops_replay.scenario:Scenario",
        build="ops_replay.pipeline.coast:build_products",
        n_steps="ops_replay.pipeline.coast:n_progress_steps",
        tables="ops_replay.sinks.tables:write_tables",
        recording="ops_replay.sinks.rerun.coast:write_recording",
        printer="ops_replay.report.coast:print_summary",
        summary="ops_replay.products.summary.coast:CoastSummary",
        montecarlo_summary="ops_replay.products.summary.montecarlo:MonteCarloSummary",
        captures=True,
        sweep_figures=(
            "filters.*.*.pos_rms_m",
            "filters.*.*.vel_rms_m_s",
            "filters.*.*.nis_mean",
            "filters.*.*.nees_pos_mean",
            "filters.*.*.los_rms_m",
            "filters.*.*.cross_rms_m",
            "filters.*.*.inside_3sigma.*",
            "extrapolation_by_chain.*.*.err_at_end_m",
            "truth.end.alt_m",
        ),
    ),
    Study(
        name="kalpana1_window",
        title="KALPANA-1 launch window (ESSCAN): Earth-sensor chord, year-long window, "
        "eclipse, AMF readings, inclination penalties",
        scenario="ops_replay.scenario.kalpana:KalpanaScenario",
        build="ops_replay.pipeline.esscan.build:build_products",
        n_steps="ops_replay.pipeline.esscan.build:n_progress_steps",
        tables="ops_replay.sinks.tables_esscan:write_tables",
        recording="ops_replay.sinks.rerun.esscan:write_recording",
        printer="ops_replay.report.esscan:print_summary",
        summary="ops_replay.products.summary.esscan:EsscanSummary",
    ),
    Study(
        name="pslv_window",
        title="PSLV-C25 launch window: the coast solved per day, injection, separation and "
        "the ship terminals' placement",
        scenario="ops_replay.scenario.pslv_window:PslvWindowScenario",
        build="ops_replay.pipeline.pslv_window:build_products",
        engine=True,
        n_steps="ops_replay.pipeline.pslv_window:n_progress_steps",
        tables="ops_replay.sinks.tables_pslv_window:write_tables",
        recording="ops_replay.sinks.rerun.pslv_window:write_recording",
        printer="ops_replay.report.pslv_window:print_summary",
        summary="ops_replay.products.summary.window:WindowSummary",
    ),
    Study(
        name="orbit_tracking",
        title="Orbit tracking from real multi-station data: a TDM of two-way ranges and az/el "
        "through an EKF with station biases (replay FILE.tdm --scenario S)",
        scenario="ops_replay.scenario.orbit_tracking:OrbitTrackingScenario",
        build="ops_replay.pipeline.orbit_tracking:build_products",
        n_steps="ops_replay.pipeline.orbit_tracking:n_progress_steps",
        tables="ops_replay.sinks.tables_orbit:write_tables",
        recording="ops_replay.sinks.rerun.orbit:write_recording",
        printer="ops_replay.report.orbit:print_summary",
        summary="ops_replay.products.summary.orbit:OrbitSummary",
        tdm_replay="ops_replay.pipeline.orbit_tracking:execute_tdm_replay",
    ),
)

STUDIES: dict[str, Study] = {s.name: s for s in _REGISTRY}
DEFAULT_STUDY = _REGISTRY[0].name  # the bundled default scenario's study


def get(name: str) -> Study | None:
    """The study of that name, or None."""
    return STUDIES.get(name) if isinstance(name, str) else None


def names() -> list[str]:
    """Every study's name, in registry order."""
    return list(STUDIES)


def with_engine() -> list[str]:
    """The studies whose ``run`` puts its per-day work on the campaign engine."""
    return [s.name for s in STUDIES.values() if s.engine]


def accepting(command: str) -> list[str]:
    """The names of the studies whose scenarios CLI ``command`` runs, in registry order."""
    return [s.name for s in STUDIES.values() if s.accepts(command)]

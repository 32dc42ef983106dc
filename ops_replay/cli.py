"""Command line: ``ops-replay run [SCENARIO] ...`` and ``ops-replay validate SCENARIO``.

Importing this module is cheap: the scenario layer (pydantic) and the pipeline (numpy, rerun,
...) are imported only when a command runs. A :class:`~ops_replay.errors.UserError` becomes one
line ``ops-replay: <message>`` on stderr and its exit code (2); anything else is a bug and keeps
its traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ops_replay import __version__
from ops_replay.errors import UserError, one_line

PROG = "ops-replay"
DEFAULT_OUT = "recordings"
DEFAULT_PORT = 9876
EXIT_INTERRUPTED = 130


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port in 1..65535, got {port}")
    return port


MAX_SEED = 2**63 - 1
"""Seeds are written as int64 (tables, recordings, captures)."""
MAX_FLIGHT_S = 86_400.0
"""--from-s / --to-s: flight times within a day of lift-off, either side."""
MAX_SPEED = 1e6


def _flight_times(from_s: float | None, to_s: float | None) -> None:
    """--from-s / --to-s: finite, within a day of lift-off, and in order (one line, exit 2)."""
    for name, t in (("--from-s", from_s), ("--to-s", to_s)):
        if t is not None and not -MAX_FLIGHT_S <= t <= MAX_FLIGHT_S:  # NaN fails too
            raise UserError(
                f"{name}: expected a finite flight time in [-{MAX_FLIGHT_S:g}, "
                f"{MAX_FLIGHT_S:g}] s (got {t!r})"
            )
    if from_s is not None and to_s is not None and not to_s > from_s:
        raise UserError(
            f"--to-s: expected a flight time after --from-s = {from_s:g} s (got {to_s:g})"
        )


def _scenario_args(cmd: argparse.ArgumentParser, *, out: bool = True) -> None:
    """SCENARIO (default: the bundled one), --out DIR, --seed N and --quiet, as every
    scenario-running command takes them."""
    cmd.add_argument(
        "scenario",
        nargs="?",
        default=None,
        metavar="SCENARIO",
        help="scenario TOML file (default: the bundled pslv_c25_coast.toml)",
    )
    if out:
        cmd.add_argument(
            "--out",
            default=DEFAULT_OUT,
            metavar="DIR",
            help=f"output directory (default: {DEFAULT_OUT})",
        )
    cmd.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="N",
        help="override the seed (an integer from 0 to 2**63 - 1)",
    )
    cmd.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _engine_args(cmd: argparse.ArgumentParser) -> None:
    """--workers N / --scheduler ADDRESS: where a campaign's work runs (issue #15)."""
    where = cmd.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_positive,
        default=None,
        metavar="N",
        help="size of the local dask cluster (127.0.0.1 only; default: one per core); 1: the "
        "serial path in this process",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the existing dask cluster whose scheduler is at ADDRESS "
        "(e.g. tcp://127.0.0.1:8786)",
    )


def _load(args: argparse.Namespace, command: str):
    """The scenario a command runs, with --seed applied; only PSLV coast scenarios for the
    commands other than ``run``."""
    from ops_replay import studies
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario

    scenario = load_scenario(args.scenario if args.scenario is not None else DEFAULT_SCENARIO_PATH)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    if not studies.STUDIES[scenario.study].accepts(command):
        accepted = ", ".join(studies.accepting(command))
        raise UserError(
            f"{scenario.path}: {command} works on {accepted} scenarios (radar tracking and "
            f"telemetry); this one is study {scenario.study!r}"
        )
    return scenario


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Flight-dynamics operations replay on Rerun: a scenario file becomes a "
        "simulation and analysis, written as a Rerun recording (.rrd), Parquet tables and a "
        "summary.json.",
        epilog="exit codes: 0 done; 1 a --check bound violated; 2 bad input (one line names the "
        "file, the field and what was expected); 3 a damaged capture replayed from what could "
        "be recovered; 130 interrupted (outputs written so far stay complete)",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser(
        "run", help="simulate and analyse a scenario; write the recording, tables and summary"
    )
    _scenario_args(run)
    viewer = run.add_mutually_exclusive_group()
    viewer.add_argument(
        "--spawn",
        action="store_true",
        help="also stream to a spawned viewer (bound to 127.0.0.1:PORT; needs a display)",
    )
    viewer.add_argument(
        "--serve",
        action="store_true",
        help=(
            "also serve the recording over gRPC on 127.0.0.1 for "
            "`rerun --bind 127.0.0.1 --connect rerun+http://127.0.0.1:PORT/proxy`"
        ),
    )
    run.add_argument(
        "--port",
        type=_port,
        default=DEFAULT_PORT,
        metavar="N",
        help=f"viewer port (default: {DEFAULT_PORT})",
    )
    run.add_argument(
        "--check",
        action="store_true",
        help="check the scenario's [expect] bounds; exit 1 naming each one violated",
    )
    _engine_args(run)  # a study over many days (pslv_window): where its per-day work runs
    run.set_defaults(handler=_cmd_run)

    mc = commands.add_parser(
        "montecarlo", help="repeat a scenario's radar filters over seeded runs"
    )
    _scenario_args(mc)
    mc.add_argument(
        "--runs", type=_positive, default=100, metavar="N", help="number of runs (default: 100)"
    )
    mc.add_argument(
        "--batch-runs",
        type=_positive,
        default=None,
        metavar="B",
        help="runs per batch (a worker's memory; default: 50); the figures do not depend on it",
    )
    _engine_args(mc)
    mc.add_argument(
        "--check",
        action="store_true",
        help="check the scenario's [expect_montecarlo] bounds; exit 1 if violated",
    )
    mc.set_defaults(handler=_cmd_montecarlo)

    sw = commands.add_parser(
        "sweep",
        help="run a scenario (and its Monte Carlo) for every combination of swept values; "
        "write one table and one recording of the figures against them",
    )
    _scenario_args(sw)
    sw.add_argument(
        "--over",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="a scenario key (dotted, e.g. tracking.sigma_az_mrad) and its values; repeatable: "
        "every combination runs",
    )
    sw.add_argument(
        "--runs",
        type=_positive,
        default=None,
        metavar="N",
        help="also a Monte Carlo of N runs per combination (pslv_coast scenarios)",
    )
    _engine_args(sw)
    sw.set_defaults(handler=_cmd_sweep)

    cap = commands.add_parser(
        "capture", help="write what the range would log during a scenario (MCAP)"
    )
    _scenario_args(cap, out=False)
    cap.add_argument("--out", required=True, metavar="FILE.mcap", help="capture file to write")
    cap.set_defaults(handler=_cmd_capture)

    rep = commands.add_parser(
        "replay",
        help="run the pipeline on a capture (MCAP) or a CCSDS TDM and write the recording and "
        "tables",
    )
    rep.add_argument(
        "capture", metavar="FILE.mcap|FILE.tdm", help="capture or TDM (KVN or XML) to replay"
    )
    rep.add_argument(
        "--reference",
        default=None,
        metavar="FILE.oem",
        help="CCSDS OEM of a reference trajectory: the error-versus-3σ figures are taken "
        "against it (a TDM, or a capture without truth)",
    )
    rep.add_argument(
        "--nav",
        action="append",
        default=[],
        metavar="CHAIN=FILE.oem",
        help="a navigation chain's telemetered states as an OEM (a TDM replay; repeatable)",
    )
    rep.add_argument(
        "--scenario",
        default=None,
        metavar="S",
        help="scenario for station geometry and filter settings "
        "(default: the bundled one the capture names)",
    )
    rep.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"output directory (default: {DEFAULT_OUT})",
    )
    rep.add_argument(
        "--speed",
        default=None,
        metavar="X",
        help="stream live, paced: a factor of flight time (1 = real time) or 'max'",
    )
    live = rep.add_mutually_exclusive_group()
    live.add_argument(
        "--spawn",
        action="store_true",
        help="stream to a spawned viewer (bound to 127.0.0.1:PORT; needs a display)",
    )
    live.add_argument(
        "--serve",
        action="store_true",
        help=(
            "serve the stream over gRPC on 127.0.0.1 for "
            "`rerun --bind 127.0.0.1 --connect rerun+http://127.0.0.1:PORT/proxy`"
        ),
    )
    rep.add_argument(
        "--port",
        type=_port,
        default=DEFAULT_PORT,
        metavar="N",
        help=f"viewer port (default: {DEFAULT_PORT})",
    )
    rep.add_argument(
        "--from-s",
        type=float,
        default=None,
        metavar="T",
        help="stream from this flight time (s, within a day of lift-off)",
    )
    rep.add_argument(
        "--to-s",
        type=float,
        default=None,
        metavar="T",
        help="stream up to this flight time (after --from-s)",
    )
    rep.add_argument("--quiet", action="store_true", help="print nothing but errors")
    rep.add_argument("--check", action="store_true", help="check the scenario's [expect] bounds")
    rep.set_defaults(handler=_cmd_replay)

    exp = commands.add_parser(
        "export-tdm", help="write a capture's radar streams as a CCSDS TDM (KVN or XML)"
    )
    exp.add_argument("capture", metavar="CAPTURE.mcap", help="capture to export")
    exp.add_argument("--out", required=True, metavar="FILE.tdm", help="TDM file to write")
    exp.add_argument(
        "--scenario",
        default=None,
        metavar="S",
        help="scenario whose [tdm] participants name the stations (default: the bundled one "
        "the capture names)",
    )
    exp.add_argument("--xml", action="store_true", help="write the XML encoding (default: KVN)")
    exp.add_argument(
        "--nav",
        action="store_true",
        help="also write each navigation chain's telemetry as FILE_<chain>.oem (for replay --nav)",
    )
    exp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    exp.set_defaults(handler=_cmd_export_tdm)

    check = commands.add_parser(
        "viewer-check",
        help="open recordings in a headless Rerun viewer and check every tab: no view empty, "
        "none with a warning; screenshots of each tab",
    )
    check.add_argument("recordings", nargs="+", metavar="FILE.rrd", help="recordings to check")
    check.add_argument(
        "--screens",
        default=None,
        metavar="DIR",
        help="where the PNG of each tab and report.json go (default: screens/ beside the "
        "first recording)",
    )
    check.add_argument("--quiet", action="store_true", help="print nothing but failures")
    check.set_defaults(handler=_cmd_viewer_check)

    validate = commands.add_parser("validate", help="check a scenario file and exit")
    validate.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file")
    validate.set_defaults(handler=_cmd_validate)
    return parser


def _cmd_validate(args: argparse.Namespace) -> int:
    from ops_replay.scenario import load_scenario, require_bound_names

    scenario = load_scenario(args.scenario)
    require_bound_names(scenario)
    stations = getattr(scenario, "stations", None)
    extra = f", {len(stations)} stations" if stations is not None else ""
    print(
        f"{args.scenario}: valid (schema {scenario.schema_version}, study {scenario.study}{extra})"
    )
    return 0


def _cmd_viewer_check(args: argparse.Namespace) -> int:
    from ops_replay.sinks.rerun import viewer_check

    paths = [Path(p) for p in args.recordings]
    screens = Path(args.screens) if args.screens else paths[0].parent / "screens"
    report = viewer_check.check_recordings(paths, screens, progress=None if args.quiet else print)
    failures = report.failures()
    for line in failures:
        _say(line)
    n_pages = sum(len(r.pages) for r in report.recordings)
    n_views = sum(len(p.views) for r in report.recordings for p in r.pages)
    if not args.quiet or failures:
        print(
            f"viewer check: {len(report.recordings)} recordings, {n_pages} tabs, {n_views} views "
            f"in {report.seconds:.0f} s: {len(failures) or 'no'} failures; screenshots in "
            f"{screens}/"
        )
    return 1 if failures else 0


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = _load(args, "run")
    viewer = "spawn" if args.spawn else "serve" if args.serve else None

    from ops_replay.pipeline import execute

    return execute(
        scenario,
        out_dir=Path(args.out),
        viewer=viewer,
        port=args.port,
        quiet=args.quiet,
        check=args.check,
        workers=args.workers,
        scheduler=args.scheduler,
    )


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    scenario = _load(args, "montecarlo")
    from ops_replay.pipeline.montecarlo import execute

    return execute(
        scenario,
        out_dir=Path(args.out),
        runs=args.runs,
        quiet=args.quiet,
        check=args.check,
        workers=args.workers,
        scheduler=args.scheduler,
        batch_runs=args.batch_runs,
    )


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ops_replay.pipeline.sweep import execute_sweep

    return execute_sweep(
        args.scenario,
        args.over,
        out_dir=Path(args.out),
        seed=args.seed,
        runs=args.runs,
        workers=args.workers,
        scheduler=args.scheduler,
        quiet=args.quiet,
    )


def _cmd_capture(args: argparse.Namespace) -> int:
    scenario = _load(args, "capture")
    from ops_replay.pipeline.replay import execute_capture

    return execute_capture(scenario, Path(args.out), quiet=args.quiet)


def _speed(text: str | None) -> tuple[bool, float | None]:
    """(live, speed): 'max' → (True, None); a positive number → (True, x); None → (False, …)."""
    if text is None:
        return False, None
    if text == "max":
        return True, None
    try:
        x = float(text)
    except ValueError:
        raise UserError(f"--speed: expected a positive factor or 'max' (got {text!r})") from None
    if not 0 < x <= MAX_SPEED:  # NaN and inf fail too
        raise UserError(
            f"--speed: expected a positive finite factor up to {MAX_SPEED:g} or 'max' "
            f"(got {text!r})"
        )
    return True, x


def _cmd_replay(args: argparse.Namespace) -> int:
    from ops_replay.pipeline.replay import execute_replay

    live, speed = _speed(args.speed)
    _flight_times(args.from_s, args.to_s)
    viewer = "spawn" if args.spawn else "serve" if args.serve else None
    if viewer is not None and not live:
        live, speed = True, 1.0  # a viewer without --speed: real time
    return execute_replay(
        Path(args.capture),
        Path(args.scenario) if args.scenario else None,
        Path(args.out),
        viewer=viewer,
        port=args.port,
        speed=speed,
        live=live,
        from_s=args.from_s,
        to_s=args.to_s,
        quiet=args.quiet,
        check=args.check,
        reference=Path(args.reference) if args.reference else None,
        nav=_nav_pairs(args.nav),
    )


def _nav_pairs(items: list[str]) -> dict[str, Path]:
    """``--nav CHAIN=FILE.oem`` (repeatable) → {chain: path}; each chain at most once."""
    out: dict[str, Path] = {}
    for item in items:
        chain, sep, path = item.partition("=")
        if not sep or not chain or not path:
            raise UserError(f"--nav: expected CHAIN=FILE.oem (got {item!r})")
        if chain in out:
            raise UserError(f"--nav: chain {chain!r} given twice")
        out[chain] = Path(path)
    return out


def _cmd_export_tdm(args: argparse.Namespace) -> int:
    from ops_replay.pipeline.tdm_replay import execute_export_tdm

    return execute_export_tdm(
        Path(args.capture),
        Path(args.out),
        Path(args.scenario) if args.scenario else None,
        encoding="XML" if args.xml else "KVN",
        nav=args.nav,
        quiet=args.quiet,
    )


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {n}")
    return n


def _say(message: str) -> None:
    print(f"{PROG}: {one_line(message)}", file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (the console script passes it to sys.exit)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # usage errors (2), --help / --version (0)
        return exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    try:
        return int(args.handler(args))
    except UserError as err:
        _say(str(err))
        return err.exit_code
    except KeyboardInterrupt:
        _say("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())

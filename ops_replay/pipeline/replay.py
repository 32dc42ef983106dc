"""Captures and replay (issue #5): ``capture`` writes what the range would log; ``replay`` reads
a capture — not the simulation — and runs the same processing as ``run`` (the same function:
:func:`ops_replay.pipeline.coast.process_capture`), writing the same ``.rrd`` and tables;
optionally it streams the result live, paced by flight time, for controller training.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

from .. import studies
from ..errors import OutputError, ScenarioError
from ..products import Event
from ..products.summary.coast import Damage, LostMessages, ReplaySummary, TdmIntake
from ..scenario import DEFAULT_SCENARIO_PATH, Scenario, load_scenario, require_bound_names
from ..studies import accepting
from . import check_expectations, coast, run_study, study_of

EXIT_DAMAGED = 3  # a damaged capture was replayed from what could be recovered


def execute_capture(sc: Scenario, out_path: Path, quiet: bool = False) -> int:
    """Simulate ``sc`` and write its capture to ``out_path`` (MCAP)."""
    from ..sinks.mcap_capture import write_capture
    from .simulate import simulate_capture

    capture = simulate_capture(sc)
    out_path = Path(out_path)
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        write_capture(capture, out_path)
    except OSError as err:
        raise OutputError(f"{out_path}: cannot write the capture: {err.strerror or err}") from err
    if not quiet:
        n_radar = sum(len(r.t_s) for r in capture.radars)
        n_nav = sum(len(n.t_s) for n in capture.nav)
        print(
            f"wrote {out_path}: {n_radar} radar samples from {len(capture.radars)} radars, "
            f"{n_nav} telemetry states from {len(capture.nav)} chains, "
            f"{len(capture.status)} station status changes, {len(capture.events)} events"
            + (", simulation-only truth" if capture.truth is not None else "")
        )
    return 0


def scenario_for(capture, scenario_path: Path | None) -> Scenario:
    """The scenario to replay with: the one given, else the bundled one the capture names."""
    if scenario_path is not None:
        sc = load_scenario(scenario_path)
        if not study_of(sc).accepts("replay"):
            replayable = ", ".join(repr(name) for name in accepting("replay"))
            raise ScenarioError(
                f"{scenario_path}: study: expected {replayable} to replay a tracking capture "
                f"(got {sc.study!r})"
            )
        return sc
    # The capture's metadata is data, never a path: its name is only matched against the
    # bundled scenarios' names.
    name = capture.meta.scenario_name
    bundled = {p.stem: p for p in DEFAULT_SCENARIO_PATH.parent.glob("*.toml") if p.is_file()}
    if name not in bundled:
        shown = ascii(name[:80]) + ("…" if len(name) > 80 else "")
        raise ScenarioError(
            f"the capture names scenario {shown}, which is not a bundled scenario; "
            "pass --scenario FILE"
        )
    return load_scenario(bundled[name])


def _span(x) -> str:
    if x.t_first_s is None:
        return "time unknown"
    if x.t_first_s == x.t_last_s:
        return f"t = {x.t_first_s:.1f} s"
    return f"t = {x.t_first_s:.1f}–{x.t_last_s:.1f} s"


def drop_off_grid(sc: Scenario, capture):
    """Radar samples off the scenario's tracking grid (a damaged log_time, say) are lost, not a
    traceback: dropped and named (issue #12)."""
    import numpy as np

    from ..products.capture import Lost
    from .flight import liftoff_frame

    grid = liftoff_frame(sc).t_s
    radars, lost = [], []
    for rs in capture.radars:
        idx = np.clip(np.searchsorted(grid, rs.t_s - 1e-6), 0, len(grid) - 1)
        ok = np.abs(grid[idx] - rs.t_s) < 1e-6
        if ok.all():
            radars.append(rs)
            continue
        bad = rs.t_s[~ok]
        lost.append(
            Lost(
                f"/radar/{rs.station}/measurement",
                "off_grid",
                int(bad.size),
                float(bad.min()),
                float(bad.max()),
            )
        )
        radars.append(
            dataclasses.replace(
                rs,
                **{
                    f.name: getattr(rs, f.name)[ok]
                    for f in dataclasses.fields(rs)
                    if isinstance(getattr(rs, f.name), np.ndarray)
                },
            )
        )
    if not lost:
        return capture
    damage = dataclasses.replace(capture.damage, lost=[*capture.damage.lost, *lost])
    return dataclasses.replace(capture, radars=radars, damage=damage)


def loss_lines(damage) -> list[str]:
    """One line per loss and per check that could not be made (printed even with --quiet)."""
    lines = [f"lost: {x.channel}: {x.count} messages ({x.reason}), {_span(x)}" for x in damage.lost]
    lines += [f"unverified: {u}" for u in damage.unverified]
    if damage.unknown_records:
        lines.append(f"unknown records: {damage.unknown_records} records of unknown type skipped")
    if damage.chunk_index_mismatches:
        lines.append(
            f"chunk index: {damage.chunk_index_mismatches} chunks disagree with it (see notes)"
        )
    return lines


def loss_events(damage, t_lo: float, t_hi: float) -> list[Event]:
    """The recording's event log: a WARN per lost channel and reason, an ERROR for integrity
    failures (at the loss's start, clipped to the coast; at its start when unknown)."""

    def at(t):
        return t_lo if t is None or not math.isfinite(t) else min(max(t, t_lo), t_hi)

    events = [
        Event(
            at(x.t_first_s),
            "CAPTURE_LOSS",
            f"capture lost {x.count} messages of {x.channel} ({x.reason}), {_span(x)}",
            level="WARN",
        )
        for x in damage.lost
    ]
    d = damage
    if d.truncated or d.crc_errors or d.summary_missing or d.unknown_records:
        events.append(
            Event(
                t_lo,
                "CAPTURE_DAMAGED",
                "capture damaged: "
                + ", ".join(
                    part
                    for part, on in (
                        (f"truncated at byte {d.truncated_at_offset}", d.truncated),
                        (f"{d.crc_errors} CRC errors", d.crc_errors),
                        ("no summary section", d.summary_missing),
                        (f"{d.unknown_records} unknown records", d.unknown_records),
                    )
                    if on
                ),
                level="ERROR",
            )
        )
    events += [
        Event(t_lo, "CAPTURE_UNVERIFIED", f"capture not verified: {u}", level="WARN")
        for u in d.unverified
    ]
    return events


def _study_named(scenario_path: Path | None) -> str | None:
    """The ``study`` a scenario file names (None without one); bad files fail later."""
    if scenario_path is None:
        return None
    from ..scenario.loading import read_scenario_table

    data, _ = read_scenario_table(scenario_path)
    return data.get("study") if isinstance(data, dict) else None


def execute_replay(
    capture_path: Path,
    scenario_path: Path | None,
    out_dir: Path,
    *,
    viewer: str | None = None,
    port: int = 9876,
    speed: float | None = None,
    live: bool = False,
    from_s: float | None = None,
    to_s: float | None = None,
    quiet: bool = False,
    check: bool = False,
    reference: Path | None = None,
    nav: dict[str, Path] | None = None,
) -> int:
    """Replay a capture (MCAP) or a CCSDS TDM; exit 0, 1 (``--check`` failed), or 3 (the
    capture was damaged, or observations of the TDM could not be used).

    ``reference``: an OEM the errors are taken against (a TDM, or a capture without truth);
    ``nav``: chain → OEM of its telemetered states (a TDM only)."""
    from ..report.progress import progress_bar
    from ..sinks.mcap_read import read_capture
    from ..sinks.rerun.coast import blueprint
    from .tdm_replay import is_tdm, load_tdm_capture, reference_truth

    own = studies.get(_study_named(scenario_path)) if is_tdm(Path(capture_path)) else None
    if own is not None and own.tdm_replay is not None:  # a study with its own TDM processing
        return own.load("tdm_replay")(
            capture_path, scenario_path, out_dir, quiet=quiet, check=check
        )
    tdm_summary = None
    if is_tdm(Path(capture_path)):
        sc, capture, tdm_summary = load_tdm_capture(
            Path(capture_path), scenario_path, reference, nav
        )
    else:
        if nav:
            raise ScenarioError(
                f"{capture_path}: --nav is for a TDM replay: a capture carries its own telemetry"
            )
        capture = read_capture(Path(capture_path))
        sc = scenario_for(capture, scenario_path)
        if reference is not None:
            if capture.truth is not None:
                raise ScenarioError(
                    f"{capture_path}: --reference: expected a capture without truth (this one "
                    "has the simulation's own)"
                )
            capture = dataclasses.replace(capture, truth=reference_truth(sc, reference))
    if check:  # its bounds' names before the replay
        require_bound_names(sc, ("expect",))
    if sc.seed != capture.meta.seed:
        sc = sc.with_seed(capture.meta.seed)  # labels only: nothing is drawn in a replay
    notes = []
    if capture.meta.scenario_sha256 != sc.sha256:
        notes.append(
            f"the capture was written with another version of {sc.path.name} "
            f"(sha256 {capture.meta.scenario_sha256[:12]}…, this one "
            f"{sc.sha256[:12]}…): station geometry and filter settings are this "
            "file's"
        )
    out_dir = Path(out_dir)
    rrd_path = out_dir / f"{sc.name}.rrd"

    capture = drop_off_grid(sc, capture)
    damage = capture.damage
    not_made: list[str] = []

    def process(sc, progress):
        try:
            products = coast.build_products(sc, progress=progress, capture=capture)
        except coast.CaptureMismatch as err:
            if damage.damaged:
                # Nothing of the study can be made from what is left: say so and why.
                raise ScenarioError(
                    f"{capture_path}: damaged capture: what is left does not allow a replay "
                    f"({err}); see the losses above"
                ) from None
            raise ScenarioError(f"{capture_path}: does not fit scenario {sc.path}: {err}") from None
        if damage.damaged:
            cap = products.summary.capture
            for n in cap.chains_missing:
                if "carried back" in n or n.startswith(f"{coast.NOMINAL_CHAIN}:"):
                    # made, from less: a degraded start, or the nominal state of a TDM
                    notes.append(f"degraded: extrapolation from {n}")
                else:
                    not_made.append(f"extrapolation from {n}")
            if cap.truth_note:
                not_made.append(f"truth-based error figures: {cap.truth_note}")
        if not damage.damaged:
            return products
        t_lo, t_hi = float(sc.coast.start_s), float(sc.coast.end_s)
        events = sorted(
            [*products.events, *loss_events(damage, t_lo, t_hi)], key=lambda ev: (ev.t_s, ev.name)
        )
        return dataclasses.replace(products, events=events)

    def amend():
        fields = {k: v for k, v in vars(damage).items() if k not in ("lost", "unverified")}
        extra = {"tdm": TdmIntake.model_validate(tdm_summary)} if tdm_summary else {}
        return {
            **extra,
            "replay": ReplaySummary(
                capture=str(capture_path),
                notes=notes,
                damage=Damage.model_validate(fields),
                lost=[LostMessages.model_validate(vars(x)) for x in damage.lost],
                unverified=list(damage.unverified),
                not_made=list(not_made),
                damaged=damage.damaged,
            ),
        }

    if damage.damaged:  # before the work, and whatever --quiet says: losses are never silent
        for line in loss_lines(damage):
            print(line, file=sys.stderr)
    products = run_study(sc, out_dir, build=process, amend=amend, quiet=quiet)
    for n in not_made:
        print(f"not made: {n}", file=sys.stderr)
    for n in notes if damage.damaged else []:
        if n.startswith("degraded: "):
            print(n, file=sys.stderr)
    if not quiet:
        for n in notes:
            print(f"note: {n}")
    if damage.damaged:
        d = damage
        print(
            f"capture damaged: {d.messages_recovered} messages recovered"
            + (f", {d.messages_lost} lost" if d.lost else "")
            + (f", truncated at byte {d.truncated_at_offset}" if d.truncated else "")
            + (", no summary section" if d.summary_missing else "")
            + (f", {d.crc_errors} CRC errors" if d.crc_errors else "")
            + (f", {len(d.unverified)} checks not possible" if d.unverified else ""),
            file=sys.stderr,
        )
    skipped = {k: v for k, v in damage.skipped.items() if v}
    if skipped:
        print(
            "skipped messages: " + ", ".join(f"{k} {v}" for k, v in skipped.items()),
            file=sys.stderr,
        )
    if live:
        from ..sinks.rerun.live import stream_live

        live_path = out_dir / f"{sc.name}_live.rrd"
        with progress_bar(100, quiet=quiet or speed is not None) as advance:
            done = [0]

            def tick(t_done, t_total):
                k = int(100 * t_done / t_total) if t_total else 100
                while done[0] < k:
                    advance("streaming")
                    done[0] += 1

            rep = stream_live(
                rrd_path,
                live_path,
                products.info,
                blueprint(products),
                speed=speed,
                viewer=viewer,
                port=port,
                from_s=from_s,
                to_s=to_s,
                progress=tick,
            )
        if not quiet:
            pace = "max" if speed is None else f"{speed:g}×"
            print(
                f"streamed {rep.streamed_from_s:.1f}–{rep.streamed_until_s:.1f} s at {pace} in "
                f"{rep.wall_s:.2f} s ({rep.realtime_factor:.0f}× flight time), lag max "
                f"{rep.lag_max_s * 1e3:.1f} ms, p99 {rep.lag_p99_s * 1e3:.1f} ms"
                + (" — interrupted" if rep.interrupted else "")
                + f"; wrote {live_path}"
            )
    code = 130 if live and rep.interrupted else 0
    if check and code == 0:
        code = check_expectations(sc, products.summary.model_dump(), quiet)
    if damage.damaged:
        return EXIT_DAMAGED
    return code

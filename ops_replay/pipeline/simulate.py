"""The simulation side of a run: what the range *would have logged* (issue #5), as a
:class:`~ops_replay.products.capture.Capture` — the same object ``ops-replay replay`` reads from
an MCAP file. ``run`` is simulate → capture → process; ``replay`` is read → capture → process, so
both go through exactly the same processing.

Navigation telemetry model (issue #5 §1, paper §2): each chain (INS, GAINS) hands over a state at
PS3 burn-out equal to the truth plus its seeded error (N(0, σ²) per ECI axis, the scenario's
σ), and through the coast navigates free-inertially — its solution is its burn-out state carried
by its on-board gravity model (two-body + J2, no drag: accelerometers read only drag, ≈1e-5
m/s², below an INS's bias). The chain's error therefore evolves as the dynamics carry the
burn-out error, plus the un-modelled drag. Frames are telemetered at 2 Hz (paper §2) while any
station sees the vehicle above its mask; the frame names the first such station in the
scenario's order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import frames
from ..core.dynamics import propagate
from ..core.kepler import kepler_universal
from ..core.navigation import chain_generator, perturbed_state
from ..products import LookAngles, StationGeometry, Window
from ..products.capture import (
    Capture,
    CaptureMeta,
    LoggedEvent,
    NavStream,
    RadarStream,
    StationStatus,
    TruthStream,
)
from ..scenario import TRUTH_START, Scenario
from .flight import force_model, liftoff_frame, station_geometry, truth_trajectory
from .tracking import radar_passes

TELEMETRY_RATE_HZ = 2.0  # paper §2: "telemetry data ... acquired at ... 2 Hz"


def telemetry_grid(start_s: float, end_s: float, rate_hz: float = TELEMETRY_RATE_HZ):
    n = int(np.floor((end_s - start_s) * rate_hz + 1e-9))
    return start_s + np.arange(n + 1) / rate_hz


def nav_streams(sc: Scenario, fr, looks: list[LookAngles], truth=None) -> list[NavStream]:
    """Every navigation chain's telemetered solution (see the module docstring). Through a PS4
    burn (issue #6) the chain's accelerometers sense the thrust: its solution is taken as the
    truth plus the error it had at ignition, held (the burn's 10 minutes add little to an
    error carried from burn-out)."""
    t_tm = telemetry_grid(fr.t_s[0], fr.t_s[-1])
    # Which station receives each telemetry frame: the first that sees the vehicle there.
    idx = np.clip(np.searchsorted(fr.t_s, t_tm - 1e-9), 0, len(fr.t_s) - 1)
    receiver = np.full(len(t_tm), "", dtype=object)
    lost = {}
    for f in sc.faults:
        if f.kind == "station_lost":
            lost[f.station] = lost.get(f.station, np.zeros(len(t_tm), bool)) | f.active(t_tm)
    nobody_lost = np.zeros(len(t_tm), bool)
    for lk in looks:
        free = (receiver == "") & lk.visible[idx] & ~lost.get(lk.station, nobody_lost)
        receiver[free] = lk.station
    seen = receiver != ""
    on_board = force_model(fr.earth, sc.dynamics, drag=False)
    out = []
    for chain, nav in sc.navigation.items():
        r0, v0 = perturbed_state(
            fr.r0_eci_m,
            fr.v0_eci_m_s,
            nav.position_sigma_m,
            nav.velocity_sigma_m_s,
            chain_generator(sc.seed, chain),
        )
        prop = propagate(r0, v0, t_tm, on_board, rtol=sc.dynamics.rtol, atol_m=sc.dynamics.atol_m)
        r_e, v_e = fr.to_ecef(t_tm, prop.r_eci_m, prop.v_eci_m_s)
        # The burn-out frame carries the chain's state exactly as handed over (no integration
        # round-off at t0), so that replay starts from the same numbers.
        r_e[0], v_e[0] = fr.to_ecef(t_tm[0], r0, v0)
        if sc.burn is not None and truth is not None:
            on_grid = np.clip(np.searchsorted(fr.t_s, t_tm - 1e-9), 0, len(fr.t_s) - 1)
            after = t_tm > sc.burn.ignition_s
            k_ign = int(np.flatnonzero(t_tm <= sc.burn.ignition_s)[-1])
            dr = r_e[k_ign] - truth.r_ecef_m[on_grid[k_ign]]
            dv = v_e[k_ign] - truth.v_ecef_m_s[on_grid[k_ign]]
            r_e[after] = truth.r_ecef_m[on_grid[after]] + dr
            v_e[after] = truth.v_ecef_m_s[on_grid[after]] + dv
        keep = seen.copy()
        for f in sc.faults:
            if f.kind == "telemetry_gap" and (f.chains is None or chain in f.chains):
                keep &= ~f.active(t_tm)
            if f.kind == "nav_chain_failure" and f.chain == chain:
                keep &= ~f.active(t_tm)
        out.append(NavStream(chain, t_tm[keep], r_e[keep], v_e[keep], receiver[keep].astype(str)))
    return out


def status_log(sc: Scenario, windows: list[Window]) -> list[StationStatus]:
    """AOS/LOS as the range logs them: the visibility windows, cut where a station is lost."""
    out = []
    for w in windows:
        aos, los = w.aos_s, (None if w.los_truncated else w.los_s)
        for f in sc.faults:
            if f.kind != "station_lost" or f.station != w.station:
                continue
            end = np.inf if f.end_s is None else f.end_s
            if f.start_s <= aos < end:  # lost before acquisition: acquires when restored
                aos = end if end < (los if los is not None else np.inf) else None
            if aos is not None and aos < f.start_s < (los if los is not None else np.inf):
                out.append(StationStatus(f.start_s, w.station, "LOS"))
                if end < (los if los is not None else np.inf):
                    out.append(StationStatus(float(end), w.station, "AOS"))
        if aos is not None:
            out.append(StationStatus(float(aos), w.station, "AOS"))
        if los is not None and aos is not None:
            out.append(StationStatus(los, w.station, "LOS"))
    return sorted(out, key=lambda s: (s.t_s, s.station))


def fault_events(sc: Scenario) -> list[LoggedEvent]:
    """Each fault's start and end in the event log, as an operator would be told."""
    out = []
    for f in sc.faults:
        who = f.station or f.chain or ", ".join(f.chains or []) or "all chains"
        out.append(
            LoggedEvent(
                f.start_s,
                f"FAULT_{f.kind.upper()}",
                f"fault: {f.kind} ({who}) from {f.start_s:.1f} s",
                "WARN",
            )
        )
        if f.end_s is not None:
            out.append(
                LoggedEvent(
                    f.end_s,
                    f"FAULT_{f.kind.upper()}_END",
                    f"fault cleared: {f.kind} ({who}) at {f.end_s:.1f} s",
                    "INFO",
                )
            )
    return out


def apply_radar_faults(sc: Scenario, stream: RadarStream) -> RadarStream | None:
    """Dropouts flag samples invalid; bursts and biases change them; a lost station's samples
    are gone. Burst draws come from the scenario's seed, keyed by the fault's position."""
    t = stream.t_s
    keep = np.ones(len(t), bool)
    rng_, az, el = stream.range_m.copy(), stream.az_rad.copy(), stream.el_rad.copy()
    quality = stream.quality.copy()
    for i, f in enumerate(sc.faults):
        if f.station != stream.station:
            continue
        on = f.active(t)
        if f.kind == "radar_dropout":
            quality[on] = 2
        elif f.kind == "station_lost":
            keep &= ~on
        elif f.kind == "radar_bias":
            rng_[on] += f.range_m
            az[on] += 1e-3 * f.az_mrad
            el[on] += 1e-3 * f.el_mrad
        elif f.kind == "outlier_burst":
            g = chain_generator(sc.seed, f"fault:{i}")
            hit = on & (g.random(len(t)) < f.fraction)
            sign = np.where(g.random((len(t), 3)) < 0.5, -1.0, 1.0)
            sig = np.stack([stream.sigma_range_m, stream.sigma_az_rad, stream.sigma_el_rad], -1)
            off = hit[:, None] * sign * f.size_sigma * sig
            rng_, az, el = rng_ + off[:, 0], az + off[:, 1], el + off[:, 2]
    az = np.mod(az, 2.0 * np.pi)
    if keep.sum() < 2:
        return None
    return RadarStream(
        stream.station,
        t[keep],
        rng_[keep],
        az[keep],
        el[keep],
        stream.sigma_range_m[keep],
        stream.sigma_az_rad[keep],
        stream.sigma_el_rad[keep],
        quality[keep],
    )


def radar_streams(sc: Scenario, tracks, looks) -> list[RadarStream]:
    if sc.tracking is None:
        return []
    out = []
    for rp in radar_passes(sc, tracks, looks):
        m = len(rp.t_s)
        stream = apply_radar_faults(
            sc,
            RadarStream(
                station=rp.station,
                t_s=rp.t_s,
                range_m=rp.z[0, :, 0],
                az_rad=rp.z[0, :, 1],
                el_rad=rp.z[0, :, 2],
                sigma_range_m=np.full(m, rp.sigmas[0]),
                sigma_az_rad=np.full(m, rp.sigmas[1]),
                sigma_el_rad=np.full(m, rp.sigmas[2]),
                quality=np.zeros(m, np.int8),
            ),
        )
        if stream is not None:
            out.append(stream)
    return out


@dataclass(frozen=True)
class Simulation:
    """A simulated flight: what the range would log (with the truth on its own,
    simulation-only stream), and the stations' geometry along the truth — exactly what
    processing the capture would compute again from its truth stream."""

    capture: Capture
    geometry: StationGeometry


def simulate(sc: Scenario) -> Simulation:
    """Simulate the scenario: the truth, the stations along it, and the capture."""
    fr = liftoff_frame(sc)
    truth = truth_trajectory(sc, fr)
    geometry = station_geometry(sc, fr, truth)
    events = sorted(
        [*(LoggedEvent(e.t_s, e.code, e.text) for e in sc.events), *fault_events(sc)],
        key=lambda e: (e.t_s, e.code),
    )
    capture = Capture(
        meta=CaptureMeta(sc.name, sc.sha256, sc.seed, fr.liftoff_utc_ns, simulated=True),
        radars=radar_streams(sc, geometry.tracks, geometry.looks),
        nav=nav_streams(sc, fr, geometry.looks, truth),
        status=status_log(sc, geometry.windows),
        events=events,
        truth=TruthStream(truth.t_s, truth.r_ecef_m, truth.v_ecef_m_s),
    )
    return Simulation(capture, geometry)


def simulate_capture(sc: Scenario) -> Capture:
    """What the range would log during the scenario (see :func:`simulate`)."""
    return simulate(sc).capture


def _first_state_after_loss(capture: Capture, nav, t0: float, t_end: float) -> int | None:
    """Index of a damaged capture's first state of ``nav`` inside the coast, or None (an
    intact capture: a missing state there is the scenario's own, e.g. a failed chain)."""
    if not capture.damage.damaged or nav is None:
        return None
    inside = np.flatnonzero((nav.t_s > t0) & (nav.t_s <= t_end))
    return int(inside[0]) if inside.size else None


def chain_starts(sc: Scenario, fr, capture: Capture, truth) -> tuple[dict, list[str]]:
    """Each extrapolation chain's start, in ECI: that chain's telemetry state at the coast's
    start (issue #5 §2: "both run and replay start each chain from that chain's telemetry state
    at t = 405.0 s"); ``truth_start`` from the simulation-only truth. Chains without a state
    there are left out and named in the returned notes."""
    t0 = float(fr.t_s[0])
    by_chain = {n.chain: n for n in capture.nav}
    starts, notes = {}, []
    for chain in sc.extrapolation.chains:
        if chain == TRUTH_START:
            if truth is None:
                notes.append("truth_start: the capture has no truth")
                continue
            starts[chain] = (truth.r_eci_m[0].copy(), truth.v_eci_m_s[0].copy())
            continue
        nav = by_chain.get(chain)
        hit = None if nav is None else np.flatnonzero(np.abs(nav.t_s - t0) < 1e-6)
        if hit is None or hit.size == 0:
            later = _first_state_after_loss(capture, nav, t0, float(fr.t_s[-1]))
            if later is None:
                notes.append(f"{chain}: no telemetry state at t = {t0:.1f} s")
                continue
            # A damaged capture lost the chain's state at t0 (issue #12): start from its
            # first state left, carried back to t0 on a two-body orbit — named, not silent.
            k = later
            t1 = float(nav.t_s[k])
            r1, v1 = frames.eci_from_ecef_state(
                nav.r_ecef_m[k], nav.v_ecef_m_s[k], t1, fr.theta0_rad, fr.earth.omega_rad_s
            )
            r, v = kepler_universal(r1, v1, [t0 - t1], fr.earth.mu_m3_s2)
            starts[chain] = (r[0], v[0])
            notes.append(
                f"{chain}: no telemetry state at t = {t0:.1f} s (lost from the capture): "
                f"started from its state at t = {t1:.1f} s carried back on a two-body orbit"
            )
            continue
        k = int(hit[0])
        starts[chain] = frames.eci_from_ecef_state(
            nav.r_ecef_m[k], nav.v_ecef_m_s[k], t0, fr.theta0_rad, fr.earth.omega_rad_s
        )
    return starts, notes

"""The PSLV-C25 long-coast pipeline: scenario → core → products → sinks.

A run is *simulate → capture → process*: :func:`~ops_replay.pipeline.simulate.simulate_capture`
turns the scenario into what the range would log (radar, telemetry, status, events and the
simulation-only truth), and :func:`process_capture` computes every product from that capture
alone — which is exactly what ``ops-replay replay`` does with a recorded one. Small named steps,
each a pure function of what came before:

1. ``liftoff_frame``       θ₀ at lift-off, the burn-out state in the lift-off ECI frame, the grid;
2. ``fly``                 two-body + J2 + drag (and, with ``[burn]``, the PS4 burn) from a
                           burn-out state — the simulation's truth and the nominal trajectory;
3. ``extrapolate``         TRAJEX for every navigation chain × series model (paper §4.1), from
                           each chain's telemetered state at burn-out;
4. ``station_geometry``    look angles, visibility windows and critical-event visibility;
5. ``pointing_errors``     antenna pointing error from each extrapolation;
6. ``build_tracking``      radar filters, errors against 3σ, pointing from the prioritised
                           source (:mod:`ops_replay.pipeline.tracking`);
7. ``summarise``           the headline figures (summary.json).

``execute`` runs them, writes the tables and the Rerun recording, and prints a short summary.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np

from ..core import frames
from ..core.constants import C_M_S
from ..core.dynamics import propagate
from ..core.extrapolation import trajex
from ..core.kepler import elements_from_state, kepler_universal, kepler_universal_many
from ..core.liftoff import LiftoffFrame
from ..products import (
    CoastProducts,
    Event,
    Extrapolation,
    LookAngles,
    PointingError,
    StationGeometry,
    StationTrack,
    Trajectory,
    Window,
)
from ..products.summary import CoastSummary
from ..scenario import Scenario
from . import run_info
from .flight import (
    force_model,
    liftoff_frame,
    nominal_trajectory,
    station_geometry,
    trajectory_from_ecef,
)
from .tracking import (
    build_tracking,
    pointing_selection_summary,
    tracking_events,
    within_10m_note,
)

NOMINAL_CHAIN = "nominal"
"""The chain a capture without telemetry (a TDM) is extrapolated on: the scenario's nominal
burn-out state."""


def extrapolate(
    sc: Scenario, fr: LiftoffFrame, truth: Trajectory | None, starts, progress=None
) -> list[Extrapolation]:
    """TRAJEX (paper §4.1) for every chain × model, on the truth's grid."""
    step = sc.extrapolation.step_s
    t = fr.t_s
    n_steps = round((t[-1] - t[0]) / step)
    ratio = (len(t) - 1) / n_steps if n_steps else 1.0
    from .tracking import parallel_map

    jobs = [(chain, model) for chain in starts for model in sc.extrapolation.models]
    mu, j2, re_m = fr.earth.mu_m3_s2, fr.earth.j2, fr.earth.a_m
    # The recurrence is sequential, but the chains × models are independent: spread them over
    # the cores (forked workers; the same numbers as the serial loop).
    stepped = parallel_map(
        lambda job: trajex(*starts[job[0]], step, n_steps, job[1], mu=mu, j2=j2, re_m=re_m),
        jobs,
        cost=lambda job: 2.0 if job[1] == "j2" else 1.0,
    )
    out = []
    t_x = t[0] + np.arange(n_steps + 1) * step
    for (chain, model), (r, v) in zip(jobs, stepped, strict=True):
        if not (ratio == 1.0 and np.allclose(t_x, t, atol=1e-9)):
            # Step differs from the tracking interval: sample the extrapolation on the grid
            # by exact two-body flight from the nearest earlier node (sub-step, < step).
            r, v = _resample(t_x, r, v, t, mu)
        r_ecef, v_ecef = fr.to_ecef(t, r, v)
        err = (
            np.linalg.norm(r_ecef - truth.r_ecef_m, axis=1)
            if truth is not None
            else np.full(len(t), np.nan)
        )
        out.append(
            Extrapolation(
                chain=chain, model=model, t_s=t, r_ecef_m=r_ecef, v_ecef_m_s=v_ecef, err_m=err
            )
        )
        if progress:
            progress()
    return out


def _resample(t_nodes, r, v, t, mu):
    idx = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(t_nodes) - 1)
    # every sample from its node in one vectorised call (one call per node had cost ≈ 3 ms
    # per node over the chains × models: a minute for the coast at 20 Hz; issue #12)
    return kepler_universal_many(r[idx], v[idx], t - t_nodes[idx], mu)


def pointing_errors(
    sc: Scenario,
    tracks: list[StationTrack],
    looks: list[LookAngles],
    truth: Trajectory,
    extrapolations: list[Extrapolation],
) -> list[PointingError]:
    """If a station pointed its antenna at an extrapolated position instead of the vehicle: the
    angle between the two lines of sight, and the azimuth/elevation differences, while the
    vehicle is above the station's mask."""
    wanted = set(sc.pointing.stations)
    out = []
    for trk, look in zip(tracks, looks, strict=True):
        if trk.id not in wanted or not look.visible.any():
            continue
        sel = look.visible
        r_st = trk.r_ecef_m[sel]
        lat, lon = np.radians(trk.lat_deg[sel]), np.radians(trk.lon_deg[sel])
        los_true = truth.r_ecef_m[sel] - r_st
        for x in extrapolations:
            los_x = x.r_ecef_m[sel] - r_st
            az_x, el_x, _ = frames.look_angles(r_st, lat, lon, x.r_ecef_m[sel])
            out.append(
                PointingError(
                    station=trk.id,
                    chain=x.chain,
                    model=x.model,
                    t_s=truth.t_s[sel],
                    az_err_rad=frames.wrap_pi(az_x - look.az_rad[sel]),
                    el_err_rad=el_x - look.el_rad[sel],
                    angle_rad=frames.angle_between(los_x, los_true),
                )
            )
    return out


def mission_events(
    sc: Scenario, windows: list[Window], looks: list[LookAngles], logged=None
) -> list[Event]:
    """The event log: what the range logged (mission events, faults) — or, without a capture,
    the scenario's events — plus geometric AOS/LOS and who sees each critical event."""
    if logged is None:
        events = [Event(t_s=e.t_s, name=e.code, text=e.text, level="INFO") for e in sc.events]
    else:
        events = [Event(t_s=e.t_s, name=e.code, text=e.text, level=e.level) for e in logged]
    for w in windows:
        if w.aos_truncated:
            events.append(
                Event(
                    w.aos_s,
                    "IN_VIEW",
                    f"{w.station}: in view at the start of the "
                    f"coast (max el {w.max_el_deg:.1f}° at {w.t_max_el_s:.1f} s)",
                    station=w.station,
                )
            )
        else:
            events.append(
                Event(
                    w.aos_s,
                    "AOS",
                    f"{w.station}: AOS (max el {w.max_el_deg:.1f}° at {w.t_max_el_s:.1f} s)",
                    station=w.station,
                )
            )
        if w.los_truncated:
            events.append(
                Event(
                    w.los_s,
                    "STILL_IN_VIEW",
                    f"{w.station}: still in view at the end of the coast",
                    station=w.station,
                )
            )
        else:
            events.append(Event(w.los_s, "LOS", f"{w.station}: LOS", station=w.station))
    for e in sc.events:
        if not e.critical:
            continue
        seen = _critical_visibility(e.t_s, windows, looks)
        names = ", ".join(f"{s['station']} (el {s['el_deg']:.1f}°)" for s in seen) or "no station"
        events.append(
            Event(
                e.t_s,
                f"{e.code}_VISIBILITY",
                f"{e.text}: seen by {names}",
                level="INFO" if seen else "WARN",
            )
        )
    events.sort(key=lambda ev: (ev.t_s, ev.name))
    return events


def _critical_visibility(t_s: float, windows: list[Window], looks: list[LookAngles]) -> list[dict]:
    seen = []
    by_station = {lk.station: lk for lk in looks}
    for w in windows:
        if w.aos_s <= t_s <= w.los_s:
            lk = by_station[w.station]
            i = int(np.argmin(np.abs(lk.t_s - t_s)))
            seen.append(
                {
                    "station": w.station,
                    "el_deg": math.degrees(lk.el_rad[i]),
                    "az_deg": math.degrees(lk.az_rad[i]),
                    "range_m": float(lk.range_m[i]),
                }
            )
    return seen


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def burn_summary(sc: Scenario, fr: LiftoffFrame, flight) -> dict:
    """The nominal PS4 burn: cut-off time and the osculating elements at cut-off and at
    separation in the lift-off true-of-date frame (issue #6 §2)."""

    def elements(el) -> dict:
        return {
            "perigee_height_km": (el.perigee_radius_m() - fr.earth.a_m) / 1e3,
            "apogee_height_km": (el.apogee_radius_m() - fr.earth.a_m) / 1e3,
            "inclination_deg": math.degrees(el.i_rad),
            "raan_deg": math.degrees(el.raan_rad),
            "argp_deg": math.degrees(el.argp_rad),
            "frame": "tod_at_liftoff",
        }

    return {
        "t_ignition_s": flight.t_ignition_s,
        "t_cutoff_s": flight.t_cutoff_s,
        "t_separation_s": flight.t_separation_s,
        "mass_cutoff_kg": flight.mass_cutoff_kg,
        "cutoff": elements(flight.elements_cutoff),
        "separation": elements(flight.elements_separation),
        "reconstruction": "PS4 thrust, Isp, mass and target apogee are reconstructed inputs",
        # what the simulated truth flies that the filters do not know (0: none)
        "truth_thrust_error_fraction": sc.burn.truth_thrust_error_fraction,
        "truth_isp_error_fraction": sc.burn.truth_isp_error_fraction,
    }


def beamwidth_deg(dish_diameter_m: float, frequency_hz: float) -> float:
    """Half-power beam width of a parabolic dish, θ ≈ 70 λ/D degrees (Kraus, *Antennas*, 2nd ed.,
    §12-5; the usual 70° rule for a uniformly-tapered aperture)."""
    return 70.0 * (C_M_S / frequency_hz) / dish_diameter_m


def summarise(
    sc: Scenario,
    fr: LiftoffFrame,
    truth: Trajectory | None,
    sens: dict,
    starts,
    extrapolations,
    stations,
    windows,
    looks,
    pointing,
    geometry_traj: Trajectory | None = None,
) -> dict:
    ref = truth if truth is not None else geometry_traj
    end_el = elements_from_state(ref.r_eci_m[-1], ref.v_eci_m_s[-1], fr.earth.mu_m3_s2)
    beam = beamwidth_deg(sc.pointing.dish_diameter_m, sc.pointing.frequency_mhz * 1e6)
    ext_rows = []
    for x in extrapolations:
        r0, v0 = starts[x.chain]
        ext_rows.append(
            {
                "chain": x.chain,
                "model": x.model,
                "start_position_error_m": float(np.linalg.norm(r0 - fr.r0_eci_m)),
                "start_velocity_error_m_s": float(np.linalg.norm(v0 - fr.v0_eci_m_s)),
                "err_at_end_m": _num(x.err_m[-1]),
                "max_err_m": _num(np.nanmax(x.err_m)) if np.isfinite(x.err_m).any() else None,
            }
        )
    pt_rows = []
    for p in pointing:
        i = int(np.argmax(p.angle_rad))
        deg = math.degrees(p.angle_rad[i])
        pt_rows.append(
            {
                "station": p.station,
                "chain": p.chain,
                "model": p.model,
                "max_error_deg": deg,
                "t_max_s": float(p.t_s[i]),
                "exceeds_half_power_half_width": deg > beam / 2.0,
            }
        )
    with_window = {w.station for w in windows}
    return {
        "scenario": sc.name,
        "study": sc.study,
        "scenario_sha256": sc.sha256,
        "schema_version": sc.schema_version,
        "seed": sc.seed,
        "liftoff_utc": sc.epoch.liftoff_utc.strftime("%Y-%m-%dT%H:%M:%S.%fZ"),
        "sidereal_angle": sc.epoch.sidereal_angle,
        "theta0_rad": fr.theta0_rad,
        "coast": {
            "start_s": float(fr.t_s[0]),
            "end_s": float(fr.t_s[-1]),
            "samples": len(fr.t_s),
            "sample_rate_hz": sc.coast.sample_rate_hz,
        },
        "truth": {
            "model": ref.model,
            "is_truth": truth is not None,
            "integrator": {
                "method": "DOP853",
                "rtol": sc.dynamics.rtol,
                "atol_m": sc.dynamics.atol_m,
            },
            "end": {
                "t_s": float(ref.t_s[-1]),
                "r_ecef_m": ref.r_ecef_m[-1].tolist(),
                "v_ecef_m_s": ref.v_ecef_m_s[-1].tolist(),
                "lat_deg": float(ref.lat_deg[-1]),
                "lon_deg": float(ref.lon_deg[-1]),
                "alt_m": float(ref.alt_m[-1]),
            },
            "end_osculating_eci": {
                "perigee_height_km": (end_el.perigee_radius_m() - fr.earth.a_m) / 1e3,
                "apogee_height_km": (end_el.apogee_radius_m() - fr.earth.a_m) / 1e3,
                "inclination_deg": math.degrees(end_el.i_rad),
                "raan_deg": math.degrees(end_el.raan_rad),
                "argp_deg": math.degrees(end_el.argp_rad),
            },
            "model_sensitivity_at_end_m": sens,
        },
        "extrapolation": ext_rows,
        "extrapolation_by_chain": {
            c: {
                r["model"]: {k: r[k] for k in ("err_at_end_m", "max_err_m")}
                for r in ext_rows
                if r["chain"] == c
            }
            for c in dict.fromkeys(r["chain"] for r in ext_rows)
        },
        "visibility": {
            "mask_deg": sc.visibility.mask_deg,
            "windows": [asdict(w) for w in windows],
            "stations_without_visibility": [s.id for s in stations if s.id not in with_window],
            # The first window of each station, addressable as visibility.by_station.<ID>.<key>.
            "by_station": {w.station: asdict(w) for w in reversed(windows)},
        },
        "critical_events": [
            {
                "code": e.code,
                "t_s": e.t_s,
                "visible_from": _critical_visibility(e.t_s, windows, looks),
            }
            for e in sc.events
            if e.critical
        ],
        "pointing": {
            "dish_diameter_m": sc.pointing.dish_diameter_m,
            "frequency_mhz": sc.pointing.frequency_mhz,
            "half_power_beamwidth_deg": beam,
            "max_error": pt_rows,
            "max_error_deg": {
                st: {
                    c: {
                        r["model"]: r["max_error_deg"]
                        for r in pt_rows
                        if r["station"] == st and r["chain"] == c
                    }
                    for c in dict.fromkeys(r["chain"] for r in pt_rows if r["station"] == st)
                }
                for st in dict.fromkeys(r["station"] for r in pt_rows)
            },
        },
    }


def truth_from_capture(
    sc: Scenario, fr: LiftoffFrame, capture
) -> tuple[Trajectory | None, str | None]:
    """The simulation-only truth of a capture on the tracking grid, or None (a real capture,
    or one whose truth does not cover the whole grid — e.g. a truncated file), with a note."""
    tr = capture.truth
    if tr is None:
        return None, None
    if len(tr.t_s) != len(fr.t_s) or np.abs(tr.t_s - fr.t_s).max() > 1e-6:
        span = f"{tr.t_s[0]:.1f}–{tr.t_s[-1]:.1f} s" if len(tr.t_s) else "nothing"
        return None, (
            f"the capture's truth covers {span} ({len(tr.t_s)} samples), not the scenario's "
            f"{sc.coast.sample_rate_hz:g} Hz grid {fr.t_s[0]:.1f}–{fr.t_s[-1]:.1f} s: "
            "treated as a capture without truth"
        )
    model = force_model(fr.earth, sc.dynamics).name
    return trajectory_from_ecef(fr, fr.t_s, tr.r_ecef_m, tr.v_ecef_m_s, model), None


class CaptureMismatch(ValueError):
    """The capture does not fit the scenario it is replayed with."""


def model_sensitivity(sc: Scenario, fr: LiftoffFrame, truth: Trajectory) -> dict:
    """How far simpler dynamics, started from the truth at burn-out, end from it at the coast's
    end (PS4 ignition)."""
    k = int(np.flatnonzero(fr.t_s <= sc.coast.end_s + 1e-9)[-1])
    r0, v0, end = truth.r_eci_m[0], truth.v_eci_m_s[0], truth.r_eci_m[k]
    r_kep, _ = kepler_universal(r0, v0, [fr.t_s[k] - fr.t_s[0]], fr.earth.mu_m3_s2)
    sens = {"two_body_vs_truth_m": float(np.linalg.norm(r_kep[0] - end))}
    fm = force_model(fr.earth, sc.dynamics)
    if fm.ballistic_coefficient_m2_kg > 0.0 and fm.j2:
        j2_only = propagate(
            r0,
            v0,
            fr.t_s[[0, -1]],
            force_model(fr.earth, sc.dynamics, drag=False),
            rtol=sc.dynamics.rtol,
            atol_m=sc.dynamics.atol_m,
        )
        sens["j2_only_vs_truth_m"] = float(np.linalg.norm(j2_only.r_eci_m[-1] - end))
    return sens


def light_time_effects(sc: Scenario, looks: list[LookAngles]) -> dict | None:
    """Per radar station, the light time its measurement model leaves out (the radars' samples
    are instantaneous geometric values at their time tags) and what it would do if it were in
    the data: τ = ρ/c one way; the range a two-way radar measures is that of the vehicle ≈ τ
    earlier, off by ≈ |ρ̇| τ, and its angles by ≈ ω_LOS τ, with ω_LOS = √((ȧ cos e)² + ė²) the
    line of sight's angular rate (the first-order light-time expansion; Montenbruck & Gill,
    *Satellite Orbits*, 2000, §6.2.2 on light time)."""
    if sc.tracking is None:
        return None
    out = {}
    for lk in looks:
        if lk.station not in sc.tracking.radars or not lk.visible.any():
            continue
        v = lk.visible
        tau = lk.range_m[v] / C_M_S
        w = np.hypot(lk.az_rate_rad_s[v] * np.cos(lk.el_rad[v]), lk.el_rate_rad_s[v])
        out[lk.station] = {
            "max_one_way_s": float(tau.max()),
            "max_range_effect_m": float(np.max(np.abs(lk.range_rate_m_s[v]) * tau)),
            "max_angle_effect_mrad": float(1e3 * np.max(w * tau)),
        }
    return out or None


def reference_trajectory(sc: Scenario, fr: LiftoffFrame, extrapolations) -> Trajectory:
    """Without truth (a real capture), geometry follows the best extrapolation: the scenario's
    tracking init source if there is one, else the first J2-aware extrapolation."""
    want = sc.tracking.init_source if sc.tracking else None
    pick = next((x for x in extrapolations if f"{x.chain}_{x.model}" == want), None)
    pick = pick or next((x for x in extrapolations if x.model == "j2"), None) or extrapolations[0]
    return trajectory_from_ecef(
        fr, fr.t_s, pick.r_ecef_m, pick.v_ecef_m_s, f"{pick.chain}_{pick.model}"
    )


def build_products(sc: Scenario, progress=None, capture=None) -> CoastProducts:
    """Run the coast study; ``progress(label)`` is called after each step.

    With no ``capture``, the scenario is simulated into one first (what the range would have
    logged); a given capture (``ops-replay replay``) is processed as is. Either way the products
    come from the capture alone — measurements, telemetry, events and, when present, the
    simulation-only truth — so a run and the replay of its capture agree.
    """
    tick = progress or (lambda _label: None)
    if capture is None:
        from .simulate import simulate

        sim = simulate(sc)
        tick("truth")
        return process_capture(sc, sim.capture, tick, sim.geometry)
    tick("truth")
    return process_capture(sc, capture, tick)


def process_capture(
    sc: Scenario, capture, tick, truth_geometry: StationGeometry | None = None
) -> CoastProducts:
    """Everything the run writes, from a capture alone. ``truth_geometry`` (the stations along
    the truth, from :func:`~ops_replay.pipeline.simulate.simulate` of this very capture) saves
    recomputing it; a replay computes it from the capture's truth stream — the same numbers."""
    from .simulate import chain_starts

    fr = liftoff_frame(sc)
    truth, truth_note = truth_from_capture(sc, fr, capture)
    starts, chain_notes = chain_starts(sc, fr, capture, truth)
    if not starts and not capture.nav and not capture.meta.simulated:
        # Tracking data alone (a TDM without --nav): no telemetry starts a chain; the one
        # state known without it is the scenario's nominal (pre-flight) burn-out state.
        nom, _ = nominal_trajectory(sc, fr)
        starts[NOMINAL_CHAIN] = (nom.r_eci_m[0].copy(), nom.v_eci_m_s[0].copy())
        chain_notes.append(
            f"{NOMINAL_CHAIN}: the capture has no navigation telemetry: extrapolated from the "
            "scenario's nominal burn-out state"
        )
    if not starts:
        raise CaptureMismatch("no extrapolation chain has a state at the coast's start")
    sens = model_sensitivity(sc, fr, truth) if truth is not None else {}
    extrapolations = extrapolate(sc, fr, truth, starts, progress=lambda: tick("extrapolation"))
    geometry_traj = truth if truth is not None else reference_trajectory(sc, fr, extrapolations)
    if truth_geometry is not None and truth is not None:
        geometry = truth_geometry
    else:
        geometry = station_geometry(sc, fr, geometry_traj)
    tracks, looks, windows = geometry.tracks, geometry.looks, geometry.windows
    tick("stations")
    pointing = pointing_errors(sc, tracks, looks, truth, extrapolations) if truth else []
    events = mission_events(sc, windows, looks, capture.events)
    summary = summarise(
        sc, fr, truth, sens, starts, extrapolations, tracks, windows, looks, pointing, geometry_traj
    )
    summary["capture"] = {
        "simulated": capture.meta.simulated,
        "has_truth": truth is not None,
        "chains_missing": chain_notes,
        "truth_note": truth_note,
        "geometry_from": "truth" if truth is not None else geometry_traj.model,
    }
    summary["light_time"] = light_time_effects(sc, looks)
    if truth is None:
        summary["capture"]["note"] = (
            "no truth in this capture: error plots are replaced by residual and consistency "
            "plots; visibility and look angles follow the " + geometry_traj.model + " extrapolation"
        )
    # The nominal ("ideal") trajectory that model compensation uses is the scenario's dynamics
    # from its nominal burn-out state; with no dispersion modelled it coincides with the
    # simulated truth, and it is recomputed here from the scenario alone — never taken from a
    # capture's truth (a real capture has none).
    nominal, flight = nominal_trajectory(sc, fr)
    if flight is not None:
        summary["burn"] = burn_summary(sc, fr, flight)
    tracking, filter_stats = build_tracking(
        sc, fr, truth, nominal, tracks, looks, windows, extrapolations, capture, flight
    )
    if filter_stats:
        summary["filters"] = filter_stats
        summary["primary_filter"] = sc.priority.radar_filter if sc.priority else None
        summary["pointing_selection"] = pointing_selection_summary(tracking)
        summary["within_10m"] = within_10m_note(sc, tracking, filter_stats)
        events = sorted([*events, *tracking_events(tracking)], key=lambda ev: (ev.t_s, ev.name))
    tick("tracking")
    info = run_info(sc, fr.liftoff_utc_ns, fr.theta0_rad)
    products = CoastProducts(
        tracking=tracking,
        info=info,
        truth=geometry_traj,
        extrapolations=extrapolations,
        stations=tracks,
        look_angles=looks,
        windows=windows,
        pointing=pointing,
        events=events,
        summary=CoastSummary.model_validate(summary),
    )
    # the names of the CCSDS orbit files the tables sink will write (a data interface)
    from ..sinks.ccsds_orbits import orbit_product_names

    names = orbit_product_names(products)
    return replace(products, summary=products.summary.replaced(orbit_products=names))


def n_progress_steps(sc: Scenario) -> int:
    return 3 + len(sc.extrapolation.chains) * len(sc.extrapolation.models)

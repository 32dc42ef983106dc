"""Flight geometry shared by the PSLV studies (the coast, its simulation, tracking, Monte Carlo
and the launch-window study): the scenario's constants and dynamics as core models, the
lift-off frame, the flight itself (coast, and the PS4 burn when the scenario has one), sampled
trajectories in both frames, and the stations' geometry along a trajectory.

Everything here turns validated scenario sections into the numeric core's types
(:class:`~ops_replay.core.liftoff.LiftoffFrame`, :class:`~ops_replay.core.dynamics.ForceModel`)
and products (:class:`~ops_replay.products.Trajectory`, :class:`~ops_replay.products.StationTrack`,
:class:`~ops_replay.products.StationGeometry`); the study pipelines call it and nothing here
calls them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core import frames, timescales
from ..core.constants import EarthModel
from ..core.dynamics import ForceModel, Propagation, propagate
from ..core.events import find_windows, refine_extremum
from ..core.liftoff import DenseEcef, LiftoffFrame, StationAt, TrackPoints, tracking_grid
from ..core.stations import platform_ecef, platform_geodetic
from ..errors import ScenarioError
from ..products import LookAngles, StationGeometry, StationTrack, Trajectory, Window
from ..scenario import Scenario


def earth_model(constants: Any) -> EarthModel:
    """The scenario's ``[constants]`` table as the core's Earth model."""
    c = constants
    return EarthModel(
        mu_m3_s2=c.mu_m3_s2,
        a_m=c.equatorial_radius_m,
        inv_f=c.inverse_flattening,
        j2=c.j2,
        omega_rad_s=c.earth_rate_rad_s,
    )


def force_model(
    earth: EarthModel, dynamics: Any = None, *, j2: bool | None = None, drag: bool | None = None
) -> ForceModel:
    """The forces on the vehicle: the scenario's ``[dynamics]`` switches (J2, drag with its
    ballistic coefficient), each overridable; with no ``dynamics``, gravity with J2 and no drag
    (the field a filter or an on-board navigation chain models)."""
    use_j2 = j2 if j2 is not None else (dynamics.j2 if dynamics is not None else True)
    use_drag = drag if drag is not None else (dynamics.drag if dynamics is not None else False)
    return ForceModel(
        mu_m3_s2=earth.mu_m3_s2,
        re_m=earth.a_m,
        j2=earth.j2 if use_j2 else 0.0,
        flattening=earth.f,
        omega_rad_s=earth.omega_rad_s,
        ballistic_coefficient_m2_kg=dynamics.ballistic_coefficient_m2_kg if use_drag else 0.0,
    )


def liftoff_frame(sc: Scenario) -> LiftoffFrame:
    """θ₀ at lift-off, the burn-out state in the lift-off ECI frame, and the tracking grid from
    burn-out to the coast's end (or to separation when the scenario flies the PS4 burn)."""
    earth = earth_model(sc.constants)
    liftoff_ns = sc.epoch.liftoff_utc_ns
    theta0 = timescales.sidereal_angle_rad(liftoff_ns, sc.epoch.sidereal_angle)  # UT1 = UTC
    end_s = sc.burn.separation_s if sc.burn is not None else sc.coast.end_s
    t = tracking_grid(sc.coast.start_s, end_s, sc.coast.sample_rate_hz)
    r, v = np.asarray(sc.burnout_state.r_m, float), np.asarray(sc.burnout_state.v_m_s, float)
    if sc.burnout_state.frame == "ecef":
        r, v = frames.eci_from_ecef_state(r, v, t[0], theta0, earth.omega_rad_s)
    return LiftoffFrame(earth, theta0, liftoff_ns, r, v, t)


def trajectory_from_eci(fr: LiftoffFrame, t_s, r_eci, v_eci, model: str) -> Trajectory:
    r_ecef, v_ecef = fr.to_ecef(t_s, r_eci, v_eci)
    return _trajectory(fr, t_s, r_ecef, v_ecef, r_eci, v_eci, model)


def trajectory_from_ecef(fr: LiftoffFrame, t_s, r_ecef, v_ecef, model: str) -> Trajectory:
    r_eci, v_eci = fr.to_eci(t_s, r_ecef, v_ecef)
    return _trajectory(fr, t_s, r_ecef, v_ecef, r_eci, v_eci, model)


def _trajectory(fr: LiftoffFrame, t_s, r_ecef, v_ecef, r_eci, v_eci, model: str) -> Trajectory:
    lat, lon, h = frames.ecef_to_geodetic(r_ecef, fr.earth)
    return Trajectory(
        t_s=t_s,
        r_ecef_m=r_ecef,
        v_ecef_m_s=v_ecef,
        r_eci_m=r_eci,
        v_eci_m_s=v_eci,
        lat_deg=np.degrees(lat),
        lon_deg=np.degrees(lon),
        alt_m=h,
        model=model,
    )


def fly(
    sc: Scenario, fr: LiftoffFrame, r0_eci_m, v0_eci_m_s, truth: bool = False
) -> tuple[Propagation, object | None]:
    """The scenario's dynamics from a burn-out state over the whole grid: the coast and, with a
    ``[burn]`` table, the PS4 burn to cut-off and the coast to separation (issue #6,
    :func:`ops_replay.core.powered.fly_ps4`). ``truth``: fly the burn's truth dispersions
    (``burn.truth_thrust_error_fraction``, ``…isp…``) instead of the nominal. Returns the
    samples and the PoweredFlight (or None)."""
    fm = force_model(fr.earth, sc.dynamics)
    d = sc.dynamics
    if sc.burn is None:
        return propagate(r0_eci_m, v0_eci_m_s, fr.t_s, fm, rtol=d.rtol, atol_m=d.atol_m), None
    from ..core.powered import BurnError, fly_ps4

    b = sc.burn
    thrust_n, isp_s = b.thrust_n, b.isp_s
    if truth:
        thrust_n *= 1.0 + b.truth_thrust_error_fraction
        isp_s *= 1.0 + b.truth_isp_error_fraction
    coast = fr.t_s <= b.ignition_s + 1e-9
    c = propagate(r0_eci_m, v0_eci_m_s, fr.t_s[coast], fm, rtol=d.rtol, atol_m=d.atol_m)
    powered = fr.t_s >= b.ignition_s - 1e-9
    try:
        flight = fly_ps4(
            c.r_eci_m[-1], c.v_eci_m_s[-1], b.ignition_s, thrust_n, isp_s, b.mass_kg,
            fr.earth.a_m + b.target_apogee_height_km * 1e3, b.separation_s, fr.t_s[powered],
            fm, rtol=d.rtol, atol_m=d.atol_m,
        )  # fmt: skip
    except BurnError as err:  # bad input: one line (exit 2), not a traceback
        raise ScenarioError(
            f"{sc.path}: burn: {err}{' (the truth dispersions)' if truth else ''}; expected a "
            "burn (thrust_n, isp_s, mass_kg, target_apogee_height_km) that reaches its target "
            "before separation_s"
        ) from None
    r = np.concatenate([c.r_eci_m, flight.r_eci_m[1:]])
    v = np.concatenate([c.v_eci_m_s, flight.v_eci_m_s[1:]])
    return Propagation(fr.t_s, r, v, None, fm, c.nfev + flight.nfev), flight


def truth_trajectory(sc: Scenario, fr: LiftoffFrame) -> Trajectory:
    """The simulation's truth: :func:`fly` from the scenario's burn-out state, with the burn's
    truth dispersions, on the tracking grid."""
    prop, _ = fly(sc, fr, fr.r0_eci_m, fr.v0_eci_m_s, truth=True)
    return trajectory_from_eci(fr, fr.t_s, prop.r_eci_m, prop.v_eci_m_s, prop.model.name)


def nominal_trajectory(sc: Scenario, fr: LiftoffFrame) -> tuple[Trajectory, object | None]:
    """The scenario's dynamics propagated from its nominal burn-out state (the "ideal
    trajectory" of model compensation, paper §3a), burn included; and its PoweredFlight."""
    prop, flight = fly(sc, fr, fr.r0_eci_m, fr.v0_eci_m_s)
    return trajectory_from_eci(fr, fr.t_s, prop.r_eci_m, prop.v_eci_m_s, prop.model.name), flight


def _track_points(st) -> TrackPoints | None:
    """A ship's waypoints (heights defaulting to the station's), or None for a fixed station."""
    if not st.track:
        return None
    return TrackPoints(
        [p.t_s for p in st.track],
        [p.lat_deg for p in st.track],
        [p.lon_deg for p in st.track],
        [p.height_m if p.height_m is not None else st.height_m for p in st.track],
    )


def station_tracks(sc: Scenario, fr: LiftoffFrame) -> list[StationTrack]:
    """Every station's (possibly moving) position on the tracking grid."""
    out = []
    for st in sc.stations:
        tp = _track_points(st)
        if tp is not None:
            lat, lon, h = platform_geodetic(fr.t_s, tp.t_s, tp.lat_deg, tp.lon_deg, tp.height_m)
        else:
            lat, lon, h = platform_geodetic(
                fr.t_s, lat_deg=st.lat_deg, lon_deg=st.lon_deg, h_m=st.height_m
            )
        r, _ = platform_ecef(fr.t_s, lat, lon, h, fr.earth)
        mask = st.mask_deg if st.mask_deg is not None else sc.visibility.mask_deg
        out.append(
            StationTrack(
                id=st.id,
                name=st.name,
                kind=st.kind,
                lat_deg=lat,
                lon_deg=lon,
                height_m=h,
                r_ecef_m=r,
                mask_deg=float(mask),
            )
        )
    return out


def station_geometry(sc: Scenario, fr: LiftoffFrame, traj: Trajectory) -> StationGeometry:
    """The stations along ``traj``: their tracks, look angles, and visibility windows (edges
    refined to the scenario's tolerance on a dense form of the trajectory), with each window's
    maximum elevation and minimum range."""
    tol = sc.visibility.edge_tolerance_s
    dense = DenseEcef(traj.t_s, traj.r_ecef_m, traj.v_ecef_m_s)
    tracks = station_tracks(sc, fr)
    looks, windows = [], []
    for spec, trk in zip(sc.stations, tracks, strict=True):
        _, v_st = platform_ecef(fr.t_s, trk.lat_deg, trk.lon_deg, trk.height_m, fr.earth)
        az, el, rng, daz, delv, drng = frames.look_angles(
            trk.r_ecef_m,
            np.radians(trk.lat_deg),
            np.radians(trk.lon_deg),
            traj.r_ecef_m,
            traj.v_ecef_m_s,
            v_st,
        )
        mask = math.radians(trk.mask_deg)
        visible = el > mask
        looks.append(
            LookAngles(
                station=trk.id,
                t_s=fr.t_s,
                az_rad=az,
                el_rad=el,
                range_m=rng,
                az_rate_rad_s=daz,
                el_rate_rad_s=delv,
                range_rate_m_s=drng,
                visible=visible,
            )
        )
        geo = StationAt(
            fr.earth, dense, spec.lat_deg, spec.lon_deg, spec.height_m, _track_points(spec)
        )
        for iv in find_windows(
            fr.t_s, el - mask, lambda t, g=geo, m=mask: g.elevation_rad(t) - m, tol_s=tol
        ):
            inside = np.flatnonzero((fr.t_s >= iv.start_s) & (fr.t_s <= iv.end_s))
            if inside.size == 0:  # a window shorter than a sample: evaluate its middle
                mid = 0.5 * (iv.start_s + iv.end_s)
                t_max, el_max = mid, geo.elevation_rad(mid)
                t_min, r_min = mid, geo.range_m(mid)
            else:
                i_max = inside[np.argmax(el[inside])]
                t_max, el_max = refine_extremum(
                    fr.t_s, el, geo.elevation_rad, i_max, tol, maximum=True
                )
                i_min = inside[np.argmin(rng[inside])]
                t_min, r_min = refine_extremum(fr.t_s, rng, geo.range_m, i_min, tol)
            windows.append(
                Window(
                    station=trk.id,
                    aos_s=iv.start_s,
                    los_s=iv.end_s,
                    aos_truncated=iv.start_truncated,
                    los_truncated=iv.end_truncated,
                    max_el_deg=math.degrees(el_max),
                    t_max_el_s=t_max,
                    min_range_m=r_min,
                    t_min_range_s=t_min,
                )
            )
    return StationGeometry(tracks=tracks, looks=looks, windows=windows)

"""The PSLV-C25 launch-window pipeline (issue #6): scenario → core → products → sinks.

Steps, each a function of what came before:

1. ``solve_day``      per launch day, the PS4 ignition time whose cut-off orbit has the day's
                      required AOP (Brent's method on the ignition time), then the flight
                      burn-out → ignition → cut-off → separation (+ ``post_separation_s``);
2. ``place_ships``    every ship's candidate grid against every day's events (vectorised), the
                      worst-day figures, the constraints and the chosen positions;
3. ``coverage``       per day × ship × event at the chosen positions, refined on the dense
                      trajectory (elevation, range, visibility margins);
4. ``reference_passes`` the reference stations' passes on the reference day;
5. ``summarise``      summary.json.

How a launch day enters. The ascent is held fixed in the Earth frame: the burn-out ECEF state
and its flight time are the same every day; only the lift-off UTC changes, hence θ₀ and the
lift-off (true-of-date) ECI frame, in which the burn-out state is R3(-(θ₀ + ω t_b)) r_ecef. The
forces (two-body, J2 about the pole, a co-rotating atmosphere) are symmetric about the pole, so
a change of θ₀ rotates the whole inertial trajectory about z: the RAAN moves with θ₀, while
the inclination, the AOP (measured in the orbit plane from the node) and every Earth-fixed
result (ground track, ship geometry) do not. What changes the AOP from day to day is the coast
duration — the ignition time — which is what each day solves for (≈ 15 s of coast per degree:
the vehicle moves ≈ 0.07 °/s along its parking orbit). Each day is still integrated in its own
frame; the tests check the symmetry (the same AOP on two dates gives the same ignition time).

Perigee: with the thrust along the velocity, the apogee target fixed and the ignition time
the only free input, the perigee height is an outcome, reported per day against
250 ± ``perigee_tolerance_km`` — never forced.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..core import frames, timescales
from ..core import ship_placement as sp
from ..core.constants import EarthModel
from ..core.dynamics import ForceModel, propagate
from ..core.events import find_windows, refine_extremum
from ..core.kepler import elements_from_state
from ..core.powered import BurnError, burn_to_cutoff, fly_ps4
from ..core.precession import gcrs_from_tod_matrix
from ..errors import UserError
from ..products.pslv_window import (
    EVENTS,
    DayFlight,
    EventCoverage,
    OrbitElements,
    ShipPlacement,
    StationPass,
    WindowProducts,
)
from ..products.summary import WindowSummary
from ..scenario.pslv_window import PslvWindowScenario
from . import run_info
from .flight import earth_model, force_model

_TWO_PI = 2.0 * math.pi


def orbit_elements(r_m, v_m_s, earth: EarthModel, frame: str, m: np.ndarray) -> OrbitElements:
    """Osculating elements of the lift-off-ECI state (r, v) in ``frame``: ``m`` rotates the
    lift-off ECI frame into it (identity for "tod")."""
    el = elements_from_state(m @ np.asarray(r_m, float), m @ np.asarray(v_m_s, float),
                             earth.mu_m3_s2)  # fmt: skip
    return OrbitElements(
        frame=frame,
        perigee_height_m=el.perigee_radius_m() - earth.a_m,
        apogee_height_m=el.apogee_radius_m() - earth.a_m,
        a_m=el.a_m,
        e=el.e,
        i_rad=el.i_rad,
        raan_rad=el.raan_rad,
        argp_rad=el.argp_rad,
        nu_rad=el.nu_rad,
    )


def _wrap(angle: float) -> float:
    return (angle + math.pi) % _TWO_PI - math.pi


def gcrs_matrix(sc: PslvWindowScenario, liftoff_utc_ns: int) -> np.ndarray:
    """Lift-off ECI → GCRS at the lift-off epoch (:mod:`ops_replay.core.precession`); TT =
    UTC + ``elements.tt_minus_utc_s``; a GMST lift-off frame is first turned onto the true
    equinox by the equation of the equinoxes."""
    tt_ns = liftoff_utc_ns + round(sc.elements.tt_minus_utc_s * 1e9)
    t = timescales.julian_centuries_j2000(tt_ns)
    e = 0.0
    if sc.epoch.sidereal_angle == "gmst":
        e = timescales.equation_of_equinoxes_rad(liftoff_utc_ns)
    return gcrs_from_tod_matrix(t, e)


class _Day:
    """One day's frame and coast: burn-out in the day's lift-off ECI, the coast's dense output."""

    def __init__(self, sc: PslvWindowScenario, earth: EarthModel, fm: ForceModel, utc_ns: int):
        self.utc_ns = utc_ns
        self.theta0 = timescales.sidereal_angle_rad(utc_ns, sc.epoch.sidereal_angle)
        b = sc.burnout_state
        r, v = np.asarray(b.r_m, float), np.asarray(b.v_m_s, float)
        if b.frame == "ecef":
            r, v = frames.eci_from_ecef_state(r, v, b.t_s, self.theta0, earth.omega_rad_s)
        self.t_b = b.t_s
        d = sc.dynamics
        self.coast = propagate(
            r, v, [b.t_s, sc.burn.ignition_search_max_s], fm, rtol=d.rtol, atol_m=d.atol_m
        )
        self.to_frame = {"tod": np.eye(3), "gcrs": gcrs_matrix(sc, utc_ns)}
        self.frame = sc.elements.frame

    def state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The coast's ECI state (3,), (3,) at one flight time."""
        r, v = self.coast.state_at([t_s])
        return r[0], v[0]


def solve_ignition(
    sc: PslvWindowScenario, earth: EarthModel, fm: ForceModel, day: _Day, aop_rad: float
) -> tuple[float, int]:
    """The ignition time whose cut-off orbit has argument of perigee ``aop_rad`` (Brent's
    method, Brent 1973 ch. 4, on the wrapped AOP error over the scenario's bracket)."""
    b, d = sc.burn, sc.dynamics
    target_ra = earth.a_m + b.target_apogee_height_km * 1e3
    count = [0]

    def aop_error(t_ign: float) -> float:
        count[0] += 1
        r, v = day.state(t_ign)
        _, y, _, _ = burn_to_cutoff(
            r, v, t_ign, b.thrust_n, b.isp_s, b.mass_kg, target_ra, fm,
            rtol=d.rtol, atol_m=d.atol_m,
        )  # fmt: skip
        m = day.to_frame[day.frame]
        el = elements_from_state(m @ y[:3], m @ y[3:6], earth.mu_m3_s2)
        return _wrap(el.argp_rad - aop_rad)

    lo, hi = b.ignition_search_min_s, b.ignition_search_max_s
    f_lo, f_hi = aop_error(lo), aop_error(hi)
    if f_lo * f_hi > 0.0:
        raise UserError(
            f"{sc.path}: burn.ignition_search_min_s/max_s: no ignition time in "
            f"[{lo}, {hi}] s gives AOP {math.degrees(aop_rad):.3f}° (AOP error "
            f"{math.degrees(f_lo):+.3f}° … {math.degrees(f_hi):+.3f}°)"
        )
    # AOP moves ≈ 0.068 °/s of ignition delay: an AOP tolerance becomes a time tolerance.
    xtol = math.radians(b.aop_tolerance_deg) / math.radians(0.068)
    t = brentq(aop_error, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps)
    return float(t), count[0]


def _grid(t0: float, t1: float, step: float, extra: list[float]) -> np.ndarray:
    n = math.floor((t1 - t0) / step + 1e-9)
    t = t0 + step * np.arange(n + 1)
    return np.unique(np.concatenate([t, [t1], extra]))


def fly_day(
    sc: PslvWindowScenario,
    earth: EarthModel,
    fm: ForceModel,
    day: _Day,
    date: str,
    aop_rad: float,
    t_ign: float,
    t_sep: float,
    n_eval: int,
) -> tuple[DayFlight, Callable[[np.ndarray], np.ndarray]]:
    """The day's flight on its grid and a dense ECEF position function of flight time."""
    b, d = sc.burn, sc.dynamics
    t_end = t_sep + b.post_separation_s
    r_i, v_i = day.state(t_ign)
    t_all = _grid(day.t_b, t_end, b.sample_step_s, [t_ign, t_sep])
    powered = t_all >= t_ign
    flight = fly_ps4(
        r_i, v_i, t_ign, b.thrust_n, b.isp_s, b.mass_kg,
        earth.a_m + b.target_apogee_height_km * 1e3, t_sep, t_all[powered], fm,
        t_end_s=t_end, rtol=d.rtol, atol_m=d.atol_m,
    )  # fmt: skip
    # Insert the cut-off instant itself into the grid (the burn ends there).
    t_all = np.unique(np.concatenate([t_all, [flight.t_cutoff_s]]))
    powered = t_all >= t_ign
    r = np.empty((t_all.size, 3))
    v = np.empty((t_all.size, 3))
    r[~powered], v[~powered] = day.coast.state_at(t_all[~powered])
    r[powered], v[powered] = flight.state_at(t_all[powered])
    mass = np.full(t_all.size, b.mass_kg)
    burning = powered & (t_all < flight.t_cutoff_s)
    mdot = b.thrust_n / (b.isp_s * 9.80665)
    mass[powered] = np.maximum(b.mass_kg - mdot * (t_all[powered] - t_ign), flight.mass_cutoff_kg)
    thrust = np.zeros_like(r)
    thrust[burning] = v[burning] / np.linalg.norm(v[burning], axis=1, keepdims=True)
    r_ecef, v_ecef = frames.ecef_from_eci_state(r, v, t_all, day.theta0, earth.omega_rad_s)
    lat, lon, h = frames.ecef_to_geodetic(r_ecef, earth)

    def dense_ecef(t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        out = np.empty((t.size, 3))
        pw = t >= t_ign
        if (~pw).any():
            out[~pw] = day.coast.state_at(t[~pw])[0]
        if pw.any():
            out[pw] = flight.state_at(t[pw])[0]
        return frames.ecef_from_eci_position(out, t, day.theta0, earth.omega_rad_s)

    geo = {}
    for name, te in (("ignition", t_ign), ("separation", t_sep)):
        la, lo, hh = frames.ecef_to_geodetic(dense_ecef(te)[0], earth)
        geo[name] = (math.degrees(la), math.degrees(lo), float(hh))
    frame = sc.elements.frame
    co = orbit_elements(
        flight.r_cutoff_eci_m, flight.v_cutoff_eci_m_s, earth, frame, day.to_frame[frame]
    )
    other = "gcrs" if frame == "tod" else "tod"
    co_other = orbit_elements(
        flight.r_cutoff_eci_m, flight.v_cutoff_eci_m_s, earth, other, day.to_frame[other]
    )
    tol = b.perigee_tolerance_km * 1e3
    day_flight = DayFlight(
        date=date,
        liftoff_utc_ns=day.utc_ns,
        theta0_rad=day.theta0,
        required_aop_rad=aop_rad,
        t_burnout_s=day.t_b,
        t_ignition_s=t_ign,
        t_cutoff_s=flight.t_cutoff_s,
        t_separation_s=t_sep,
        mass_cutoff_kg=flight.mass_cutoff_kg,
        ideal_dv_m_s=flight.ideal_dv_m_s,
        cutoff=co,
        separation=orbit_elements(
            flight.r_separation_eci_m,
            flight.v_separation_eci_m_s,
            earth,
            frame,
            day.to_frame[frame],
        ),
        cutoff_other_frame=co_other,
        perigee_in_tolerance=abs(co.perigee_height_m - b.target_perigee_height_km * 1e3) <= tol,
        root_evaluations=n_eval,
        ignition_lat_deg=geo["ignition"][0],
        ignition_lon_deg=geo["ignition"][1],
        ignition_alt_m=geo["ignition"][2],
        separation_lat_deg=geo["separation"][0],
        separation_lon_deg=geo["separation"][1],
        separation_alt_m=geo["separation"][2],
        t_s=t_all,
        r_eci_m=r,
        v_eci_m_s=v,
        r_ecef_m=r_ecef,
        v_ecef_m_s=v_ecef,
        lat_deg=np.degrees(lat),
        lon_deg=np.degrees(lon),
        alt_m=h,
        mass_kg=mass,
        thrust_dir_eci=thrust,
        thrust_dir_ecef=frames.ecef_from_eci_position(thrust, t_all, day.theta0, earth.omega_rad_s),
    )
    return day_flight, dense_ecef


def solve_days(sc: PslvWindowScenario, tick: Callable[[str], None] | None = None, engine=None):
    """Every launch day solved and flown: (days, dense ECEF functions, reference index). A
    burn that cannot be flown as stated (:class:`~ops_replay.core.powered.BurnError`) is one
    line naming the [burn] table and the day. The per-day ignition solves are independent:
    they run on ``engine`` (the campaign engine, issue #15; default serial, here) and are
    taken back in day order, so the numbers do not depend on where they ran."""
    try:
        return _solve_days(sc, tick, engine)
    except BurnError as err:
        raise UserError(
            f"{sc.path}: burn: {err.args[0]}; expected a burn (thrust_n, isp_s, mass_kg, "
            "target_apogee_height_km) that reaches its target from the burn-out state within "
            "the ignition search"
        ) from None


def solve_day(sc: PslvWindowScenario, date_iso: str, aop_deg: float, utc_ns: int):
    """One launch day's ignition time and the number of burns flown to find it (a task of the
    campaign engine: everything it needs is in its arguments)."""
    earth = earth_model(sc.constants)
    fm = force_model(earth, sc.dynamics)
    day = _Day(sc, earth, fm, utc_ns)
    try:
        return solve_ignition(sc, earth, fm, day, math.radians(aop_deg))
    except BurnError as err:
        raise BurnError(f"{date_iso}: {err}") from None


def _solve_days(sc: PslvWindowScenario, tick: Callable[[str], None] | None = None, engine=None):
    from .engine import SerialEngine

    tick = tick or (lambda _label: None)
    engine = engine or SerialEngine()
    earth = earth_model(sc.constants)
    fm = force_model(earth, sc.dynamics)
    ref_date = sc.epoch.liftoff_utc.date()
    launch = sc.launch_days()
    shared = engine.share(sc)
    handles = [
        engine.submit(solve_day, shared, d.isoformat(), aop_deg, utc_ns, label="day")
        for d, aop_deg, utc_ns in launch
    ]
    solved = []
    for (d, aop_deg, utc_ns), h in zip(launch, handles, strict=True):
        t_ign, n_eval = engine.result(h, f"launch day {d.isoformat()}")
        solved.append((d, aop_deg, _Day(sc, earth, fm, utc_ns), t_ign, n_eval))
        tick("solve days")
    ref = next((k for k, (d, *_rest) in enumerate(solved) if d == ref_date), -1)
    b = sc.burn
    target_ra = earth.a_m + b.target_apogee_height_km * 1e3
    if b.separation_mode == "fixed_delay":
        _, _, day, t_ign, _ = solved[ref]
        r, v = day.state(t_ign)
        t_co_ref, *_ = burn_to_cutoff(
            r, v, t_ign, b.thrust_n, b.isp_s, b.mass_kg, target_ra, fm,
            rtol=sc.dynamics.rtol, atol_m=sc.dynamics.atol_m,
        )  # fmt: skip
        delay = b.separation_s - t_co_ref
    days, dense = [], []
    for d, aop_deg, day, t_ign, n_eval in solved:
        if b.separation_mode == "fixed_delay":
            r, v = day.state(t_ign)
            t_co, *_ = burn_to_cutoff(
                r, v, t_ign, b.thrust_n, b.isp_s, b.mass_kg, target_ra, fm,
                rtol=sc.dynamics.rtol, atol_m=sc.dynamics.atol_m,
            )  # fmt: skip
            t_sep = t_co + delay
        else:
            t_sep = b.separation_s
        try:
            flight, fn = fly_day(
                sc, earth, fm, day, d.isoformat(), math.radians(aop_deg), t_ign, t_sep, n_eval
            )
        except BurnError as err:
            raise BurnError(f"{d.isoformat()}: {err}") from None
        days.append(flight)
        dense.append(fn)
        tick("fly days")
    return days, dense, ref, earth


def _segment(day: DayFlight, fn, t_event: float, window_s: float, step_s: float):
    """Samples t_event + k·step within ±window_s, clipped to the day's trajectory span."""
    k_lo = -math.floor(min(window_s, t_event - day.t_s[0]) / step_s)
    k_hi = math.floor(min(window_s, day.t_s[-1] - t_event) / step_s)
    t = t_event + step_s * np.arange(k_lo, k_hi + 1)
    return t, fn(t)


def place_ships(
    sc: PslvWindowScenario,
    days: list[DayFlight],
    dense,
    earth: EarthModel,
    tick: Callable[[str], None] | None = None,
    ref: int = 0,
) -> list[ShipPlacement]:
    """Every ship's grid against every day's events; the chosen positions under the constraints.

    A ship's score is the smallest, over its events, of the criterion's worst-day figure; it is
    feasible when every one of its events clears ``min_elevation_deg`` on every day. With two
    ships and ``max_separation_km``, the pair maximises the smaller of the two scores
    (:func:`ops_replay.core.ship_placement.best_pair`).

    With ``reposition``, each ship may move between launch days at ``transit_speed_kn``: its
    per-day positions maximise its worst day (:func:`ops_replay.core.ship_placement.best_track`);
    the ships' max separation is then checked per day and reported, not optimised."""
    tick = tick or (lambda _label: None)
    s = sc.ships
    mask = math.radians(s.min_elevation_deg)
    segs = {
        ev: [_segment(d, f, d.event_time_s(ev), s.margin_window_s, s.sample_step_s)
             for d, f in zip(days, dense, strict=True)]
        for ev in EVENTS
    }  # fmt: skip
    raw = []
    for term in s.terminals:
        grid = sp.candidate_grid(
            term.lat_min_deg, term.lat_max_deg, term.lon_min_deg, term.lon_max_deg,
            s.grid_step_deg, term.height_m, earth,
        )  # fmt: skip
        per_event = {}
        for ev in term.events:
            geoms = [
                sp.event_geometry(grid, t, r, d.event_time_s(ev), mask)
                for d, (t, r) in zip(days, segs[ev], strict=True)
            ]
            per_event[ev] = geoms
            tick("placement")
        raw.append((term, grid, per_event))
    results = []
    for term, grid, per_event in raw:
        worst = {}
        score = np.full(grid.size, np.inf)
        feasible = np.ones(grid.size, bool)
        per_day = np.full((len(days), grid.size), np.inf)
        ok_day = np.ones((len(days), grid.size), bool)
        for ev, geoms in per_event.items():
            per_day = np.minimum(per_day, sp.figure(geoms, s.criterion))
            ok_day &= np.stack([g.el_rad for g in geoms]) > mask
            el = np.stack([g.el_rad for g in geoms])
            w_el, w_day = sp.worst_day(el)
            rng = np.stack([g.range_m for g in geoms]).max(axis=0)
            mb = np.stack([g.margin_before_s for g in geoms]).min(axis=0)  # NaN propagates
            ma = np.stack([g.margin_after_s for g in geoms]).min(axis=0)
            worst[ev] = (w_el, w_day, rng, mb, ma)
            fig, _ = sp.worst_day(sp.figure(geoms, s.criterion))
            score = np.minimum(score, fig)
            feasible &= w_el > mask
        results.append([term, grid, worst, score, feasible, per_day, ok_day])
    tracks: list[np.ndarray | None] = [None] * len(results)
    max_sep = s.max_separation_km * 1e3 if s.max_separation_km is not None else None
    if s.reposition:
        # 1 kn = 1852 m / 3600 s (international nautical mile); moves between launch instants.
        gaps_s = np.diff([d.liftoff_utc_ns for d in days]) / 1e9
        max_move = s.transit_speed_kn * 1852.0 / 3600.0 * gaps_s
        choice = []
        for k, (_, grid, _, _, _, per_day, ok_day) in enumerate(results):
            track, found = sp.best_track(per_day, ok_day, grid.lat_deg, grid.lon_deg, max_move)
            tracks[k] = track
            choice.append((int(track[ref]), found))
    elif len(results) == 2:
        (_, ga, _, sa, fa, *_), (_, gb, _, sb, fb, *_) = results
        ia, ib, found = sp.best_pair(
            sa, fa, sb, fb, ga.lat_deg, ga.lon_deg, gb.lat_deg, gb.lon_deg, max_sep
        )
        choice = [(ia, found), (ib, found)]
    else:
        _, _, _, sa, fa, *_ = results[0]
        pick = np.where(fa, sa, -np.inf)
        ia = int(np.argmax(pick)) if fa.any() else int(np.argmax(sa))
        choice = [(ia, bool(fa.any()))]
    out = []
    for (term, grid, worst, score, feasible, _, ok_day), (idx, ok), track in zip(
        results, choice, tracks, strict=True
    ):
        if track is not None:
            sees = bool(ok_day[np.arange(len(days)), track].all())
        else:
            sees = bool(feasible[idx])
        out.append(
            ShipPlacement(
                ship=term.id,
                events=tuple(term.events),
                criterion=s.criterion,
                min_elevation_rad=mask,
                n_lat=grid.n_lat,
                n_lon=grid.n_lon,
                lat_deg=grid.lat_deg,
                lon_deg=grid.lon_deg,
                height_m=grid.height_m,
                worst_el_rad={ev: w[0] for ev, w in worst.items()},
                worst_el_day={ev: w[1] for ev, w in worst.items()},
                worst_range_m={ev: w[2] for ev, w in worst.items()},
                worst_margin_before_s={ev: w[3] for ev, w in worst.items()},
                worst_margin_after_s={ev: w[4] for ev, w in worst.items()},
                feasible=feasible,
                score=score,
                chosen=idx,
                sees_every_day=sees,
                meets_constraints=ok and sees,
                track=track,
                box_deg=(term.lat_min_deg, term.lat_max_deg, term.lon_min_deg, term.lon_max_deg),
            )
        )
    return out


def _station_geometry(lat_deg: float, lon_deg: float, h_m: float, earth: EarthModel):
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    return frames.geodetic_to_ecef(lat, lon, h_m, earth), lat, lon


def coverage(
    sc: PslvWindowScenario,
    days: list[DayFlight],
    dense,
    ships: list[ShipPlacement],
    earth: EarthModel,
) -> list[EventCoverage]:
    """Per day × ship × event at the chosen position: refined on the dense trajectory (edges
    by :func:`ops_replay.core.events.find_windows` to the scenario's edge tolerance)."""
    s = sc.ships
    mask = math.radians(s.min_elevation_deg)
    tol = sc.visibility.edge_tolerance_s
    rows = []
    for k, (day, fn) in enumerate(zip(days, dense, strict=True)):
        for ship in ships:
            n = ship.index_on_day(k)
            r_st, lat, lon = _station_geometry(
                float(ship.lat_deg[n]), float(ship.lon_deg[n]), ship.height_m, earth
            )

            def el_of(t, r_st=r_st, lat=lat, lon=lon, fn=fn):
                return frames.look_angles(r_st, lat, lon, fn(t))[1]

            for ev in ship.events:
                te = day.event_time_s(ev)
                az, el, rng = (float(x[0]) for x in frames.look_angles(r_st, lat, lon, fn(te)))
                t, _ = _segment(day, fn, te, s.margin_window_s, 1.0)
                g = el_of(t) - mask
                wins = find_windows(t, g, lambda x, f=el_of: float(f(x)[0]) - mask, tol_s=tol)
                hit = next((w for w in wins if w.start_s <= te <= w.end_s), None)
                visible = el > mask and hit is not None
                rows.append(
                    EventCoverage(
                        date=day.date,
                        day_index=k,
                        ship=ship.ship,
                        event=ev,
                        ship_lat_deg=float(ship.lat_deg[n]),
                        ship_lon_deg=float(ship.lon_deg[n]),
                        t_event_s=te,
                        el_rad=el,
                        range_m=rng,
                        az_rad=az,
                        visible=visible,
                        margin_before_s=te - hit.start_s if visible else math.nan,
                        margin_after_s=hit.end_s - te if visible else math.nan,
                        before_saturated=bool(visible and hit.start_truncated),
                        after_saturated=bool(visible and hit.end_truncated),
                    )
                )
    return rows


def reference_passes(
    sc: PslvWindowScenario, day: DayFlight, fn, earth: EarthModel
) -> list[StationPass]:
    """The reference stations' passes over the reference day's trajectory (burn-out to the end),
    at the scenario's visibility mask; edges and the maximum refined on the dense trajectory."""
    mask = math.radians(sc.visibility.mask_deg)
    tol = sc.visibility.edge_tolerance_s
    out = []
    for sid in sc.reference_stations:
        st = next(s for s in sc.stations if s.id == sid)
        r_st, lat, lon = _station_geometry(st.lat_deg, st.lon_deg, st.height_m, earth)

        def el_of(t, r_st=r_st, lat=lat, lon=lon):
            return frames.look_angles(r_st, lat, lon, fn(t))[1]

        t = day.t_s
        el = frames.look_angles(r_st, lat, lon, day.r_ecef_m)[1]
        el_i = float(el_of(day.t_ignition_s)[0])
        el_s = float(el_of(day.t_separation_s)[0])
        for w in find_windows(t, el - mask, lambda x, f=el_of: float(f(x)[0]) - mask, tol_s=tol):
            inside = np.flatnonzero((t >= w.start_s) & (t <= w.end_s))
            i_max = inside[np.argmax(el[inside])]
            t_max, el_max = refine_extremum(
                t, el, lambda x, f=el_of: float(f(x)[0]), i_max, tol, maximum=True
            )
            out.append(
                StationPass(
                    station=sid,
                    aos_s=w.start_s,
                    los_s=w.end_s,
                    aos_truncated=w.start_truncated,
                    los_truncated=w.end_truncated,
                    max_el_deg=math.degrees(el_max),
                    t_max_el_s=t_max,
                    el_at_ignition_deg=math.degrees(el_i),
                    el_at_separation_deg=math.degrees(el_s),
                )
            )
    return out


def _shortfall_reason(ship: ShipPlacement, ships: list[ShipPlacement]) -> str:
    mask_deg = math.degrees(ship.min_elevation_rad)
    if not ship.feasible.any():
        return (
            f"no candidate in {ship.ship}'s box sees {' and '.join(ship.events)} above "
            f"{mask_deg:g}° on every day"
        )
    others = [o.ship for o in ships if o is not ship and not o.feasible.any()]
    if others:
        return (
            f"{ship.ship} sees its events on every day, but {', '.join(others)} has no feasible "
            "position: the ships' max separation is not met (each ship at its own best)"
        )
    return (
        "no pair of positions that both see their events on every day lies within "
        "max_separation_km (each ship shown at its own best position)"
    )


def _f(x: float, nd: int = 4) -> float | None:
    return round(float(x), nd) if math.isfinite(float(x)) else None


def _elements_row(el: OrbitElements) -> dict[str, Any]:
    return {
        "frame": el.frame,
        "perigee_height_km": _f(el.perigee_height_m / 1e3),
        "apogee_height_km": _f(el.apogee_height_m / 1e3),
        "inclination_deg": _f(math.degrees(el.i_rad), 6),
        "raan_deg": _f(math.degrees(el.raan_rad), 6),
        "argp_deg": _f(math.degrees(el.argp_rad), 6),
    }


def summarise(
    sc: PslvWindowScenario,
    days: list[DayFlight],
    ref: int,
    ships: list[ShipPlacement],
    cov: list[EventCoverage],
    passes: list[StationPass],
) -> dict[str, Any]:
    aop = np.array([math.degrees(d.required_aop_rad) for d in days])
    t_ign = np.array([d.t_ignition_s for d in days])
    order = np.argsort(aop)
    slope = float(np.polyfit(aop, t_ign, 1)[0]) if len(days) > 1 else math.nan
    steps = np.diff(t_ign[order]) / np.where(np.diff(aop[order]) == 0, np.nan, np.diff(aop[order]))
    ship_rows = []
    for ship in ships:
        per_event = {}
        for ev in ship.events:
            rows = [c for c in cov if c.ship == ship.ship and c.event == ev]
            el = np.array([c.el_rad for c in rows])
            mb = np.array([c.margin_before_s for c in rows])
            ma = np.array([c.margin_after_s for c in rows])
            k_el = int(np.argmin(el))
            entry = {
                "worst_day_elevation_deg": _f(math.degrees(el[k_el]), 3),
                "tightest_elevation_day": rows[k_el].date,
                "all_days_above_mask": bool(all(c.visible for c in rows)),
                "days_below_mask": [c.date for c in rows if not c.visible],
                "worst_day_slant_range_km": _f(max(c.range_m for c in rows) / 1e3, 3),
            }
            for name, arr in (("margin_before", mb), ("margin_after", ma)):
                if np.isfinite(arr).all():
                    k = int(np.argmin(arr))
                    entry[f"{name}_min_s"] = _f(arr[k], 2)
                    entry[f"tightest_{name}_day"] = rows[k].date
                else:
                    entry[f"{name}_min_s"] = None
                    entry[f"tightest_{name}_day"] = rows[int(np.argmin(el))].date
            entry["per_day"] = [
                {
                    "date": c.date,
                    "elevation_deg": _f(math.degrees(c.el_rad), 3),
                    "margin_elevation_deg": _f(math.degrees(c.el_rad - ship.min_elevation_rad), 3),
                    "slant_range_km": _f(c.range_m / 1e3, 3),
                    "margin_before_s": _f(c.margin_before_s, 2),
                    "margin_after_s": _f(c.margin_after_s, 2),
                    "before_saturated": c.before_saturated,
                    "after_saturated": c.after_saturated,
                }
                for c in rows
            ]
            per_event[ev] = entry
        row = {
            "ship": ship.ship,
            "events": list(ship.events),
            "criterion": ship.criterion,
            "lat_deg": ship.chosen_lat_deg,
            "lon_deg": ship.chosen_lon_deg,
            "height_m": ship.height_m,
            "candidates": int(ship.lat_deg.size),
            "feasible_candidates": int(ship.feasible.sum()),
            "sees_every_event_every_day": ship.sees_every_day,
            "meets_constraints": ship.meets_constraints,
            "events_coverage": per_event,
        }
        if ship.track is not None:
            lat, lon = ship.lat_deg[ship.track], ship.lon_deg[ship.track]
            moves = sp.great_circle_m(lat[:-1], lon[:-1], lat[1:], lon[1:]) / 1e3
            row["track"] = [
                {"date": d.date, "lat_deg": float(a), "lon_deg": float(o), "move_km": _f(m, 2)}
                for d, a, o, m in zip(days, lat, lon, [0.0, *moves], strict=True)
            ]
            row["transit_speed_kn"] = sc.ships.transit_speed_kn
        if not ship.meets_constraints:
            best = {
                ev: _f(math.degrees(float(np.max(ship.worst_el_rad[ev]))), 3) for ev in ship.events
            }
            row["shortfall"] = {
                "reason": _shortfall_reason(ship, ships),
                "best_worst_day_elevation_deg": best,
                "shortfall_deg": {
                    ev: _f(math.degrees(ship.min_elevation_rad) - v, 3)
                    for ev, v in best.items()
                    if v is not None
                },
            }
        ship_rows.append(row)
    separation_km = None
    per_day_sep = None
    if len(ships) == 2:
        a, b = ships
        ia = np.array([a.index_on_day(k) for k in range(len(days))])
        ib = np.array([b.index_on_day(k) for k in range(len(days))])
        seps = sp.great_circle_m(a.lat_deg[ia], a.lon_deg[ia], b.lat_deg[ib], b.lon_deg[ib])
        separation_km = _f(float(seps.max()) / 1e3, 2)
        per_day_sep = [_f(x / 1e3, 2) for x in seps]
    ref_day = days[ref] if ref >= 0 else None
    tol_km = sc.burn.perigee_tolerance_km
    return {
        "scenario": sc.name,
        "study": sc.study,
        "scenario_sha256": sc.sha256,
        "seed": sc.seed,
        "assumptions": [
            "PS4 thrust, Isp, ignition mass, target apogee and separation are reconstructions",
            "required AOP piecewise linear across the window through 282.55° on 5 Nov 2013",
            "ascent held fixed in the Earth frame; lift-off time of day as the reference day",
            "perigee height is an outcome of the burn (thrust along velocity), not imposed",
        ],
        "elements_frame": sc.elements.frame,
        "days": [
            {
                "date": d.date,
                "required_aop_deg": _f(math.degrees(d.required_aop_rad), 6),
                "t_ignition_s": _f(d.t_ignition_s, 4),
                "coast_s": _f(d.t_ignition_s - d.t_burnout_s, 4),
                "t_cutoff_s": _f(d.t_cutoff_s, 4),
                "t_separation_s": _f(d.t_separation_s, 4),
                "burn_s": _f(d.t_cutoff_s - d.t_ignition_s, 4),
                "cutoff": _elements_row(d.cutoff),
                "separation": _elements_row(d.separation),
                "perigee_in_tolerance": d.perigee_in_tolerance,
                "ignition_point": [_f(d.ignition_lat_deg), _f(d.ignition_lon_deg)],
                "separation_point": [_f(d.separation_lat_deg), _f(d.separation_lon_deg)],
            }
            for d in days
        ],
        "reference_day": (
            {
                "date": ref_day.date,
                "t_ignition_s": _f(ref_day.t_ignition_s, 4),
                "t_cutoff_s": _f(ref_day.t_cutoff_s, 4),
                "t_separation_s": _f(ref_day.t_separation_s, 4),
                "cutoff": _elements_row(ref_day.cutoff),
                "cutoff_other_frame": _elements_row(ref_day.cutoff_other_frame),
                "mass_cutoff_kg": _f(ref_day.mass_cutoff_kg, 3),
                "ideal_dv_m_s": _f(ref_day.ideal_dv_m_s, 3),
                "passes": [
                    {k: (_f(v, 3) if isinstance(v, float) else v) for k, v in vars(p).items()}
                    for p in passes
                ],
            }
            if ref_day
            else None
        ),
        "coast_vs_aop": {
            "slope_s_per_deg": _f(slope, 4),
            "monotonic": bool(np.all(steps > 0)),
            "step_s_per_deg_min": _f(float(np.nanmin(steps)), 4) if len(days) > 1 else None,
            "step_s_per_deg_max": _f(float(np.nanmax(steps)), 4) if len(days) > 1 else None,
        },
        "perigee": {
            "target_km": sc.burn.target_perigee_height_km,
            "tolerance_km": tol_km,
            "min_km": _f(min(d.cutoff.perigee_height_m for d in days) / 1e3),
            "max_km": _f(max(d.cutoff.perigee_height_m for d in days) / 1e3),
            "days_out_of_tolerance": [d.date for d in days if not d.perigee_in_tolerance],
            "note": (
                "perigee is not a free variable here (thrust along the velocity, apogee target "
                "fixed, ignition time solved for the AOP): the computed perigee is reported"
            ),
        },
        "ships": {
            "min_elevation_deg": sc.ships.min_elevation_deg,
            "max_separation_km": sc.ships.max_separation_km,
            "chosen_separation_km": separation_km,  # the largest over the days
            "separation_km_per_day": per_day_sep,
            "reposition": sc.ships.reposition,
            "all_constraints_met": all(s.meets_constraints for s in ships),
            "positions": ship_rows,
        },
    }


def build_products(sc: PslvWindowScenario, progress=None, engine=None) -> WindowProducts:
    tick = progress or (lambda _label: None)
    days, dense, ref, earth = solve_days(sc, tick, engine)
    ships = place_ships(sc, days, dense, earth, tick, ref=max(ref, 0))
    cov = coverage(sc, days, dense, ships, earth)
    tick("coverage")
    passes = reference_passes(sc, days[ref], dense[ref], earth) if ref >= 0 else []
    summary = WindowSummary.model_validate(summarise(sc, days, ref, ships, cov, passes))
    info = run_info(sc, days[ref].liftoff_utc_ns if ref >= 0 else days[0].liftoff_utc_ns)
    return WindowProducts(info, days, ref, ships, cov, passes, summary)


def n_progress_steps(sc: PslvWindowScenario) -> int:
    n = len(sc.launch_days())
    return 2 * n + sum(len(t.events) for t in sc.ships.terminals) + 1

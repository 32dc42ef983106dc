"""The orbit-tracking study (issue #14): a CCSDS TDM of two-way ranges and az/el pairs from
several stations, replayed through the EKF of :mod:`ops_replay.core.orbit_ekf`.

``ops-replay replay FILE.tdm --scenario S`` with ``study = "orbit_tracking"`` comes here
(:func:`execute_tdm_replay`, dispatched from :func:`ops_replay.pipeline.replay.execute_replay`).
TDM participants are matched to the scenario's stations by name (the satellite by
``satellite``); a participant that is neither is an error naming it. A ``RANGE`` on a
``PATH = 1,2,1`` (station, satellite, station) is two-way: half the round trip, as
Orekit's two-way ``Range``; ``ANGLE_1``/``ANGLE_2`` with ``ANGLE_TYPE = AZEL`` are paired
by epoch. The per-term table reruns the arc with each model term switched off in turn.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..core import geopotential
from ..core.earth_orientation import eop_at, itrf_from_eme2000_parts, tt_centuries
from ..core.frames import enu_from_ecef_matrix, geodetic_to_ecef
from ..core.kalman import chi2_bounds
from ..core.orbit_dynamics import N_ORBIT, EarthRotation, OrbitForces, body_table, propagate
from ..core.orbit_ekf import (
    AZEL,
    RANGE,
    FilterDiverged,
    FilterResult,
    FilterSetup,
    Observations,
    run_filter,
)
from ..core.orbit_measurements import Frames, MeasurementTerms, Station
from ..core.precession import gcrs_from_tod_matrix
from ..core.timescales import NS_PER_S, utc_ns
from ..errors import ScenarioError
from ..products.orbit_tracking import OrbitProducts, StationInfo
from ..products.summary.orbit import (
    BiasEstimate,
    Empirical,
    MeasurementsUsed,
    NisFigures,
    OrbitSummary,
    PrefitFrom,
    Reference,
    ResidualStats,
    StateAt,
    StationCount,
    TermRow,
)
from . import check_expectations, run_info, run_study

__all__ = ["TERMS", "build_products", "execute_tdm_replay", "n_progress_steps", "observations"]

DEG = 180.0 / math.pi
ARCSEC = math.pi / (180.0 * 3600.0)
TERMS = ("j2", "field", "sun_moon", "empirical", "light_time", "refraction", "troposphere")


def _iso(t_ns: int) -> str:
    dt = datetime.fromtimestamp(t_ns // NS_PER_S, tz=UTC)
    return dt.strftime("%Y-%m-%dT%H:%M:%S") + f".{t_ns % NS_PER_S // 1_000_000:03d}Z"


def observations(sc, tdm, tdm_path: Path) -> Observations:
    """The TDM's ranges and az/el pairs as :class:`Observations` (time order), each matched to
    a scenario station; anything that does not fit is one line naming file, line and field."""
    names = [s.name for s in sc.stations]
    rows: list[tuple[int, int, int, float, float]] = []
    for seg in tdm.segments:
        stations = [p for p in seg.participants.values() if p != sc.satellite]
        sat = [p for p in seg.participants.values() if p == sc.satellite]
        where = f"{tdm_path}: line {seg.line}"
        if not sat:
            raise ScenarioError(
                f"{where}: PARTICIPANT: expected the satellite {sc.satellite!r} among "
                f"{sorted(seg.participants.values())}"
            )
        unknown = [p for p in stations if p not in names]
        if unknown or len(stations) != 1:
            shown = unknown[0] if unknown else ", ".join(stations) or "none"
            raise ScenarioError(
                f"{where}: PARTICIPANT: station {shown!r} is not a station of scenario "
                f"{sc.path} (expected one of {', '.join(names)})"
            )
        k = names.index(stations[0])
        obs = seg.observations
        kws = set(obs.keyword.tolist())
        if "RANGE" in kws:
            path = seg.path
            sat_i = next(i for i, p in seg.participants.items() if p == sc.satellite)
            if path is None or len(path) != 3 or path[1] != sat_i or path[0] != path[2]:
                raise ScenarioError(
                    f"{where}: PATH: expected a two-way path station,{sat_i},station for RANGE "
                    f"(got {path})"
                )
            t, v = obs.of("RANGE")
            rows += [(int(a), k, RANGE, float(b), math.nan) for a, b in zip(t, v, strict=True)]
        if "ANGLE_1" in kws or "ANGLE_2" in kws:
            if seg.metadata.get("ANGLE_TYPE", "").upper() != "AZEL":
                raise ScenarioError(
                    f"{where}: ANGLE_TYPE: expected AZEL (got {seg.metadata.get('ANGLE_TYPE')})"
                )
            t1, a1 = obs.of("ANGLE_1")
            t2, a2 = obs.of("ANGLE_2")
            if not np.array_equal(t1, t2):
                raise ScenarioError(
                    f"{where}: ANGLE_2: expected an ANGLE_2 at every ANGLE_1 epoch (az/el pairs)"
                )
            rows += [
                (int(a), k, AZEL, float(b), float(c)) for a, b, c in zip(t1, a1, a2, strict=True)
            ]
    if not rows:
        raise ScenarioError(f"{tdm_path}: expected RANGE or ANGLE_1/ANGLE_2 observations (none)")
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    return Observations(
        np.array([r[0] for r in rows], dtype=np.int64),
        np.array([r[1] for r in rows], dtype=np.int64),
        np.array([r[2] for r in rows], dtype=np.int64),
        np.array([[r[3], r[4]] for r in rows]),
    )


@dataclass(frozen=True)
class _Initial:
    epoch_ns: int
    r: np.ndarray
    v: np.ndarray


def _initial(sc) -> _Initial:
    ini = sc.initial
    if ini.opm is None:
        return _Initial(
            utc_ns(ini.epoch_utc), np.array(ini.r_eme2000_m), np.array(ini.v_eme2000_m_s)
        )
    from ..ccsds.odm import read_opm

    opm = read_opm(sc.opm_path())
    if str(getattr(opm, "ref_frame", "EME2000")).upper() not in ("EME2000", "GCRF", "ICRF"):
        raise ScenarioError(f"{sc.opm_path()}: REF_FRAME: expected EME2000 (got {opm.ref_frame})")
    return _Initial(int(opm.epoch_utc_ns), np.asarray(opm.r_m, float), np.asarray(opm.v_m_s, float))


def setup(sc, obs: Observations, off: str | None = None) -> FilterSetup:
    """The filter's set-up from the scenario, with model term ``off`` switched off."""
    ini = _initial(sc)
    terms_on = {t: getattr(sc.model, t) and t != off for t in TERMS}
    mid = int((int(obs.t_ns[0]) + int(obs.t_ns[-1])) // 2)
    pn = gcrs_from_tod_matrix(tt_centuries(mid))
    eop_t = [utc_ns(r.utc) for r in sc.eop]
    ut1, xp, yp = eop_at(
        mid,
        eop_t,
        [r.ut1_minus_utc_s for r in sc.eop],
        [r.xp_arcsec * ARCSEC for r in sc.eop],
        [r.yp_arcsec * ARCSEC for r in sc.eop],
    )
    t_last = (int(obs.t_ns[-1]) - ini.epoch_ns) / NS_PER_S
    w, a = itrf_from_eme2000_parts(ini.epoch_ns, ut1, xp, yp, pn)
    forces = OrbitForces(
        sc.earth.mu_m3_s2,
        sc.earth.re_m,
        sc.earth.j2,
        tuple(float(c) for c in pn[:, 2]),
        body_table(tt_centuries(ini.epoch_ns), min(0.0, t_last), max(0.0, t_last)),
        use_j2=terms_on["j2"],
        use_sun=terms_on["sun_moon"],
        use_moon=terms_on["sun_moon"],
        use_empirical=terms_on["empirical"],
        field=geopotential.load(sc.model.field_model, sc.model.field_degree)
        if terms_on["field"]
        else None,
        rotation=EarthRotation(a, w),
    )
    stations = []
    x0, p0 = [*ini.r, *ini.v], []
    p0 = [sc.initial.position_sigma_m**2] * 3 + [sc.initial.velocity_sigma_m_s**2] * 3
    emp = sc.empirical
    x0 += [*emp.acceleration_m_s2, 0.0, 0.0, 0.0]
    sa = emp.acceleration_sigma_m_s2 if terms_on["empirical"] else 0.0
    sj = emp.drift_sigma_m_s3 if (terms_on["empirical"] and emp.degree == 1) else 0.0
    p0 += [sa**2] * 3 + [sj**2] * 3
    for s in sc.stations:
        lat, lon = math.radians(s.lat_deg), math.radians(s.lon_deg)
        stations.append(
            Station(
                s.name, geodetic_to_ecef(lat, lon, s.alt_m), enu_from_ecef_matrix(lat, lon), s.alt_m
            )
        )
        x0 += [
            s.range_bias_m or 0.0,
            math.radians(s.az_bias_deg or 0.0),
            math.radians(s.el_bias_deg or 0.0),
        ]
        p0 += [
            (s.range_bias_sigma_m or 0.0) ** 2,
            math.radians(s.az_bias_sigma_deg or 0.0) ** 2,
            math.radians(s.el_bias_sigma_deg or 0.0) ** 2,
        ]
    if any(not (s.refraction and s.troposphere) for s in sc.stations):
        raise ScenarioError(
            f"{sc.path}: stations: per-station media switches are not supported yet; use "
            "[model] refraction/troposphere"
        )
    return FilterSetup(
        epoch_ns=ini.epoch_ns,
        x0=np.array(x0),
        p0=np.diag(p0),
        stations=tuple(stations),
        sigma_range_m=np.array([s.range_sigma_m for s in sc.stations]),
        sigma_az_rad=np.radians([s.az_sigma_deg for s in sc.stations]),
        sigma_el_rad=np.radians([s.el_sigma_deg for s in sc.stations]),
        onboard_bias_m=sc.onboard_range_bias_m,
        forces=forces,
        terms=MeasurementTerms(
            terms_on["light_time"], terms_on["refraction"], terms_on["troposphere"]
        ),
        frames=Frames(pn, ut1, xp, yp),
        area_m2=sc.spacecraft.area_m2,
        mass_kg=sc.spacecraft.mass_kg,
        cr=sc.spacecraft.cr,
        cd=sc.spacecraft.cd,
        kaula_degree=sc.process_noise.kaula_degree,
        max_step_s=sc.process_noise.max_step_s,
        diverge_nis=sc.divergence.nis_factor,
        diverge_count=sc.divergence.count,
    )


def _stats(a: np.ndarray) -> tuple[float | None, float | None, float | None]:
    if a.size == 0:
        return (None, None, None)
    return float(a.mean()), float(np.sqrt((a * a).mean())), float(a.std())


def _kinds(obs: Observations, res: FilterResult, mask: np.ndarray):
    """(kind, unit, prefit, postfit) per kind, in display units (m, deg)."""
    r = mask & (obs.kind == RANGE)
    a = mask & (obs.kind == AZEL)
    return [
        ("range", "m", res.prefit[r, 0], res.postfit[r, 0]),
        ("az", "deg", res.prefit[a, 0] * DEG, res.postfit[a, 0] * DEG),
        ("el", "deg", res.prefit[a, 1] * DEG, res.postfit[a, 1] * DEG),
    ]


def _prefit_from_ns(sc, obs: Observations) -> int:
    return utc_ns(sc.report.prefit_from_utc) if sc.report.prefit_from_utc else int(obs.t_ns[0])


def _back(res: FilterResult, s: FilterSetup) -> tuple[np.ndarray, np.ndarray]:
    """The final state propagated back to the initial epoch, and its covariance."""
    t1 = (res.t_final_ns - s.epoch_ns) / NS_PER_S
    x, phi = propagate(res.x_final[:N_ORBIT], t1, 0.0, s.forces)
    p = phi @ res.p_final[:N_ORBIT, :N_ORBIT] @ phi.T
    return x, p


def _term_row(term, sc, obs, res, s) -> TermRow:
    t_from = _prefit_from_ns(sc, obs)
    post = {k: _stats(po)[2] for k, _, _, po in _kinds(obs, res, np.ones(obs.t_ns.size, bool))}
    pre = {k: _stats(pr)[1] for k, _, pr, _ in _kinds(obs, res, obs.t_ns >= t_from)}
    ref = sc.reference
    bias_diff = pos_diff = None
    if ref is not None:
        names = [st.name for st in sc.stations]
        diffs = [
            abs(res.x_final[N_ORBIT + 3 * names.index(n)] - b)
            for n, b in ref.range_bias_m.items()
            if n in names
        ]
        bias_diff = max(diffs) if diffs else None
        xb, _ = _back(res, s)
        pos_diff = _ref_distance(sc, s, xb)
    return TermRow(
        term=term,
        post_std_range_m=post["range"],
        post_std_az_deg=post["az"],
        post_std_el_deg=post["el"],
        prefit_rms_range_m=pre["range"],
        prefit_rms_az_deg=pre["az"],
        prefit_rms_el_deg=pre["el"],
        max_range_bias_difference_m=bias_diff,
        initial_position_difference_m=pos_diff,
        nis_mean=float(res.nis.mean()),
    )


def _term_off(term: str, sc, obs: Observations) -> TermRow:
    """The per-term row of the arc rerun with ``term`` switched off (no divergence stop); a
    term off can break the filter (the integrator, a singular matrix): the row says so."""
    from ..core.orbit_dynamics import PropagationError

    s_off = setup(sc, obs, off=term)
    try:
        r_off = run_filter(obs, replace(s_off, diverge_count=10**9))
    except (PropagationError, np.linalg.LinAlgError):
        return TermRow(term=term, post_std_range_m=None, post_std_az_deg=None,
                       post_std_el_deg=None, prefit_rms_range_m=None, prefit_rms_az_deg=None,
                       prefit_rms_el_deg=None, max_range_bias_difference_m=None,
                       initial_position_difference_m=None, nis_mean=None)  # fmt: skip
    return _term_row(term, sc, obs, r_off, s_off)


def _ref_distance(sc, s: FilterSetup, x_back: np.ndarray) -> float:
    ref = sc.reference
    t_ref = (utc_ns(ref.epoch_utc) - s.epoch_ns) / NS_PER_S
    x_ref_epoch = x_back
    if t_ref != 0.0:
        x_ref_epoch, _ = propagate(x_back, 0.0, t_ref, s.forces, with_stm=False)
    return float(np.linalg.norm(x_ref_epoch[0:3] - np.array(ref.r_eme2000_m)))


def n_progress_steps(sc) -> int:
    return 1 + (len(TERMS) if sc.report.term_table else 0)


def build_products(sc, progress=None, tdm=None, tdm_path: Path | None = None) -> OrbitProducts:
    """Run the filter over the TDM's measurements (and the per-term reruns)."""
    if tdm is None:
        raise ScenarioError(
            f"{sc.path}: an orbit_tracking scenario replays a TDM: "
            f"ops-replay replay FILE.tdm --scenario {sc.path}"
        )
    started = time.perf_counter()
    obs = observations(sc, tdm, tdm_path)
    s = setup(sc, obs)
    try:
        res = run_filter(obs, s)
    except FilterDiverged as err:
        raise ScenarioError(f"{tdm_path}: {err}") from None
    if progress:
        progress("filter")
    rows = [_term_row("none", sc, obs, res, s)]
    if sc.report.term_table:
        terms = [t for t in TERMS if getattr(sc.model, t)]
        # The reruns are independent: spread over the cores by the forked workers of
        # parallel_map (OPS_REPLAY_WORKERS=1: serial), each the same numbers as serially.
        from .tracking import parallel_map

        rows += parallel_map(lambda term: _term_off(term, sc, obs), terms, cost=lambda _: 1.0)
        if progress:
            for term in terms:
                progress(f"without {term}")
    summary = _summary(sc, obs, res, s, rows, tdm_path, time.perf_counter() - started)
    traj_t, traj_r, st_r = _trajectory(res, s, obs)
    info = run_info(sc, s.epoch_ns)
    return OrbitProducts(
        info=info,
        summary=summary,
        stations=tuple(
            StationInfo(
                st.name, st.lat_deg, st.lon_deg, st.alt_m, tuple(map(float, s.stations[i].r_itrf_m))
            )
            for i, st in enumerate(sc.stations)
        ),
        t_ns=obs.t_ns,
        station=obs.station,
        kind=obs.kind,
        z=obs.z,
        prefit=res.prefit,
        postfit=res.postfit,
        prefit_sigma=res.prefit_sigma,
        postfit_sigma=res.postfit_sigma,
        postfit_residual_sigma=res.postfit_residual_sigma,
        nis=res.nis,
        dof=res.dof,
        elevation_rad=res.elevation_rad,
        x=res.x,
        sigma=res.sigma,
        trajectory_t_ns=traj_t,
        trajectory_eme2000_m=traj_r,
        station_eme2000_m=st_r,
    )


def _trajectory(res: FilterResult, s: FilterSetup, obs: Observations, step_s: float = 300.0):
    """The final estimate propagated back over the arc every ``step_s`` (for the 3-D view),
    and the stations' EME2000 positions at the same instants."""
    t_end = (res.t_final_ns - s.epoch_ns) / NS_PER_S
    t_start = (int(obs.t_ns[0]) - s.epoch_ns) / NS_PER_S
    grid = np.arange(t_end, t_start - step_s, -step_s)[::-1]
    out = np.empty((grid.size, 3))
    x = res.x_final[:N_ORBIT]
    t = t_end
    for i in range(grid.size - 1, -1, -1):
        x, _ = propagate(x, t, float(grid[i]), s.forces, with_stm=False)
        t = float(grid[i])
        out[i] = x[0:3]
    t_ns = s.epoch_ns + np.round(grid * NS_PER_S).astype(np.int64)
    st = np.empty((grid.size, len(s.stations), 3))
    for i, tn in enumerate(t_ns):
        m = s.frames.itrf_from_eme(int(tn))
        for k, station in enumerate(s.stations):
            st[i, k] = m.T @ station.r_itrf_m
    return t_ns, out, st


def _summary(sc, obs, res, s, rows, tdm_path, run_time_s) -> OrbitSummary:
    names = [st.name for st in sc.stations]
    per = [
        StationCount(
            station=n,
            range=int(np.sum((obs.station == k) & (obs.kind == RANGE))),
            azel=int(np.sum((obs.station == k) & (obs.kind == AZEL))),
        )
        for k, n in enumerate(names)
    ]
    used = MeasurementsUsed(
        total=int(obs.t_ns.size),
        range=int(np.sum(obs.kind == RANGE)),
        azel=int(np.sum(obs.kind == AZEL)),
        per_station=per,
    )
    resid = []
    for label, mask in [("all", np.ones(obs.t_ns.size, bool))] + [
        (n, obs.station == k) for k, n in enumerate(names)
    ]:
        for kind, unit, pre, post in _kinds(obs, res, mask):
            if pre.size == 0:
                continue
            a, b, c = _stats(pre)
            d, e, f = _stats(post)
            resid.append(
                ResidualStats(station=label, kind=kind, unit=unit, n=int(pre.size),
                              prefit_mean=a, prefit_rms=b, prefit_std=c,
                              post_mean=d, post_rms=e, post_std=f)
            )  # fmt: skip
    t_from = _prefit_from_ns(sc, obs)
    pre_from = {k: _stats(pr)[1] for k, _, pr, _ in _kinds(obs, res, obs.t_ns >= t_from)}
    sig = np.sqrt(np.maximum(np.diag(res.p_final), 0.0))
    biases = [
        BiasEstimate(
            station=n,
            range_bias_m=float(res.x_final[N_ORBIT + 3 * k]),
            range_bias_3sigma_m=3 * float(sig[N_ORBIT + 3 * k]),
            az_bias_deg=float(res.x_final[N_ORBIT + 3 * k + 1] * DEG),
            az_bias_3sigma_deg=3 * float(sig[N_ORBIT + 3 * k + 1] * DEG),
            el_bias_deg=float(res.x_final[N_ORBIT + 3 * k + 2] * DEG),
            el_bias_3sigma_deg=3 * float(sig[N_ORBIT + 3 * k + 2] * DEG),
        )
        for k, n in enumerate(names)
    ]
    xb, pb = _back(res, s)
    final = StateAt(
        epoch_utc=_iso(res.t_final_ns),
        r_eme2000_m=[float(v) for v in res.x_final[0:3]],
        v_eme2000_m_s=[float(v) for v in res.x_final[3:6]],
        position_3sigma_m=3 * math.sqrt(float(np.trace(res.p_final[0:3, 0:3]))),
    )
    back = StateAt(
        epoch_utc=_iso(s.epoch_ns),
        r_eme2000_m=[float(v) for v in xb[0:3]],
        v_eme2000_m_s=[float(v) for v in xb[3:6]],
        position_3sigma_m=3 * math.sqrt(float(np.trace(pb[0:3, 0:3]))),
    )
    r_m = obs.kind == RANGE
    lo1, hi1 = chi2_bounds(1)
    lo2, hi2 = chi2_bounds(2)
    nis = NisFigures(
        mean_range=float(res.nis[r_m].mean()) if r_m.any() else None,
        mean_azel=float(res.nis[~r_m].mean()) if (~r_m).any() else None,
        inside_95_range=float(np.mean((res.nis[r_m] >= lo1) & (res.nis[r_m] <= hi1)))
        if r_m.any()
        else None,
        inside_95_azel=float(np.mean((res.nis[~r_m] >= lo2) & (res.nis[~r_m] <= hi2)))
        if (~r_m).any()
        else None,
    )
    reference = None
    if sc.reference is not None:
        reference = Reference(
            source=sc.reference.source,
            initial_position_difference_m=_ref_distance(sc, s, xb),
            range_bias_difference_m={
                n: float(res.x_final[N_ORBIT + 3 * names.index(n)] - b)
                for n, b in sc.reference.range_bias_m.items()
                if n in names
            },
        )
    return OrbitSummary(
        scenario=sc.name,
        study=sc.study,
        scenario_sha256=sc.sha256,
        seed=sc.seed,
        satellite=sc.satellite,
        tdm=str(tdm_path),
        measurements=used,
        residuals=resid,
        prefit_from=PrefitFrom(
            from_utc=_iso(t_from),
            range_rms_m=pre_from["range"],
            az_rms_deg=pre_from["az"],
            el_rms_deg=pre_from["el"],
        ),
        biases=biases,
        empirical=Empirical(
            acceleration_m_s2=[float(v) for v in res.x_final[6:9]],
            acceleration_3sigma_m_s2=[3 * float(v) for v in sig[6:9]],
            drift_m_s3=[float(v) for v in res.x_final[9:12]],
            drift_3sigma_m_s3=[3 * float(v) for v in sig[9:12]],
        ),
        final_state=final,
        initial_epoch_state=back,
        nis=nis,
        reference=reference,
        term_table=rows,
        run_time_s=float(run_time_s),
    )


def execute_tdm_replay(
    tdm_path: Path,
    scenario_path: Path | None,
    out_dir: Path,
    *,
    quiet: bool = False,
    check: bool = False,
    viewer: str | None = None,
    port: int = 9876,
) -> int:
    """``replay FILE.tdm --scenario S`` for an orbit_tracking scenario; the exit code."""
    from ..ccsds.tdm import read_tdm
    from ..scenario import load_scenario, require_bound_names

    if scenario_path is None:
        raise ScenarioError(f"{tdm_path}: an orbit-tracking TDM replay needs --scenario FILE")
    sc = load_scenario(scenario_path)
    if check:
        require_bound_names(sc, ("expect",))
    tdm = read_tdm(tdm_path)

    def build(sc, progress=None):
        return build_products(sc, progress=progress, tdm=tdm, tdm_path=Path(tdm_path))

    try:
        products = run_study(sc, Path(out_dir), build=build, quiet=quiet, viewer=viewer, port=port)
    except ScenarioError as err:
        if check and "diverged" in str(err):
            print(f"ops-replay: {err}", file=sys.stderr)
            return 1
        raise
    if check:
        return check_expectations(sc, products.summary.model_dump(), quiet)
    return 0

"""CCSDS orbit products of a coast run or replay (issue #13 item 2): OEMs of the truth and of
every filter's estimate per station pass (with covariance), OPMs of the states at PS4 ignition,
cut-off and separation — under the tables folder, written atomically (:mod:`.atomic`).

Files (a data interface; ``summary.json`` lists them under ``orbit_products``, relative to
``outputs.tables``):

- ``oem/truth.oem`` — the simulation's truth (only when the run has one), on the tracking grid;
  segments split at PS4 ignition and cut-off when the flight has a burn (502.0-B-3 §5.2.4.6:
  no interpolation across the discontinuity), sharing their end samples;
- ``oem/<station>_<filter>.oem`` — each filter's posterior state over each station's pass, with
  its 6×6 covariance at every state (position and inertial velocity, EME2000);
- ``opm/ps4_ignition.opm``, ``opm/ps4_cutoff.opm``, ``opm/separation.opm`` — the truth's
  state at each event the flight has (the cut-off falls between samples: the first sample at
  or after it, its epoch stated), with osculating Keplerian elements (the scenario's GM).

Frames: ``REF_FRAME = EME2000``, ``CENTER_NAME = EARTH``, ``TIME_SYSTEM = UTC``. The lift-off
ECI frame (:mod:`ops_replay.core.frames`; GMST-based unless the scenario says "gast") is turned
into EME2000 by :func:`ops_replay.core.precession.eme2000_from_liftoff_matrix` (IAU-76/80
reduction; 4-term nutation ≈ 2.4e-6 rad ⇒ ≤ 16 m at the coast's 6,600 km, ≤ 72 m at the 30,000
km apogee; frame bias 23 mas not applied, so it is EME2000, not GCRF). Estimates are ECEF
states: r_eci = Rᵀ r_ecef, v_eci = Rᵀ (v_ecef + ω × r_ecef), R = R3(θ₀ + ω t); their ECEF
covariance goes through that map's Jacobian J = [[Rᵀ, 0], [Rᵀ[ω×], Rᵀ]] and then diag(M, M).

Digits: :mod:`ops_replay.ccsds.odm` (positions 1 µm, velocities 1e-9 m/s, covariance 16
significant digits, epochs 1 ns).

:func:`reference_states_ecef` is the way back: an OEM (ours or another tool's) resampled onto
flight times and put in this project's ECEF, for a replay's ``--reference``.
"""

from __future__ import annotations

import math
import re
from datetime import UTC, datetime
from itertools import pairwise
from pathlib import Path

import numpy as np

from ..ccsds.common import ccsds_error
from ..ccsds.odm import ITRF_FRAMES, Oem, OemCovariance, OemSegment, Opm, format_oem, format_opm
from ..core import frames, interpolation, timescales
from ..core.constants import WGS84
from ..core.kepler import elements_from_state
from ..core.precession import eme2000_from_liftoff_matrix
from ..errors import OutputError
from ..products import CoastProducts, RunInfo
from .atomic import output_folder, write_text

__all__ = [
    "ECEF_FRAMES",
    "EME2000_FRAMES",
    "eme2000_from_liftoff_eci_matrix",
    "orbit_product_names",
    "reference_states_ecef",
    "write_orbit_products",
]

ORIGINATOR = "ops-replay"
OBJECT_NAME = "PSLV-C25 PS4"  # the coast study's vehicle (OBJECT_ID: the scenario's name)
NS = 1_000_000_000
TRUTH_INTERPOLATION = ("HERMITE", 3)  # 4 nodes at 0.1 s: exact to < 1e-9 m on a coast
ESTIMATE_INTERPOLATION = ("HERMITE", 1)  # 2 nodes: no high-degree fit through filter noise
EVENTS = ("ps4_ignition", "ps4_cutoff", "separation")

EME2000_FRAMES = frozenset({"EME2000", "J2000", "GCRF", "ICRF", "ICRF3"})
"""Read as EME2000 by :func:`reference_states_ecef` (GCRF/ICRF: the 23 mas frame bias, ≤ 0.8 m
at 7,000 km and ≤ 3.4 m at 30,000 km, is neglected)."""
ECEF_FRAMES = frozenset(
    {
        *ITRF_FRAMES,
        "GTOD",
        "TDR",
        "GRC",
    }
)
"""Read as this project's ECEF (polar motion, ≤ 0.5″ ≈ 15 m at 6,600 km, neglected)."""


def eme2000_from_liftoff_eci_matrix(liftoff_utc_ns: int, sidereal_angle: str) -> np.ndarray:
    """M (3×3) with r_EME2000 = M r_liftoff_ECI (see
    :func:`ops_replay.core.precession.eme2000_from_liftoff_matrix`)."""
    return eme2000_from_liftoff_matrix(liftoff_utc_ns, sidereal_angle)


# ------------------------------------------------------------------------------------ names


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def _has_truth(p: CoastProducts) -> bool:
    capture = getattr(p.summary, "capture", None)
    return bool(capture is not None and capture.has_truth)


def _event_times(p: CoastProducts) -> dict[str, float]:
    """Flight times of the events whose state an OPM gives, inside the truth's span."""
    t = p.truth.t_s
    out: dict[str, float] = {}
    burn = getattr(p.summary, "burn", None)
    if burn is not None:
        out = {
            "ps4_ignition": burn.t_ignition_s,
            "ps4_cutoff": burn.t_cutoff_s,
            "separation": burn.t_separation_s,
        }
    else:
        codes = {
            "PS4_IGNITION": "ps4_ignition",
            "PS4_CUTOFF": "ps4_cutoff",
            "SEPARATION": "separation",
        }
        for e in p.events:
            if e.name in codes and codes[e.name] not in out:
                out[codes[e.name]] = float(e.t_s)
    return {k: v for k, v in out.items() if t[0] - 1e-6 <= v <= t[-1] + 1e-6}


def _estimates(p: CoastProducts) -> list:
    tp = p.tracking
    return list(tp.estimates) if tp is not None else []


def orbit_product_names(p: CoastProducts) -> dict[str, str]:
    """``{kind: path relative to the tables folder}`` of the files
    :func:`write_orbit_products` writes for these products."""
    names: dict[str, str] = {}
    truth_ok = _finite_rows(p.truth.r_eci_m, p.truth.v_eci_m_s) if _has_truth(p) else None
    if truth_ok is not None and truth_ok.any():
        names["truth"] = "oem/truth.oem"
    for e in _estimates(p):
        if _finite_rows(e.r_ecef_m, e.v_ecef_m_s).any():
            kind = f"{_safe(e.station)}_{_safe(e.filter)}"
            names[kind] = f"oem/{kind}.oem"
    if "truth" in names:
        for kind, t in _event_times(p).items():
            if truth_ok[_event_sample(p, t)]:
                names[kind] = f"opm/{kind}.opm"
    return names


def _finite_rows(*arrays: np.ndarray) -> np.ndarray:
    return np.logical_and.reduce([np.isfinite(a).all(axis=1) for a in arrays])


def _event_sample(p: CoastProducts, t_event_s: float) -> int:
    """The truth sample of an event: at it, or the first after it (a cut-off between samples)."""
    return min(int(np.searchsorted(p.truth.t_s, t_event_s - 1e-6)), len(p.truth.t_s) - 1)


# ------------------------------------------------------------------------------------ writing


def _frame(info: RunInfo) -> tuple[np.ndarray, float, float]:
    """(M: lift-off ECI → EME2000, θ₀, ω) of the run."""
    kind = info.sidereal_angle
    theta0 = info.theta0_rad
    if theta0 is None:
        theta0 = timescales.sidereal_angle_rad(info.liftoff_utc_ns, kind)
    omega = info.earth_rate_rad_s if info.earth_rate_rad_s is not None else WGS84.omega_rad_s
    return eme2000_from_liftoff_eci_matrix(info.liftoff_utc_ns, kind), float(theta0), omega


def _utc(info: RunInfo, t_s) -> np.ndarray:
    return timescales.utc_ns_from_flight_time(info.liftoff_utc_ns, np.asarray(t_s, float))


def _split(t_s: np.ndarray, at: list[float]) -> list[np.ndarray]:
    """Index ranges of the segments of ``t_s``: split at gaps longer than 1.5 sampling steps,
    and at the times ``at`` (a segment ends at the first sample at or after a split time, where
    the next one starts: the two share that sample)."""
    n = len(t_s)
    step = float(np.median(np.diff(t_s))) if n > 2 else math.inf
    out = []
    for idx in np.split(np.arange(n), np.flatnonzero(np.diff(t_s) > 1.5 * step) + 1):
        tt = t_s[idx]
        cuts = {0, len(idx) - 1}
        for t in at:
            k = int(np.searchsorted(tt, t - 1e-9))
            if 0 < k < len(idx) - 1:
                cuts.add(k)
        cuts = sorted(cuts)
        if len(cuts) == 1:
            out.append(idx)
        out += [idx[a : b + 1] for a, b in pairwise(cuts)]
    return out


def _header(info: RunInfo, kind: str) -> dict[str, str]:
    return {
        "CREATION_DATE": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S"),
        "ORIGINATOR": ORIGINATOR,
        "MESSAGE_ID": f"{info.scenario_name}/{kind}/{info.scenario_hash[:12]}/{info.seed}",
    }


def _comments(info: RunInfo, what: str) -> list[str]:
    return [
        f"ops-replay {info.study} scenario {info.scenario_name} (sha256 "
        f"{info.scenario_hash[:16]}..., seed {info.seed}): {what}",
        f"EME2000 from the lift-off ECI frame ({info.sidereal_angle.upper()}-based, fixed at "
        "lift-off) by IAU-76 precession and IAU-80 nutation (4 terms): <= 2.4e-6 rad",
    ]


def _segment(info: RunInfo, t_utc, r, v, interp, covs, data_comments) -> OemSegment:
    return OemSegment(
        metadata={},
        comments=[],
        object_name=OBJECT_NAME,
        object_id=info.scenario_name,
        center_name="EARTH",
        ref_frame="EME2000",
        time_system="UTC",
        ref_frame_epoch_utc_ns=None,
        interpolation=interp[0],
        interpolation_degree=min(interp[1], len(t_utc) - 1),
        useable_start_utc_ns=None,
        useable_stop_utc_ns=None,
        start_utc_ns=int(t_utc[0]),
        stop_utc_ns=int(t_utc[-1]),
        epoch_utc_ns=np.asarray(t_utc, np.int64),
        r_m=r,
        v_m_s=v,
        a_m_s2=None,
        covariances=covs,
        line=0,
        data_comments=data_comments,
    )


def _split_times(p: CoastProducts) -> list[float]:
    times = _event_times(p)
    return [times[k] for k in ("ps4_ignition", "ps4_cutoff") if k in times]


def truth_oem(p: CoastProducts) -> Oem:
    info, tr = p.info, p.truth
    m, _, _ = _frame(info)
    ok = _finite_rows(tr.r_eci_m, tr.v_eci_m_s)
    t_s = tr.t_s[ok]
    r, v = tr.r_eci_m[ok] @ m.T, tr.v_eci_m_s[ok] @ m.T
    t_utc = _utc(info, t_s)
    segs = []
    for idx in _split(t_s, _split_times(p) if p.summary.burn is not None else []):
        note = [f"truth ({tr.model}), flight time {t_s[idx[0]]:.3f} .. {t_s[idx[-1]]:.3f} s"]
        segs.append(_segment(info, t_utc[idx], r[idx], v[idx], TRUTH_INTERPOLATION, [], note))
    return Oem("truth", "KVN", "3.0", _header(info, "truth"), _comments(info, "the truth"), segs)


def eci_state_covariance(cov_ecef: np.ndarray, t_s: np.ndarray, theta0: float, omega: float):
    """(M, 6, 6) covariance of (r_eci, v_eci) from that of (r_ecef, v_ecef Earth-relative):
    J P Jᵀ, J = [[Rᵀ, 0], [Rᵀ[ω×], Rᵀ]] (the Jacobian of frames.eci_from_ecef_state)."""
    rt = np.swapaxes(frames.rot3(theta0 + omega * np.asarray(t_s, float)), -1, -2)
    wx = np.array([[0.0, -omega, 0.0], [omega, 0.0, 0.0], [0.0, 0.0, 0.0]])
    j = np.zeros((len(t_s), 6, 6))
    j[:, :3, :3] = rt
    j[:, 3:, 3:] = rt
    j[:, 3:, :3] = rt @ wx
    return j @ cov_ecef @ np.swapaxes(j, -1, -2)


def estimate_oem(p: CoastProducts, e) -> Oem | None:
    info = p.info
    m, theta0, omega = _frame(info)
    ok = _finite_rows(e.r_ecef_m, e.v_ecef_m_s)
    if not ok.any():
        return None
    t = np.asarray(e.t_s, float)[ok]
    r_eci, v_eci = frames.eci_from_ecef_state(e.r_ecef_m[ok], e.v_ecef_m_s[ok], t, theta0, omega)
    r, v = r_eci @ m.T, v_eci @ m.T
    t_utc = _utc(info, t)
    cov = None
    if e.cov_ecef is not None:
        big_m = np.zeros((6, 6))
        big_m[:3, :3] = big_m[3:, 3:] = m
        cov = big_m @ eci_state_covariance(e.cov_ecef[ok], t, theta0, omega) @ big_m.T
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    segs = []
    for idx in _split(t, _split_times(p)):
        covs = []
        if cov is not None:
            covs = [
                OemCovariance(int(t_utc[k]), None, cov[k]) for k in idx if np.isfinite(cov[k]).all()
            ]
        note = [
            f"{e.filter} estimate from radar {e.station}, flight time {t[idx[0]]:.3f} .. "
            f"{t[idx[-1]]:.3f} s; covariance of position and inertial velocity at every state"
        ]
        segs.append(_segment(info, t_utc[idx], r[idx], v[idx], ESTIMATE_INTERPOLATION, covs, note))
    kind = f"{e.station}_{e.filter}"
    what = f"the {e.filter} filter's posterior over {e.station}'s pass"
    return Oem(kind, "KVN", "3.0", _header(info, kind), _comments(info, what), segs)


def event_opm(p: CoastProducts, kind: str, t_event_s: float) -> Opm:
    info, tr = p.info, p.truth
    m, _, _ = _frame(info)
    k = _event_sample(p, t_event_s)
    r, v = m @ tr.r_eci_m[k], m @ tr.v_eci_m_s[k]
    t = float(tr.t_s[k])
    epoch = int(_utc(info, [t])[0])
    when = (
        f"{kind} at flight time {t_event_s:.3f} s"
        if abs(t - t_event_s) < 1e-6
        else f"{kind} at {t_event_s:.3f} s: the first truth sample after it, at {t:.3f} s"
    )
    kep = None
    if info.mu_m3_s2:
        with np.errstate(all="ignore"):  # a degenerate state gets no elements, not a warning
            el = elements_from_state(r, v, info.mu_m3_s2)
        values = (el.a_m, el.e, el.i_rad, el.raan_rad, el.argp_rad, el.nu_rad)
        if 0.0 <= el.e < 1.0 and all(math.isfinite(x) for x in values):
            kep = {
                "SEMI_MAJOR_AXIS": el.a_m,
                "ECCENTRICITY": el.e,
                "INCLINATION": el.i_rad,
                "RA_OF_ASC_NODE": el.raan_rad,
                "ARG_OF_PERICENTER": el.argp_rad,
                "TRUE_ANOMALY": el.nu_rad,
                "GM": info.mu_m3_s2,
            }
    return Opm(
        source=kind,
        encoding="KVN",
        version="3.0",
        header=_header(info, kind),
        metadata={},
        comments=_comments(info, f"the truth's state at {when}"),
        object_name=OBJECT_NAME,
        object_id=info.scenario_name,
        center_name="EARTH",
        ref_frame="EME2000",
        time_system="UTC",
        epoch_utc_ns=epoch,
        r_m=r,
        v_m_s=v,
        keplerian=kep,
        spacecraft={},
        covariance=None,
        cov_ref_frame=None,
        maneuvers=[],
        user_defined={},
        data_comments={"keplerianElements": ["osculating, in EME2000, with the scenario's GM"]}
        if kep
        else {},
    )


def write_orbit_products(products: CoastProducts, table_dir: Path) -> dict[str, str]:
    """Write the OEM/OPM files of one coast run or replay under ``table_dir`` (each atomically;
    a symlink at a path is refused); returns ``{kind: path}`` (absolute paths as str), the
    kinds and relative names of :func:`orbit_product_names`."""
    table_dir = Path(table_dir)
    names = orbit_product_names(products)
    texts: dict[str, str] = {}
    if "truth" in names:
        texts["truth"] = format_oem(truth_oem(products))
    for e in _estimates(products):
        kind = f"{_safe(e.station)}_{_safe(e.filter)}"
        if kind in names:
            oem = estimate_oem(products, e)
            if oem is not None:
                texts[kind] = format_oem(oem)
    for kind, t in _event_times(products).items():
        if kind in names:
            texts[kind] = format_opm(event_opm(products, kind, t))
    written = {}
    try:
        for kind, rel in names.items():
            path = table_dir / rel
            output_folder(path.parent)
            write_text(path, texts[kind])
            written[kind] = str(path)
    except OSError as err:
        raise OutputError(
            f"{table_dir}: cannot write the orbit products: {err.strerror or err}"
        ) from err
    return written


# ------------------------------------------------------------------------------------ reading


def _segment_frame(oem: Oem, s: OemSegment) -> str:
    if s.center_name.strip().upper() != "EARTH":
        raise ccsds_error(
            oem.source,
            s.line,
            "CENTER_NAME",
            f"{s.center_name!r}: a reference trajectory must be centred on EARTH",
        )
    frame = s.ref_frame.strip().upper()
    if frame in EME2000_FRAMES:
        return "eme2000"
    if frame in ECEF_FRAMES:
        return "ecef"
    raise ccsds_error(
        oem.source,
        s.line,
        "REF_FRAME",
        f"{s.ref_frame!r}: a reference trajectory must be in "
        f"{', '.join(sorted(EME2000_FRAMES))} (read as EME2000) or in an Earth-fixed frame "
        f"({', '.join(sorted(ECEF_FRAMES))})",
    )


def _resample(oem: Oem, s: OemSegment, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The segment's states at UTC instants ``t_ns`` inside it, by its INTERPOLATION."""
    t_nodes = np.asarray(s.epoch_utc_ns, np.int64)
    r, v = s.r_m, s.v_m_s
    keep = np.ones(len(t_nodes), bool)
    same = np.flatnonzero(np.diff(t_nodes) == 0)
    for k in same:
        if not (np.array_equal(r[k], r[k + 1]) and np.array_equal(v[k], v[k + 1])):
            raise ccsds_error(
                oem.source,
                s.line,
                "EPOCH",
                "two different states at one epoch in a segment: cannot interpolate",
            )
        keep[k + 1] = False
    t_nodes, r, v = t_nodes[keep], r[keep], v[keep]
    ref = int(t_nodes[0])
    x_nodes = (t_nodes - ref) / NS
    x = (t_ns - ref) / NS
    method = (s.interpolation or "HERMITE").upper()
    degree = s.interpolation_degree if s.interpolation_degree is not None else 1
    if method == "LINEAR":
        degree = 1
    n = max(1, min(degree + 1, len(t_nodes)))
    if n == 1:
        hit = np.isin(t_ns, t_nodes)
        if not hit.all():
            raise ccsds_error(
                oem.source,
                s.line,
                "EPHEMERIS",
                "one state in the segment: nothing to interpolate between",
            )
        k = np.searchsorted(t_nodes, t_ns)
        return r[k], v[k]
    if method == "HERMITE":
        return interpolation.hermite(x_nodes, r, v, x, n)
    return interpolation.lagrange(x_nodes, r, x, n), interpolation.lagrange(x_nodes, v, x, n)


def reference_states_ecef(
    oem: Oem, liftoff_utc_ns: int, sidereal_angle: str, omega_rad_s: float, t_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """An OEM resampled onto flight times ``t_s`` (s after lift-off at ``liftoff_utc_ns``) and
    put in this project's ECEF (position, Earth-relative velocity): (N, 3) each.

    Each time is taken from the segment that covers it (its USEABLE span when given, else
    START..STOP; the later segment at a shared end), interpolated as the segment says
    (:mod:`ops_replay.core.interpolation`: HERMITE from positions and velocities, LAGRANGE and
    LINEAR per component, on INTERPOLATION_DEGREE + 1 nodes; HERMITE on 2 nodes when the OEM
    names none). EME2000/J2000 (and GCRF/ICRF, the frame bias neglected) go to the lift-off ECI
    frame by Mᵀ (:func:`eme2000_from_liftoff_eci_matrix`) and on to ECEF = R3(θ₀ + ω t) with
    θ₀ the ``sidereal_angle`` (GMST or GAST, UT1 = UTC) at lift-off; an ITRF-type frame is this
    ECEF already. Another tool's EME2000 OEM made with real Earth orientation differs from
    this ECEF by UT1 − UTC (×465 m/s at the equator) and polar motion (≤ 15 m).

    Raises a :class:`~ops_replay.ccsds.common.CcsdsError` naming the file (and the segment's
    line and keyword) for a centre other than EARTH, a frame not listed above, or flight times
    the OEM does not cover."""
    t_s = np.atleast_1d(np.asarray(t_s, float))
    t_ns = timescales.utc_ns_from_flight_time(liftoff_utc_ns, t_s)
    kinds = [_segment_frame(oem, s) for s in oem.segments]
    r_out = np.full((len(t_s), 3), np.nan)
    v_out = np.full((len(t_s), 3), np.nan)
    todo = np.ones(len(t_s), bool)
    for s, kind in reversed(list(zip(oem.segments, kinds, strict=True))):
        lo = s.useable_start_utc_ns if s.useable_start_utc_ns is not None else s.start_utc_ns
        hi = s.useable_stop_utc_ns if s.useable_stop_utc_ns is not None else s.stop_utc_ns
        lo, hi = max(lo, int(s.epoch_utc_ns[0])), min(hi, int(s.epoch_utc_ns[-1]))
        sel = todo & (t_ns >= lo) & (t_ns <= hi)
        if not sel.any():
            continue
        r, v = _resample(oem, s, t_ns[sel])
        if kind == "eme2000":
            m = eme2000_from_liftoff_eci_matrix(liftoff_utc_ns, sidereal_angle)
            theta0 = timescales.sidereal_angle_rad(liftoff_utc_ns, sidereal_angle)
            r, v = frames.ecef_from_eci_state(r @ m, v @ m, t_s[sel], theta0, omega_rad_s)
        r_out[sel], v_out[sel] = r, v
        todo &= ~sel
    if todo.any():
        k = np.flatnonzero(todo)
        spans = ", ".join(
            f"{_iso(int(s.epoch_utc_ns[0]))} .. {_iso(int(s.epoch_utc_ns[-1]))}"
            for s in oem.segments
        )
        raise ccsds_error(
            oem.source,
            None,
            None,
            f"does not cover flight times {t_s[k[0]]:.3f} .. "
            f"{t_s[k[-1]]:.3f} s ({len(k)} of {len(t_s)} samples; lift-off "
            f"{_iso(liftoff_utc_ns)}); its states span {spans} UTC",
        )
    return r_out, v_out


def _iso(utc_ns: int) -> str:
    from ..ccsds.common import format_epoch

    return format_epoch(utc_ns, 3)

"""A CCSDS TDM through the same processing as a capture (issue #13 §3).

``replay FILE.tdm --scenario S`` turns the TDM's observations into the radar streams of a
:class:`~ops_replay.products.capture.Capture` and hands it to the very function that replays an
MCAP capture; ``export-tdm CAPTURE.mcap --out FILE.tdm`` goes the other way.

How observations become radar streams — the measurement model's settings, stated per
participant in the scenario's ``[tdm]`` table
(:class:`~ops_replay.scenario.pslv_coast.TdmSettings`), never guessed (CCSDS 503.0-B-2
leaves them to the interface agreement):

- participants are matched to the scenario's radar stations by id (or the name a station's
  ``participant`` gives); the station is the path's receiver (the last participant of
  ``PATH``: 1,2,1 two-way, 2,1 one-way); any participant matching no station is an error
  naming it;
- ``RANGE`` (m after the reader: km ×1000; s × c, 503.0-B-2 §3.3.3.28 RANGE_UNITS; RU refused:
  range units need the ranging code's frequency integration, §3.5.2.7) is the slant range
  when the station's ``range_is`` is "one_way", half of it when "round_trip"; a
  ``RANGE_MODULUS`` is resolved by the station's ``modulus`` setting, against a prediction (the
  ``--reference`` trajectory if given, else the scenario's nominal one) and, for "continuity",
  against the previous resolved value — a wrap never shows as a jump;
- ``ANGLE_1``/``ANGLE_2`` with ``ANGLE_TYPE = AZEL`` are azimuth and elevation (other angle
  types are refused: the filters measure az/el);
- ``CORRECTION_RANGE``/``_ANGLE_1``/``_ANGLE_2`` with ``CORRECTIONS_APPLIED = NO`` are added
  (503.0-B-2 §3.3.3.35–.37: the correction "should be added"); other corrections and every
  keyword the filters do not use (Doppler, frequencies, …) are kept by the reader and counted
  in the summary's ``tdm`` section;
- a sample is one epoch with a range and both angles; an epoch missing one of them is lost
  (reason ``incomplete``) and named, like a capture's losses; ``DATA_QUALITY = DEGRADED`` marks
  the samples degraded (quality 1), as the radar's own flag does;
- the measurement σ are the scenario's (a TDM carries none);
- time tags: the simulation's measurements are instantaneous geometric values at their time
  tag; a TDM's ``TIMETAG_REF`` is kept in the summary, and the effect of the light time the
  model leaves out is stated per station in the summary's ``light_time`` section.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..ccsds.common import ccsds_error, format_epoch
from ..core.constants import C_M_S
from ..errors import ScenarioError
from ..products.capture import (
    Capture,
    CaptureMeta,
    Damage,
    Lost,
    NavStream,
    RadarStream,
    TruthStream,
)
from ..scenario import Scenario

RADAR_KEYWORDS = ("RANGE", "ANGLE_1", "ANGLE_2")
DEGRADED = 1  # RadarStream.quality of a sample from a DATA_QUALITY = DEGRADED segment


@dataclass
class _Station:
    t_ns: list[np.ndarray] = field(default_factory=list)
    kind: list[np.ndarray] = field(default_factory=list)  # 0 range, 1 az, 2 el
    value: list[np.ndarray] = field(default_factory=list)
    quality: list[np.ndarray] = field(default_factory=list)
    modulus_m: float | None = None
    modulus_by: str = "continuity"
    line: int = 0


def _participant_map(sc: Scenario) -> dict[str, str]:
    """TDM participant name → radar station id."""
    settings = sc.tdm
    out = {}
    for sid in sc.tracking.radars:
        name = settings.of(sid)["participant"] if settings is not None else sid
        out[name] = sid
    return out


def _receiver(tdm_path, seg, stations: dict[str, str], sc: Scenario) -> tuple[str, bool]:
    """The station that received a segment's observations, and whether the path is two-way."""
    path = seg.path
    if path is None:
        kw = "PATH_1" if seg.path_1 is not None else "PATH"
        raise ccsds_error(
            tdm_path,
            seg.line,
            kw,
            "expected PATH (one radar's own one- or two-way path, e.g. 1,2,1) to make radar "
            "streams (got " + ("PATH_1/PATH_2" if seg.path_1 is not None else "none") + ")",
        )
    two_way = len(path) == 3 and path[0] == path[-1] and path[1] != path[0]
    one_way = len(path) == 2 and path[0] != path[1]
    if not (two_way or one_way):
        raise ccsds_error(
            tdm_path,
            seg.line,
            "PATH",
            f"expected a one-way (2,1) or two-way (1,2,1) path of a radar (got "
            f"{','.join(map(str, path))})",
        )
    rx = path[-1]
    name = seg.participants.get(rx)
    if name is None:
        raise ccsds_error(
            tdm_path, seg.line, "PATH", f"names participant {rx}, which no PARTICIPANT_{rx} gives"
        )
    if name not in stations:
        known = ", ".join(sorted(stations)) or "(none)"
        raise ccsds_error(
            tdm_path,
            seg.line,
            f"PARTICIPANT_{rx}",
            f"{name!r} matches no radar station of scenario {sc.path.name} (its radars: {known}; "
            "map a name with [tdm.stations.<ID>] participant = ...)",
        )
    return stations[name], two_way


def _range_scale(tdm_path, seg, sc: Scenario, station: str, two_way: bool, unit: str) -> float:
    """The factor that turns the segment's RANGE values (SI as read) into slant range in m."""
    if unit == "RU":
        raise ccsds_error(
            tdm_path,
            seg.line,
            "RANGE_UNITS",
            "RU (range units) cannot become a slant range here: expected km or s (range units "
            "need the ranging code's transmit-frequency integration, CCSDS 503.0-B-2 §3.5.2.7)",
        )
    scale = C_M_S if unit == "s" else 1.0
    range_is = sc.tdm.of(station)["range_is"] if sc.tdm is not None else None
    if two_way:
        if range_is is None:
            raise ScenarioError(
                f"{sc.path}: tdm.range_is: expected 'one_way' (RANGE is the slant range) or "
                f"'round_trip' (RANGE is the round trip) for the two-way RANGE of {station} in "
                f"{tdm_path} (CCSDS 503.0-B-2 leaves it to the interface agreement)"
            )
        return scale * (0.5 if range_is == "round_trip" else 1.0)
    if range_is == "round_trip":
        raise ScenarioError(
            f"{sc.path}: tdm.stations.{station}.range_is: 'round_trip' given, but {tdm_path} "
            f"line {seg.line} has a one-way PATH for {station}: expected 'one_way' or none"
        )
    return scale


def _corrections(seg, tdm_path) -> tuple[dict[str, float], list[str]]:
    """Corrections to add to RANGE/ANGLE_1/ANGLE_2 (SI as read) and what was done with each."""
    add, notes = {}, []
    for key, value in seg.corrections.items():
        target = key.removeprefix("CORRECTION_")
        if seg.corrections_applied:
            notes.append(f"{key} already applied (CORRECTIONS_APPLIED = YES)")
        elif target in RADAR_KEYWORDS:
            add[target] = value
            notes.append(f"{key} = {value:g} added (CORRECTIONS_APPLIED = NO)")
        else:
            notes.append(f"{key} = {value:g} not applied: no radar stream uses {target}")
    return add, notes


@dataclass(frozen=True)
class TdmIntake:
    """What a TDM gave: the capture the pipeline replays and the ``tdm`` summary section."""

    capture: Capture
    summary: dict


def capture_from_tdm(
    sc: Scenario,
    tdm,
    tdm_path: Path,
    prediction_range_m,
    *,
    truth: TruthStream | None = None,
    nav: list[NavStream] | None = None,
) -> TdmIntake:
    """The radar streams of ``tdm`` as a capture of scenario ``sc``.

    ``prediction_range_m(station, t_s) -> range`` predicts the slant range (for a modulus);
    ``truth`` (from ``--reference``) and ``nav`` (telemetry as OEM) are passed through.
    """
    if sc.tracking is None:
        raise ScenarioError(f"{sc.path}: tracking: expected a [tracking] table to replay a TDM")
    stations = _participant_map(sc)
    liftoff = sc.epoch.liftoff_utc_ns
    acc: dict[str, _Station] = {}
    unused: dict[str, int] = {}
    notes: list[str] = []
    timetags: set[str] = set()
    for seg in tdm.segments:
        obs = seg.observations
        if obs.keyword.size == 0:
            continue
        radar = np.isin(obs.keyword, RADAR_KEYWORDS)
        for kw, n in zip(*np.unique(obs.keyword[~radar], return_counts=True), strict=True):
            unused[str(kw)] = unused.get(str(kw), 0) + int(n)
        if not radar.any():
            continue
        station, two_way = _receiver(tdm_path, seg, stations, sc)
        angle_type = seg.metadata.get("ANGLE_TYPE")
        if np.isin(obs.keyword[radar], ("ANGLE_1", "ANGLE_2")).any() and angle_type != "AZEL":
            raise ccsds_error(
                tdm_path,
                seg.line,
                "ANGLE_TYPE",
                f"expected AZEL for the radar's azimuth and elevation (got {angle_type})",
            )
        timetags.add(seg.metadata.get("TIMETAG_REF", "RECEIVE"))
        add, cnotes = _corrections(seg, tdm_path)
        notes += [f"{station} (line {seg.line}): {n}" for n in cnotes]
        st = acc.setdefault(station, _Station(line=seg.line))
        kw = obs.keyword[radar]
        kind = np.select([kw == "RANGE", kw == "ANGLE_1"], [0, 1], 2)
        value = obs.value[radar].astype(np.float64).copy()
        if (kind == 0).any():
            units = set(obs.unit[radar][kind == 0].tolist())
            unit = units.pop() if len(units) == 1 else "m"
            scale = _range_scale(tdm_path, seg, sc, station, two_way, unit)
            value[kind == 0] = (value[kind == 0] + add.get("RANGE", 0.0)) * scale
            if seg.range_modulus is not None:
                mod = float(seg.range_modulus) * scale
                if st.modulus_m is not None and st.modulus_m != mod:
                    raise ccsds_error(
                        tdm_path,
                        seg.line,
                        "RANGE_MODULUS",
                        f"{mod:g} m differs from {station}'s earlier segment ({st.modulus_m:g} m)",
                    )
                st.modulus_m = mod
                st.modulus_by = sc.tdm.of(station)["modulus"] if sc.tdm else "continuity"
        value[kind == 1] += add.get("ANGLE_1", 0.0)
        value[kind == 2] += add.get("ANGLE_2", 0.0)
        degraded = seg.metadata.get("DATA_QUALITY", "").upper() == "DEGRADED"
        st.t_ns.append(obs.epoch_utc_ns[radar])
        st.kind.append(kind)
        st.value.append(value)
        st.quality.append(np.full(kind.size, DEGRADED if degraded else 0, np.int8))
    radars, lost = [], []
    used = {}
    for station, st in acc.items():
        rs, station_lost = _stream(sc, tdm_path, station, st, liftoff, prediction_range_m)
        lost += station_lost
        if rs is not None:
            radars.append(rs)
            used[station] = int(rs.t_s.size)
    if not radars:
        raise ccsds_error(
            tdm_path,
            None,
            None,
            "no radar sample (an epoch with RANGE, ANGLE_1 and ANGLE_2 of a scenario radar) to "
            "replay",
        )
    meta = CaptureMeta(
        scenario_name=sc.name,
        scenario_sha256=sc.sha256,
        seed=sc.seed,
        liftoff_utc_ns=liftoff,
        simulated=False,
    )
    capture = Capture(
        meta=meta,
        radars=radars,
        nav=list(nav or []),
        status=[],
        events=[],
        truth=truth,
        damage=Damage(lost=lost, messages_recovered=int(sum(used.values()))),
    )
    summary = {
        "source": str(tdm_path),
        "encoding": tdm.encoding,
        "version": tdm.version,
        "segments": len(tdm.segments),
        "samples_used": used,
        "kept_not_used": dict(sorted(unused.items())),
        "timetag_ref": sorted(timetags),
        "notes": notes,
        "range_is": {s: (sc.tdm.of(s)["range_is"] if sc.tdm else None) for s in acc},
    }
    return TdmIntake(capture, summary)


def _stream(sc, tdm_path, station, st: _Station, liftoff: int, prediction_range_m):
    t_ns = np.concatenate(st.t_ns)
    kind = np.concatenate(st.kind)
    value = np.concatenate(st.value)
    quality = np.concatenate(st.quality)
    # One value per (epoch, kind): a second one is an error, not a silent choice.
    key = np.stack([t_ns, kind.astype(np.int64)], -1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    t_ns, kind, value, quality = t_ns[order], kind[order], value[order], quality[order]
    dup = (np.diff(t_ns) == 0) & (np.diff(kind) == 0)
    if dup.any():
        i = int(np.flatnonzero(dup)[0]) + 1
        name = RADAR_KEYWORDS[int(kind[i])]
        raise ccsds_error(
            tdm_path,
            st.line,
            name,
            f"{station} has two {name} values at one epoch ({(t_ns[i] - liftoff) / 1e9:.3f} s "
            "after lift-off): expected one",
        )
    epochs, inverse = np.unique(t_ns, return_inverse=True)
    z = np.full((epochs.size, 3), np.nan)
    z[inverse, kind] = value
    q = np.zeros(epochs.size, np.int8)
    np.maximum.at(q, inverse, quality)
    complete = np.isfinite(z).all(axis=1)
    t_s = (epochs - liftoff) / 1e9
    lost = []
    if (~complete).any():
        bad = t_s[~complete]
        lost.append(
            Lost(
                f"/radar/{station}/measurement",
                "incomplete",
                int(bad.size),
                float(bad.min()),
                float(bad.max()),
            )
        )
    t_s, z, q = t_s[complete], z[complete], q[complete]
    if t_s.size == 0:
        return None, lost
    if st.modulus_m is not None:
        z[:, 0] = resolve_modulus(
            z[:, 0], st.modulus_m, prediction_range_m(station, t_s), st.modulus_by
        )
    radar = sc.tracking.radar(station)
    m = t_s.size
    return (
        RadarStream(
            station=station,
            t_s=t_s,
            range_m=z[:, 0],
            az_rad=np.mod(z[:, 1], 2.0 * np.pi),
            el_rad=z[:, 2],
            sigma_range_m=np.full(m, radar["sigma_range_m"]),
            sigma_az_rad=np.full(m, radar["sigma_az_rad"]),
            sigma_el_rad=np.full(m, radar["sigma_el_rad"]),
            quality=q,
        ),
        lost,
    )


def resolve_modulus(
    range_mod_m: np.ndarray, modulus_m: float, predicted_m: np.ndarray, by: str
) -> np.ndarray:
    """Ranges known modulo ``modulus_m`` (values in [0, M)) → slant ranges.

    ρ = ρ_mod + n M with n the integer that puts ρ nearest the prediction ("prediction"), or —
    "continuity" — n from the prediction for the first sample and, for each later one, the n
    that puts it nearest its predecessor (the unwrapping of a phase: a wrap never shows as a
    jump of M; valid while the range changes by less than M/2 between samples)."""
    rho = np.asarray(range_mod_m, dtype=np.float64)
    if by == "prediction":
        n = np.rint((predicted_m - rho) / modulus_m)
        return rho + n * modulus_m
    n0 = np.rint((predicted_m[0] - rho[0]) / modulus_m)
    step = np.diff(rho)
    wraps = -np.rint(step / modulus_m)  # +1 where ρ_mod fell through 0 (the range grew past M)
    n = n0 + np.concatenate([[0.0], np.cumsum(wraps)])
    return rho + n * modulus_m


def is_tdm(path: Path) -> bool:
    """A TDM (KVN or XML) rather than an MCAP capture, from the file's first bytes."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    if head.startswith(b"\x89MCAP"):
        return False
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    return text.startswith(b"CCSDS_TDM_VERS") or (text.startswith(b"<") and b"<tdm" in head)


def _oem_nodes_ecef(sc: Scenario, oem_path: Path):
    """An OEM's own states (no interpolation) in the project's ECEF: flight times, r, v."""
    from ..ccsds.odm import read_oem
    from ..core import frames
    from ..sinks.ccsds_orbits import eme2000_from_liftoff_eci_matrix
    from .flight import liftoff_frame

    fr = liftoff_frame(sc)
    oem = read_oem(oem_path)
    m = eme2000_from_liftoff_eci_matrix(fr.liftoff_utc_ns, sc.epoch.sidereal_angle)
    t, r, v = [], [], []
    for seg in oem.segments:
        if seg.ref_frame != "EME2000" or seg.center_name != "EARTH":
            raise ccsds_error(
                oem_path,
                seg.line,
                "REF_FRAME",
                f"expected EME2000 about EARTH for navigation telemetry (got {seg.ref_frame} "
                f"about {seg.center_name})",
            )
        t.append((seg.epoch_utc_ns - fr.liftoff_utc_ns) / 1e9)
        r.append(seg.r_m @ m)  # row vectors: r_eci = Mᵀ r_eme2000
        v.append(seg.v_m_s @ m)
    t_s, r_eci, v_eci = np.concatenate(t), np.concatenate(r), np.concatenate(v)
    if np.any(np.diff(t_s) <= 0):
        raise ccsds_error(oem_path, None, "EPOCH", "states not in increasing time order")
    r_ecef, v_ecef = frames.ecef_from_eci_state(
        r_eci, v_eci, t_s, fr.theta0_rad, fr.earth.omega_rad_s
    )
    return t_s, r_ecef, v_ecef


def reference_truth(sc: Scenario, oem_path: Path) -> TruthStream:
    """``--reference FILE.oem``: the trajectory the errors are taken against, on the scenario's
    tracking grid (the OEM must cover it: the reader's interpolation says so otherwise)."""
    from ..ccsds.odm import read_oem
    from ..sinks.ccsds_orbits import reference_states_ecef
    from .flight import liftoff_frame

    fr = liftoff_frame(sc)
    r, v = reference_states_ecef(
        read_oem(oem_path), fr.liftoff_utc_ns, sc.epoch.sidereal_angle, fr.earth.omega_rad_s, fr.t_s
    )
    return TruthStream(fr.t_s.copy(), np.asarray(r), np.asarray(v))


def nav_from_oem(sc: Scenario, chain: str, oem_path: Path) -> NavStream:
    """``--nav CHAIN=FILE.oem``: a navigation chain's telemetered states (an OEM, as
    ``export-tdm --nav`` writes them) — what a TDM replay extrapolates and points from."""
    if chain not in sc.extrapolation.chains:
        raise ScenarioError(
            f"--nav {chain}=…: expected a navigation chain of {sc.path.name} "
            f"({', '.join(c for c in sc.extrapolation.chains if c != 'truth_start')})"
        )
    t, r, v = _oem_nodes_ecef(sc, oem_path)
    return NavStream(chain, t, r, v, np.full(t.size, "", dtype=object).astype(str))


def prediction(sc: Scenario, truth: TruthStream | None):
    """Predicted slant range per station (m) at flight times: along the reference trajectory
    when there is one, else along the scenario's nominal trajectory."""
    from .flight import liftoff_frame, nominal_trajectory, station_geometry, trajectory_from_ecef

    fr = liftoff_frame(sc)
    if truth is not None:
        traj = trajectory_from_ecef(fr, truth.t_s, truth.r_ecef_m, truth.v_ecef_m_s, "reference")
    else:
        traj, _ = nominal_trajectory(sc, fr)
    looks = {lk.station: lk for lk in station_geometry(sc, fr, traj).looks}

    def predict(station: str, t_s: np.ndarray) -> np.ndarray:
        lk = looks[station]
        return np.interp(t_s, lk.t_s, lk.range_m)

    return predict


def load_tdm_capture(
    tdm_path: Path,
    scenario_path: Path | None,
    reference: Path | None = None,
    nav: dict[str, Path] | None = None,
) -> tuple[Scenario, Capture, dict]:
    """``replay FILE.tdm``: the scenario, the capture made of the TDM, and its summary part."""
    from ..ccsds.tdm import read_tdm
    from ..scenario import load_scenario
    from ..studies import accepting
    from . import study_of

    if scenario_path is None:
        raise ScenarioError(
            f"{tdm_path}: a TDM names no scenario: pass --scenario FILE (its stations, "
            "filters and [tdm] settings)"
        )
    sc = load_scenario(scenario_path)
    if not study_of(sc).accepts("replay"):
        replayable = ", ".join(repr(name) for name in accepting("replay"))
        raise ScenarioError(
            f"{scenario_path}: study: expected {replayable} to replay tracking data "
            f"(got {sc.study!r})"
        )
    tdm = read_tdm(tdm_path)
    truth = reference_truth(sc, reference) if reference is not None else None
    streams = [nav_from_oem(sc, c, p) for c, p in (nav or {}).items()]
    intake = capture_from_tdm(sc, tdm, tdm_path, prediction(sc, truth), truth=truth, nav=streams)
    summary = dict(intake.summary)
    summary["reference"] = str(reference) if reference is not None else None
    summary["nav"] = {c: str(p) for c, p in (nav or {}).items()}
    return sc, intake.capture, summary


TDM_DIGITS = {"RANGE": 9, "ANGLE_1": 10, "ANGLE_2": 10}
"""Decimal places ``export-tdm`` writes: RANGE in km to 1e-9 km (1 µm), angles in degrees to
1e-10° (1.7e-12 rad); epochs to 1 ns. Far below the radars' 10 m and 1 mrad, so the replay of
the TDM gives the filter figures of the capture's replay (tests/acceptance/test_tdm_replay.py
states the agreement measured)."""


def _now() -> str:
    """CREATION_DATE: the moment the message is made, UTC (502.0-B-3 / 503.0-B-2 header)."""
    import datetime as dt

    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%S")


def tdm_of_capture(sc: Scenario, capture, vehicle: str) -> tuple[object, dict[str, int]]:
    """The radar streams of a capture as a TDM (CCSDS 503.0-B-2): one segment per station and
    run of equal quality (``DATA_QUALITY`` RAW, or DEGRADED where the radar flagged it), two-way
    path 1,2,1, RANGE in km (the slant range, half the round trip: the scenario's
    ``tdm.range_is = "one_way"``), ANGLE_TYPE AZEL in degrees. Samples the radar flagged invalid
    (quality 2, a dropout) are not tracking data and are left out (counted per station)."""
    from ..ccsds.tdm import Tdm, TdmObservations, make_segment

    liftoff = capture.meta.liftoff_utc_ns
    segments, invalid = [], {}
    participants = {v: k for k, v in _participant_map(sc).items()} if sc.tracking else {}
    for rs in capture.radars:
        keep = rs.quality < 2
        invalid[rs.station] = int((~keep).sum())
        if not keep.any():
            continue
        t_ns = liftoff + np.rint(rs.t_s * 1e9).astype(np.int64)
        q = rs.quality
        idx = np.flatnonzero(keep)
        # runs of equal quality among the kept samples
        cuts = np.flatnonzero(np.diff(q[idx]) != 0) + 1
        for run in np.split(idx, cuts):
            n = run.size
            epochs = np.repeat(t_ns[run], 3)
            keyword = np.tile(np.array(RADAR_KEYWORDS), n)
            value = np.stack([rs.range_m[run], rs.az_rad[run], rs.el_rad[run]], -1).ravel()
            unit = np.tile(np.array(["m", "rad", "rad"]), n)
            degraded = bool(q[run[0]] == DEGRADED)
            metadata = {
                "TRACK_ID": f"{rs.station}",
                "DATA_TYPES": "RANGE,ANGLE_1,ANGLE_2",
                "TIME_SYSTEM": "UTC",
                "START_TIME": format_epoch(int(t_ns[run[0]])),
                "STOP_TIME": format_epoch(int(t_ns[run[-1]])),
                "PARTICIPANT_1": participants.get(rs.station, rs.station),
                "PARTICIPANT_2": vehicle,
                "MODE": "SEQUENTIAL",
                "PATH": "1,2,1",
                "TIMETAG_REF": "RECEIVE",
                "RANGE_UNITS": "km",
                "ANGLE_TYPE": "AZEL",
                "DATA_QUALITY": "DEGRADED" if degraded else "RAW",
            }
            segments.append(
                make_segment(
                    metadata,
                    TdmObservations(
                        keyword=keyword,
                        epoch_utc_ns=epochs,
                        value=value,
                        unit=unit,
                        line=np.zeros(epochs.size, np.int32),
                    ),
                    comments=[
                        f"ops-replay export of {rs.station}'s radar stream, scenario {sc.name}",
                        "RANGE is the one-way slant range (half the round trip); the values "
                        "are instantaneous geometric measurements at the time tag (no "
                        "light-time delay is modelled)",
                        f"1-sigma: range {rs.sigma_range_m[0]:g} m, azimuth "
                        f"{rs.sigma_az_rad[0] * 1e3:g} mrad, elevation "
                        f"{rs.sigma_el_rad[0] * 1e3:g} mrad",
                    ],
                )
            )
    tdm = Tdm(
        source="<export>",
        encoding="KVN",
        version="2.0",
        header={
            "CREATION_DATE": _now(),
            "ORIGINATOR": "ops-replay",
            "MESSAGE_ID": f"{sc.name}-{capture.meta.scenario_sha256[:12]}",
        },
        comments=[f"radar streams of a capture of scenario {sc.name}, seed {capture.meta.seed}"],
        segments=segments,
    )
    return tdm, invalid


NAV_GAP_S = 0.75
"""Telemetry frames further apart than this (2 Hz frames: 0.5 s) start a new OEM segment: an
OEM segment is one continuous ephemeris (502.0-B-3 §5.2.1), and a telemetry gap is not one."""


def nav_oem(sc: Scenario, capture, nav: NavStream):
    """One navigation chain's telemetered states as an OEM in EME2000 (UTC), one segment per
    continuous stretch of frames: ECEF (Earth-relative velocity) → the lift-off ECI frame
    (ops_replay.core.frames) → EME2000 (ops_replay.sinks.ccsds_orbits)."""
    from ..ccsds.odm import Oem, OemSegment
    from ..core import frames
    from ..sinks.ccsds_orbits import eme2000_from_liftoff_eci_matrix
    from .flight import liftoff_frame

    fr = liftoff_frame(sc)
    m = eme2000_from_liftoff_eci_matrix(fr.liftoff_utc_ns, sc.epoch.sidereal_angle)
    r_eci, v_eci = frames.eci_from_ecef_state(
        nav.r_ecef_m, nav.v_ecef_m_s, nav.t_s, fr.theta0_rad, fr.earth.omega_rad_s
    )
    r, v = r_eci @ m.T, v_eci @ m.T
    t_ns = capture.meta.liftoff_utc_ns + np.rint(nav.t_s * 1e9).astype(np.int64)
    cuts = np.flatnonzero(np.diff(nav.t_s) > NAV_GAP_S) + 1
    segments = []
    for part in np.split(np.arange(nav.t_s.size), cuts):
        if part.size == 0:
            continue
        start, stop = int(t_ns[part[0]]), int(t_ns[part[-1]])
        segments.append(
            OemSegment(
                metadata={
                    "OBJECT_NAME": sc.name.upper(),
                    "OBJECT_ID": f"{sc.name.upper()}-{nav.chain.upper()}",
                    "CENTER_NAME": "EARTH",
                    "REF_FRAME": "EME2000",
                    "TIME_SYSTEM": "UTC",
                    "START_TIME": format_epoch(start),
                    "STOP_TIME": format_epoch(stop),
                },
                comments=[
                    f"navigation chain {nav.chain}: telemetered states of a capture of "
                    f"scenario {sc.name} (ops-replay export-tdm --nav)"
                ],
                object_name=sc.name.upper(),
                object_id=f"{sc.name.upper()}-{nav.chain.upper()}",
                center_name="EARTH",
                ref_frame="EME2000",
                time_system="UTC",
                ref_frame_epoch_utc_ns=None,
                interpolation=None,
                interpolation_degree=None,
                useable_start_utc_ns=None,
                useable_stop_utc_ns=None,
                start_utc_ns=start,
                stop_utc_ns=stop,
                epoch_utc_ns=t_ns[part],
                r_m=r[part],
                v_m_s=v[part],
                a_m_s2=None,
                covariances=[],
                line=0,
            )
        )
    return Oem(
        source="<export>",
        encoding="KVN",
        version="3.0",
        header={"CREATION_DATE": _now(), "ORIGINATOR": "ops-replay"},
        comments=[],
        segments=segments,
    )


def execute_export_tdm(
    capture_path: Path,
    out_path: Path,
    scenario_path: Path | None = None,
    *,
    encoding: str = "KVN",
    nav: bool = False,
    quiet: bool = False,
) -> int:
    """``export-tdm CAPTURE.mcap --out FILE.tdm``: exit 0, or 3 when the capture was damaged
    (what was read is exported, and the losses are named)."""
    import sys

    from ..ccsds.tdm import format_tdm
    from ..errors import OutputError
    from ..sinks.atomic import write_text
    from ..sinks.mcap_read import read_capture
    from .replay import EXIT_DAMAGED, loss_lines, scenario_for

    capture = read_capture(Path(capture_path))
    sc = scenario_for(capture, scenario_path)
    if capture.damage.damaged:
        for line in loss_lines(capture.damage):
            print(line, file=sys.stderr)
    tdm, invalid = tdm_of_capture(sc, capture, vehicle=sc.name.upper())
    if not tdm.segments:
        raise ScenarioError(f"{capture_path}: no radar samples to export")
    text = format_tdm(tdm, encoding=encoding, digits=TDM_DIGITS)
    try:
        Path(out_path).parent.mkdir(parents=True, exist_ok=True)
        write_text(Path(out_path), text)
    except OSError as err:
        raise OutputError(f"{out_path}: cannot write the TDM: {err.strerror or err}") from err
    written = [str(out_path)]
    if nav:
        from ..ccsds.odm import format_oem

        stem = Path(out_path)
        for stream in capture.nav:
            oem = nav_oem(sc, capture, stream)
            path = stem.with_name(f"{stem.stem}_{stream.chain}.oem")
            try:
                write_text(path, format_oem(oem, encoding=encoding))
            except OSError as err:
                raise OutputError(f"{path}: cannot write the OEM: {err.strerror or err}") from err
            written.append(str(path))
    n = sum(int(seg.observations.keyword.size) // 3 for seg in tdm.segments)
    for station, k in invalid.items():
        if k:
            print(
                f"not exported: {station}: {k} samples the radar flagged invalid", file=sys.stderr
            )
    if not quiet:
        print(
            f"wrote {out_path}: {n} radar samples ({3 * n} observations) of "
            f"{len({s.participants[1] for s in tdm.segments})} stations in "
            f"{len(tdm.segments)} segments ({encoding})"
        )
        for path in written[1:]:
            print(f"wrote {path}")
    return EXIT_DAMAGED if capture.damage.damaged else 0

"""The orbit products of the bundled runs (issue #13 item 2): the coast and the flight to
separation write the OEM/OPM files their summary lists, and those re-import to the run's own
products — truth.parquet (lift-off ECI, through the EME2000 rotation) and estimates.parquet
(ECEF, through ``reference_states_ecef``) — to the printed digits; every covariance is
symmetric positive definite; the replay of the capture writes the same states.

Authorities: the run's own Parquet tables (what the OEMs must restate) and the printed digits of
``ops_replay.ccsds.odm`` (1 µm, 1e-9 m/s per EME2000 component: √3/2 of that on a rotated
vector's norm, plus float64 rounding of the rotations).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from ops_replay.ccsds import odm
from ops_replay.core import timescales
from ops_replay.sinks import ccsds_orbits as co

POS_TOL_M = 0.5e-6 * math.sqrt(3.0) + 1e-8
VEL_TOL_M_S = 0.5e-9 * math.sqrt(3.0) + 1e-11


def _norm(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1).max())


def _xyz(df: pl.DataFrame, prefix: str, suffix: str) -> np.ndarray:
    return df.select([f"{prefix}{c}_{suffix}" for c in "xyz"]).to_numpy()


def _liftoff_ns(summary: dict) -> int:
    return int(np.datetime64(summary["liftoff_utc"].rstrip("Z"), "ns").astype(np.int64))


def _check_run(folder: Path, summary: dict) -> dict[str, odm.Oem | odm.Opm]:
    names = summary["orbit_products"]
    assert names["truth"] == "oem/truth.oem"
    liftoff = _liftoff_ns(summary)
    kind = summary["sidereal_angle"]
    m = co.eme2000_from_liftoff_eci_matrix(liftoff, kind)
    truth = pl.read_parquet(folder / "truth.parquet")
    oem = odm.read_oem(folder / names["truth"])
    t = np.concatenate([s.epoch_utc_ns for s in oem.segments])
    r = np.concatenate([s.r_m for s in oem.segments]) @ m
    v = np.concatenate([s.v_m_s for s in oem.segments]) @ m
    keep = np.concatenate([[True], np.diff(t) > 0])  # segments share their end samples
    t_s = truth["t_s"].to_numpy()
    np.testing.assert_array_equal(t[keep], timescales.utc_ns_from_flight_time(liftoff, t_s))
    assert _norm(r[keep], _xyz(truth, "", "eci_m")) <= POS_TOL_M
    assert _norm(v[keep], _xyz(truth, "v", "eci_m_s")) <= VEL_TOL_M_S
    # the way back for a replay's --reference: the truth OEM onto the grid, in ECEF
    omega = 7.292115e-5  # the bundled scenarios' [constants] earth_rate_rad_s
    r_e, v_e = co.reference_states_ecef(oem, liftoff, kind, omega, t_s)
    assert _norm(r_e, _xyz(truth, "", "ecef_m")) <= POS_TOL_M
    assert _norm(v_e, _xyz(truth, "v", "ecef_m_s")) <= VEL_TOL_M_S
    est = pl.read_parquet(folder / "estimates.parquet")
    done: dict = {"truth": oem}
    for (station, filt), rows in est.group_by(["station", "filter"], maintain_order=True):
        e_oem = odm.read_oem(folder / names[f"{station}_{filt}"])
        t_e = rows["t_s"].to_numpy()
        r_e, v_e = co.reference_states_ecef(e_oem, liftoff, kind, omega, t_e)
        assert _norm(r_e, _xyz(rows, "", "ecef_m")) <= POS_TOL_M, (station, filt)
        assert _norm(v_e, _xyz(rows, "v", "ecef_m_s")) <= VEL_TOL_M_S, (station, filt)
        covs = np.array([c.matrix for s in e_oem.segments for c in s.covariances])
        epochs = np.concatenate([s.epoch_utc_ns for s in e_oem.segments])
        assert len(covs) == len(epochs) >= len(t_e)
        np.testing.assert_array_equal(covs, np.swapaxes(covs, 1, 2))
        assert np.linalg.eigvalsh(covs).min() > 0.0, (station, filt)
        # the position block's trace is the estimate's pos_sigma_m² (rotations keep traces)
        keep = np.concatenate([[True], np.diff(epochs) > 0])
        trace = np.trace(covs[keep][:, :3, :3], axis1=1, axis2=2)
        np.testing.assert_allclose(np.sqrt(trace), rows["pos_sigma_m"].to_numpy(), rtol=1e-9)
        done[f"{station}_{filt}"] = e_oem
    assert set(names) == {*done, *(k for k in names if names[k].startswith("opm/"))}
    for kind_opm in (k for k in names if names[k].startswith("opm/")):
        opm = odm.read_opm(folder / names[kind_opm])
        k = int(np.searchsorted(t, opm.epoch_utc_ns))
        assert t[k] == opm.epoch_utc_ns
        assert _norm(m.T @ opm.r_m, r[k]) <= 2 * POS_TOL_M
        assert _norm(m.T @ opm.v_m_s, v[k]) <= 2 * VEL_TOL_M_S
        done[kind_opm] = opm
    return done


def test_coast_orbit_products(bundled) -> None:
    out = bundled("coast")
    summary = bundled.summary("coast")
    files = _check_run(out / "pslv_c25_coast", summary)
    assert {k for k in summary["orbit_products"] if k.startswith("ps4")} == {"ps4_ignition"}
    ign = files["ps4_ignition"]
    assert ign.epoch_utc_ns == _liftoff_ns(summary) + 2005 * 10**9
    assert (ign.ref_frame, ign.center_name, ign.time_system) == ("EME2000", "EARTH", "UTC")
    assert len(files["truth"].segments) == 1


def test_to_separation_orbit_products(bundled) -> None:
    out = bundled("to_separation")
    summary = bundled.summary("to_separation")
    files = _check_run(out / "pslv_c25_to_separation", summary)
    assert {"ps4_ignition", "ps4_cutoff", "separation"} <= set(files)
    segs = files["truth"].segments  # split at ignition and cut-off
    assert len(segs) == 3
    liftoff = _liftoff_ns(summary)
    burn = summary["burn"]
    assert segs[1].epoch_utc_ns[0] == liftoff + round(burn["t_ignition_s"] * 1e9)
    assert segs[1].epoch_utc_ns[-1] - (liftoff + burn["t_cutoff_s"] * 1e9) < 0.1e9 + 1
    cutoff = files["ps4_cutoff"]
    assert 0 <= cutoff.epoch_utc_ns - (liftoff + burn["t_cutoff_s"] * 1e9) < 0.1e9 + 1
    # the Keplerian elements at cut-off: the summary's (lift-off true of date) within the
    # frame change, 250 x 23,500 km
    a = cutoff.keplerian["SEMI_MAJOR_AXIS"]
    e = cutoff.keplerian["ECCENTRICITY"]
    re = 6378137.0
    assert (a * (1 - e) - re) / 1e3 == pytest.approx(burn["cutoff"]["perigee_height_km"], abs=0.5)
    assert (a * (1 + e) - re) / 1e3 == pytest.approx(burn["cutoff"]["apogee_height_km"], abs=0.5)


def test_replay_writes_the_same_states(bundled) -> None:
    run = bundled("coast") / "pslv_c25_coast"
    replay = bundled("replay") / "replay" / "pslv_c25_coast"
    names = bundled.summary("replay")["orbit_products"]
    assert names == bundled.summary("coast")["orbit_products"]
    for rel in names.values():
        a = (run / rel).read_text().splitlines()
        b = (replay / rel).read_text().splitlines()
        # the same lines but the creation dates
        diff = [(x, y) for x, y in zip(a, b, strict=True) if x != y]
        assert all(x.startswith("CREATION_DATE") for x, _ in diff), (rel, diff[:2])

"""The CCSDS orbit products of a coast (``ops_replay.sinks.ccsds_orbits``), on the synthetic
products of ``tests/factories.py`` (closed-form circular orbit, θ₀ = 0): written, re-imported
to the products' states to the printed digits, covariance symmetric positive definite; the
state-covariance Jacobians against finite differences; the EME2000 rotation against astropy.

Authorities: the printed digits of ``ops_replay.ccsds.odm`` (positions 1 µm, velocities 1e-9
m/s, covariance 16 significant digits, epochs 1 ns); finite differences of the maps themselves
(``frames.eci_from_ecef_state``, the polar filter's ρ = enu(R, Az, El), v = J ṡ); astropy 8's
TETE → FK5(J2000) / GCRS transforms (IAU 2006/2000A precession-nutation, frame bias) with its
own equation of the equinoxes (apparent − mean sidereal time), for the lift-off frame's
definition only (its x axis GMST, the equation of the equinoxes east of the true equinox).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ops_replay.ccsds import odm
from ops_replay.ccsds.common import CcsdsError
from ops_replay.core import frames, timescales
from ops_replay.products import Event
from ops_replay.sinks import ccsds_orbits as co
from tests.factories import (
    LIFTOFF_UTC_NS,
    OMEGA_E_RAD_S,
    _eci_to_ecef,
    _orbit_eci,
    make_coast_products,
)

# printed digits — half a unit per EME2000 component, so √3/2 units on a rotated vector's
# norm — plus the float64 rounding of the rotations (~1e-16 × 7e6 m)
POS_TOL_M = 0.5e-6 * math.sqrt(3.0) + 1e-8
VEL_TOL_M_S = 0.5e-9 * math.sqrt(3.0) + 1e-11


def err(a, b) -> float:
    """The largest norm of the row differences."""
    return float(np.linalg.norm(np.atleast_2d(a) - np.atleast_2d(b), axis=-1).max())


@pytest.fixture(scope="module")
def products():
    p = make_coast_products(n=301, tracking=True)
    # an ignition inside the span (the factory's events have none): an OPM is written for it
    ev = Event(t_s=float(p.truth.t_s[150]), name="PS4_IGNITION", text="PS4 ignition")
    return replace(p, events=sorted([*p.events, ev], key=lambda e: e.t_s))


@pytest.fixture(scope="module")
def written(products, tmp_path_factory) -> tuple[Path, dict[str, str]]:
    out = tmp_path_factory.mktemp("orbits")
    return out, co.write_orbit_products(products, out)


def test_files_are_the_named_ones(products, written) -> None:
    out, paths = written
    names = co.orbit_product_names(products)
    assert {k: str(out / v) for k, v in names.items()} == paths
    assert names["truth"] == "oem/truth.oem" and names["ps4_ignition"] == "opm/ps4_ignition.opm"
    estimates = {f"{e.station}_{e.filter}" for e in products.tracking.estimates}
    assert estimates and estimates <= set(names)
    assert all(Path(p).is_file() for p in paths.values())
    assert not [f for f in out.rglob("*") if f.name.startswith(".")]  # no temporaries left


def test_truth_reimports_to_the_products_states(products, written) -> None:
    _, paths = written
    oem = odm.read_oem(paths["truth"])
    (s,) = oem.segments  # no burn: one segment
    assert (s.ref_frame, s.center_name, s.time_system) == ("EME2000", "EARTH", "UTC")
    assert oem.header["ORIGINATOR"] == "ops-replay" and s.object_id == products.info.scenario_name
    tr = products.truth
    m = co.eme2000_from_liftoff_eci_matrix(LIFTOFF_UTC_NS, "gmst")
    np.testing.assert_array_equal(s.epoch_utc_ns, LIFTOFF_UTC_NS + np.round(tr.t_s * 1e9))
    assert err(s.r_m @ m, tr.r_eci_m) <= POS_TOL_M
    assert err(s.v_m_s @ m, tr.v_eci_m_s) <= VEL_TOL_M_S


def test_estimates_reimport_with_spd_covariance(products, written) -> None:
    _, paths = written
    info = products.info
    m = co.eme2000_from_liftoff_eci_matrix(LIFTOFF_UTC_NS, "gmst")
    big_m = np.zeros((6, 6))
    big_m[:3, :3] = big_m[3:, 3:] = m
    for e in products.tracking.estimates:
        oem = odm.read_oem(paths[f"{e.station}_{e.filter}"])
        # split at the PS4 ignition (inside this span), sharing the sample there
        assert len(oem.segments) == (2 if e.t_s[0] < products.truth.t_s[150] < e.t_s[-1] else 1)
        epochs = np.concatenate([s.epoch_utc_ns for s in oem.segments])
        covs_all = [c for s in oem.segments for c in s.covariances]
        assert len(epochs) == len(covs_all) == len(e.t_s) + len(oem.segments) - 1
        # back to ECEF through the OEM reader of a replay's --reference, at the states' times
        r, v = co.reference_states_ecef(oem, LIFTOFF_UTC_NS, "gmst", OMEGA_E_RAD_S, e.t_s)
        # θ₀: the factory's 0, not GMST: undo the difference (a rotation about z)
        theta = timescales.sidereal_angle_rad(LIFTOFF_UTC_NS, "gmst") - info.theta0_rad
        r, v = frames.rotate_frame_z(r, -theta), frames.rotate_frame_z(v, -theta)
        assert err(r, e.r_ecef_m) <= POS_TOL_M
        assert err(v, e.v_ecef_m_s) <= VEL_TOL_M_S
        covs = np.array([c.matrix for c in covs_all])
        keep = np.concatenate([[True], np.diff(epochs) > 0])
        covs = covs[keep]
        np.testing.assert_array_equal(covs, np.swapaxes(covs, 1, 2))
        assert np.linalg.eigvalsh(covs).min() > 0.0
        expect = big_m @ co.eci_state_covariance(e.cov_ecef, e.t_s, 0.0, OMEGA_E_RAD_S) @ big_m.T
        np.testing.assert_allclose(covs, expect, rtol=1e-13, atol=1e-13 * np.abs(expect).max())


def test_opm_at_ignition(products, written) -> None:
    _, paths = written
    opm = odm.read_opm(paths["ps4_ignition"])
    tr = products.truth
    m = co.eme2000_from_liftoff_eci_matrix(LIFTOFF_UTC_NS, "gmst")
    assert opm.epoch_utc_ns == LIFTOFF_UTC_NS + round(tr.t_s[150] * 1e9)
    assert err(m.T @ opm.r_m, tr.r_eci_m[150]) <= POS_TOL_M
    assert err(m.T @ opm.v_m_s, tr.v_eci_m_s[150]) <= VEL_TOL_M_S
    # the factory's circular orbit at 200 km: a = Re + 200 km, e ≈ 0
    assert opm.keplerian["SEMI_MAJOR_AXIS"] == pytest.approx(6378137.0 + 200e3, abs=1e-3)
    assert opm.keplerian["ECCENTRICITY"] < 1e-9
    from ops_replay.core.kepler import elements_from_state

    el = elements_from_state(opm.r_m, opm.v_m_s, products.info.mu_m3_s2)  # in EME2000
    assert opm.keplerian["INCLINATION"] == pytest.approx(el.i_rad, abs=1e-12)
    assert opm.keplerian["RA_OF_ASC_NODE"] == pytest.approx(el.raan_rad, abs=1e-12)


def test_burn_splits_the_truth_and_writes_three_opms(products, tmp_path: Path) -> None:
    from tests.products.samples import coast_summary

    t = products.truth.t_s
    summary = type(products.summary).model_validate(coast_summary(burn=True, outputs=False))
    burn = summary.burn.model_copy(
        update={
            "t_ignition_s": float(t[100]),
            "t_cutoff_s": float(t[200]) + 0.03,
            "t_separation_s": float(t[-1]),
        }
    )
    p = replace(products, summary=summary.replaced(burn=burn))
    paths = co.write_orbit_products(p, tmp_path)
    assert {"ps4_ignition", "ps4_cutoff", "separation"} <= set(paths)
    segs = odm.read_oem(paths["truth"]).segments
    assert [len(s.epoch_utc_ns) for s in segs] == [101, 102, 100]  # shared ends: 201 and 300
    assert segs[0].epoch_utc_ns[-1] == segs[1].epoch_utc_ns[0]
    cutoff = odm.read_opm(paths["ps4_cutoff"])
    assert cutoff.epoch_utc_ns == LIFTOFF_UTC_NS + round(t[201] * 1e9)  # the first sample after
    assert "the first truth sample after it" in " ".join(cutoff.comments)


def test_reference_states_interpolate_between_samples(written) -> None:
    """Hermite (the truth OEM's) and Lagrange between the 0.1 s samples, against the factory's
    closed-form orbit (both far below the printed µm)."""
    _, paths = written
    oem = odm.read_oem(paths["truth"])
    t_mid = 405.0 + np.arange(0.05, 29.9, 0.1)
    r_eci, v_eci = _orbit_eci(t_mid)
    r_true, v_true = _eci_to_ecef(t_mid, r_eci, v_eci)
    theta = timescales.sidereal_angle_rad(LIFTOFF_UTC_NS, "gmst")  # the OEM's frame vs θ₀ = 0
    for interp in (("HERMITE", 3), ("LAGRANGE", 7), ("HERMITE", 1)):
        seg = replace(oem.segments[0], interpolation=interp[0], interpolation_degree=interp[1])
        r, v = co.reference_states_ecef(replace(oem, segments=[seg]), LIFTOFF_UTC_NS, "gmst",
                                        OMEGA_E_RAD_S, t_mid)  # fmt: skip
        r, v = frames.rotate_frame_z(r, -theta), frames.rotate_frame_z(v, -theta)
        # Hermite's velocity is H′: the printed positions' rounding (0.5 µm) over the 0.1 s
        # node spacing, a few times; Lagrange interpolates the printed velocities
        tol_r = 2e-6
        tol_v = 5 * 0.5e-6 / 0.1 if interp[0] == "HERMITE" else 5e-9
        assert np.abs(r - r_true).max() < tol_r, interp
        assert np.abs(v - v_true).max() < tol_v, interp


def test_reference_states_refuse_frames_centres_and_uncovered_times(written) -> None:
    _, paths = written
    oem = odm.read_oem(paths["truth"])
    seg = oem.segments[0]
    for field, value, key in (("ref_frame", "TOD", "REF_FRAME"), ("ref_frame", "TEME", "REF_FRAME"),
                              ("center_name", "MARS", "CENTER_NAME")):  # fmt: skip
        bad = replace(oem, segments=[replace(seg, **{field: value})])
        with pytest.raises(CcsdsError, match=rf"^{oem.source}:{seg.line}: {key}: "):
            co.reference_states_ecef(bad, LIFTOFF_UTC_NS, "gmst", OMEGA_E_RAD_S, [410.0])
    with pytest.raises(CcsdsError, match=r"truth.oem: does not cover flight times 300.000 .. 2005"):
        co.reference_states_ecef(oem, LIFTOFF_UTC_NS, "gmst", OMEGA_E_RAD_S, [300.0, 410.0, 2005])
    # an Earth-fixed OEM is this ECEF as it is
    itrf = replace(oem, segments=[replace(seg, ref_frame="ITRF2000")])
    r, _ = co.reference_states_ecef(itrf, LIFTOFF_UTC_NS, "gmst", OMEGA_E_RAD_S, [405.0])
    np.testing.assert_array_equal(r[0], seg.r_m[0])


def test_covariance_jacobians_against_finite_differences() -> None:
    """pipeline.tracking.ecef_state_covariance (each filter's state → ECEF) and the sink's ECEF →
    ECI covariance map are T P Tᵀ with T the maps' Jacobians: central differences."""
    from ops_replay.pipeline import tracking

    rng = np.random.default_rng(2)
    theta0, w, t = 1.3, OMEGA_E_RAD_S, np.array([600.0, 900.0])
    lat, lon = np.radians([-18.5, -17.0]), np.radians([179.0, -157.0])
    rp = SimpleNamespace(t_s=t, lat_rad=lat, lon_rad=lon)
    fr = SimpleNamespace(theta0_rad=theta0, earth=SimpleNamespace(omega_rad_s=w))
    m = frames.enu_from_ecef_matrix(lat, lon)

    def to_ecef(frame, x, k):
        if frame == "eci":
            r, v = frames.ecef_from_eci_state(x[:3], x[3:6], t[k], theta0, w)
            return np.concatenate([r, v])
        if frame == "enu":
            return np.concatenate([m[k].T @ x[:3], m[k].T @ x[3:6]])
        rr, az, el = x[0], x[3], x[6]
        from ops_replay.core import radar

        p = radar.enu_from_aer(rr, az, el)
        vel = radar.jacobian_enu_wrt_aer(rr, az, el) @ x[[1, 4, 7]]
        return np.concatenate([m[k].T @ np.asarray(p), m[k].T @ vel])

    states = {
        "eci": np.array([[6.4e6, -1.2e6, 0.9e6, 1.0e3, 7.3e3, -2.0e3]] * 2),
        "enu": np.array([[3.0e5, 8.0e5, 4.0e5, 2.0e3, -5.0e3, 1.0e2, 1.0, 2.0, 3.0]] * 2),
        "polar": np.array([[9.0e5, -3.0e3, 1.0, 0.7, 2e-3, 1e-6, 0.3, -1e-3, 2e-7]] * 2),
    }
    for frame, x in states.items():
        n = x.shape[1]
        g = rng.normal(size=(1, 2, n, n))
        p = g @ np.swapaxes(g, -1, -2) + np.eye(n)
        fp = SimpleNamespace(frame=frame, x_post=x[None], P_post=p)
        got = tracking.ecef_state_covariance(fp, rp, fr)[0]
        for k in range(2):
            jac = np.zeros((6, n))
            for i in range(n):
                h = 1e-6 * max(1.0, abs(x[k, i]))
                dx = np.zeros(n)
                dx[i] = h
                jac[:, i] = (to_ecef(frame, x[k] + dx, k) - to_ecef(frame, x[k] - dx, k)) / (2 * h)
            want = jac @ p[0, k] @ jac.T
            np.testing.assert_allclose(got[k], want, rtol=1e-6, atol=1e-9 * np.abs(want).max())
    # the sink's ECEF → ECI map
    x = np.array([6.4e6, -1.2e6, 0.9e6, 1.0e3, 7.3e3, -2.0e3])
    g = rng.normal(size=(6, 6))
    p = g @ g.T
    jac = np.zeros((6, 6))
    for i in range(6):
        dx = np.zeros(6)
        dx[i] = h = 1e-3 * max(1.0, abs(x[i]))
        a = np.concatenate(frames.eci_from_ecef_state((x + dx)[:3], (x + dx)[3:], t[0], theta0, w))
        b = np.concatenate(frames.eci_from_ecef_state((x - dx)[:3], (x - dx)[3:], t[0], theta0, w))
        jac[:, i] = (a - b) / (2 * h)
    got = co.eci_state_covariance(p[None], t[:1], theta0, w)[0]
    np.testing.assert_allclose(got, jac @ p @ jac.T, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("kind", ["gmst", "gast"])
def test_eme2000_rotation_against_astropy(kind: str) -> None:
    """A state in the lift-off frame (2013-11-05T09:08Z, PSLV-C25) turned into EME2000 by
    ``eme2000_from_liftoff_eci_matrix``, against two independent routes from the frame's
    definition (x axis at GMST: E, the equation of the equinoxes, east of the true equinox; at
    GAST: true of date):

    - SOFA via pyerfa (astropy's): r_EME2000 = PN80ᵀ R3(−E) r, ``erfa.pnm80`` the IAU-1976/1980
      precession-nutation matrix with the full 106-term nutation, ``erfa.eqeq94`` for E;
    - astropy: R3(−E) r in TETE (E = GAST − GMST of IAU 2006/2000A), then TETE → GCRS.

    Tolerance from the neglected terms: the 4-term nutation (≤ 0.5″ in Δψ, 0.1″ in Δε ≈
    2.4e-6 rad), plus, against GCRS, the 23 mas frame bias (1.1e-7 rad): 2.6e-6 rad, i.e.
    17 m on the coast's 6,600 km and 78 m on this 30,000 km vector."""
    import astropy.coordinates as ac
    import astropy.units as u
    import erfa
    from astropy.time import Time

    r = np.array([-1045199.773, 6431659.484, 901776.085]) * 4.5  # a 30,000 km vector
    v = np.array([-6912.973497, -796.564915, -2331.181843])
    when = Time(LIFTOFF_UTC_NS / 1e9, format="unix", scale="utc")
    tt1, tt2 = when.tt.jd1, when.tt.jd2
    m = co.eme2000_from_liftoff_eci_matrix(LIFTOFF_UTC_NS, kind)
    tol = 2.6e-6
    # SOFA: IAU-76/80 with the full nutation series
    e80 = erfa.eqeq94(tt1, tt2) if kind == "gmst" else 0.0
    m_sofa = erfa.pnm80(tt1, tt2).T @ frames.rot3(-e80)
    for x in (r, v):
        assert float(frames.angle_between(m @ x, m_sofa @ x)) < 2.4e-6
        assert np.linalg.norm(m @ x - m_sofa @ x) < 2.4e-6 * np.linalg.norm(x)
    # astropy: IAU 2006/2000A and the frame bias, into GCRS
    e = 0.0
    if kind == "gmst":
        gast = when.sidereal_time("apparent", "greenwich", model="IAU2006A")
        e = (gast - when.sidereal_time("mean", "greenwich", model="IAU2006")).to_value(u.rad)
    rz = frames.rot3(-e)
    tete = ac.TETE(
        ac.CartesianRepresentation(
            (rz @ r) * u.m, differentials=ac.CartesianDifferential((rz @ v) * u.m / u.s)
        ),
        obstime=when,
    )
    g = tete.transform_to(ac.GCRS(obstime=when)).cartesian
    r_ref = g.xyz.to_value(u.m)
    v_ref = g.differentials["s"].d_xyz.to_value(u.m / u.s)
    assert float(frames.angle_between(m @ r, r_ref)) < tol
    assert np.linalg.norm(m @ r - r_ref) < tol * np.linalg.norm(r)
    assert float(frames.angle_between(m @ v, v_ref)) < tol


def test_without_truth_and_with_lost_samples(products, tmp_path: Path) -> None:
    """A capture without truth: no truth OEM and no OPM (their states would be an
    extrapolation's), the estimates still; non-finite samples (lost data) are left out, never
    written as NaN."""
    from tests.products.samples import coast_summary

    summary = type(products.summary).model_validate(coast_summary(truth=False, outputs=False))
    e0 = products.tracking.estimates[0]
    r = e0.r_ecef_m.copy()
    r[3] = np.nan
    tracking = replace(products.tracking, estimates=[replace(e0, r_ecef_m=r)])
    p = replace(products, summary=summary, tracking=tracking)
    names = co.orbit_product_names(p)
    assert list(names) == [f"{e0.station}_{e0.filter}"]
    paths = co.write_orbit_products(p, tmp_path)
    segs = odm.read_oem(paths[f"{e0.station}_{e0.filter}"]).segments
    epochs = np.unique(np.concatenate([s.epoch_utc_ns for s in segs]))
    assert len(epochs) == len(e0.t_s) - 1  # the lost sample is not in the file
    assert len(segs) >= 2  # and no segment interpolates across its gap


def test_reference_states_of_a_foreign_oem() -> None:
    """Orekit's OEMExample5 (ISS, GCRF, UTC with 12 fraction digits, HERMITE degree 1) as a
    replay's reference: at its own epochs the ECEF states, taken back through this project's
    lift-off frame, are the file's states (to float rounding); between them the 30-min
    Hermite gives something between neighbours, and a time after the file is refused."""
    from tests.external import external

    path = external("ccsds", "odm", "orekit", "oem", "OEMExample5.txt")
    oem = odm.read_oem(path)
    seg = oem.segments[0]
    liftoff = int(seg.epoch_utc_ns[0]) - 600 * 10**9  # a lift-off 10 min before the file
    t_s = (seg.epoch_utc_ns[:5] - liftoff) / 1e9
    r, v = co.reference_states_ecef(oem, liftoff, "gast", OMEGA_E_RAD_S, t_s)
    theta0 = timescales.sidereal_angle_rad(liftoff, "gast")
    r_eci, v_eci = frames.eci_from_ecef_state(r, v, t_s, theta0, OMEGA_E_RAD_S)
    m = co.eme2000_from_liftoff_eci_matrix(liftoff, "gast")
    assert err(r_eci @ m.T, seg.r_m[:5]) < 1e-8
    assert err(v_eci @ m.T, seg.v_m_s[:5]) < 1e-11
    with pytest.raises(CcsdsError, match=r"OEMExample5.txt: does not cover flight times"):
        co.reference_states_ecef(oem, liftoff, "gast", OMEGA_E_RAD_S, [t_s[0] + 2 * 86400.0])

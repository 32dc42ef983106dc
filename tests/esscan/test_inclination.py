"""Inclination targeting (paper: Higher inclination targeting in GSO; issue #4 §7) checked by a
second method (the whole year's build, and the evidence the product shows where the paper's
figures do not survive, are in ``tests/acceptance/esscan/test_inclination_year.py``).

- Both crossing models are rebuilt from state vectors, the crossing of the transfer and target
  planes found by root-finding along the orbit (not by the cross product):
  ``crossing_rotation_then_circularise`` by rotating the velocity about r̂ (Rodrigues), the
  default ``crossing_then_circularise`` by an independent optimisation over the post-burn
  velocity whose apogee radius is read back from ``elements_from_state`` (Vallado Alg. 9) and
  root-found — not from the model's closed form.
- The analytic favourable half-width of any plane-angle-only cost is checked against the
  single-burn model's sign change found numerically.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from ops_replay.core.inclination import (
    amf_dv_m_s,
    favourable_half_width_rad,
    node_rotation_rad,
    plane_normal,
)
from ops_replay.core.kepler import Elements, elements_from_state, state_from_elements

MU = 3.986004418e14
RE = 6378137.0
DEG = math.pi / 180
RP, RA = RE + 252e3, 42164e3
A, E = 0.5 * (RP + RA), (RA - RP) / (RA + RP)
I_TO, ARGP = 17.72 * DEG, 179.3 * DEG
NODE_T = 270 * DEG


def _crossing_state(raan: float, i_t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """r, v of the transfer orbit where it crosses the target plane (root-found near apogee),
    and the target plane's normal."""
    h_t = plane_normal(i_t, NODE_T)

    def state(nu: float) -> tuple[np.ndarray, np.ndarray]:
        return state_from_elements(Elements(A, E, I_TO, raan, ARGP, nu), MU)

    def height(nu: float) -> float:  # signed distance of r(ν) from the target plane, m
        return float(state(nu)[0] @ h_t)

    # the crossing within ±40° of apogee (the plane angle of a 0.1–1.5° target is ≤ ~5°)
    nu_x = brentq(height, math.pi - 40 * DEG, math.pi + 40 * DEG, xtol=1e-14)
    r, v = state(nu_x)
    return r, v, h_t


def _rotation_by_state_vectors(raan: float, i_t: float) -> float:
    """ΔV of the crossing-rotation-then-circularise strategy, from state vectors only."""
    r, v, h_t = _crossing_state(raan, i_t)
    r_hat = r / np.linalg.norm(r)
    h_new = np.cross(r, v)
    h_new /= np.linalg.norm(h_new)

    # rotate v about r̂ until the orbit normal is the target's: v' = Rodrigues(v, r̂, φ)
    def rotated(phi: float) -> np.ndarray:
        return (
            v * math.cos(phi)
            + np.cross(r_hat, v) * math.sin(phi)
            + r_hat * (r_hat @ v) * (1 - math.cos(phi))
        )

    phi = math.atan2(float(np.cross(h_new, h_t) @ r_hat), float(h_new @ h_t))
    v2 = rotated(phi)
    el = elements_from_state(r, v2, MU)
    h2 = np.cross(r, v2) / np.linalg.norm(np.cross(r, v2))
    assert np.degrees(np.arccos(min(1.0, float(h2 @ h_t)))) < 1e-6  # now in the target plane
    assert abs(el.a_m - A) < 1e-3 and abs(el.e - E) < 1e-10  # shape unchanged
    dv1 = float(np.linalg.norm(v2 - v))
    r_apo = el.apogee_radius_m()
    v_apo = math.sqrt(MU * (2 / r_apo - 1 / el.a_m))  # vis-viva
    return dv1 + (math.sqrt(MU / r_apo) - v_apo)


def _crossing_burn_by_state_vectors(raan: float, i_t: float) -> float:
    """ΔV of the default strategy: one burn at the crossing to any velocity in the target plane
    whose orbit's apogee is the target radius R, then circularisation there — optimised
    numerically over the post-burn horizontal speed, the radial speed root-found from the
    elements of the post-burn state."""
    r, v, h_t = _crossing_state(raan, i_t)
    big_r = RA
    r_hat = r / np.linalg.norm(r)
    t_hat = np.cross(h_t, r_hat)  # horizontal, prograde, in the target plane
    v_r = float(v @ r_hat)
    sign = 1.0 if v_r >= 0 else -1.0

    def apogee_miss(v_r1: float, v_h1: float) -> float:
        return elements_from_state(r, v_r1 * r_hat + v_h1 * t_hat, MU).apogee_radius_m() - big_r

    def total(v_h1: float) -> float:
        lo, hi = 0.0, 3000.0
        if apogee_miss(sign * lo, v_h1) > 0:  # already beyond R with no radial speed
            return 1e9
        v_r1 = sign * brentq(lambda x: apogee_miss(sign * x, v_h1), lo, hi, xtol=1e-10)
        v1 = v_r1 * r_hat + v_h1 * t_hat
        el = elements_from_state(r, v1, MU)
        h1 = np.cross(r, v1) / np.linalg.norm(np.cross(r, v1))
        assert float(h1 @ h_t) > 1 - 1e-15  # in the target plane
        v_apo = math.sqrt(MU * (2 / big_r - 1 / el.a_m))  # vis-viva at the apogee R
        return float(np.linalg.norm(v1 - v)) + math.sqrt(MU / big_r) - v_apo

    res = minimize_scalar(total, bounds=(2500.0, 3150.0), method="bounded", options={"xatol": 1e-7})
    return float(res.fun)


@pytest.mark.parametrize("raan_deg", [0.0, 37.0, 90.0, 150.0, 200.0, 265.0, 300.0, 350.0])
@pytest.mark.parametrize("i_t_deg", [0.1, 1.5])
def test_rotation_model_against_state_vectors(raan_deg: float, i_t_deg: float) -> None:
    model = "crossing_rotation_then_circularise"
    got = amf_dv_m_s(A, E, ARGP, I_TO, raan_deg * DEG, i_t_deg * DEG, NODE_T, MU, model)[0]
    want = _rotation_by_state_vectors(raan_deg * DEG, i_t_deg * DEG)
    assert abs(got - want) < 1e-6  # m/s


@pytest.mark.parametrize("raan_deg", [0.0, 15.0, 90.0, 150.0, 200.0, 270.0, 300.0])
@pytest.mark.parametrize("i_t_deg", [0.1, 1.5])
def test_crossing_burn_model_against_state_vectors(raan_deg: float, i_t_deg: float) -> None:
    got = amf_dv_m_s(A, E, ARGP, I_TO, raan_deg * DEG, i_t_deg * DEG, NODE_T, MU)[0]
    want = _crossing_burn_by_state_vectors(raan_deg * DEG, i_t_deg * DEG)
    assert abs(got - want) < 1e-4  # m/s (the numerical optimum is flat: 1e-7 m/s in speed)


def test_crossing_burn_is_the_single_burn_where_the_crossing_is_at_apogee() -> None:
    """With ω = 180° and the transfer node at the target node the crossing is the apogee: the
    default model is then exactly the single combined apogee burn. It is a constrained version
    of that burn, so it is never cheaper; with ω = 179.3° the crossing sits 0.7° before apogee,
    where the radial speed (μ/h) e sin 0.7° ≈ 53 m/s costs ≈ v_r² / (2 ΔV) ≈ 0.8 m/s more, and
    the lower radius a little more again: ≈ 1.2 m/s."""
    raan = np.radians(np.arange(0.0, 360.0, 1.0))
    j = int(np.argmin(np.abs(raan - NODE_T)))
    for argp, gap_m_s in ((math.pi, 1e-6), (ARGP, 2.0)):
        for i_t in (0.1, 0.5, 1.5):
            default = amf_dv_m_s(A, E, argp, I_TO, raan, i_t * DEG, NODE_T, MU)
            single = amf_dv_m_s(A, E, argp, I_TO, raan, i_t * DEG, NODE_T, MU, "single_apogee_burn")
            assert np.all(default >= single - 1e-6)
            assert default[j] - single[j] < gap_m_s


def test_favourable_half_width_against_the_single_burn_sign_change() -> None:
    """For a cost of the plane angle alone, the penalty changes sign at the analytic |ΔΩ|."""
    d_omega = np.radians(np.linspace(0.0, 180.0, 180_001))  # 0.001° steps
    raan = NODE_T + d_omega
    for i_t in (0.5, 1.0, 1.5):

        def dv(i_deg: float) -> np.ndarray:
            return amf_dv_m_s(A, E, ARGP, I_TO, raan, i_deg * DEG, NODE_T, MU, "single_apogee_burn")

        pen = dv(i_t) - dv(0.1)
        edge = np.degrees(d_omega[np.flatnonzero(pen >= 0.0)[0]])
        want = np.degrees(favourable_half_width_rad(I_TO, i_t * DEG, 0.1 * DEG))
        assert abs(edge - want) <= 0.002  # deg
        assert 87.0 < want < 89.5  # a ~5.8-month season, whatever f(θ) is


def test_node_rotation_wraps() -> None:
    got = np.degrees(node_rotation_rad(np.radians([270.0, 90.0, 0.0, 300.0, 200.0]), NODE_T))
    np.testing.assert_allclose(got, [0.0, 180.0, 90.0, 30.0, 70.0], atol=1e-12)


def test_crossing_burn_search_finds_the_global_minimum() -> None:
    """The golden-section search assumes one minimum over the post-burn speed; a dense grid over
    the whole admissible range (0, v_max] finds no lower cost anywhere in the year."""
    from ops_replay.core.inclination import (
        _crossing_burn_cost,
        _crossing_burn_speed_limit,
        crossing_true_anomaly_rad,
    )

    raan = np.radians(np.arange(0.0, 360.0, 10.0))
    p, h = A * (1 - E * E), math.sqrt(MU * A * (1 - E * E))
    for i_t in (0.1, 1.5):
        got = amf_dv_m_s(A, E, ARGP, I_TO, raan, i_t * DEG, NODE_T, MU)
        nu = crossing_true_anomaly_rad(ARGP, I_TO, raan, i_t * DEG, NODE_T)
        r_x = p / (1 + E * np.cos(nu))
        v_r, v_h = MU / h * E * np.sin(nu), h / r_x
        theta = np.arccos(
            np.clip(plane_normal(I_TO, raan) @ plane_normal(i_t * DEG, NODE_T), -1, 1)
        )
        hi = _crossing_burn_speed_limit(r_x, RA, MU)
        grid = np.linspace(1e-3, 1.0, 200_001)[:, None] * hi[None, :]
        cost = _crossing_burn_cost(grid, r_x, v_r, v_h, theta, RA, MU)
        assert np.all(got <= np.nanmin(cost, axis=0) + 1e-6)  # m/s
        assert np.all(got >= np.nanmin(cost, axis=0) - 1e-3)  # the grid's own resolution


def test_favourable_half_width_of_an_equatorial_transfer_orbit_is_its_limit() -> None:
    """i_to = 0 (its bound) divided by zero with a RuntimeWarning on stderr (found by running
    the KALPANA scenario at its bounds, issue #12): now silent, and the limit i_to -> 0+."""
    for i_t, i_ref in ((1.0, 0.1), (0.1, 1.0), (2.0, 0.5)):
        got = favourable_half_width_rad(0.0, i_t * DEG, i_ref * DEG)
        assert got == favourable_half_width_rad(1e-12, i_t * DEG, i_ref * DEG)
        assert got in (0.0, math.pi)

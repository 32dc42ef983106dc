"""Inclination targeting (paper: Higher inclination targeting in GSO; issue #4 §7) checked by a
second method, and the evidence the product shows where the paper's figures do not survive.

- The default ``crossing_then_circularise`` ΔV is rebuilt from state vectors: the crossing of
  the transfer and target planes found by root-finding along the orbit (not by the cross
  product), the velocity rotated about r̂ by Rodrigues' formula, the new orbit's elements read
  back with ``elements_from_state`` (Vallado Alg. 9), then circularised at its apogee by
  vis-viva.
- The analytic favourable half-width of any plane-angle-only cost is checked against the
  single-burn model's sign change found numerically.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from scipy.optimize import brentq

from ops_replay.core.inclination import (
    amf_dv_m_s,
    favourable_half_width_rad,
    node_rotation_rad,
    plane_normal,
)
from ops_replay.core.kepler import Elements, elements_from_state, state_from_elements
from ops_replay.products.esscan import EsscanProducts
from ops_replay.sinks import rrd_read

MU = 3.986004418e14
RE = 6378137.0
DEG = math.pi / 180
RP, RA = RE + 252e3, 42164e3
A, E = 0.5 * (RP + RA), (RA - RP) / (RA + RP)
I_TO, ARGP = 17.72 * DEG, 179.3 * DEG
NODE_T = 270 * DEG


def _crossing_by_state_vectors(raan: float, i_t: float) -> float:
    """ΔV of the crossing-then-circularise strategy, from state vectors only."""
    h_t = plane_normal(i_t, NODE_T)

    def state(nu: float) -> tuple[np.ndarray, np.ndarray]:
        return state_from_elements(Elements(A, E, I_TO, raan, ARGP, nu), MU)

    def height(nu: float) -> float:  # signed distance of r(ν) from the target plane, m
        return float(state(nu)[0] @ h_t)

    # the crossing within ±40° of apogee (the plane angle of a 0.1–1.5° target is ≤ ~5°)
    nu_x = brentq(height, math.pi - 40 * DEG, math.pi + 40 * DEG, xtol=1e-14)
    r, v = state(nu_x)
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


@pytest.mark.parametrize("raan_deg", [0.0, 37.0, 90.0, 150.0, 200.0, 265.0, 300.0, 350.0])
@pytest.mark.parametrize("i_t_deg", [0.1, 1.5])
def test_crossing_model_against_state_vectors(raan_deg: float, i_t_deg: float) -> None:
    got = amf_dv_m_s(A, E, ARGP, I_TO, raan_deg * DEG, i_t_deg * DEG, NODE_T, MU)[0]
    want = _crossing_by_state_vectors(raan_deg * DEG, i_t_deg * DEG)
    assert abs(got - want) < 1e-6  # m/s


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


def test_penalty_follows_the_node_rotation(products: EsscanProducts) -> None:
    """The computed peak sits where the node is farthest from the target, the least penalty
    where it is nearest — the geometry the paper itself names ("node rotation required")."""
    inc = products.inclination
    day = inc.day_utc_ns / 86_400e9
    rot = np.nan_to_num(inc.node_rotation_rad, nan=-1.0)
    for k in range(len(inc.target_inclinations_rad)):
        pen = np.nan_to_num(inc.dv_penalty_m_s[k], nan=-np.inf)
        assert abs(day[np.argmax(pen)] - day[np.argmax(rot)]) <= 5
        low = np.nan_to_num(inc.dv_penalty_m_s[k], nan=np.inf)
        assert abs(day[np.argmin(low)] - day[np.argmin(np.where(rot < 0, 9.0, rot))]) <= 5


def test_penalty_is_linear_in_the_extra_inclination(products: EsscanProducts) -> None:
    """Each model's maximum penalty per degree of extra inclination is the same for 0.5, 1.0
    and 1.5° within 3 % (a small-angle plane change is linear in the angle). The paper's
    10 / 31 / 61 m/s are 25.0 / 34.4 / 43.6 m/s per degree: not linear."""
    inc = products.inclination
    extra = np.degrees(inc.target_inclinations_rad - inc.reference_inclination_rad)
    for pens in inc.model_dv_penalty_m_s.values():
        per_deg = np.nanmax(pens, axis=1) / extra
        assert np.ptp(per_deg) <= 0.03 * per_deg.mean()
    paper = np.array([10.0, 31.0, 61.0]) / extra
    assert np.ptp(paper) > 0.5 * paper.mean()


def test_published_comparison_in_the_summary(products: EsscanProducts) -> None:
    """summary.json sets the paper's figures beside every model's, and its verdicts follow
    the stated tolerances."""
    inc = products.summary["inclination"]
    assert inc["node_geometry"]["max_node_rotation_at"][5:7] in ("08", "09")
    rows = inc["published"]["rows"]
    assert {r["figure"] for r in rows} == {
        "max_dv_penalty_m_s",
        "max_prop_penalty_kg",
        "max_at_month",
        "favourable_start",
        "favourable_end",
        "net_life_extension_months",
    }
    for r in rows:
        assert set(r["computed"]) == set(products.inclination.model_dv_penalty_m_s)
        for model, got in r["computed"].items():
            if r["figure"] == "max_dv_penalty_m_s":
                assert r["holds"][model] == (abs(got - r["paper"]) <= 0.2 * r["paper"])
            if r["figure"] == "max_prop_penalty_kg":
                assert r["holds"][model] == (abs(got - r["paper"]) <= 2.0)
            if r["figure"] == "max_at_month":
                assert r["holds"][model] == (int(got[5:7]) in r["paper"])
    active = {(r["target_inc_deg"], r["figure"]): r["holds"][inc["model"]] for r in rows}
    assert active[(0.5, "max_dv_penalty_m_s")] and active[(0.5, "net_life_extension_months")]
    assert not active[(1.5, "max_at_month")]


def test_evidence_in_the_tables_and_recording(written: Path, products: EsscanProducts) -> None:
    t = pl.read_parquet(written / "tables" / "inclination_penalty.parquet")
    for model in products.inclination.model_dv_penalty_m_s:
        assert f"dv_penalty_{model}_m_s" in t.columns
    active = t[f"dv_penalty_{products.inclination.model}_m_s"].to_numpy()
    np.testing.assert_array_equal(active, t["dv_penalty_m_s"].to_numpy())
    assert t["node_rotation_deg"].max() <= 180.0
    rrd = written / "study.rrd"
    paths = rrd_read.entity_paths(rrd)
    assert "/year/node_rotation_deg" in paths
    assert "/year/dv_penalty_by_model/apogee_then_gso_correction/1_5" in paths
    # the paper's Table 3 period for 1.5°, Jan 22 – Apr 1 2002: 70 days on the zero line
    fav = rrd_read.read_entity(rrd, "/year/dv_penalty_m_s/paper_favourable_1_5")
    assert fav.height == 70
    assert set(rrd_read.column_values(fav, "Scalars:scalars").tolist()) == {0.0}
    assert fav["day_of_year"].min() == 22 and fav["day_of_year"].max() == 91
    notes = rrd_read.column_values(rrd_read.read_entity(rrd, "/notes", static=True), "TextLog:text")
    assert "paper 1.5° max_at_month" in notes[0] and "DOES NOT HOLD" in notes[0]
    s = json.loads((written / "tables" / "summary.json").read_text())
    assert "published" in s["inclination"]

"""AMF ΔV and propellant for targeting a GSO inclination and node (paper: "Higher inclination
targeting in GSO", Figs 10–11, Tables 2–3), with the model stated here because the paper's
AMFS software is not described.

Planes. The orbit normal of inclination i and node Ω is ĥ = (sin i sin Ω, −sin i cos Ω, cos i)
(Vallado 4th ed. Eq. 2-86 inverted); the dihedral angle between the transfer plane and the
target plane is θ = acos(ĥ_TO · ĥ_t).

``crossing_then_circularise`` (default; issue #4):
  1. the plane change is made where the transfer orbit crosses the target plane — the line
     n̂ = ±(ĥ_TO × ĥ_t), the crossing nearer the transfer apogee — by rotating the velocity
     about r̂ through θ: ΔV₁ = 2 v_h sin(θ/2), v_h = h / r the horizontal speed there
     (Vallado 4th ed. Eq. 6-20 with the flight-path angle kept; the orbit's shape and its
     perigee direction in the plane are unchanged);
  2. the orbit, now in the target plane with the same apogee radius, is circularised at
     apogee: ΔV₂ = √(μ/r_a) − v_a (coplanar, Vallado Eq. 6-4 with the apogee speed).
  ΔV = ΔV₁ + ΔV₂. (Impulsive; the real three-burn AMF strategy spreads it over apogees 2, 4
  and 6.)

``apogee_then_gso_correction`` (for comparison; not the issue's model): the AMF stays at the
transfer apogee r_a, so it can only reach planes containing r̂_a. It goes (one combined burn,
Vallado Eq. 6-24) to the plane through r̂_a nearest the target — normal ĥ_t projected
perpendicular to r̂_a — and the residual ε = asin|r̂_a · ĥ_t| (r_a's distance from the target
plane) is removed later in GSO by a pure plane change 2 v_c sin(ε/2). The residual is largest
when the apogee lies 90° from the target's line of nodes, i.e. for a transfer node near 0°/180°
(May–June and November–December launches).

``single_apogee_burn`` (for comparison): one combined burn at apogee from v_a to the circular
speed through the full plane angle, ΔV = √(v_a² + v_c² − 2 v_a v_c cos θ) (Vallado Eq. 6-24).

Why the paper's timing cannot come from the planes alone. Both default and single-burn models
cost a function f(θ) of the plane angle only, increasing in θ. With cos θ = cos i₁ cos i₂ +
sin i₁ sin i₂ cos ΔΩ (spherical law of cosines; Vallado 4th ed. Eq. 6-23), ΔΩ the node
difference, a higher target i₂ is cheaper than the reference i_ref exactly when
cos ΔΩ > cot i₁ (cos i_ref − cos i₂) / (sin i₂ − sin i_ref) (``favourable_half_width_rad``):
for i₁ = 17.72° that is |ΔΩ| < 87–89°, a favourable season of ≈ 5.8 months centred where the
node is at the target, and the largest penalty where ΔΩ = 180° (``node_rotation_rad``). The
paper's 2.3–3.5-month periods and its May–June maximum need a cost that also depends on where
the burns can be made (``apogee_then_gso_correction`` is one such), not on θ alone.

Propellant (issue #4): m_p(ΔV) = m₀ (1 − exp(−ΔV / (I_sp g₀))) (Tsiolkovsky), and the
penalty of a target is m_p(ΔV_ref + ΔV_pen) − m_p(ΔV_ref) — not the rocket equation applied to
the penalty alone.
"""

from __future__ import annotations

import numpy as np

G0_M_S2 = 9.80665  # standard gravity (CGPM 1901; ISO 80000-3)
INCLINATION_MODELS = (
    "crossing_then_circularise",
    "apogee_then_gso_correction",
    "single_apogee_burn",
)


def plane_normal(i_rad, raan_rad) -> np.ndarray:
    """ĥ = (sin i sin Ω, −sin i cos Ω, cos i), shape (..., 3)."""
    i = np.asarray(i_rad, float)
    o = np.asarray(raan_rad, float)
    i, o = np.broadcast_arrays(i, o)
    return np.stack([np.sin(i) * np.sin(o), -np.sin(i) * np.cos(o), np.cos(i)], axis=-1)


def amf_dv_m_s(
    a_m: float,
    e: float,
    argp_rad: float,
    i_to_rad: float,
    raan_to_rad,
    i_target_rad: float,
    node_target_rad: float,
    mu_m3_s2: float,
    model: str = "crossing_then_circularise",
) -> np.ndarray:
    """Total impulsive AMF ΔV from the transfer orbit to the target circular orbit at the
    apogee radius, per transfer RAAN (vectorised over ``raan_to_rad``)."""
    raan = np.atleast_1d(np.asarray(raan_to_rad, float))
    h_to = plane_normal(i_to_rad, raan)
    h_t = plane_normal(i_target_rad, np.full_like(raan, node_target_rad))
    theta = np.arccos(np.clip(np.sum(h_to * h_t, -1), -1.0, 1.0))
    p = a_m * (1.0 - e * e)
    h = np.sqrt(mu_m3_s2 * p)
    r_a = a_m * (1.0 + e)
    v_a = h / r_a
    v_c = np.sqrt(mu_m3_s2 / r_a)
    if model == "single_apogee_burn":
        return np.sqrt(v_a**2 + v_c**2 - 2.0 * v_a * v_c * np.cos(theta))
    if model not in INCLINATION_MODELS:
        raise ValueError(f"inclination model must be one of {INCLINATION_MODELS}, got {model!r}")
    # Perifocal axes of the transfer orbit in ECI (Vallado Alg. 10 columns): P̂ to perigee,
    # Q̂ = ĥ × P̂.
    co, so = np.cos(raan), np.sin(raan)
    cw, sw = np.cos(argp_rad), np.sin(argp_rad)
    ci, si = np.cos(i_to_rad), np.sin(i_to_rad)
    p_hat = np.stack(
        [co * cw - so * sw * ci, so * cw + co * sw * ci, np.full_like(co, sw * si)], -1
    )
    q_hat = np.cross(h_to, p_hat)
    if model == "apogee_then_gso_correction":
        ra_hat = -p_hat
        off = np.sum(ra_hat * h_t, -1)
        reach = h_t - off[..., None] * ra_hat
        reach /= np.linalg.norm(reach, axis=-1, keepdims=True)
        th = np.arccos(np.clip(np.sum(h_to * reach, -1), -1.0, 1.0))
        dv_apogee = np.sqrt(v_a**2 + v_c**2 - 2.0 * v_a * v_c * np.cos(th))
        return dv_apogee + 2.0 * v_c * np.sin(0.5 * np.arcsin(np.abs(off)))
    line = np.cross(h_to, h_t)
    norm = np.linalg.norm(line, axis=-1, keepdims=True)
    # Coplanar (θ = 0): no plane change; any point will do (use apogee).
    line = np.where(norm > 1e-12, line / np.where(norm > 0, norm, 1.0), -p_hat)
    nu = np.arctan2(np.sum(line * q_hat, -1), np.sum(line * p_hat, -1))
    # The crossing nearer apogee (ν = π): take the other end of the line if it is nearer.
    far = np.cos(nu) > 0.0
    nu = np.where(far, nu + np.pi, nu)
    r_x = p / (1.0 + e * np.cos(nu))
    dv1 = 2.0 * (h / r_x) * np.sin(0.5 * theta)
    dv2 = v_c - v_a
    return dv1 + dv2


def node_rotation_rad(raan_to_rad, node_target_rad: float) -> np.ndarray:
    """|ΔΩ| between the transfer node and the target node, wrapped to [0, π]."""
    d = np.mod(np.asarray(raan_to_rad, float) - node_target_rad, 2.0 * np.pi)
    return np.minimum(d, 2.0 * np.pi - d)


def favourable_half_width_rad(i_to_rad: float, i_target_rad: float, i_ref_rad: float) -> float:
    """For any ΔV = f(θ) with f increasing: the target is cheaper than the reference exactly
    when |ΔΩ| < this (module docstring). π when always cheaper, 0 when never."""
    if i_target_rad == i_ref_rad:
        return 0.0
    c = (np.cos(i_ref_rad) - np.cos(i_target_rad)) / (
        np.tan(i_to_rad) * (np.sin(i_target_rad) - np.sin(i_ref_rad))
    )
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def propellant_kg(dv_m_s, m0_kg: float, isp_s: float) -> np.ndarray:
    """m_p(ΔV) = m₀ (1 − exp(−ΔV / (I_sp g₀)))."""
    return m0_kg * (1.0 - np.exp(-np.asarray(dv_m_s, float) / (isp_s * G0_M_S2)))


def propellant_penalty_kg(dv_ref_m_s, dv_pen_m_s, m0_kg: float, isp_s: float) -> np.ndarray:
    """m_p(ΔV_ref + ΔV_pen) − m_p(ΔV_ref)."""
    ref = np.asarray(dv_ref_m_s, float)
    return propellant_kg(ref + np.asarray(dv_pen_m_s, float), m0_kg, isp_s) - propellant_kg(
        ref, m0_kg, isp_s
    )


def cyclic_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True in a cyclic sequence (the year wraps): [(first, last)] indices,
    a run crossing the end reported with first > last. All True → [(0, n − 1)]."""
    m = np.asarray(mask, bool)
    n = m.size
    if n == 0 or not m.any():
        return []
    if m.all():
        return [(0, n - 1)]
    shift = int(np.flatnonzero(~m)[0])  # start the scan just after a False
    rolled = np.roll(m, -shift)
    runs: list[tuple[int, int]] = []
    k = 0
    while k < n:
        if rolled[k]:
            j = k
            while j + 1 < n and rolled[j + 1]:
                j += 1
            runs.append(((k + shift) % n, (j + shift) % n))
            k = j + 1
        else:
            k += 1
    return sorted(runs)

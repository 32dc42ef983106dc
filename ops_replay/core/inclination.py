"""AMF ΔV and propellant for targeting a GSO inclination and node (paper: "Higher inclination
targeting in GSO", Figs 10–11, Tables 2–3), with the model stated here because the paper's
AMFS software is not described.

Planes. The orbit normal of inclination i and node Ω is ĥ = (sin i sin Ω, −sin i cos Ω, cos i)
(Vallado 4th ed. Eq. 2-86 inverted); the dihedral angle between the transfer plane and the
target plane is θ = acos(ĥ_TO · ĥ_t).

``crossing_then_circularise`` (default; issue #4): the AMF is made where the transfer orbit
crosses the target plane — the only place one burn can put the spacecraft in that plane — and
the orbit is then circularised at its apogee.
  1. The crossing is the line n̂ = ±(ĥ_TO × ĥ_t), the end nearer the transfer apogee (true
     anomaly ν_x; for targets of a few tenths to 1.5° it lies up to ~5° from apogee, furthest
     when the nodes are 90° apart). There r_x = p / (1 + e cos ν_x), the transfer orbit's
     radial and horizontal speeds are v_r = (μ/h) e sin ν_x and v_h = h / r_x (Curtis, 3rd
     ed. Eqs 2.48–2.49), and the horizontal directions of the two planes differ by θ.
  2. The burn gives a velocity in the target plane, v₁ = v_r1 r̂ + v_h1 t̂, whose orbit has its
     apogee at R = r_a (the circular target radius): from the vis-viva and angular-momentum
     conservation between r_x and the apsis R, v_r1² = 2μ(1/r_x − 1/R) − v_h1²(1 − r_x²/R²),
     v_r1 taking v_r's sign, with 0 < v_h1 ≤ √(2μR / (r_x (r_x + R))) (r_x the periapsis).
     ΔV₁ = √((v_r1 − v_r)² + v_h1² + v_h² − 2 v_h1 v_h cos θ) (the radial parts subtract,
     the horizontal parts by the law of cosines: the combined plane change of Curtis §6.10
     with a flight-path angle).
  3. Circularisation at that apogee: ΔV₂ = √(μ/R) − r_x v_h1 / R.
  ΔV = min over v_h1 of ΔV₁ + ΔV₂ (a one-dimensional golden-section search, vectorised over
  the launch dates). Where the crossing is at apogee (v_r = 0, r_x = R) it is the single
  combined apogee burn. Off apogee the burn must also deal with the radial speed and the lower
  radius, a cost that grows with the square of the crossing's distance from apogee — largest
  for nodes 90° from the target (June and December launches), and growing faster than the
  target inclination: this is what puts the maximum in May–June and narrows the favourable
  season as the target rises, as the paper's Figs 10–11 and Table 3 show.
  (Impulsive; the real three-burn AMF strategy spreads the ΔV over apogees 2, 4 and 6.)

``crossing_rotation_then_circularise`` (for comparison; a narrower reading of the same words): at
the crossing the velocity is only rotated about r̂ through θ, ΔV₁ = 2 v_h sin(θ/2) (Vallado
Eq. 6-20, flight-path angle kept, orbit shape unchanged), then circularised at apogee,
ΔV₂ = √(μ/r_a) − v_a (Vallado Eq. 6-4). Almost a function of θ alone (see below).

``apogee_then_gso_correction`` (for comparison; not the issue's model): the AMF stays at the
transfer apogee r_a, so it can only reach planes containing r̂_a. It goes (one combined burn,
Vallado Eq. 6-24) to the plane through r̂_a nearest the target — normal ĥ_t projected
perpendicular to r̂_a — and the residual ε = asin|r̂_a · ĥ_t| (r_a's distance from the target
plane) is removed later in GSO by a pure plane change 2 v_c sin(ε/2). The residual is largest
when the apogee lies 90° from the target's line of nodes, i.e. for a transfer node near 0°/180°
(May–June and November–December launches).

``single_apogee_burn`` (for comparison): one combined burn at apogee from v_a to the circular
speed through the full plane angle, ΔV = √(v_a² + v_c² − 2 v_a v_c cos θ) (Vallado Eq. 6-24).

Why the paper's timing cannot come from the planes alone. The single-burn model costs a
function f(θ) of the plane angle only, increasing in θ (the rotation model nearly so). With
cos θ = cos i₁ cos i₂ + sin i₁ sin i₂ cos ΔΩ (spherical law of cosines for the angle between
two orbit planes; Curtis, Orbital Mechanics for Engineering Students, 3rd ed. §6.10), ΔΩ the
node difference, a higher target i₂ is cheaper than the reference i_ref exactly when
cos ΔΩ > cot i₁ (cos i_ref − cos i₂) / (sin i₂ − sin i_ref) (``favourable_half_width_rad``):
for i₁ = 17.72° that is |ΔΩ| < 87–89°, a favourable season of ≈ 5.8 months centred where the
node is at the target, and the largest penalty where ΔΩ = 180° (``node_rotation_rad``). The
paper's 2.3–3.5-month periods and its May–June maximum need a cost that also depends on where
the burn can be made — as the default model's does (and ``apogee_then_gso_correction``'s).

Propellant (issue #4): m_p(ΔV) = m₀ (1 − exp(−ΔV / (I_sp g₀))) (Tsiolkovsky), and the
penalty of a target is m_p(ΔV_ref + ΔV_pen) − m_p(ΔV_ref) — not the rocket equation applied to
the penalty alone.
"""

from __future__ import annotations

import numpy as np

G0_M_S2 = 9.80665  # standard gravity (CGPM 1901; ISO 80000-3)
INCLINATION_MODELS = (
    "crossing_then_circularise",
    "crossing_rotation_then_circularise",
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
    p_hat, _ = _perifocal_axes(raan, argp_rad, i_to_rad)
    if model == "apogee_then_gso_correction":
        ra_hat = -p_hat
        off = np.sum(ra_hat * h_t, -1)
        reach = h_t - off[..., None] * ra_hat
        reach /= np.linalg.norm(reach, axis=-1, keepdims=True)
        th = np.arccos(np.clip(np.sum(h_to * reach, -1), -1.0, 1.0))
        dv_apogee = np.sqrt(v_a**2 + v_c**2 - 2.0 * v_a * v_c * np.cos(th))
        return dv_apogee + 2.0 * v_c * np.sin(0.5 * np.arcsin(np.abs(off)))
    nu = crossing_true_anomaly_rad(argp_rad, i_to_rad, raan, i_target_rad, node_target_rad)
    r_x = p / (1.0 + e * np.cos(nu))
    v_h = h / r_x
    if model == "crossing_rotation_then_circularise":
        return 2.0 * v_h * np.sin(0.5 * theta) + (v_c - v_a)
    v_r = (mu_m3_s2 / h) * e * np.sin(nu)
    return _crossing_burn_dv(r_x, v_r, v_h, theta, r_a, mu_m3_s2)


def _perifocal_axes(raan: np.ndarray, argp_rad: float, i_rad: float):
    """P̂ (to perigee) and Q̂ = ĥ × P̂ in ECI (Vallado 4th ed. Alg. 10, the rotation's columns)."""
    co, so = np.cos(raan), np.sin(raan)
    cw, sw = np.cos(argp_rad), np.sin(argp_rad)
    ci, si = np.cos(i_rad), np.sin(i_rad)
    p_hat = np.stack(
        [co * cw - so * sw * ci, so * cw + co * sw * ci, np.full_like(co, sw * si)], -1
    )
    q_hat = np.stack(
        [-co * sw - so * cw * ci, -so * sw + co * cw * ci, np.full_like(co, cw * si)], -1
    )
    return p_hat, q_hat


def crossing_true_anomaly_rad(
    argp_rad: float, i_to_rad: float, raan_to_rad, i_target_rad: float, node_target_rad: float
) -> np.ndarray:
    """True anomaly of the transfer orbit where it crosses the target plane, at the end of the
    line n̂ = ±(ĥ_TO × ĥ_t) nearer apogee (ν = π when the planes coincide)."""
    raan = np.atleast_1d(np.asarray(raan_to_rad, float))
    h_to = plane_normal(i_to_rad, raan)
    h_t = plane_normal(i_target_rad, np.full_like(raan, node_target_rad))
    p_hat, q_hat = _perifocal_axes(raan, argp_rad, i_to_rad)
    line = np.cross(h_to, h_t)
    norm = np.linalg.norm(line, axis=-1, keepdims=True)
    line = np.where(norm > 1e-12, line / np.where(norm > 0, norm, 1.0), -p_hat)
    nu = np.arctan2(np.sum(line * q_hat, -1), np.sum(line * p_hat, -1))
    return np.mod(np.where(np.cos(nu) > 0.0, nu + np.pi, nu), 2.0 * np.pi)


_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)


def _crossing_burn_cost(v_h1, r_x, v_r, v_h, theta, big_r: float, mu_m3_s2: float):
    """ΔV₁ + ΔV₂ of the default model for a post-burn horizontal speed ``v_h1`` (module
    docstring, steps 2–3); NaN outside 0 < v_h1 ≤ the periapsis speed."""
    q = 2.0 * mu_m3_s2 * (1.0 / r_x - 1.0 / big_r) - v_h1**2 * (1.0 - (r_x / big_r) ** 2)
    v_r1 = np.copysign(np.sqrt(np.maximum(q, 0.0)), v_r)
    dv1 = np.sqrt(
        np.maximum((v_r1 - v_r) ** 2 + v_h1**2 + v_h**2 - 2.0 * v_h1 * v_h * np.cos(theta), 0.0)
    )
    dv2 = np.sqrt(mu_m3_s2 / big_r) - r_x * v_h1 / big_r
    return np.where(q >= -1e-9 * mu_m3_s2 / r_x, dv1 + dv2, np.nan)


def _crossing_burn_speed_limit(r_x, big_r: float, mu_m3_s2: float):
    """The largest v_h1 whose orbit still reaches R: r_x its periapsis (v_r1 = 0)."""
    return np.sqrt(2.0 * mu_m3_s2 * big_r / (r_x * (r_x + big_r)))


def _crossing_burn_dv(r_x, v_r, v_h, theta, big_r: float, mu_m3_s2: float) -> np.ndarray:
    """min over v_h1 ∈ (0, v_max] by golden-section search (Press et al., Numerical Recipes
    3rd ed. §10.2), all launch dates at once: one new cost per step, the other interior point
    kept; 90 steps shrink the bracket by 0.618⁹⁰ ≈ 1e-19."""
    hi = _crossing_burn_speed_limit(r_x, big_r, mu_m3_s2)
    lo = 0.5 * np.minimum(v_h, hi)  # the optimum lies near the circular speed, far above this

    def f(x):
        return _crossing_burn_cost(x, r_x, v_r, v_h, theta, big_r, mu_m3_s2)

    a, b = lo, hi
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(90):
        left = fc <= fd  # the minimum is in [a, d]: d ← c, and a new c; else in [c, b]
        a, b = np.where(left, a, c), np.where(left, d, b)
        new = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
        f_new = f(new)
        c, d = np.where(left, new, d), np.where(left, c, new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
    x = 0.5 * (a + b)
    # the bracket's upper end is a valid candidate too (the optimum may sit at v_max)
    return np.fmin(f(x), f(hi))


def node_rotation_rad(raan_to_rad, node_target_rad: float) -> np.ndarray:
    """|ΔΩ| between the transfer node and the target node, wrapped to [0, π]."""
    d = np.mod(np.asarray(raan_to_rad, float) - node_target_rad, 2.0 * np.pi)
    return np.minimum(d, 2.0 * np.pi - d)


def favourable_half_width_rad(i_to_rad: float, i_target_rad: float, i_ref_rad: float) -> float:
    """For any ΔV = f(θ) with f increasing: the target is cheaper than the reference exactly
    when |ΔΩ| < this (module docstring). π when always cheaper, 0 when never."""
    if i_target_rad == i_ref_rad:
        return 0.0
    # An equatorial transfer orbit (i_to = 0) divides by zero: c is ±∞, its limit, and the
    # clip takes it to 0 or π (found by running a scenario at its bound, issue #12).
    with np.errstate(divide="ignore"):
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

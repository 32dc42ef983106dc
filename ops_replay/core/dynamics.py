"""Equations of motion in the lift-off ECI frame and the numerical truth propagator.

r̈ = a_2body + a_J2 + a_drag, with
- two-body: a = -μ r / r³ (Vallado 4th ed. Eq. 1-14);
- J2 (zonal, about the ECI z axis = rotation pole; Vallado 4th ed. Eq. 8-30):
  a = -(3/2) J2 μ R²/r⁵ · (x (1 - 5z²/r²), y (1 - 5z²/r²), z (3 - 5z²/r²));
- drag in a co-rotating atmosphere (Vallado 4th ed. Eq. 8-28):
  a = -½ ρ(h) (C_d A/m) |v_rel| v_rel, v_rel = v - ω_E × r, ρ from Table 8-4 (``atmosphere``).
  The height for the density is h ≈ r - a (1 - f sin²φ') with φ' the geocentric latitude: the
  ellipsoidal height to O(f²) (≤ 25 m error at 200 km; ρ moves by < 0.1 %).

The propagator is scipy's DOP853 (Hairer's 8th-order Dormand–Prince) at tight tolerances, with
its dense output kept so that events can be refined between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .atmosphere import density_kg_m3
from .constants import WGS84


@dataclass(frozen=True)
class ForceModel:
    """What acts on the vehicle.

    ``j2 = 0`` and ``ballistic_coefficient_m2_kg = 0`` switch those terms off.
    """

    mu_m3_s2: float = WGS84.mu_m3_s2
    re_m: float = WGS84.a_m
    j2: float = WGS84.j2
    flattening: float = WGS84.f
    omega_rad_s: float = WGS84.omega_rad_s
    ballistic_coefficient_m2_kg: float = 0.0  # C_d A / m; 0 = no drag

    @property
    def name(self) -> str:
        parts = ["two_body" if self.j2 == 0.0 else "j2"]
        if self.ballistic_coefficient_m2_kg > 0.0:
            parts.append("drag")
        return "_".join(parts)


class PropagationError(RuntimeError):
    """The integrator gave up (a state that falls into the Earth, a force model out of any
    physical range): bad input reaching the numerics, which the pipeline reports in one line."""


def acceleration(r_m, v_m_s, model: ForceModel) -> np.ndarray:
    """Total acceleration for state(s) (..., 3) in ECI — vectorised form of :func:`_rhs`."""
    r = np.asarray(r_m, float)
    v = np.asarray(v_m_s, float)
    rn2 = np.sum(r * r, axis=-1, keepdims=True)
    rn = np.sqrt(rn2)
    a = -model.mu_m3_s2 * r / (rn2 * rn)
    if model.j2:
        z2 = r[..., 2:3] ** 2 / rn2
        k = -1.5 * model.j2 * model.mu_m3_s2 * model.re_m**2 / (rn2 * rn2 * rn)
        c = np.concatenate([1 - 5 * z2, 1 - 5 * z2, 3 - 5 * z2], axis=-1)
        a = a + k * r * c
    if model.ballistic_coefficient_m2_kg > 0.0:
        w = model.omega_rad_s
        vrel = v - w * np.stack([-r[..., 1], r[..., 0], np.zeros_like(r[..., 0])], axis=-1)
        sphi2 = r[..., 2:3] ** 2 / rn2
        h = rn - model.re_m * (1.0 - model.flattening * sphi2)
        from .atmosphere import density_kg_m3_array

        rho = density_kg_m3_array(h)
        a = (
            a
            - 0.5
            * rho
            * model.ballistic_coefficient_m2_kg
            * np.linalg.norm(vrel, axis=-1, keepdims=True)
            * vrel
        )
    return a


def _rhs_factory(model: ForceModel):
    """Scalar right-hand side (plain floats: ~10× faster than numpy on a 6-vector)."""
    mu = model.mu_m3_s2
    kj2 = -1.5 * model.j2 * mu * model.re_m**2
    bc = model.ballistic_coefficient_m2_kg
    w = model.omega_rad_s
    re = model.re_m
    fl = model.flattening
    sqrt = math.sqrt

    def rhs(_t, y):
        x, yy, z, vx, vy, vz = y
        r2 = x * x + yy * yy + z * z
        r = sqrt(r2)
        g = -mu / (r2 * r)
        ax, ay, az = g * x, g * yy, g * z
        if kj2:
            zr2 = z * z / r2
            k = kj2 / (r2 * r2 * r)
            cxy = k * (1.0 - 5.0 * zr2)
            ax += cxy * x
            ay += cxy * yy
            az += k * (3.0 - 5.0 * zr2) * z
        if bc > 0.0:
            ux, uy, uz = vx + w * yy, vy - w * x, vz
            h = r - re * (1.0 - fl * z * z / r2)
            d = -0.5 * density_kg_m3(h) * bc * sqrt(ux * ux + uy * uy + uz * uz)
            ax += d * ux
            ay += d * uy
            az += d * uz
        return np.array([vx, vy, vz, ax, ay, az])

    return rhs


@dataclass(frozen=True)
class Propagation:
    """A propagated trajectory: samples on the requested grid and the dense solution."""

    t_s: np.ndarray
    r_eci_m: np.ndarray
    v_eci_m_s: np.ndarray
    sol: object  # scipy OdeSolution (dense output), callable on t
    model: ForceModel
    nfev: int

    def state_at(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """ECI state at arbitrary times inside the span, from the dense output."""
        y = np.asarray(self.sol(np.asarray(t_s, float)))
        return y[:3].T, y[3:].T


def propagate(
    r0_eci_m, v0_eci_m_s, t_s, model: ForceModel, rtol: float = 1e-12, atol_m: float = 1e-6
) -> Propagation:
    """Integrate from (t_s[0], r0, v0) and sample at every t_s (increasing)."""
    t = np.asarray(t_s, float)
    y0 = np.concatenate([np.asarray(r0_eci_m, float), np.asarray(v0_eci_m_s, float)])
    # Velocity tolerance scaled by the orbit's own rate (~1e-3 /s) so both halves are equally tight.
    atol = np.array([atol_m] * 3 + [atol_m * 1e-3] * 3)
    res = solve_ivp(
        _rhs_factory(model),
        (t[0], t[-1]),
        y0,
        method="DOP853",
        t_eval=t,
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )
    if not res.success:  # pragma: no cover - the integrator reports its own failure
        raise PropagationError(f"propagation failed: {res.message}")
    return Propagation(t, res.y[:3].T.copy(), res.y[3:].T.copy(), res.sol, model, int(res.nfev))

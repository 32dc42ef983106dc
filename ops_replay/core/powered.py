"""A finite upper-stage burn (PS4) along the inertial velocity, cut off on a target apogee.

Model (Curtis, *Orbital Mechanics for Engineering Students*, 3rd ed., §11.3–11.6, the
equations of a gravity-turn / tangential finite burn; Vallado 4th ed. §6.2 on finite burns):

    ṙ = v
    v̇ = a_grav(r, v) + (F / m) v̂           thrust along the inertial velocity, v̂ = v / |v|
    ṁ = -F / (Isp g₀)                       constant thrust and Isp (Curtis Eq. 11.30)

with g₀ = 9.80665 m/s² (the standard gravity of the Isp definition, CGPM 1901) and a_grav the
project's :func:`ops_replay.core.dynamics.acceleration` terms (two-body + J2 about the lift-off
frame's z axis, plus drag when the force model carries a ballistic coefficient — above 200 km
it is below 1e-5 m/s², five orders under the 3–6 m/s² of thrust, and the coast's C_d A/m is
kept as given: the burn's result moves by < 1 mm/s). The state [r, v, m] is integrated with
scipy's DOP853 at rtol 1e-12.

Cut-off: the first time the osculating apogee radius r_a = a (1 + e) (two-body elements of the
current state, Vallado 4th ed. Eq. 2-78 / Alg. 9) rises through the target — a scipy event with
``direction = +1``, located by scipy's Brent search on the dense output to ~1e-12 relative
(far below 1 ms). The stage then coasts (``dynamics.propagate``) to separation at a given
flight time and, optionally, further (for visibility after separation).

Ideal rocket equation check (Curtis Eq. 11.31): Δv = Isp g₀ ln(m₀ / m_f) equals the integral
of F/m over the burn; the tests hold the integration to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .dynamics import ForceModel, Propagation, _rhs_factory, propagate
from .kepler import Elements, elements_from_state

__all__ = [
    "G0_M_S2",
    "BurnError",
    "PoweredFlight",
    "apogee_radius_m",
    "burn_to_cutoff",
    "fly_ps4",
    "mass_flow_kg_s",
]

G0_M_S2 = 9.80665
"""Standard gravity (3rd CGPM, 1901), the g₀ of the specific impulse."""


class BurnError(ValueError):
    """The burn cannot be flown as stated from the given state: the target apogee is not
    reached before the burn's time or propellant runs out, the ignition orbit is already past
    it, or separation precedes cut-off. Bad input (the scenario's burn or state), not a bug."""


def mass_flow_kg_s(thrust_n: float, isp_s: float) -> float:
    """ṁ = F / (Isp g₀) (Curtis 3rd ed. Eq. 11.30)."""
    return thrust_n / (isp_s * G0_M_S2)


def apogee_radius_m(r_m, v_m_s, mu: float) -> float:
    """Osculating apogee radius r_a = a (1 + e) of one state (two-body; Vallado Eq. 2-78):
    energy ε = v²/2 - μ/r, a = -μ / (2ε), p = h²/μ, e = sqrt(1 - p/a). For a hyperbolic or
    parabolic state (ε ≥ 0) the apogee is infinite: +inf."""
    x, y, z, vx, vy, vz = (float(q) for q in (*r_m, *v_m_s))
    r = math.sqrt(x * x + y * y + z * z)
    energy = 0.5 * (vx * vx + vy * vy + vz * vz) - mu / r
    if energy >= 0.0:
        return math.inf
    a = -mu / (2.0 * energy)
    hx, hy, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    p = (hx * hx + hy * hy + hz * hz) / mu
    e = math.sqrt(max(0.0, 1.0 - p / a))
    return a * (1.0 + e)


@dataclass(frozen=True)
class PoweredFlight:
    """A burn from ignition to cut-off, then a coast through separation (lift-off ECI, SI).

    ``t_s`` is the requested grid (flight time, inside [t_ign, t_end]); ``thrust_dir_eci`` is
    the unit thrust direction on the grid (zero after cut-off); ``mass_kg`` the vehicle mass
    (constant after cut-off). ``state_at`` evaluates the dense solution anywhere in
    [t_ign, t_end] (burn segment before cut-off, coast after).
    """

    t_ignition_s: float
    t_cutoff_s: float
    t_separation_s: float
    t_end_s: float
    mass_ignition_kg: float
    mass_cutoff_kg: float
    thrust_n: float
    isp_s: float
    r_cutoff_eci_m: np.ndarray
    v_cutoff_eci_m_s: np.ndarray
    r_separation_eci_m: np.ndarray
    v_separation_eci_m_s: np.ndarray
    elements_cutoff: Elements
    elements_separation: Elements
    t_s: np.ndarray
    r_eci_m: np.ndarray
    v_eci_m_s: np.ndarray
    mass_kg: np.ndarray
    thrust_dir_eci: np.ndarray
    burn_sol: Callable  # scipy OdeSolution of [r, v, m] on [t_ign, t_cutoff]
    coast: Propagation  # cut-off → t_end
    nfev: int

    @property
    def burn_duration_s(self) -> float:
        return self.t_cutoff_s - self.t_ignition_s

    @property
    def ideal_dv_m_s(self) -> float:
        """Δv = Isp g₀ ln(m₀/m_f) (Curtis Eq. 11.31)."""
        return self.isp_s * G0_M_S2 * math.log(self.mass_ignition_kg / self.mass_cutoff_kg)

    def state_at(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """ECI (r, v) at flight times (scalar or (N,)), from the dense solutions."""
        t = np.atleast_1d(np.asarray(t_s, float))
        r = np.empty((t.size, 3))
        v = np.empty((t.size, 3))
        burn = t <= self.t_cutoff_s
        if burn.any():
            y = np.asarray(self.burn_sol(t[burn])).reshape(7, -1)
            r[burn], v[burn] = y[:3].T, y[3:6].T
        if (~burn).any():
            r[~burn], v[~burn] = self.coast.state_at(t[~burn])
        return r, v


def _burn_rhs(model: ForceModel, thrust_n: float, mdot_kg_s: float):
    grav = _rhs_factory(model)
    sqrt = math.sqrt

    def rhs(t, y):
        d = grav(t, y[:6])
        vx, vy, vz, m = y[3], y[4], y[5], y[6]
        k = thrust_n / (m * sqrt(vx * vx + vy * vy + vz * vz))  # (F/m) / |v|
        d[3] += k * vx
        d[4] += k * vy
        d[5] += k * vz
        return np.append(d, -mdot_kg_s)

    return rhs


def burn_to_cutoff(
    r_eci_m,
    v_eci_m_s,
    t_ign_s: float,
    thrust_n: float,
    isp_s: float,
    mass_kg: float,
    target_apogee_radius_m: float,
    model: ForceModel,
    max_burn_s: float = 3000.0,
    rtol: float = 1e-12,
    atol_m: float = 1e-6,
):
    """The burn alone: (t_cutoff_s, [r, v, m] at cut-off, dense solution, nfev).

    Raises :class:`BurnError` if the target is not reached within ``max_burn_s`` or before the
    mass would run out (the span is capped at 0.999 m₀/ṁ), or if the ignition orbit already
    reaches the target.
    """
    mu = model.mu_m3_s2
    mdot = mass_flow_kg_s(thrust_n, isp_s)
    y0 = np.concatenate([np.asarray(r_eci_m, float), np.asarray(v_eci_m_s, float), [mass_kg]])
    if apogee_radius_m(y0[:3], y0[3:6], mu) >= target_apogee_radius_m:
        raise BurnError("the ignition orbit's apogee is already at or above the target")

    def cutoff(_t, y):
        return apogee_radius_m(y[:3], y[3:6], mu) - target_apogee_radius_m

    cutoff.terminal = True
    cutoff.direction = 1.0
    span = min(max_burn_s, 0.999 * mass_kg / mdot)
    atol = np.array([atol_m] * 3 + [atol_m * 1e-3] * 3 + [1e-9])
    res = solve_ivp(
        _burn_rhs(model, thrust_n, mdot),
        (float(t_ign_s), float(t_ign_s) + span),
        y0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
        events=cutoff,
    )
    if not res.success or res.status != 1 or len(res.t_events[0]) == 0:
        raise BurnError(
            f"target apogee radius {target_apogee_radius_m:.0f} m not reached within "
            f"{span:.0f} s of burn"
        )
    return float(res.t_events[0][0]), np.asarray(res.y_events[0][0], float), res.sol, res.nfev


def fly_ps4(
    r_eci_m,
    v_eci_m_s,
    t_ign_s: float,
    thrust_n: float,
    isp_s: float,
    mass_kg: float,
    target_apogee_radius_m: float,
    t_sep_s: float,
    t_grid_s,
    model: ForceModel,
    t_end_s: float | None = None,
    max_burn_s: float = 3000.0,
    rtol: float = 1e-12,
    atol_m: float = 1e-6,
) -> PoweredFlight:
    """Fly the burn from the ignition state (r, v at ``t_ign_s``, lift-off ECI) to the cut-off
    on ``target_apogee_radius_m`` (a radius: R_e + apogee height), then coast to separation at
    ``t_sep_s`` and on to ``t_end_s`` (default: separation). ``t_grid_s`` is sampled.

    Raises :class:`BurnError` if the target is not reached before burn-out of ``max_burn_s`` or
    propellant (mass to zero), or if separation precedes cut-off — never a silent clamp.
    """
    mu = model.mu_m3_s2
    t_end = float(t_sep_s if t_end_s is None else t_end_s)
    t_co, y_co, sol, nfev = burn_to_cutoff(
        r_eci_m,
        v_eci_m_s,
        t_ign_s,
        thrust_n,
        isp_s,
        mass_kg,
        target_apogee_radius_m,
        model,
        max_burn_s=max_burn_s,
        rtol=rtol,
        atol_m=atol_m,
    )
    if t_sep_s <= t_co:
        raise BurnError(f"separation at {t_sep_s} s is not after cut-off at {t_co:.3f} s")
    coast_t = np.unique(np.concatenate([[t_co], [float(t_sep_s)], [t_end]]))
    coast = propagate(y_co[:3], y_co[3:6], coast_t, model, rtol=rtol, atol_m=atol_m)
    i_sep = int(np.flatnonzero(coast_t == float(t_sep_s))[0])
    r_sep, v_sep = coast.r_eci_m[i_sep], coast.v_eci_m_s[i_sep]

    t = np.asarray(t_grid_s, float)
    burn = t <= t_co
    r = np.empty((t.size, 3))
    v = np.empty((t.size, 3))
    m = np.full(t.size, y_co[6])
    thrust_dir = np.zeros((t.size, 3))
    if burn.any():
        y = sol(t[burn])
        r[burn], v[burn], m[burn] = y[:3].T, y[3:6].T, y[6]
        thrust_dir[burn] = v[burn] / np.linalg.norm(v[burn], axis=1, keepdims=True)
    if (~burn).any():
        r[~burn], v[~burn] = coast.state_at(t[~burn])
    return PoweredFlight(
        t_ignition_s=float(t_ign_s),
        t_cutoff_s=t_co,
        t_separation_s=float(t_sep_s),
        t_end_s=t_end,
        mass_ignition_kg=float(mass_kg),
        mass_cutoff_kg=float(y_co[6]),
        thrust_n=float(thrust_n),
        isp_s=float(isp_s),
        r_cutoff_eci_m=y_co[:3].copy(),
        v_cutoff_eci_m_s=y_co[3:6].copy(),
        r_separation_eci_m=r_sep.copy(),
        v_separation_eci_m_s=v_sep.copy(),
        elements_cutoff=elements_from_state(y_co[:3], y_co[3:6], mu),
        elements_separation=elements_from_state(r_sep, v_sep, mu),
        t_s=t,
        r_eci_m=r,
        v_eci_m_s=v,
        mass_kg=m,
        thrust_dir_eci=thrust_dir,
        burn_sol=sol,
        coast=coast,
        nfev=int(nfev + coast.nfev),
    )

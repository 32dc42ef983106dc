"""The KALPANA case tab's 3-D camera (ops_replay.sinks.rerun.esscan.orbit_eye) frames the
whole transfer orbit and the Earth: every point within 25° of the line of sight (Rerun's
default vertical field of view is ≈ 55°, so ± 27°), the eye above the orbit plane."""

import numpy as np

from ops_replay.sinks.rerun.esscan import orbit_eye


def _rot(axis: int, angle_deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    i, j = [k for k in range(3) if k != axis]
    m = np.eye(3)
    m[i, i] = m[j, j] = c
    m[i, j], m[j, i] = -s, s
    return m


def _gto_km(inc_deg: float, raan_deg: float, argp_deg: float) -> np.ndarray:
    """A 200 km × 35,786 km transfer orbit (a = 24,371 km, e = 0.7306): the conic
    r = p/(1 + e cos ν) in the perifocal frame, turned by R3(Ω) R1(i) R3(ω) (Vallado Eq. 2-98)."""
    a, e = 24_371.0, 0.7306
    nu = np.radians(np.linspace(0.0, 360.0, 721))
    r = a * (1 - e * e) / (1 + e * np.cos(nu))
    pf = np.stack([r * np.cos(nu), r * np.sin(nu), np.zeros_like(nu)], axis=1)
    return pf @ (_rot(2, raan_deg) @ _rot(0, inc_deg) @ _rot(2, argp_deg)).T


def test_the_whole_orbit_and_the_earth_in_view():
    for inc, raan, argp in ((19.0, 30.0, 178.0), (7.0, 250.0, 0.0), (28.5, 120.0, 90.0)):
        r = _gto_km(inc, raan, argp)
        eye = orbit_eye(r)
        pos = np.array(eye.position.as_arrow_array().to_pylist()[0])
        target = np.array(eye.look_target.as_arrow_array().to_pylist()[0])
        sight = (target - pos) / np.linalg.norm(target - pos)
        pts = np.vstack([r, np.zeros((1, 3))])  # the orbit and the Earth's centre
        to_pts = (pts - pos) / np.linalg.norm(pts - pos, axis=1, keepdims=True)
        off_axis_deg = np.degrees(np.arccos(np.clip(to_pts @ sight, -1.0, 1.0)))
        assert off_axis_deg.max() < 25.0, (inc, raan, argp, off_axis_deg.max())
        normal = np.cross(r[0], r[180])
        normal *= np.sign(normal[2])
        assert (pos - target) @ normal > 0  # seen from above the orbit plane
        assert np.linalg.norm(pos) > 45_000  # outside the orbit, not inside it

"""Interpolation of sampled ephemerides (CCSDS OEM ``INTERPOLATION`` = LAGRANGE, HERMITE or
LINEAR, 502.0-B-3 Table 5-3) on a sliding window of nodes around each query time.

``INTERPOLATION_DEGREE`` d is read as Orekit reads it: a window of n = d + 1 nodes (its
``OemParserTest`` asserts 3 interpolation samples for degree 2), centred on the query where the
ephemeris allows (shifted inward at its ends).

- Lagrange (Burden & Faires, *Numerical Analysis* 9th ed., §3.1, Eq. 3.1 and Theorem 3.2): the
  polynomial of degree n − 1 through the n nodes, P(t) = Σⱼ yⱼ Lⱼ(t), Lⱼ(t) = Πₘ≠ⱼ (t − tₘ) /
  (tⱼ − tₘ); positions and velocities are interpolated each from their own samples. LINEAR is
  Lagrange with n = 2.
- Hermite (Burden & Faires §3.4, Theorem 3.9): the polynomial of degree 2n − 1 matching the
  positions and their derivatives (the velocities) at the n nodes,
  H(t) = Σⱼ [1 − 2 (t − tⱼ) Lⱼ′(tⱼ)] Lⱼ(t)² yⱼ + Σⱼ (t − tⱼ) Lⱼ(t)² y′ⱼ; the velocity is H′(t)
  (as Orekit's Hermite interpolator gives it from positions and velocities).

Times are float seconds from a reference (callers subtract it: 1e5 s spans keep 1e-11 s).
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite", "lagrange", "window_starts"]


def window_starts(t_nodes: np.ndarray, t: np.ndarray, n: int) -> np.ndarray:
    """Index of the first of ``n`` consecutive nodes around each query time: centred (the
    query between nodes n//2 − 1 and n//2 of the window), clipped to the ephemeris."""
    if n > len(t_nodes):
        raise ValueError(f"{n} nodes asked of an ephemeris of {len(t_nodes)}")
    i = np.searchsorted(t_nodes, t, side="right") - 1
    return np.clip(i - (n - 1) // 2, 0, len(t_nodes) - n)


def _basis(x_nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lⱼ(x), Lⱼ′(x) (Q, n) and Lⱼ′(xⱼ) (Q, n) for windows ``x_nodes`` (Q, n)."""
    q, n = x_nodes.shape
    denom = x_nodes[:, :, None] - x_nodes[:, None, :]  # (Q, j, m) = x_j - x_m
    eye = np.eye(n, dtype=bool)
    denom[:, eye] = 1.0
    ratio = (x[:, None, None] - x_nodes[:, None, :]) / denom  # (x - x_m) / (x_j - x_m)
    ratio[:, eye] = 1.0
    big_l = ratio.prod(axis=2)
    dl = np.zeros((q, n))
    for k in range(n):
        r = ratio.copy()
        r[:, :, k] = 1.0
        term = r.prod(axis=2) / denom[:, :, k]
        term[:, k] = 0.0
        dl += term
    inv = 1.0 / denom
    inv[:, eye] = 0.0
    dl_at_node = inv.sum(axis=2)  # Lⱼ′(xⱼ) = Σₘ≠ⱼ 1 / (xⱼ − xₘ)
    return big_l, dl, dl_at_node


def lagrange(t_nodes: np.ndarray, y_nodes: np.ndarray, t: np.ndarray, n: int) -> np.ndarray:
    """Lagrange interpolation on windows of ``n`` nodes: y (N, k) at times t (Q,) → (Q, k)."""
    t_nodes, t = np.asarray(t_nodes, float), np.asarray(t, float)
    s = window_starts(t_nodes, t, n)
    idx = s[:, None] + np.arange(n)
    big_l, _, _ = _basis(t_nodes[idx], t)
    return np.einsum("qj,qjk->qk", big_l, np.asarray(y_nodes, float)[idx])


def hermite(
    t_nodes: np.ndarray, y_nodes: np.ndarray, dy_nodes: np.ndarray, t: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Hermite interpolation on windows of ``n`` nodes with values and derivatives: (H(t),
    H′(t)), each (Q, k)."""
    t_nodes, t = np.asarray(t_nodes, float), np.asarray(t, float)
    s = window_starts(t_nodes, t, n)
    idx = s[:, None] + np.arange(n)
    xn = t_nodes[idx]
    big_l, dl, c = _basis(xn, t)
    dx = t[:, None] - xn
    a = (1.0 - 2.0 * dx * c) * big_l**2
    da = -2.0 * c * big_l**2 + (1.0 - 2.0 * dx * c) * 2.0 * big_l * dl
    b = dx * big_l**2
    db = big_l**2 + dx * 2.0 * big_l * dl
    y, dy = np.asarray(y_nodes, float)[idx], np.asarray(dy_nodes, float)[idx]
    value = np.einsum("qj,qjk->qk", a, y) + np.einsum("qj,qjk->qk", b, dy)
    deriv = np.einsum("qj,qjk->qk", da, y) + np.einsum("qj,qjk->qk", db, dy)
    return value, deriv

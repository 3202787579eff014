"""The linearised stroke (the paper's Eq. 6-7, MODEL.md) and its small-stroke displacement.

For small strokes C_θ ≈ k (α/2 - θ) with k = 6γ (k(0) = 6 for every drag ratio), so
θ̇ + k θ = k α/2, and for the paper's stroke α = α0/2 (1 + sin t) the periodic solution is

    θ(t) = α0/4 + α0 k / (4 (1 + k²)) · (k sin t - cos t)                       (Eq. 7)

an ellipse in the (α, θ) plane, traversed counter-clockwise, enclosing π α0² k / (8 (1 + k²)),
largest at k = 1 (γ = 1/6). The exact cycle differs from it by O(α0³) (the cubic terms of
sin and the α² term of the rotation rate), i.e. by O(α0²) relative to its size.

Displacement per period (lengths L): `displacement` integrates the exact curls cos θ·b(α),
sin θ·b(α) over the ellipse (Stokes's theorem); `displacement_leading` is its leading order
for small α0, from b(α) ≈ b1 α, cos θ ≈ 1, sin θ ≈ θ and the ellipse's moments:

    Δx' ≈ b1 · A · α0/2,     Δy' ≈ b1 · A · α0² (1/8 + k² / (32 (1 + k²)))

with A the enclosed area and b1 = (1/ε + 1 - 2ε)/8 (= 1/4 at the paper's ε = η∥/η⊥ = 1/2).
"""

from __future__ import annotations

import math

import numpy as np

from . import geometry
from ._validate import TWO_PI, drag_ratio as _check_ratio, positive, real
from .strokes import Sinusoid

#: The small-stroke rotation rate per unit γ, C_θ ≈ 6γ (α/2 - θ) (Eq. 6).
K_PER_GAMMA = 6.0


def _alpha0(alpha0) -> float:
    return real("alpha0", alpha0, lo=0.0, hi=TWO_PI)


def rate(gamma) -> float:
    """k = 6γ, the linearised relaxation rate of θ towards α/2 (Eq. 6), per 1/σ."""
    return K_PER_GAMMA * positive("gamma", gamma)


def theta(t, alpha0, gamma):
    """θ(t) of the linearised limit cycle for α = α0/2 (1 + sin t) (paper Eq. 7), radians.
    t: time(s) in 1/σ, array-like (a float for a scalar)."""
    a0, k = _alpha0(alpha0), rate(gamma)
    tt = np.asarray(t, dtype=float)
    th = a0 / 4 + a0 * k / (4 * (1 + k * k)) * (k * np.sin(tt) - np.cos(tt))
    return float(th) if th.ndim == 0 else th


def alpha(t, alpha0):
    """α(t) = α0/2 (1 + sin t), the paper's stroke, radians."""
    a0 = _alpha0(alpha0)
    al = a0 / 2 * (1 + np.sin(np.asarray(t, dtype=float)))
    return float(al) if al.ndim == 0 else al


def area(alpha0, gamma) -> float:
    """Area enclosed by the linearised cycle in (α, θ): π α0² k / (8 (1 + k²)), k = 6γ, rad²;
    largest at γ = 1/6."""
    a0, k = _alpha0(alpha0), rate(gamma)
    return math.pi * a0 * a0 * k / (8 * (1 + k * k))


def b1(drag_ratio=0.5) -> float:
    """b'(0), the slope of b(α) = a(α) + r'(α) at α = 0: (1/ε + 1 - 2ε)/8 (1/4 for ε = 1/2)."""
    e = _check_ratio(drag_ratio)
    return (1 / e + 1 - 2 * e) / 8


def displacement(alpha0, gamma, *, drag_ratio: float = 0.5, nodes: int = geometry.NODES) -> tuple[float, float]:
    """(Δx', Δy') per period of the linearised cycle: the area integrals of the curls
    cos θ·b(α), sin θ·b(α) over the ellipse of Eq. 7 (2-D Gauss-Legendre). Matches the exact
    cycle's displacement with a relative error O(α0²)."""
    a0 = _alpha0(alpha0)
    g = positive("gamma", gamma)
    return geometry.loop_displacement(Sinusoid(a0), lambda t: np.asarray(theta(t, a0, g)),
                                      drag_ratio=drag_ratio, nodes=nodes)


def displacement_leading(alpha0, gamma, *, drag_ratio: float = 0.5) -> tuple[float, float]:
    """The leading small-α0 order of `displacement`: Δx' ≈ b1 A α0/2 (order α0³) and
    Δy' ≈ b1 A α0² (1/8 + k²/(32 (1 + k²))) (order α0⁴), A = `area`, k = 6γ."""
    a0, k = _alpha0(alpha0), rate(gamma)
    s = b1(drag_ratio) * area(a0, gamma)
    return s * a0 / 2, s * a0 * a0 * (1 / 8 + k * k / (32 * (1 + k * k)))

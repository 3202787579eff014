"""The linearised stroke (the paper's Eq. 6-7, docs/model.md) and its small-stroke displacement.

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

from . import _core, geometry
from ._validate import DRAG_RATIO_RANGE, GAMMA_RANGE, TWO_PI, broadcast, reals, shaped
from .strokes import Sinusoid

#: The small-stroke rotation rate per unit γ, C_θ ≈ 6γ (α/2 - θ) (Eq. 6), from the core.
K_PER_GAMMA = _core.DEFAULTS["kappa_per_gamma"]


def _alpha0(value) -> np.ndarray:
    return reals("alpha0", value, lo=0.0, hi=TWO_PI)


def _gamma(value) -> np.ndarray:
    return reals("gamma", value, **GAMMA_RANGE)  # as limit_cycle's (beyond 1e3 the closed forms overflowed)


def _ratio(value) -> np.ndarray:
    return reals("drag_ratio", value, **DRAG_RATIO_RANGE)  # as limit_cycle's


def _times(value) -> np.ndarray:
    return reals("t", value)


def _rate(g):
    return K_PER_GAMMA * g


def _area(a0, k):
    return math.pi * a0 * a0 * k / (8 * (1 + k * k))


def _theta(t, a0, g):
    """Eq. 7 at flat arrays of equal length, by the core (`linearised::theta_of`), which
    starts both solvers from it."""
    shape = np.broadcast(t, a0, g).shape
    flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=float), shape)).ravel() for v in (t, a0, g)]
    return _core.linearised_theta(*flat).reshape(shape)


def _b1(e):
    return (1 / e + 1 - 2 * e) / 8


def rate(gamma):
    """k = 6γ, the linearised relaxation rate of θ towards α/2 (Eq. 6), per 1/σ.
    Broadcasts over γ (a float for a scalar)."""
    shape, scalar, (g,) = broadcast(gamma=_gamma(gamma))
    return shaped(shape, scalar, _rate(g))


def theta(t, alpha0, gamma):
    """θ(t) of the linearised limit cycle for α = α0/2 (1 + sin t) (paper Eq. 7), radians.
    t: time(s) in 1/σ. Broadcasts over t, α0 and γ (a float for scalars)."""
    shape, scalar, (tt, a0, g) = broadcast(t=_times(t), alpha0=_alpha0(alpha0), gamma=_gamma(gamma))
    return shaped(shape, scalar, _theta(tt, a0, g))


def alpha(t, alpha0):
    """α(t) = α0/2 (1 + sin t), the paper's stroke, radians. Broadcasts over t and α0."""
    shape, scalar, (tt, a0) = broadcast(t=_times(t), alpha0=_alpha0(alpha0))
    return shaped(shape, scalar, a0 / 2 * (1 + np.sin(tt)))


def area(alpha0, gamma):
    """Area enclosed by the linearised cycle in (α, θ): π α0² k / (8 (1 + k²)), k = 6γ, rad²;
    largest at γ = 1/6. Broadcasts over α0 and γ.

        >>> round(area(2.0, 1 / 6), 6) == round(math.pi / 4, 6)   # α0 = 2, k = 1
        True
    """
    shape, scalar, (a0, g) = broadcast(alpha0=_alpha0(alpha0), gamma=_gamma(gamma))
    return shaped(shape, scalar, _area(a0, _rate(g)))


def b1(drag_ratio=0.5):
    """b'(0), the slope of b(α) = a(α) + r'(α) at α = 0: (1/ε + 1 - 2ε)/8 (1/4 for ε = 1/2).
    Broadcasts over the drag ratio ε."""
    shape, scalar, (e,) = broadcast(drag_ratio=_ratio(drag_ratio))
    return shaped(shape, scalar, _b1(e))


def displacement(alpha0, gamma, *, drag_ratio=0.5, rtol: float = geometry.RTOL, atol: float = geometry.ATOL,
                 nodes: int | None = None):
    """(Δx', Δy') per period of the linearised cycle: the area integrals of the curls
    cos θ·b(α), sin θ·b(α) over the ellipse of Eq. 7 (`twolink.geometry.loop_displacement`:
    adaptive quadrature to rtol, atol; ``nodes`` for a fixed Gauss-Legendre rule instead).
    Matches the exact cycle's displacement with a relative error O(α0²). Broadcasts over α0,
    γ and the drag ratio: a pair of floats for scalars, else a pair of arrays."""
    shape, scalar, (a0, g, e) = broadcast(alpha0=_alpha0(alpha0), gamma=_gamma(gamma),
                                          drag_ratio=_ratio(drag_ratio))
    dx, dy = np.empty(a0.size), np.empty(a0.size)
    for i, (a, gi, r) in enumerate(zip(a0, g, e)):
        dx[i], dy[i] = geometry.loop_displacement(Sinusoid(a), lambda t, a=a, gi=gi: _theta(t, a, gi),
                                                  drag_ratio=r, rtol=rtol, atol=atol,
                                                  nodes=nodes)
    return shaped(shape, scalar, (dx, dy))


def displacement_leading(alpha0, gamma, *, drag_ratio=0.5):
    """The leading small-α0 order of `displacement`: Δx' ≈ b1 A α0/2 (order α0³) and
    Δy' ≈ b1 A α0² (1/8 + k²/(32 (1 + k²))) (order α0⁴), A = `area`, k = 6γ. Broadcasts."""
    shape, scalar, (a0, g, e) = broadcast(alpha0=_alpha0(alpha0), gamma=_gamma(gamma),
                                          drag_ratio=_ratio(drag_ratio))
    k = _rate(g)
    s = _b1(e) * _area(a0, k)
    return shaped(shape, scalar, (s * a0 / 2, s * a0 * a0 * (1 / 8 + k * k / (32 * (1 + k * k)))))

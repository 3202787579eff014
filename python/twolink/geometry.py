"""The geometry of the net motion: a cycle's loop in the (α, θ) plane, its signed enclosed
area, and Stokes's theorem for the displacement (MODEL.md, "Geometry of the net motion").

Over one period the centre of rotation moves by the line integral of the connection (Eq. 5),
Δx' = ∮ -sin θ b(α) dα, Δy' = ∮ cos θ b(α) dα. By Green's theorem in the plane with α across
and θ up, a loop traversed counter-clockwise gives

    Δx' = ∬ cos θ · b(α) dα dθ,    Δy' = ∬ sin θ · b(α) dα dθ

over the region it encloses (a clockwise loop gives minus these). Here the region is cut in
vertical strips: a stroke with one maximum and one minimum of α per period passes each level
α twice, at t on the rising branch (α̇ > 0) and t' on the falling branch (α(t') = α(t)), and

    Δx' = ∫_rising α̇(t) dt ∫_{θ(t)}^{θ(t')} cos θ · b(α(t)) dθ

(likewise Δy' with sin θ, the area with 1). The sign takes care of the orientation: the paper's
loops have θ lagging α, so θ(t) < θ(t') (the rising branch runs below the falling one) and the
loop runs counter-clockwise with positive area. Both integrals are Gauss-Legendre quadratures
of the curls (evaluated by `twolink.curl`), with θ on the boundary from the cycle's dense
output, independent of the time integration of x' and y'. For the paper's sinusoid
α = α0/2 (1 + sin t) the partner time is t' = π - t; for a general stroke it is found by
bisection on the falling branch.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from . import _core
from ._validate import drag_ratio as _check_ratio, integer
from .strokes import Sinusoid, Stroke

#: Default Gauss-Legendre nodes per direction: the integrands are smooth (the branches meet
#: with matching square-root behaviour, which the time parametrisation removes), so the
#: quadrature converges spectrally; 64 reaches round-off for every stroke tried.
NODES = 64

#: Samples per period used to count and bracket the extrema of α(t).
_SCAN = 4096


def _nodes(nodes) -> int:
    return integer("nodes", nodes, lo=2, hi=100_000)


def _extrema(stroke: Stroke) -> tuple[float, float]:
    """The times (t_min, t_max) of the minimum and maximum of α(t) over one period, with
    t_min < t_max < t_min + 2π; NotImplementedError if α has more than one of each."""
    # An irrational offset keeps the scan away from the exact extrema of simple strokes.
    t = (np.arange(_SCAN) + (math.sqrt(5) - 1) / 2) * (2 * math.pi / _SCAN)
    _, ad = stroke(t)
    rising = ad >= 0
    turns = np.nonzero(rising != np.roll(rising, -1))[0]
    if len(turns) == 0:
        raise ValueError("stroke: α(t) is constant, so the loop encloses no area")
    if len(turns) != 2:
        raise NotImplementedError(
            f"the strip decomposition needs one maximum and one minimum of α per period; this stroke "
            f"has {len(turns) // 2} of each (its loop in (α, θ) may cross itself)")
    found = {}
    for i in turns:
        lo, hi = t[i], t[i] + 2 * math.pi / _SCAN
        up_first = bool(rising[i])  # α̇ ≥ 0 at lo: a maximum between lo and hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if (stroke(mid)[1] >= 0) == up_first:
                lo = mid
            else:
                hi = mid
        found["max" if up_first else "min"] = 0.5 * (lo + hi)
    t_min, t_max = found["min"], found["max"]
    if t_max < t_min:
        t_max += 2 * math.pi
    return t_min, t_max


def strips(stroke: Stroke, nodes: int = NODES) -> dict[str, np.ndarray]:
    """The strip decomposition of a stroke's loop: Gauss-Legendre nodes ``t`` on the rising
    branch with weights ``w`` (for dt), the partner times ``t_fall`` on the falling branch with
    the same α, and ``alpha``, ``alpha_dot`` at the nodes. Times are not reduced mod 2π."""
    n = _nodes(nodes)
    x, w = np.polynomial.legendre.leggauss(n)
    if isinstance(stroke, Sinusoid):
        t_lo, t_hi = -0.5 * math.pi, 0.5 * math.pi
    else:
        t_lo, t_hi = _extrema(stroke)
    half = 0.5 * (t_hi - t_lo)
    t = t_lo + half * (x + 1)
    alpha, alpha_dot = stroke(t)
    if isinstance(stroke, Sinusoid):
        t_fall = math.pi - t
    else:
        # α falls monotonically from α_max at t_hi to α_min at t_lo + 2π.
        lo = np.full(n, t_hi)
        hi = np.full(n, t_lo + 2 * math.pi)
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            above = stroke(mid)[0] > alpha
            lo = np.where(above, mid, lo)
            hi = np.where(above, hi, mid)
        t_fall = 0.5 * (lo + hi)
    return {"t": t, "w": w * half, "t_fall": t_fall, "alpha": alpha, "alpha_dot": alpha_dot}


def _theta_bounds(s: dict, theta: Callable) -> tuple[np.ndarray, np.ndarray]:
    both = theta(np.concatenate([s["t"], s["t_fall"]]))
    n = len(s["t"])
    return both[:n], both[n:]


def loop_area(stroke: Stroke, theta: Callable, *, nodes: int = NODES) -> float:
    """Signed area enclosed by the loop (α(t), θ(t)) in the (α, θ) plane, positive when it
    runs counter-clockwise (α across, θ up), in rad². ``theta`` maps an array of times (any
    real t; θ is 2π-periodic) to θ(t)."""
    s = strips(stroke, nodes)
    lo, hi = _theta_bounds(s, theta)
    return float(np.sum(s["w"] * s["alpha_dot"] * (hi - lo)))


def loop_displacement(stroke: Stroke, theta: Callable, *, drag_ratio: float = 0.5,
                      nodes: int = NODES, kinematics: str = "closed_form") -> tuple[float, float]:
    """(Δx', Δy') per period for the loop (α(t), θ(t)) by Stokes's theorem: the area integrals
    of the curls cos θ·b(α), sin θ·b(α) over the enclosed region (2-D Gauss-Legendre, ``nodes``
    per direction), with the orientation's sign. In lengths L. ``theta`` as in `loop_area`."""
    ratio = _check_ratio(drag_ratio)
    s = strips(stroke, nodes)
    lo, hi = _theta_bounds(s, theta)
    n = len(s["t"])
    xi, wj = np.polynomial.legendre.leggauss(n)
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    th = mid[:, None] + half[:, None] * xi[None, :]
    al = np.broadcast_to(s["alpha"][:, None], th.shape)
    if kinematics.startswith("hydro:"):  # b(α) from a resistance model's table (twolink.hydrodynamics)
        _, model, aspect = kinematics.split(":")
        b = _core.hydro_coefficients(np.ascontiguousarray(al.ravel()), float(aspect), model)["b"]
        cx, cy = np.cos(th.ravel()) * b, np.sin(th.ravel()) * b
    else:
        cx, cy = _core.curl(np.ascontiguousarray(al.ravel()), np.ascontiguousarray(th.ravel()), ratio)
    weight = (s["w"] * s["alpha_dot"] * half)[:, None] * wj[None, :]
    return float(np.sum(weight * cx.reshape(th.shape))), float(np.sum(weight * cy.reshape(th.shape)))


def _cycle_theta(cycle) -> Callable:
    if not cycle.converged:
        raise ValueError(f"the limit cycle did not converge ({cycle.message or cycle.status}); "
                         "its loop is not closed")

    def theta(t):
        tau = np.mod(np.asarray(t, dtype=float), 2 * math.pi)
        u, inverse = np.unique(tau, return_inverse=True)
        return cycle.trajectory(u)["theta"][inverse]

    return theta


def enclosed_area(cycle, *, nodes: int = NODES) -> float:
    """Signed area of a limit cycle's loop in the (α, θ) plane (rad²), positive for the
    counter-clockwise loops of the paper (θ lags α)."""
    return loop_area(cycle.stroke, _cycle_theta(cycle), nodes=nodes)


def stokes_displacement(cycle, *, nodes: int = NODES) -> tuple[float, float]:
    """(Δx', Δy') of a limit cycle from Stokes's theorem: the area integrals of the curls over
    the region its (α, θ) loop encloses, by 2-D Gauss-Legendre quadrature with ``nodes`` per
    direction. Agrees with ``(cycle.dx, cycle.dy)`` from the time integral of Eq. 5."""
    return loop_displacement(cycle.stroke, _cycle_theta(cycle), drag_ratio=cycle.drag_ratio, nodes=nodes,
                             kinematics=cycle.kinematics)


def shoelace_area(alpha, theta) -> float:
    """Signed area of the closed polygon through the points (alpha[i], theta[i]) (the shoelace
    formula; counter-clockwise positive). For sampled loops, e.g. ``cycle.alpha, cycle.theta``."""
    a = np.asarray(alpha, dtype=float).ravel()
    t = np.asarray(theta, dtype=float).ravel()
    if a.shape != t.shape or a.size < 3:
        raise ValueError(f"alpha and theta must have the same length >= 3, got {a.size} and {t.size}")
    return float(0.5 * np.sum(a * np.roll(t, -1) - np.roll(a, -1) * t))

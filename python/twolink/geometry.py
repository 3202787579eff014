"""The geometry of the net motion: a cycle's loop in the (α, θ) plane, its signed enclosed
area, and Stokes's theorem for the displacement (docs/model.md, "Geometry of the net motion").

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
loop runs counter-clockwise with positive area. Both integrals are quadratures
of the curls (evaluated by `twolink.curl`), with θ on the boundary from the cycle's dense
output, independent of the time integration of x' and y'. For the paper's sinusoid
α = α0/2 (1 + sin t) the partner time is t' = π - t; for a general stroke it is found by
bisection on the falling branch.

The quadrature is error-controlled by default: adaptive Gauss-Kronrod (7, 15) in t over the
rising branch, bisecting the intervals that hold most of the estimated error |K15 - G7| until
its sum is within atol + rtol·|value|, and Gauss-Legendre across each strip. A fixed node count is not
enough: at small drag ratios ε, b(α) has a peak of height ≈ 1/(32 ε) and half-width ≈ 7√ε
just below α = π (the folded links: a shape change there moves the swimmer most), which a
fixed rule does not resolve: 64×64 nodes give (-0.93, -29.9) for the cycle at α0 = 5.6,
γ = 0.3, ε = 1e-3, whose time integral is (0.68, -0.11).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from . import _core
from ._validate import drag_ratio as _check_ratio, integer, positive, real, reals
from .strokes import Sinusoid, Stroke, trig_extremes

#: Default tolerances of the quadrature (tighter than the cycles' default rtol = 1e-8, so that
#: for a cycle the error of its θ dominates).
RTOL = 1e-10
ATOL = 1e-13
#: Intervals the adaptive quadrature may use before it gives up.
MAX_INTERVALS = 20_000
#: Gauss-Legendre nodes across each strip. The curls are cos θ·b(α), sin θ·b(α): entire in θ,
#: and a strip spans less than 2π, so 24 nodes are exact to round-off (12 give the estimate).
STRIP_NODES = 24

#: Samples per period used to count and bracket the extrema of α(t).
_SCAN = 4096

# Gauss-Kronrod (7, 15) on [-1, 1] (QUADPACK's qk15): the 15 Kronrod nodes, odd ones the
# 7 Gauss nodes.
_XK = np.array([0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                0.207784955007898467600689403773245, 0.0])
_WK = np.array([0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                0.204432940075298892414161999234649, 0.209482141084727828012999174891714])
_WG = np.array([0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                0.381830050505118944950369775488975, 0.417959183673469387755102040816327])
GK_NODES = np.concatenate([-_XK[:-1], _XK[::-1]])
GK_WEIGHTS = np.concatenate([_WK[:-1], _WK[::-1]])
G7_WEIGHTS = np.zeros(15)
G7_WEIGHTS[[1, 3, 5, 7, 9, 11, 13]] = np.concatenate([_WG, _WG[-2::-1]])


def _nodes(nodes) -> int:
    return integer("nodes", nodes, lo=2, hi=100_000)


def _extrema(stroke: Stroke) -> tuple[float, float]:
    """The times (t_min, t_max) of the minimum and maximum of α(t) over one period, with
    t_min < t_max < t_min + 2π; NotImplementedError if α has more than one of each. A scan of
    α̇'s sign counts the turns; the times themselves are the exact extremes of the stroke's
    trigonometric polynomial (`strokes.trig_extremes`, as the optimiser's bounds use)."""
    # An irrational offset keeps the scan away from the exact extrema of simple strokes.
    t = (np.arange(_SCAN) + (math.sqrt(5) - 1) / 2) * (2 * math.pi / _SCAN)
    _, ad = stroke(t)
    rising = ad >= 0
    turns = np.nonzero(rising != np.roll(rising, -1))[0]
    if len(turns) == 0:
        raise ValueError("stroke: α(t) is constant, so the loop encloses no area")
    if len(turns) != 2:
        raise NotImplementedError(
            f"stokes_displacement and enclosed_area support only strokes with one maximum and one minimum "
            f"of α per period (the sinusoid, and Fourier strokes that rise once and fall once: the region "
            f"between the rising and the falling branch); this stroke has {len(turns) // 2} of each, and its "
            f"(α, θ) loop may cross itself. Its displacement per period is the cycle's dx, dy")
    _, t_min, _, t_max = trig_extremes(stroke.c0, stroke.a, stroke.b)
    if t_max < t_min:
        t_max += 2 * math.pi
    return t_min, t_max


def _branches(stroke: Stroke):
    """The rising branch [t_lo, t_hi] of the stroke and the map from a time t on it to the
    partner time t' on the falling branch with α(t') = α(t) (times not reduced mod 2π)."""
    if isinstance(stroke, Sinusoid):
        return -0.5 * math.pi, 0.5 * math.pi, lambda t, alpha: math.pi - t
    t_lo, t_hi = _extrema(stroke)

    def partner(t, alpha):
        # α falls monotonically from α_max at t_hi to α_min at t_lo + 2π.
        lo = np.full(len(t), t_hi)
        hi = np.full(len(t), t_lo + 2 * math.pi)
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            above = stroke(mid)[0] > alpha
            lo = np.where(above, mid, lo)
            hi = np.where(above, hi, mid)
        return 0.5 * (lo + hi)

    return t_lo, t_hi, partner


def strips(stroke: Stroke, nodes: int = 64) -> dict[str, np.ndarray]:
    """The strip decomposition of a stroke's loop with a fixed rule: Gauss-Legendre nodes ``t``
    on the rising branch with weights ``w`` (for dt), the partner times ``t_fall`` on the
    falling branch with the same α, and ``alpha``, ``alpha_dot`` at the nodes."""
    n = _nodes(nodes)
    x, w = np.polynomial.legendre.leggauss(n)
    t_lo, t_hi, partner = _branches(stroke)
    half = 0.5 * (t_hi - t_lo)
    t = t_lo + half * (x + 1)
    alpha, alpha_dot = stroke(t)
    return {"t": t, "w": w * half, "t_fall": partner(t, alpha), "alpha": alpha, "alpha_dot": alpha_dot}


def _curls(drag_ratio: float, kinematics: str = "closed_form") -> Callable:
    """(α, θ) ↦ the curls (cos θ·b(α), sin θ·b(α)): RFT at the drag ratio, or b(α) from a
    resistance model's table (kinematics "hydro:<model>:<L/R>", `twolink.hydrodynamics`)."""
    if kinematics.startswith("hydro:"):
        _, model, aspect = kinematics.split(":")

        def table(al, th):
            b = _core.hydro_coefficients(al, float(aspect), model)["b"]
            return np.cos(th) * b, np.sin(th) * b
        return table
    ratio = _check_ratio(drag_ratio)
    return lambda al, th: _core.curl(al, th, ratio)


def _strip_integrals(stroke, partner, theta, curls, t, rules):
    """At the times t on the rising branch: α̇(t) times the integrals across the strip from
    θ(t) to θ(t') of (1, cos θ·b(α), sin θ·b(α)), by Gauss-Legendre with each node count in
    ``rules``; a list of arrays of shape (len(t), 3), one per rule."""
    alpha, alpha_dot = stroke(t)
    both = np.asarray(theta(np.concatenate([t, partner(t, alpha)])), dtype=float)
    lo, hi = both[:len(t)], both[len(t):]
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    out = []
    for m in rules:
        xi, wj = np.polynomial.legendre.leggauss(m)
        th = mid[:, None] + half[:, None] * xi[None, :]
        al = np.broadcast_to(alpha[:, None], th.shape)
        cx, cy = curls(np.ascontiguousarray(al.ravel()), np.ascontiguousarray(th.ravel()))
        scale = alpha_dot * half
        out.append(np.stack([alpha_dot * (hi - lo), scale * (cx.reshape(th.shape) @ wj),
                             scale * (cy.reshape(th.shape) @ wj)], axis=1))
    return out


def _loop_integrals(stroke: Stroke, theta: Callable, curls: Callable, rtol, atol, nodes, which) -> np.ndarray:
    """(area, Δx', Δy') of the loop; the components ``which`` are error-controlled."""
    r = real("rtol", rtol, lo=1e-15, lo_open=False, hi=1e-2, hi_open=False)
    a = positive("atol", atol)
    n = None if nodes is None else _nodes(nodes)
    t_lo, t_hi, partner = _branches(stroke)
    if n is not None:  # a fixed rule, as asked
        x, w = np.polynomial.legendre.leggauss(n)
        half = 0.5 * (t_hi - t_lo)
        (f,) = _strip_integrals(stroke, partner, theta, curls, t_lo + half * (x + 1), [n])
        return (w * half) @ f
    which = list(which)

    def rule(lo, hi):
        """K15 and its error estimate on each interval [lo, hi]; shapes (len(lo), 3)."""
        half = 0.5 * (hi - lo)
        t = (0.5 * (hi + lo))[:, None] + half[:, None] * GK_NODES[None, :]
        f, coarse = (v.reshape(*t.shape, 3) for v in
                     _strip_integrals(stroke, partner, theta, curls, t.ravel(), [STRIP_NODES, STRIP_NODES // 2]))
        k15 = half[:, None] * np.einsum("j,ijc->ic", GK_WEIGHTS, f)
        g7 = half[:, None] * np.einsum("j,ijc->ic", G7_WEIGHTS, f)
        # Error in t (Kronrod against Gauss) plus across the strips (24 against 12 nodes).
        return k15, np.abs(k15 - g7) + half[:, None] * np.einsum("j,ijc->ic", GK_WEIGHTS, np.abs(f - coarse))

    # Globally adaptive: bisect the intervals that hold most of the error until the sum of the
    # estimates is within atol + rtol·|value| (|value| the norm of the controlled components, so
    # a component much smaller than the other, like Δy' ≪ Δx' for small strokes, is judged on
    # the scale of the displacement). Bisecting the worst intervals, not every interval above
    # its share, also converges where θ's dense output is merely continuous.
    lo = np.linspace(t_lo, t_hi, 9)[:-1]
    hi = np.append(lo[1:], t_hi)
    value, err = rule(lo, hi)
    min_width = 1e-12 * (t_hi - t_lo)
    while True:
        total = value.sum(axis=0)
        tol = a + r * float(np.linalg.norm(total[which]))
        scaled = np.max(err[:, which], axis=1) / tol
        if float(np.max(err[:, which].sum(axis=0))) <= tol:
            return total
        order = np.argsort(scaled)[::-1]
        take = order[:int(np.searchsorted(np.cumsum(scaled[order]), 0.5 * scaled.sum())) + 1]
        take = take[(hi[take] - lo[take]) > min_width]
        if len(lo) + len(take) > MAX_INTERVALS or len(take) == 0:
            raise RuntimeError(
                f"the Stokes quadrature did not reach rtol={r:g}, atol={a:g} with {len(lo)} intervals "
                f"(error estimate {float(np.max(err[:, which].sum(axis=0))):.3g}, tolerance {tol:.3g}); "
                "loosen the tolerances (the loop's θ may be noisier than them) or pass nodes=")
        mid = 0.5 * (lo[take] + hi[take])
        v_new, e_new = rule(np.concatenate([lo[take], mid]), np.concatenate([mid, hi[take]]))
        keep = np.ones(len(lo), bool)
        keep[take] = False
        lo = np.concatenate([lo[keep], lo[take], mid])
        hi = np.concatenate([hi[keep], mid, hi[take]])
        value = np.concatenate([value[keep], v_new])
        err = np.concatenate([err[keep], e_new])


def loop_area(stroke: Stroke, theta: Callable, *, rtol: float = RTOL, atol: float = ATOL,
              nodes: int | None = None) -> float:
    """Signed area enclosed by the loop (α(t), θ(t)) in the (α, θ) plane, positive when it
    runs counter-clockwise (α across, θ up), in rad². ``theta`` maps an array of times (any
    real t; θ is 2π-periodic) to θ(t). Adaptive to rtol, atol; ``nodes``: a fixed
    Gauss-Legendre rule instead."""
    return float(_loop_integrals(stroke, theta, _curls(0.5), rtol, atol, nodes, [0])[0])


def loop_displacement(stroke: Stroke, theta: Callable, *, drag_ratio: float = 0.5, rtol: float = RTOL,
                      atol: float = ATOL, nodes: int | None = None, kinematics: str = "closed_form") -> tuple[float, float]:
    """(Δx', Δy') per period for the loop (α(t), θ(t)) by Stokes's theorem: the area integrals
    of the curls cos θ·b(α), sin θ·b(α) over the enclosed region, with the orientation's
    sign, in lengths L. Adaptive quadrature until the error estimate of each component is
    within atol + rtol·|value| (RuntimeError if not reached); ``nodes``: a fixed
    Gauss-Legendre rule with that many nodes per direction instead. ``theta`` as in `loop_area`."""
    _, dx, dy = _loop_integrals(stroke, theta, _curls(drag_ratio, kinematics), rtol, atol, nodes, [1, 2])
    return float(dx), float(dy)


def _cycle_theta(cycle) -> Callable:
    if not cycle.converged:
        raise ValueError(f"the limit cycle did not converge ({cycle.message or cycle.status}); "
                         "its loop is not closed")

    def theta(t):
        tau = np.mod(np.asarray(t, dtype=float), 2 * math.pi)
        u, inverse = np.unique(tau, return_inverse=True)
        return cycle.trajectory(u)["theta"][inverse]

    return theta


def enclosed_area(cycle, *, rtol: float = RTOL, atol: float = ATOL, nodes: int | None = None) -> float:
    """Signed area of a limit cycle's loop in the (α, θ) plane (rad²), positive for the
    counter-clockwise loops of the paper (θ lags α). Quadrature as `loop_area`."""
    return loop_area(cycle.stroke, _cycle_theta(cycle), rtol=rtol, atol=atol, nodes=nodes)


def stokes_displacement(cycle, *, rtol: float = RTOL, atol: float = ATOL,
                        nodes: int | None = None) -> tuple[float, float]:
    """(Δx', Δy') of a limit cycle from Stokes's theorem: the area integrals of the curls over
    the region its (α, θ) loop encloses, adaptive to rtol, atol (or a fixed Gauss-Legendre
    rule with ``nodes`` per direction). Agrees with ``(cycle.dx, cycle.dy)`` from the time
    integral of Eq. 5 to the accuracy of the cycle's θ and the quadrature's tolerance."""
    return loop_displacement(cycle.stroke, _cycle_theta(cycle), drag_ratio=cycle.drag_ratio, rtol=rtol,
                             atol=atol, nodes=nodes, kinematics=cycle.kinematics)


def shoelace_area(alpha, theta) -> float:
    """Signed area of the closed polygon through the points (alpha[i], theta[i]) (the shoelace
    formula; counter-clockwise positive). For sampled loops, e.g. ``cycle.alpha, cycle.theta``."""
    a = reals("alpha", alpha).ravel()
    t = reals("theta", theta).ravel()
    if a.shape != t.shape or a.size < 3:
        raise ValueError(f"alpha and theta must have the same length >= 3, got {a.size} and {t.size}")
    return float(0.5 * np.sum(a * np.roll(t, -1) - np.roll(a, -1) * t))

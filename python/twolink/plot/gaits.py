"""A limit cycle's gait: its loop in the shape-orientation plane (α, θ) drawn over the curls of
the x' and y' connection, whose area integrals over the loop are the net displacement
(docs/model.md, "Geometry of the net motion")."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from .._validate import integer, real
from ..cycle import LimitCycle
from ..fields import curl as _curl

_ALPHA = "hinge angle α (rad)"
_THETA = "orientation θ (rad)"


def gait(cycle: LimitCycle, ax=None, *, samples: int = 400, resolution: int = 200, margin: float = 0.35,
         arrows: int = 2, figsize=(11.0, 4.4)) -> Figure:
    """The loop (α(t), θ(t)) of ``cycle`` over one period, on colour maps of the curls of the
    x' and y' connection rows, cos θ·b(α) and sin θ·b(α), at the cycle's drag ratio.

    By Stokes's theorem Δx' (Δy') is the integral of the left (right) panel's colour over the
    region the loop encloses, counted positive where the loop runs counter-clockwise: red
    inside a counter-clockwise loop moves the swimmer to +x' (up, +y'). The arrows on the
    loop show its direction; the dot marks t = 0; the dashed line is the equilibrium θ = α/2.
    The colour scale is diverging, centred on zero and shared by both panels.

    cycle: a converged `twolink.LimitCycle` (any stroke).
    ax: None (a new figure) or a pair of Axes to draw into.
    samples: points along the loop; resolution: grid points per side of the colour maps;
    margin: how far (rad) the maps extend beyond the loop; arrows: direction arrows on the loop.

    Returns the Figure; the two panels are labelled "x'" and "y'" (colour bars come on top).
    """
    if not isinstance(cycle, LimitCycle):
        raise TypeError(f"cycle must be a twolink.LimitCycle, got {type(cycle).__name__}")
    if not cycle.converged:
        raise ValueError(f"cycle: cannot draw a limit cycle that did not converge ({cycle.message})")
    n = integer("samples", samples, lo=8, hi=1_000_000)
    res = integer("resolution", resolution, lo=10, hi=4000)
    pad = real("margin", margin, lo=0.0, lo_open=False, hi=10.0)
    na = integer("arrows", arrows, lo=0, hi=50)
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        axes = list(fig.subplots(1, 2))
    else:
        try:
            axes = list(ax)
        except TypeError:
            raise TypeError("ax must be None or a pair of matplotlib Axes") from None
        if len(axes) != 2 or not all(hasattr(a, "pcolormesh") for a in axes):
            raise TypeError("ax must be None or a pair of matplotlib Axes")
        fig = axes[0].figure

    t = np.linspace(0.0, 2.0 * math.pi, n)
    theta = cycle.trajectory(t)["theta"]
    alpha = cycle.stroke(t)[0]
    a_lo, a_hi = max(0.0, alpha.min() - pad), min(2.0 * math.pi, alpha.max() + pad)
    t_lo, t_hi = theta.min() - pad, theta.max() + pad
    al, th = np.meshgrid(np.linspace(a_lo, a_hi, res), np.linspace(t_lo, t_hi, res))
    cx, cy = _curl(al, th, cycle.drag_ratio)
    top = max(float(np.max(np.abs(cx))), float(np.max(np.abs(cy))), 1e-300)
    norm = TwoSlopeNorm(0.0, -top, top)

    for a, c, name, label, d in ((axes[0], cx, "x'", "cos θ · b(α)", cycle.dx),
                                 (axes[1], cy, "y'", "sin θ · b(α)", cycle.dy)):
        mesh = a.pcolormesh(al, th, c, cmap="RdBu_r", norm=norm, shading="auto", rasterized=True)
        if np.min(c) < 0.0 < np.max(c):
            a.contour(al, th, c, levels=[0.0], colors="0.3", linewidths=0.6)
        fig.colorbar(mesh, ax=a, label=f"curl of the {name} connection, {label}", shrink=0.9)
        aa = np.array([a_lo, a_hi])
        a.plot(aa, aa / 2, "--", color="0.35", lw=1.0)
        a.plot(alpha, theta, "k-", lw=2.0)
        a.plot(alpha[0], theta[0], "ko", ms=5)
        for j in range(na):
            i = int((j + 0.25) * (n - 1) / na)
            a.annotate("", xy=(alpha[i + 1], theta[i + 1]), xytext=(alpha[i], theta[i]),
                       arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5, "mutation_scale": 20})
        a.set_xlim(a_lo, a_hi)
        a.set_ylim(t_lo, t_hi)
        a.set_xlabel(_ALPHA)
        a.set_ylabel(_THETA)
        a.set_title(f"Δ{name} = {d:.4g} L per period")
        a.set_label(name)
    fig.suptitle(f"Gait at γ = {cycle.gamma:.3g}, drag ratio {cycle.drag_ratio:.3g}: "
                 f"E = {100 * cycle.efficiency:.3g} %, ŝ = {cycle.mean_speed:.3g} L σ")
    return fig

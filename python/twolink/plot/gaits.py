"""A limit cycle's gait: its loop in the shape-orientation plane (α, θ) drawn over the curls of
the x' and y' connection, whose area integrals over the loop are the net displacement
(docs/model.md, "Geometry of the net motion"); for an optimised stroke (`twolink.optimize`), also
the path of the swimmer against that of the best sinusoid."""

from __future__ import annotations

import math
import warnings

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from .._validate import figure_size, integer, real
from ..cycle import LimitCycle
from ..fields import curl as _curl
from ..hydrodynamics import HydrodynamicsWarning

_ALPHA = "hinge angle α (rad)"
_THETA = "orientation θ (rad)"


def gait(cycle, ax=None, *, samples: int = 400, resolution: int = 200, margin: float = 0.35,
         arrows: int = 2, periods: int = 3, figsize=None) -> Figure:
    """The loop (α(t), θ(t)) of ``cycle`` over one period, on colour maps of the curls of the
    x' and y' connection rows, cos θ·b(α) and sin θ·b(α), under the cycle's model (RFT at its
    drag ratio, or the table of its `twolink.Hydrodynamics`).

    By Stokes's theorem Δx' (Δy') is the integral of the left (right) panel's colour over the
    region the loop encloses, counted positive where the loop runs counter-clockwise: red
    inside a counter-clockwise loop moves the swimmer to +x' (up, +y'). The arrows on the
    loop show its direction; the dot marks t = 0; the dashed line is the equilibrium θ = α/2.
    The colour scale is diverging, centred on zero and shared by both panels.

    cycle: a converged `twolink.LimitCycle` (any stroke), or an `OptimizeResult` of
        `twolink.optimize_stroke`: then a third panel, "path", shows the path of the centre of
        rotation (x', y') over ``periods`` periods, with the best sinusoid's (dashed) and the
        direction asked for (an arrow), and the loop of the sinusoid is drawn dashed too.
    ax: None (a new figure) or a pair (a triple, for a result) of Axes to draw into.
    samples: points along the loop; resolution: grid points per side of the colour maps;
    margin: how far (rad) the maps extend beyond the loop; arrows: direction arrows on the loop.

    Returns the Figure; the panels are labelled "x'", "y'" (and "path"); colour bars come on top.
    """
    from ..optimize import OptimizeResult

    result = cycle if isinstance(cycle, OptimizeResult) else None
    if result is not None:
        cycle = result.cycle
    if not isinstance(cycle, LimitCycle):
        raise TypeError(f"cycle must be a twolink.LimitCycle or an OptimizeResult, got {type(cycle).__name__}")
    if not cycle.converged:
        raise ValueError(f"cycle: cannot draw a limit cycle that did not converge ({cycle.message})")
    n = integer("samples", samples, lo=8, hi=1_000_000)
    res = integer("resolution", resolution, lo=10, hi=4000)
    pad = real("margin", margin, lo=0.0, lo_open=False, hi=10.0)
    na = integer("arrows", arrows, lo=0, hi=50)
    npd = integer("periods", periods, lo=1, hi=1000)
    want = 2 if result is None else 3
    what = "a pair" if want == 2 else "a triple"
    if ax is None:
        size = figure_size(figsize) if figsize is not None else ((11.0, 4.4) if want == 2 else (16.0, 4.6))
        fig = Figure(figsize=size, layout="constrained")
        axes = list(fig.subplots(1, want))
    else:
        try:
            axes = list(ax)
        except TypeError:
            raise TypeError(f"ax must be None or {what} of matplotlib Axes") from None
        if len(axes) != want or not all(hasattr(a, "pcolormesh") for a in axes):
            raise TypeError(f"ax must be None or {what} of matplotlib Axes")
        fig = axes[0].figure

    t = np.linspace(0.0, 2.0 * math.pi, n)
    theta = cycle.trajectory(t)["theta"]
    alpha = cycle.stroke(t)[0]
    loops = [(alpha, theta)]
    if result is not None:
        sc = result.sinusoid_cycle
        loops.append((sc.stroke(t)[0], sc.trajectory(t)["theta"]))
    all_a = np.concatenate([lp[0] for lp in loops])
    all_t = np.concatenate([lp[1] for lp in loops])
    a_lo, a_hi = max(0.0, all_a.min() - pad), min(2.0 * math.pi, all_a.max() + pad)
    t_lo, t_hi = all_t.min() - pad, all_t.max() + pad
    al, th = np.meshgrid(np.linspace(a_lo, a_hi, res), np.linspace(t_lo, t_hi, res))
    from ..hydrodynamics import of_kinematics

    hyd = of_kinematics(cycle.kinematics)  # the curls of the cycle's own resistance model
    with warnings.catch_warnings():  # the padded plane may reach past the valid range: the cycle is flagged itself
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        cx, cy = _curl(al, th, cycle.drag_ratio) if hyd is None else _curl(al, th, hydrodynamics=hyd)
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
        if result is not None:
            a.plot(*loops[1], "--", color="0.2", lw=1.2, label="best sinusoid")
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
    model = (f"drag ratio {cycle.drag_ratio:.3g}" if hyd is None
             else f"{hyd.model.upper()} at L/R = {hyd.aspect_ratio:g}")
    title = (f"Gait at γ = {cycle.gamma:.3g}, {model}: "
             f"E = {100 * cycle.efficiency:.3g} %, ŝ = {cycle.mean_speed:.3g} L σ")
    if result is not None:
        _path(axes[2], result, npd, n)
        along = "" if result.direction is None else " along the arrow"
        ratio = "" if not math.isfinite(result.ratio) else f", {result.ratio:.3g} × the best sinusoid"
        title += f"; {result.objective}{along} {_figure(result, result.value)}{ratio}"
    fig.suptitle(title)
    return fig


def _figure(result, v: float) -> str:
    return f"{100 * v:.3g} %" if result.objective == "efficiency" else f"{v:.3g} L σ"


def _path(a, result, periods: int, n: int) -> None:
    """The path of the centre of rotation (x', y') over ``periods`` periods for the result's
    stroke (solid) and the best sinusoid (dashed), and the direction asked for."""
    t = np.linspace(0.0, 2.0 * math.pi, n)
    ends = []
    for c, style, label in ((result.cycle, "-", f"optimised, {_figure(result, result.value)}"),
                            (result.sinusoid_cycle, "--", f"best sinusoid, {_figure(result, result.sinusoid_value)}")):
        tr = c.trajectory(t)
        x = np.concatenate([tr["x"] + j * c.dx for j in range(periods)])
        y = np.concatenate([tr["y"] + j * c.dy for j in range(periods)])
        a.plot(x, y, style, color="k" if style == "-" else "0.4", lw=1.8 if style == "-" else 1.2, label=label)
        ends.append((x, y))
    a.plot(0.0, 0.0, "ko", ms=5)
    xs = np.concatenate([e[0] for e in ends])
    ys = np.concatenate([e[1] for e in ends])
    span = max(np.ptp(xs), np.ptp(ys), 1e-9)
    if result.direction is not None:
        d = np.asarray(result.direction)
        a.annotate("", xy=tuple(0.3 * span * d), xytext=(0.0, 0.0),
                   arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 2.0, "mutation_scale": 18})
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x' (L)")
    a.set_ylabel("y' (L), up against gravity")
    a.set_title(f"path over {periods} periods")
    a.legend(loc="best", fontsize="small")
    a.set_label("path")

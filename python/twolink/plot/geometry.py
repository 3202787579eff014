"""The paper's Fig. 2 (connection fields, curls, C_θ) and Fig. 3 (exact limit cycles against
the linearised ellipses), drawn in the (α, θ) plane with α across and θ up (docs/model.md)."""

from __future__ import annotations

import math
import warnings

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..strokes import Stroke
from .. import linearized
from .._validate import ALPHA0_RANGE, DEFAULTS, alpha0 as _alpha0, drag_ratio as _check_ratio, gamma as check_gamma, integer, real, reals, figure_size
from ..cycle import limit_cycle as _limit_cycle
from ..fields import buoyant_rotation, connection as _connection, curl as _curl
from ..hydrodynamics import HydrodynamicsWarning

#: The paper's Fig. 3 amplitudes: 1.2 < α0 < 3.1.
FIG3_ALPHA0 = tuple(np.linspace(1.2, 3.1, 6))

_ALPHA = "hinge angle α (rad)"
_THETA = "orientation θ (rad)"


def _range(name, value, lo=None, hi=None):
    try:
        a, b = value
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair (low, high), got {value!r}") from None
    a, b = real(f"{name}[0]", a, lo=lo, lo_open=False), real(f"{name}[1]", b, hi=hi, hi_open=False)
    if not a < b:
        raise ValueError(f"{name} must have low < high, got {value!r}")
    return a, b


def _pi_ticks(ax, axis: str, lo: float, hi: float) -> None:
    ticks = np.arange(math.ceil(lo / (math.pi / 2)), math.floor(hi / (math.pi / 2)) + 1) * (math.pi / 2)
    names = {0: "0", 1: "π/2", -1: "-π/2", 2: "π", -2: "-π", 3: "3π/2", -3: "-3π/2", 4: "2π", -4: "-2π"}
    labels = [names.get(int(round(t / (math.pi / 2))), f"{t / math.pi:g}π") for t in ticks]
    (ax.set_xticks if axis == "x" else ax.set_yticks)(ticks, labels)


def _model(hydrodynamics, drag_ratio):
    """(the `Hydrodynamics` or None, the drag ratio in force, a title's words for the model)."""
    ratio = _check_ratio(drag_ratio)
    if hydrodynamics is None:
        return None, ratio, f"drag ratio {ratio:g}"
    from ..hydrodynamics import as_hydrodynamics

    hyd = as_hydrodynamics(hydrodynamics)
    if ratio != 0.5:
        raise TypeError("drag_ratio is set by hydrodynamics, not a keyword (leave it at 0.5)")
    return hyd, hyd.drag_ratio, f"{hyd.model.upper()} at L/R = {hyd.aspect_ratio:g}"


def connection(gamma: float = 1.0, *, drag_ratio: float = 0.5, hydrodynamics=None, alpha_range=(0.0, 2 * math.pi),
               theta_range=(-math.pi, math.pi), resolution: int = 181, arrows: int = 15,
               figsize=(15.0, 4.6)) -> Figure:
    """The paper's Fig. 2: the connection of x' and of y' (Eq. 5) as arrows over (α, θ) on
    colour maps of their curls cos θ·b(α) and sin θ·b(α) (zero contours in black), and the
    contours of the buoyant rotation C_θ(α, θ) at buoyancy ratio ``gamma`` with the
    equilibrium θ = α/2 dashed.

    The connection is a one-form in α alone (ẋ' = A_x' α̇, no θ̇ term), so its arrows are
    horizontal: an arrow to the right means that opening the hinge there moves the swimmer
    in +x' (or +y'). Over a counter-clockwise loop, red (positive curl) adds to the
    displacement and blue subtracts.

    hydrodynamics: None (RFT at ``drag_ratio``) or a `twolink.Hydrodynamics`, whose table's
        b(α), a(α) and k(α) then give the fields (`twolink.fields`); α outside its valid range
        is shaded grey on every panel.

    Returns a Figure with three axes labelled "x'", "y'" and "C_theta" (plus colour bars).
    """
    g = check_gamma(gamma)
    hyd, ratio, model = _model(hydrodynamics, drag_ratio)
    a_lo, a_hi = _range("alpha_range", alpha_range, *((0.0, 2 * math.pi) if hyd is not None else ()))
    t_lo, t_hi = _range("theta_range", theta_range)
    n = integer("resolution", resolution, lo=10, hi=4000)
    m = integer("arrows", arrows, lo=2, hi=200)

    al, th = np.meshgrid(np.linspace(a_lo, a_hi, n), np.linspace(t_lo, t_hi, n))
    fields = {"drag_ratio": ratio} if hyd is None else {"hydrodynamics": hyd}
    qa, qt = np.meshgrid(np.linspace(a_lo, a_hi, m + 2)[1:-1], np.linspace(t_lo, t_hi, m + 2)[1:-1])
    with warnings.catch_warnings():  # the figure shades α outside the model's valid range itself
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        cx, cy = _curl(al, th, **fields)
        ax_, ay_ = _connection(qa, qt, "rotation", **fields)
        c_theta = buoyant_rotation(al, th, g, **fields)
    top = max(np.max(np.abs(cx)), np.max(np.abs(cy)))
    scale = 1.1 * max(np.max(np.abs(ax_)), np.max(np.abs(ay_))) * (m + 1)  # longest arrow ≈ a cell

    fig = Figure(figsize=figure_size(figsize), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, c, a, name, label in ((axes[0], cx, ax_, "x'", "cos θ · b(α)"), (axes[1], cy, ay_, "y'", "sin θ · b(α)")):
        mesh = ax.pcolormesh(al, th, c, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -top, top), shading="auto",
                             rasterized=True)
        ax.contour(al, th, c, levels=[0.0], colors="k", linewidths=0.6)
        ax.quiver(qa, qt, a, np.zeros_like(a), pivot="mid", scale=scale, width=0.005, headwidth=4, color="k")
        fig.colorbar(mesh, ax=ax, label=f"curl of the {name} connection, {label}", shrink=0.9)
        ax.set_title(f"connection of {name} (arrows) and its curl (colour)")
        ax.set_label(name)
    mesh = axes[2].contourf(al, th, c_theta, levels=21, cmap="PuOr_r")
    lines = axes[2].contour(al, th, c_theta, levels=mesh.levels[::4], colors="k", linewidths=0.5,
                           linestyles="solid")  # keep dashes for the equilibrium
    axes[2].clabel(lines, fmt="%.2g", fontsize=7)
    aa = np.linspace(a_lo, a_hi, 2)
    axes[2].plot(aa, aa / 2, "k--", lw=1.5, label="equilibrium θ = α/2")
    axes[2].set_ylim(t_lo, t_hi)
    axes[2].legend(loc="lower right", fontsize=8)
    fig.colorbar(mesh, ax=axes[2], label="C_θ (rad per 1/σ)", shrink=0.9)
    axes[2].set_title(f"buoyant rotation C_θ(α, θ), γ = {g:g}")
    axes[2].set_label("C_theta")
    for ax in axes:
        if hyd is not None and hyd.valid_alpha[0] > 0:
            for lo, hi in ((a_lo, hyd.valid_alpha[0]), (hyd.valid_alpha[1], a_hi)):
                if hi > lo:  # where the model does not hold (the arms within a few radii)
                    ax.axvspan(lo, hi, color="0.6", alpha=0.6, lw=0)
        ax.set_xlabel(_ALPHA)
        ax.set_ylabel(_THETA)
        ax.set_xlim(a_lo, a_hi)
        _pi_ticks(ax, "x", a_lo, a_hi)
        _pi_ticks(ax, "y", t_lo, t_hi)
    fig.suptitle(f"Connection fields, curls and buoyant rotation ({model})")
    return fig


def limit_cycles(gamma: float = 1 / 6, alpha0=FIG3_ALPHA0, *, drag_ratio: float = 0.5, hydrodynamics=None,
                 samples: int = 400, rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"], figsize=(7.0, 5.0)) -> Figure:
    """The paper's Fig. 3: the exact limit cycles (solid) at buoyancy ratio ``gamma`` for the
    strokes α = α0/2 (1 + sin t), against the linearised ellipses of Eq. 7 (dashed, same
    colour), in the (α, θ) plane, with the equilibrium θ = α/2 dotted. They agree for α0
    below about 1.5. A cycle that does not converge is left out with a warning.
    ``alpha0`` may also hold `twolink.Stroke` objects (e.g. Fourier strokes): their exact
    cycles are drawn, with no linearised ellipse (Eq. 7 is for the sinusoid).
    hydrodynamics: None (RFT at ``drag_ratio``) or a `twolink.Hydrodynamics`, passed on to every
        `twolink.limit_cycle`. Eq. 7 rests on RFT's k(0) = 6, so under "sbt" (not valid near
        α = 0 where Eq. 7 linearises) the ellipses are left out.

    Returns a Figure with one axes labelled "cycles".
    """
    g = check_gamma(gamma)
    hyd, ratio, model = _model(hydrodynamics, drag_ratio)
    ellipses = hyd is None or hyd.model != "sbt"
    cycle_model = {"drag_ratio": ratio} if hyd is None else {"hydrodynamics": hyd}
    if isinstance(alpha0, Stroke):
        alpha0 = [alpha0]
    if isinstance(alpha0, (list, tuple)) and any(isinstance(a, Stroke) for a in alpha0):
        amps = [a if isinstance(a, Stroke) else _alpha0(a) for a in alpha0]
    else:
        amps = list(np.atleast_1d(reals("alpha0", alpha0, **ALPHA0_RANGE)))
    if not amps:
        raise ValueError("alpha0 must hold at least one amplitude")
    n = integer("samples", samples, lo=8, hi=1_000_000)

    fig = Figure(figsize=figure_size(figsize), layout="constrained")
    ax = fig.subplots()
    colours = colormaps["viridis"](np.linspace(0.0, 0.9, len(amps)))
    t = np.linspace(0.0, 2 * math.pi, n)
    for a0, colour in zip(amps, colours):
        c = _limit_cycle(a0, g, rtol=rtol, atol=atol, samples=n, **cycle_model)
        label = repr(a0) if isinstance(a0, Stroke) else f"α0 = {a0:.3g}"
        if c.converged:
            ax.plot(c.alpha, c.theta, "-", color=colour, lw=1.8, label=label)
        else:
            warnings.warn(f"limit cycle for {label}, gamma={g:g} not found: {c.message}", stacklevel=2)
        if ellipses and not isinstance(a0, Stroke):
            ax.plot(linearized.alpha(t, a0), linearized.theta(t, a0, g), "--", color=colour, lw=1.2)
    top = max(a.amplitude if isinstance(a, Stroke) else a for a in amps)
    ax.plot([0.0, top], [0.0, top / 2], ":", color="0.4", lw=1.0)
    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="k", ls="-", label="exact limit cycle")]
    if ellipses:
        handles += [Line2D([], [], color="k", ls="--", label="linearised (Eq. 7)")]
    handles += [Line2D([], [], color="0.4", ls=":", label="equilibrium θ = α/2")]
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    ax.set_xlabel(_ALPHA)
    ax.set_ylabel(_THETA)
    ax.set_title(f"Limit cycles, exact against linearised, γ = {g:.3g}" if hyd is None
                 else f"Limit cycles, γ = {g:.3g}, {model}")
    ax.set_label("cycles")
    return fig

"""The swimmer drawn in the plane: its two links at instants along the path (`swimmer`) and
an animated GIF of one or more periods (`animate`).

Geometry (docs/model.md): the hinge at (x, y), the buoyant arm along e(θ - α/2) and the drag arm
along e(θ + α/2), e(φ) = (-sin φ, cos φ), both of length L = 1; gravity points to -y. The
centre of buoyant rotation sits on the medial line at r(α) from the hinge, (x', y') = hinge +
r e(θ). Subsequent periods repeat the first displaced by the net displacement per period.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .. import _core
from .._validate import integer, positive, figure_size
from ..cycle import LimitCycle

BUOYANT = "tab:blue"
DRAG = "tab:orange"
PATH = "0.45"


def _check_cycle(cycle) -> LimitCycle:
    if not isinstance(cycle, LimitCycle):
        raise TypeError(f"cycle must be a twolink.LimitCycle, got {type(cycle).__name__}")
    if not cycle.converged:
        raise ValueError(f"cycle did not converge ({cycle.message or cycle.status}); nothing to draw")
    return cycle


def _states(cycle: LimitCycle, t: np.ndarray) -> dict[str, np.ndarray]:
    """Hinge, link ends and centre of rotation at the times t in [0, 2π·periods], from the
    cycle's dense output over one period and the displacement per period."""
    two_pi = 2 * math.pi
    j = np.minimum(np.floor(t / two_pi), np.maximum(np.ceil(t / two_pi) - 1, 0))
    tau = np.clip(t - two_pi * j, 0.0, two_pi)
    u, inverse = np.unique(tau, return_inverse=True)
    tr = cycle.trajectory(u)
    theta = tr["theta"][inverse]
    hx = tr["hinge_x"][inverse] + j * cycle.hinge_dx
    hy = tr["hinge_y"][inverse] + j * cycle.hinge_dy
    alpha, _ = cycle.stroke(tau)
    r = _core.coefficients(np.ascontiguousarray(alpha.ravel()), cycle.drag_ratio, "closed_form")["r"]
    pb, pd = theta - alpha / 2, theta + alpha / 2
    return {
        "t": t, "alpha": alpha, "theta": theta, "hinge_x": hx, "hinge_y": hy,
        "buoyant_x": hx - np.sin(pb), "buoyant_y": hy + np.cos(pb),
        "drag_x": hx - np.sin(pd), "drag_y": hy + np.cos(pd),
        "centre_x": hx - r * np.sin(theta), "centre_y": hy + r * np.cos(theta),
    }


def _bounds(s: dict, pad: float = 0.25):
    xs = np.concatenate([s["hinge_x"], s["buoyant_x"], s["drag_x"]])
    ys = np.concatenate([s["hinge_y"], s["buoyant_y"], s["drag_y"]])
    return (xs.min() - pad, xs.max() + pad), (ys.min() - pad, ys.max() + pad)


def _gravity(ax) -> None:
    ax.annotate("", xy=(0.95, 0.70), xytext=(0.95, 0.92), xycoords="axes fraction",
                arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5))
    ax.text(0.93, 0.81, "g", transform=ax.transAxes, ha="right", va="center", fontsize=12, style="italic")


def _legend(ax) -> None:
    ax.legend(handles=[
        Line2D([], [], color=BUOYANT, lw=3, marker="o", markevery=[1], label="buoyant arm"),
        Line2D([], [], color=DRAG, lw=3, label="drag arm"),
        Line2D([], [], color=PATH, lw=1, label="path of the hinge"),
        Line2D([], [], color="k", lw=1, ls=":", label="centre of rotation (x', y')"),
    ], loc="lower left", fontsize=8, framealpha=0.8)


def _title(cycle: LimitCycle) -> str:
    way = "upward" if cycle.dy > 0 else "downward"
    return (f"α0 = {cycle.alpha0:.3g}, γ = {cycle.gamma:.3g}: Δ = ({cycle.dx:.3g}, {cycle.dy:.3g}) L "
            f"per period, {way}")


def swimmer(cycle: LimitCycle, n: int = 8, *, periods: int = 1, samples: int = 400,
            figsize=(6.5, 6.5)) -> Figure:
    """The two links drawn at ``n`` instants, equally spaced from t = 0 to t = 2π·periods
    (both ends included, so the last shows the net displacement), at their true positions in
    the plane (lengths in L, y up, gravity shown), fading from the first to the last, over the
    path of the hinge and of the centre of rotation. ``cycle``: a converged
    `twolink.LimitCycle`. Returns a Figure with one axes labelled "swimmer".
    """
    c = _check_cycle(cycle)
    k = integer("n", n, lo=1, hi=1000)
    p = integer("periods", periods, lo=1, hi=1000)
    m = integer("samples", samples, lo=2, hi=1_000_000)
    end = 2 * math.pi * p
    path = _states(c, np.linspace(0.0, end, m * p))
    snap = _states(c, np.linspace(0.0, end, k) if k > 1 else np.zeros(1))

    fig = Figure(figsize=figure_size(figsize), layout="constrained")
    ax = fig.subplots()
    ax.plot(path["hinge_x"], path["hinge_y"], color=PATH, lw=1)
    ax.plot(path["centre_x"], path["centre_y"], color="k", lw=1, ls=":")
    for i in range(k):
        shade = 0.25 + 0.75 * (i / (k - 1) if k > 1 else 1.0)
        hx, hy = snap["hinge_x"][i], snap["hinge_y"][i]
        ax.plot([hx, snap["buoyant_x"][i]], [hy, snap["buoyant_y"][i]], color=BUOYANT, lw=3, alpha=shade,
                solid_capstyle="round")
        ax.plot(snap["buoyant_x"][i], snap["buoyant_y"][i], "o", color=BUOYANT, ms=6, alpha=shade)
        ax.plot([hx, snap["drag_x"][i]], [hy, snap["drag_y"][i]], color=DRAG, lw=3, alpha=shade,
                solid_capstyle="round")
        ax.plot(hx, hy, "o", color="k", ms=3, alpha=shade)
    if k > 1:
        ax.annotate("", xy=(snap["hinge_x"][-1], snap["hinge_y"][-1]), xytext=(snap["hinge_x"][0], snap["hinge_y"][0]),
                    arrowprops=dict(arrowstyle="->", color="crimson", lw=1.2))
    _frame(ax, path, _title(c) + (f", {p} periods" if p > 1 else ""), fontsize=9)
    return fig


def _frame(ax, states, title: str, fontsize: int) -> None:
    """Limits, equal aspect, gravity, legend, labels and title of a swimmer panel."""
    (x0, x1), (y0, y1) = _bounds(states)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    _gravity(ax)
    _legend(ax)
    ax.set_xlabel("x (L)")
    ax.set_ylabel("y (L)")
    ax.set_title(title, fontsize=fontsize)
    ax.set_label("swimmer")


#: The most memory an animation's frames may take while its GIF is written (matplotlib's
#: Pillow writer keeps them all): `twolink animate --periods 1000 --fps 100` asked for 128 GB.
GIF_MEMORY_MAX = 2 * 2**30


def animate(cycle: LimitCycle, path, periods: int = 2, fps: int = 20, *, seconds_per_period: float = 2.0,
            frames_per_period: int | None = None, dpi: int = 80, figsize=(5.0, 5.0)) -> Figure:
    """Write a GIF (matplotlib's Pillow writer) of the swimmer over ``periods`` periods at
    ``fps`` frames per second, each period lasting ``seconds_per_period`` (so
    round(fps · seconds_per_period) frames per period unless ``frames_per_period`` is given),
    with the hinge's trail; each period is the first displaced by the net displacement
    (dx, dy) per period. ``path``: the file to write, ending in .gif. Returns the Figure of
    the last frame.
    """
    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    c = _check_cycle(cycle)
    if not isinstance(path, (str, PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    out = Path(path)
    if out.suffix.lower() != ".gif":
        raise ValueError(f"path must end in .gif, got {str(out)!r}")
    p = integer("periods", periods, lo=1, hi=1000)
    rate = integer("fps", fps, lo=1, hi=100)
    if frames_per_period is None:
        f = max(2, round(rate * positive("seconds_per_period", seconds_per_period)))
    else:
        f = integer("frames_per_period", frames_per_period, lo=2, hi=10_000)
    d = integer("dpi", dpi, lo=10, hi=1000)
    size = figure_size(figsize)
    # The writer holds every frame until the file is written (RGBA, 4 bytes a pixel).
    frames, pixels = f * p + 1, round(size[0] * d) * round(size[1] * d)
    if frames * pixels * 4 > GIF_MEMORY_MAX:
        raise ValueError(f"periods, fps and dpi ask for {frames:,} frames of {pixels:,} pixels, "
                         f"{frames * pixels * 4 / 2**30:.3g} GiB held while the GIF is written; at most "
                         f"{GIF_MEMORY_MAX / 2**30:.3g} GiB: fewer periods, a lower fps or a lower dpi")

    s = _states(c, np.linspace(0.0, 2 * math.pi * p, frames))
    fig = Figure(figsize=size, dpi=d, layout="constrained")
    ax = fig.subplots()
    _frame(ax, s, _title(c), fontsize=8)
    static = [ax.patch, ax.title, ax.get_legend(), *ax.texts]

    # Text is most of the cost of a frame: render the static layer (axes, ticks, labels,
    # legend, gravity) once, show it as a figure image and draw only the swimmer on top.
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    background = np.asarray(canvas.buffer_rgba()).copy()
    fig.set_layout_engine("none")
    for artist in static:
        artist.set_visible(False)
    ax.set_axis_off()
    fig.figimage(background, origin="upper", zorder=-10)

    trail, = ax.plot([], [], color=PATH, lw=1)
    centre, = ax.plot([], [], color="k", lw=1, ls=":")
    buoyant, = ax.plot([], [], color=BUOYANT, lw=3, marker="o", markevery=[1], solid_capstyle="round")
    drag, = ax.plot([], [], color=DRAG, lw=3, solid_capstyle="round")
    hinge, = ax.plot([], [], "ko", ms=3)
    clock = ax.text(0.03, 0.95, "", transform=ax.transAxes, va="top", fontsize=9)

    out.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=rate)
    with writer.saving(fig, str(out), d):
        for i in range(len(s["t"])):
            hx, hy = s["hinge_x"][i], s["hinge_y"][i]
            trail.set_data(s["hinge_x"][: i + 1], s["hinge_y"][: i + 1])
            centre.set_data(s["centre_x"][: i + 1], s["centre_y"][: i + 1])
            buoyant.set_data([hx, s["buoyant_x"][i]], [hy, s["buoyant_y"][i]])
            drag.set_data([hx, s["drag_x"][i]], [hy, s["drag_y"][i]])
            hinge.set_data([hx], [hy])
            clock.set_text(f"t = {s['t'][i] / (2 * math.pi):.2f} periods")
            writer.grab_frame()
    return fig

"""The paper's Fig. 4: efficiency contours over the mean-speed colour map of an EfficiencyMap.

The figure's frame (panels, scales, labels and the ticks of the grid's own axes, γ and α0)
depends on the map's grid only, so it can be built before the map is known: `build_ahead`
builds it for the next `efficiency_map` over that grid (the `twolink map` command does so on
another thread while its sweep runs).
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np
from matplotlib import patheffects
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatterSciNotation, LogLocator, MaxNLocator

from .. import linearized
from .._validate import figure_size, integer, reals

#: The figure's size in inches.
FIGSIZE = (8.5, 7.0)


class _Frame(NamedTuple):
    """The figure before the map: the main panel, the top and side panels with their twins
    (for ŝ), the colour bar's axes, and the grid's cell edges (γ, α0)."""

    fig: Figure
    main: object
    top: object
    top_twin: object
    side: object
    side_twin: object
    cbar: object
    gamma_edges: np.ndarray
    alpha0_edges: np.ndarray


#: At most one frame built ahead, under its grid, size and style (`build_ahead`).
_AHEAD: dict = {}


def build_ahead(alpha0, gamma, *, figsize=FIGSIZE) -> None:
    """Build now the frame of the next `efficiency_map` of a map over ``alpha0`` × ``gamma``
    at ``figsize``, which that call then fills instead of building it: the same figure, with
    its building done beforehand (on the `twolink map` command's warm-up thread, beside the
    sweep). One frame is kept, and used only under the matplotlib style it was built in;
    building another replaces it. A grid that is no map's (`twolink.maps.grid_coordinate`
    refuses it) or a size of matplotlib's other forms builds nothing: the map and the figure
    themselves report."""
    from ..maps import grid_coordinate

    _AHEAD.clear()
    try:
        a, g = grid_coordinate("alpha0", alpha0), grid_coordinate("gamma", gamma)
    except (TypeError, ValueError):
        return
    key = _frame_key(a, g, figsize)
    if key is not None:
        _AHEAD[key] = _frame(a, g, figsize)


def _frame_key(a: np.ndarray, g: np.ndarray, figsize) -> tuple | None:
    """What a frame is built for: the grid, the size (in inches) and the style in effect (a
    frame takes matplotlib's settings as it is built); None for a size given otherwise."""
    import matplotlib

    try:
        size = tuple(float(x) for x in figsize)
    except (TypeError, ValueError):
        return None
    return a.tobytes(), g.tobytes(), size, repr(sorted(dict.items(matplotlib.rcParams)))


def _frame(a: np.ndarray, g: np.ndarray, figsize) -> _Frame:
    """Panels, scales, limits (the grid's cell edges), labels, and the ticks of γ and α0."""
    fig = Figure(figsize=figsize)
    # A canvas that can render: the contour labels measure their text with the figure's renderer,
    # which a bare Figure makes anew, through a dry run of a PNG print, for every level.
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 3, width_ratios=(4.0, 1.3, 0.15), height_ratios=(1.3, 4.0),
                          wspace=0.08, hspace=0.08)
    main = fig.add_subplot(gs[1, 0])
    top = fig.add_subplot(gs[0, 0], sharex=main)
    side = fig.add_subplot(gs[1, 1], sharey=main)
    cbar = fig.add_subplot(gs[1, 2])
    top_twin, side_twin = top.twinx(), side.twiny()
    main.set_xscale("log")
    main.xaxis.set_minor_locator(_LogTicksInView(10.0, subs="auto"))  # the scale's own, trimmed
    main.xaxis.set_major_formatter(_PlainLogLabels(10.0))  # the scale's own, in plain numbers
    main.xaxis.set_minor_formatter(_PlainLogLabels(10.0, labelOnlyBase=False))
    # the cells' extent, as the colour mesh sets it; α0 lives in [0, 2π): the cells end there,
    # so a grid that reaches the edge shows it as the axis's end.
    g_edges, a_edges = _edges(g, log=True), np.clip(_edges(a, log=False), 0.0, 2 * np.pi)
    main.set_xlim(g_edges[0], g_edges[-1])
    main.set_ylim(a_edges[0], a_edges[-1])
    main.set_xlabel("γ")
    main.set_ylabel("α0 (rad)")
    top.tick_params(labelbottom=False)
    side.tick_params(labelleft=False)
    for axis in (main.xaxis, main.yaxis, top.xaxis, side.yaxis):  # made now, not at the first render
        axis.get_major_ticks(len(axis.get_majorticklocs()))
        axis.get_minor_ticks(len(axis.get_minorticklocs()))
    main.set_autoscale_on(True)  # the limits above were for the ticks: the colour mesh sets them
    return _Frame(fig, main, top, top_twin, side, side_twin, cbar, g_edges, a_edges)


def efficiency_map(m, *, levels=None, cmap: str = "viridis", peaks: bool = True, figsize=FIGSIZE,
                   title: str | None = None):
    """Fig. 4 of the paper for the map ``m`` (a `twolink.EfficiencyMap`); returns the Figure.

    Main panel: E = P_tow/⟨P⟩ in percent as labelled contours over a colour gradient of the
    mean speed ŝ (L σ), γ on a log x-axis, α0 vertical; local maxima of E marked. Top panel: E
    and ŝ against γ at the α0 of the best efficiency, with the linearised enclosed area
    (`twolink.linearized.area`, the paper's Eq. 7; scaled to the E curve). Side panel: E
    and ŝ against α0 at the γ of the best efficiency. Non-converged points are masked (blank).
    A map under a `twolink.Hydrodynamics` names its model in the title; under "sbt" the points
    whose stroke leaves the valid α range are hatched (`EfficiencyMap.hydrodynamics_valid`) and
    Eq. 7's curve, which rests on RFT's k(0) = 6 at α = 0, is left out.

    levels: contour levels of E in percent: their number (an integer in [1, 100], placed by
        matplotlib's MaxNLocator; default about 8) or the levels themselves (a 1-D increasing
        sequence of finite numbers, at most 1000).
    """
    from ..maps import EfficiencyMap

    figsize = figure_size(figsize)
    levels = _levels(levels)

    if not isinstance(m, EfficiencyMap):
        raise TypeError(f"m must be a twolink.EfficiencyMap (from twolink.efficiency_map or EfficiencyMap.load), "
                        f"got {type(m).__name__}")
    a, g = np.asarray(m.alpha0, dtype=float), np.asarray(m.gamma, dtype=float)
    ok = m.converged
    e = np.ma.masked_where(~ok | ~np.isfinite(m.efficiency), 100.0 * m.efficiency)
    s = np.ma.masked_where(~ok | ~np.isfinite(m.mean_speed), m.mean_speed)

    f = _AHEAD.pop(_frame_key(a, g, figsize), None) or _frame(a, g, figsize)
    fig, ax = f.fig, f.main
    mesh = ax.pcolormesh(f.gamma_edges, f.alpha0_edges, s, cmap=cmap, shading="flat")
    if a.size >= 2 and g.size >= 2 and e.count() >= 4 and np.ptp(e.compressed()) > 0:
        cs = ax.contour(g, a, e, levels=levels if not isinstance(levels, int) else MaxNLocator(levels).tick_values(0, e.max()),
                        colors="white", linewidths=0.8)
        ax.clabel(cs, fmt=_percent, fontsize=7, inline=True)
    cb = fig.colorbar(mesh, cax=f.cbar)
    cb.set_label("mean speed ŝ (L σ)")
    hyd = m.settings.get("hydrodynamics") or None
    sbt = hyd is not None and hyd["model"] == "sbt"
    flagged = ~m.hydrodynamics_valid if sbt else np.zeros(e.shape, dtype=bool)
    if flagged.any():
        _hatch(ax, f.gamma_edges, f.alpha0_edges, flagged)

    best_e, best_a, best_g = m.best("efficiency")
    if np.isfinite(best_e):
        i, j = int(np.searchsorted(a, best_a)), int(np.searchsorted(g, best_g))
        ax.axhline(best_a, color="0.85", lw=0.6, ls=":")
        ax.axvline(best_g, color="0.85", lw=0.6, ls=":")
        if peaks:
            pk = m.peaks()
            ax.plot([p.gamma for p in pk], [p.alpha0 for p in pk], "r*", ms=11, mec="k", mew=0.6,
                    label="peaks of E", zorder=5)
            for n, p in enumerate(pk, 1):
                ax.annotate(str(n), (p.gamma, p.alpha0), xytext=(5, -9), textcoords="offset points",
                            fontsize=8, color="w", fontweight="bold", path_effects=[patheffects.withStroke(linewidth=1.5, foreground="k")])
            if pk:
                ax.legend(loc="lower right", fontsize=7, framealpha=0.6)
        _top_panel(f.top, f.top_twin, g, e[i], s[i], best_a, linearised=not sbt)
        _side_panel(f.side, f.side_twin, a, e[:, j], s[:, j], best_g)
    else:  # no curves: no second scales
        f.top_twin.remove()
        f.side_twin.remove()
    ratio = m.settings.get("drag_ratio", 0.5)
    model = f"drag ratio {ratio:g}" if hyd is None else (
        f"{hyd['model'].upper()} at L/R = {hyd['aspect_ratio']:g} (drag ratio {ratio:.4g})")
    head = title if title is not None else f"Efficiency E (%, contours) and mean speed ŝ (colour), {model}"
    if flagged.any():
        from ..hydrodynamics import Hydrodynamics

        lo, hi = Hydrodynamics.from_record(hyd, progress=False).valid_alpha
        head += (f"\nhatched: {int(flagged.sum())} of {flagged.size} points, whose stroke leaves the valid "
                 f"α range [{lo:.3g}, {hi:.3g}] (indicative figures)")
    fig.suptitle(head, fontsize=10)
    return fig


def _levels(levels):
    """`efficiency_map`'s ``levels``: a number of levels (8 for None) or an increasing array."""
    if levels is None:
        return 8
    if isinstance(levels, (numbers.Integral, np.integer)) and not isinstance(levels, (bool, np.bool_)):
        return integer("levels", levels, lo=1, hi=100)
    x = reals("levels", levels, ndim=1, allowed="an integer in [1, 100] or increasing finite real numbers")
    if not 1 <= x.size <= 1000 or np.any(np.diff(x) <= 0):
        raise ValueError(f"levels must be 1 to 1000 increasing finite real numbers, got {x.size} values"
                         f"{'' if x.size <= 1 else ', not increasing' if np.any(np.diff(x) <= 0) else ''}")
    return x


def _hatch(ax, gamma_edges, alpha0_edges, flagged):
    """Hatches the flagged cells, as one rectangle per run of flagged cells within each run of
    equal rows (a map's flags depend on α0 alone, so a few rectangles, not one patch per cell:
    that took 22 s for a 120 × 120 map)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    boxes, i, n = [], 0, flagged.shape[0]
    while i < n:
        k = i + 1
        while k < n and np.array_equal(flagged[k], flagged[i]):
            k += 1
        cells = np.flatnonzero(np.diff(np.concatenate(([0], flagged[i].astype(np.int8), [0]))))
        for j0, j1 in zip(cells[::2], cells[1::2]):
            x0, y0 = gamma_edges[j0], alpha0_edges[i]
            boxes.append(Rectangle((x0, y0), gamma_edges[j1] - x0, alpha0_edges[k] - y0))
        i = k
    ax.add_collection(PatchCollection(boxes, hatch="///", facecolor="none", edgecolor=(1.0, 1.0, 1.0, 0.45),
                                      linewidth=0.0, zorder=2), autolim=False)


def _top_panel(ax, tw, g, e, s, alpha0, linearised: bool = True):
    """E (on ``ax``) and ŝ (on its twin ``tw``) against γ at one α0, with the linearised
    enclosed area (Eq. 7) scaled to E where ``linearised``."""
    ax.plot(g, e, "C3-", lw=1.4, label="E (%)")
    area = linearized.area(alpha0, g)
    if linearised and e.count() and e.max() > 0:
        ax.plot(g, area / area.max() * e.max(), "k--", lw=1.0, label="linearised area (scaled)")
    ax.set_ylabel("E (%)", color="C3")
    tw.plot(g, s, "C0-", lw=1.2, label="ŝ")
    tw.set_ylabel("ŝ", color="C0")
    # Above the axes; matplotlib would measure every tick label of both y axes first, to lift
    # the title over an offset text, so it is left to do that only where there is one.
    fixed = {"y": 1.0} if not any(_offset_text(a.yaxis) for a in (ax, tw)) else {}
    ax.set_title(f"at α0 = {alpha0:.3g} (best E)", fontsize=8, loc="left", **fixed)
    lines = ax.get_lines() + tw.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=7, loc="upper right", framealpha=0.6)


def _side_panel(ax, tw, a, e, s, gamma):
    """E (on ``ax``) and ŝ (on its twin ``tw``) against α0 at one γ."""
    ax.plot(e, a, "C3-", lw=1.4, label="E (%)")
    ax.set_xlabel("E (%)", color="C3")
    tw.plot(s, a, "C0-", lw=1.2, label="ŝ")
    tw.set_xlabel("ŝ", color="C0")
    ax.text(0.97, 0.02, f"at γ = {gamma:.3g}", transform=ax.transAxes, fontsize=8, ha="right", va="bottom")


def _offset_text(axis) -> str:
    """The offset or multiplier an axis will write at its end, from its ticks as they are now."""
    formatter = axis.get_major_formatter()
    formatter.set_locs(axis.get_majorticklocs())
    return formatter.get_offset()


class _LogTicksInView(LogLocator):
    """A log axis's minor ticks, only those in view. matplotlib builds a Tick (two lines, two
    texts) for every location its locator returns, drawn or not, and the log scale's own
    locator returns the decades around the view too: on the default map's γ axis (shared by
    the top panel) 64 minor ticks for 32 drawn, 30 ms of a first render."""

    def __call__(self):
        locs = np.asarray(super().__call__())
        lo, hi = sorted(self.axis.get_view_interval())
        return locs[(locs >= lo * (1 - 1e-9)) & (locs <= hi * (1 + 1e-9))]


class _PlainLogLabels(LogFormatterSciNotation):
    """A log axis's labels as plain numbers (0.1, 1, 10) on the ticks matplotlib's own labels,
    where the view lies within [1e-4, 1e5] (beyond, matplotlib's 10^k): γ reads more easily
    so, and the figure needs no mathtext parser (its first use is some 40 ms)."""

    def __call__(self, x, pos=None):
        label = super().__call__(x, pos)
        lo, hi = sorted(self.axis.get_view_interval())
        return f"{x:g}".replace("-", "\N{MINUS SIGN}") if label and lo >= 1e-4 and hi <= 1e5 else label


def _edges(x: np.ndarray, *, log: bool) -> np.ndarray:
    """Cell edges around the centres x (geometric midpoints on a log axis)."""
    if x.size == 1:
        return np.array([x[0] / 1.2, x[0] * 1.2]) if log else np.array([x[0] - 0.05, x[0] + 0.05])
    y = np.log(x) if log else x
    mid = 0.5 * (y[1:] + y[:-1])
    ed = np.concatenate([[y[0] - (mid[0] - y[0])], mid, [y[-1] + (y[-1] - mid[-1])]])
    return np.exp(ed) if log else ed


def _percent(v: float) -> str:
    return f"{v:.2g}%"

"""The figures of issue 4 (Fig. 2, Fig. 3, the swimmer and its animation) under the Agg
backend, and the CLI subcommands that write them."""

from __future__ import annotations

import io
import math
import os

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_hex  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from PIL import Image  # noqa: E402

import twolink  # noqa: E402
from twolink import cli  # noqa: E402
from twolink.plot.geometry import connection, limit_cycles  # noqa: E402
from twolink.plot.drawing import animate, swimmer  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def _draw(fig: Figure) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=40)
    assert buf.getvalue().startswith(PNG)


def _axes(fig: Figure) -> dict:
    return {ax.get_label(): ax for ax in fig.axes if ax.get_label()}


@pytest.fixture(scope="module")
def cycle():
    c = twolink.limit_cycle(3.0, 0.3)
    assert c.converged
    return c


def test_fig2_connection_curls_and_rotation():
    fig = connection(gamma=1.0, resolution=40, arrows=6)
    assert isinstance(fig, Figure)
    axes = _axes(fig)
    assert {"x'", "y'", "C_theta"} <= set(axes)
    for name in ("x'", "y'"):
        ax = axes[name]
        assert ax.collections, "no curl colour map"
        quivers = [c for c in ax.collections if type(c).__name__ == "Quiver"]
        assert len(quivers) == 1 and quivers[0].N == 36
        # The connection is a one-form in α: horizontal arrows.
        assert np.all(quivers[0].V == 0) and np.any(quivers[0].U != 0)
    dashed = [ln for ln in axes["C_theta"].get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == 1
    x, y = dashed[0].get_data()
    np.testing.assert_allclose(y, np.asarray(x) / 2)  # the equilibrium θ = α/2
    assert len(fig.axes) == 6  # three panels and their colour bars
    _draw(fig)


def test_fig3_exact_cycles_and_ellipses():
    amps = [1.2, 2.0, 3.1]
    fig = limit_cycles(gamma=1 / 6, alpha0=amps, samples=120)
    assert isinstance(fig, Figure)
    ax = _axes(fig)["cycles"]
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert len(solid) == len(dashed) == len(amps)
    for a0, s, d in zip(amps, solid, dashed):
        assert to_hex(s.get_color()) == to_hex(d.get_color())
        # Each exact cycle sweeps α over [0, α0], like its ellipse.
        assert np.max(s.get_xdata()) == pytest.approx(a0, rel=1e-3)
        assert np.max(d.get_xdata()) == pytest.approx(a0, rel=1e-3)
    _draw(fig)


def test_default_fig3_amplitudes_are_the_papers():
    from twolink.plot.geometry import FIG3_ALPHA0

    assert FIG3_ALPHA0[0] == pytest.approx(1.2) and FIG3_ALPHA0[-1] == pytest.approx(3.1)


def test_swimmer_draws_unit_links_along_the_hinge_path(cycle):
    n = 5
    fig = swimmer(cycle, n=n, samples=100)
    assert isinstance(fig, Figure)
    ax = _axes(fig)["swimmer"]
    links = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
    assert len(links) == 2 * n  # a buoyant and a drag arm at each instant
    colours = {to_hex(ln.get_color()) for ln in links}
    assert len(colours) == 2  # the two arms are told apart
    for ln in links:
        x, y = ln.get_data()
        assert math.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(1.0, abs=1e-12)
    # At t = 0 the hinge is at the origin and the buoyant arm along e(θ0 - α(0)/2).
    t0 = links[0]
    phi = cycle.theta0 - cycle.stroke(0.0)[0] / 2
    np.testing.assert_allclose(t0.get_xydata(), [[0, 0], [-math.sin(phi), math.cos(phi)]], atol=1e-12)
    # The hinge path ends displaced by the net displacement per period.
    path = max(ax.get_lines(), key=lambda ln: len(ln.get_xdata()))
    x, y = path.get_data()
    assert (x[-1] - x[0], y[-1] - y[0]) == pytest.approx((cycle.hinge_dx, cycle.hinge_dy), abs=1e-9)
    # Gravity: an arrow pointing down (to -y).
    arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None and t.xycoords == "axes fraction"]
    assert len(arrows) == 1 and arrows[0].xy[1] < arrows[0].xyann[1] and arrows[0].xy[0] == arrows[0].xyann[0]
    assert ax.get_aspect() == 1.0
    _draw(fig)


def test_swimmer_over_several_periods(cycle):
    fig = swimmer(cycle, n=7, periods=3, samples=60)
    path = max(_axes(fig)["swimmer"].get_lines(), key=lambda ln: len(ln.get_xdata()))
    x, y = path.get_data()
    assert (x[-1] - x[0], y[-1] - y[0]) == pytest.approx((3 * cycle.hinge_dx, 3 * cycle.hinge_dy), abs=1e-9)
    _draw(fig)


def test_animate_writes_a_gif(cycle, tmp_path):
    out = tmp_path / "sub" / "swim.gif"
    fig = animate(cycle, out, periods=1, fps=4, seconds_per_period=1.0, dpi=40)
    assert isinstance(fig, Figure) and "swimmer" in _axes(fig)
    assert out.stat().st_size > 0
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == 5  # 4 frames per period and the last instant
        assert im.info["duration"] == 250


def test_an_animation_too_large_to_hold_is_refused_before_drawing(cycle, tmp_path, monkeypatch):
    # --periods 1000 --fps 100: 200,001 frames the Pillow writer keeps, 119 GiB (it grew by
    # 20 MB/s until the machine ran out).
    import twolink.plot.drawing as drawing

    monkeypatch.setattr(drawing, "_states", lambda *a, **k: pytest.fail("drawing started"))
    with pytest.raises(ValueError, match=r"200,001 frames .* at most 2 GiB: fewer periods"):
        animate(cycle, tmp_path / "big.gif", periods=1000, fps=100)
    assert not (tmp_path / "big.gif").exists()


def test_plot_functions_reject_bad_input(cycle, tmp_path):
    with pytest.raises(ValueError, match="gamma"):
        connection(gamma=-1.0)
    with pytest.raises(ValueError, match="alpha0"):
        limit_cycles(alpha0=[7.0])
    with pytest.raises(TypeError, match="cycle"):
        swimmer("not a cycle")
    with pytest.raises(ValueError, match="n must be"):
        swimmer(cycle, n=0)
    with pytest.raises(ValueError, match=".gif"):
        animate(cycle, tmp_path / "swim.mp4")
    stuck = twolink.limit_cycle(3.0, 0.3, max_periods=2, theta_guess=3.0, rtol=1e-12)
    with pytest.raises(ValueError, match="did not converge"):
        swimmer(stuck)


def test_plot_namespace_gives_the_functions():
    import twolink.plot.drawing  # noqa: F401  (the submodule is imported, as by any user)

    for name in ("efficiency_map", "connection", "limit_cycles", "swimmer", "animate"):
        assert callable(getattr(twolink.plot, name)), name


def _nonempty(path, magic=None):
    assert path.is_file() and path.stat().st_size > 0
    if magic:
        assert path.read_bytes().startswith(magic)


def test_cli_writes_the_figures(tmp_path, capsys):
    assert cli.main(["fig2", "--out", str(tmp_path / "f2.png")]) == 0
    _nonempty(tmp_path / "f2.png", PNG)
    assert cli.main(["fig3", "--alpha0", "1.2,2.5", "--out", str(tmp_path / "f3.png")]) == 0
    _nonempty(tmp_path / "f3.png", PNG)
    assert cli.main(["swimmer", "--n", "4", "--out", str(tmp_path / "s.png")]) == 0
    _nonempty(tmp_path / "s.png", PNG)
    assert cli.main(["animate", "--periods", "1", "--fps", "3", "--out", str(tmp_path / "a.gif")]) == 0
    _nonempty(tmp_path / "a.gif", b"GIF8")
    assert "wrote" in capsys.readouterr().out
    assert cli.main(["animate", "--out", str(tmp_path / "a.png")]) == 2
    assert ".gif" in capsys.readouterr().err


def test_cli_figures_writes_every_figure(tmp_path, monkeypatch):
    pytest.importorskip("twolink.maps")
    pytest.importorskip("twolink.plot.fig4")
    # A tiny Fig. 4 grid and a short GIF keep the test short (the defaults: 24 × 24, 2 periods).
    monkeypatch.setattr(cli, "FIGURES_ALPHA0", "0.5:3:3")
    monkeypatch.setattr(cli, "FIGURES_GAMMA", "0.1:10:3:log")
    monkeypatch.setattr(cli, "FIGURES_GIF", {"periods": 1, "fps": 3})
    assert cli.main(["figures", str(tmp_path / "all")]) == 0
    for name in ("fig2.png", "fig3.png", "swimmer.png", "fig4.png"):
        _nonempty(tmp_path / "all" / name, PNG)
    _nonempty(tmp_path / "all" / "swimmer.gif", b"GIF8")


def test_plots_accept_strokes():
    stroke = twolink.Fourier(1.5, [0.2, 0.0], [1.2, 0.1])
    fig = twolink.plot.limit_cycles(gamma=0.3, alpha0=[1.5, stroke])
    ax = fig.axes[0]
    # the sinusoid: cycle and ellipse; the Fourier stroke: its cycle only; and the equilibrium
    assert len(ax.lines) == 4
    cycle = twolink.limit_cycle(stroke, 0.3, samples=64)
    drawn = ax.lines[2]
    np.testing.assert_allclose(drawn.get_xdata()[::50], twolink.limit_cycle(stroke, 0.3, samples=400).alpha[::50])
    assert cycle.converged
    assert isinstance(twolink.plot.swimmer(cycle), Figure)


def _labelled_figure(**kw) -> Figure:
    fig = Figure(figsize=(6.0, 5.0), **kw)
    ax = fig.add_subplot()
    ax.plot([1, 10, 100], [0, 1, 0])
    ax.set_xscale("log")
    ax.set_xlabel("γ")
    ax.set_ylabel("α0 (rad)")
    fig.suptitle("a title")
    return fig


def test_save_crops_a_png_as_matplotlib_tight_does(tmp_path):
    """One render cropped to the drawn pixels: the picture of bbox_inches="tight" (whose box
    is the artists' extents, a pixel or two larger than their ink), the same margin of
    background around it."""
    from twolink.plot._render import PAD_INCHES, save

    ours, tight = tmp_path / "ours.png", tmp_path / "tight.png"
    save(_labelled_figure(), ours, dpi=100)
    _labelled_figure().savefig(tight, dpi=100, bbox_inches="tight")
    a, b = np.asarray(Image.open(ours)), np.asarray(Image.open(tight))
    assert a.shape[2] == 3 and b.shape[2] == 4 and (b[:, :, 3] == 255).all()  # opaque: written as RGB
    b = b[:, :, :3]
    assert abs(a.shape[0] - b.shape[0]) <= 4 and abs(a.shape[1] - b.shape[1]) <= 4
    drawn = np.any(a != a[0, 0], axis=2)
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    pad = round(PAD_INCHES * 100)
    assert (rows[0], cols[0]) == (pad, pad)
    assert (a.shape[0] - 1 - rows[-1], a.shape[1] - 1 - cols[-1]) == (pad, pad)
    # the same picture: the mean colour of each row agrees once aligned at the first drawn row
    tight_rows = np.flatnonzero(np.any(b != b[0, 0], axis=2).any(axis=1))
    n = min(rows[-1] - rows[0], tight_rows[-1] - tight_rows[0])
    mine = a[rows[0]:rows[0] + n, :, :3].mean(axis=(1, 2))
    theirs = b[tight_rows[0]:tight_rows[0] + n, :, :3].mean(axis=(1, 2))
    assert np.corrcoef(mine, theirs)[0, 1] > 0.95
    assert Image.open(ours).info["dpi"] == pytest.approx((100, 100), abs=0.1)


def test_save_keeps_the_alpha_of_a_transparent_figure(tmp_path):
    """Only an opaque picture loses its alpha channel: a transparent background stays one, pixel
    for pixel what matplotlib renders, with matplotlib's metadata."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from twolink.plot._render import save

    fig = _labelled_figure()
    fig.patch.set_alpha(0.0)
    save(fig, tmp_path / "f.png", dpi=50)
    image = Image.open(tmp_path / "f.png")
    assert image.mode == "RGBA" and image.info["Software"].startswith("Matplotlib")
    a = np.asarray(image)
    assert a[0, 0, 3] == 0 and a[:, :, 3].max() == 255
    fig.set_dpi(50)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    whole = np.asarray(canvas.buffer_rgba())
    drawn = np.flatnonzero((whole[:, :, 3] > 0).any(axis=1)), np.flatnonzero((whole[:, :, 3] > 0).any(axis=0))
    pad = round(0.1 * 50)
    inner = a[pad:-pad, pad:-pad]
    assert np.array_equal(inner, whole[drawn[0][0]:drawn[0][-1] + 1, drawn[1][0]:drawn[1][-1] + 1])


def test_save_leaves_what_reaches_the_edge_and_other_formats_to_matplotlib(tmp_path):
    """A drawing at the canvas's edge may go beyond it: matplotlib's tight box then, as for PDF."""
    from twolink.plot._render import save

    def edge() -> Figure:
        fig = _labelled_figure()
        fig.axes[0].set_position([0.0, 0.0, 1.0, 1.0])
        fig.axes[0].set_facecolor("tab:red")
        return fig

    ours, tight = tmp_path / "ours.png", tmp_path / "tight.png"
    save(edge(), ours, dpi=50)
    edge().savefig(tight, dpi=50, bbox_inches="tight")
    assert np.array_equal(np.asarray(Image.open(ours)), np.asarray(Image.open(tight)))
    fig = _labelled_figure()
    canvas, dpi = fig.canvas, fig.dpi
    save(fig, tmp_path / "f.pdf")
    assert (tmp_path / "f.pdf").read_bytes()[:4] == b"%PDF"
    save(fig, tmp_path / "f.png", dpi=50)
    assert fig.canvas is canvas and fig.dpi == dpi  # the figure is left as it was


def _grid_figure(overlap: bool = False) -> Figure:
    """Four panels, two of them with twins, as Fig. 4 has; with ``overlap`` a fifth axes over
    two of them (so that two halves would draw on common pixels)."""
    fig = Figure(figsize=(6.0, 5.0))
    axes = fig.subplots(2, 2, gridspec_kw=dict(hspace=0.7, wspace=0.5)).ravel()
    for n, ax in enumerate(axes):
        ax.plot([1, 2, 3], [n, 3 - n, n], label=f"line {n}")
        ax.set_title(f"panel {n}")
    axes[0].twinx().plot([1, 3], [10, 0], "C1")
    axes[3].twiny().plot([0, 5], [1, 2], "C2")
    axes[1].legend()
    if overlap:
        fig.add_axes([0.3, 0.3, 0.4, 0.4]).plot([0, 1], [1, 0], "k")
    fig.suptitle("in two")
    return fig


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
@pytest.mark.parametrize("overlap", [False, True])
def test_a_png_rendered_in_two_processes_is_the_same_picture(tmp_path, overlap, monkeypatch):
    """Half the axes rendered by a forked process, put together with the rest: the pixels of
    one render; where the halves would meet it is one render, and a child that fails leaves
    the work to this process."""
    from twolink.plot import _render

    monkeypatch.setattr(_render, "_CAN_FORK", True)
    one, two = tmp_path / "one.png", tmp_path / "two.png"
    _render.save(_grid_figure(overlap), one, dpi=60)
    fig = _grid_figure(overlap)
    halves = []
    drawn_in_two = _render._drawn_in_two
    monkeypatch.setattr(_render, "_drawn_in_two", lambda f: halves.append(drawn_in_two(f)) or halves[-1])
    _render.save(fig, two, dpi=60, in_two=True)
    assert (halves[0] is None) == overlap  # the halves meet over the fifth axes
    assert np.array_equal(np.asarray(Image.open(one)), np.asarray(Image.open(two)))
    assert all(ax.get_visible() for ax in fig.axes)  # the figure is left as it was

    parent = os.getpid()
    fig = _grid_figure()
    draw = fig.axes[-1].draw

    def draw_here_only(renderer):
        if os.getpid() != parent:
            raise RuntimeError("the child fails")
        draw(renderer)

    fig.axes[-1].draw = draw_here_only
    halves.clear()
    _render.save(fig, two, dpi=60, in_two=True)
    assert halves == [None]
    if not overlap:
        assert np.array_equal(np.asarray(Image.open(one)), np.asarray(Image.open(two)))

    def no_fork():
        raise OSError("no processes left")

    monkeypatch.setattr(os, "fork", no_fork)  # a machine that will not fork: one render
    halves.clear()
    _render.save(_grid_figure(overlap), two, dpi=60, in_two=True)
    assert halves == [None]
    assert np.array_equal(np.asarray(Image.open(one)), np.asarray(Image.open(two)))
    monkeypatch.setattr(_render, "_cores", lambda: 1)  # one core: one render, no fork tried
    halves.clear()
    _render.save(_grid_figure(overlap), two, dpi=60, in_two=True)
    assert halves == []


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_render_in_two_that_fails_here_does_not_wait_for_its_child(monkeypatch):
    """This process's half failing (or Ctrl-C) ends the child too, however much it had to
    write: the error comes out at once, and no child is left behind."""
    import time

    from twolink.plot import _render

    monkeypatch.setattr(_render, "_CAN_FORK", True)
    fig = _grid_figure()
    fig.set_dpi(400)  # a child's picture larger than a pipe holds
    parent, draw = os.getpid(), fig.axes[0].draw

    def draw_in_the_child_only(renderer):
        if os.getpid() == parent:
            raise KeyboardInterrupt
        draw(renderer)

    fig.axes[0].draw = draw_in_the_child_only
    children, fork = [], os.fork
    monkeypatch.setattr(os, "fork", lambda: children.append(fork()) or children[-1])
    began = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        _render._drawn_in_two(fig)
    assert time.monotonic() - began < 30
    (child,) = children
    with pytest.raises(ChildProcessError):  # ended, and reaped
        os.waitpid(child, os.WNOHANG)


def test_levels_and_figure_sizes_are_checked():
    # levels=10**6 ran for minutes (a million contour levels); other values gave raw errors.
    import twolink
    from twolink.plot import efficiency_map as draw
    m = twolink.efficiency_map([1.0, 2.0, 3.0], [0.5, 1.0], progress=False)
    for levels, exc in ((10**6, ValueError), (-1, ValueError), (1.5, ValueError), ("x", TypeError),
                        ([float("nan")], ValueError), ([0.2, 0.1], ValueError), (True, TypeError)):
        with pytest.raises(exc, match="levels must be"):
            draw(m, levels=levels)
    draw(m, levels=5)
    draw(m, levels=[0.05, 0.1, 0.2])
    c = twolink.limit_cycle(2.0, 0.5)
    for figsize, exc in (((0, 0), ValueError), ((1e6, 1e6), ValueError), (3.0, TypeError), (("a", 2), TypeError)):
        for plot in (lambda: draw(m, figsize=figsize), lambda: twolink.plot.connection(figsize=figsize, resolution=10),
                     lambda: twolink.plot.swimmer(c, figsize=figsize)):
            with pytest.raises(exc, match="figsize must be a pair"):
                plot()

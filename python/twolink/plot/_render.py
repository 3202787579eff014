"""Writing figures to files, and getting matplotlib ready on another thread.

`save` writes a figure cropped to what is drawn plus a margin, as ``bbox_inches="tight"`` does,
but a PNG in one render: matplotlib's tight box costs a layout pass and a measuring pass before
the real render, about half of a figure's time; the box of the drawn pixels costs nothing.
Files are written atomically (`twolink._checkpoint.write_atomic`). A PNG can be rendered by
two processes at once (`_drawn_in_two`). `warm_up` imports matplotlib and builds Fig. 4's
frame, so that a command can do it while its sweep runs (the sweep works with the interpreter
detached).
"""

from __future__ import annotations

import gc
import os
import sys
from pathlib import Path

from .._checkpoint import write_atomic

#: The margin around what is drawn, in inches (matplotlib's default savefig.pad_inches).
PAD_INCHES = 0.1
#: zlib's level for a cropped PNG: on Fig. 4 at 150 dpi, level 3 compresses in two thirds of
#: the time of Pillow's default 6, to a file 8 % larger (RGB: still smaller than matplotlib's RGBA).
PNG_COMPRESS_LEVEL = 3


def save(fig, path, *, dpi: float = 150, in_two: bool = False) -> Path:
    """Write ``fig`` to ``path`` (the format from its suffix) at ``dpi``, cropped to what is
    drawn plus `PAD_INCHES`. A PNG is rendered once and cropped to its drawn pixels; anything
    drawn at the canvas's edge (so perhaps beyond it), and every other format, is left to
    matplotlib's ``bbox_inches="tight"``. ``in_two``: a PNG is rendered by two processes at
    once where that can be done and there are two cores to do it (`_drawn_in_two`), the same
    pixels."""
    path = Path(path)
    fmt = path.suffix.lower()[1:] or None
    if fmt != "png":
        return write_atomic(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight"))
    import numpy as np

    canvas, figure_dpi = fig.canvas, fig.dpi
    try:
        fig.set_dpi(dpi)
        pixels = _drawn_in_two(fig) if in_two and _CAN_FORK and _cores() > 1 else None
        if pixels is None:
            pixels = _drawn(fig)
        drawn = pixels != pixels[0, 0]  # the corner is background unless the drawing reaches the edge
        rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        h, w = pixels.shape
        inside = rows.size and rows[0] > 0 and cols[0] > 0 and rows[-1] < h - 1 and cols[-1] < w - 1
        if inside:  # the drawn box and the margin around it (of background, where beyond the canvas)
            pad = round(PAD_INCHES * dpi)
            (top, bottom), (left, right) = (rows[0], rows[-1] + 1), (cols[0], cols[-1] + 1)
            out = np.empty((bottom - top + 2 * pad, right - left + 2 * pad), np.uint32)
            out[...] = pixels[0, 0]
            out[pad:-pad or None, pad:-pad or None] = pixels[top:bottom, left:right]
            write_atomic(path, lambda f: _write_png(f, out.view(np.uint8).reshape(*out.shape, 4), dpi))
    finally:
        fig.set_canvas(canvas)
        fig.set_dpi(figure_dpi)
    if not inside:
        write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=dpi, bbox_inches="tight"))
    return path


#: Whether a process can be forked to render half a figure (Linux: elsewhere fork is either
#: missing or, as on macOS, unsafe once system frameworks are loaded).
_CAN_FORK = hasattr(os, "fork") and sys.platform.startswith("linux")


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _drawn(fig):
    """The figure rendered by Agg at its dpi: its pixels as an (h, w) array of RGBA words."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    agg = FigureCanvasAgg(fig)
    agg.draw()
    return np.asarray(agg.buffer_rgba()).view(np.uint32)[:, :, 0]


def _drawn_in_two(fig):
    """`_drawn`, with a forked process rendering about half the figure's axes (each with the
    axes at its place, as its twins; by number of axes) while this one renders the rest (the first axes among them) and
    the figure's own artists: matplotlib renders in Python, holding the interpreter, so this
    takes what the larger half takes. The halves are put together where the child drew: the
    same pixels as one render, as long as they draw on no common pixel (checked; axes apart on
    a grid do not). None where this cannot be done: one group of axes, a child that failed,
    or halves that meet."""
    import warnings

    import numpy as np

    groups = {}  # the axes by their place: twins, drawn on one another's pixels, go together
    for ax in fig.axes:
        groups.setdefault(tuple(ax.get_position().bounds), []).append(ax)
    halves = [[], []]  # this process's and the child's: by number of axes, the first group here
    for g in groups.values():
        halves[len(halves[1]) < len(halves[0])].extend(g)
    theirs = {id(a) for a in halves[1] if a.get_visible()}
    if not theirs:
        return None
    try:
        read, write = os.pipe()
    except OSError:  # out of file descriptors: one render
        return None
    try:
        with warnings.catch_warnings():  # forking beside idle threads (the sweep's pool): Python 3.12 warns
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
    except OSError:  # no process to be had: one render
        os.close(read)
        os.close(write)
        return None
    if pid == 0:  # the child: only its axes, on the figure's background
        try:
            os.close(read)
            for artist in fig.get_children():
                if artist is not fig.patch and id(artist) not in theirs:
                    artist.set_visible(False)
            with os.fdopen(write, "wb") as out:
                out.write(_drawn(fig).tobytes())
            os._exit(0)
        except BaseException:  # noqa: BLE001 (the parent renders alone)
            os._exit(1)
    os.close(write)
    reader = os.fdopen(read, "rb")
    try:
        hidden = [a for a in fig.axes if id(a) in theirs]
        for a in hidden:
            a.set_visible(False)
        try:
            mine = _drawn(fig)
        finally:
            for a in hidden:
                a.set_visible(True)
        data = reader.read()
    finally:  # closed first: a child still writing (this render failed, Ctrl-C) stops, not waits
        reader.close()
        _, status = os.waitpid(pid, 0)
    if status != 0 or len(data) != mine.nbytes:
        return None
    other = np.frombuffer(data, np.uint32).reshape(mine.shape)
    background = mine[0, 0]
    drawn = other != background
    if other[0, 0] != background or (drawn & (mine != background)).any():
        return None
    return np.where(drawn, other, mine)


def _write_png(f, rgba, dpi: float) -> None:
    """An RGBA image to a PNG file object through Pillow (matplotlib's own PNG writer), with
    matplotlib's metadata; as RGB when it is opaque (a quarter fewer bytes to compress), at
    zlib level `PNG_COMPRESS_LEVEL`."""
    import matplotlib
    from PIL import Image, PngImagePlugin

    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    image = Image.fromarray(rgba)  # RGBA, from the shape
    if rgba[:, :, 3].min() == 255:
        image = image.convert("RGB")
    image.save(f, format="png", pnginfo=info, dpi=(dpi, dpi), compress_level=PNG_COMPRESS_LEVEL)


def warm_up(map_grid=None) -> None:
    """Import matplotlib's figure, Agg canvas and Fig. 4, and given ``map_grid`` (alpha0,
    gamma) build Fig. 4's frame for a map over it (`fig4.build_ahead`). Failures are left for
    the figure itself to report. The collector is off meanwhile, for the whole process (the
    command that calls this waits in a sweep meanwhile): the import makes some 50,000 objects
    to keep and no garbage, and collecting would only walk them (30 ms of the warm-up's 0.47 s
    here)."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        from . import fig4  # (and matplotlib's figure and Agg canvas with it)

        if map_grid is not None:
            fig4.build_ahead(*map_grid)
    except Exception:  # noqa: BLE001 (reported when the figure is drawn)
        pass
    finally:
        if collecting:
            gc.enable()

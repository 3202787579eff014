"""The command line: `twolink SUBCOMMAND ...` (also `python -m twolink`).

One small function per subcommand; the work is done by the library. Values are checked by
the library's own checks (`twolink._validate`) as they are parsed, output paths before any
work starts, and every failure is one line on stderr and exit status 2 (130 on Ctrl-C).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import math
import os
import re
import sys
import threading
from pathlib import Path

from . import _validate as check
from .optimize import (MAX_HARMONICS, MAX_ITERATIONS, MAX_STARTS, _check_max_rate, _check_range, optimize_stroke,
                       stroke_limits, unit_direction)

#: The default map of `twolink map`: the paper's Fig. 4 ranges, but α0 up to 2π - 1e-3, since E
#: and ŝ rise all the way to the model's edge α0 = 2π (where the links fold onto each other);
#: cycles converge closer still, but E changes there only in the fourth digit (0.3142 % against
#: 0.3143 % at 2π - 1e-8; benches/readme_figures.py), and 1e-3 is the gait optimiser's margin.
DEFAULT_ALPHA0 = "0.05:6.28219:120"
DEFAULT_GAMMA = "0.1:10:120:log"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n")


def _float(text: str) -> float:
    try:
        if "/" in text:
            num, den = text.split("/", 1)
            return float(num) / float(den)
        return float(text)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _checked(name: str, parse, validate):
    """An argparse type: ``parse`` the text, then ``validate`` it (a `twolink._validate` check,
    the library's own), its ValueError/TypeError becoming argparse's one-line message."""
    def convert(text: str):
        try:
            return validate(parse(text))
        except (ValueError, TypeError) as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    convert.__name__ = name
    return convert


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def _integer(name: str, lo: int = 1, hi: int | None = None):
    return _checked(name, _int, lambda n: check.integer(name, n, lo=lo, hi=hi))


_gamma = _checked("gamma", _float, check.gamma)
_alpha0 = _checked("alpha0", _float, check.alpha0)
_drag_ratio = _checked("drag_ratio", _float, check.drag_ratio)
_rtol = _checked("rtol", _float, check.rtol)
_atol = _checked("atol", _float, check.atol)
_threads = _integer("threads", 1, 65536)


#: The most points an axis given as START:STOP:N may have (80 MB of coordinates).
GRID_MAX = 10_000_000


def grid(text: str, *, allow_log: bool = True):
    """START:STOP:N[:log] as a numpy array (N points, linear or log-spaced)."""
    import numpy as np

    parts = text.split(":")
    log = len(parts) == 4 and parts[3] == "log"
    if len(parts) not in (3, 4) or (len(parts) == 4 and not (log and allow_log)):
        form = "START:STOP:N[:log]" if allow_log else "START:STOP:N"
        raise argparse.ArgumentTypeError(f"expected {form}, got {text!r}")
    start, stop = _float(parts[0]), _float(parts[1])
    try:
        n = int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"N must be an integer >= 1, got {parts[2]!r}") from None
    if n < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise argparse.ArgumentTypeError(f"expected finite START, STOP and N >= 1, got {text!r}")
    if n > GRID_MAX:  # before the array is made (1e9 points: 8 GB, a MemoryError traceback or the OOM killer)
        raise argparse.ArgumentTypeError(f"N must be at most {GRID_MAX:,} points an axis, got {n:,}")
    if log:
        if start <= 0 or stop <= 0:
            raise argparse.ArgumentTypeError(f"a log grid needs START, STOP > 0, got {text!r}")
        return np.geomspace(start, stop, n)
    return np.linspace(start, stop, n)


def _numbers(text: str) -> list[float]:
    """A,B,...: numbers separated by commas, none empty."""
    parts = text.split(",")
    if not all(t.strip() for t in parts):
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas (A,B,...), got {text!r}")
    return [_float(t) for t in parts]


def _values(name: str, parse, **bounds):
    """An argparse type for a grid or list of values of ``name``, each checked by `reals`."""
    def convert(text: str):
        try:
            return check.reals(name, parse(text), **bounds)
        except (ValueError, TypeError) as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    convert.__name__ = name
    return convert


_alpha_grid = _values("alpha0", lambda text: grid(text, allow_log=False), **check.ALPHA0_RANGE)
_gamma_grid = _values("gamma", grid, **check.GAMMA_RANGE)
_alpha_list = _values("alpha0", _numbers, **check.ALPHA0_RANGE)


def _common_tolerances(p):
    p.add_argument("--drag-ratio", type=_drag_ratio, default=None,
                   help=f"drag ratio η∥/η⊥ in [{check.DRAG_RATIO_MIN:g}, 1] (default {check.PAPER_DRAG_RATIO:g}; set by "
                   "--hydrodynamics when that is given)")
    p.add_argument("--rtol", type=_rtol, default=check.DEFAULTS["rtol"], help="relative tolerance, in [1e-13, 1e-3] (default 1e-8)")
    p.add_argument("--atol", type=_atol, default=check.DEFAULTS["atol"], help="absolute tolerance, in [1e-300, 1e-3] (default 1e-10)")


def _hydrodynamics_options(p, default: str = "RFT at --drag-ratio"):
    p.add_argument("--hydrodynamics", choices=("sbt", "rft", "paper"), default=None,
                   help="resistance model: sbt (slender-body theory with the links' interactions), rft (RFT with "
                   "slender-body coefficients) or paper (η⊥ = 1, η∥ = 1/2); sets the drag ratio (default: "
                   f"{default})")
    p.add_argument("--aspect-ratio", type=_checked("aspect_ratio", _float, _aspect_ratio), default=None, metavar="L/R",
                   help="link length over radius, for --hydrodynamics (required with it): > e^(3/2) ≈ 4.482 and "
                   "<= 1e20, in [10, 1e6] for sbt")


def _aspect_ratio(x: float) -> float:
    from .hydrodynamics import _aspect

    return _aspect(x)


def _hydrodynamics(args):
    """The `Hydrodynamics` of --hydrodynamics/--aspect-ratio, or None; sets ``args.drag_ratio``
    (where the command has one) to its default when neither gives it."""
    given = getattr(args, "drag_ratio", None) is not None
    if hasattr(args, "drag_ratio") and not given:
        args.drag_ratio = check.PAPER_DRAG_RATIO
    if args.hydrodynamics is None:
        if args.aspect_ratio is not None:
            raise ValueError("--aspect-ratio needs --hydrodynamics")
        return None
    if args.aspect_ratio is None:
        raise ValueError("--hydrodynamics needs --aspect-ratio")
    if given:
        raise ValueError("--drag-ratio is set by --hydrodynamics; give one of them")
    from .hydrodynamics import Hydrodynamics

    return Hydrodynamics(args.aspect_ratio, args.hydrodynamics, progress=not getattr(args, "no_progress", False))


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="twolink", description="The buoyant two-link swimmer at low Reynolds number "
                "(Burton, Hatton, Choset & Hosoi, Phys. Fluids 22, 091703, 2010).")
    from . import __version__

    p.add_argument("--version", action="version", version=f"twolink {__version__}")
    sub = p.add_subparsers(dest="command", metavar="SUBCOMMAND", parser_class=_Parser)

    m = sub.add_parser("map", help="efficiency and speed map over (α0, γ), like the paper's Fig. 4",
                       description="Compute the efficiency map over (α0, γ) in parallel, write the figure "
                       "and the data, and print a summary.")
    m.add_argument("--alpha0", type=_alpha_grid, default=DEFAULT_ALPHA0, metavar="START:STOP:N",
                   help=f"stroke amplitudes α0 in [1e-4, 2π) (default {DEFAULT_ALPHA0}, up to 2π - 1e-3)")
    m.add_argument("--gamma", type=_gamma_grid, default=DEFAULT_GAMMA, metavar="START:STOP:N[:log]",
                   help=f"buoyancy ratios γ > 0 (default {DEFAULT_GAMMA})")
    _common_tolerances(m)
    m.add_argument("--threads", type=_threads, default=None, help="worker threads (default: every core)")
    m.add_argument("--out", type=Path, default=Path("twolink-map.png"), metavar="FIG",
                   help="figure file, .png, .pdf or .svg (default twolink-map.png)")
    m.add_argument("--data", type=Path, default=Path("twolink-map.npz"), metavar="FILE",
                   help="data file, .npz (default twolink-map.npz)")
    m.add_argument("--resume", action="store_true",
                   help="keep finished tiles in a checkpoint beside FILE and resume from it")
    m.add_argument("--no-progress", action="store_true", help="no progress bar")
    _hydrodynamics_options(m)
    m.set_defaults(func=cmd_map)

    f2 = sub.add_parser("fig2", help="the paper's Fig. 2: connection fields, curls, C_θ",
                        description="Draw the connection vector fields of x' and y' over their curls, and the "
                        "contours of C_θ with the equilibrium line.")
    f2.add_argument("--gamma", type=_gamma, default=1.0, help="γ (default 1)")
    f2.add_argument("--out", type=Path, default=Path("fig2.png"), metavar="FIG", help="figure file (default fig2.png)")
    f2.add_argument("--resolution", type=_integer("resolution", 10, 4000), default=181,
                    help="grid points per axis of the colour maps (default 181)")
    _hydrodynamics_options(f2, default=f"the paper's RFT, drag ratio {check.PAPER_DRAG_RATIO:g}")
    f2.set_defaults(func=cmd_fig2)

    f3 = sub.add_parser("fig3", help="the paper's Fig. 3: exact limit cycles against linearised ellipses",
                        description="Draw exact limit cycles (solid) and the linearised ellipses (dashed).")
    f3.add_argument("--gamma", type=_gamma, default=1 / 6, help="γ (default 1/6)")
    f3.add_argument("--alpha0", type=_alpha_list, default=None, metavar="A,B,...",
                    help="stroke amplitudes (default 1.2 to 3.1)")
    f3.add_argument("--out", type=Path, default=Path("fig3.png"), metavar="FIG", help="figure file (default fig3.png)")
    _hydrodynamics_options(f3, default=f"the paper's RFT, drag ratio {check.PAPER_DRAG_RATIO:g}")
    f3.set_defaults(func=cmd_fig3)

    for name, helptext in (("swimmer", "the swimmer drawn at n instants along its path"),
                           ("animate", "a GIF of the swimmer over one or more periods")):
        s = sub.add_parser(name, help=helptext, description=helptext[0].upper() + helptext[1:] + ".")
        s.add_argument("--alpha0", type=_alpha0, default=3.0, help="stroke amplitude α0 (default 3)")
        s.add_argument("--gamma", type=_gamma, default=0.3, help="γ (default 0.3)")
        s.add_argument("--drag-ratio", type=_drag_ratio, default=0.5, help="drag ratio (default 0.5)")
        if name == "swimmer":
            s.add_argument("--n", type=_integer("n", 1, 1000), default=8, help="instants drawn (default 8)")
            s.add_argument("--out", type=Path, default=Path("swimmer.png"), metavar="FIG")
            s.set_defaults(func=cmd_swimmer)
        else:
            s.add_argument("--periods", type=_integer("periods", 1, 1000), default=2, help="periods shown (default 2)")
            s.add_argument("--fps", type=_integer("fps", 1, 100), default=20, help="frames per second (default 20)")
            s.add_argument("--out", type=Path, default=Path("swimmer.gif"), metavar="GIF")
            s.set_defaults(func=cmd_animate)

    fa = sub.add_parser("figures", help="write all figures into DIR",
                        description="Write Fig. 2, Fig. 3, Fig. 4 (on a small grid) and the swimmer into DIR.")
    fa.add_argument("dir", type=Path, metavar="DIR")
    fa.add_argument("--threads", type=_threads, default=None)
    fa.set_defaults(func=cmd_figures)

    op = sub.add_parser("optimize", help="the Fourier stroke of best efficiency or speed, along a direction, at one γ",
                        description="Optimise a Fourier stroke at one γ along a direction, within the hinge's range "
                        "and rate, against the best sinusoid c + A sin t under the same bounds.")
    op.add_argument("--gamma", type=_gamma, default=0.3, help="γ (default 0.3)")
    op.add_argument("--objective", choices=("efficiency", "speed"), default="efficiency")
    op.add_argument("--direction", type=_direction, default=None, metavar="DIR",
                    help="up, down, left, right, an angle in radians from +x counter-clockwise, or DX,DY "
                    "(default: the size of the displacement, as the paper)")
    op.add_argument("--harmonics", type=_integer("harmonics", 1, MAX_HARMONICS), default=3, help="Fourier harmonics K (default 3)")
    op.add_argument("--alpha-range", type=_range, default=None, metavar="LO:HI",
                    help="the hinge's range, 0 <= LO < HI < 2π (default all of it)")
    op.add_argument("--max-rate", type=_checked("max_rate", _float, _check_max_rate), default=None, metavar="R",
                    help="largest |dα/dt|, in units of σ, at least 1e-4")
    op.add_argument("--drag-ratio", type=_drag_ratio, default=None,
                    help=f"drag ratio, in [{check.DRAG_RATIO_MIN:g}, 1] (default {check.PAPER_DRAG_RATIO:g}; set by "
                    "--hydrodynamics when that is given)")
    op.add_argument("--rtol", type=_rtol, default=check.DEFAULTS["rtol"], help="limit-cycle relative tolerance (default 1e-8)")
    op.add_argument("--atol", type=_atol, default=check.DEFAULTS["atol"], help="limit-cycle absolute tolerance (default 1e-10)")
    op.add_argument("--starts", type=_integer("starts", 1, MAX_STARTS), default=8, help="local searches (default 8)")
    op.add_argument("--maxiter", type=_integer("maxiter", 1, MAX_ITERATIONS), default=100, help="SLSQP iterations per search (default 100)")
    op.add_argument("--threads", type=_threads, default=None, help="worker threads (default: up to 4 cores)")
    op.add_argument("--out", type=Path, default=None, metavar="FIG", help="also draw the gait here (.png, .pdf, .svg)")
    op.add_argument("--save", type=Path, default=None, metavar="FILE", help="also save the result here (.json)")
    op.add_argument("--no-progress", action="store_true", help="no progress bar")
    _hydrodynamics_options(op)
    op.set_defaults(func=cmd_optimize)

    from .cli_sweep import add_parsers  # `twolink sweep`, `twolink plot`

    add_parsers(sub)
    return p


def _save(fig, path: Path, *, in_two: bool = False) -> None:
    from .plot._render import save

    save(fig, path, dpi=150, in_two=in_two)
    print(f"wrote {path}")


def _directory(path: Path, option: str) -> Path:
    """An output directory: an existing writable one, or one that can be made."""
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} must be a directory, got {str(path)!r}, which is a file")
    check.writable(option, path / "fig2.png")
    return path


_FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def _warm_up_figure(alpha0, gamma) -> None:
    """`plot._render.warm_up` (matplotlib's import, and Fig. 4's frame for the map's grid) on
    a core lent by the sweeps meanwhile (a sweep that leaves one free gives up nothing): the
    sweep of the default map is about as long as the warm-up, so a worker that took the
    warm-up's core would only delay the figure (0.08 s of the default `twolink map`)."""
    from . import _core
    from .plot._render import warm_up

    with _core.LentCores(1):
        warm_up((alpha0, gamma))


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with what was kept: `main` prints it on the one line it writes."""


@contextlib.contextmanager
def _kept_on_interrupt(kept: str | None):
    """Ctrl-C inside becomes `Interrupted` saying ``kept`` and how to resume (if anything was)."""
    try:
        yield
    except KeyboardInterrupt as e:
        if kept is None or isinstance(e, Interrupted):
            raise
        raise Interrupted(f"{kept}; run the same command again to resume") from None


def cmd_map(args) -> int:
    """`twolink map`: the efficiency map (Fig. 4), its figure, its data and a summary."""
    check.writable("--out", args.out, _FIGURE_SUFFIXES)
    check.writable("--data", args.data, (".npz",))
    hyd = _hydrodynamics(args)
    # matplotlib's import and first use take longer than the default sweep: start them now, on
    # another thread with a core of its own, while the sweep runs with the interpreter detached.
    warming = threading.Thread(target=_warm_up_figure, args=(args.alpha0, args.gamma), name="twolink-figure-warm-up")
    warming.start()
    from .maps import efficiency_map

    partial = args.data.with_name(args.data.name + ".partial")
    try:
        with _kept_on_interrupt(f"finished points are kept in {partial}" if args.resume else None):
            m = efficiency_map(args.alpha0, args.gamma, drag_ratio=args.drag_ratio, rtol=args.rtol, atol=args.atol,
                               threads=args.threads, progress=not args.no_progress,
                               checkpoint=partial if args.resume else None, hydrodynamics=hyd)
            m.save(args.data)
        print(f"wrote {args.data}")
    finally:  # whatever happened, the warm-up (and its core's loan) ends before the command does
        warming.join()
    from .plot.fig4 import efficiency_map as draw

    with _kept_on_interrupt(f"every point is kept in {partial}" if args.resume else None):
        _save(draw(m), args.out, in_two=True)  # the map's figure is its longest render: on both cores
    if args.resume:  # the data file and the figure now hold everything the checkpoint did
        import shutil

        shutil.rmtree(partial, ignore_errors=True)

    e, ea, eg = m.best("efficiency")
    s, sa, sg = m.best("mean_speed")
    bad = int((~m.converged).sum())
    if math.isfinite(e):  # over the converged points only; NaN when there are none
        print(f"best efficiency E = {100 * e:.4g} % at α0 = {ea:.4g}, γ = {eg:.4g}")
        print(f"best mean speed ŝ = {s:.4g} L σ at α0 = {sa:.4g}, γ = {sg:.4g}")
    else:
        print("best efficiency and mean speed: none, no point converged")
    print(f"points not converged: {bad} of {m.converged.size}")
    if hyd is not None:
        outside = int((~m.hydrodynamics_valid).sum())
        print(f"hydrodynamics {hyd.model} at L/R = {hyd.aspect_ratio:g}: valid α in [{hyd.valid_alpha[0]:.4g}, "
              f"{hyd.valid_alpha[1]:.4g}]; points whose stroke leaves it: {outside} of {m.converged.size}")
    return 0


def cmd_fig2(args) -> int:
    """`twolink fig2`: the connection fields over their curls, and C_θ (the paper's Fig. 2)."""
    check.writable("--out", args.out, _FIGURE_SUFFIXES)
    hyd = _hydrodynamics(args)
    from .plot.geometry import connection

    _save(connection(gamma=args.gamma, hydrodynamics=hyd, resolution=args.resolution), args.out)
    return 0


def cmd_fig3(args) -> int:
    """`twolink fig3`: exact limit cycles against the linearised ellipses (the paper's Fig. 3)."""
    check.writable("--out", args.out, _FIGURE_SUFFIXES)
    hyd = _hydrodynamics(args)
    from .plot.geometry import FIG3_ALPHA0, limit_cycles

    alpha0 = FIG3_ALPHA0 if args.alpha0 is None else args.alpha0
    _save(limit_cycles(gamma=args.gamma, alpha0=alpha0, hydrodynamics=hyd), args.out)
    return 0


def _swimming_cycle(args):
    """The limit cycle the swimmer subcommands draw; None (after one line on stderr) if the
    cycle is not found."""
    from .cycle import limit_cycle

    c = limit_cycle(args.alpha0, args.gamma, drag_ratio=args.drag_ratio)
    if not c.converged:
        print(f"twolink {args.command}: error: no limit cycle at alpha0={args.alpha0:g}, gamma={args.gamma:g}: "
              f"{c.message}", file=sys.stderr)
        return None
    return c


def cmd_swimmer(args) -> int:
    """`twolink swimmer`: the two links at n instants of one period along the path."""
    check.writable("--out", args.out, _FIGURE_SUFFIXES)
    from .plot.drawing import swimmer

    c = _swimming_cycle(args)
    if c is None:
        return 1
    _save(swimmer(c, n=args.n), args.out)
    return 0


def cmd_animate(args) -> int:
    """`twolink animate`: a GIF of the swimmer over one or more periods."""
    from .plot.drawing import animate

    check.writable("--out", args.out, (".gif",))
    c = _swimming_cycle(args)
    if c is None:
        return 1
    animate(c, args.out, periods=args.periods, fps=args.fps)
    print(f"wrote {args.out}")
    return 0


#: The small default grid of `twolink figures` for Fig. 4 (24 × 24 points at rtol 1e-6).
FIGURES_ALPHA0 = "0.05:6.28219:24"  # as DEFAULT_ALPHA0, to the model's edge
FIGURES_GAMMA = "0.1:10:24:log"
#: The swimmer of `twolink figures`, and its GIF's periods and frames per second.
FIGURES_SWIMMER = {"alpha0": 3.0, "gamma": 0.3}
FIGURES_GIF = {"periods": 2, "fps": 20}


def cmd_figures(args) -> int:
    """`twolink figures DIR`: Fig. 2, Fig. 3, the swimmer (PNG and GIF) and Fig. 4 on a small
    grid, written into DIR."""
    out = _directory(args.dir, "DIR")  # made now if it does not exist
    from .cycle import limit_cycle
    from .maps import efficiency_map
    from .plot.fig4 import efficiency_map as draw_map
    from .plot.geometry import connection, limit_cycles
    from .plot.drawing import animate, swimmer

    _save(connection(), out / "fig2.png")
    _save(limit_cycles(), out / "fig3.png")
    c = limit_cycle(FIGURES_SWIMMER["alpha0"], FIGURES_SWIMMER["gamma"])
    if not c.converged:
        raise ValueError(f"no limit cycle for the swimmer figures: {c.message}")
    _save(swimmer(c), out / "swimmer.png")
    animate(c, out / "swimmer.gif", **FIGURES_GIF)
    print(f"wrote {out / 'swimmer.gif'}")
    m = efficiency_map(grid(FIGURES_ALPHA0, allow_log=False), grid(FIGURES_GAMMA), rtol=1e-6,
                       threads=args.threads, progress=False)
    _save(draw_map(m), out / "fig4.png")
    return 0


def _direction(text: str):
    """up/down/left/right, an angle in radians (from +x, counter-clockwise) or DX,DY, checked by
    `optimize.unit_direction` (the library's own check)."""
    if text in ("up", "down", "left", "right"):
        return text
    parts = text.split(",")
    if len(parts) > 2:
        raise argparse.ArgumentTypeError(f"expected up, down, left, right, an angle or DX,DY, got {text!r}")
    try:
        value = tuple(_float(t) for t in parts) if len(parts) == 2 else _float(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected up, down, left, right, an angle or DX,DY, got {text!r}") from None
    try:
        unit_direction(value)
    except (ValueError, TypeError) as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return value


def _range(text: str):
    """LO:HI, hinge angles with 0 <= LO < HI < 2π, checked by `optimize_stroke`'s own check
    (which also keeps them within the resistance model's valid range, once that is known)."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected LO:HI, got {text!r}")
    value = (_float(parts[0]), _float(parts[1]))
    try:
        _check_range(value)
    except (ValueError, TypeError) as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return value


def cmd_optimize(args) -> int:
    """`twolink optimize`: the best Fourier stroke at one γ along a direction within the
    bounds, against the best sinusoid under the same bounds; the gait drawn to --out and the
    result saved to --save."""
    import time

    if args.out is not None:
        check.writable("--out", args.out, _FIGURE_SUFFIXES)
    if args.save is not None:
        check.writable("--save", args.save, (".json",))
    hyd = _hydrodynamics(args)
    began = time.perf_counter()
    r = optimize_stroke(args.gamma, objective=args.objective, direction=args.direction, harmonics=args.harmonics,
                        alpha_range=args.alpha_range, max_rate=args.max_rate, drag_ratio=args.drag_ratio,
                        rtol=args.rtol, atol=args.atol, starts=args.starts, maxiter=args.maxiter,
                        workers=args.threads, progress=not args.no_progress, hydrodynamics=hyd)
    elapsed = time.perf_counter() - began

    def coefficients(s) -> str:
        return (f"c0 = {s.c0:.6g}, a = [{', '.join(f'{v:.6g}' for v in s.a)}], "
                f"b = [{', '.join(f'{v:.6g}' for v in s.b)}]")

    def merit(c) -> str:
        return f"E = {100 * c.efficiency:.4g} %, ŝ = {c.mean_speed:.4g} L σ, (Δx', Δy') = ({c.dx:.4g}, {c.dy:.4g}) L"

    scale, unit = (100.0, " %") if r.objective == "efficiency" else (1.0, " L σ")
    along = "(of |Δ|)" if r.direction is None else f"along ({r.direction[0]:.4g}, {r.direction[1]:.4g})"
    bounds = f"α in [{r.alpha_range[0]:.4g}, {r.alpha_range[1]:.4g}]" + (
        "" if r.max_rate is None else f", |dα/dt| <= {r.max_rate:.4g}")
    model = (f"drag ratio {r.drag_ratio:g}" if hyd is None else
             f"{hyd.model} at L/R = {hyd.aspect_ratio:g} (drag ratio {r.drag_ratio:.4g})")
    print(f"γ = {r.gamma:g}, {model}, {r.objective} {along}, K = {r.harmonics}; {bounds}")
    s = r.sinusoid
    print(f"best sinusoid c + A sin t, c = {s.c0:.6g}, A = {s.b[0]:.6g}: {r.objective} {along} "
          f"{scale * r.sinusoid_value:.4g}{unit}; {merit(r.sinusoid_cycle)}")
    lo, hi, rate = stroke_limits(r.stroke)
    ratio = "" if r.improvement != r.improvement else f", {r.ratio:.4g} × the sinusoid"
    print(f"optimised stroke: {r.objective} {along} {scale * r.value:.4g}{unit}{ratio}; {merit(r.cycle)}")
    print(f"  {coefficients(r.stroke)}; α in [{lo:.4g}, {hi:.4g}], max |dα/dt| = {rate:.4g}")
    print("local searches: " + ", ".join(f"{label} {scale * v:.4g}" for label, v, _ in r.starts))
    print(f"SLSQP status {r.status}: {r.message}; success {r.success}; {r.nit} iterations, {r.nfev} limit cycles, "
          f"{elapsed:.1f} s")
    if args.save is not None:
        r.save(args.save)
        print(f"wrote {args.save}")
    if args.out is not None:
        from .plot.gaits import gait

        _save(gait(r), args.out)
    if not r.success:
        print(f"twolink optimize: warning: the search did not converge (SLSQP status {r.status}: {r.message}); "
              f"the stroke shown is the best found, within the bounds", file=sys.stderr)
    return 0


#: A value that starts with '-' and is a number or a grid, e.g. -1, -.5, -1:2:3, -inf.
_NEGATIVE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The option strings, over the parser and its subcommands, that take one value."""
    found = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _value_options(sub)
        elif action.option_strings and action.nargs is None:
            found.update(action.option_strings)
    return found


def _join_negative_values(argv: list[str], options: set[str]) -> list[str]:
    """``--alpha0 -1:2:3`` as ``--alpha0=-1:2:3``: argparse takes a value that starts with '-'
    for an option unless it looks like a plain negative number."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in options and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(_join_negative_values(argv, _value_options(parser)))
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args) or 0
    except KeyboardInterrupt as e:  # one line, as every failure
        print("interrupted" + (f": {e}" if isinstance(e, Interrupted) else ""), file=sys.stderr)
        return 130
    except Exception as e:  # every failure is one line and exit status 2, never a traceback
        kind = "" if isinstance(e, (ValueError, TypeError)) else f"{type(e).__name__}: "
        print(f"twolink {args.command}: error: {kind}{' '.join(str(e).split())}", file=sys.stderr)
        return 2


class _No3dAxes:
    """An import hook for the command's own process, which draws nothing in 3-D: matplotlib
    imports its 3-D toolkit with every figure (25 ms of the 0.4 s its import takes), and from
    3.8.1 on it goes on without one that fails to import, leaving the "3d" projection out (and
    warning, which the command silences). Older matplotlib has no such fallback: the toolkit
    is imported there as usual."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "mpl_toolkits.mplot3d":
            matplotlib = sys.modules.get("matplotlib")
            if getattr(matplotlib, "__version_info__", (0,))[:3] >= (3, 8, 1):
                raise ImportError("the twolink command draws nothing in 3-D")
        return None


def console() -> None:
    """The `twolink` command (and ``python -m twolink``): `main`, then the exit."""
    import atexit
    import warnings

    sys.meta_path.insert(0, _No3dAxes)
    warnings.filterwarnings("ignore", "Unable to import Axes3D", UserWarning)
    warnings.formatwarning = _warning_line
    ended = []
    atexit.register(_end_process, ended)  # the first registered: the last to run
    status = main()
    # Every command has written and closed what it writes (with-blocks, `write_atomic`) by the
    # time it returns. The interpreter's exit would then collect and free, one by one, every
    # object matplotlib's import made, for memory the process's end frees anyway: the objects
    # alive now are frozen (its last collections skip them: 0.1 s of a `twolink map`), and once
    # the threads are joined and every other exit handler has run, the process ends there
    # (`_end_process`: 14 ms).
    gc.freeze()
    ended.append(status)
    sys.exit(status)


def _warning_line(message, category, filename, lineno, line=None) -> str:
    """A warning as the command shows it: one line naming its kind, not the source line that
    raised it."""
    return f"twolink: {category.__name__}: {' '.join(str(message).split())}\n"


def _end_process(ended: list) -> None:
    """The console entry's last exit handler: if the command returned, flush stdout and
    stderr and end the process with its status, without the interpreter's teardown. Output
    that cannot be flushed (a full disk, a closed pipe) turns a status of 0 into 120, as the
    interpreter's own exit does."""
    if ended:
        status = ended[0]
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                status = status or 120
        os._exit(status)

"""The command line: `twolink SUBCOMMAND ...` (also `python -m twolink`).

One small function per subcommand; the work is done by the library. A bad option value is
one line of error and exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

DEFAULT_ALPHA0 = "0.05:6:120"
DEFAULT_GAMMA = "0.1:10:120:log"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _float(text: str) -> float:
    try:
        if "/" in text:
            num, den = text.split("/", 1)
            return float(num) / float(den)
        return float(text)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _positive(text: str) -> float:
    x = _float(text)
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text!r}")
    return x


def _threads(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return n


def _count(text: str) -> int:
    return _threads(text)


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
    if log:
        if start <= 0 or stop <= 0:
            raise argparse.ArgumentTypeError(f"a log grid needs START, STOP > 0, got {text!r}")
        return np.geomspace(start, stop, n)
    return np.linspace(start, stop, n)


def _alpha_grid(text: str):
    return grid(text, allow_log=False)


def _list(text: str):
    return [_float(t) for t in text.split(",") if t.strip()]


def _common_tolerances(p):
    p.add_argument("--drag-ratio", type=_positive, default=0.5, help="drag ratio η∥/η⊥ in (0, 1] (default 0.5)")
    p.add_argument("--rtol", type=_positive, default=1e-8, help="relative tolerance (default 1e-8)")
    p.add_argument("--atol", type=_positive, default=1e-10, help="absolute tolerance (default 1e-10)")


def _hydrodynamics_options(p):
    p.add_argument("--hydrodynamics", choices=("sbt", "rft", "paper"), default=None,
                   help="resistance model: sbt (slender-body theory with the links' interactions), rft (RFT with "
                   "slender-body coefficients) or paper (η⊥ = 1, η∥ = 1/2); sets the drag ratio (default: RFT at "
                   "--drag-ratio)")
    p.add_argument("--aspect-ratio", type=_positive, default=None, metavar="L/R",
                   help="link length over radius, for --hydrodynamics (required with it)")


def _hydrodynamics(args):
    """The `Hydrodynamics` of --hydrodynamics/--aspect-ratio, or None."""
    if args.hydrodynamics is None:
        if args.aspect_ratio is not None:
            raise ValueError("--aspect-ratio needs --hydrodynamics")
        return None
    if args.aspect_ratio is None:
        raise ValueError("--hydrodynamics needs --aspect-ratio")
    if args.drag_ratio != 0.5:
        raise ValueError("--drag-ratio is set by --hydrodynamics; give one of them")
    from .hydrodynamics import Hydrodynamics

    return Hydrodynamics(args.aspect_ratio, args.hydrodynamics)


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
                   help=f"stroke amplitudes α0 in (0, 2π) (default {DEFAULT_ALPHA0})")
    m.add_argument("--gamma", type=grid, default=DEFAULT_GAMMA, metavar="START:STOP:N[:log]",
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
    f2.add_argument("--gamma", type=_positive, default=1.0, help="γ (default 1)")
    f2.add_argument("--out", type=Path, default=Path("fig2.png"), metavar="FIG", help="figure file (default fig2.png)")
    f2.set_defaults(func=cmd_fig2)

    f3 = sub.add_parser("fig3", help="the paper's Fig. 3: exact limit cycles against linearised ellipses",
                        description="Draw exact limit cycles (solid) and the linearised ellipses (dashed).")
    f3.add_argument("--gamma", type=_positive, default=1 / 6, help="γ (default 1/6)")
    f3.add_argument("--alpha0", type=_list, default=None, metavar="A,B,...",
                    help="stroke amplitudes (default 1.2 to 3.1)")
    f3.add_argument("--out", type=Path, default=Path("fig3.png"), metavar="FIG", help="figure file (default fig3.png)")
    f3.set_defaults(func=cmd_fig3)

    for name, helptext in (("swimmer", "the swimmer drawn at n instants along its path"),
                           ("animate", "a GIF of the swimmer over one or more periods")):
        s = sub.add_parser(name, help=helptext, description=helptext[0].upper() + helptext[1:] + ".")
        s.add_argument("--alpha0", type=_positive, default=3.0, help="stroke amplitude α0 (default 3)")
        s.add_argument("--gamma", type=_positive, default=0.3, help="γ (default 0.3)")
        s.add_argument("--drag-ratio", type=_positive, default=0.5, help="drag ratio (default 0.5)")
        if name == "swimmer":
            s.add_argument("--n", type=_count, default=8, help="instants drawn (default 8)")
            s.add_argument("--out", type=Path, default=Path("swimmer.png"), metavar="FIG")
            s.set_defaults(func=cmd_swimmer)
        else:
            s.add_argument("--periods", type=_count, default=2, help="periods shown (default 2)")
            s.add_argument("--fps", type=_count, default=20, help="frames per second (default 20)")
            s.add_argument("--out", type=Path, default=Path("swimmer.gif"), metavar="GIF")
            s.set_defaults(func=cmd_animate)

    fa = sub.add_parser("figures", help="write all figures into DIR",
                        description="Write Fig. 2, Fig. 3, Fig. 4 (on a small grid) and the swimmer into DIR.")
    fa.add_argument("dir", type=Path, metavar="DIR")
    fa.add_argument("--threads", type=_threads, default=None)
    fa.set_defaults(func=cmd_figures)

    op = sub.add_parser("optimize", help="the Fourier stroke of best efficiency or speed at one γ",
                        description="Optimise a Fourier stroke at one γ, starting from the best sinusoid.")
    op.add_argument("--gamma", type=_positive, default=0.3, help="γ (default 0.3)")
    op.add_argument("--objective", choices=("efficiency", "speed"), default="efficiency")
    op.add_argument("--harmonics", type=_count, default=3, help="Fourier harmonics K (default 3)")
    op.add_argument("--drag-ratio", type=_positive, default=0.5, help="drag ratio (default 0.5)")
    op.add_argument("--out", type=Path, default=None, metavar="FIG", help="also draw the gait here")
    op.add_argument("--maxiter", type=_count, default=None, help="Nelder-Mead iterations per local search (default 400·K + 400)")
    op.set_defaults(func=cmd_optimize)
    return p


def _save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    print(f"wrote {path}")


_FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def cmd_map(args) -> int:
    """`twolink map`: the efficiency map (Fig. 4), its figure, its data and a summary."""
    if args.out.suffix.lower() not in _FIGURE_SUFFIXES:
        raise ValueError(f"--out must end in .png, .pdf or .svg, got {str(args.out)!r}")
    if args.data.suffix.lower() != ".npz":
        raise ValueError(f"--data must end in .npz, got {str(args.data)!r}")
    from .maps import efficiency_map

    partial = args.data.with_name(args.data.name + ".partial")
    hyd = _hydrodynamics(args)
    try:
        m = efficiency_map(args.alpha0, args.gamma, drag_ratio=args.drag_ratio, rtol=args.rtol, atol=args.atol,
                           threads=args.threads, progress=not args.no_progress,
                           checkpoint=partial if args.resume else None, hydrodynamics=hyd)
    except KeyboardInterrupt:
        if args.resume:
            print(f"finished points are kept in {partial}; run the same command again to resume", file=sys.stderr)
        raise
    m.save(args.data)
    print(f"wrote {args.data}")
    if args.resume:  # the data file now holds everything the checkpoint did
        import shutil

        shutil.rmtree(partial, ignore_errors=True)

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # files only: no GUI backend needed
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plot.fig4 import efficiency_map as draw

    fig = draw(m)
    _save(fig, args.out)
    plt.close(fig)

    e, ea, eg = m.best("efficiency")
    s, sa, sg = m.best("mean_speed")
    bad = int((~m.converged).sum())
    print(f"best efficiency E = {100 * e:.4g} % at α0 = {ea:.4g}, γ = {eg:.4g}")
    print(f"best mean speed ŝ = {s:.4g} L σ at α0 = {sa:.4g}, γ = {sg:.4g}")
    print(f"points not converged: {bad} of {m.converged.size}")
    if hyd is not None:
        outside = int((~m.hydrodynamics_valid).sum())
        print(f"hydrodynamics {hyd.model} at L/R = {hyd.aspect_ratio:g}: valid α in [{hyd.valid_alpha[0]:.4g}, "
              f"{hyd.valid_alpha[1]:.4g}]; points whose stroke leaves it: {outside} of {m.converged.size}")
    return 0


def cmd_fig2(args) -> int:
    """`twolink fig2`: the connection fields over their curls, and C_θ (the paper's Fig. 2)."""
    from .plot.geometry import connection

    _save(connection(gamma=args.gamma), args.out)
    return 0


def cmd_fig3(args) -> int:
    """`twolink fig3`: exact limit cycles against the linearised ellipses (the paper's Fig. 3)."""
    from .plot.geometry import FIG3_ALPHA0, limit_cycles

    alpha0 = FIG3_ALPHA0 if args.alpha0 is None else args.alpha0
    _save(limit_cycles(gamma=args.gamma, alpha0=alpha0), args.out)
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
    from .plot.drawing import swimmer

    c = _swimming_cycle(args)
    if c is None:
        return 1
    _save(swimmer(c, n=args.n), args.out)
    return 0


def cmd_animate(args) -> int:
    """`twolink animate`: a GIF of the swimmer over one or more periods."""
    from .plot.drawing import animate

    if args.out.suffix.lower() != ".gif":
        raise ValueError(f"--out must end in .gif, got {str(args.out)!r}")
    c = _swimming_cycle(args)
    if c is None:
        return 1
    animate(c, args.out, periods=args.periods, fps=args.fps)
    print(f"wrote {args.out}")
    return 0


#: The small default grid of `twolink figures` for Fig. 4 (24 × 24 points at rtol 1e-6).
FIGURES_ALPHA0 = "0.05:6:24"
FIGURES_GAMMA = "0.1:10:24:log"
#: The swimmer of `twolink figures`, and its GIF's periods and frames per second.
FIGURES_SWIMMER = {"alpha0": 3.0, "gamma": 0.3}
FIGURES_GIF = {"periods": 2, "fps": 20}


def cmd_figures(args) -> int:
    """`twolink figures DIR`: Fig. 2, Fig. 3, the swimmer (PNG and GIF) and Fig. 4 on a small
    grid, written into DIR."""
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # files only: no GUI backend needed
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .cycle import limit_cycle
    from .maps import efficiency_map
    from .plot.fig4 import efficiency_map as draw_map
    from .plot.geometry import connection, limit_cycles
    from .plot.drawing import animate, swimmer

    out = args.dir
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
    fig = draw_map(m)
    _save(fig, out / "fig4.png")
    plt.close(fig)
    return 0


def cmd_optimize(args) -> int:
    """`twolink optimize`: the best Fourier stroke at one γ against the best sinusoid (its
    start): coefficients, E (percent) and ŝ of both, and the gait drawn to --out."""
    import time

    if args.out is not None and args.out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ValueError(f"--out must end in .png, .pdf or .svg, got {str(args.out)!r}")
    from .optimize import optimize_stroke

    began = time.perf_counter()
    r = optimize_stroke(args.gamma, objective=args.objective, harmonics=args.harmonics,
                        drag_ratio=args.drag_ratio, maxiter=args.maxiter)
    elapsed = time.perf_counter() - began

    def coefficients(s) -> str:
        return (f"c0 = {s.c0:.6g}, a = [{', '.join(f'{v:.6g}' for v in s.a)}], "
                f"b = [{', '.join(f'{v:.6g}' for v in s.b)}]")

    def merit(c) -> str:
        return f"E = {100 * c.efficiency:.4g} %, ŝ = {c.mean_speed:.4g} L σ, (Δx', Δy') = ({c.dx:.4g}, {c.dy:.4g}) L"

    print(f"γ = {r.gamma:g}, drag ratio {r.drag_ratio:g}, objective: {r.objective}, K = {r.harmonics}")
    print(f"start, the best sinusoid α0 = {2 * r.start_stroke.c0:.6g}: {merit(r.start_cycle)}")
    print(f"  {coefficients(r.start_stroke)}")
    lo, hi = r.stroke.range()
    print(f"optimised stroke: {merit(r.cycle)}; {r.objective} {100 * r.improvement:+.4g} % over the start")
    print(f"  {coefficients(r.stroke)}; α in [{lo:.4g}, {hi:.4g}]")
    scale, unit = (100.0, "E in %") if r.objective == "efficiency" else (1.0, "ŝ in L σ")
    print(f"local searches ({unit}): " + ", ".join(f"{label} {scale * v:.4g}" for label, v in r.starts))
    print(f"{r.message}; {r.nit} iterations, {r.nfev} limit cycles, {elapsed:.1f} s")
    if args.out is not None:
        from .plot.gaits import gait

        _save(gait(r.cycle), args.out)
    return 0


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if getattr(args, "drag_ratio", 0.5) > 1:
        parser.exit(2, f"twolink {args.command}: error: argument --drag-ratio: must be in (0, 1], got {args.drag_ratio}\n")
    try:
        return args.func(args) or 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError) as e:
        print(f"twolink {args.command}: error: {e}", file=sys.stderr)
        return 2

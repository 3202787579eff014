"""`twolink sweep` (an N-D sweep into a Zarr store) and `twolink plot` (a 2-D slice of one in
the Fig. 4 layout). Registered by `twolink.cli.build_parser`."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import _validate as check
from .cli import _FIGURE_SUFFIXES, _float, _integer, _numbers, _save, _threads, grid

_NUMERIC = {"alpha0": "stroke amplitude α0 in (0, 2π)", "gamma": "buoyancy ratio γ > 0",
            "drag_ratio": "drag ratio η∥/η⊥ in (0, 1]", "rtol": "relative tolerance", "atol": "absolute tolerance",
            "max_periods": "periods of the period map, at most",
            "aspect_ratio": "L/R of the links (with --hydrodynamics)"}
_NAMES = {"kinematics": "closed_form or rft", "integrator": "auto, dopri5 or collocation"}


def _values(text: str):
    """VALUE, A,B,C (no item empty) or START:STOP:N[:log]: a scalar or an axis."""
    if ":" in text:
        return grid(text)
    if "," in text:
        return _numbers(text)
    return _float(text)


def _periods(text: str):
    """--max-periods: VALUE, A,B,C or START:STOP:N, each an integer in limit_cycle's range (a
    value such as 2.5, inf or nan is refused, not truncated)."""
    values = _values(text)
    out = []
    for v in [values] if isinstance(values, float) else list(values):
        v = float(v)
        if not v.is_integer():
            raise argparse.ArgumentTypeError(
                f"max_periods must be an integer in [{check.MAX_PERIODS_MIN}, {check.MAX_PERIODS_MAX}], got {check._shown(v)}")
        try:
            out.append(check.max_periods(int(v)))
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    return out[0] if isinstance(values, float) else out


def _names(text: str):
    """NAME or A,B,C (no item empty)."""
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"expected names separated by commas (A,B,...), got {text!r}")
    return items if len(items) > 1 else items[0]


class _Ordered(argparse.Action):
    """Stores the value and remembers the order the axes were given in."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        order = [d for d in getattr(namespace, "order", []) if d != self.dest]
        namespace.order = order + [self.dest]  # dests are axis_NAME


def add_parsers(sub) -> None:
    s = sub.add_parser("sweep", help="limit cycles over any number of axes, written to a Zarr store",
                       description="Sweep limit cycles over every combination of the given axes (each option a "
                       "VALUE, a list A,B,C or a grid START:STOP:N[:log]), dimensions in the order given, into a "
                       "Zarr store chunk by chunk; the same command again resumes an interrupted sweep.")
    for name, what in _NUMERIC.items():
        s.add_argument(f"--{name.replace('_', '-')}", dest=f"axis_{name}", type=_periods if name == "max_periods" else _values,
                       action=_Ordered, default=None, metavar="VALUES", help=what)
    for name, what in _NAMES.items():
        s.add_argument(f"--{name}", dest=f"axis_{name}", type=_names, action=_Ordered, default=None, metavar="NAMES", help=what)
    s.add_argument("--hydrodynamics", choices=("sbt", "rft", "paper"), default=None,
                   help="resistance model (twolink.Hydrodynamics), with --aspect-ratio")
    s.add_argument("--store", type=Path, required=True, metavar="PATH.zarr", help="the Zarr store (created or resumed)")
    s.add_argument("--chunk", type=_integer("chunk", 1, check.MAX_CHUNK), default=None,
                   help="points per chunk of the store (default 16384)")
    s.add_argument("--threads", type=_threads, default=None, help="worker threads (default: every core)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep, order=[])

    p = sub.add_parser("plot", help="a 2-D (α0, γ) slice of a sweep store in the Fig. 4 layout",
                       description="Draw the (α0, γ) slice of a sweep store at one value of every other axis "
                       "(the nearest coordinate) in the layout of the paper's Fig. 4.")
    p.add_argument("store", type=Path, metavar="PATH.zarr")
    p.add_argument("--slice", action="append", default=[], metavar="AXIS=VALUE",
                   help="the value of another axis (repeat for each)")
    p.add_argument("--out", type=Path, default=Path("twolink-sweep.png"), metavar="FIG",
                   help="figure file, .png, .pdf or .svg (default twolink-sweep.png)")
    p.set_defaults(func=cmd_plot)


def cmd_sweep(args) -> int:
    """`twolink sweep`: the sweep into ``--store``, then a one-line summary per axis."""
    from . import cli
    from .sweeps import sweep

    check.writable("--store", args.store, directory=True)  # before the tables or any chunk
    given = {d.removeprefix("axis_"): getattr(args, d) for d in args.order}
    arguments = {}
    for d in ("alpha0", "gamma"):
        if d not in given:
            arguments[d] = grid(cli.DEFAULT_ALPHA0 if d == "alpha0" else cli.DEFAULT_GAMMA)
    arguments.update(given)
    if args.hydrodynamics is not None:
        arguments["hydrodynamics"] = args.hydrodynamics
    with cli._kept_on_interrupt(f"finished chunks are kept in {args.store}"):
        ds = sweep(store=args.store, threads=args.threads, progress=not args.no_progress, chunk=args.chunk, **arguments)
    ok = int((ds["status"] == 0).sum())
    n = int(ds["status"].size)
    print(f"wrote {args.store}: " + " × ".join(f"{d} {ds.sizes[d]}" for d in ds["status"].dims)
          + f" = {n} points, {n - ok} not converged")
    return 0


def cmd_plot(args) -> int:
    """`twolink plot`: the Fig. 4 layout of one (α0, γ) slice of a sweep store."""
    if args.out.suffix.lower() not in _FIGURE_SUFFIXES:
        raise ValueError(f"--out must end in .png, .pdf or .svg, got {str(args.out)!r}")
    selection = {}
    for item in args.slice:
        axis, sep, value = item.partition("=")
        if not sep or not axis:
            raise ValueError(f"--slice must be AXIS=VALUE, got {item!r}")
        try:
            selection[axis.strip()] = float(value)
        except ValueError:
            selection[axis.strip()] = value.strip()
    if not (args.store / "zarr.json").exists():
        raise ValueError(f"{args.store} is not a sweep store (no such directory, or not a Zarr store)")
    from .sweeps import open_sweep, slice_map

    m = slice_map(open_sweep(args.store), **selection)
    from .plot.fig4 import efficiency_map as draw

    where = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in m.settings["selection"].items())
    fig = draw(m, title=f"Efficiency E (%, contours) and mean speed ŝ (colour){', ' + where if where else ''}")
    _save(fig, args.out)
    e, ea, eg = m.best("efficiency")
    print(f"best efficiency E = {100 * e:.4g} % at α0 = {ea:.4g}, γ = {eg:.4g}" + (f" ({where})" if where else ""))
    return 0

"""Sweeps of any dimension: limit cycles over the grid of any `limit_cycle` arguments.

`sweep(alpha0=..., gamma=..., drag_ratio=..., ...)` takes each argument of `limit_cycle` as a
scalar or as a 1-D array of values (an axis); the result has one dimension per axis, in the
order the arguments were given, and every point equals its `limit_cycle`. Fourier strokes
sweep over named families: ``stroke="fourier"`` with coefficients ``c0, a1, b1, a2, ...``
(any of them an axis). The result is a `Sweep` in memory (about 100 bytes a point) or, with
``store="path.zarr"``, a Zarr store written chunk by chunk (`twolink._store`), resumable and
opened lazily by `open_sweep`. `limit_cycles(alpha0, gamma)` computes scattered points.

How points are computed (threads, executors, progress) is `twolink._engine`: the points of
one combination of the other axes ("a group": one stroke family, drag ratio, tolerances...)
share one call of the Rust sweep, so the axes alpha0 and gamma are the fast ones inside.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._columns import FLOATS
from ._engine import BLOCK, CHUNK, TILE, Group, State, Unit, bar, check_memory, family, run, threads_arg
from . import _validate as v_
from ._validate import executor as _check_executor, integer, real, tolerances
from .strokes import Fourier, Sinusoid

__all__ = ["sweep", "open_sweep", "limit_cycles", "Sweep"]

#: The arguments of `limit_cycle` a sweep takes, and their defaults (as `limit_cycle`'s).
_D = _core.DEFAULTS
DEFAULTS = {"drag_ratio": _D["paper_drag_ratio"], "rtol": _D["rtol"], "atol": _D["atol"], "max_periods": _D["max_periods"],
            "kinematics": "closed_form", "integrator": "auto"}
_POINT_AXES = ("alpha0", "gamma")  # vary fastest: the points of one call of the Rust sweep
_COEFFICIENT = re.compile(r"^(c0|[ab][1-9][0-9]?)$")
_STORE_CHUNK = 16384  # points per chunk of a store: ~1.5 MB of columns, a few files per chunk
# Memory of a sweep in memory, besides the floats asked for: periods and nfev (16), status and
# integrator_used (2), message code (4), done mask (1); and one local block in Rust.
_BYTES_FIXED = 23
_BLOCK_BYTES = BLOCK * 600


# --------------------------------------------------------------------------------------------
# The grid


@dataclass(frozen=True)
class Grid:
    """Axes and scalar arguments of a sweep, and how its points map onto calls of the core.

    ``dims`` are the axes in the order given; ``layout`` the same axes as computed and stored:
    group axes first, then alpha0 and gamma, so each group's points are consecutive."""

    dims: tuple
    coords: dict
    scalars: dict
    stroke: dict  # {"kind": "sinusoid"} | {"kind": "fourier", "shape": "scaled"|"absolute", "harmonics": K}
    hydrodynamics: str | None = None  # the resistance model ("sbt", ...), its aspect_ratio an argument
    layout: tuple = field(init=False)
    shape: tuple = field(init=False)  # in layout order
    points: int = field(init=False)  # per group

    def __post_init__(self):
        group = tuple(d for d in self.dims if d not in _POINT_AXES)
        point = tuple(d for d in self.dims if d in _POINT_AXES)
        object.__setattr__(self, "layout", group + point)
        object.__setattr__(self, "shape", tuple(self.coords[d].size for d in self.layout))
        object.__setattr__(self, "points", math.prod(self.coords[d].size for d in point))

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def group_dims(self) -> tuple:
        return self.layout[:len(self.layout) - sum(d in _POINT_AXES for d in self.layout)]

    def value(self, name, group_index: dict):
        """The argument ``name`` at a group (its axis value or the scalar)."""
        if name in group_index:
            v = self.coords[name][group_index[name]]
            return v.item() if isinstance(v, np.generic) else v
        return self.scalars.get(name, DEFAULTS.get(name))

    def group_index(self, g: int) -> dict:
        """The index along each group axis of group number ``g`` (C order over them)."""
        gd = self.group_dims
        return dict(zip(gd, np.unravel_index(g, self.shape[:len(gd)]))) if gd else {}

    def outside(self) -> np.ndarray:
        """Per point, in the order of ``dims``, the fraction of the period its stroke spends
        outside the model's valid α range (`Hydrodynamics.outside`; zeros without a model): a
        function of alpha0, the aspect ratio and the stroke's coefficients alone, computed over
        those axes and broadcast (a read-only view) over the others, so that memory stays that
        of those axes whatever the sweep's size."""
        order = [self.layout.index(d) for d in self.dims]
        return np.broadcast_to(self.outside_compact(), self.shape).transpose(order)

    def outside_compact(self) -> np.ndarray:
        """`outside` in layout order over the axes it depends on (size 1 along the others)."""
        if self.hydrodynamics is None:
            return np.zeros((1,) * len(self.layout))
        from .hydrodynamics import Hydrodynamics

        gd = self.group_dims
        gshape = self.shape[:len(gd)]
        stroke_axes = [i for i, d in enumerate(gd) if d == "aspect_ratio" or _COEFFICIENT.match(d)]
        compact = np.zeros(tuple(gshape[i] if i in stroke_axes else 1 for i in range(len(gd)))
                           + tuple(self.coords[d].size if d == "alpha0" else 1 for d in self.layout[len(gd):]))
        for sub in np.ndindex(*[gshape[i] for i in stroke_axes]):
            full = [0] * len(gd)
            for i, j in zip(stroke_axes, sub):
                full[i] = j
            g = int(np.ravel_multi_index(full, gshape)) if gd else 0
            (group, absolute), idx = self.group(g), self.group_index(g)
            h = Hydrodynamics(self.value("aspect_ratio", idx), self.hydrodynamics, progress=False)
            a0 = self.coords["alpha0"] if "alpha0" in self.coords else np.array([absolute or self.scalars["alpha0"]])
            if group.kind == "sinusoid":
                strokes = [Sinusoid(float(x)) for x in a0]
            else:
                shape = Fourier.from_coefficients(group.coeffs)
                strokes = [shape if absolute is not None else shape.to_largest(float(x)) for x in a0]
            frac = np.array([h.outside(st) for st in strokes])
            where = tuple(full[i] if i in stroke_axes else 0 for i in range(len(gd)))
            compact[where] = frac.reshape(compact.shape[len(gd):])
        return compact

    def group(self, g: int) -> tuple[Group, float | None]:
        """The `Group` of group number ``g`` (C order over the group axes), and for an absolute
        Fourier stroke its largest angle (the alpha0 of every point of the group)."""
        idx = self.group_index(g)
        v = {k: self.value(k, idx) for k in DEFAULTS}
        if self.hydrodynamics is not None:  # drag ratio and kinematics are the model's
            from .hydrodynamics import Hydrodynamics

            h = Hydrodynamics(self.value("aspect_ratio", idx), self.hydrodynamics, progress=False)
            v["drag_ratio"], v["kinematics"] = h.drag_ratio, h.kinematics
        rtol, atol = tolerances(v["rtol"], v["atol"])
        kw = dict(drag_ratio=v["drag_ratio"], kinematics_name=v["kinematics"], rtol=rtol, atol=atol,
                  max_periods=v["max_periods"], integrator_name=v["integrator"])
        if self.stroke["kind"] == "sinusoid":
            return Group("sinusoid", [], kw), None
        k = self.stroke["harmonics"]
        c = lambda name: float(self.value(name, idx)) if (name in self.coords or name in self.scalars) else 0.0  # noqa: E731
        coeffs = [c("c0")] + [c(f"a{i}") for i in range(1, k + 1)] + [c(f"b{i}") for i in range(1, k + 1)]
        shape = Fourier.from_coefficients(coeffs)  # validates it
        hi = shape.range()[1]
        if not hi > 0:
            raise ValueError(f"stroke: the Fourier shape at {idx} has largest angle {hi}, not > 0")
        return Group("fourier", coeffs, kw), (hi if self.stroke["shape"] == "absolute" else None)

    def point_arrays(self, lo: int, hi: int, alpha0_override: float | None):
        """(alpha0, gamma) of the points [lo, hi) of one group (layout order), made for the
        range only, so memory stays that of a unit whatever the grid."""
        point = [d for d in self.layout if d in _POINT_AXES]
        flat = np.arange(lo, hi)
        where = dict(zip(point, np.unravel_index(flat, [self.coords[d].size for d in point]))) if point else {}

        def values(name):
            if name == "alpha0" and alpha0_override is not None:
                return np.full(flat.size, alpha0_override)
            if name in where:
                return self.coords[name][where[name]]
            return np.full(flat.size, self.scalars.get(name, np.nan))

        return (np.ascontiguousarray(values("alpha0"), dtype=np.float64),
                np.ascontiguousarray(values("gamma"), dtype=np.float64))

    def units(self, start: int, stop: int, cache: dict):
        """Units of the flat layout-order points [start, stop), one per group they touch."""
        p = self.points
        for g in range(start // p, (stop - 1) // p + 1):
            if g not in cache:
                cache.clear()  # groups come in order: keep one
                cache[g] = self.group(g)
            group, override = cache[g]
            lo, hi = max(start, g * p), min(stop, (g + 1) * p)
            a, gam = self.point_arrays(lo - g * p, hi - g * p, override)
            yield Unit(np.arange(lo, hi, dtype=np.int64), a, gam, group)

    @classmethod
    def described(cls, d: dict) -> "Grid":
        """The grid `describe` recorded."""
        coords = {k: np.array(v["values"], dtype=v["dtype"]) for k, v in d["coords"].items()}
        return cls(dims=tuple(d["dims"]), coords=coords, scalars=dict(d["scalars"]), stroke=d["stroke"],
                   hydrodynamics=d.get("hydrodynamics"))

    def describe(self) -> dict:
        """JSON-able record of the grid (the fingerprint of a store)."""
        return {"dims": list(self.dims), "layout": list(self.layout),
                "coords": {k: _json_values(v) for k, v in self.coords.items()},
                "scalars": {k: _json_value(v) for k, v in self.scalars.items()}, "stroke": self.stroke,
                "hydrodynamics": self.hydrodynamics}


def _json_value(v):
    if isinstance(v, (np.generic,)):
        return v.item()
    return v


def _json_values(x: np.ndarray):
    return {"dtype": x.dtype.str, "values": x.tolist()}


def _grid(arguments: dict) -> Grid:
    """Validate the arguments of `sweep` (each a scalar or a 1-D axis) into a `Grid`."""
    stroke = arguments.pop("stroke", None)
    model = _hydrodynamics(arguments)
    family, scaled_shape = _stroke_family(stroke, arguments)
    allowed = set(DEFAULTS) | set(_POINT_AXES) | ({"aspect_ratio"} if model is not None else set())
    for name in arguments:
        if name not in allowed and not (family["kind"] == "fourier" and _COEFFICIENT.match(name)):
            hint = " (Fourier coefficients need stroke='fourier')" if _COEFFICIENT.match(name) else ""
            raise TypeError(f"sweep() got an unexpected argument {name!r}{hint}; the arguments are "
                            f"{', '.join(sorted(allowed))}, stroke, and with stroke='fourier' c0, a1, b1, a2, b2, ...")
    if "gamma" not in arguments:
        raise TypeError("sweep() needs gamma (a value or an axis)")
    if "alpha0" not in arguments and not (family["kind"] == "fourier" and family["shape"] == "absolute"):
        raise TypeError("sweep() needs alpha0 (a value or an axis), unless stroke='fourier' gives the stroke itself")
    coords, scalars = {}, {}
    for name, value in arguments.items():
        axis = isinstance(value, (list, tuple, np.ndarray)) and np.ndim(value) >= 1
        if isinstance(value, np.ndarray) and value.ndim == 0:
            value = value.item()
        if axis:
            coords[name] = _axis(name, value)
        else:
            scalars[name] = _scalar(name, value)
    if scaled_shape is not None:  # a Fourier shape given as an object: its coefficients are scalars
        k = len(scaled_shape.a)
        scalars.update({"c0": scaled_shape.c0, **{f"a{i + 1}": v for i, v in enumerate(scaled_shape.a)},
                        **{f"b{i + 1}": v for i, v in enumerate(scaled_shape.b)}})
        family["harmonics"] = k
    elif family["kind"] == "fourier":
        ks = [int(n[1:]) for n in list(coords) + list(scalars) if _COEFFICIENT.match(n) and n != "c0"]
        family["harmonics"] = max(ks, default=0)
    for name in ("rtol", "atol"):
        if name in scalars:
            tolerances(scalars.get("rtol", DEFAULTS["rtol"]), scalars.get("atol", DEFAULTS["atol"]))
    return Grid(dims=tuple(coords), coords=coords, scalars=scalars, stroke=family, hydrodynamics=model)


def _hydrodynamics(arguments) -> str | None:
    """The resistance model of `sweep`'s ``hydrodynamics`` argument (removed from
    ``arguments``; a `Hydrodynamics` leaves its aspect_ratio there), or None for RFT."""
    value = arguments.pop("hydrodynamics", None)
    if value is None:
        if "aspect_ratio" in arguments:
            raise TypeError("aspect_ratio needs hydrodynamics (a model name, e.g. 'sbt', or a twolink.Hydrodynamics)")
        return None
    for name in ("drag_ratio", "kinematics"):
        if name in arguments:
            raise TypeError(f"sweep: {name} is set by hydrodynamics, not an argument")
    from .hydrodynamics import Hydrodynamics

    if isinstance(value, Hydrodynamics):
        if "aspect_ratio" in arguments:
            raise TypeError("sweep: pass hydrodynamics as a model name to give aspect_ratio as an argument")
        arguments["aspect_ratio"] = value.aspect_ratio
        return value.model
    if isinstance(value, str):
        if "aspect_ratio" not in arguments:
            raise TypeError(f"hydrodynamics={value!r} needs aspect_ratio (a value or an axis)")
        from ._validate import choice, reals
        from .hydrodynamics import MODELS, _aspect

        model = choice("hydrodynamics", value, MODELS)
        given = arguments["aspect_ratio"]
        if isinstance(given, (list, tuple, np.ndarray)) and np.ndim(given) > 1:
            raise ValueError(f"aspect_ratio must be a value or a 1-D axis, got an array of shape {np.shape(given)}")
        # Every L/R against the model's range up front (its tables are built as the points need them).
        for x in np.ravel(reals("aspect_ratio", given, allowed="a finite real number or a 1-D axis of them")):
            _aspect(float(x), model)
        return model
    raise TypeError(f"hydrodynamics must be None, a model name or a twolink.Hydrodynamics, got {type(value).__name__}")


def _stroke_family(stroke, arguments):
    """({kind, shape}, a Fourier object or None) for the ``stroke`` argument of `sweep`."""
    if stroke is None or stroke == "sinusoid" or isinstance(stroke, Sinusoid):
        return {"kind": "sinusoid"}, None
    if isinstance(stroke, Fourier):
        if any(_COEFFICIENT.match(n) for n in arguments):
            raise TypeError("stroke: pass a Fourier shape or coefficients (with stroke='fourier'), not both")
        return {"kind": "fourier", "shape": "scaled"}, stroke
    if isinstance(stroke, str) and stroke == "fourier":
        return {"kind": "fourier", "shape": "scaled" if "alpha0" in arguments else "absolute"}, None
    raise TypeError(f"stroke must be None or 'sinusoid' (the paper's), 'fourier' (with coefficients c0, a1, b1, ... "
                    f"as arguments) or a twolink.Fourier shape, got {stroke!r}")


def _scalar(name, value):
    check = {"alpha0": v_.alpha0, "gamma": v_.gamma, "drag_ratio": v_.drag_ratio, "rtol": v_.rtol, "atol": v_.atol,
             "kinematics": v_.kinematics, "integrator": v_.integrator,
             "max_periods": v_.max_periods}.get(name)
    return check(value) if check is not None else real(name, value)  # else a Fourier coefficient


def _axis(name, value) -> np.ndarray:
    """A 1-D, non-empty axis of valid values, strictly increasing if numeric, distinct."""
    if name in ("kinematics", "integrator"):
        vals = [_scalar(name, v) for v in value]
        if len(set(vals)) != len(vals) or not vals:
            raise ValueError(f"{name} must be a non-empty list of distinct values, got {list(value)}")
        return np.array(vals, dtype=object)
    try:
        x = np.asarray(value)
    except Exception as e:
        raise TypeError(f"{name} must be a 1-D array of real numbers ({e})") from None
    if x.dtype == bool or x.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a 1-D array of real numbers, got dtype {x.dtype}")
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"{name} must be a scalar or a non-empty 1-D array, got shape {x.shape}")
    if name == "max_periods":
        if x.dtype.kind == "f":
            raise TypeError("max_periods must be integers")
        vals = np.array([_scalar(name, int(v)) for v in x], dtype=np.int64)
    else:
        vals = np.array([_scalar(name, float(v)) for v in x], dtype=np.float64)
    step = np.diff(vals)
    if (step <= 0).any():
        k = int(np.argmax(step <= 0))
        raise ValueError(f"{name} must be strictly increasing (distinct, sorted), but {name}[{k + 1}] = {vals[k + 1]} "
                         f"after {vals[k]}; pass np.unique({name})")
    return vals


# --------------------------------------------------------------------------------------------
# The result in memory


@dataclass(frozen=True, eq=False)
class Sweep:
    """Limit cycles over an N-D grid: arrays of shape ``shape``, one dimension per axis in
    ``dims`` (coordinates ``coords``). Columns as `EfficiencyMap`'s (units of `LimitCycle`);
    messages as ``message_code`` (int32) into ``messages``; ``message`` gives the strings;
    ``integrator_used`` (int8) is 0 where Dormand-Prince gave the point, 1 collocation."""

    dims: tuple
    coords: dict
    data: dict = field(repr=False)
    messages: tuple = field(repr=False)
    settings: dict = field(default_factory=dict)

    def __getattr__(self, name):
        data = object.__getattribute__(self, "data")
        if name in data:
            return data[name]
        raise AttributeError(f"Sweep has no column {name!r}; it has {', '.join(data)}")

    @property
    def shape(self) -> tuple:
        return self.data["status"].shape

    @property
    def converged(self) -> np.ndarray:
        return self.data["status"] == 0

    @property
    def message(self) -> np.ndarray:
        """One message string per point (an object array)."""
        return np.array(self.messages, dtype=object)[self.data["message_code"]]

    @property
    def hydrodynamics_outside(self) -> np.ndarray:
        """Per point, the fraction of the period its stroke spends outside the valid α range of
        the sweep's resistance model (`twolink.hydrodynamics`; 0 for RFT), as `limit_cycle`'s."""
        args = self.settings.get("arguments", {})
        if "coords" not in args:  # `limit_cycles`: scattered points of RFT, no model
            return np.zeros(self.shape)
        return Grid.described(args).outside()

    @property
    def hydrodynamics_valid(self) -> np.ndarray:
        """Per point, whether its stroke stays in the model's valid α range (`limit_cycle`'s flag)."""
        return self.hydrodynamics_outside == 0.0

    @property
    def nbytes(self) -> int:
        return sum(v.nbytes for v in self.data.values())

    def to_xarray(self):
        """An `xarray.Dataset` over ``dims``; settings and the message table as attributes."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("Sweep.to_xarray needs xarray: pip install 'twolink[xarray]'") from None
        dims = self.dims if self.dims else ()
        ds = xr.Dataset({k: (dims, v) for k, v in self.data.items()}, coords=dict(self.coords))
        ds.attrs.update(_attrs(self.settings, self.messages))
        return ds

    def __repr__(self) -> str:
        # `limit_cycles`' dims (dim_0, ...) have no coordinates: their sizes are the shape's.
        axes = ", ".join(f"{d}: {n}" for d, n in zip(self.dims, self.shape))
        return f"Sweep({axes}; {int(self.converged.sum())} of {self.converged.size} converged)"


def _attrs(settings: dict, messages) -> dict:
    out = {k: (json.dumps(v) if isinstance(v, (dict, list, tuple)) else v) for k, v in settings.items()}
    out["messages"] = json.dumps(list(messages))
    return out


class _MemorySink:
    def __init__(self, state):
        self.state = state

    def put(self, unit, cols):
        self.state.put(unit.index, cols)


def sweep(*, threads: int | None = None, progress: bool = True, executor: cf.Executor | None = None,
          store=None, chunk: int | None = None, quantities=None, **arguments):
    """The limit cycles over the grid of the given arguments of `limit_cycle`, in parallel.

    arguments: alpha0, gamma, drag_ratio, rtol, atol, max_periods, kinematics, integrator
        (as `limit_cycle`), each a scalar or a 1-D array of values (an axis: numbers strictly
        increasing, strings distinct); the result has one dimension per axis, in the order
        the arguments are given. alpha0 and gamma are required.
        hydrodynamics: a `twolink.Hydrodynamics`, or a model name ("sbt", ...) with
        aspect_ratio (L/R) a value or an axis; drag ratio and kinematics are then the model's.
        Strokes outside the model's valid α range are warned about and flagged per point
        (`Sweep.hydrodynamics_valid`, ``hydrodynamics_outside``; a store's slices by `slice_map`).
        stroke: None (the paper's sinusoid); a `twolink.Fourier` used as a shape scaled at
        each point to largest angle alpha0 (as `efficiency_map`); or "fourier", with the
        coefficients c0, a1, b1, a2, b2, ... as arguments (each a scalar or an axis; missing
        ones are 0): with alpha0 given, the shape scaled to largest angle alpha0, without it
        the stroke α(t) = c0 + Σ (a_k cos kt + b_k sin kt) itself.
    quantities: the float columns to keep (default all: theta0, residual, dx, dy, mean_speed,
        mean_power, efficiency, floquet); periods, nfev, status and message codes always.
    threads, progress, executor: as `efficiency_map` (tasks of ``chunk`` points; default
        1024 with an executor).
    store: a path ("sweep.zarr"): the result is written there chunk by chunk (Zarr, every
        chunk checksummed; needs `pip install 'twolink[zarr]'`), memory stays bounded
        whatever the size, an interrupted sweep resumes from the chunks there, and the
        return value is `open_sweep(store)` (lazy). Without it, a `Sweep` in memory.
    chunk: points per chunk of the store (default 16384) or per executor task.

    Every point equals its `limit_cycle` (see `Sweep`); Ctrl-C raises KeyboardInterrupt
    promptly (with a store, every finished chunk is kept).
    """
    grid = _grid(dict(arguments))
    floats = v_.quantities(quantities)
    nthreads = threads_arg(threads)
    executor = _check_executor(executor)
    size = integer("chunk", chunk, lo=1, hi=v_.MAX_CHUNK) if chunk is not None else None
    settings = {"arguments": grid.describe(), "quantities": list(floats), "version": _core.__version__}
    if grid.hydrodynamics is not None:  # the tables first, with the progress asked for
        from .hydrodynamics import Hydrodynamics, HydrodynamicsWarning

        for x in grid.coords.get("aspect_ratio", np.array([grid.scalars.get("aspect_ratio", 0.0)])):
            Hydrodynamics(float(x), grid.hydrodynamics, progress=bool(progress))
    for g in range(grid.size // grid.points):  # every stroke and tolerance pair valid, before any work
        grid.group(g)
    if grid.hydrodynamics is not None:
        out = grid.outside_compact()  # over the axes it depends on: memory stays bounded
        if np.any(out > 0):
            flagged = int(np.sum(out > 0)) * (grid.size // out.size)
            warnings.warn(f"{flagged} of {grid.size} points have strokes that spend up to "
                          f"{100 * out.max():.3g}% of the period with α outside the valid range of slender-body "
                          "theory; see Sweep.hydrodynamics_valid (or slice_map(...).hydrodynamics_valid)",
                          HydrodynamicsWarning, stacklevel=2)
    if store is not None:
        from ._store import run_store

        return run_store(store, grid, floats, settings, executor=executor, threads=nthreads, progress=progress,
                         chunk=size or _STORE_CHUNK)
    n = grid.size
    check_memory("sweep", n, 8 * len(floats) + _BYTES_FIXED, _BLOCK_BYTES,
                 "; pass store='sweep.zarr' to write it chunk by chunk in bounded memory")
    state = State(n, floats)
    step = (size or TILE) if executor is not None else BLOCK
    cache: dict = {}
    units = (u for s in range(0, n, step) for u in grid.units(s, min(n, s + step), cache))
    pbar = bar(progress, n, 0, "sweep")
    try:
        run(units, _MemorySink(state), executor=executor, threads=nthreads, chunk=CHUNK, bar=pbar)
    finally:
        if pbar is not None:
            pbar.close()
    return _result(grid, state, settings)


def _named(cols: dict) -> dict:
    """The columns as a sweep names them: the core's ``integrator`` (which one gave the
    point) is ``integrator_used``, since ``integrator`` may be an axis (the one asked for)."""
    return {("integrator_used" if k == "integrator" else k): v for k, v in cols.items()}


def _result(grid: Grid, state: State, settings: dict) -> Sweep:
    order = [grid.layout.index(d) for d in grid.dims]  # layout -> the order given (views)
    data = {k: v.reshape(grid.shape).transpose(order) for k, v in _named(state.cols).items()}
    return Sweep(dims=grid.dims, coords={d: grid.coords[d] for d in grid.dims}, data=data,
                 messages=tuple(state.table.messages), settings=settings)


def open_sweep(path):
    """The sweep in the Zarr store ``path``, opened lazily as an `xarray.Dataset` (dask
    arrays) over the dimensions in the order they were given; attributes hold the settings
    and ``messages`` (JSON list: the strings of ``message_code``). Every chunk is
    checksummed: a damaged one raises ValueError when read, never gives numbers. A store that
    is not complete is refused (run the same `sweep` again to finish it)."""
    from ._store import check_coordinates, open_store

    ds = open_store(path)
    try:
        grid = _checked_description(json.loads(ds.attrs["settings"])["arguments"])
    except (KeyError, TypeError, ValueError, RecursionError) as e:
        raise ValueError(f"sweep store {path} does not record a sweep this twolink makes ({e})") from None
    check_coordinates(path, {d: ds[d].values for d in grid.dims}, grid.coords)
    return ds


def _checked_description(d: dict) -> Grid:
    """The grid a store records (`Grid.describe`), checked as `sweep` checks its arguments: the
    arguments it describes go through `_grid` again and must describe the same grid (a store's
    settings edited by hand, e.g. its model dropped, are refused rather than read with another
    model's flags)."""
    grid = Grid.described(d)
    arguments = {name: grid.coords[name] for name in grid.dims}
    arguments.update(grid.scalars)
    if grid.stroke.get("kind") == "fourier":
        arguments["stroke"] = "fourier"
    if grid.hydrodynamics is not None:
        arguments["hydrodynamics"] = grid.hydrodynamics
    again = json.loads(json.dumps(_grid(arguments).describe(), sort_keys=True))
    if again != json.loads(json.dumps(d, sort_keys=True)):
        raise ValueError("its arguments do not describe the grid it records")
    return grid


def limit_cycles(alpha0, gamma, *, threads: int | None = None, progress: bool = False,
                 executor: cf.Executor | None = None, quantities=None, **arguments) -> Sweep:
    """Limit cycles at scattered points (alpha0[i], gamma[i]) (broadcast together, numpy
    rules), in parallel; a `Sweep` whose arrays have the broadcast shape (dims dim_0, ...;
    ``data["alpha0"]``, ``data["gamma"]`` hold the points). The other arguments of
    `limit_cycle` (drag_ratio, rtol, atol, max_periods, kinematics, integrator) as scalars;
    each point equals its `limit_cycle`."""
    try:
        a, g = np.broadcast_arrays(np.asarray(alpha0), np.asarray(gamma))
    except ValueError as e:
        raise ValueError(f"alpha0 and gamma must broadcast together ({e})") from None
    af = v_.reals("alpha0", a, **v_.ALPHA0_RANGE).ravel()
    gf = v_.reals("gamma", g, **v_.GAMMA_RANGE).ravel()
    executor = _check_executor(executor)
    for name in arguments:
        if name not in DEFAULTS:
            raise TypeError(f"limit_cycles() got an unexpected argument {name!r}; the others are {', '.join(DEFAULTS)}")
    v = {k: _scalar(k, arguments.get(k, DEFAULTS[k])) for k in DEFAULTS}
    rtol, atol = tolerances(v["rtol"], v["atol"])
    group = Group("sinusoid", [], dict(drag_ratio=v["drag_ratio"], kinematics_name=v["kinematics"], rtol=rtol,
                                       atol=atol, max_periods=v["max_periods"], integrator_name=v["integrator"]))
    floats = v_.quantities(quantities)
    n = af.size
    check_memory("limit_cycles", n, 8 * len(floats) + _BYTES_FIXED + 16, _BLOCK_BYTES)
    state = State(n, floats)
    idx = np.arange(n, dtype=np.int64)
    step = TILE if executor is not None else BLOCK
    units = (Unit(idx[s:s + step], af[s:s + step], gf[s:s + step], group) for s in range(0, n, step))
    pbar = bar(progress, n, 0, "limit cycles")
    try:
        run(units, _MemorySink(state), executor=executor, threads=threads_arg(threads), chunk=CHUNK, bar=pbar)
    finally:
        if pbar is not None:
            pbar.close()
    shape = a.shape
    data = {k: c.reshape(shape) for k, c in _named(state.cols).items()}
    data.update(alpha0=af.reshape(shape), gamma=gf.reshape(shape))
    return Sweep(dims=tuple(f"dim_{i}" for i in range(len(shape))), coords={}, data=data,
                 messages=tuple(state.table.messages), settings={"arguments": v, "version": _core.__version__})



def slice_map(source, **selection):
    """The (alpha0, gamma) slice of a sweep as an `EfficiencyMap` (for `twolink.plot` and the
    map methods): ``source`` a `Sweep` or a dataset from `open_sweep`; ``selection`` one value
    per other axis (the nearest coordinate is taken). The float columns the sweep did not keep
    are NaN at every point, and the map's settings["quantities"] lists those it did."""
    from .maps import EfficiencyMap

    if isinstance(source, Sweep):
        ds = source.to_xarray()
    elif hasattr(source, "attrs") and hasattr(source, "sel") and "status" in getattr(source, "variables", {}):
        ds = source
    else:
        raise TypeError(f"source must be a twolink Sweep or a dataset from twolink.open_sweep, got "
                        f"{type(source).__name__}")
    other = [d for d in ds["status"].dims if d not in _POINT_AXES]
    fixed = sorted(set(selection) & set(_POINT_AXES))
    if fixed:
        raise ValueError(f"cannot select {', '.join(fixed)}: alpha0 and gamma are the map's own axes (select one "
                         "value of each other axis)")
    unknown = sorted(set(selection) - set(ds["status"].dims))
    if unknown:
        raise ValueError(f"cannot slice along {', '.join(unknown)}: the axes are {', '.join(ds['status'].dims)}")
    missing = [d for d in other if d not in selection]
    if missing or any(d not in ds["status"].dims for d in _POINT_AXES):
        raise ValueError(f"a map needs the axes alpha0 and gamma and one value of every other axis; give "
                         f"{', '.join(f'{d}=VALUE' for d in missing) or 'a sweep with alpha0 and gamma axes'}")
    sel = {}
    for d, v in selection.items():
        coord = ds[d].values
        if coord.dtype.kind in "fiu":
            sel[d] = coord[int(np.argmin(np.abs(coord.astype(float) - real(d, v))))]
        else:
            if v not in list(coord):
                raise ValueError(f"{d} has no value {v!r}; it has {', '.join(map(str, coord))}")
            sel[d] = v
    sub = ds.sel(sel).transpose("alpha0", "gamma")
    settings = json.loads(ds.attrs["settings"]) if isinstance(ds.attrs.get("settings"), str) else dict(ds.attrs)
    args = settings.get("arguments", {})
    if isinstance(args, str):  # a `Sweep`'s own attributes hold it as JSON
        args = json.loads(args)
    scalars = dict(args.get("scalars", {}))
    picked = {d: (v.item() if isinstance(v, np.generic) else v) for d, v in sel.items()}
    values = {**scalars, **picked}
    flat = {k: values.get(k, DEFAULTS[k]) for k in DEFAULTS}  # the map's settings; the rest in "selection"
    shape = None
    if args.get("stroke", {}).get("kind") == "fourier":  # the slice's shape, scaled to each alpha0
        k = args["stroke"]["harmonics"]
        shape = Fourier.from_coefficients([float(values.get(n, 0.0)) for n in
                                           ["c0", *(f"a{i}" for i in range(1, k + 1)), *(f"b{i}" for i in range(1, k + 1))]])
    flat["stroke"] = family(shape)[2]  # as efficiency_map describes it
    if args.get("hydrodynamics") is not None:  # the model's drag ratio, kinematics and record (its flags)
        from .hydrodynamics import Hydrodynamics
        hyd = Hydrodynamics(values["aspect_ratio"], args["hydrodynamics"], progress=False)
        flat.update(drag_ratio=hyd.drag_ratio, kinematics=hyd.kinematics, hydrodynamics=hyd.record())
    messages = np.array(json.loads(ds.attrs["messages"]), dtype=object)
    shape = sub["status"].shape
    cols = {k: (sub[k].values if k in sub else np.full(shape, np.nan)) for k in FLOATS}
    kept = [k for k in FLOATS if k in sub]
    if len(kept) < len(FLOATS):  # the others are NaN at every point: the map says so (and `load` checks it)
        flat["quantities"] = kept
    return EfficiencyMap(alpha0=sub["alpha0"].values.astype(np.float64), gamma=sub["gamma"].values.astype(np.float64),
                         periods=sub["periods"].values, nfev=sub["nfev"].values, status=sub["status"].values,
                         integrator=sub["integrator_used"].values,
                         message=messages[sub["message_code"].values],
                         settings={**flat, "selection": picked, "version": settings.get("version") or _core.__version__},
                         **cols)

"""Efficiency maps over (α0, γ): the paper's Fig. 4, computed in parallel by the Rust core.

`efficiency_map` sweeps the grid alpha0 × gamma (every point a `limit_cycle`), with a progress
bar, Ctrl-C handling and an optional checkpoint to resume from (`twolink._checkpoint`);
`EfficiencyMap` holds the result as 2-D arrays of shape (len(alpha0), len(gamma)) and
saves/loads it as .npz. How the points are computed (threads, executors) is `twolink._engine`.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import _core
from ._checkpoint import (DIR_FORMAT, FILE_FORMAT, MAP_FORMAT, atomic_savez, checkpoint_status, decode, encode,
                          open_checkpoint, read_npz, remove_stale)
from ._columns import COLUMNS, FLOATS
from ._engine import (BLOCK, CHUNK, TILE, Group, State, bar, check_memory, coordinate, family, run, split,
                      threads_arg)
from ._engine import tile as _tile  # noqa: F401  (the executors' task function; its old home)
from ._validate import (ALPHA0_RANGE, GAMMA_RANGE, KINEMATICS, TWO_PI, drag_ratio as _check_ratio,
                        executor as _check_executor, integer, integrator as _check_integrator,
                        max_periods as _check_max_periods, real,
                        quantities as _check_quantities, tolerances, writable as _writable)

__all__ = ["EfficiencyMap", "Peak", "efficiency_map", "checkpoint_status"]

_KINEMATICS = "closed_form"
_MAX_PERIODS = _core.DEFAULTS["max_periods"]  # as `limit_cycle`'s, so every point equals its `limit_cycle`
# Memory of a map: the columns being assembled and the result (~100 bytes), coordinates and
# indices of the missing points (24), messages as strings (8); and one local block in Rust.
_BYTES_PER_POINT = 140
_BLOCK_BYTES = BLOCK * 600


# --------------------------------------------------------------------------------------------
# The result


class Peak(NamedTuple):
    """A local maximum of the efficiency over the grid."""

    i: int
    j: int
    alpha0: float
    gamma: float
    efficiency: float
    mean_speed: float


@dataclass(frozen=True, eq=False)
class EfficiencyMap:
    """Limit cycles over the grid alpha0 × gamma: arrays of shape (len(alpha0), len(gamma)).

    Row i, column j is the point (alpha0[i], gamma[j]); each value equals what `limit_cycle`
    gives there. Units as `LimitCycle`: lengths in L, time in 1/σ; ``mean_speed`` is ŝ in L σ,
    ``efficiency`` is E = P_tow/⟨P⟩ (a fraction: multiply by 100 for percent), ``dx``, ``dy``
    the displacement (Δx', Δy') per period. Points whose cycle was not found are kept, with
    ``status`` (see `twolink.STATUS`) and ``message``; ``converged`` masks them.
    ``settings`` holds drag_ratio, rtol, atol, kinematics, max_periods, the stroke family and
    the package version.
    """

    alpha0: np.ndarray
    gamma: np.ndarray
    efficiency: np.ndarray
    mean_speed: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    theta0: np.ndarray
    mean_power: np.ndarray
    floquet: np.ndarray
    floquet_exponent: np.ndarray
    residual: np.ndarray
    periods: np.ndarray
    nfev: np.ndarray
    status: np.ndarray
    integrator: np.ndarray
    message: np.ndarray = field(repr=False)
    settings: dict = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.alpha0.size, self.gamma.size)

    @property
    def converged(self) -> np.ndarray:
        """True where the limit cycle was found (status 0)."""
        return self.status == 0

    @property
    def hydrodynamics_outside(self) -> np.ndarray:
        """Per point, the fraction of the period its stroke spends outside the valid α range of
        the map's resistance model (`twolink.hydrodynamics`; 0 for RFT)."""
        from .hydrodynamics import map_outside
        return map_outside(self.settings, self.alpha0, self.gamma.size)

    @property
    def hydrodynamics_valid(self) -> np.ndarray:
        """Per point, whether its stroke stays in the resistance model's valid α range."""
        return self.hydrodynamics_outside == 0.0

    def best(self, quantity: str = "efficiency") -> tuple[float, float, float]:
        """(value, alpha0, gamma) of the largest ``quantity`` over the converged points
        (NaNs if none converged)."""
        v = np.where(self.converged, _column(self, quantity), -np.inf)
        if not np.isfinite(v).any():
            return (math.nan, math.nan, math.nan)
        i, j = np.unravel_index(int(np.argmax(v)), v.shape)
        return (float(v[i, j]), float(self.alpha0[i]), float(self.gamma[j]))

    def peaks(self, min_fraction: float = 0.05) -> list[Peak]:
        """Local maxima of the efficiency over the converged points: strictly above each of
        their (up to 8) grid neighbours and at least ``min_fraction`` of the best efficiency
        (which leaves out the flat noise at tiny strokes), a finite real number in [0, 1].
        Sorted by alpha0."""
        min_fraction = real("min_fraction", min_fraction, lo=0.0, hi=1.0, lo_open=False, hi_open=False)
        e = np.where(self.converged, self.efficiency, -np.inf)
        if not np.isfinite(e).any():
            return []
        pad = np.pad(e, 1, constant_values=-np.inf)
        n, m = e.shape
        top = np.ones(e.shape, dtype=bool)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di or dj:
                    top &= e > pad[1 + di:1 + di + n, 1 + dj:1 + dj + m]
        top &= np.isfinite(e) & (e >= min_fraction * e[np.isfinite(e)].max())
        out = [Peak(int(i), int(j), float(self.alpha0[i]), float(self.gamma[j]),
                    float(self.efficiency[i, j]), float(self.mean_speed[i, j]))
               for i, j in zip(*np.nonzero(top))]
        return sorted(out, key=lambda p: (p.alpha0, p.gamma))

    def save(self, path) -> Path:
        """Write everything to ``path`` (.npz; the settings as JSON), atomically; a missing
        directory is made. ValueError naming ``path`` for a directory, a path below a file, etc."""
        path = _writable("path", path)
        arrays = {"format": np.array(MAP_FORMAT), "settings": np.array(json.dumps(self.settings)),
                  "alpha0": self.alpha0, "gamma": self.gamma}
        arrays.update(encode({k: getattr(self, k) for k in COLUMNS}))
        if path.parent.is_dir():
            remove_stale(path.parent, path.name)  # a hard kill's leftovers of this file
        atomic_savez(path, arrays)
        return path

    @classmethod
    def load(cls, path) -> "EfficiencyMap":
        """Read a map written by `save`; ValueError naming the file if it is not exactly one
        (every field is checked: names, shapes, dtypes, coordinate order and range, status
        codes, the settings' keys and types)."""
        path = Path(path)
        d = read_npz(path, "map file")
        if d.get("format") != MAP_FORMAT:
            hint = " (a checkpoint, not a finished map)" if d.get("format") in (FILE_FORMAT, DIR_FORMAT) else ""
            raise ValueError(f"{path} is not a twolink efficiency map{hint}")
        try:
            extra = set(d) - {"format", "settings", "alpha0", "gamma", *COLUMNS}
            if extra:
                raise ValueError(f"unexpected fields {sorted(extra)}")
            if d["settings"].dtype.kind != "U" or d["settings"].shape != ():
                raise ValueError("settings is not a JSON string")
            settings = _settings(json.loads(str(d["settings"])))
            a, g = (_stored_coordinate(name, d[name]) for name in ("alpha0", "gamma"))
            cols = decode(d, (a.size, g.size), kept=_check_quantities(settings.get("quantities")))
        except (KeyError, ValueError, TypeError, RecursionError) as e:
            raise ValueError(f"{path} is not a valid twolink efficiency map ({e})") from None
        return cls(alpha0=a, gamma=g, settings=settings, **cols)

    def to_xarray(self):
        """An `xarray.Dataset` over the dimensions (alpha0, gamma), settings as attributes."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("EfficiencyMap.to_xarray needs xarray: pip install 'twolink[xarray]'") from None
        dims = ("alpha0", "gamma")
        names = ("efficiency", "mean_speed", "dx", "dy", "theta0", "mean_power", "floquet", "floquet_exponent",
                 "residual", "periods", "nfev", "status", "integrator", "message")
        data = {k: (dims, getattr(self, k)) for k in names}
        data["converged"] = (dims, self.converged)
        attrs = {k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in self.settings.items()}
        ds = xr.Dataset(data, coords={"alpha0": self.alpha0, "gamma": self.gamma}, attrs=attrs)
        ds["efficiency"].attrs.update(long_name="efficiency E = P_tow/<P>", units="1")
        ds["mean_speed"].attrs.update(long_name="mean speed", units="L sigma")
        ds["alpha0"].attrs.update(long_name="stroke amplitude alpha0", units="rad")
        ds["gamma"].attrs.update(long_name="buoyancy ratio gamma = m g l/(eta L^3 sigma)", units="1")
        ds["integrator"].attrs.update(long_name="integrator used", flag_values=[0, 1], flag_meanings="dopri5 collocation")
        return ds

    def __repr__(self) -> str:
        e, a, g = self.best()
        best = f"best efficiency {e:.4g} at (alpha0={a:.4g}, gamma={g:.4g})" if math.isfinite(e) else "no point converged"
        return (f"EfficiencyMap({self.shape[0]}×{self.shape[1]}, alpha0 {self.alpha0[0]:g}..{self.alpha0[-1]:g}, "
                f"gamma {self.gamma[0]:g}..{self.gamma[-1]:g}, {best}, not converged {int((~self.converged).sum())})")


def _column(m: EfficiencyMap, name: str) -> np.ndarray:
    if name not in FLOATS:
        raise ValueError(f"quantity must be one of {', '.join(FLOATS)}, got {name!r}")
    return getattr(m, name)


#: The settings `efficiency_map` records, and the types they have.
_SETTINGS = {"drag_ratio": float, "rtol": float, "atol": float, "kinematics": str, "max_periods": int,
             "stroke": dict, "version": str, "integrator": str}


# present for maps of a `twolink.Hydrodynamics`, and for slices of a sweep (`sweeps.slice_map`)
# "quantities": the float columns kept, for a slice of a sweep that kept only some (the others are NaN)
_OPTIONAL_SETTINGS = {"hydrodynamics": dict, "selection": dict, "quantities": list}


def _settings(s) -> dict:
    """A stored map's settings, checked: the keys and types `efficiency_map` records, each value
    within its argument's range, the stroke family one `efficiency_map` describes, and the
    kinematics and drag ratio those of the hydrodynamics record (or of RFT without one), so that
    the per-point flags (``hydrodynamics_valid``) come from the model the map was computed with."""
    if not isinstance(s, dict):
        raise ValueError(f"settings is a {type(s).__name__}, not a dict")
    if not set(_SETTINGS) <= set(s) <= set(_SETTINGS) | set(_OPTIONAL_SETTINGS):
        raise ValueError(f"settings has the keys {sorted(s)}, expected {sorted(_SETTINGS)} "
                         f"(and optionally {sorted(_OPTIONAL_SETTINGS)})")
    for k, t in {**_SETTINGS, **_OPTIONAL_SETTINGS}.items():
        if k in s and (not isinstance(s[k], t) or isinstance(s[k], bool)):
            raise ValueError(f"settings[{k!r}] is {s[k]!r}, not a {t.__name__}")
    _check_ratio(s["drag_ratio"])
    tolerances(s["rtol"], s["atol"])
    _check_integrator(s["integrator"])
    _check_max_periods(s["max_periods"])  # as limit_cycle's
    if "quantities" in s and list(_check_quantities(s["quantities"])) != s["quantities"]:
        raise ValueError(f"settings['quantities'] is {s['quantities']!r}, not float columns in their order")
    if family(_stored_stroke(s["stroke"]))[2] != s["stroke"]:
        raise ValueError(f"settings['stroke'] is {s['stroke']!r}, not a stroke family efficiency_map records")
    record = s.get("hydrodynamics")
    if record is None:  # RFT's kinematics (a slice of a sweep may hold the general solve's)
        kinematics = s["kinematics"] if s["kinematics"] in KINEMATICS else _KINEMATICS
        ratio = None
    else:
        from .hydrodynamics import Hydrodynamics
        hyd = Hydrodynamics.from_record(record, progress=False)
        kinematics, ratio = hyd.kinematics, hyd.drag_ratio
    if s["kinematics"] != kinematics or (ratio is not None and s["drag_ratio"] != ratio):
        raise ValueError(f"settings' kinematics {s['kinematics']!r} and drag_ratio {s['drag_ratio']!r} are not "
                         f"those of its hydrodynamics record {record!r}")
    return s


def _stored_stroke(described: dict):
    """The stroke (family) a map's settings describe (`_engine.family`)."""
    from .strokes import Fourier
    if described == {"kind": "sinusoid"}:
        return None
    if (set(described) == {"kind", "c0", "a", "b"} and described["kind"] == "fourier"
            and isinstance(described["a"], list) and isinstance(described["b"], list)):
        return Fourier(described["c0"], tuple(described["a"]), tuple(described["b"]))
    raise ValueError(f"settings['stroke'] is {described!r}, not a stroke family efficiency_map records")


#: A map's coordinates and their ranges: the model's (`_validate`, from the core's DEFAULTS).
_GRID = {"alpha0": ALPHA0_RANGE, "gamma": GAMMA_RANGE}


def grid_coordinate(name: str, value) -> np.ndarray:
    """``value`` checked as a map's coordinate ``name`` ("alpha0" or "gamma"): a 1-D, strictly
    increasing float64 array within the model's range (alpha0 in [1e-4, 2π), gamma in
    [1e-6, 1e3]); TypeError or ValueError naming it otherwise."""
    return coordinate(name, value, **_GRID[name])


def _stored_coordinate(name: str, x: np.ndarray) -> np.ndarray:
    if x.dtype != np.float64:
        raise ValueError(f"{name} has dtype {x.dtype}, expected float64")
    return grid_coordinate(name, x)


# --------------------------------------------------------------------------------------------
# The sweep


def efficiency_map(alpha0, gamma, *, drag_ratio: float = 0.5, rtol: float = _core.DEFAULTS["rtol"], atol: float = _core.DEFAULTS["atol"],
                   threads: int | None = None, progress: bool = True, executor: cf.Executor | None = None,
                   checkpoint=None, stroke=None, tile: int | None = None,
                   integrator: str = "auto", hydrodynamics=None) -> EfficiencyMap:
    """The limit cycles over the grid alpha0 × gamma (the paper's Fig. 4), in parallel.

    alpha0: 1-D, strictly increasing stroke amplitudes in [1e-4, 2π) (as `limit_cycle`'s).
    gamma: 1-D, strictly increasing buoyancy ratios γ in [1e-6, 1e3] (as `limit_cycle`'s).
        Both are checked before any work (or checkpoint file) starts.
        Unsorted or repeated coordinates are refused (ValueError): rows and columns of the
        result follow the coordinates, and plots need them monotonic; pass ``np.unique(x)``.
    drag_ratio, rtol, atol: as `limit_cycle` (each point equals its `limit_cycle`).
    threads: worker threads of the Rust sweep; None: every core. Results do not depend on it.
        With an executor: the threads of each tile's call on its worker.
    progress: show a progress bar (tqdm, on stderr).
    executor: any `concurrent.futures.Executor` (e.g. a `ProcessPoolExecutor` with the
        "spawn" or "forkserver" context, or a Dask `client.get_executor()`): the missing
        points are cut into tiles, each one call of `twolink._core.map_points` on plain
        arrays, submitted and assembled in order.
    checkpoint: a path; finished points are written there as they complete and a later call
        with the same arguments computes only the missing ones. An existing file, or a new
        path ending in ".npz", is a single-file checkpoint; anything else a directory of
        parts. A checkpoint made with other arguments, or a corrupt one, raises ValueError.
    stroke: None (the paper's sinusoid α0/2·(1 + sin t)) or a `twolink.Fourier` used as a
        shape, scaled at each point so that its largest angle is alpha0.
    tile: points per unit of work: per chunk of the Rust sweep (default 16) or, with an
        executor, per submitted task (default 1024).
    integrator: "auto", "dopri5" or "collocation", as `limit_cycle`.
    hydrodynamics: None or a `twolink.Hydrodynamics`, as `limit_cycle` (drag_ratio then left at
        its default); points whose stroke leaves the model's valid α range are warned about
        and flagged (``hydrodynamics_valid``, ``hydrodynamics_outside``).

    Ctrl-C raises KeyboardInterrupt within a fraction of a second; with a checkpoint,
    everything finished so far is in it.
    """
    a, g = grid_coordinate("alpha0", alpha0), grid_coordinate("gamma", gamma)
    ratio = _check_ratio(drag_ratio)
    r, at = tolerances(rtol, atol)
    nthreads = threads_arg(threads)
    executor = _check_executor(executor)
    size = integer("tile", tile, lo=1, hi=1 << 20) if tile is not None else None  # the core's largest chunk
    kind, coeffs, described = family(stroke)
    integrator = _check_integrator(integrator)
    kin = _KINEMATICS
    if hydrodynamics is not None:
        from .hydrodynamics import as_hydrodynamics
        hyd = as_hydrodynamics(hydrodynamics)
        if ratio != 0.5:
            raise TypeError("efficiency_map: drag_ratio is set by hydrodynamics, not a keyword")
        kin, ratio = hyd.kinematics, hyd.drag_ratio
    settings = {"drag_ratio": ratio, "rtol": r, "atol": at, "kinematics": kin,
                "max_periods": _MAX_PERIODS, "stroke": described, "version": _core.__version__,
                "integrator": integrator}
    if hydrodynamics is not None:
        from .hydrodynamics import warn_map
        settings["hydrodynamics"] = hyd.record()
        warn_map(settings, a)

    n = a.size * g.size
    check_memory("efficiency_map", n, _BYTES_PER_POINT, _BLOCK_BYTES,
                 "; use twolink.sweep(..., store='map.zarr'), which holds only a few chunks in memory")
    state = State(n)
    ckpt = open_checkpoint(checkpoint, settings, a, g, state) if checkpoint is not None else None
    missing = np.flatnonzero(~state.done)
    if missing.size:
        A = np.repeat(a, g.size)[missing]
        G = np.tile(g, a.size)[missing]
        group = Group(kind, coeffs, dict(drag_ratio=ratio, kinematics_name=kin, rtol=r, atol=at,
                                         max_periods=_MAX_PERIODS, integrator_name=integrator))
        units = split(missing, A, G, group, (size or TILE) if executor is not None else BLOCK)
        sink = _MapSink(state, ckpt, streamed=ckpt is not None and executor is None)
        pbar = bar(progress, n, n - missing.size, "efficiency map")
        try:
            run(units, sink, executor=executor, threads=nthreads, chunk=size or CHUNK, bar=pbar)
        finally:
            try:
                if ckpt is not None:
                    ckpt.flush()
            finally:
                if pbar is not None:
                    pbar.close()
    if not state.done.all():  # pragma: no cover - every path above fills every point or raises
        raise RuntimeError("efficiency_map: some points were not computed")
    cols = {k: v.reshape(a.size, g.size) for k, v in state.columns().items()}
    return EfficiencyMap(alpha0=a, gamma=g, settings=settings, **cols)


class _MapSink:
    """Finished points go to the state and, if there is one, the checkpoint: chunk by chunk
    when the Rust sweep runs here (``streamed``), tile by tile from an executor."""

    def __init__(self, state, ckpt, streamed):
        self.state, self.ckpt, self.partial = state, ckpt, streamed

    def put_partial(self, unit, start, cols):
        idx = unit.index[start:start + len(cols["status"])]
        self.state.put(idx, cols)
        self.ckpt.add(idx)

    def put(self, unit, cols):
        self.state.put(unit.index, cols)
        if self.ckpt is not None and not self.partial:
            self.ckpt.add(unit.index)

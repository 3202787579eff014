"""Efficiency maps over (α0, γ): the paper's Fig. 4, computed in parallel by the Rust core.

`efficiency_map` sweeps the grid alpha0 × gamma (every point a `limit_cycle`), with a progress
bar, Ctrl-C handling and an optional checkpoint to resume from; `EfficiencyMap` holds the
result as 2-D arrays of shape (len(alpha0), len(gamma)) and saves/loads it as .npz.

Checkpoints (see `efficiency_map`) come in two forms, both written atomically (a temporary
file in the same directory, then `os.replace`):

- a file ``run.npz``: the whole state (every column, plus a mask of the finished points),
  rewritten as points finish;
- a directory ``run/``: ``checkpoint.npz`` (the arguments) and append-only ``part-NNNNNN.npz``
  files, each holding only the points finished since the previous one.

Writes are throttled: at most one per `_FLUSH_MIN` seconds, and the interval also grows with
the elapsed time (`_FLUSH_FRACTION`) and with the cost of the last write (`_FLUSH_COST`), so
writing never takes more than a few per cent of the run however large the map, and a hard
kill loses at most ~2 % of the work done. A Ctrl-C or an error loses nothing that was handed
back: the pending points are flushed on the way out.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import math
import os
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import _core
from ._validate import TWO_PI, drag_ratio as _check_ratio, integer, integrator as _check_integrator, tolerances
from .strokes import Fourier, Sinusoid

#: Float columns, integer columns, then status and message: as `_core.map_points` returns them.
_FLOATS = ("theta0", "residual", "dx", "dy", "mean_speed", "mean_power", "efficiency", "floquet")
_INTS = ("periods", "nfev")
_COLUMNS = _FLOATS + _INTS + ("status", "message")

_KINEMATICS = "closed_form"
_MAX_PERIODS = 60  # as `limit_cycle`'s default, so every point equals its `limit_cycle`
_CHUNK = 16  # points per unit of work of the Rust sweep (the granularity of checkpoints)
_TILE = 256  # points per task submitted to an executor

_FLUSH_MIN = 0.5  # seconds between checkpoint writes, at least
_FLUSH_FRACTION = 0.02  # ... and at least this fraction of the elapsed time
_FLUSH_COST = 20.0  # ... and at least this multiple of the last write's duration

_MAP_FORMAT = "twolink.EfficiencyMap/1"
_FILE_FORMAT = "twolink.checkpoint/1"
_DIR_FORMAT = "twolink.checkpoint-dir/1"
_PART_FORMAT = "twolink.checkpoint-part/1"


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
    residual: np.ndarray
    periods: np.ndarray
    nfev: np.ndarray
    status: np.ndarray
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
        (which leaves out the flat noise at tiny strokes). Sorted by alpha0."""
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
        """Write everything to ``path`` (.npz; the settings as JSON), atomically."""
        path = Path(path)
        arrays = {"format": np.array(_MAP_FORMAT), "settings": np.array(json.dumps(self.settings)),
                  "alpha0": self.alpha0, "gamma": self.gamma}
        arrays.update(_encode({k: getattr(self, k) for k in _COLUMNS}))
        _atomic_savez(path, arrays)
        return path

    @classmethod
    def load(cls, path) -> "EfficiencyMap":
        """Read a map written by `save`; ValueError naming the file if it is not one."""
        path = Path(path)
        d = _read_npz(path, "map file")
        if d.get("format") != _MAP_FORMAT:
            hint = " (a checkpoint, not a finished map)" if d.get("format") in (_FILE_FORMAT, _DIR_FORMAT) else ""
            raise ValueError(f"{path} is not a twolink efficiency map{hint}")
        try:
            settings = json.loads(str(d["settings"]))
            a, g = d["alpha0"], d["gamma"]
            cols = _decode(d, (a.size, g.size))
        except (KeyError, ValueError, TypeError) as e:
            raise ValueError(f"{path} is not a valid twolink efficiency map ({e})") from None
        return cls(alpha0=a, gamma=g, settings=settings, **cols)

    def to_xarray(self):
        """An `xarray.Dataset` over the dimensions (alpha0, gamma), settings as attributes."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("EfficiencyMap.to_xarray needs xarray: pip install 'twolink[xarray]'") from None
        dims = ("alpha0", "gamma")
        names = ("efficiency", "mean_speed", "dx", "dy", "theta0", "mean_power", "floquet", "residual",
                 "periods", "nfev", "status", "message")
        data = {k: (dims, getattr(self, k)) for k in names}
        data["converged"] = (dims, self.converged)
        attrs = {k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in self.settings.items()}
        ds = xr.Dataset(data, coords={"alpha0": self.alpha0, "gamma": self.gamma}, attrs=attrs)
        ds["efficiency"].attrs.update(long_name="efficiency E = P_tow/<P>", units="1")
        ds["mean_speed"].attrs.update(long_name="mean speed", units="L sigma")
        ds["alpha0"].attrs.update(long_name="stroke amplitude alpha0", units="rad")
        ds["gamma"].attrs.update(long_name="buoyancy ratio gamma = m g l/(eta L^3 sigma)", units="1")
        return ds

    def __repr__(self) -> str:
        e, a, g = self.best()
        best = f"best efficiency {e:.4g} at (alpha0={a:.4g}, gamma={g:.4g})" if math.isfinite(e) else "no point converged"
        return (f"EfficiencyMap({self.shape[0]}×{self.shape[1]}, alpha0 {self.alpha0[0]:g}..{self.alpha0[-1]:g}, "
                f"gamma {self.gamma[0]:g}..{self.gamma[-1]:g}, {best}, not converged {int((~self.converged).sum())})")


def _column(m: EfficiencyMap, name: str) -> np.ndarray:
    if name not in _FLOATS:
        raise ValueError(f"quantity must be one of {', '.join(_FLOATS)}, got {name!r}")
    return getattr(m, name)


# --------------------------------------------------------------------------------------------
# The sweep


def efficiency_map(alpha0, gamma, *, drag_ratio: float = 0.5, rtol: float = 1e-8, atol: float = 1e-10,
                   threads: int | None = None, progress: bool = True, executor: cf.Executor | None = None,
                   checkpoint=None, stroke=None, tile: int | None = None,
                   integrator: str = "auto", hydrodynamics=None) -> EfficiencyMap:
    """The limit cycles over the grid alpha0 × gamma (the paper's Fig. 4), in parallel.

    alpha0: 1-D, strictly increasing stroke amplitudes, finite in (0, 2π).
    gamma: 1-D, strictly increasing buoyancy ratios γ, finite and > 0.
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
        executor, per submitted task (default 256).
    integrator: "auto", "dopri5" or "collocation", as `limit_cycle`.
    hydrodynamics: None or a `twolink.Hydrodynamics`, as `limit_cycle` (drag_ratio then left at
        its default); points whose stroke leaves the model's valid α range are warned about
        and flagged (``hydrodynamics_valid``, ``hydrodynamics_outside``).

    Ctrl-C raises KeyboardInterrupt within a fraction of a second; with a checkpoint,
    everything finished so far is in it.
    """
    a = _coordinate("alpha0", alpha0, lo=0.0, hi=TWO_PI, allowed="finite in (0, 2π)")
    g = _coordinate("gamma", gamma, lo=0.0, hi=math.inf, allowed="finite and > 0")
    ratio = _check_ratio(drag_ratio)
    r, at = tolerances(rtol, atol)
    nthreads = None if threads is None else integer("threads", threads, lo=1, hi=65536)
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor or None, got {type(executor).__name__}")
    size = integer("tile", tile, lo=1) if tile is not None else (_TILE if executor is not None else _CHUNK)
    kind, coeffs, described = _family(stroke)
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
        settings["hydrodynamics"] = {"model": hyd.model, "aspect_ratio": hyd.aspect_ratio}
        warn_map(settings, a)

    n = a.size * g.size
    state = _State(n)
    ckpt = _open_checkpoint(checkpoint, settings, a, g, state) if checkpoint is not None else None
    missing = np.flatnonzero(~state.done)
    if missing.size:
        A = np.repeat(a, g.size)[missing]
        G = np.tile(g, a.size)[missing]
        kw = dict(drag_ratio=ratio, kinematics_name=kin, rtol=r, atol=at, max_periods=_MAX_PERIODS,
                  threads=nthreads, integrator_name=integrator)
        bar = _bar(progress, n, n - missing.size)
        try:
            if executor is None:
                _run_local(A, G, kind, coeffs, kw, size, missing, state, ckpt, bar)
            else:
                _run_tiles(executor, A, G, kind, coeffs, kw, size, missing, state, ckpt, bar)
        finally:
            try:
                if ckpt is not None:
                    ckpt.flush()
            finally:
                if bar is not None:
                    bar.close()
    if not state.done.all():  # pragma: no cover - every path above fills every point or raises
        raise RuntimeError("efficiency_map: some points were not computed")
    cols = {k: v.reshape(a.size, g.size) for k, v in state.cols.items()}
    return EfficiencyMap(alpha0=a, gamma=g, settings=settings, **cols)


def _run_local(A, G, kind, coeffs, kw, chunk, missing, state, ckpt, bar):
    """One call of the Rust sweep over every missing point; chunks go to the checkpoint as
    they are handed back, the bar follows the workers' counter."""
    on_chunk = on_progress = None
    if ckpt is not None:
        def on_chunk(start, cols):
            idx = missing[start:start + len(cols["status"])]
            state.put(idx, cols)
            ckpt.add(idx)
    if bar is not None:
        base = bar.n

        def on_progress(done):
            bar.update(base + done - bar.n)
    out = _core.map_points(A, G, kind, coeffs, **kw, chunk=chunk, on_chunk=on_chunk, on_progress=on_progress)
    state.put(missing, out)


def _run_tiles(executor, A, G, kind, coeffs, kw, size, missing, state, ckpt, bar):
    """Tiles of the missing points submitted to ``executor``, collected as they finish."""
    futures = {}
    try:
        for s in range(0, missing.size, size):
            f = executor.submit(_core.map_points, np.ascontiguousarray(A[s:s + size]),
                                np.ascontiguousarray(G[s:s + size]), kind, list(coeffs), **kw)
            futures[f] = missing[s:s + size]
        for f in cf.as_completed(futures):
            idx = futures[f]
            state.put(idx, f.result())
            if ckpt is not None:
                ckpt.add(idx)
            if bar is not None:
                bar.update(idx.size)
    except BaseException:
        for f in futures:
            f.cancel()
        raise


def _bar(progress, total, initial):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="pt", desc="efficiency map", dynamic_ncols=True,
                smoothing=0.1)


def _coordinate(name, value, *, lo, hi, allowed) -> np.ndarray:
    """A 1-D, non-empty, strictly increasing float64 coordinate array within (lo, hi)."""
    try:
        x = np.asarray(value)
    except Exception as e:  # ragged lists and the like
        raise TypeError(f"{name} must be a 1-D array of real numbers ({e})") from None
    if x.dtype == bool or not (np.issubdtype(x.dtype, np.integer) or np.issubdtype(x.dtype, np.floating)):
        raise TypeError(f"{name} must be a 1-D array of real numbers, got dtype {x.dtype}")
    if x.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {x.shape}" + (" (use [value] for one point)" if x.ndim == 0 else ""))
    if x.size == 0:
        raise ValueError(f"{name} must not be empty")
    x = np.ascontiguousarray(x, dtype=np.float64)
    bad = ~(np.isfinite(x) & (x > lo) & (x < hi))
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"{name} must be {allowed}, got {x[k]} at index {k}")
    step = np.diff(x)
    if (step == 0).any():
        k = int(np.argmax(step == 0))
        raise ValueError(f"{name} has a duplicate value {x[k]} at indices {k} and {k + 1}; pass distinct values "
                         f"(e.g. np.unique({name}))")
    if (step < 0).any():
        k = int(np.argmax(step < 0))
        raise ValueError(f"{name} must be strictly increasing, but {name}[{k + 1}] = {x[k + 1]} < {name}[{k}] = {x[k]}; "
                         f"sort it (e.g. np.unique({name}))")
    return x


def _family(stroke):
    """(kind, coefficients, description) of the stroke family for `_core.map_points`."""
    if stroke is None or isinstance(stroke, Sinusoid):
        return "sinusoid", [], {"kind": "sinusoid"}
    if isinstance(stroke, Fourier):
        lo, hi = stroke.range()
        if not (hi > 0):
            raise ValueError(f"stroke must be a Fourier shape with a positive largest angle, got {hi}")
        return "fourier", stroke.coefficients(), {"kind": "fourier", "c0": stroke.c0, "a": list(stroke.a),
                                                  "b": list(stroke.b)}
    raise TypeError(f"stroke must be None (the paper's sinusoid) or a twolink.Fourier shape, got {type(stroke).__name__}")


# --------------------------------------------------------------------------------------------
# State and checkpoints


class _State:
    """The flat columns being assembled, and which points are finished."""

    def __init__(self, n: int):
        self.cols = {k: np.full(n, np.nan) for k in _FLOATS}
        self.cols.update({k: np.zeros(n, dtype=np.int64) for k in _INTS})
        self.cols["status"] = np.full(n, -1, dtype=np.int8)
        self.cols["message"] = np.full(n, "", dtype=object)
        self.done = np.zeros(n, dtype=bool)

    def put(self, idx, cols) -> None:
        for k in _COLUMNS:
            v = cols[k]
            if k == "message":
                v = np.array(list(v), dtype=object) if len(v) else np.empty(0, dtype=object)
            self.cols[k][idx] = v
        self.done[idx] = True


def _encode(cols: dict) -> dict:
    """Columns as arrays np.savez stores without pickling (messages as fixed-width str)."""
    out = dict(cols)
    msg = np.asarray(cols["message"], dtype=object)
    out["message"] = np.array(msg.tolist(), dtype=str).reshape(msg.shape) if msg.size else np.zeros(msg.shape, dtype="<U1")
    return out


def _decode(d: dict, shape) -> dict:
    """Columns read back, checked for presence, shape and kind."""
    out = {}
    for k in _COLUMNS:
        v = d[k]
        if v.shape != tuple(shape):
            raise ValueError(f"column {k} has shape {v.shape}, expected {tuple(shape)}")
        if k == "message":
            v = v.astype(object)
        elif k == "status":
            v = v.astype(np.int8)
        elif k in _INTS:
            v = v.astype(np.int64)
        else:
            v = v.astype(np.float64)
        out[k] = v
    return out


def _atomic_savez(path: Path, arrays: dict) -> None:
    """np.savez into a temporary file beside ``path``, then an atomic rename: readers see the
    old file or the new one, never a half-written one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".twolink-{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _read_npz(path: Path, what: str) -> dict:
    """Every array of an .npz, read eagerly (so a truncated file fails here, by name)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {path} does not exist") from None
    except (zipfile.BadZipFile, ValueError, EOFError, OSError, KeyError, zipfile.LargeZipFile) as e:
        raise ValueError(f"{what} {path} is truncated or corrupt ({type(e).__name__}: {e}); "
                         "delete it to start again") from None
    if "format" in d:
        d["format"] = str(d["format"])
    return d


def _fingerprint(settings: dict, a: np.ndarray, g: np.ndarray) -> str:
    h = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    h.update(a.tobytes())
    h.update(b"|")
    h.update(g.tobytes())
    return h.hexdigest()[:32]


def _check_same(path, d: dict, settings: dict, a: np.ndarray, g: np.ndarray) -> None:
    """Refuse a checkpoint made with other arguments, saying which."""
    try:
        old = json.loads(str(d["settings"]))
        oa, og = d["alpha0"], d["gamma"]
    except (KeyError, ValueError) as e:
        raise ValueError(f"checkpoint {path} is not a valid twolink checkpoint ({e}); delete it to start again") from None
    diffs = []
    for name, old_x, new_x in (("alpha0", oa, a), ("gamma", og, g)):
        if old_x.shape != new_x.shape or not np.array_equal(old_x, new_x):
            diffs.append(f"{name}: {_describe(old_x)} there, {_describe(new_x)} here")
    for k in sorted(set(old) | set(settings)):
        if old.get(k) != settings.get(k):
            diffs.append(f"{k}: {old.get(k)!r} there, {settings.get(k)!r} here")
    if diffs:
        raise ValueError(f"checkpoint {path} was made with other arguments ({'; '.join(diffs)}); "
                         "delete it or pass another checkpoint path")


def _describe(x: np.ndarray) -> str:
    return f"{x.size} points {x[0]:g}..{x[-1]:g}" if x.size else "empty"


class _Throttle:
    """Decides when a checkpoint write is due (see the module docstring)."""

    def __init__(self):
        self.start = time.monotonic()
        self.last = self.start
        self.cost = 0.0

    def due(self) -> bool:
        now = time.monotonic()
        wait = max(_FLUSH_MIN, _FLUSH_FRACTION * (now - self.start), _FLUSH_COST * self.cost)
        return now - self.last >= wait

    def wrote(self, began: float) -> None:
        self.last = time.monotonic()
        self.cost = self.last - began


class _Checkpoint:
    """Where finished points go; `add` notes them and writes when due, `flush` writes now."""

    def __init__(self, path: Path, state: _State):
        self.path = path
        self.state = state
        self.pending: list[np.ndarray] = []
        self.throttle = _Throttle()

    def add(self, idx: np.ndarray) -> None:
        self.pending.append(np.asarray(idx, dtype=np.int64))
        if self.throttle.due():
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        began = time.monotonic()
        idx = np.concatenate(self.pending)
        self._write(idx)
        self.pending = []
        self.throttle.wrote(began)

    def _write(self, idx: np.ndarray) -> None:
        raise NotImplementedError


class _FileCheckpoint(_Checkpoint):
    """One .npz holding the whole state, rewritten atomically."""

    def __init__(self, path, settings, a, g, state):
        super().__init__(path, state)
        self.shape = (a.size, g.size)
        self.head = {"format": np.array(_FILE_FORMAT), "settings": np.array(json.dumps(settings)),
                     "alpha0": a, "gamma": g}
        if path.exists():
            d = _read_npz(path, "checkpoint")
            if d.get("format") != _FILE_FORMAT:
                raise ValueError(f"checkpoint {path} exists and is not a twolink checkpoint; "
                                 "delete it or pass another checkpoint path")
            _check_same(path, d, settings, a, g)
            try:
                done = d["done"].astype(bool)
                cols = _decode(d, self.shape)
                if done.shape != self.shape:
                    raise ValueError(f"done has shape {done.shape}")
            except (KeyError, ValueError) as e:
                raise ValueError(f"checkpoint {path} is not a valid twolink checkpoint ({e}); "
                                 "delete it to start again") from None
            flat = np.flatnonzero(done.ravel())
            state.put(flat, {k: v.ravel()[flat] for k, v in cols.items()})
        else:
            self._write(np.empty(0, dtype=np.int64))  # fail early if the place is not writable

    def _write(self, idx):
        arrays = dict(self.head)
        arrays["done"] = self.state.done.reshape(self.shape)
        arrays.update(_encode({k: v.reshape(self.shape) for k, v in self.state.cols.items()}))
        _atomic_savez(self.path, arrays)


class _DirCheckpoint(_Checkpoint):
    """A directory: checkpoint.npz (the arguments) and part-NNNNNN.npz files of finished
    points, each written once, atomically."""

    HEAD = "checkpoint.npz"

    def __init__(self, path, settings, a, g, state):
        super().__init__(path, state)
        self.fp = _fingerprint(settings, a, g)
        head = path / self.HEAD
        if head.exists():
            d = _read_npz(head, "checkpoint")
            if d.get("format") != _DIR_FORMAT:
                raise ValueError(f"checkpoint {head} is not a twolink checkpoint; delete it or pass another path")
            _check_same(path, d, settings, a, g)
            self.next = 1
            for part in sorted(path.glob("part-*.npz")):
                self._read_part(part)
        else:
            if path.exists() and any(p for p in path.iterdir() if not p.name.startswith(".twolink-")):
                raise ValueError(f"checkpoint {path} is a directory that is not a twolink checkpoint "
                                 "(not empty, no checkpoint.npz); pass another checkpoint path")
            _atomic_savez(head, {"format": np.array(_DIR_FORMAT), "settings": np.array(json.dumps(settings)),
                                 "alpha0": a, "gamma": g, "fingerprint": np.array(self.fp)})
            self.next = 1
        for stale in path.glob(".twolink-*.tmp"):  # left by a hard kill mid-write
            try:
                stale.unlink()
            except OSError:
                pass

    def _read_part(self, part: Path) -> None:
        d = _read_npz(part, "checkpoint part")
        try:
            if d.get("format") != _PART_FORMAT or str(d["fingerprint"]) != self.fp:
                raise ValueError("it belongs to another checkpoint")
            idx = d["index"].astype(np.int64)
            if idx.ndim != 1 or (idx.size and (idx.min() < 0 or idx.max() >= self.state.done.size)):
                raise ValueError("its indices are outside the grid")
            cols = _decode(d, idx.shape)
        except (KeyError, ValueError) as e:
            raise ValueError(f"checkpoint part {part} is not valid ({e}); delete it to recompute its points") from None
        self.state.put(idx, cols)
        self.next = max(self.next, int(part.stem.split("-")[1]) + 1)

    def _write(self, idx):
        arrays = {"format": np.array(_PART_FORMAT), "fingerprint": np.array(self.fp), "index": idx}
        arrays.update(_encode({k: v[idx] for k, v in self.state.cols.items()}))
        _atomic_savez(self.path / f"part-{self.next:06d}.npz", arrays)
        self.next += 1


def _open_checkpoint(checkpoint, settings, a, g, state) -> _Checkpoint:
    try:
        path = Path(os.fspath(checkpoint))
    except TypeError:
        raise TypeError(f"checkpoint must be a path or None, got {type(checkpoint).__name__}") from None
    if path.is_file() or (not path.exists() and path.suffix == ".npz"):
        return _FileCheckpoint(path, settings, a, g, state)
    return _DirCheckpoint(path, settings, a, g, state)


def checkpoint_status(checkpoint) -> tuple[int, int]:
    """(finished points, total points) of a checkpoint file or directory, without checking
    it against any arguments (to watch a running map)."""
    path = Path(checkpoint)
    if path.is_dir():
        d = _read_npz(path / _DirCheckpoint.HEAD, "checkpoint")
        total = d["alpha0"].size * d["gamma"].size
        done = np.zeros(total, dtype=bool)
        for part in sorted(path.glob("part-*.npz")):
            done[_read_npz(part, "checkpoint part")["index"]] = True
        return int(done.sum()), total
    d = _read_npz(path, "checkpoint")
    if d.get("format") != _FILE_FORMAT:
        raise ValueError(f"{path} is not a twolink checkpoint")
    return int(d["done"].sum()), int(d["done"].size)

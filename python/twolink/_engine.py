"""How a set of points is computed: units of work, each one call of `_core.map_points`, run
on local threads or submitted to an executor, their columns handed to a sink as they finish.

Used by `efficiency_map` (a 2-D grid), `sweep` (any number of axes) and `limit_cycles`
(scattered points). Knows nothing of files: checkpoints and stores are sinks.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time
import warnings
from typing import NamedTuple

import numpy as np

from . import _core
from ._columns import CODES, FLOATS, INTS
from ._validate import _number, integer, interval
from .strokes import Fourier, Sinusoid

CHUNK = 16  # points per unit of work of the Rust sweep (the granularity of checkpoints)
TILE = 1024  # points per task submitted to an executor (benches/dask_scaling.py: ~5 ms a tile of overhead)
BLOCK = 1 << 14  # points per local call of the Rust sweep: bounds its transient memory (~400 bytes a point)
THREADS_PER_CORE = 4  # more threads than this per core only add switching
MAX_THREADS = 65536
#: Seconds of work before its progress bar appears (tqdm's `delay`): quicker work shows none,
#: and does not import tqdm (some 40 ms, a twentieth of the default `twolink map`).
BAR_DELAY = 0.5


class Group(NamedTuple):
    """What a unit's points share: the stroke family and the other `map_points` arguments."""

    kind: str
    coeffs: list
    kw: dict  # drag_ratio, kinematics_name, rtol, atol, max_periods, integrator_name


class Unit(NamedTuple):
    """Points (alpha0[i], gamma[i]) of one group, and where they go (``index``: flat positions)."""

    index: np.ndarray
    alpha0: np.ndarray
    gamma: np.ndarray
    group: Group


def threads_arg(threads) -> int | None:
    """The worker-thread count: None (every core), or an integer in [1, 65536], lowered (with
    a warning) to `THREADS_PER_CORE` × the cores of this machine."""
    if threads is None:
        return None
    n = integer("threads", threads, lo=1, hi=MAX_THREADS)
    cap = THREADS_PER_CORE * (os.cpu_count() or 1)
    if n > cap:
        warnings.warn(f"threads={n} is more than {THREADS_PER_CORE}× the {os.cpu_count()} cores; using {cap}",
                      RuntimeWarning, stacklevel=3)
        n = cap
    return n


def tile(alpha0, gamma, kind, coeffs, kw) -> dict:
    """One task of an executor, run on the worker: the points (alpha0[i], gamma[i]).

    Arrays may arrive as a transport made them (Dask's out-of-band buffers are unaligned, a
    buffer may be read-only or of the other byte order): each is made an aligned contiguous
    float64 array here, once, before the core sees it. The thread count is capped for the
    worker's own cores."""
    alpha0 = np.require(alpha0, np.float64, ["C", "A"])
    gamma = np.require(gamma, np.float64, ["C", "A"])
    kw = dict(kw)
    if kw.get("threads") is not None:
        kw["threads"] = min(int(kw["threads"]), THREADS_PER_CORE * (os.cpu_count() or 1))
    return _core.map_points(alpha0, gamma, kind, coeffs, **kw)


class State:
    """Flat columns being assembled in memory, and which points are finished. Messages are
    kept as ``message_code`` (int32) into ``messages``, the distinct strings seen so far."""

    def __init__(self, n: int, floats=FLOATS):
        self.numeric = tuple(floats) + INTS + CODES
        self.cols = {k: np.full(n, np.nan) for k in floats}
        self.cols.update({k: np.zeros(n, dtype=np.int64) for k in INTS})
        self.cols["status"] = np.full(n, -1, dtype=np.int8)
        self.cols["integrator"] = np.full(n, -1, dtype=np.int8)
        self.cols["message_code"] = np.zeros(n, dtype=np.int32)
        self.table = MessageTable()
        self.done = np.zeros(n, dtype=bool)

    def put(self, idx, cols) -> None:
        """Store the columns of the points ``idx``: as `_core.map_points` returns them
        (``message_code`` into ``messages``) or with a ``message`` string per point."""
        for k in self.numeric:
            self.cols[k][idx] = cols[k]
        self.cols["message_code"][idx] = self.table.codes_of(cols)
        self.done[idx] = True

    def message(self, idx=slice(None)) -> np.ndarray:
        """One message string per point (an object array)."""
        return self.table.strings(self.cols["message_code"][idx])

    def columns(self, idx=slice(None)) -> dict:
        """Every numeric column at ``idx``, and ``message`` as strings."""
        out = {k: self.cols[k][idx] for k in self.numeric}
        out["message"] = self.message(idx)
        return out


class MessageTable:
    """The distinct messages of a sweep (code 0 is the empty message), appended to as new
    ones arrive."""

    def __init__(self, messages=("",)):
        self.messages = list(messages)
        self._code = {m: i for i, m in enumerate(self.messages)}

    def codes(self, messages) -> np.ndarray:
        """The codes of ``messages`` in this table (new ones are appended)."""
        out = np.empty(len(messages), dtype=np.int32)
        for i, m in enumerate(messages):
            c = self._code.get(m)
            if c is None:
                c = self._code[m] = len(self.messages)
                self.messages.append(m)
            out[i] = c
        return out

    def codes_of(self, cols) -> np.ndarray:
        """The global codes of columns with chunk-local ``message_code`` into ``messages``,
        or with a ``message`` string per point."""
        if "messages" in cols:
            return self.codes(cols["messages"])[np.asarray(cols["message_code"])]
        table, inverse = np.unique(np.asarray(cols["message"], dtype=str), return_inverse=True)
        return self.codes(table.tolist())[inverse.ravel()]

    def strings(self, codes) -> np.ndarray:
        return np.array(self.messages, dtype=object)[codes]


def run(units, sink, *, executor: cf.Executor | None, threads, chunk: int, bar, window: int | None = None) -> None:
    """Compute every unit; ``sink.put(unit, columns)`` as each finishes (in any order).

    Locally, units run one after another, each on every thread; if ``sink.partial`` the
    Rust sweep's chunks are handed to ``sink.put_partial(unit, start, columns)`` as they finish
    (for checkpoints). With an executor, each unit is one task; at most ``window`` are in
    flight (None: all), which bounds the memory of results not yet handed to the sink."""
    if executor is None:
        _run_local(units, sink, threads, chunk, bar)
    else:
        _run_executor(units, sink, executor, threads, bar, window)


def _run_local(units, sink, threads, chunk, bar):
    for u in units:
        on_chunk = on_progress = None
        if getattr(sink, "partial", False):
            def on_chunk(start, cols, u=u):
                sink.put_partial(u, start, cols)
        if bar is not None:
            base = bar.n

            def on_progress(done, base=base):
                bar.update(base + done - bar.n)
        out = _core.map_points(u.alpha0, u.gamma, u.group.kind, u.group.coeffs, **u.group.kw, threads=threads,
                               chunk=chunk, on_chunk=on_chunk, on_progress=on_progress)
        sink.put(u, out)
        if bar is not None:
            bar.update(base + u.index.size - bar.n)


def _run_executor(units, sink, executor, threads, bar, window):
    pending = {}
    units = iter(units)
    try:
        more = True
        while more or pending:
            while more and (window is None or len(pending) < window):
                u = next(units, None)
                if u is None:
                    more = False
                    break
                kw = dict(u.group.kw, threads=threads)
                pending[executor.submit(tile, u.alpha0.copy(), u.gamma.copy(), u.group.kind,
                                        list(u.group.coeffs), kw)] = u
            if not pending:
                break
            # with a bar, wake up now and then so that it can appear while tiles are computed
            finished, _ = cf.wait(pending, timeout=None if bar is None else BAR_DELAY,
                                  return_when=cf.FIRST_COMPLETED)
            if bar is not None:
                bar.update(0)
            for f in finished:
                u = pending.pop(f)
                sink.put(u, f.result())
                if bar is not None:
                    bar.update(u.index.size)
    except BaseException:
        for f in pending:
            f.cancel()
        raise


def split(index: np.ndarray, alpha0: np.ndarray, gamma: np.ndarray, group: Group, size: int):
    """Units of at most ``size`` points (consecutive in ``index``)."""
    for s in range(0, index.size, size):
        yield Unit(index[s:s + size], alpha0[s:s + size], gamma[s:s + size], group)


def bar(progress, total, initial, desc):
    """A progress bar with an ETA on stderr (`Bar`), or None."""
    return Bar(total, initial, desc) if progress else None


class Bar:
    """A tqdm progress bar over ``total`` points (``initial`` of them done before) that appears
    once its work has run `BAR_DELAY` seconds, as with tqdm's ``delay``, but without importing
    tqdm before: its elapsed time and rate count from the start. ``n`` (the points done),
    ``update(k)`` (k more done; 0 lets it appear) and ``close()``, as tqdm's."""

    def __init__(self, total: int, initial: int, desc: str):
        self.total, self.initial, self.n, self.desc = total, initial, initial, desc
        self._began, self._shown = time.monotonic(), None

    def update(self, k: int) -> None:
        self.n += k
        if self._shown is not None:
            self._shown.update(k)
            return
        waited = time.monotonic() - self._began
        if waited >= BAR_DELAY:
            from tqdm import tqdm

            self._shown = tqdm(total=self.total, initial=self.initial, unit="pt", desc=self.desc,
                               dynamic_ncols=True, smoothing=0.1)
            self._shown.start_t -= waited  # its clock (elapsed time and first rate) from the work's start
            self._shown.last_print_t = self._shown.start_t
            self._shown.update(self.n - self.initial)

    def close(self) -> None:
        if self._shown is not None:
            self._shown.close()


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux: MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(what: str, points: int, per_point: float, fixed: float = 0.0, hint: str = "") -> None:
    """Refuse, before any work, a computation whose results cannot fit in memory."""
    need = points * per_point + fixed
    have = available_memory()
    if have is not None and need > have:
        raise ValueError(f"{what} of {points:,} points needs about {need / 1e9:.3g} GB of memory, more than the "
                         f"{have / 1e9:.3g} GB available{hint}")


def coordinate(name, value, *, lo, hi, lo_open=True, hi_open=True) -> np.ndarray:
    """A 1-D, non-empty, strictly increasing float64 coordinate array within (lo, hi) (ends
    closed on request), each value in the message as `_validate` shows it."""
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
    inside = np.isfinite(x) & ((x > lo) if lo_open else (x >= lo)) & ((x < hi) if hi_open else (x <= hi))
    if not inside.all():
        k = int(np.argmin(inside))
        raise ValueError(f"{name} must be finite real numbers {interval(lo, hi, lo_open, hi_open)}, "
                         f"got {_number(x[k])} at index {k}")
    step = np.diff(x)
    if (step == 0).any():
        k = int(np.argmax(step == 0))
        raise ValueError(f"{name} has a duplicate value {_number(x[k])} at indices {k} and {k + 1}; pass distinct values "
                         f"(e.g. np.unique({name}))")
    if (step < 0).any():
        k = int(np.argmax(step < 0))
        raise ValueError(f"{name} must be strictly increasing, but {name}[{k + 1}] = {_number(x[k + 1])} < "
                         f"{name}[{k}] = {_number(x[k])}; "
                         f"sort it (e.g. np.unique({name}))")
    return x


def family(stroke):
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


__all__ = ["CHUNK", "TILE", "BLOCK", "Group", "Unit", "State", "MessageTable", "run", "split", "tile", "bar",
           "threads_arg", "check_memory", "coordinate", "family"]

"""Sweeps stored chunk by chunk in a Zarr store: bounded memory, resumable, checksummed.

Layout of ``sweep.zarr`` (Zarr format 3, readable by xarray and Dask): one array per column
(the floats asked for, periods, nfev, status, message_code) over the sweep's axes in layout
order (`Grid.layout`), one 1-D coordinate array per axis, ``chunk_done`` (one uint8 a
chunk, each its own file), and in the root attributes the format, the settings (the
fingerprint of the arguments) and ``messages``, the table of distinct messages.

Every chunk file is compressed and then checksummed (CRC-32C): a damaged file raises
ValueError when read, never gives numbers. Writing is atomic at two levels: each file (zarr
writes a temporary file and renames it) and each chunk of the sweep, whose ``chunk_done``
flag is written only after every column's chunk and the message table; a chunk without its
flag is recomputed. On resume every finished chunk is read back once; one that fails its
checksum (or whose file is gone) is recomputed. The store is created whole in a temporary
directory and renamed into place, so a half-created store is never seen.

Only the process that called `sweep` writes (the client, with an executor: workers send
their columns back), so workers need no shared file system. Two `sweep` calls of the same
arguments may write one store at once (each chunk is whole either way, and the message table
is appended to under a lock, `_messages_lock`, on a file beside the store). Every chunk is written as a file, even one
whose points all failed (all NaN, zarr's fill value), so that a file missing means a file
lost, and such a chunk is recomputed.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import shutil
from pathlib import Path

import numpy as np

from ._columns import INTEGRATORS, INTS, STATUS_CODES
from ._engine import CHUNK, MessageTable, bar, run
from ._validate import writable

FORMAT = "twolink.sweep/1"
_WINDOW_PER_WORKER = 4  # executor tasks in flight per worker thread
_IN_FLIGHT = 500_000_000  # bytes of tasks in flight at most (inputs and columns, ~200 bytes a point)


def _workers(executor) -> int:
    """Worker threads behind an executor: a Dask client's, a pool's, or this machine's cores."""
    client = getattr(executor, "_client", None)
    try:
        if client is not None:
            return max(1, sum(client.nthreads().values()))
    except Exception:  # not a Dask client after all
        pass
    return getattr(executor, "_max_workers", None) or os.cpu_count() or 1


def _zarr():
    try:
        import zarr
        from zarr.codecs import BloscCodec, Crc32cCodec
    except ImportError:
        raise ImportError("store= needs zarr (>= 3): pip install 'twolink[zarr]'") from None
    return zarr, [BloscCodec(cname="zstd", clevel=3), Crc32cCodec()]


def _writable(root, name):
    """``root[name]`` opened to write every chunk as a file, even one equal to the fill value
    (zarr skips those by default: a chunk whose every point failed, all NaN, would have no
    file, so that a store could not tell it from a chunk file lost)."""
    zarr, _ = _zarr()
    with zarr.config.set({"array.write_empty_chunks": True}):  # read when the array is opened
        return root[name]


def _chunk_files(path: Path, name: str) -> set:
    """The chunk keys (index tuples) with a file in the store's array ``name``."""
    base = path / name / "c"
    out = set()
    for d, _, fs in os.walk(base):
        rel = Path(d).relative_to(base).parts
        for f in fs:
            # zarr writes each chunk through a temporary "<chunk>.<uuid>.partial" beside it,
            # which a writer killed meanwhile leaves behind
            if not f.endswith(".partial"):
                try:
                    out.add(tuple(int(p) for p in (*rel, f)))
                except ValueError:
                    continue
    return out


def chunk_shape(shape: tuple, target: int) -> tuple:
    """A chunk shape of about ``target`` points whose chunks are contiguous in C order: the
    trailing axes whole while they fit, a block of the next one, 1 along the leading ones."""
    cs, prod = [1] * len(shape), 1
    for d in reversed(range(len(shape))):
        if prod * shape[d] <= target:
            cs[d], prod = shape[d], prod * shape[d]
        else:
            cs[d] = max(1, target // prod)
            break
    return tuple(cs)


class _Chunks:
    """The chunks of an array of ``shape``: region (slices) and flat range of each."""

    def __init__(self, shape, cs):
        self.shape, self.cs = tuple(shape), tuple(cs)
        self.grid = tuple(math.ceil(n / c) for n, c in zip(shape, cs))
        self.count = math.prod(self.grid)
        self.starts = np.array([self.range(c)[0] for c in range(self.count)], dtype=np.int64)

    def region(self, c):
        ci = np.unravel_index(c, self.grid) if self.grid else ()
        return tuple(slice(i * k, min((i + 1) * k, n)) for i, k, n in zip(ci, self.cs, self.shape))

    def range(self, c):
        r = self.region(c)
        start = int(np.ravel_multi_index([s.start for s in r], self.shape)) if r else 0
        return start, start + math.prod(s.stop - s.start for s in r)

    def of(self, flat: int) -> int:
        return int(np.searchsorted(self.starts, flat, side="right")) - 1


def _columns(floats):
    cols = {k: ("float64", np.nan) for k in floats}
    cols.update({k: ("int64", -1) for k in INTS})
    cols["status"] = ("int8", -1)  # -1: not a status; a chunk never written reads as it
    cols["integrator_used"] = ("int8", -1)  # the core's ``integrator`` column: 0 = dopri5, 1 = collocation
    cols["message_code"] = ("int32", -1)
    return cols


def _create(path: Path, grid, floats, settings, cs):
    """Create the store in a temporary directory beside ``path`` and rename it into place."""
    zarr, codecs = _zarr()
    tmp = path.parent / f".twolink-{path.name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"
    try:
        root = zarr.open_group(str(tmp), mode="w", zarr_format=3)
        root.attrs.update({"format": FORMAT, "settings": json.dumps(settings, sort_keys=True),
                           "dims": list(grid.dims), "layout": list(grid.layout), "messages": [""]})
        for name, (dtype, fill) in _columns(floats).items():
            root.create_array(name, shape=grid.shape, chunks=cs, dtype=dtype, fill_value=fill,
                              compressors=codecs, dimension_names=grid.layout)
        for d in grid.layout:
            x = _stored(grid.coords[d])
            arr = root.create_array(d, shape=x.shape, chunks=x.shape, dtype=x.dtype if x.dtype.kind != "U" else str,
                                    compressors=codecs if x.dtype.kind != "U" else None, dimension_names=(d,))
            arr[:] = x
        n = _Chunks(grid.shape, cs).count
        root.create_array("chunk_done", shape=(n,), chunks=(1,), dtype="uint8", fill_value=0, compressors=codecs,
                          dimension_names=("chunk",))
        try:
            os.rename(tmp, path)  # fails if another writer created it first: then use theirs
        except OSError:
            if not (path / "zarr.json").exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _open(path: Path, mode="r"):
    zarr, _ = _zarr()
    try:
        root = zarr.open_group(str(path), mode=mode, zarr_format=3)
        if root.attrs.get("format") != FORMAT:
            raise ValueError("no twolink format marker")
    except (FileNotFoundError, ValueError, KeyError, TypeError, json.JSONDecodeError) as e:
        if not path.exists():
            raise FileNotFoundError(f"sweep store {path} does not exist") from None
        raise ValueError(f"{path} is not a twolink sweep store ({e})") from None
    return root


def _stored(x: np.ndarray) -> np.ndarray:
    """A coordinate as the store holds it (named values as strings)."""
    return x.astype(str) if x.dtype == object else x


def check_coordinates(path: Path, stored: dict, coords: dict) -> None:
    """Every axis's coordinate array in the store is the one its settings record (an edited
    coordinate, checksum and all, would relabel the data it stands beside)."""
    for name, want in coords.items():
        got, want = np.asarray(stored[name]), _stored(np.asarray(want))
        if got.shape != want.shape or not np.array_equal(got.astype(want.dtype), want):
            raise ValueError(f"sweep store {path}: its coordinate {name} is not the one its settings record "
                             "(changed since the sweep wrote it); delete it and compute it again")


def _diff(old: dict, new: dict) -> str:
    keys = sorted(set(old) | set(new))
    return "; ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} here" for k in keys if old.get(k) != new.get(k))


def run_store(path, grid, floats, settings, *, executor, threads, progress, chunk):
    """Compute the chunks of the sweep that the store at ``path`` lacks, writing each as it
    completes; return `open_store(path)`."""
    if not grid.dims:
        raise ValueError("store= needs at least one axis (a 1-D array argument)")
    path = writable("store", path, directory=True)  # not a file, nor below one (FileExistsError)
    if path.exists() and not (path / "zarr.json").exists():
        raise ValueError(f"store {path} exists and is not a twolink sweep store; pass another path")
    cs = chunk_shape(grid.shape, chunk)
    if not path.exists():
        _create(path, grid, floats, settings, cs)
    root = _open(path, mode="r+")
    old = json.loads(root.attrs["settings"])
    if old != json.loads(json.dumps(settings, sort_keys=True)):
        raise ValueError(f"store {path} holds a sweep with other arguments ({_diff(old, settings)}); "
                         "delete it or pass another store path")
    check_coordinates(path, {d: root[d][:] for d in grid.layout}, grid.coords)
    cs = tuple(root["status"].chunks)  # as created (a resumed sweep keeps its chunks)
    chunks = _Chunks(grid.shape, cs)
    table = MessageTable(root.attrs["messages"])
    done = _verified(root, path, chunks, floats, len(table.messages))
    todo = np.flatnonzero(~done)
    total = grid.size
    have = total - sum(chunks.range(c)[1] - chunks.range(c)[0] for c in todo)
    if todo.size:
        cache: dict = {}
        units = (u for c in todo for u in grid.units(*chunks.range(int(c)), cache))
        window = None
        if executor is not None:  # enough tasks to keep every worker busy, within _IN_FLIGHT bytes
            window = max(2, min(_WINDOW_PER_WORKER * _workers(executor), _IN_FLIGHT // (math.prod(cs) * 200)))
        sink = _StoreSink(root, path, chunks, floats, table)
        pbar = bar(progress, total, have, f"sweep → {path.name}")
        try:
            run(units, sink, executor=executor, threads=threads, chunk=CHUNK, bar=pbar, window=window)
        finally:
            if pbar is not None:
                pbar.close()
    return open_store(path)


def _verified(root, path: Path, chunks: _Chunks, floats, messages: int) -> np.ndarray:
    """The chunks marked done whose every column has its file and reads back (checksums) with
    valid codes; the others (never finished, or damaged or lost since) are to be computed."""
    flags = np.zeros(chunks.count, dtype=bool)
    arrays = [root[k] for k in _columns(floats)]
    files = [_chunk_files(path, k) for k in _columns(floats)]
    for c in range(chunks.count):
        try:
            if root["chunk_done"][c] != 1:
                continue
            key = tuple(int(i) for i in np.unravel_index(c, chunks.grid))
            if not all(key in f for f in files):  # a file gone would read as the fill value
                continue
            r = chunks.region(c)
            st = root["status"][r]
            code = root["message_code"][r]
            how = root["integrator_used"][r]
            for a in arrays:
                a[r]
            if (not np.isin(st, STATUS_CODES).all() or not np.isin(how, range(len(INTEGRATORS))).all()
                    or code.min() < 0 or code.max() >= messages):
                raise ValueError("status or message codes out of range")
            flags[c] = True
        except ValueError:  # a checksum mismatch, a torn flag: recompute this chunk
            continue
    return flags


class _StoreSink:
    """Columns of units assembled per chunk; a chunk complete is written, then flagged.

    Message codes are kept in this writer's own table while a chunk is assembled and turned
    into codes of the store's table when it is written: another process may write the same
    store meanwhile (a second `sweep` of the same arguments), so the stored table is re-read
    and appended to under a lock (`_messages_lock`), never overwritten, and a code once
    written keeps its message."""

    def __init__(self, root, path: Path, chunks: _Chunks, floats, table: MessageTable):
        self.root, self.path, self.chunks, self.floats, self.table = root, path, chunks, tuple(floats), table
        self.cols = _columns(floats)
        self.arrays = {k: _writable(root, k) for k in self.cols}
        self.flags = _writable(root, "chunk_done")
        self.pending: dict = {}
        self.stored: dict = {m: i for i, m in enumerate(root.attrs["messages"])}

    def put(self, unit, cols):
        c = self.chunks.of(int(unit.index[0]))
        start, stop = self.chunks.range(c)
        if c not in self.pending:
            self.pending[c] = ({k: np.full(stop - start, fill, dtype=dt) for k, (dt, fill) in self.cols.items()},
                               [stop - start])
        buf, left = self.pending[c]
        off = unit.index - start
        for k in self.floats + INTS + ("status",):
            buf[k][off] = cols[k]
        buf["integrator_used"][off] = cols["integrator"]
        buf["message_code"][off] = self.table.codes_of(cols)
        left[0] -= off.size
        if left[0] == 0:
            self._write(c, buf)
            del self.pending[c]

    def _store_codes(self, local: np.ndarray) -> np.ndarray:
        """This writer's codes as codes of the store's table, appending the messages it lacks."""
        used = np.unique(local)
        if any(self.table.messages[i] not in self.stored for i in used):
            with _messages_lock(self.path):
                zarr, _ = _zarr()
                stored = list(zarr.open_group(str(self.path), mode="r", zarr_format=3).attrs["messages"])
                known = set(stored)
                stored += [m for m in dict.fromkeys(self.table.messages[i] for i in used) if m not in known]
                if len(stored) > len(known):
                    self.root.attrs["messages"] = stored
                self.stored = {m: i for i, m in enumerate(stored)}
        lookup = np.zeros(int(used.max()) + 1, dtype=np.int32)
        lookup[used] = [self.stored[self.table.messages[i]] for i in used]
        return lookup[local]

    def _write(self, c, buf):
        r = self.chunks.region(c)
        shape = tuple(s.stop - s.start for s in r)
        buf["message_code"] = self._store_codes(buf["message_code"])
        for k, a in self.arrays.items():
            a[r] = buf[k].reshape(shape)
        self.flags[c] = 1


def lock_path(path: Path) -> Path:
    """The lock file of the store ``path``'s message table: ``.NAME.messages.lock`` beside it,
    the store's path resolved first, so that every writer of one store (however it names the
    store: relative, absolute, through a symbolic link) takes the same lock."""
    real = Path(path).resolve()
    return real.parent / f".{real.name}.messages.lock"


@contextlib.contextmanager
def _messages_lock(path: Path):
    """An exclusive lock on the store's message table across processes (POSIX advisory lock;
    where there is none, e.g. Windows, no lock). The lock file is `lock_path`, beside the
    store, not in it: zarr warns of every file in a hierarchy that is not one of its own, on
    each open (twolink's and xarray's)."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(lock_path(path), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def open_store(path):
    """See `twolink.open_sweep`."""
    path = Path(os.fspath(path))
    root = _open(path)
    flags = root["chunk_done"][:]
    if not (flags == 1).all():
        raise ValueError(f"sweep store {path} is not complete ({int((flags == 1).sum())} of {flags.size} chunks); "
                         "run the same twolink.sweep(..., store=...) again to finish it")
    n = flags.size
    for name in root.array_keys():
        if name == "chunk_done" or root[name].ndim != len(root.attrs["layout"]):
            continue
        files = len(_chunk_files(path, name))  # a chunk file gone would read as the fill value
        if files != n:
            raise ValueError(f"sweep store {path}: {n - files} chunk file(s) of {name} are missing; "
                             "run the same twolink.sweep(..., store=...) again to recompute them")
    import xarray as xr

    ds = xr.open_zarr(str(path), consolidated=False, zarr_format=3)
    ds = ds.drop_vars("chunk_done", errors="ignore").transpose(*root.attrs["dims"])
    ds.attrs["messages"] = json.dumps(list(root.attrs["messages"]))
    return ds

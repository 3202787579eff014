"""Checkpoints of a map, and the atomic file I/O under them and under `EfficiencyMap.save`.

A checkpoint comes in two forms, both written atomically (a temporary file in the same
directory, then a rename):

- a file ``run.npz``: the whole state (every column, plus a mask of the finished points),
  rewritten as points finish;
- a directory ``run/``: ``checkpoint.npz`` (the arguments) and append-only
  ``part-WRITER-NNNNNN.npz`` files, each holding only the points finished since the previous
  one. Every writer names its parts with its own random token and never deletes another's
  files, so several processes or threads may share one directory (each computes what it
  does not find there; the results are identical whoever wrote them).

Writes are throttled: at most one per `_FLUSH_MIN` seconds, and the interval also grows with
the elapsed time (`_FLUSH_FRACTION`) and with the cost of the last write (`_FLUSH_COST`), so
writing never takes more than a few per cent of the run however large the map, and a hard
kill loses at most ~2 % of the work done. A Ctrl-C or an error loses nothing that was handed
back: the pending points are flushed on the way out.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ._columns import CODES, COLUMNS, FLOATS, INTEGRATORS, INTS, STATUS_CODES

_FLUSH_MIN = 0.5  # seconds between checkpoint writes, at least
_FLUSH_FRACTION = 0.02  # ... and at least this fraction of the elapsed time
_FLUSH_COST = 20.0  # ... and at least this multiple of the last write's duration
_STALE = 3600.0  # seconds after which a temporary file is a hard kill's leftover, not a write

# /2: the columns floquet_exponent and integrator (files of /1 are refused by name).
MAP_FORMAT = "twolink.EfficiencyMap/2"
FILE_FORMAT = "twolink.checkpoint/2"
DIR_FORMAT = "twolink.checkpoint-dir/2"
PART_FORMAT = "twolink.checkpoint-part/2"
#: The field of every .npz twolink writes that holds the `digest` of the others.
_DIGEST = "sha256"
OLD_FORMATS = ("twolink.EfficiencyMap/1", "twolink.checkpoint/1", "twolink.checkpoint-dir/1",
               "twolink.checkpoint-part/1")


def encode(cols: dict) -> dict:
    """Columns as arrays np.savez stores without pickling (messages as fixed-width str)."""
    out = dict(cols)
    msg = np.asarray(cols["message"], dtype=object)
    out["message"] = np.array(msg.tolist(), dtype=str).reshape(msg.shape) if msg.size else np.zeros(msg.shape, dtype="<U1")
    return out


def decode(d: dict, shape, done=None, kept=FLOATS) -> dict:
    """Columns read back, each checked for presence, shape, dtype (exactly as `encode`
    writes it) and range (at the ``done`` points only, if given): anything else raises
    ValueError, nothing is converted. The float columns not in ``kept`` (a slice of a sweep
    that kept only some, `sweeps.slice_map`) must be NaN at every point."""
    out = {}
    for k in COLUMNS:
        if k not in d:
            raise ValueError(f"column {k} is missing")
        v = d[k]
        if v.shape != tuple(shape):
            raise ValueError(f"column {k} has shape {v.shape}, expected {tuple(shape)}")
        want = "U" if k == "message" else ("int8" if k in CODES else ("int64" if k in INTS else "float64"))
        if (v.dtype.kind != "U") if want == "U" else (v.dtype != np.dtype(want)):
            raise ValueError(f"column {k} has dtype {v.dtype}, expected {want}")
        codes = {"status": STATUS_CODES, "integrator": range(len(INTEGRATORS))}.get(k)
        bad = ~np.isin(v, codes) if codes is not None else None
        if bad is not None and done is not None:
            bad &= done
        if bad is not None and bad.any():
            bad = v[bad].ravel()[0]
            raise ValueError(f"column {k} holds {bad}, not one of its codes {tuple(codes)}")
        if k in INTS and (v[done] if done is not None else v).min(initial=0) < 0:
            raise ValueError(f"column {k} holds negative counts")
        out[k] = v.astype(object) if k == "message" else v
    # A converged point has every figure finite; one that is not has them all NaN (`LimitCycle`).
    dropped = [k for k in FLOATS if k not in kept]
    if dropped and not np.isnan(np.stack([out[k] for k in dropped])).all():
        raise ValueError(f"a column not kept ({', '.join(dropped)}) holds a figure (it is all NaN)")
    figures = np.stack([out[k] for k in FLOATS if k in kept])
    kept = np.ones(tuple(shape), dtype=bool) if done is None else done
    converged = kept & (out["status"] == 0)
    if not np.isfinite(figures[:, converged]).all():
        raise ValueError("a converged point (status 0) holds a figure that is not finite")
    if not np.isnan(figures[:, kept & ~converged]).all():
        raise ValueError("a point not converged holds a figure (its figures are all NaN)")
    return out


def write_atomic(path: Path, write) -> Path:
    """``write(f)`` into a binary temporary file beside ``path``, flushed to disk, then an atomic
    rename: readers see the old file or the new one, never a half-written one (the directory
    must exist). Every file twolink writes goes through here or `atomic_savez`."""
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        _discard(tmp)
        raise
    return path


def digest(arrays: dict) -> str:
    """SHA-256 of arrays (names, dtypes, shapes and bytes, in name order): what `atomic_savez`
    stores beside them and `read_npz` checks, so that a value changed since (a bit flipped
    inside zip's CRC, a file edited and saved again with numpy) is refused, not read."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        v = np.ascontiguousarray(arrays[k])
        h.update(json.dumps([k, v.dtype.str, list(v.shape)]).encode())
        h.update(v.tobytes())
    return h.hexdigest()


def atomic_savez(path: Path, arrays: dict, *, exclusive: bool = False) -> bool:
    """np.savez into a temporary file beside ``path``, then an atomic rename (`write_atomic`),
    with the arrays' `digest`. ``exclusive``: only if ``path`` does not exist yet (False, and
    nothing written, if another writer made it first)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {**arrays, _DIGEST: np.array(digest(arrays))}
    if not exclusive:
        write_atomic(path, lambda f: np.savez(f, **arrays))
        return True
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        try:
            os.link(tmp, path)  # fails if path exists: the first writer wins
        except FileExistsError:
            return False
        finally:
            os.unlink(tmp)
        return True
    except BaseException:
        _discard(tmp)
        raise


def _discard(tmp: Path) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def _temporary(path: Path) -> tuple[int, Path]:
    """A new file beside ``path``, named for this process and a random token (never another
    writer's), with the permissions open() gives (0o666 less the umask, which is not read:
    changing it, even for a moment, would race with other threads)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        tmp = path.parent / f".twolink-{path.name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:  # pragma: no cover - 48 random bits
            continue


def remove_stale(directory: Path, name: str = "*") -> None:
    """Delete temporary files (of the file ``name``, or of any) that a hard kill left
    mid-write, long ago: never one that another writer may still be writing."""
    now = time.time()
    for tmp in directory.glob(f".twolink-{name}.*.tmp"):
        try:
            if now - tmp.stat().st_mtime > _STALE:
                tmp.unlink()
        except OSError:
            pass


def read_npz(path: Path, what: str) -> dict:
    """Every array of an .npz, read eagerly (so a truncated file fails here, by name), and
    checked against the `digest` stored with them; a file without one is refused (twolink
    writes one into every file, so one without it was made or changed elsewhere)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {path} does not exist") from None
    except (zipfile.BadZipFile, ValueError, EOFError, OSError, KeyError, zipfile.LargeZipFile, NotImplementedError,
            zlib.error) as e:  # NotImplementedError: a damaged compression method field
        raise ValueError(f"{what} {path} is truncated or corrupt ({type(e).__name__}: {e}); "
                         "delete it to start again") from None
    if _DIGEST not in d:
        if "format" in d:  # a twolink file less its checksum (one without a format is refused by name later)
            raise ValueError(f"{what} {path} has no checksum (twolink writes one into every file: it was made "
                             "or changed elsewhere); delete it to start again")
        return d
    stored = d.pop(_DIGEST)
    if stored.dtype.kind != "U" or stored.shape != () or str(stored) != digest(d):
        raise ValueError(f"{what} {path} does not match its checksum (changed since twolink wrote it); "
                         "delete it to start again")
    if "format" in d:
        d["format"] = str(d["format"])
        if d["format"] in OLD_FORMATS:
            raise ValueError(f"{what} {path} was written by an older twolink ({d['format']}, without the columns "
                             "floquet_exponent and integrator); delete it and compute it again")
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
    except (KeyError, ValueError, RecursionError) as e:
        raise ValueError(f"checkpoint {path} is not a valid twolink checkpoint ({type(e).__name__}: {e}); delete it "
                         "to start again") from None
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

    def __init__(self, path: Path, state):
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


class FileCheckpoint(_Checkpoint):
    """One .npz holding the whole state, rewritten atomically."""

    def __init__(self, path, settings, a, g, state):
        super().__init__(path, state)
        remove_stale(path.parent, path.name)
        self.shape = (a.size, g.size)
        self.head = {"format": np.array(FILE_FORMAT), "settings": np.array(json.dumps(settings)),
                     "alpha0": a, "gamma": g}
        if path.exists():
            d = read_npz(path, "checkpoint")
            if d.get("format") != FILE_FORMAT:
                raise ValueError(f"checkpoint {path} exists and is not a twolink checkpoint; "
                                 "delete it or pass another checkpoint path")
            _check_same(path, d, settings, a, g)
            try:
                done = d["done"]
                if done.shape != self.shape or done.dtype != bool:
                    raise ValueError(f"done has shape {done.shape} and dtype {done.dtype}")
                cols = decode(d, self.shape, done)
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
        arrays.update(encode({k: v.reshape(self.shape) for k, v in self.state.columns().items()}))
        atomic_savez(self.path, arrays)


class _DirCheckpoint(_Checkpoint):
    """A directory: checkpoint.npz (the arguments) and part files of finished points, each
    written once, atomically, under a name of this writer's own."""

    HEAD = "checkpoint.npz"

    def __init__(self, path, settings, a, g, state):
        super().__init__(path, state)
        self.fp = _fingerprint(settings, a, g)
        self.writer = secrets.token_hex(4)
        self.next = 1
        head = path / self.HEAD
        if not head.exists():
            ours = (self.HEAD, "part-*.npz", ".twolink-*")  # another writer may be starting too
            if path.exists() and any(not any(p.match(o) for o in ours) for p in path.iterdir()):
                raise ValueError(f"checkpoint {path} is a directory that is not a twolink checkpoint "
                                 "(not empty, no checkpoint.npz); pass another checkpoint path")
            atomic_savez(head, {"format": np.array(DIR_FORMAT), "settings": np.array(json.dumps(settings)),
                                "alpha0": a, "gamma": g, "fingerprint": np.array(self.fp)}, exclusive=True)
        d = read_npz(head, "checkpoint")  # ours, or the one another writer made first
        if d.get("format") != DIR_FORMAT:
            raise ValueError(f"checkpoint {head} is not a twolink checkpoint; delete it or pass another path")
        _check_same(path, d, settings, a, g)
        for part in sorted(path.glob("part-*.npz")):
            self.state.put(*_read_part(part, self.fp, self.state.done.size))
        remove_stale(path)

    def _write(self, idx):
        arrays = {"format": np.array(PART_FORMAT), "fingerprint": np.array(self.fp), "index": idx}
        arrays.update(encode(self.state.columns(idx)))
        atomic_savez(self.path / f"part-{self.writer}-{self.next:06d}.npz", arrays)
        self.next += 1


def _read_part(part: Path, fingerprint: str, size: int) -> tuple[np.ndarray, dict]:
    """(flat indices, columns) of a part file of the directory checkpoint ``fingerprint`` over
    ``size`` points, every field checked; ValueError naming the part otherwise."""
    d = read_npz(part, "checkpoint part")
    try:
        if d.get("format") != PART_FORMAT or str(d["fingerprint"]) != fingerprint:
            raise ValueError("it belongs to another checkpoint")
        idx = d["index"]
        if idx.ndim != 1 or idx.dtype.kind not in "iu":
            raise ValueError("its index is not a 1-D integer array")
        idx = idx.astype(np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= size):
            raise ValueError("its indices are outside the grid")
        cols = decode(d, idx.shape)
    except (KeyError, ValueError) as e:
        raise ValueError(f"checkpoint part {part} is not valid ({e}); delete it to recompute its points") from None
    return idx, cols


def _checkpoint_path(checkpoint, allowed: str) -> Path:
    """``checkpoint`` as a Path; TypeError saying it must be ``allowed`` otherwise."""
    try:
        return Path(os.fspath(checkpoint))
    except TypeError:
        raise TypeError(f"checkpoint must be {allowed}, got {type(checkpoint).__name__}") from None


def open_checkpoint(checkpoint, settings, a, g, state) -> _Checkpoint:
    path = _checkpoint_path(checkpoint, "a path or None")
    if path.is_file() or (not path.exists() and path.suffix == ".npz"):
        return FileCheckpoint(path, settings, a, g, state)
    return _DirCheckpoint(path, settings, a, g, state)


def checkpoint_status(checkpoint) -> tuple[int, int]:
    """(finished points, total points) of a checkpoint file or directory, without checking
    it against any arguments (to watch a running map)."""
    path = _checkpoint_path(checkpoint, "a path")
    if path.is_dir():
        head = path / _DirCheckpoint.HEAD
        d = read_npz(head, "checkpoint")
        try:
            if d.get("format") != DIR_FORMAT:
                raise ValueError("no twolink format")
            total = d["alpha0"].size * d["gamma"].size
            fingerprint = str(d["fingerprint"])
        except (KeyError, ValueError) as e:
            raise ValueError(f"checkpoint {head} is not a twolink checkpoint ({e})") from None
        done = np.zeros(total, dtype=bool)
        for part in sorted(path.glob("part-*.npz")):  # each checked as resuming checks it
            done[_read_part(part, fingerprint, total)[0]] = True
        return int(done.sum()), total
    d = read_npz(path, "checkpoint")
    done = d.get("done")
    if d.get("format") != FILE_FORMAT or done is None or done.dtype != bool:
        raise ValueError(f"{path} is not a twolink checkpoint")
    return int(done.sum()), int(done.size)

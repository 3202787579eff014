"""Argument checks shared by every public function and the command line: bad input raises a
TypeError (wrong kind of value) or a ValueError (right kind, out of range) worded one way,

    NAME must be ALLOWED, got VALUE

Accepted as real numbers: Python and numpy integers and floats, 0-d numpy arrays of them and
other `numbers.Real`; refused: bool, complex, str, None, arrays where a scalar is expected,
non-finite values and integers too large for a float. Arrays (`reals`, `broadcast`) follow
numpy's broadcasting rules; functions that take them return floats for scalar input.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

TWO_PI = 2.0 * math.pi


# --- how values and ranges are printed --------------------------------------------------------

def _number(x) -> str:
    """A number as a reader wants it: 2π and π by name, otherwise up to 6 significant digits
    (so -3e-09 stays -3e-09 instead of rounding to -0.000000), or the shortest digits that
    give it back where 6 would show another number (1.0000001e+20 beside a bound of 1e20) or
    where those are shorter (5e-324)."""
    if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
        s = str(int(x))
        return s if len(s) <= 20 else f"{s[:8]}… ({len(s)} digits)"
    x = float(x)
    for value, label in ((TWO_PI, "2π"), (math.pi, "π"), (-math.pi, "-π")):
        if x == value:
            return label
    short = f"{x:.6g}"
    if not math.isfinite(x):
        return short
    # Python's shortest round-trip form where it is shorter (5e-324, not 4.94066e-324).
    return short if float(short) == x and len(short) <= len(repr(x)) else repr(x)


def _shown(value) -> str:
    """VALUE in a message: numbers as `_number`, anything else by type and a short repr."""
    if isinstance(value, (bool, np.bool_)):
        return f"{value!r} (bool)"
    if isinstance(value, (np.timedelta64, np.datetime64)):
        return f"{value!r} ({type(value).__name__})"
    if isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer():
        return f"{float(value)!r} (float)"  # 3.0 where an integer is asked, not "3"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return _number(value)
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def interval(lo=None, hi=None, lo_open=True, hi_open=True) -> str:
    """The range (lo, hi) in words: '> 0', 'in (0, 2π)', '<= 1' or '' (no bound)."""
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"{'>' if lo_open else '>='} {_number(lo)}"
    if lo is None:
        return f"{'<' if hi_open else '<='} {_number(hi)}"
    return f"in {'(' if lo_open else '['}{_number(lo)}, {_number(hi)}{')' if hi_open else ']'}"


def _allowed(kind: str, lo, hi, lo_open, hi_open, allowed) -> str:
    if allowed is not None:
        return allowed
    rng = interval(lo, hi, lo_open, hi_open)
    return f"{kind} {rng}" if rng else kind


# --- scalars ----------------------------------------------------------------------------------

def _scalar(value):
    """The value itself, or the item of a 0-d array; arrays of higher rank are left as they are."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def real(name: str, value, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = True, hi_open: bool = True, allowed: str | None = None) -> float:
    """A finite real number, optionally within (lo, hi) (closed ends on request), as a float.
    ``allowed`` replaces the generated description of the range in messages."""
    desc = _allowed("a finite real number", lo, hi, lo_open, hi_open, allowed)
    v = _scalar(value)
    kind = type(v)
    if kind is not float and kind is not int:  # the common cases skip the ABC checks
        if isinstance(v, (bool, np.bool_, np.timedelta64, np.datetime64)) or not isinstance(v, numbers.Real):
            raise TypeError(f"{name} must be {desc}, got {_shown(value)}")
    try:
        x = float(v)
    except OverflowError:  # an integer beyond the largest float
        raise ValueError(f"{name} must be {desc}, got {_number(v)}") from None
    if (math.isfinite(x) and (lo is None or (x > lo if lo_open else x >= lo))
            and (hi is None or (x < hi if hi_open else x <= hi))):
        return x
    raise ValueError(f"{name} must be {desc}, got {_number(x)}")


def positive(name: str, value) -> float:
    """A finite real number > 0."""
    return real(name, value, lo=0.0)


def optional_real(name: str, value, **bounds) -> float | None:
    """None, or `real` with the same bounds."""
    return None if value is None else real(name, value, **bounds)


def integer(name: str, value, *, lo: int = 0, hi: int | None = None) -> int:
    """An integer within [lo, hi] (Python or numpy integer, or a 0-d integer array)."""
    desc = f"an integer {interval(lo, hi, False, False)}"
    v = _scalar(value)
    if type(v) is not int:
        if isinstance(v, (bool, np.bool_, np.timedelta64, np.datetime64)) or not isinstance(v, numbers.Integral):
            raise TypeError(f"{name} must be {desc}, got {_shown(value)}")
    n = int(v)
    if n < lo or (hi is not None and n > hi):
        raise ValueError(f"{name} must be {desc}, got {_number(n)}")
    return n


def optional_integer(name: str, value, **bounds) -> int | None:
    return None if value is None else integer(name, value, **bounds)


def figure_size(value, name: str = "figsize") -> tuple[float, float]:
    """A figure's (width, height) in inches, each finite and in (0, 100]."""
    desc = "a pair (width, height) of finite real numbers in (0, 100] (inches)"
    try:
        w, h = value
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {desc}, got {_shown(value)}") from None
    return tuple(real(name, v, lo=0.0, hi=100.0, hi_open=False, allowed=desc) for v in (w, h))


def choice(name: str, value, options: tuple[str, ...]) -> str:
    """One of the strings ``options``."""
    desc = "one of " + ", ".join(repr(o) for o in options)
    if not isinstance(value, str):
        raise TypeError(f"{name} must be {desc}, got {_shown(value)}")
    if value not in options:
        raise ValueError(f"{name} must be {desc}, got {value!r}")
    return value


def quantities(value) -> tuple[str, ...]:
    """None (every float column) or a non-empty selection of the float columns (a name or a
    sequence of them), in the columns' own order."""
    from ._columns import FLOATS

    if value is None:
        return FLOATS
    q = (value,) if isinstance(value, str) else None
    if q is None:
        try:
            q = tuple(value)
        except TypeError:
            q = None
    if not q or any(not isinstance(x, str) or x not in FLOATS for x in q):
        raise (TypeError if q is None else ValueError)(
            f"quantities must be None or a non-empty selection of {', '.join(FLOATS)}, got {_shown(value)}")
    return tuple(x for x in FLOATS if x in q)


def executor(value):
    """None, or a `concurrent.futures.Executor` to submit the points to."""
    import concurrent.futures as cf

    if value is not None and not isinstance(value, cf.Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor or None, got {_shown(value)}")
    return value


def writable(name: str, value, suffixes: tuple[str, ...] = (), *, directory: bool = False, make: bool = True):
    """The path ``value`` (a str or os.PathLike), checked before anything is written there: the
    right suffix, not empty, not a directory (or, with ``directory``, not a file: a store), in
    a writable directory (made here, as `mkdir -p`, if it does not exist yet; refused unless
    ``make``), as a `Path`; TypeError or ValueError naming ``name`` otherwise (never a raw OSError)."""
    import os
    from pathlib import Path

    try:
        text = os.fspath(value)
    except TypeError:
        raise TypeError(f"{name} must be a path (a str or os.PathLike), got {_shown(value)}") from None
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    kind = "a directory path" if directory else "a file path"
    if not text:
        raise ValueError(f"{name} must be {kind}, got ''")
    path = Path(text)
    if suffixes and path.suffix.lower() not in suffixes:
        raise ValueError(f"{name} must end in {', '.join(suffixes[:-1]) + ' or ' if len(suffixes) > 1 else ''}"
                         f"{suffixes[-1]}, got {text!r}")
    if directory and path.exists() and not path.is_dir():
        raise ValueError(f"{name} must be {kind}, got {text!r}, which is a file")
    if not directory and path.is_dir():
        raise ValueError(f"{name} must be {kind}, got {text!r}, which is a directory")
    parent = path.parent
    existing = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise ValueError(f"{name} must be in a directory, got {text!r}, but {str(existing)!r} is a file")
    if not os.access(existing, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{name} must be writable, got {text!r} (permission denied)")
    if not make and not parent.is_dir():
        raise ValueError(f"{name}: the directory {str(parent)!r} does not exist")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{name}: cannot make the directory {str(parent)!r} ({e.strerror or e})") from None
    return path


# --- arrays -----------------------------------------------------------------------------------

def reals(name: str, value, *, lo: float | None = None, hi: float | None = None, lo_open: bool = True,
          hi_open: bool = True, ndim: int | None = None, allowed: str | None = None) -> np.ndarray:
    """A float64 array of finite real numbers (any shape, or exactly ``ndim`` dimensions), each
    within (lo, hi). Refuses bool, complex, str and object arrays, and None."""
    desc = _allowed("finite real numbers", lo, hi, lo_open, hi_open, allowed)
    if ndim == 1:
        desc = f"a 1-D sequence of {desc}"
    elif ndim == 0:
        desc = f"a {desc[:-1] if desc.endswith('s') else desc}"
    if value is None or isinstance(value, (bool, np.bool_, str, bytes)):
        raise TypeError(f"{name} must be {desc}, got {_shown(value)}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as e:  # ragged sequences and the like
        raise TypeError(f"{name} must be {desc}, got {_shown(value)} ({e})") from None
    if arr.dtype == object:  # e.g. Python ints beyond int64 or mixed sequences
        try:
            arr = np.array([real(name, v) for v in arr.ravel()], dtype=float).reshape(arr.shape)
        except TypeError:
            raise TypeError(f"{name} must be {desc}, got {_shown(value)}") from None
        except ValueError:
            raise ValueError(f"{name} must be {desc}, got {_shown(value)} with a value beyond the "
                             "float range") from None
    elif arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be {desc}, got {_shown(arr) if arr.ndim else _shown(value)}")
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be {desc}, got an array of shape {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr)
    if lo is not None:
        bad |= ~(arr > lo) if lo_open else ~(arr >= lo)
    if hi is not None:
        bad |= ~(arr < hi) if hi_open else ~(arr <= hi)
    if bad.any():
        first = arr[bad].ravel()[0]
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = "" if arr.ndim == 0 else f" at index {index[0] if arr.ndim == 1 else index}"
        raise ValueError(f"{name} must be {desc}, got {_number(first)}{where}")
    return arr


def broadcast(**named: np.ndarray) -> tuple[tuple[int, ...], bool, list[np.ndarray]]:
    """Checked arrays broadcast to one shape (numpy's rules): (shape, all-scalar?, the arrays
    as contiguous 1-D float64 copies in that shape's order). ValueError naming every argument's
    shape when they do not broadcast."""
    arrays = list(named.values())
    try:
        out = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in named.items())
        raise ValueError(f"the arguments must broadcast to one shape (numpy's rules), got {shapes}") from None
    scalar = all(a.ndim == 0 for a in arrays)
    shape = out[0].shape if out else ()
    return shape, scalar, [np.ascontiguousarray(a.ravel(), dtype=np.float64) for a in out]


def shaped(shape, scalar: bool, values):
    """Flat results (one array, or a tuple of them) back in the broadcast shape; floats for
    scalar input."""
    if isinstance(values, tuple):
        return tuple(shaped(shape, scalar, v) for v in values)
    values = np.asarray(values, dtype=float)
    return float(values.reshape(-1)[0]) if scalar else values.reshape(shape)


# --- the model's arguments --------------------------------------------------------------------

# The valid ranges are the core's (`_core.DEFAULTS`, written once in rust/cycle.rs, model.rs
# and stroke.rs): the ranges on which the accuracy contract holds.
from . import _core  # noqa: E402

DEFAULTS = _D = _core.DEFAULTS
RTOL_MIN, RTOL_MAX = _D["rtol_range"]
ATOL_MIN, ATOL_MAX = _D["atol_range"]
ALPHA0_MIN = _D["alpha0_min"]
GAMMA_MIN, GAMMA_MAX = _D["gamma_range"]
DRAG_RATIO_MIN = _D["drag_ratio_range"][0]
PAPER_DRAG_RATIO = _D["paper_drag_ratio"]


#: The ranges as keyword arguments of `real`/`reals`.
ALPHA0_RANGE = dict(lo=ALPHA0_MIN, hi=TWO_PI, lo_open=False)
GAMMA_RANGE = dict(lo=GAMMA_MIN, hi=GAMMA_MAX, lo_open=False, hi_open=False)
DRAG_RATIO_RANGE = dict(lo=DRAG_RATIO_MIN, hi=1.0, lo_open=False, hi_open=False)


def alpha0(value, name: str = "alpha0") -> float:
    """A stroke amplitude α0 in [1e-4, 2π)."""
    return real(name, value, **ALPHA0_RANGE)


def gamma(value) -> float:
    """The buoyancy ratio γ in [1e-6, 1e3]."""
    return real("gamma", value, **GAMMA_RANGE)


def drag_ratio(value) -> float:
    """The drag ratio η∥/η⊥ in [1e-3, 1]."""
    return real("drag_ratio", value, **DRAG_RATIO_RANGE)


#: The periods of the period map a limit cycle may take, at most (`limit_cycle`'s max_periods).
MAX_PERIODS_MIN, MAX_PERIODS_MAX = 2, 100_000


#: The most points a chunk of a sweep's store (or an executor's task) may hold (`sweep`'s chunk).
MAX_CHUNK = 1 << 24


def max_periods(value) -> int:
    """The periods of the period map allowed, at most: an integer in [2, 100000]."""
    return integer("max_periods", value, lo=MAX_PERIODS_MIN, hi=MAX_PERIODS_MAX)


THETA_GUESS_MAX = _D["theta_guess_max"]


def theta_guess(value) -> float | None:
    """None, or a starting body angle θ0 with |θ0| <= 1e4 (the core's bound)."""
    return optional_real("theta_guess", value, lo=-THETA_GUESS_MAX, hi=THETA_GUESS_MAX, lo_open=False, hi_open=False)


def rtol(value) -> float:
    return real("rtol", value, lo=RTOL_MIN, hi=RTOL_MAX, lo_open=False, hi_open=False)


def atol(value) -> float:
    return real("atol", value, lo=ATOL_MIN, hi=ATOL_MAX, lo_open=False, hi_open=False)


def tolerances(rtol_value, atol_value) -> tuple[float, float]:
    """Tolerances of the accuracy contract: rtol in [1e-13, 1e-3], atol in [1e-300, 1e-3]."""
    return rtol(rtol_value), atol(atol_value)


KINEMATICS = ("closed_form", "rft")
INTEGRATORS = ("auto", "dopri5", "collocation")


def kinematics(value) -> str:
    return choice("kinematics", value, KINEMATICS)


def integrator(value) -> str:
    return choice("integrator", value, INTEGRATORS)

"""Argument checks shared by the public functions: bad input raises a TypeError or a
ValueError that names the argument and its allowed range."""

from __future__ import annotations

import math
import numbers

import numpy as np

TWO_PI = 2.0 * math.pi


def real(name: str, value, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = True, hi_open: bool = True, allowed: str | None = None) -> float:
    """A finite real number, optionally within (lo, hi) (closed ends on request)."""
    kind = type(value)
    if kind is not float and kind is not int:  # the common cases skip the ABC checks
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    x = float(value)
    if (math.isfinite(x) and (lo is None or (x > lo if lo_open else x >= lo))
            and (hi is None or (x < hi if hi_open else x <= hi))):
        return x
    desc = allowed or _interval(lo, hi, lo_open, hi_open)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite{' ' + desc if desc else ''}, got {x}")
    raise ValueError(f"{name} must be {desc}, got {x}")


def _interval(lo, hi, lo_open, hi_open) -> str:
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"> {lo:g}" if lo_open else f">= {lo:g}"
    if lo is None:
        return f"< {hi:g}" if hi_open else f"<= {hi:g}"
    hs = "2π" if hi == TWO_PI else f"{hi:g}"
    return f"in {'(' if lo_open else '['}{lo:g}, {hs}{')' if hi_open else ']'}"


def positive(name: str, value) -> float:
    return real(name, value, lo=0.0, allowed="finite and > 0")


def integer(name: str, value, *, lo: int = 0, hi: int | None = None) -> int:
    if type(value) is not int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {v}")
    return v


def drag_ratio(value) -> float:
    return real("drag_ratio", value, lo=0.0, hi=1.0, hi_open=False)


def tolerances(rtol, atol) -> tuple[float, float]:
    r = positive("rtol", rtol)
    if r < 1e-14:
        raise ValueError(f"rtol must be at least 1e-14 (round-off limits what is reachable), got {r}")
    return r, positive("atol", atol)


def kinematics(value) -> str:
    if value not in ("closed_form", "rft"):
        raise ValueError(f"kinematics must be 'closed_form' or 'rft', got {value!r}")
    return value


def integrator(value) -> str:
    if value not in ("auto", "dopri5", "collocation"):
        raise ValueError(f"integrator must be 'auto', 'dopri5' or 'collocation', got {value!r}")
    return value

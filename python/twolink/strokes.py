"""Strokes: periodic hinge angles α(t) with period 2π (time in units of 1/σ)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._validate import alpha0 as _alpha0, real, reals


class Stroke:
    """A periodic stroke α(t). Subclasses give the core's description (kind, coefficients)."""

    kind: str

    def coefficients(self) -> list[float]:
        raise NotImplementedError

    def __call__(self, t):
        """α(t) and α̇(t) at the times t (finite, any shape; floats for a scalar t)."""
        t = reals("t", t)
        a, ad = _core.stroke_eval(self.kind, self.coefficients(), np.ascontiguousarray(t.ravel()))
        if t.ndim == 0:
            return float(a[0]), float(ad[0])
        return a.reshape(t.shape), ad.reshape(t.shape)

    def range(self) -> tuple[float, float]:
        """The smallest and largest hinge angle over a period."""
        return _core.stroke_range(self.kind, self.coefficients())

    @property
    def amplitude(self) -> float:
        """The largest hinge angle (α0 for the paper's sinusoid)."""
        return self.range()[1]


@dataclass(frozen=True)
class Sinusoid(Stroke):
    """The paper's stroke α(t) = α0/2 · (1 + sin t), sweeping [0, α0] once per period."""

    alpha0: float
    kind: str = field(default="sinusoid", init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "alpha0", _alpha0(self.alpha0))

    def coefficients(self) -> list[float]:
        return [self.alpha0]

    def as_fourier(self) -> "Fourier":
        return Fourier(self.alpha0 / 2, [0.0], [self.alpha0 / 2])


@dataclass(frozen=True)
class Fourier(Stroke):
    """α(t) = c0 + Σ_k (a_k cos kt + b_k sin kt), k = 1..K. α must stay within [0, 2π).

        >>> s = Fourier(1.5, [0.2, 0.0], [1.2, 0.1])
        >>> s.harmonics, [round(x, 4) for x in s.range()]
        (2, [0.3, 2.762])
    """

    c0: float
    a: tuple = ()
    b: tuple = ()
    kind: str = field(default="fourier", init=False, repr=False)

    def __post_init__(self):
        a = tuple(float(v) for v in np.atleast_1d(_coefficients("a", self.a)))
        b = tuple(float(v) for v in np.atleast_1d(_coefficients("b", self.b)))
        if len(a) != len(b):
            raise ValueError(f"stroke: a and b must have the same length, got {len(a)} and {len(b)}")
        object.__setattr__(self, "c0", real("c0", self.c0))
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        self.range()  # validates: α within [0, 2π) at all times

    @property
    def harmonics(self) -> int:
        return len(self.a)

    def coefficients(self) -> list[float]:
        return [self.c0, *self.a, *self.b]

    def scaled(self, factor: float) -> "Fourier":
        f = real("factor", factor, lo=0.0)
        return Fourier(self.c0 * f, [v * f for v in self.a], [v * f for v in self.b])

    def to_largest(self, alpha0: float) -> "Fourier":
        """The shape scaled to largest angle ``alpha0`` (how maps and sweeps use a shape)."""
        return self.scaled(alpha0 / self.range()[1])

    @classmethod
    def from_coefficients(cls, coefficients) -> "Fourier":
        """The stroke of `coefficients` (c0, a_1..a_K, b_1..b_K): a 1-D sequence of 2K + 1
        finite real numbers."""
        allowed = "2K + 1 finite real numbers (c0, a_1..a_K, b_1..b_K)"
        x = reals("coefficients", coefficients, ndim=1, allowed=allowed)
        if x.size % 2 == 0:
            raise ValueError(f"coefficients must be a 1-D sequence of {allowed}, got {x.size} numbers")
        k = (x.size - 1) // 2
        return cls(float(x[0]), tuple(x[1:1 + k].tolist()), tuple(x[1 + k:].tolist()))


def _coefficients(name: str, value) -> np.ndarray:
    """Fourier coefficients: a real number or a 1-D sequence of them."""
    arr = reals(name, value, allowed="finite real numbers (a number or a 1-D sequence)")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a number or a 1-D sequence of finite real numbers, "
                         f"got an array of shape {arr.shape}")
    return arr


# --------------------------------------------------------------------------------------------
# The extremes of a trigonometric polynomial, exactly (up to round-off): where a stroke's
# α and α̇ reach their bounds (`twolink.optimize`), and when (`twolink.geometry`); the core
# validates strokes with the same function


def critical_times(a, b) -> np.ndarray:
    """The times in [0, 2π) of every critical point of q(t) = Σ_{k=1..K} (a_k cos kt + b_k sin kt)
    (with, possibly, some other times): the angles of the roots of z^K q'(t), z = e^{it},
    polished by Newton's method (the core's `stroke::critical_times`)."""
    return _core.critical_times(a, b)


def trig_extremes(c0, a, b) -> tuple[float, float, float, float]:
    """(min, t_min, max, t_max) of q(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt).

    Exact up to round-off, not a sampling: taken over every critical point (`critical_times`)
    and a coarse sampling, by the core's `stroke::trig_extremes`, which validates Fourier
    strokes with the same extremes.
    """
    return _core.trig_extremes(c0, a, b)


def as_stroke(value, name: str = "alpha0") -> Stroke:
    """A Stroke from a Stroke or a number α0 (the paper's sinusoid)."""
    if isinstance(value, Stroke):
        return value
    return Sinusoid(_alpha0(value, name))

"""Strokes: periodic hinge angles α(t) with period 2π (time in units of 1/σ)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._validate import TWO_PI, alpha0 as _alpha0, real, reals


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


def _coefficients(name: str, value) -> np.ndarray:
    """Fourier coefficients: a real number or a 1-D sequence of them."""
    arr = reals(name, value, allowed="finite real numbers (a number or a 1-D sequence)")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a number or a 1-D sequence of finite real numbers, "
                         f"got an array of shape {arr.shape}")
    return arr


# --------------------------------------------------------------------------------------------
# The extremes of a trigonometric polynomial, exactly (up to round-off): where a stroke's
# α and α̇ reach their bounds (`twolink.optimize`), and when (`twolink.geometry`)


def _trig_values(c0, a, b, t, derivative: int = 0):
    """q(t) = c0 + Σ a_k cos kt + b_k sin kt (or its first or second derivative) at times t."""
    k = np.arange(1, len(a) + 1, dtype=float)
    arg = np.multiply.outer(np.asarray(t, dtype=float), k)
    c, s = np.cos(arg), np.sin(arg)
    if derivative == 0:
        return c0 + c @ a + s @ b
    if derivative == 1:
        return c @ (k * b) - s @ (k * a)
    return -(c @ (k * k * a) + s @ (k * k * b))


def critical_times(a, b) -> np.ndarray:
    """The times in [0, 2π) of every critical point of q(t) = Σ_{k=1..K} (a_k cos kt + b_k sin kt)
    (with, possibly, some other times). Every critical point is a root on the unit circle of
    the degree-2K polynomial z^K q'(t), z = e^{it} (q' written with cos kt = (z^k + z^-k)/2,
    sin kt = (z^k - z^-k)/2i); the angles of all 2K roots are taken and polished by Newton's
    method on q' = 0."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    live = np.nonzero((a != 0.0) | (b != 0.0))[0]
    if live.size == 0:
        return np.zeros(0)
    n = int(live[-1]) + 1
    a, b = a[:n], b[:n]
    k = np.arange(1, n + 1, dtype=float)
    da, db = k * b, -k * a  # q' = Σ da_k cos kt + db_k sin kt
    e = np.zeros(2 * n + 1, dtype=complex)
    e[n + 1:] = (da - 1j * db) / 2
    e[:n][::-1] = (da + 1j * db) / 2
    t = np.mod(np.angle(np.roots(e[::-1])), TWO_PI)
    polished = t.copy()
    for _ in range(3):  # the roots are close already: Newton converges at once
        arg = np.multiply.outer(polished, k)
        c, sn = np.cos(arg), np.sin(arg)
        d1 = c @ da + sn @ db
        d2 = c @ (k * db) - sn @ (k * da)
        step = np.where(d2 != 0.0, d1 / np.where(d2 != 0.0, d2, 1.0), 0.0)
        polished = polished - np.clip(step, -0.5 / n, 0.5 / n)
    return np.concatenate([t, np.mod(polished, TWO_PI)])


def trig_extremes(c0, a, b) -> tuple[float, float, float, float]:
    """(min, t_min, max, t_max) of q(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt).

    Exact up to round-off, not a sampling: the extremes are taken over a set of times that
    contains every critical point (`critical_times`), and a coarse sampling.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = critical_times(a, b)
    if t.size == 0:
        return float(c0), 0.0, float(c0), 0.0
    n = len(a)
    cand = np.concatenate([t, np.arange(16 * n) * (TWO_PI / (16 * n))])
    v = _trig_values(c0, a, b, cand)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return float(v[i]), float(cand[i]), float(v[j]), float(cand[j])


def as_stroke(value, name: str = "alpha0") -> Stroke:
    """A Stroke from a Stroke or a number α0 (the paper's sinusoid)."""
    if isinstance(value, Stroke):
        return value
    return Sinusoid(_alpha0(value, name))

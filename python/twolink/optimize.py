"""Stroke optimisation: the Fourier stroke of best efficiency (or mean speed) at one γ.

The paper explores one family, the sinusoid α(t) = α0/2 (1 + sin t); its conclusion names other
strokes as future work (docs/model.md, "Beyond the paper"). Here the stroke is a Fourier series

    α(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt),

started from the best sinusoid at that γ (and, by default, from the best single-harmonic
strokes m + β (1 + sin kt) with an offset m >= 0) and improved by SciPy's Nelder-Mead over the
Rust limit-cycle evaluation. SciPy is an optional extra (``pip install twolink[optimize]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._validate import TWO_PI, drag_ratio as _check_ratio, integer, positive, tolerances
from .cycle import LimitCycle, limit_cycle
from .strokes import Fourier, Sinusoid, Stroke

#: The figures of merit that can be maximised.
OBJECTIVES = ("efficiency", "speed")

# The coarse scan over α0 that brackets the best sinusoid, and the edges it keeps off (the
# period map degenerates at α0 → 0 and α0 → 2π).
_SCAN_POINTS = 48
_ALPHA0_EDGE = 1e-3
# Initial Nelder-Mead simplex: the step (rad) given to each coordinate, and the smaller step
# of each restart from the best point so far (a fresh simplex undoes a collapsed one).
_SIMPLEX_STEP = 0.15
_RESTART_STEP = 0.03
_MAX_RESTARTS = 4
# Points along m and along β of the scan that seeds a search with one harmonic.
_SEED_GRID = 16
# A restart that improves the objective by less than this (relative) ends the search.
_RESTART_GAIN = 1e-7
# Hinge angles are kept this far inside [0, 2π): the core refuses α < -1e-12, and a stroke
# sampled anywhere must read α >= 0 despite round-off.
_MARGIN = 1e-12


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """The outcome of `optimize_stroke`, as SciPy's results: named fields plus ``nit``,
    ``nfev``, ``success`` and ``message``.

    stroke, cycle: the best stroke found (a `Fourier` with a_1 = 0, the phase fixed) and its
        limit cycle; never worse than the start.
    start_stroke, start_cycle: where the search began (by default the best sinusoid at this γ,
        written as a Fourier series: c0 = α0/2, a = 0, b_1 = α0/2).
    objective: "efficiency" or "speed"; value, start_value: that figure of merit (efficiency
        E = 2 η∥ ŝ² / ⟨P⟩ as a fraction, or mean speed ŝ in L σ) of the result and of the start.
    improvement: value / start_value - 1 (relative, >= 0).
    nit, nfev: Nelder-Mead iterations (all local searches) and limit-cycle evaluations (all,
        including the scans for the best sinusoid and the seeds).
    success: the final local search converged (rather than running out of iterations) and so
        did the cycle.
    starts: (label, value reached) of each local search, "start" first.
    """

    stroke: Fourier
    cycle: LimitCycle
    start_stroke: Fourier
    start_cycle: LimitCycle
    objective: str
    value: float
    start_value: float
    improvement: float
    gamma: float
    drag_ratio: float
    harmonics: int
    nit: int
    nfev: int
    success: bool
    message: str
    starts: tuple
    history: np.ndarray = field(repr=False)

    def __repr__(self) -> str:
        return (f"OptimizeResult(objective={self.objective!r}, value={self.value:.6g}, "
                f"start_value={self.start_value:.6g}, improvement={self.improvement:.4g}, "
                f"stroke={self.stroke!r}, nit={self.nit}, nfev={self.nfev}, success={self.success}, "
                f"message={self.message!r})")


def _figure(cycle: LimitCycle, objective: str) -> float:
    return cycle.efficiency if objective == "efficiency" else cycle.mean_speed


def best_sinusoid(gamma, *, objective: str = "efficiency", drag_ratio: float = 0.5, rtol: float = 1e-8,
                  atol: float = 1e-10, points: int = _SCAN_POINTS) -> tuple[Sinusoid, LimitCycle, int]:
    """The sinusoid α0/2 (1 + sin t) of best efficiency or speed at ``gamma``: a scan of
    ``points`` amplitudes over (0, 2π), then a bounded Brent search between the neighbours of
    the best. Returns (stroke, cycle, number of limit-cycle evaluations)."""
    g, ratio, (r, a), obj = _check(gamma, objective, drag_ratio, rtol, atol)
    n = integer("points", points, lo=3, hi=100_000)
    minimize_scalar = _scipy("minimize_scalar")
    calls = 0

    def figure(alpha0: float) -> tuple[float, LimitCycle]:
        nonlocal calls
        calls += 1
        c = limit_cycle(float(alpha0), g, drag_ratio=ratio, rtol=r, atol=a)
        return (_figure(c, obj) if c.converged else -math.inf), c

    grid = np.linspace(_ALPHA0_EDGE, TWO_PI - _ALPHA0_EDGE, n)
    values = [figure(x) for x in grid]
    i = int(np.argmax([v for v, _ in values]))
    if not math.isfinite(values[i][0]):
        raise RuntimeError(f"no sinusoidal stroke has a converged limit cycle at gamma={g}")
    best = (values[i][0], grid[i], values[i][1])
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]

    def negative(alpha0):
        nonlocal best
        v, c = figure(alpha0)
        if v > best[0]:
            best = (v, float(alpha0), c)
        return -v if math.isfinite(v) else 1.0

    minimize_scalar(negative, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    return Sinusoid(best[1]), best[2], calls


def optimize_stroke(gamma, *, objective: str = "efficiency", harmonics: int = 3, drag_ratio: float = 0.5,
                    rtol: float = 1e-8, atol: float = 1e-10, maxiter: int | None = None,
                    start: Stroke | float | None = None, multistart: bool = True) -> OptimizeResult:
    """The Fourier stroke with ``harmonics`` = K harmonics of best efficiency (or mean speed)
    at buoyancy ratio ``gamma``, never worse than the best sinusoid.

    gamma: γ = m g l / (η⊥ L³ σ), finite and > 0.
    objective: "efficiency" (E = 2 η∥ ŝ²/⟨P⟩, the paper's figure of merit) or "speed" (ŝ).
    harmonics: K in [1, 16].
    drag_ratio: η∥/η⊥ in (0, 1]; rtol, atol: the limit-cycle tolerances.
    maxiter: Nelder-Mead iterations of each local search and of each polishing restart
        (default 400·K + 400). An iteration costs one or two limit cycles of well under a
        millisecond: K = 3 at γ = 0.3 takes about 7 s for efficiency, 30 s for speed (whose
        optimum presses against α = 0 and 2π).
    start: the stroke to start from instead of the best sinusoid: a number α0 (a sinusoid) or a
        `Stroke` with at most K harmonics (shifted in time so that a_1 = 0).
    multistart: also search from the best "offset harmonic" strokes m + β (1 + sin kt),
        k = 1..K (m >= 0 the smallest hinge angle), each found by a coarse scan over (m, β).
        The efficiency has several local maxima over the coefficients (the paper already finds
        three along the sinusoids); at γ = 0.3 the search from the best sinusoid alone ends at
        a local maximum less than half as efficient as the best found with these starts.

    The search is over x = (m, b_1, a_2, b_2, ..., a_K, b_K): a_1 = 0 fixes the phase (a shift
    in time changes neither efficiency nor speed) and c0 is set so that the smallest hinge angle
    is m >= 0, a bound Nelder-Mead keeps exactly (strokes that close the hinge, as the paper's
    do, stay reachable). Strokes whose α reaches 2π and cycles that do not converge are
    penalised, never accepted. The best stroke seen is kept, so the result is never worse than
    its start; the best is polished by restarts with a fresh simplex while they still gain.
    Raises ImportError without SciPy and ValueError/TypeError on bad arguments.
    """
    g, ratio, (r, a), obj = _check(gamma, objective, drag_ratio, rtol, atol)
    k = integer("harmonics", harmonics, lo=1, hi=16)
    iters = 400 * k + 400 if maxiter is None else integer("maxiter", maxiter, lo=1)
    if not isinstance(multistart, (bool, np.bool_)):
        raise TypeError(f"multistart must be True or False, got {type(multistart).__name__}")
    minimize = _scipy("minimize")

    nfev = 0
    if start is None:
        sinusoid, _, nfev = best_sinusoid(g, objective=obj, drag_ratio=ratio, rtol=r, atol=a)
        start_stroke = sinusoid.as_fourier()
    else:
        start_stroke = _as_fourier(start, k)
    start_stroke = _pad(_phase_fixed(start_stroke), k)
    start_cycle = limit_cycle(start_stroke, g, drag_ratio=ratio, rtol=r, atol=a)
    nfev += 1
    if not start_cycle.converged:
        raise ValueError(f"start: the limit cycle of the start stroke did not converge ({start_cycle.message})")
    start_value = _figure(start_cycle, obj)
    if not start_value > 0:
        raise ValueError(f"start: the start stroke's {obj} must be > 0, got {start_value}")

    best = {"value": start_value, "stroke": start_stroke, "cycle": start_cycle, "x": _encode(start_stroke)}
    history = [start_value]
    reached = [0.0]  # the best value of the current local search

    def cost(x):
        nonlocal nfev
        nfev += 1
        stroke, excess = _decode(x, k)
        if stroke is None:
            return 1.0 + excess  # α reaches 2π: worse than any stroke, graded back inside
        c = limit_cycle(stroke, g, drag_ratio=ratio, rtol=r, atol=a)
        if not c.converged:
            return 1.0
        v = _figure(c, obj)
        reached[0] = max(reached[0], v)
        if v > best["value"]:
            best.update(value=v, stroke=stroke, cycle=c, x=np.array(x, dtype=float))
            history.append(v)
        return -v / start_value

    bounds = [(0.0, None)] + [(None, None)] * (2 * k - 1)
    nit = 0

    def local(x0, step):
        nonlocal nit
        reached[0] = 0.0
        res = minimize(cost, x0, method="Nelder-Mead", bounds=bounds,
                       options={"initial_simplex": _simplex(x0, step), "maxiter": iters, "maxfev": 4 * iters,
                                "xatol": 1e-6, "fatol": 1e-9, "adaptive": True})
        nit += res.nit
        return res

    seeds = [("start", best["x"])]
    if multistart:
        for j in range(1, k + 1):
            x, n = _harmonic_seed(j, k, g, obj, ratio, r, a)
            nfev += n
            if x is not None:
                seeds.append((f"harmonic {j}", x))
    starts = []
    for label, x0 in seeds:
        local(x0, _SIMPLEX_STEP)
        starts.append((label, reached[0]))

    # Polish the best with fresh, smaller simplices (a collapsed simplex can stall short).
    res = None
    for _ in range(_MAX_RESTARTS):
        before = best["value"]
        res = local(best["x"], _RESTART_STEP)
        if best["value"] <= before * (1 + _RESTART_GAIN):
            break
    success = bool(res.success)
    message = ("converged" if success else "not converged") + f" ({res.message}); best of {len(starts)} local searches"
    value = best["value"]
    return OptimizeResult(
        stroke=best["stroke"], cycle=best["cycle"], start_stroke=start_stroke, start_cycle=start_cycle,
        objective=obj, value=value, start_value=start_value, improvement=value / start_value - 1.0,
        gamma=g, drag_ratio=ratio, harmonics=k, nit=nit, nfev=nfev, success=success and best["cycle"].converged,
        message=message, starts=tuple(starts), history=np.array(history))


def _harmonic_seed(j: int, k: int, gamma, obj, ratio, rtol, atol) -> tuple[np.ndarray | None, int]:
    """x of the best stroke m + β (1 + sin jt) on a coarse (m, β) grid, and the evaluations."""
    best, n = (-math.inf, None), 0
    for m in np.linspace(0.0, TWO_PI, _SEED_GRID + 1)[:-1]:
        for beta in np.linspace(0.05, math.pi, _SEED_GRID):
            if m + 2 * beta >= TWO_PI - 1e-3:
                continue
            b = np.zeros(k)
            b[j - 1] = beta
            n += 1
            c = limit_cycle(Fourier(m + beta, np.zeros(k), b), gamma, drag_ratio=ratio, rtol=rtol, atol=atol)
            if c.converged and _figure(c, obj) > best[0]:
                best = (_figure(c, obj), (m, beta))
    if best[1] is None:
        return None, n
    x = np.zeros(2 * k)
    x[0] = best[1][0]
    x[1 if j == 1 else 2 * j - 1] = best[1][1]
    return x, n


def _scipy(name: str):
    """scipy.optimize.<name>, or an ImportError that says how to install it."""
    try:
        import scipy.optimize
    except ImportError as e:
        raise ImportError("twolink's stroke optimisation needs SciPy (>= 1.10): "
                          "pip install 'twolink[optimize]' (or pip install scipy)") from e
    return getattr(scipy.optimize, name)


def _check(gamma, objective, drag_ratio, rtol, atol):
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be 'efficiency' or 'speed', got {objective!r}")
    return positive("gamma", gamma), _check_ratio(drag_ratio), tolerances(rtol, atol), objective


def _as_fourier(start, k: int) -> Fourier:
    if isinstance(start, Fourier):
        s = start
    elif isinstance(start, Sinusoid):
        s = start.as_fourier()
    elif isinstance(start, Stroke):
        raise TypeError(f"start must be a number α0, a Sinusoid or a Fourier stroke, got {type(start).__name__}")
    else:
        s = Sinusoid(start).as_fourier()
    if s.harmonics > k:
        raise ValueError(f"start: a stroke with at most harmonics={k} harmonics, got {s.harmonics}")
    return s


def _pad(s: Fourier, k: int) -> Fourier:
    extra = [0.0] * (k - s.harmonics)
    return Fourier(s.c0, [*s.a, *extra], [*s.b, *extra])


def _phase_fixed(s: Fourier) -> Fourier:
    """The same stroke shifted in time, α(t + τ), so that a_1 = 0 (then b_1 > 0); a stroke
    with a_1 = 0 already is returned as it is."""
    if s.harmonics == 0 or s.a[0] == 0.0:
        return s
    tau = math.atan2(-s.a[0], s.b[0])
    a, b = [], []
    for j, (ak, bk) in enumerate(zip(s.a, s.b), start=1):
        c, sn = math.cos(j * tau), math.sin(j * tau)
        a.append(ak * c + bk * sn)
        b.append(bk * c - ak * sn)
    a[0] = 0.0
    return Fourier(s.c0, a, b)


def _oscillation_range(a, b) -> tuple[float, float]:
    """The smallest and largest value of Σ a_k cos kt + b_k sin kt: a fine sampling, then
    Newton on the derivative from the extreme samples."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    kk = np.arange(1, len(a) + 1, dtype=float)
    n = 128 * len(a)
    t = np.arange(n) * (TWO_PI / n)

    def f(t, d=0):
        arg = np.multiply.outer(t, kk)
        c, s = np.cos(arg), np.sin(arg)
        if d == 0:
            return c @ a + s @ b
        if d == 1:
            return (c @ (kk * b) - s @ (kk * a))
        return -(c @ (kk * kk * a) + s @ (kk * kk * b))

    v = f(t)
    ends = np.array([t[np.argmin(v)], t[np.argmax(v)]])
    x = ends.copy()
    h = TWO_PI / n
    for _ in range(30):
        d2 = f(x, 2)
        safe = np.where(d2 != 0.0, d2, 1.0)
        x = np.clip(x - np.where(d2 != 0.0, f(x, 1) / safe, 0.0), ends - h, ends + h)
    refined = f(x)
    return min(v.min(), refined[0]), max(v.max(), refined[1])


def _encode(s: Fourier) -> np.ndarray:
    """x = (m, b_1, a_2, b_2, ..., a_K, b_K) of a stroke with a_1 = 0 (m: its smallest α)."""
    lo, _ = _oscillation_range(s.a, s.b)
    m = max(s.c0 + lo, 0.0)
    rest = [v for pair in zip(s.a[1:], s.b[1:]) for v in pair]
    return np.array([m, s.b[0], *rest], dtype=float)


def _decode(x, k: int) -> tuple[Fourier | None, float]:
    """The stroke of x, or (None, how far α would exceed 2π)."""
    x = np.asarray(x, dtype=float)
    m = max(float(x[0]), 0.0)
    a = np.zeros(k)
    b = np.zeros(k)
    b[0] = x[1]
    a[1:] = x[2::2]
    b[1:] = x[3::2]
    lo, hi = _oscillation_range(a, b)
    c0 = m - lo + _MARGIN
    excess = c0 + hi - (TWO_PI - _MARGIN)
    if excess >= 0:
        return None, excess
    try:
        return Fourier(c0, a, b), 0.0
    except ValueError:  # the core's own range check disagrees at round-off: treat as outside
        return None, 0.0


def _simplex(x0: np.ndarray, step: float) -> np.ndarray:
    """x0 and one vertex a ``step`` along each coordinate (upwards for m >= 0; for the
    amplitude b_1, towards smaller strokes, which stay inside [0, 2π))."""
    n = len(x0)
    s = np.tile(x0, (n + 1, 1))
    for i in range(n):
        d = step
        if i == 1 and x0[1] > 0:
            d = -step
        s[i + 1, i] += d
    return s

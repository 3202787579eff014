"""Stroke optimisation, the gait plot and `twolink optimize` (issue 6)."""

import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

pytest.importorskip("scipy")
from scipy.optimize import minimize_scalar

import twolink
import twolink.optimize as opt
from twolink.optimize import OptimizeResult, best_sinusoid, optimize_stroke
from twolink.plot.gaits import gait

TWO_PI = 2 * math.pi
GAMMA = 0.3


def within_range(stroke, n=20001):
    """α(t) sampled finely over a period lies within [0, 2π)."""
    alpha, _ = stroke(np.linspace(0, TWO_PI, n))
    return bool(alpha.min() >= 0.0 and alpha.max() < TWO_PI)


def scanned_best_sinusoid(gamma):
    """The most efficient sinusoid α0/2 (1 + sin t) at gamma, found independently of the
    optimiser: 60 amplitudes over (0, 2π), then Brent's method between the neighbours."""
    grid = np.linspace(0.02, TWO_PI - 0.02, 60)
    e = [twolink.limit_cycle(a, gamma).efficiency for a in grid]
    i = int(np.argmax(e))
    res = minimize_scalar(lambda a: -twolink.limit_cycle(a, gamma).efficiency,
                          bounds=(grid[max(i - 1, 0)], grid[min(i + 1, 59)]), method="bounded",
                          options={"xatol": 1e-10})
    return res.x, max(-res.fun, e[i])


@pytest.fixture(scope="module")
def result():
    return optimize_stroke(GAMMA, harmonics=2)


@pytest.fixture(scope="module")
def best_sine():
    return scanned_best_sinusoid(GAMMA)


def test_result_beats_its_start_and_keeps_the_bounds(result):
    r = result
    assert isinstance(r, OptimizeResult)
    assert r.objective == "efficiency" and r.harmonics == 2 and r.gamma == GAMMA and r.drag_ratio == 0.5
    assert r.value >= r.start_value > 0
    assert r.improvement == pytest.approx(r.value / r.start_value - 1) and r.improvement >= 0
    assert r.value == r.cycle.efficiency and r.start_value == r.start_cycle.efficiency
    assert r.cycle.converged and r.success, r.message
    assert r.nit > 0 and r.nfev > r.nit
    assert isinstance(r.stroke, twolink.Fourier) and r.stroke.harmonics == 2
    assert r.stroke.a[0] == 0.0  # the phase is fixed
    assert within_range(r.stroke) and within_range(r.start_stroke)
    # The start is the best sinusoid written as a Fourier series.
    s = r.start_stroke
    assert s.a == (0.0, 0.0) and s.b[1] == 0.0 and s.c0 == s.b[0]
    # The optimised cycle is a real one: it balances its energy.
    c = r.cycle
    assert abs(c.work - c.hinge_work) <= 1e-8 * c.work
    assert abs(c.hinge_dx - c.dx) <= 1e-8 and abs(c.hinge_dy - c.dy) <= 1e-8
    again = twolink.limit_cycle(r.stroke, GAMMA)
    assert again.efficiency == r.value
    # Every local search is reported, and the result is the best of them.
    assert r.starts[0][0] == "start" and len(r.starts) == 3
    assert r.value >= max(v for _, v in r.starts) * (1 - 1e-12)
    assert np.all(np.diff(r.history) > 0) and r.history[0] == r.start_value and r.history[-1] == r.value


def test_start_is_the_best_sinusoid(result, best_sine):
    alpha0, e = best_sine
    assert 2 * result.start_stroke.c0 == pytest.approx(alpha0, abs=0.05)
    assert result.start_value == pytest.approx(e, rel=1e-4)


def test_beats_every_sinusoid_at_gamma_0_3(result, best_sine):
    # The sinusoid peaks at E ≈ 0.386 % (α0 ≈ 2.47); the optimised two-harmonic stroke is an
    # offset stroke about α = π, more than twice as efficient (E ≈ 0.861 %).
    _, e = best_sine
    assert result.value > e
    assert result.value > 2 * e  # what is found at γ = 0.3; a regression guard


def test_the_local_search_alone_also_beats_the_sinusoid(best_sine):
    # From the best sinusoid alone (no multistart) Nelder-Mead ends at a local maximum, still
    # above every sinusoid (about 0.447 % with three harmonics).
    r = optimize_stroke(GAMMA, harmonics=3, multistart=False)
    assert len(r.starts) == 1
    assert r.value > best_sine[1] * 1.05
    assert within_range(r.stroke)


def test_never_worse_than_the_start_even_when_stopped_at_once():
    r = optimize_stroke(GAMMA, harmonics=1, maxiter=1, multistart=False, start=2.0)
    assert r.value >= r.start_value
    assert not r.success and "not converged" in r.message
    assert within_range(r.stroke)


def test_out_of_range_strokes_are_never_evaluated_or_returned(monkeypatch):
    seen = []
    real = opt.limit_cycle

    def spy(stroke, *args, **kw):
        seen.append(stroke)
        return real(stroke, *args, **kw)

    monkeypatch.setattr(opt, "limit_cycle", spy)
    # A start near the top of the range: the simplex steps out of [0, 2π) at once.
    start = twolink.Fourier(3.4, [0.0], [2.8])
    r = optimize_stroke(GAMMA, harmonics=2, start=start, maxiter=80, multistart=False)
    assert len(seen) > 50
    for s in seen:
        lo, hi = s.range()
        assert 0.0 <= lo and hi < TWO_PI
    assert within_range(r.stroke) and r.value >= r.start_value
    # The decoder refuses x whose stroke would reach 2π, and says by how much.
    stroke, excess = opt._decode(np.array([0.0, 3.5, 0.0, 0.0]), 2)
    assert stroke is None and excess == pytest.approx(7.0 - TWO_PI, abs=1e-9)


def test_a_given_start_is_shifted_in_time_to_fix_the_phase():
    f = twolink.Fourier(2.0, [0.4, 0.1], [0.9, -0.2])
    r = optimize_stroke(GAMMA, harmonics=3, start=f, maxiter=1, multistart=False)
    s = r.start_stroke
    assert s.harmonics == 3 and s.a[0] == 0.0 and s.b[0] > 0 and s.a[2] == s.b[2] == 0.0
    assert s.c0 == f.c0 and s.b[0] == pytest.approx(math.hypot(0.4, 0.9), rel=1e-14)
    # The same stroke up to the shift, so the same figures of merit.
    assert s.range() == pytest.approx(f.range(), abs=1e-12)
    assert r.start_value == pytest.approx(twolink.limit_cycle(f, GAMMA).efficiency, rel=1e-7)


def test_speed_objective():
    r = optimize_stroke(GAMMA, harmonics=1, objective="speed", maxiter=150)
    assert r.objective == "speed" and r.value == r.cycle.mean_speed
    assert r.value >= r.start_value > 0
    assert within_range(r.stroke)
    s, c, n = best_sinusoid(GAMMA, objective="speed")
    # The start is that sinusoid as a Fourier series: equal up to where Newton stops.
    assert n > 40 and c.mean_speed == pytest.approx(r.start_value, rel=1e-8)
    assert r.start_stroke == s.as_fourier()


def test_other_drag_ratio():
    r = optimize_stroke(1.0, harmonics=1, drag_ratio=0.7, maxiter=100, multistart=False)
    assert r.drag_ratio == 0.7 and r.cycle.drag_ratio == 0.7
    assert r.value >= r.start_value
    assert r.value == pytest.approx(2 * 0.7 * r.cycle.mean_speed ** 2 / r.cycle.mean_power, rel=1e-12)


@pytest.mark.parametrize("kw, err, match", [
    (dict(objective="power"), ValueError, "objective"),
    (dict(harmonics=0), ValueError, "harmonics"),
    (dict(harmonics=2.0), TypeError, "harmonics"),
    (dict(maxiter=0), ValueError, "maxiter"),
    (dict(drag_ratio=1.5), ValueError, "drag_ratio"),
    (dict(rtol=-1), ValueError, "rtol"),
    (dict(start=twolink.Fourier(2.0, [0, 0, 0], [1.0, 0, 0]), harmonics=2), ValueError, "start"),
    (dict(start=7.0), ValueError, "alpha0"),
    (dict(multistart="yes"), TypeError, "multistart"),
])
def test_bad_arguments(kw, err, match):
    with pytest.raises(err, match=match):
        optimize_stroke(GAMMA, **kw)
    with pytest.raises(ValueError, match="gamma"):
        optimize_stroke(-1.0)


def test_without_scipy_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "scipy.optimize", None)
    monkeypatch.setitem(sys.modules, "scipy", None)
    with pytest.raises(ImportError, match=r"twolink\[optimize\]"):
        optimize_stroke(GAMMA, harmonics=1)
    with pytest.raises(ImportError, match="SciPy"):
        best_sinusoid(GAMMA)


# --- the gait plot ---------------------------------------------------------------------------

def test_gait_plot(result):
    from matplotlib.figure import Figure

    fig = gait(result.cycle)
    assert isinstance(fig, Figure)
    panels = [a for a in fig.axes if a.get_label() in ("x'", "y'")]
    assert [a.get_label() for a in panels] == ["x'", "y'"]  # plus their two colour bars
    for a in panels:
        assert a.collections  # the colour map
        loop = max(a.lines, key=lambda line: len(line.get_xdata()))
        assert len(loop.get_xdata()) == 400
        assert a.texts or any(hasattr(c, "arrow_patch") for c in a.get_children())  # the arrows


def test_gait_into_given_axes_and_checks():
    from matplotlib.figure import Figure

    c = twolink.limit_cycle(2.5, GAMMA)
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert gait(c, axes) is fig
    with pytest.raises(TypeError, match="LimitCycle"):
        gait(2.5)
    with pytest.raises(TypeError, match="pair"):
        gait(c, axes[0])


def test_twolink_plot_gait_stays_the_function():
    import twolink.plot.gaits  # noqa: F401

    assert twolink.plot.gait is gait


# --- the command line ------------------------------------------------------------------------

def test_cli_optimize_writes_the_gait(tmp_path):
    out = tmp_path / "gait.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-m", "twolink", "optimize", "--gamma", "0.3", "--harmonics", "2",
                        "--maxiter", "150", "--out", str(out)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "best sinusoid" in p.stdout and "optimised stroke" in p.stdout and "%" in p.stdout
    assert "c0 =" in p.stdout and "ŝ =" in p.stdout
    assert out.stat().st_size > 1000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_optimize_bad_options(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    for args in (["--harmonics", "0"], ["--maxiter", "x"], ["--out", "gait.txt"], ["--harmonics", "17"]):
        p = subprocess.run([sys.executable, "-m", "twolink", "optimize", *args], capture_output=True, text=True,
                           env=env, cwd=tmp_path, timeout=60)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1

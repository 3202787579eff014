"""Directed, constrained stroke optimisation, the design over γ, the gait plot and
`twolink optimize` (issues 6 and 14)."""

import json
import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

pytest.importorskip("scipy")
from scipy.optimize import brentq

import twolink
import twolink.optimize as opt
from twolink.optimize import (DesignResult, OptimizeResult, best_sinusoid, optimize_design, optimize_stroke, score,
                              stroke_limits, trig_extremes, unit_direction)
from twolink.plot.gaits import gait

TWO_PI = 2 * math.pi
GAMMA = 0.3
FAST = dict(rtol=1e-6, atol=1e-8, workers=1)
BOUNDS = dict(alpha_range=(0.2, 3.0), max_rate=1.2)


def directed_efficiency(cycle, d, ratio=0.5):
    """2 η∥ ŝ_d |ŝ_d| / ⟨P⟩ from the cycle's displacement and mean power (docs/model.md), written out
    here rather than taken from the cycle's own efficiency."""
    s_d = (cycle.dx * d[0] + cycle.dy * d[1]) / TWO_PI
    return 2 * ratio * s_d * abs(s_d) / cycle.mean_power


def sampled(stroke, n=200_001):
    t = np.linspace(0, TWO_PI, n)
    return stroke(t)


def rate_peak_by_root_find(stroke):
    """max |α̇| from the zeros of α̈ bracketed on a fine grid (Brent's method), independent of
    the optimiser's polynomial roots."""
    k = np.arange(1, stroke.harmonics + 1)
    a, b = np.array(stroke.a), np.array(stroke.b)

    def d1(t):
        return float(np.sum(k * (b * np.cos(k * t) - a * np.sin(k * t))))

    def d2(t):
        return float(-np.sum(k * k * (a * np.cos(k * t) + b * np.sin(k * t))))

    grid = np.linspace(0, TWO_PI, 4001)
    vals = [d2(t) for t in grid]
    peak = max(abs(d1(t)) for t in grid)
    for t0, t1, v0, v1 in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if v0 == 0.0:
            peak = max(peak, abs(d1(t0)))
        elif v0 * v1 < 0:
            peak = max(peak, abs(d1(brentq(d2, t0, t1, xtol=1e-15))))
    return peak


@pytest.fixture(scope="module")
def up():
    """The best upward two-harmonic gait inside the bounds (few starts, loose tolerance)."""
    return optimize_stroke(GAMMA, harmonics=2, direction="up", starts=2, **BOUNDS, **FAST)


# --- scoring along a direction -----------------------------------------------------------------

def test_direction_names_angles_and_vectors():
    assert unit_direction("up") == (0.0, 1.0) and unit_direction("left") == (-1.0, 0.0)
    assert unit_direction(math.pi / 2) == pytest.approx((0.0, 1.0), abs=1e-15)  # from +x, counter-clockwise
    assert unit_direction((3.0, -4.0)) == pytest.approx((0.6, -0.8))
    assert unit_direction(None) is None
    for bad, err in (("north", ValueError), ((0, 0), ValueError), ((1, 2, 3), ValueError), (True, TypeError),
                     (float("nan"), ValueError), (object(), TypeError)):
        with pytest.raises(err, match="direction"):
            unit_direction(bad)


def test_direction_scoring_sign():
    # α0 = 4 swims down at γ = 0.3 (Δy' < 0), α0 = 2 up; both to +x.
    down, upward = twolink.limit_cycle(4.0, GAMMA), twolink.limit_cycle(2.0, GAMMA)
    assert down.dy < 0 < upward.dy
    for c in (down, upward):
        for d in ("up", "down", "left", "right", 0.7, (1.0, 2.0)):
            u = unit_direction(d)
            assert score(c, "efficiency", d := u) == pytest.approx(directed_efficiency(c, d), rel=1e-12)
            assert score(c, "speed", d) == pytest.approx((c.dx * d[0] + c.dy * d[1]) / TWO_PI, rel=1e-14)
            assert score(c, "speed", (-d[0], -d[1])) == -score(c, "speed", d)
            assert score(c, "efficiency", (-d[0], -d[1])) == pytest.approx(-score(c, "efficiency", d), rel=1e-14)
        # Along its own displacement the directed figures are the paper's.
        own = (c.dx / math.hypot(c.dx, c.dy), c.dy / math.hypot(c.dx, c.dy))
        assert score(c, "efficiency", own) == pytest.approx(c.efficiency, rel=1e-12)
        assert score(c, "speed", own) == pytest.approx(c.mean_speed, rel=1e-12)
        assert score(c, "efficiency", None) == c.efficiency
    assert score(down, "efficiency", (0.0, 1.0)) < 0 < score(upward, "efficiency", (0.0, 1.0))


def test_mirror_stroke_swims_the_mirror_way():
    # Reflecting x → -x swaps the arms' sides: the stroke 2π - α(t) is the mirror image of α(t)
    # (docs/model.md's arms along e(θ ∓ α/2)), so "left" of one scores as "right" of the other.
    f = twolink.Fourier(2.0, [0.0, 0.1], [1.0, 0.2])
    g = twolink.Fourier(TWO_PI - 2.0, [0.0, -0.1], [-1.0, -0.2])
    cf, cg = twolink.limit_cycle(f, GAMMA), twolink.limit_cycle(g, GAMMA)
    assert cg.dx == pytest.approx(-cf.dx, rel=1e-9) and cg.dy == pytest.approx(cf.dy, rel=1e-9)
    assert score(cg, "efficiency", (-1.0, 0.0)) == pytest.approx(score(cf, "efficiency", (1.0, 0.0)), rel=1e-8)


# --- the bounds, exactly -----------------------------------------------------------------------

def test_trig_extremes_contain_every_sample():
    rng = np.random.default_rng(5)
    t = np.linspace(0, TWO_PI, 100_001)
    for _ in range(60):
        k = int(rng.integers(1, 7))
        c0, a, b = rng.normal(), rng.normal(size=k), rng.normal(size=k)
        lo, tlo, hi, thi = trig_extremes(c0, a, b)
        kk = np.arange(1, k + 1)
        v = c0 + np.cos(np.outer(t, kk)) @ a + np.sin(np.outer(t, kk)) @ b
        # Exact extremes bound every sample, and the samples come within h² max|q''|/8 of them.
        gap = (TWO_PI / 100_000) ** 2 * np.sum(kk ** 2 * np.hypot(a, b)) / 8
        assert lo <= v.min() + 1e-13 and hi >= v.max() - 1e-13
        assert v.min() - lo <= gap + 1e-13 and hi - v.max() <= gap + 1e-13
        assert float(c0 + np.cos(tlo * kk) @ a + np.sin(tlo * kk) @ b) == pytest.approx(lo, abs=1e-12)


def test_constraints_are_honoured_exactly(up):
    r = up
    lo, hi = r.alpha_range
    assert (lo, hi) == (0.2, 3.0) and r.max_rate == 1.2
    for s in (r.stroke, r.sinusoid):
        alpha, rate = sampled(s)
        assert alpha.min() >= lo and alpha.max() <= hi and np.abs(rate).max() <= r.max_rate
        # Exactly: the core's range (its own sampling and Newton), the extremes of α from the
        # roots of α̇, and max |α̇| from an independent root find of α̈.
        cmin, cmax = s.range()
        assert lo <= cmin and cmax <= hi
        smin, smax, srate = stroke_limits(s)
        assert lo <= smin and smax <= hi and srate <= r.max_rate
        assert rate_peak_by_root_find(s) <= r.max_rate
        assert rate_peak_by_root_find(s) == pytest.approx(srate, abs=1e-12)
    # The bounds are what limits the optimum: it presses against one of them.
    smin, smax, srate = stroke_limits(r.stroke)
    assert min(smin - lo, hi - smax, r.max_rate - srate) < 1e-6


def test_every_stroke_evaluated_lies_in_the_model(monkeypatch):
    seen = []
    real = opt.limit_cycle

    def spy(stroke, *args, **kw):
        seen.append(stroke)
        return real(stroke, *args, **kw)

    monkeypatch.setattr(opt, "limit_cycle", spy)
    r = optimize_stroke(GAMMA, harmonics=2, direction="up", starts=1, maxiter=15, restarts=0, **FAST)
    assert len(seen) > 50
    for s in seen:
        lo, hi = s.range()
        assert 0.0 <= lo and hi < TWO_PI
    lo, hi = r.alpha_range
    assert 0 < lo < 0.01 and TWO_PI - 0.01 < hi < TWO_PI
    assert lo <= r.stroke.range()[0] and r.stroke.range()[1] <= hi


# --- the upward gait against the upward sinusoid -------------------------------------------------

def test_upward_gait_beats_the_best_upward_sinusoid(up):
    r = up
    assert isinstance(r, OptimizeResult) and r.direction == (0.0, 1.0) and r.harmonics == 2
    assert r.cycle.converged and r.cycle.dy > 0 and r.success, r.message
    assert r.status == 0 and "success" in r.message.lower()
    assert r.value == pytest.approx(directed_efficiency(r.cycle, (0.0, 1.0)), rel=1e-12)
    assert r.sinusoid_value == pytest.approx(directed_efficiency(r.sinusoid_cycle, (0.0, 1.0)), rel=1e-12)
    # An independent scan over the sinusoids c + A sin t inside the same bounds.
    best = -math.inf
    for amp in np.linspace(0.05, 1.19, 12):
        for c in np.linspace(0.2 + amp, 3.0 - amp, 8):
            cyc = twolink.limit_cycle(twolink.Fourier(c, [0.0], [amp]), GAMMA, rtol=1e-6, atol=1e-8)
            best = max(best, directed_efficiency(cyc, (0.0, 1.0)))
    assert r.sinusoid_value >= best * (1 - 1e-6)
    assert r.sinusoid.harmonics == 1 and r.sinusoid.a == (0.0,)
    # The gait beats it: by 17 % at these bounds (a regression guard for the search).
    assert r.value > 1.1 * r.sinusoid_value
    assert r.improvement == pytest.approx(r.value / r.sinusoid_value - 1) and r.ratio > 1.1
    assert r.nfev > r.nit > 0 and [lab for lab, _, _ in r.starts] == ["sinusoid", "harmonic 2"]
    again = twolink.limit_cycle(r.stroke, GAMMA, rtol=1e-6, atol=1e-8)
    assert score(again, "efficiency", (0.0, 1.0)) == r.value
    # The gait is physical, not an artefact of the evaluation the search used: the general RFT
    # solve integrated by Dormand-Prince gives the same figure, and the displacement is the
    # area integral of the curls over the loop (Stokes's theorem).
    rft = twolink.limit_cycle(r.stroke, GAMMA, kinematics="rft", integrator="dopri5", rtol=1e-9, atol=1e-11)
    assert directed_efficiency(rft, (0.0, 1.0)) == pytest.approx(r.value, rel=1e-5)
    assert r.cycle.stokes_displacement() == pytest.approx((r.cycle.dx, r.cycle.dy), abs=1e-6)


def test_speed_and_no_direction():
    r = optimize_stroke(GAMMA, harmonics=1, objective="speed", starts=1, **FAST)
    assert r.direction is None and r.value == r.cycle.mean_speed >= r.sinusoid_value > 0
    s, c, v = best_sinusoid(GAMMA, objective="speed", **FAST)
    assert v == pytest.approx(r.sinusoid_value, rel=1e-9) and c.mean_speed == v and s.harmonics == 1


def test_parallel_evaluation_gives_the_same_result():
    kw = dict(harmonics=2, direction="left", starts=1, maxiter=20, restarts=0, rtol=1e-6, atol=1e-8)
    one, two = optimize_stroke(GAMMA, workers=1, **kw), optimize_stroke(GAMMA, workers=2, progress=True, **kw)
    assert two.value == one.value and two.stroke == one.stroke
    assert one.cycle.dx < 0  # it swims to the left


def test_a_given_start_is_searched_first():
    f = twolink.Fourier(2.0, [0.4, 0.1], [0.9, -0.2])
    r = optimize_stroke(GAMMA, harmonics=2, start=f, starts=1, maxiter=3, restarts=0, **FAST)
    assert [lab for lab, _, _ in r.starts] == ["start"]
    assert r.value >= r.sinusoid_value  # never worse than the sinusoid, whatever the start
    with pytest.raises(ValueError, match="start"):
        optimize_stroke(GAMMA, harmonics=2, start=f, alpha_range=(0.2, 2.0), **FAST)


# --- arguments --------------------------------------------------------------------------------

def test_isotropic_drag_is_refused_since_nothing_swims():
    # The model: at drag_ratio = 1, b(α) = a(α) + r'(α) vanishes, so Δx' = Δy' = 0 (Eq. 5) ...
    alpha = np.linspace(0.01, 6.2, 50)
    assert np.abs(twolink._core.coefficients(alpha, 1.0, "closed_form")["b"]).max() < 1e-15
    # ... and the general RFT solve agrees for a stroke that swims at the paper's ratio.
    f = twolink.Fourier(2.0, [0.0, 0.1], [1.0, 0.2])
    c = twolink.limit_cycle(f, GAMMA, drag_ratio=1.0, kinematics="rft")
    assert c.converged and abs(c.dx) + abs(c.dy) < 1e-10 < twolink.limit_cycle(f, GAMMA).dy
    with pytest.raises(ValueError, match="drag_ratio"):
        optimize_stroke(GAMMA, drag_ratio=1)
    with pytest.raises(ValueError, match="drag_ratio"):
        optimize_design([0.3], drag_ratio=1.0)


@pytest.mark.parametrize("kw, err, match", [
    (dict(objective="power"), ValueError, "objective"),
    (dict(harmonics=0), ValueError, "harmonics"),
    (dict(harmonics=2.0), TypeError, "harmonics"),
    (dict(maxiter=0), ValueError, "maxiter"),
    (dict(starts=0), ValueError, "starts"),
    (dict(drag_ratio=1.5), ValueError, "drag_ratio"),
    (dict(rtol=-1), ValueError, "rtol"),
    (dict(direction="sideways"), ValueError, "direction"),
    (dict(alpha_range=(3.0, 1.0)), ValueError, "alpha_range"),
    (dict(alpha_range=(0.0, 7.0)), ValueError, "alpha_range"),
    (dict(alpha_range=3.0), TypeError, "alpha_range"),
    (dict(max_rate=0.0), ValueError, "max_rate"),
    (dict(max_rate=1e-9), ValueError, r"max_rate must be .* >= 0.0001"),  # no stroke swings that little
    (dict(fd_step=0.1), ValueError, "fd_step"),
    # A step of round-off size made the gradient noise (5e-324 was accepted).
    (dict(fd_step=5e-324), ValueError, r"fd_step must be a finite real number in \[1e-08, 0.0005\], got 5e-324"),
    (dict(fd_step=1e-9), ValueError, r"fd_step must be .*, got 1e-09"),
    (dict(start=twolink.Fourier(2.0, [0, 0, 0], [1.0, 0, 0]), harmonics=2), ValueError, "start"),
    (dict(start=7.0), ValueError, r"start must be a Sinusoid, a Fourier stroke or a number α0 in \[1e-4, 2π\), got 7"),
    (dict(start=[]), TypeError, "start must be"),
])
def test_bad_arguments(kw, err, match):
    with pytest.raises(err, match=match):
        optimize_stroke(GAMMA, **kw)
    with pytest.raises(ValueError, match="gamma"):
        optimize_stroke(-1.0)


@pytest.fixture(scope="module")
def sbt():
    return twolink.Hydrodynamics(100, "sbt", cache=False, progress=False)


@pytest.fixture(scope="module")
def up_sbt(sbt):
    """The best upward two-harmonic gait under slender-body theory at L/R = 100."""
    return optimize_stroke(GAMMA, harmonics=2, direction="up", starts=2, hydrodynamics=sbt, **BOUNDS, **FAST)


def test_upward_gait_under_slender_body_theory_beats_its_sinusoid(up_sbt, sbt):
    r = up_sbt
    assert r.hydrodynamics is sbt and r.drag_ratio == sbt.drag_ratio and r.success, r.message
    assert r.cycle.kinematics == sbt.kinematics and r.sinusoid_cycle.kinematics == sbt.kinematics
    assert r.cycle.hydrodynamics_valid and r.sinusoid_cycle.hydrodynamics_valid
    # An independent scan of the sinusoids c + A sin t inside the bounds, under the same model.
    best = -math.inf
    for amp in np.linspace(0.1, 1.19, 6):
        for c in np.linspace(0.2 + amp, 3.0 - amp, 5):
            cyc = twolink.limit_cycle(twolink.Fourier(c, [0.0], [amp]), GAMMA, rtol=1e-6, atol=1e-8, hydrodynamics=sbt)
            best = max(best, score(cyc, "efficiency", (0.0, 1.0)))
    assert r.sinusoid_value >= best * (1 - 1e-6)
    assert r.value > 1.1 * r.sinusoid_value  # 18 % at these bounds (a regression guard)
    # The figure is the model's, not the search's evaluation: Dormand-Prince at a tight
    # tolerance under the same table, and the area integral of the table's curls (Stokes).
    tight = twolink.limit_cycle(r.stroke, GAMMA, integrator="dopri5", rtol=1e-10, atol=1e-12, hydrodynamics=sbt)
    assert score(tight, "efficiency", (0.0, 1.0)) == pytest.approx(r.value, rel=1e-4)
    assert r.cycle.stokes_displacement() == pytest.approx((r.cycle.dx, r.cycle.dy), abs=1e-6)
    # Interactions change the answer: RFT's value of the same stroke differs by far more.
    rft = twolink.limit_cycle(r.stroke, GAMMA, rtol=1e-6, atol=1e-8)
    assert abs(score(rft, "efficiency", (0.0, 1.0)) / r.value - 1) > 0.05


def test_hydrodynamics_keeps_strokes_in_its_valid_range(sbt):
    lo, hi = sbt.valid_alpha
    assert opt._cycle_options(None, 0.5) == ({"drag_ratio": 0.5}, 0.5, None)
    assert opt._cycle_options(sbt, 0.5) == ({"hydrodynamics": sbt}, sbt.drag_ratio, sbt)
    with pytest.raises(TypeError, match="drag_ratio"):
        optimize_stroke(GAMMA, harmonics=1, hydrodynamics=sbt, drag_ratio=0.4)
    with pytest.raises(ValueError, match="alpha_range.*valid"):
        optimize_stroke(GAMMA, harmonics=1, hydrodynamics=sbt, alpha_range=(0.05, 3.0))
    with pytest.raises(TypeError, match="hydrodynamics"):
        optimize_stroke(GAMMA, harmonics=1, hydrodynamics=object())
    p = opt._setup(GAMMA, "efficiency", None, 2, None, None, 0.5, 1e-6, 1e-8, sbt, 1, None)
    try:
        assert (p.lo, p.hi) == (lo + 1e-3, hi - 1e-3) and p.domain == (lo, hi)
        # A step out of the valid range is scored at the nearest stroke inside it, never evaluated there.
        x = np.array([0.5, 0.49, 0.0, 0.0])
        v = p.value(x)
        assert math.isfinite(v) and p.best is None
    finally:
        p.close()


def test_save_load_round_trip_under_hydrodynamics(up_sbt, tmp_path):
    path = up_sbt.save(tmp_path / "gait.json")
    stored = json.loads(path.read_text())["result"]["hydrodynamics"]
    assert stored == {"model": "sbt", "aspect_ratio": 100.0}
    back = OptimizeResult.load(path)
    assert back.hydrodynamics == up_sbt.hydrodynamics and back.drag_ratio == up_sbt.drag_ratio
    assert back.value == up_sbt.value and back.cycle.dy == up_sbt.cycle.dy
    assert back.cycle.kinematics == up_sbt.hydrodynamics.kinematics
    # The model is part of what is checked: the same stroke under another model does not load.
    body = json.loads(path.read_text())
    body["result"]["hydrodynamics"]["model"] = "rft"
    body["sha256"] = opt._digest(body["result"])
    (tmp_path / "other.json").write_text(json.dumps(body))
    with pytest.raises(ValueError, match="other.json"):
        OptimizeResult.load(tmp_path / "other.json")
    body["result"]["hydrodynamics"] = {"model": "nonsense", "aspect_ratio": 100.0}
    body["sha256"] = opt._digest(body["result"])
    (tmp_path / "bad.json").write_text(json.dumps(body))
    with pytest.raises(ValueError, match="bad.json"):
        OptimizeResult.load(tmp_path / "bad.json")
    # The result's metadata are checked, not coerced ("no" was True, 1.9 iterations 1).
    for key, value in (("success", "no"), ("nit", 1.9), ("status", 10**400), ("message", 3)):
        body = json.loads(path.read_text())
        body["result"][key] = value
        body["sha256"] = opt._digest(body["result"])
        (tmp_path / "meta.json").write_text(json.dumps(body))
        with pytest.raises(ValueError, match="meta.json' is not a valid twolink gait file"):
            OptimizeResult.load(tmp_path / "meta.json")
    # A stored hinge range outside the model's valid α range is not one optimize_stroke imposes.
    body = json.loads(path.read_text())
    body["result"]["alpha_range"] = [0.001, 6.2]
    body["sha256"] = opt._digest(body["result"])
    (tmp_path / "range.json").write_text(json.dumps(body))
    with pytest.raises(ValueError, match=r"range.json' is not a valid twolink gait file \(alpha_range"):
        OptimizeResult.load(tmp_path / "range.json")


def test_gait_plot_under_hydrodynamics_shows_the_tables_curls(up_sbt, sbt):
    fig = gait(up_sbt, resolution=20)
    ax = next(a for a in fig.axes if a.get_label() == "x'")
    cx = np.asarray(ax.collections[0].get_array()).reshape(20, 20)
    a = np.linspace(*ax.get_xlim(), 20)
    t = np.linspace(*ax.get_ylim(), 20)
    A, T = np.meshgrid(a, t)
    want = np.cos(T) * twolink.hydrodynamics.coefficients(A, 100.0)["b"]
    np.testing.assert_allclose(cx, want, rtol=1e-12, atol=1e-15)
    assert "SBT at L/R = 100" in fig._suptitle.get_text()


def test_design_under_hydrodynamics_saves_and_loads(sbt, tmp_path):
    d = optimize_design([0.2, 0.4], harmonics=1, starts=1, maxiter=10, polish=False, hydrodynamics=sbt, **FAST)
    assert all(r.hydrodynamics is sbt for r in d.results) and d.best.cycle.hydrodynamics_valid
    back = DesignResult.load(d.save(tmp_path / "design.json"))
    assert back.best.hydrodynamics == sbt and list(back.values) == list(d.values)


def test_without_scipy_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "scipy.optimize", None)
    monkeypatch.setitem(sys.modules, "scipy", None)
    with pytest.raises(ImportError, match=r"twolink\[optimize\]"):
        optimize_stroke(GAMMA, harmonics=1)


# --- files ------------------------------------------------------------------------------------

def test_save_load_round_trip(up, tmp_path):
    path = up.save(tmp_path / "gait.json")
    assert [p.name for p in tmp_path.iterdir()] == ["gait.json"]  # no temporary left behind
    back = OptimizeResult.load(path)
    for name in ("value", "sinusoid_value", "objective", "direction", "gamma", "drag_ratio", "harmonics",
                 "alpha_range", "max_rate", "rtol", "atol", "status", "message", "success", "nit", "nfev",
                 "starts", "improvement"):
        assert getattr(back, name) == getattr(up, name), name
    assert back.stroke == up.stroke and back.sinusoid == up.sinusoid
    assert back.cycle.dy == up.cycle.dy and back.sinusoid_cycle.theta0 == up.sinusoid_cycle.theta0


def test_saving_to_an_odd_path_names_the_path(up, tmp_path):
    # Was IsADirectoryError for a directory, and raw OS errors for '' or a path below a file.
    (tmp_path / "afile").write_text("")
    for bad, says in ((tmp_path, "which is a directory"), ("", "got ''"), (tmp_path / "afile" / "x.json", "is a file"),
                      (tmp_path / "none" / "x.json", "does not exist")):
        with pytest.raises(ValueError, match=f"^path.*{says}"):
            up.save(bad)


def test_damaged_or_foreign_files_are_refused(up, tmp_path):
    good = up.save(tmp_path / "good.json").read_text()
    body = json.loads(good)

    def write(name, text):
        p = tmp_path / name
        p.write_text(text)
        return p

    cases = {
        "truncated.json": (good[: len(good) // 2], "not a twolink gait file"),
        "foreign.json": (json.dumps({"format": "something else"}), "not a twolink gait file"),
        "version.json": (json.dumps({**body, "version": 99}), "version"),
        "flipped.json": (good.replace(repr(up.value), repr(up.value * 1.01), 1), "damaged"),
    }
    # A file with a matching checksum whose stored value its stroke does not reproduce.
    forged = json.loads(good)
    forged["result"]["value"] *= 1.5
    forged["sha256"] = opt._digest(forged["result"])
    cases["forged.json"] = (json.dumps(forged), "not reproduced")
    # One whose stroke leaves the stored bounds.
    wide = json.loads(good)
    wide["result"]["alpha_range"] = [0.5, 3.0]
    wide["sha256"] = opt._digest(wide["result"])
    cases["bounds.json"] = (json.dumps(wide), "leaves the stored bounds")
    for name, (text, match) in cases.items():
        with pytest.raises(ValueError, match=match):
            OptimizeResult.load(write(name, text))
    with pytest.raises(ValueError, match="directory"):
        up.save(tmp_path / "missing" / "gait.json")


# --- the design over γ --------------------------------------------------------------------------

def test_design_over_gamma():
    grid = [0.2, 0.3, 0.5]
    d = optimize_design(grid, harmonics=1, direction="up", starts=1, **FAST)
    assert isinstance(d, DesignResult) and list(d.gammas) == grid and len(d.results) == 3
    assert np.all(d.values >= d.sinusoid_values * (1 - 1e-12))
    i = int(np.argmax(d.values))
    assert d.polished and grid[max(i - 1, 0)] <= d.gamma <= grid[min(i + 1, 2)]
    assert d.value >= d.values.max() and d.best.gamma == d.gamma
    # The best of the curve is where the efficiency peaks: γ below 0.3 here (upward, K = 1).
    assert d.values[0] > d.values[1] > d.values[2]
    with pytest.raises(ValueError, match="increasing"):
        optimize_design([0.3, 0.2])


def test_design_save_load(tmp_path):
    d = optimize_design([0.2, 0.4], harmonics=1, direction="up", starts=1, polish=False, **FAST)
    back = DesignResult.load(d.save(tmp_path / "design.json"))
    assert list(back.gammas) == list(d.gammas) and list(back.values) == list(d.values)
    assert back.stroke == d.stroke and back.gamma == d.gamma and back.polished is False
    # A stroke file is not a design file, nor the other way round.
    d.best.save(tmp_path / "stroke.json")
    with pytest.raises(ValueError, match="design"):
        DesignResult.load(tmp_path / "stroke.json")
    with pytest.raises(ValueError, match="stroke"):
        OptimizeResult.load(tmp_path / "design.json")


# --- the gait plot ----------------------------------------------------------------------------

def test_gait_plot_of_a_result(up):
    from matplotlib.figure import Figure

    fig = gait(up)
    assert isinstance(fig, Figure)
    panels = [a for a in fig.axes if a.get_label() in ("x'", "y'", "path")]
    assert [a.get_label() for a in panels] == ["x'", "y'", "path"]
    for a in panels[:2]:
        assert a.collections  # the colour map
        loop = max(a.lines, key=lambda line: len(line.get_xdata()))
        assert len(loop.get_xdata()) == 400
    path = panels[2]
    assert len(path.lines) >= 2 and path.get_legend() is not None
    ends = [line.get_ydata()[-1] for line in path.lines[:2]]
    assert ends[0] == pytest.approx(3 * up.cycle.dy + 0, abs=0.05)  # three periods upward
    assert "×" in fig._suptitle.get_text()


def test_gait_of_a_cycle_and_checks():
    from matplotlib.figure import Figure

    c = twolink.limit_cycle(2.5, GAMMA)
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert gait(c, axes) is fig
    with pytest.raises(TypeError, match="LimitCycle"):
        gait(2.5)
    with pytest.raises(TypeError, match="pair"):
        gait(c, axes[0])
    assert twolink.plot.gait is gait


# --- the command line -------------------------------------------------------------------------

def _cli(args, cwd, timeout=120):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "twolink", "optimize", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


def test_cli_optimize_up_within_bounds(tmp_path):
    out, saved = tmp_path / "gait.png", tmp_path / "gait.json"
    p = _cli(["--gamma", "0.3", "--harmonics", "2", "--direction", "up", "--alpha-range", "0.2:3", "--max-rate", "1.2",
              "--starts", "1", "--rtol", "1e-6", "--atol", "1e-8", "--threads", "1", "--no-progress",
              "--out", str(out), "--save", str(saved)], tmp_path)
    assert p.returncode == 0, p.stderr
    assert "best sinusoid" in p.stdout and "optimised stroke" in p.stdout and "%" in p.stdout
    assert "along (0, 1)" in p.stdout and "× the sinusoid" in p.stdout and "SLSQP status" in p.stdout
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = OptimizeResult.load(saved)
    assert r.direction == (0.0, 1.0) and r.alpha_range == (0.2, 3.0) and r.max_rate == 1.2


def test_cli_optimize_bad_options(tmp_path):
    for args in (["--harmonics", "0"], ["--maxiter", "x"], ["--out", "gait.txt"], ["--harmonics", "17"],
                 ["--direction", "sideways"], ["--direction", "0,0"], ["--alpha-range", "3:1"],
                 ["--alpha-range", "0:7"], ["--max-rate", "-1"], ["--drag-ratio", "1"],
                 ["--out", "afile/gait.png"], ["--save", "gait.npz"]):
        # The CLI makes a missing output directory (as every subcommand does) but refuses a
        # path under a file, before any work.
        (tmp_path / "afile").write_text("")
        p = _cli(args, tmp_path, timeout=60)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1, (args, p.stderr)


@pytest.mark.parametrize("grid", [[1e-6, 1e3], [1e-6, 1e-5]])
def test_design_polish_keeps_every_gamma_in_the_grid(grid, monkeypatch):
    """The polish's finite differences and its final point in log γ stop at the grid's ends (and so
    inside the model's [1e-6, 1e3]): they once stepped to γ = 1000.2 and 1.00022e-05."""
    seen = []
    real_cycle = opt._Problem.cycle

    def recording(self, stroke, gamma):
        seen.append(gamma)
        return real_cycle(self, stroke, gamma)

    monkeypatch.setattr(opt._Problem, "cycle", recording)
    d = optimize_design(grid, harmonics=1, starts=1, maxiter=3)
    assert d.polished and grid[0] <= d.gamma <= grid[-1]
    assert seen and grid[0] <= min(seen) and max(seen) <= grid[-1]


def test_design_grid_out_of_the_model_is_refused_up_front():
    with pytest.raises(ValueError, match=r"gammas must be .* in \[1e-06, 1000\], got 2000 at index 1"):
        optimize_design([0.3, 2000.0])
    with pytest.raises(ValueError, match="gammas must be a non-empty"):
        optimize_design([])

"""Hydrodynamic interactions (twolink.hydrodynamics): the resistance matrix against physics
(reciprocity, symmetry, Tirado & García de la Torre's cylinders), the RFT models against the
closed forms by an independent path, and the tables inside limit cycles and maps."""

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import twolink
from _files import resave
from twolink import _core
from twolink import hydrodynamics as hd
from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))


@pytest.fixture(autouse=True, scope="module")
def _cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("TWOLINK_CACHE_DIR", str(tmp_path_factory.mktemp("hydro-cache")))
    yield
    mp.undo()


def _slender_ratio(aspect):
    ln = math.log(aspect)
    return (2 * math.pi / (ln - 0.5)) / (4 * math.pi / (ln + 0.5))


# Tirado & García de la Torre, J. Chem. Phys. 71, 2581 (1979); 73, 1986 (1980): end corrections
# by 1/p for a cylinder of length l, radius a, p = l/(2a) (shared/data/cylinder_drag.json).
_TR = [0.50, 0.46, 0.42, 0.38, 0.33, 0.30, 0.25, 0.20, 0.17, 0.10, 0.06, 0.02, 0.00]
_GPERP = [0.99, 0.97, 0.96, 0.94, 0.92, 0.91, 0.90, 0.88, 0.87, 0.86, 0.85, 0.84, 0.84]
_GPAR = [0.25, 0.21, 0.18, 0.14, 0.10, 0.07, 0.03, -0.02, -0.05, -0.11, -0.15, -0.18, -0.20]
_RT = [0.50, 0.45, 0.40, 0.35, 0.30, 0.25, 0.20, 0.15, 0.10, 0.05, 0.00]
_DPERP = [-0.216, -0.260, -0.303, -0.348, -0.392, -0.436, -0.481, -0.526, -0.571, -0.616, -0.662]


@pytest.mark.parametrize("aspect", [20.0, 40.0, 100.0])
def test_straight_rod_is_a_cylinder_of_tirado_and_garcia_de_la_torre(aspect):
    # α = π: one rod of length l = 2L, radius R, p = l/(2R) = L/R, lying along x (μ = 1).
    R = hd.resistance(math.pi, aspect, "sbt")
    x = 1.0 / aspect
    gp = np.interp(x, _TR[::-1], _GPERP[::-1])
    ga = np.interp(x, _TR[::-1], _GPAR[::-1])
    dp = np.interp(x, _RT[::-1], _DPERP[::-1])
    lnp, l = math.log(aspect), 2.0
    across = 4 * math.pi * l / (lnp + gp)
    along = 2 * math.pi * l / (lnp + ga)
    rotation = math.pi * l ** 3 / (3 * (lnp + dp))
    assert R[1, 1] == pytest.approx(across, rel=0.03)
    assert R[0, 0] == pytest.approx(along, rel=0.03)
    assert R[2, 2] == pytest.approx(rotation, rel=0.03)


def test_resistance_is_reciprocal_positive_and_mirror_symmetric():
    alpha = np.array([[0.9, 2.0], [3.5, 5.0]])
    R = hd.resistance(alpha, 30.0, "sbt")
    assert R.shape == (2, 2, 4, 4)
    for m in R.reshape(-1, 4, 4):
        assert np.max(np.abs(m - m.T)) < 1e-9 * np.max(np.abs(m))  # mirror-reduced solve: Galerkin-like
        assert np.linalg.eigvalsh(0.5 * (m + m.T)).min() > 0
        # Mirror about the medial line: (ẋ, θ̇) do not couple with (ẏ, α̇).
        assert np.max(np.abs(m[np.ix_([0, 2], [1, 3])])) < 1e-12 * np.max(np.abs(m))
    # At θ ≠ 0 (the full, unreduced solve) reciprocity holds to the discretisation error, and
    # turning the body turns ℛ.
    th = 0.6
    full = hd.resistance(2.0, 30.0, "sbt", theta=th)
    c, s = math.cos(th), math.sin(th)
    P = np.eye(4)
    P[:2, :2] = [[c, -s], [s, c]]
    assert np.max(np.abs(full - full.T)) < 1e-5 * np.max(np.abs(full))
    assert np.allclose(full, P @ R[0, 1] @ P.T, rtol=0, atol=1e-6 * np.max(np.abs(full)))


def test_reflection_two_pi_minus_alpha():
    # α → 2π - α is the mirror image turned by π: ℛ(2π - α) = T ℛ(α) T, T = diag(1, -1, -1, -1),
    # so a, c, D are unchanged and r changes sign.
    T = np.diag([1.0, -1.0, -1.0, -1.0])
    for al in (0.9, 2.2):
        R1, R2 = hd.resistance(np.array([al, 2 * math.pi - al]), 20.0, "sbt")
        assert np.allclose(R2, T @ R1 @ T, rtol=0, atol=1e-10 * np.abs(R1).max())
    c = hd.coefficients(np.array([1.0, 2 * math.pi - 1.0]), 20.0)
    assert c["a"][0] == pytest.approx(c["a"][1], rel=1e-12)
    assert c["c"][0] == pytest.approx(c["c"][1], rel=1e-12)
    assert c["D"][0] == pytest.approx(c["D"][1], rel=1e-12)
    assert c["r"][0] == pytest.approx(-c["r"][1], rel=1e-12)


@pytest.mark.parametrize("model,aspect", [("paper", 30.0), ("rft", 30.0), ("rft", 500.0)])
def test_rft_models_reduce_to_the_closed_forms(model, aspect):
    # ℛ of RFT reduced by the tables (their Chebyshev series in α over [0, π], evaluated here by
    # numpy) against the core's closed forms (paper Eq. 3-4 generalised), a different path.
    from numpy.polynomial import chebyshev as cheb

    ratio = 0.5 if model == "paper" else _slender_ratio(aspect)
    alpha = np.linspace(0.01, 2 * math.pi - 0.01, 97)
    _, (sa, sr, sk, sd), _ = _core.hydro_table_parts(aspect, model)
    half = np.where(alpha > math.pi, 2 * math.pi - alpha, alpha)
    flip = np.where(alpha > math.pi, -1.0, 1.0)
    x = (2 * half - math.pi) / math.pi
    series = {"a": cheb.chebval(x, sa), "r": flip * cheb.chebval(x, sr),
              "dr": cheb.chebval(x, cheb.chebder(sr)) * 2 / math.pi, "k": cheb.chebval(x, sk)}
    series["b"] = series["a"] + series["dr"]
    ref = _core.coefficients(alpha, ratio, "closed_form")
    for k in ("a", "r", "dr", "b", "k"):
        assert np.allclose(series[k], ref[k], rtol=1e-11, atol=1e-11), k
    # D against the power of the hinge motion at zero force and torque, from `velocities`.
    v = _core.velocities(alpha, alpha / 2, np.ones_like(alpha), 1.0, ratio, "closed_form")
    assert np.allclose(cheb.chebval(x, sd), v["power"], rtol=1e-11)
    # What cycles use is the closed forms themselves: the series' r'(0) is ~1e-12 where b = a +
    # r' vanishes, which put a cycle at α0 = 0.003 1.4 × its tolerance off in Δx' (an
    # independent check).
    tiny = np.array([0.0, 1e-6, 1e-3, 0.03])
    c, ref = hd.coefficients(tiny, aspect, model), _core.coefficients(tiny, ratio, "closed_form")
    for k, ours in (("a", "a"), ("r", "r"), ("dr", "dr"), ("b", "b"), ("k", "c")):
        assert np.allclose(c[ours], ref[k], rtol=4e-16, atol=0), k
    assert c["valid"].all()


def test_a_small_stroke_under_rft_tables_is_the_drag_ratio_path():
    h = Hydrodynamics(20.0, "rft")
    for alpha0, gamma in ((0.003, 1.0), (0.01, 0.3)):
        c = twolink.limit_cycle(alpha0, gamma, hydrodynamics=h, rtol=1e-12, atol=1e-300)
        ref = twolink.limit_cycle(alpha0, gamma, drag_ratio=h.drag_ratio, rtol=1e-12, atol=1e-300)
        assert c.converged and ref.converged
        for name in ("dx", "dy", "efficiency"):  # 6.4e-9 and 1.3e-8 apart at α0 = 0.003 before
            assert getattr(c, name) == pytest.approx(getattr(ref, name), rel=1e-11), name


def test_interactions_lower_the_rotation_mobility_and_tend_to_rft():
    # The measurements: c 15-40 % below RFT (slender-body coefficients) at α >= 1,
    # a larger at small α; the difference shrinks as the links get slender.
    alpha = np.array([1.0, 2.0, 3.0])
    for aspect in (20.0, 100.0):
        s, r = hd.coefficients(alpha, aspect, "sbt"), hd.coefficients(alpha, aspect, "rft")
        lower = 1 - s["c"] / r["c"]
        assert np.all((lower > 0.1) & (lower < 0.45))
        assert s["a"][0] > 1.1 * r["a"][0]
    # Beyond the tables: the rotation resistance ℛ_θθ (and the opening one) against RFT's.
    gaps = []
    for aspect in (20.0, 1e3, 1e6):  # 1e6: the largest "sbt" accepts
        s, r = hd.resistance(alpha, aspect, "sbt", level=0), hd.resistance(alpha, aspect, "rft")
        gaps.append(np.max(np.abs(s[:, 2, 2] / r[:, 2, 2] - 1)))
    assert gaps[0] > gaps[1] > gaps[2]


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="aspect_ratio"):
        Hydrodynamics(4.0)
    with pytest.raises(ValueError, match="aspect_ratio"):
        hd.resistance(1.0, math.nan)
    with pytest.raises(ValueError, match="model"):
        Hydrodynamics(20.0, "stokes")
    with pytest.raises(ValueError, match=r"aspect_ratio must be in \[10, 1e6\] for model 'sbt'"):
        Hydrodynamics(1e7, "sbt")
    # Below L/R = 10 slender-body theory's valid range shrinks to nothing (at 6): its tables
    # were NaN there, and just above 6 absurd (D(0) ~ 1e169) with "converged" cycles.
    for aspect in (5.0, 6.0, 6.0005, 9.99):
        with pytest.raises(ValueError, match=r"aspect_ratio must be in \[10, 1e6\]"):
            Hydrodynamics(aspect, "sbt")
        with pytest.raises(ValueError, match="aspect_ratio"):
            hd.coefficients(1.0, aspect, "sbt")
        with pytest.raises(ValueError, match="aspect_ratio"):
            _core.hydro_info(aspect, "sbt")
        assert Hydrodynamics(aspect, "rft").valid_alpha == (0.0, 2 * math.pi)
    ten = hd.coefficients(np.linspace(0.0, 2 * math.pi, 2001), 10.0, "sbt")
    assert all(np.isfinite(ten[k]).all() for k in ("a", "r", "dr", "b", "c", "D"))
    # Model names are strings (TypeError otherwise), alpha real numbers (as everywhere else).
    for model in (1, None, np.array("sbt")):
        with pytest.raises(TypeError, match="model must be one of 'sbt', 'rft', 'paper'"):
            Hydrodynamics(20.0, model)
    for alpha in ("1", ["1.0"], None, np.array([1 + 5j]), np.array([True]), [1.0, None]):
        with pytest.raises(TypeError, match="alpha"):
            hd.coefficients(alpha, 20.0, "rft")
        with pytest.raises(TypeError, match="alpha"):
            hd.resistance(alpha, 20.0, "rft")
    with pytest.raises(ValueError, match="alpha"):
        hd.coefficients(10**400, 20.0, "rft")
    h = Hydrodynamics(100.0)
    with pytest.raises(TypeError, match="stroke must be a twolink.Sinusoid or twolink.Fourier, got float"):
        h.outside(2.4)
    for alpha in (None, "1"):
        with pytest.raises(TypeError, match="alpha must be"):
            h.valid(alpha)
    with pytest.raises(TypeError, match="progress must be a bool"):
        Hydrodynamics(100.0, progress="no")
    with pytest.raises(TypeError, match="aspect_ratio must be .* got np.timedelta64"):
        Hydrodynamics(np.timedelta64(100), "rft")
    with pytest.raises(TypeError, match=r"level must be an integer in \[0, 6\], got 3.0 \(float\)"):
        hd.resistance(1.0, 20.0, level=3.0)
    with pytest.warns(HydrodynamicsWarning, match="alpha outside"):  # the tubes overlap there
        hd.resistance(1e-3, 100.0, "sbt", level=0)
    with pytest.raises(ValueError, match="radius: length/radius must be finite"):
        twolink.physical(mu=1, length=1e300, radius=1e-300, mass=1, g=1, offset=1, frequency=1)
    assert Hydrodynamics(1e7, "rft").drag_ratio == pytest.approx(_slender_ratio(1e7))
    with pytest.raises(ValueError, match="alpha"):
        hd.resistance(0.0, 20.0)
    with pytest.raises(ValueError, match="alpha"):
        hd.coefficients([1.0, 7.0], 20.0)
    with pytest.raises(TypeError, match="alpha"):
        hd.coefficients(True, 20.0)
    with pytest.raises(ValueError, match="level"):
        hd.resistance(1.0, 20.0, level=9)
    with pytest.raises(TypeError, match="drag_ratio"):
        twolink.limit_cycle(1.0, 0.5, drag_ratio=0.7, hydrodynamics=Hydrodynamics(20.0, "rft"))
    with pytest.raises(TypeError, match="hydrodynamics"):
        twolink.limit_cycle(1.0, 0.5, hydrodynamics=3)


def test_rft_hydrodynamics_is_the_drag_ratio_path():
    h = Hydrodynamics(50.0, "rft")
    assert h.drag_ratio == pytest.approx(_slender_ratio(50.0), rel=1e-14)
    for a0, g in ((1.0, 0.2), (3.0, 1.5), (5.0, 0.4)):
        c = twolink.limit_cycle(a0, g, hydrodynamics=h)
        ref = twolink.limit_cycle(a0, g, drag_ratio=h.drag_ratio)
        assert c.converged and c.hydrodynamics_valid and c.hydrodynamics_outside == 0.0
        for name in ("theta0", "dx", "dy", "mean_power", "efficiency"):
            assert getattr(c, name) == pytest.approx(getattr(ref, name), rel=1e-7, abs=1e-12), name
    p = twolink.limit_cycle(2.0, 0.3, hydrodynamics=Hydrodynamics(50.0, "paper"))
    q = twolink.limit_cycle(2.0, 0.3)
    assert p.efficiency == pytest.approx(q.efficiency, rel=1e-7)


def test_slender_body_cycle_is_consistent_and_flagged():
    h = Hydrodynamics(100.0)
    lo, hi = h.valid_alpha
    assert 0 < lo < 0.2 and hi == pytest.approx(2 * math.pi - lo)
    # The paper's sinusoid starts at α = 0: warned about and flagged.
    with pytest.warns(HydrodynamicsWarning, match="outside"):
        c = twolink.limit_cycle(3.0, 0.4, hydrodynamics=h, samples=4001)
    assert c.converged and not c.hydrodynamics_valid
    assert 0 < c.hydrodynamics_outside < 0.2
    # Δx', Δy' as -∫ sin θ b α̇ dt, ∫ cos θ b α̇ dt with b from `coefficients` (Eq. 5).
    b = hd.coefficients(c.alpha, 100.0)["b"]
    _, ad = c.stroke(c.t)
    dx = np.trapezoid(-np.sin(c.theta) * b * ad, c.t)
    dy = np.trapezoid(np.cos(c.theta) * b * ad, c.t)
    assert dx == pytest.approx(c.dx, rel=1e-5, abs=1e-9)
    assert dy == pytest.approx(c.dy, rel=1e-5, abs=1e-9)
    # Stokes's theorem: the area integrals of the curls cos θ b, sin θ b over the loop.
    sx, sy = c.stokes_displacement()
    assert sx == pytest.approx(c.dx, rel=1e-6, abs=1e-10)
    assert sy == pytest.approx(c.dy, rel=1e-6, abs=1e-10)
    # Mean power = mean hinge power on a cycle (the buoyant couple does no net work).
    assert c.work == pytest.approx(c.hinge_work, rel=1e-6)
    # A stroke inside the valid range: no warning.
    with warnings.catch_warnings():
        warnings.simplefilter("error", HydrodynamicsWarning)
        d = twolink.limit_cycle(twolink.Fourier(1.5, [0.0], [1.0]), 0.4, hydrodynamics=h)
    assert d.converged and d.hydrodynamics_valid


def test_map_with_interactions_flags_each_point():
    h = Hydrodynamics(100.0)
    a0, g = np.array([1.0, 3.0]), np.array([0.3, 2.0])
    with pytest.warns(HydrodynamicsWarning):
        m = twolink.efficiency_map(a0, g, hydrodynamics=h, progress=False)
    assert m.settings["hydrodynamics"] == {"model": "sbt", "aspect_ratio": 100.0}
    assert m.hydrodynamics_valid.shape == (2, 2) and not m.hydrodynamics_valid.any()
    with pytest.warns(HydrodynamicsWarning):
        c = twolink.limit_cycle(3.0, 2.0, hydrodynamics=h)
    assert m.efficiency[1, 1] == pytest.approx(c.efficiency, rel=1e-12)
    assert m.hydrodynamics_outside[1, 0] == pytest.approx(c.hydrodynamics_outside)


def test_physical_passes_the_aspect_ratio_through():
    p = twolink.physical(mu=1.0, length=0.01, radius=5e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1)
    c, si = p.limit_cycle(2.0, hydrodynamics="rft")
    c0, si0 = p.limit_cycle(2.0)
    assert si["mean_speed"] == pytest.approx(si0["mean_speed"], rel=1e-7)
    with pytest.warns(HydrodynamicsWarning):
        c1, si1 = p.limit_cycle(2.0, hydrodynamics="sbt")
    assert c1.kinematics == "hydro:sbt:20.0" and c1.converged
    with pytest.raises(ValueError, match="hydrodynamics"):
        p.limit_cycle(2.0, hydrodynamics="paper")


def test_cache_is_written_atomically_and_a_damaged_one_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("TWOLINK_CACHE_DIR", str(tmp_path))
    Hydrodynamics(20.0)  # registered already in this process, or built now
    hd._save_cached("sbt", 20.0)
    files = list(tmp_path.iterdir())
    assert len(files) == 1 and files[0].suffix == ".json"
    assert hd._load_cached("sbt", 20.0)
    d = json.loads(files[0].read_text())
    d["series"][0][3] = (1.5).hex()  # tampered: the digest no longer matches
    files[0].write_text(json.dumps(d))
    with pytest.warns(UserWarning, match="damaged"):
        assert not hd._load_cached("sbt", 20.0)
    files[0].write_text("{not json")
    with pytest.warns(UserWarning, match="damaged"):
        assert not hd._load_cached("sbt", 20.0)
    files[0].write_text("[" * 200000)  # deeply nested JSON: RecursionError, not out of Hydrodynamics
    with pytest.warns(UserWarning, match="damaged"):
        assert not hd._load_cached("sbt", 20.0)
    # The warning points at the caller's line, however deep the load is (it named the
    # dataclass's generated __init__, "<string>:7").
    script = tmp_path / "user.py"
    script.write_text("import twolink\ntwolink.Hydrodynamics(20, 'sbt', progress=False)\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "TWOLINK_CACHE_DIR": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith(f"{script}:2: UserWarning: damaged hydrodynamics table cache"), r.stderr


def test_a_cached_table_with_a_sound_digest_is_checked_against_a_solve(tmp_path, monkeypatch):
    # The digest guards against damage, not against a file made with a fresh digest: what it
    # holds must still be numbers (not text read a character at a time) and the table of its
    # model and L/R (checked in the core by a solve between the nodes and the towing drag).
    monkeypatch.setenv("TWOLINK_CACHE_DIR", str(tmp_path))
    version = _core.hydro_table_version()
    _, s100, tow100 = _core.hydro_table_parts(100.0, "sbt")
    _, s20, tow20 = _core.hydro_table_parts(20.0, "sbt")

    def written(series, tow, raw=None):
        d = hd._payload("sbt", 20.0, version, series, tow)
        if raw is not None:
            d["series"] = raw
        d["sha256"] = hd._digest(d)
        hd._cache_path("sbt", 20.0, version).write_text(json.dumps(d))

    hd._cache_path("sbt", 20.0, version).parent.mkdir(parents=True, exist_ok=True)
    for series, tow, raw in ((s100, tow100, None), (s20, 1.01 * tow20, None),
                             ([list(s20[0][:-1]) + [s20[0][-1] + 1e-4]] + list(s20[1:]), tow20, None),
                             (s20, tow20, ["abc", "def", "0x1p0", "0x1p1"])):
        written(series, tow, raw)
        with pytest.warns(UserWarning, match="damaged"):
            assert not hd._load_cached("sbt", 20.0)
    written(s20, tow20)
    assert hd._load_cached("sbt", 20.0)


def test_cli_map_with_hydrodynamics(tmp_path, capsys):
    from twolink.cli import main
    out, data = tmp_path / "m.png", tmp_path / "m.npz"
    with pytest.warns(HydrodynamicsWarning):
        rc = main(["map", "--alpha0", "1:3:3", "--gamma", "0.2:2:3:log", "--hydrodynamics", "sbt", "--aspect-ratio", "100",
                   "--out", str(out), "--data", str(data), "--no-progress"])
    assert rc == 0 and out.exists()
    assert "hydrodynamics sbt at L/R = 100" in capsys.readouterr().out
    m = twolink.EfficiencyMap.load(data)
    assert m.settings["kinematics"] == "hydro:sbt:100.0" and not m.hydrodynamics_valid.any()
    assert main(["map", "--hydrodynamics", "sbt", "--no-progress"]) == 2
    assert "--aspect-ratio" in capsys.readouterr().err


def test_top_level_names():
    assert twolink.Hydrodynamics is Hydrodynamics and twolink.hydrodynamics is hd


# --- Fig. 2 fields, Fig. 2/3 plots and their CLI under a resistance model ---------------------

def test_fields_use_the_tables_coefficients():
    from twolink import fields
    h = Hydrodynamics(100.0)
    al = np.linspace(0.3, 6.0, 7)[:, None]
    th = np.linspace(-2.0, 2.0, 5)[None, :]
    c = hd.coefficients(al, 100.0)
    # Eq. 5 rows with b (centre of rotation) and a (hinge); the curls cos θ b, sin θ b; C_θ with k.
    ax_, ay_ = fields.connection(al, th, hydrodynamics=h)
    np.testing.assert_allclose(ax_, -np.sin(th) * c["b"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(ay_, np.cos(th) * c["b"], rtol=1e-14, atol=1e-16)
    hx, hy = fields.connection(al, th, "hinge", hydrodynamics=h)
    np.testing.assert_allclose(hy, np.cos(th) * c["a"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(hx, -np.sin(th) * c["a"], rtol=1e-14, atol=1e-16)
    cx, cy = fields.curl(al, th, hydrodynamics=h)
    np.testing.assert_allclose(cx, np.cos(th) * c["b"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(cy, np.sin(th) * c["b"], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(fields.buoyant_rotation(al, th, 0.7, hydrodynamics=h),
                               0.7 * c["c"] * np.sin(al / 2 - th), rtol=1e-14, atol=1e-16)
    # The curls are -∂A/∂θ of the connection (central differences).
    e = 1e-6
    up, down = fields.connection(al, th + e, hydrodynamics=h), fields.connection(al, th - e, hydrodynamics=h)
    np.testing.assert_allclose(-(up[0] - down[0]) / (2 * e), cx, atol=1e-8)
    np.testing.assert_allclose(-(up[1] - down[1]) / (2 * e), cy, atol=1e-8)
    # Scalars give floats; RFT with slender-body coefficients is the drag-ratio path.
    r = Hydrodynamics(100.0, "rft")
    got = fields.curl(1.3, 0.2, hydrodynamics=r)
    assert isinstance(got[0], float)
    assert got == pytest.approx(fields.curl(1.3, 0.2, drag_ratio=r.drag_ratio), rel=1e-12)
    assert fields.buoyant_rotation(1.3, 0.2, 2.0, hydrodynamics=r) == pytest.approx(
        fields.buoyant_rotation(1.3, 0.2, 2.0, drag_ratio=r.drag_ratio), rel=1e-12)
    with pytest.raises(TypeError, match="drag_ratio"):
        fields.curl(1.0, 0.0, drag_ratio=0.6, hydrodynamics=h)
    with pytest.raises(ValueError, match="alpha"):
        fields.curl(7.0, 0.0, hydrodynamics=h)
    with pytest.raises(TypeError, match="hydrodynamics"):
        fields.curl(1.0, 0.0, hydrodynamics=3)


def test_fig2_and_fig3_under_slender_body_theory():
    import matplotlib
    matplotlib.use("Agg")
    from twolink.plot.geometry import connection, limit_cycles
    h = Hydrodynamics(100.0)
    fig = connection(hydrodynamics=h, resolution=24, arrows=4)
    axes = {ax.get_label(): ax for ax in fig.axes}
    assert {"x'", "y'", "C_theta"} <= set(axes) and "SBT at L/R = 100" in fig._suptitle.get_text()
    assert all(len(axes[k].patches) >= 2 for k in ("x'", "y'", "C_theta"))  # the invalid α shaded
    # The colour map holds the table's curl cos θ b(α).
    mesh = axes["x'"].collections[0]
    al, th = np.meshgrid(np.linspace(0, 2 * math.pi, 24), np.linspace(-math.pi, math.pi, 24))
    want = np.cos(th) * hd.coefficients(al, 100.0)["b"]
    np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(want.shape), want, rtol=1e-12, atol=1e-15)
    with pytest.warns(HydrodynamicsWarning):  # the paper's sinusoids start at α = 0
        fig3 = limit_cycles(alpha0=[1.5, 2.5], hydrodynamics=h, samples=64)
    ax = fig3.axes[0]
    with pytest.warns(HydrodynamicsWarning):
        c = twolink.limit_cycle(1.5, 1 / 6, hydrodynamics=h, samples=64)
    lines = [l for l in ax.lines if l.get_linestyle() == "-"]
    assert len(lines) == 2 and not [l for l in ax.lines if l.get_linestyle() == "--"]  # no Eq. 7 under SBT
    np.testing.assert_array_equal(lines[0].get_ydata(), c.theta)
    with pytest.raises(TypeError, match="drag_ratio"):
        connection(hydrodynamics=h, drag_ratio=0.3)


def test_fig4_under_slender_body_theory_names_it_and_hatches_flagged_points():
    import matplotlib
    matplotlib.use("Agg")
    from twolink.plot import efficiency_map as draw
    # α0 = 0.05 stays below lo = 0.12 (no crossing); every sinusoid starts at α = 0, so all flagged.
    a0, g = np.array([0.05, 1.5, 2.5, 3.5]), np.geomspace(0.1, 10, 5)
    for model, hatched in (("sbt", 20), ("rft", 0)):
        h = Hydrodynamics(100.0, model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HydrodynamicsWarning)
            m = twolink.efficiency_map(a0, g, hydrodynamics=h, progress=False)
        fig = draw(m)
        head = fig._suptitle.get_text()
        assert f"{model.upper()} at L/R = 100 (drag ratio {h.drag_ratio:.4g})" in head
        main = fig.axes[0]
        hatches = [c for c in main.collections if c.get_hatch()]
        assert len(hatches) == (1 if hatched else 0)
        if hatched:
            assert int((~m.hydrodynamics_valid).sum()) == hatched
            assert _hatched_cells(hatches[0], m.gamma, m.alpha0).all()
            assert f"hatched: {hatched} of {hatched} points" in head
        labels = [ln.get_label() for ax in fig.axes for ln in ax.get_lines()]
        assert ("linearised area (scaled)" in labels) == (model != "sbt")  # Eq. 7 rests on RFT's k(0)
        fig.savefig(os.devnull, format="png")


def _hatched_cells(collection, gamma, alpha0):
    """Whether each cell's centre (gamma × alpha0) lies in one of the collection's patches."""
    inside = np.zeros((alpha0.size, gamma.size), dtype=bool)
    for path in collection.get_paths():
        (x0, y0), (x1, y1) = path.get_extents().get_points()
        inside |= ((alpha0[:, None] > y0) & (alpha0[:, None] < y1) & (gamma[None, :] > x0) & (gamma[None, :] < x1))
    return inside


def test_fig4_hatches_exactly_the_flagged_cells_in_a_few_patches():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from twolink.plot.fig4 import _hatch
    rng = np.random.default_rng(5)
    a0, g = np.linspace(0.5, 6.0, 40), np.geomspace(0.1, 10, 30)
    edges = lambda x: np.concatenate(([x[0] - (x[1] - x[0]) / 2], (x[1:] + x[:-1]) / 2, [x[-1] + (x[-1] - x[-2]) / 2]))
    rows = rng.random(a0.size) < 0.5
    for flagged in (np.repeat(rows[:, None], g.size, axis=1), rng.random((a0.size, g.size)) < 0.3):
        fig, ax = plt.subplots()
        _hatch(ax, edges(g), edges(a0), flagged)
        (c,) = ax.collections
        assert np.array_equal(_hatched_cells(c, g, a0), flagged)
        if flagged[:, 0].tolist() == rows.tolist() and (flagged == flagged[:, :1]).all():
            runs = int(np.sum(np.diff(np.concatenate(([0], rows.astype(int), [0]))) == 1))
            assert len(c.get_paths()) == runs  # a map's rows: one rectangle per run of flagged rows
        plt.close(fig)


def test_cli_fig2_fig3_optimize_with_hydrodynamics(tmp_path, capsys):
    from twolink.cli import main
    f2, f3 = tmp_path / "f2.png", tmp_path / "f3.png"
    assert main(["fig2", "--resolution", "12", "--hydrodynamics", "sbt", "--aspect-ratio", "100",
                 "--out", str(f2)]) == 0 and f2.stat().st_size > 0
    with pytest.warns(HydrodynamicsWarning):
        assert main(["fig3", "--alpha0", "1.5", "--hydrodynamics", "sbt", "--aspect-ratio", "100",
                     "--out", str(f3)]) == 0
    assert f3.stat().st_size > 0
    pytest.importorskip("scipy")
    save = tmp_path / "gait.json"
    assert main(["optimize", "--harmonics", "1", "--starts", "1", "--maxiter", "5", "--rtol", "1e-6",
                 "--hydrodynamics", "rft", "--aspect-ratio", "50", "--no-progress", "--save", str(save)]) == 0
    out = capsys.readouterr().out
    assert "rft at L/R = 50" in out
    r = twolink.optimize.OptimizeResult.load(save)
    assert r.hydrodynamics == Hydrodynamics(50.0, "rft") and r.cycle.kinematics == "hydro:rft:50.0"
    for argv in (["fig2", "--hydrodynamics", "sbt"], ["fig3", "--aspect-ratio", "20"],
                 ["optimize", "--hydrodynamics", "rft", "--aspect-ratio", "20", "--drag-ratio", "0.3"]):
        assert main(argv + ["--out", str(tmp_path / "x.png")]) == 2
        assert "--" in capsys.readouterr().err
    # A drag ratio given beside the model is refused even at the paper's value (it is not used).
    for cmd in ("map", "optimize"):
        assert main([cmd, "--hydrodynamics", "rft", "--aspect-ratio", "20", "--drag-ratio", "0.5",
                     "--out", str(tmp_path / "x.png")]) == 2
        assert "--drag-ratio is set by --hydrodynamics" in capsys.readouterr().err


# --- the accuracy contract under a resistance model's table -----------------------------------

def _contract_cases():
    cases = []
    # The strokes "near-lo" and "near-hi" stay inside but come within a few lo of an edge,
    # where the points are clustered at their extremes; at L/R = 1000 the crossings of the
    # sinusoid take the densest clustering (rust/time_map.rs, `sites`).
    for model, aspect, strokes in (("sbt", 20.0, ("inside", "inside-wide", 2.0, 4.5)),
                                   ("sbt", 100.0, ("inside", "inside-wide", 2.0, 4.5, "near-lo", "near-hi")),
                                   ("rft", 100.0, ("inside", "inside-wide", 2.0, 4.5)),
                                   ("sbt", 1000.0, (4.5, "near-lo", "near-hi"))):
        for stroke in strokes:
            for gamma, rtol in ((0.05, 1e-6), (0.7, 1e-8), (6.0, 1e-10)):
                cases.append((model, aspect, stroke, gamma, rtol))
    return cases


def _stroke(kind, h):
    lo, hi = h.valid_alpha
    if kind == "inside":  # within the valid range, below π
        return twolink.Fourier(lo + 0.8, [0.1, 0.0], [0.7, 0.05])
    if kind == "inside-wide":  # across π, up to the valid range's edges
        return twolink.Fourier(math.pi, [0.0], [0.98 * (math.pi - lo)])
    # Sites with φ' = √(2 d/|α̈|)/2 of 0.27 and 0.28 at L/R = 100, 0.085 and 0.088 at 1000.
    if kind == "near-lo":  # its least α 3 lo, at t = 0 (α̈ = 2.5 there)
        return twolink.Fourier(3 * lo + 2.5, [-2.5], [0.0])
    if kind == "near-hi":  # the sinusoid up to 3 lo short of 2π - lo
        return hi - 3 * lo
    return kind  # the paper's sinusoid: it starts at α = 0, outside the valid range


@pytest.mark.parametrize("model,aspect,kind,gamma,rtol", _contract_cases())
def test_accuracy_contract_holds_under_the_tables(model, aspect, kind, gamma, rtol):
    """limit_cycle(..., hydrodynamics=H) by the auto path against Dormand-Prince and against
    collocation at rtol 1e-12 (where it converges), within K·(rtol·s + atol) with the scales of
    benches/accuracy.py computed from the table's a(α), b(α)."""
    import accuracy

    h = Hydrodynamics(aspect, model)
    stroke = _stroke(kind, h)
    p = dict(stroke=stroke, gamma=gamma, drag_ratio=h.drag_ratio, rtol=rtol, atol=rtol * 1e-2,
             kinematics=h.kinematics)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        c = twolink.limit_cycle(stroke, gamma, hydrodynamics=h, rtol=rtol, atol=rtol * 1e-2, samples=accuracy.SAMPLES)
        refs = {integ: twolink.limit_cycle(stroke, gamma, hydrodynamics=h, integrator=integ, rtol=1e-12, atol=1e-14,
                                           samples=accuracy.REF_SAMPLES, max_periods=400)
                for integ in ("dopri5", "collocation")}
    assert c.converged, c.message
    # Collocation, as for RFT (rust/cycle.rs), also where the stroke reaches the table's
    # continuation (its points clustered where it crosses the series' edge, rust/time_map.rs).
    assert c.integrator == "collocation", c.message
    assert refs["dopri5"].converged, refs["dopri5"].message
    judged = 0
    for integ, ref in refs.items():
        if not ref.converged:
            continue
        judged += 1
        r = accuracy.ratios(c, ref, p)
        bad = {f: v for f, v in r.items() if not v <= accuracy.K}
        assert not bad, f"{c.integrator} against {integ} at rtol 1e-12: {bad}"
    assert judged >= 1


def _sampled_centre_reference(h, alpha0, gamma, theta0, times):
    """The centre of rotation's path (x', y') at ``times`` on the sinusoid's cycle, by SciPy's
    DOP853 at rtol 1e-13 on (θ, x', y') from the table's c(α) and b(α) (Eq. 5), integrated
    piece by piece between the stroke's crossings of the series' edge lo (the valid range's
    end for "sbt"), where the coefficients are only C³: a step across one can miss its own
    error (with steps of at most 2e-3 there, DOP853 was 12 × off at L/R = 10⁴). θ0 by its own
    Newton iteration on the period map, from ``theta0``."""
    from scipy.integrate import solve_ivp

    lo = h.valid_alpha[0]
    s = math.asin(2 * lo / alpha0 - 1)
    knots = [0.0, *sorted([(math.pi - s) % (2 * math.pi), s % (2 * math.pi)]), 2 * math.pi]

    def rhs(t, y):
        alpha, alpha_dot = 0.5 * alpha0 * (1 + math.sin(t)), 0.5 * alpha0 * math.cos(t)
        co = hd.coefficients(np.array([min(max(alpha, 0.0), 2 * math.pi)]), h.aspect_ratio, h.model)
        c, b = co["c"][0], co["b"][0]
        return [gamma * c * math.sin(0.5 * alpha - y[0]), -math.sin(y[0]) * b * alpha_dot,
                math.cos(y[0]) * b * alpha_dot]

    def period(th0, at=()):
        y, out = np.array([th0, 0.0, 0.0]), np.zeros((3, len(at)))
        for ta, tb in zip(knots, knots[1:]):
            sol = solve_ivp(rhs, (ta, tb), y, method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True)
            for j, t in enumerate(at):
                if ta <= t <= tb:
                    out[:, j] = sol.y[:, -1] if t == tb else sol.sol(t)
            y = sol.y[:, -1]
        return y, out

    th = theta0
    for _ in range(3):
        f0 = period(th)[0][0] - th
        f1 = period(th + 1e-7)[0][0] - th - 1e-7
        th -= f0 / ((f1 - f0) / 1e-7)
    end, path = period(th, times)
    assert abs(end[0] - th) < 1e-14  # its own cycle closes
    return path[1], path[2]


@pytest.mark.parametrize("aspect,alpha0,gamma", [(1e4, 2.655498591983662, 0.02059928602052656),
                                                 (100.0, 2.4343691301197667, 0.006845209290847463)])
def test_dormand_prince_lands_on_the_series_edge(aspect, alpha0, gamma):
    """Dormand-Prince's sampled centre of rotation within the contract where the sinusoid
    crosses the series' edge twice around α = 0: stepping across the crossings, it was 12.2 and
    10.5 × (rtol·s + atol) off (K = 10) with 33 samples (an independent check); every period
    now lands a step on each crossing (`shooting::kinks`)."""
    h = Hydrodynamics(aspect, "sbt")
    rtol, atol = 1e-12, 1e-14
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        c = twolink.limit_cycle(alpha0, gamma, hydrodynamics=h, rtol=rtol, atol=atol, samples=33,
                                integrator="dopri5")
    assert c.converged, c.message
    x, y = _sampled_centre_reference(h, alpha0, gamma, c.theta0, c.t)
    reach = np.max(np.hypot(x, y))
    err = max(np.max(np.abs(c.x - x)), np.max(np.abs(c.y - y))) / (rtol * reach + atol)
    assert err <= 10 / 4, err  # within a quarter of K = 10 (0.19 and 0.83 measured; 12.3, 11.5 before)


@pytest.mark.parametrize("bad", [None, math.nan, math.inf, -1.0, 0.0, 10 ** 400, True, "x", 2j, [1.0]])
def test_hydro_core_functions_refuse_bad_aspect_ratios_cleanly(bad):
    """Issue 11's promise for the hydrodynamics bindings too: only ValueError or TypeError
    (a huge int was an OverflowError), never a panic."""
    from twolink import _core
    calls = [lambda: _core.hydro_coefficients(np.array([1.0]), bad, "sbt"),
             lambda: _core.hydro_info(bad, "sbt"), lambda: _core.hydro_is_registered(bad, "sbt"),
             lambda: _core.hydro_resistance(np.array([1.0]), bad, "sbt"),
             lambda: _core.hydro_table(bad, "sbt"), lambda: _core.hydro_table_parts(bad, "sbt")]
    for call in calls:
        try:
            call()
        except (ValueError, TypeError):
            pass
        except BaseException as e:  # noqa: BLE001 - a PanicException is a BaseException
            pytest.fail(f"{type(e).__name__}: {e}")


def test_time_outside_the_valid_range_is_exact():
    """`Hydrodynamics.outside`: the sinusoid's time below lo in closed form, (π + 2 asin(2 lo/α0
    - 1))/(2π), and a Fourier stroke's brief dip below lo (a fiftieth of a radian, between the
    samples of any coarse grid) against a dense sampling."""
    h = Hydrodynamics(100.0, "sbt")
    lo = h.valid_alpha[0]
    for a0 in (0.05, 0.5, 2.0, 6.0):
        want = 1.0 if a0 < lo else (math.pi + 2 * math.asin(2 * lo / a0 - 1)) / (2 * math.pi)
        if a0 > h.valid_alpha[1]:  # also above 2π - lo, symmetric about t = π/2
            want += (math.pi - 2 * math.asin(2 * h.valid_alpha[1] / a0 - 1)) / (2 * math.pi)
        assert h.outside(twolink.Sinusoid(a0)) == pytest.approx(want, abs=1e-10)  # valid's 1e-12 slack
    # α = c0 - A cos t dips below lo for |t| < δ: cos δ = (c0 - lo)/A.
    c0, amp = 1.0, 1.0 - lo + 1e-4
    dip = twolink.Fourier(c0, [-amp], [0.0])
    delta = math.acos((c0 - (lo - 1e-12)) / amp)  # valid's 1e-12 slack, which matters at a dip's bottom
    assert delta < 0.02
    assert h.outside(dip) == pytest.approx(2 * delta / (2 * math.pi), rel=1e-9)
    t = np.linspace(0, 2 * np.pi, 2_000_001)
    alpha = c0 - amp * np.cos(t)
    assert h.outside(dip) == pytest.approx(np.mean(alpha < lo), abs=2e-6)


def _tampered(path, out, change):
    import json
    d = dict(np.load(path))
    s = json.loads(str(d["settings"]))
    change(s)
    d["settings"] = np.array(json.dumps(s))
    resave(out, d)
    return out


def test_a_saved_maps_settings_must_be_those_of_its_model(tmp_path):
    # The per-point flags of a loaded map come from its hydrodynamics record: a file whose
    # record is missing, altered or not the model of its kinematics and drag ratio is refused,
    # as are settings out of their arguments' ranges (they loaded before, with the flags lost).
    h = Hydrodynamics(100.0)
    with pytest.warns(HydrodynamicsWarning):
        m = twolink.efficiency_map(np.array([1.0, 5.0]), np.array([0.3]), hydrodynamics=h, progress=False)
    path = m.save(tmp_path / "m.npz")
    back = twolink.EfficiencyMap.load(path)
    assert back.settings["hydrodynamics"] == h.record()
    assert np.array_equal(back.hydrodynamics_valid, m.hydrodynamics_valid) and not back.hydrodynamics_valid.all()

    def drop(s):
        del s["hydrodynamics"]

    def put(key, value):
        return lambda s: s.__setitem__(key, value)

    def record(key, value):
        return lambda s: s["hydrodynamics"].__setitem__(key, value)

    changes = {"no record": drop, "empty record": put("hydrodynamics", {}),
               "other model": record("model", "rft"), "unknown model": record("model", "bogus"),
               "other L/R": record("aspect_ratio", 20.0), "L/R as text": record("aspect_ratio", "100"),
               "L/R below sbt's": record("aspect_ratio", 5.0), "extra key": record("level", 3),
               "RFT kinematics": put("kinematics", "closed_form"), "drag ratio": put("drag_ratio", 0.5),
               "NaN drag ratio": put("drag_ratio", math.nan), "rtol": put("rtol", -1.0),
               "integrator": put("integrator", "euler"), "max_periods": put("max_periods", -5),
               "stroke": put("stroke", {"kind": "fourier"})}
    for name, change in changes.items():
        bad = _tampered(path, tmp_path / "bad.npz", change)
        with pytest.raises(ValueError, match="bad.npz is not a valid twolink efficiency map"):
            twolink.EfficiencyMap.load(bad)
    with pytest.raises(ValueError, match="hydrodynamics record"):
        Hydrodynamics.from_record({})


def test_cli_warns_in_one_line_and_no_progress_silences_the_table(tmp_path):
    # The command's warnings are one line each (not the source line that raised them), and
    # --no-progress also silences the progress bar of the slender-body table it builds.
    import subprocess
    import sys
    env = dict(os.environ, TWOLINK_CACHE_DIR=str(tmp_path / "cache"))
    run = subprocess.run([sys.executable, "-m", "twolink", "map", "--alpha0", "1:2:2", "--gamma", "0.3:1:2",
                          "--hydrodynamics", "sbt", "--aspect-ratio", "30", "--no-progress", "--out",
                          str(tmp_path / "m.png"), "--data", str(tmp_path / "m.npz")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = run.stderr.strip().splitlines()
    assert lines and all(ln.startswith("twolink: HydrodynamicsWarning: ") for ln in lines), run.stderr
    assert list((tmp_path / "cache").glob("*.json"))  # the table was built here, silently


def test_resistance_over_many_angles_shows_progress_in_blocks(capsys):
    alpha = np.linspace(0.5, 5.5, 20)  # two blocks of the core's solves
    quiet = hd.resistance(alpha, 100.0, "sbt", level=0, progress=False)
    assert capsys.readouterr().err == ""
    shown = hd.resistance(alpha, 100.0, "sbt", level=0)
    assert "slender-body solves L/R = 100" in capsys.readouterr().err
    assert np.array_equal(quiet, shown)
    for i in (0, 7, 19):  # each α's solve on its own, to the bit
        assert np.array_equal(hd.resistance(alpha[i], 100.0, "sbt", level=0), shown[i])
    with pytest.raises(TypeError, match="progress must be a bool"):
        hd.resistance(alpha, 100.0, progress="no")


def test_fields_warn_outside_the_valid_range_and_other_ranges_match_limit_cycles():
    h = Hydrodynamics(20.0)
    for field in (lambda: twolink.connection(0.1, 0.0, hydrodynamics=h), lambda: twolink.curl(0.01, 0.0, hydrodynamics=h),
                  lambda: twolink.buoyant_rotation(6.2, 0.0, 1.0, hydrodynamics=h)):
        with pytest.warns(HydrodynamicsWarning, match="alpha outside"):
            field()
    with warnings.catch_warnings():
        warnings.simplefilter("error", HydrodynamicsWarning)
        twolink.curl(2.0, 0.0, hydrodynamics=h)  # inside: silent
    from twolink import linearized
    with pytest.raises(ValueError, match=r"gamma must be finite real numbers in \[1e-06, 1000\]"):
        linearized.area(1.0, 1e308)  # was NaN
    with pytest.raises(ValueError, match=r"drag_ratio must be finite real numbers in \[0.001, 1\]"):
        linearized.b1(1e-320)  # was inf
    with pytest.raises(ValueError, match=r"tile must be an integer in \[1, 1048576\]"):
        twolink.efficiency_map([1.0, 2.0], [0.5], tile=10**9, progress=False)
    with pytest.raises(ValueError, match="mu: the drag per length"):
        twolink.physical(mu=1e308, length=0.01, radius=1e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1)

"""The accuracy scan: every converged result held against the accuracy contract.

`python benches/accuracy.py [--points N] [--seed S] [--quick] [--tiny-atol]` draws N problems
(default 2000) over the whole valid domain: α0 in [1e-4, 2π) (uniform, and log-uniform for a
quarter), γ log-uniform over [1e-6, 1e3], the drag ratio log-uniform over [1e-3, 1] (the
paper's 1/2 for a quarter), Fourier strokes for a fifth, rtol log-uniform over [1e-12, 1e-4]
with atol = rtol·1e-2 (with `--tiny-atol`, atol log-uniform over [1e-300, rtol·1e-2] instead:
nearly pure relative control, the atol range's far end). Each is solved by every integrator
("auto", "dopri5", "collocation") and compared with a reference at rtol 1e-13 computed by a
*different* path: a collocation result against Dormand-Prince shooting, a shooting result
against collocation (or, where collocation cannot reach 1e-13 nor 1e-12, the same path at rtol
1e-13: the table counts these).

For each figure it prints the worst error/tolerance ratio, where the tolerance is the
contract's rtol·s + atol (see `twolink.limit_cycle`), per path and per region of γ, and the
count of converged-but-wrong results (ratio above K = 10): that count must be 0, and the
script exits with status 1 otherwise. Not-converged results are counted, not judged (their
figures must be NaN: that is checked too), and so are converged results whose reference does
not converge either.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from datetime import datetime, timezone

import numpy as np

import twolink
from twolink import _core

TAU = 2.0 * math.pi
K = _core.DEFAULTS["contract_k"]
REF_RTOL, REF_ATOL = 1e-13, 1e-15
REF_SAMPLES = 2001
SAMPLES = 9
INTEGRATORS = ("auto", "dopri5", "collocation")
FIGURES = ("theta0", "dx", "dy", "hinge_dx", "hinge_dy", "mean_speed", "mean_power", "efficiency",
           "floquet_exponent", "samples")


def draw(rng: np.random.Generator, n: int, tiny_atol: bool = False) -> list[dict]:
    """n problems over the valid domain (see the module doc)."""
    lo_g, hi_g = _core.DEFAULTS["gamma_range"]
    lo_e = _core.DEFAULTS["drag_ratio_range"][0]
    out = []
    for i in range(n):
        gamma = float(10 ** rng.uniform(math.log10(lo_g), math.log10(hi_g)))
        ratio = 0.5 if rng.random() < 0.25 else float(10 ** rng.uniform(math.log10(lo_e), 0.0))
        rtol = float(10 ** rng.uniform(-12, -4))
        if rng.random() < 0.2:
            stroke = fourier_stroke(rng)
        elif rng.random() < 0.25:
            stroke = float(10 ** rng.uniform(-4, math.log10(TAU)))
            stroke = min(stroke, TAU * (1 - 1e-9))
        else:
            stroke = float(rng.uniform(_core.DEFAULTS["alpha0_min"], TAU))
        atol = rtol * 1e-2
        if tiny_atol:
            atol = float(10 ** rng.uniform(math.log10(_core.DEFAULTS["atol_range"][0]), math.log10(atol)))
        out.append(dict(stroke=stroke, gamma=gamma, drag_ratio=ratio, rtol=rtol, atol=atol))
    return out


def fourier_stroke(rng: np.random.Generator) -> twolink.Fourier:
    """A random Fourier stroke of 1-3 harmonics within [0, 2π)."""
    k = int(rng.integers(1, 4))
    while True:
        a = rng.normal(0, 1, k) / np.arange(1, k + 1) ** 2
        b = rng.normal(0, 1, k) / np.arange(1, k + 1) ** 2
        t = np.linspace(0, TAU, 4097)
        shape = sum(a[j] * np.cos((j + 1) * t) + b[j] * np.sin((j + 1) * t) for j in range(k))
        span = shape.max() - shape.min()
        amp = rng.uniform(0.05, 5.5) / span
        c0 = float(rng.uniform(0.005 - amp * shape.min(), TAU - 0.01 - amp * shape.max()))
        try:
            return twolink.Fourier(c0, list(amp * a), list(amp * b))
        except ValueError:
            continue


def reference(p: dict, path: str):
    """The reference cycle for a result of `path`, from a different path where one reaches
    the accuracy: collocation results against Dormand-Prince shooting at rtol 1e-13;
    shooting results against collocation at rtol 1e-13 (or 1e-12). Where the other path
    cannot get there (collocation: sharp drag-ratio features, round-off in the spectra at
    large γ; shooting: the step limit where γ makes θ stiff), the same path at rtol 1e-13 is
    the reference (`same_path` says so, and the scan counts these); failing that, either path
    at 1e-12, 1e-11 or 1e-10, as long as that is at least 100 times tighter than the result's
    rtol.
    Returns (reference, same_path); a reference that did not converge leaves the result
    unjudged (counted)."""
    # Below an atol of 1e-14 (`--tiny-atol`), 100 times below the result's atol, so a figure
    # whose scale is tiny is judged against a reference held to its own rtol.
    ref_atol = REF_ATOL if p["atol"] >= 1e-14 else max(_core.DEFAULTS["atol_range"][0], p["atol"] * 1e-2)
    kw = dict(drag_ratio=p["drag_ratio"], atol=ref_atol, samples=REF_SAMPLES, max_periods=400)
    other = "dopri5" if path == "collocation" else "collocation"
    tries = [(other, REF_RTOL), (other, 1e-12), (path, REF_RTOL)]
    tries += [(q, r) for r in (1e-12, 1e-11, 1e-10) if r <= p["rtol"] / 100 for q in (other, path)
              if (q, r) not in tries]
    for q, rtol in tries:
        ref = twolink.limit_cycle(p["stroke"], p["gamma"], integrator=q, rtol=rtol, **kw)
        if ref.converged:
            return ref, q == path
    return ref, True


def _trapezoid(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def scales(ref, drag_ratio: float, kinematics: str = "closed_form") -> dict:
    """The contract's scale of each figure, from the reference's samples, under the
    reference's kinematics: the closed forms at the drag ratio, or a resistance model's table
    "hydro:<model>:<L/R>" (`twolink.Hydrodynamics.kinematics`), whose a(α), b(α) come from
    `_core.hydro_coefficients`."""
    t, al, th = ref.t, ref.alpha, ref.theta
    _, ad = ref.stroke(t)
    if kinematics.startswith("hydro:"):
        _, model, aspect = kinematics.split(":")
        co = _core.hydro_coefficients(np.ascontiguousarray(al), float(aspect), model)
    else:
        co = _core.coefficients(al, drag_ratio, kinematics)
    e = np.stack([-np.sin(th), np.cos(th)])
    e0 = np.array([-math.sin(ref.theta0), math.cos(ref.theta0)])[:, None]
    swing = np.hypot(*(e - e0))
    d_centre = _trapezoid(swing * np.abs(co["b"] * ad), t)
    v = _core.velocities(al, th, ad, ref.gamma, drag_ratio, kinematics)
    hinge_net = np.stack([v["x_dot"], v["y_dot"]]) - e0 * (co["a"] * ad)
    d_hinge = _trapezoid(np.hypot(*hinge_net), t)
    return dict(theta0=max(1.0, abs(ref.theta0)), dx=d_centre, dy=d_centre, hinge_dx=d_hinge, hinge_dy=d_hinge,
                mean_speed=d_centre / TAU, mean_power=abs(ref.mean_power), floquet_exponent=abs(ref.floquet_exponent))


def ratios(c, ref, p: dict) -> dict:
    """Error/tolerance of each figure of the converged result c against the reference
    (``p["kinematics"]``, if given, names the kinematics both were computed with)."""
    rtol, atol = p["rtol"], p["atol"]
    s = scales(ref, p["drag_ratio"], p.get("kinematics", "closed_form"))
    out = {}
    for name, scale in s.items():
        out[name] = abs(getattr(c, name) - getattr(ref, name)) / (rtol * scale + atol)
    # E = 2ε ŝ²/⟨P⟩: the relative error that follows from ŝ's and ⟨P⟩'s tolerances.
    tol_s = rtol * s["mean_speed"] + atol
    tol_p = rtol * s["mean_power"] + atol
    rel = 2 * tol_s / max(ref.mean_speed, 1e-300) + tol_p / max(ref.mean_power, 1e-300)
    out["efficiency"] = abs(c.efficiency - ref.efficiency) / (rel * abs(ref.efficiency) + 1e-300) if ref.efficiency else 0.0
    # Samples at N times against the reference's dense samples at the same times.
    if c.t.size:
        idx = np.rint(c.t / TAU * (REF_SAMPLES - 1)).astype(int)
        worst = 0.0
        # Positions against the largest distance from the start (x', y' as a vector: the
        # contract is the same in any rotated frame), θ against max(1, |θ|), P against max P.
        reach = {"x": np.hypot(ref.x, ref.y).max(), "hinge_x": np.hypot(ref.hinge_x, ref.hinge_y).max()}
        reach["y"], reach["hinge_y"] = reach["x"], reach["hinge_x"]
        reach["power"] = np.abs(ref.power).max()
        for name in ("theta", "x", "y", "hinge_x", "hinge_y", "power"):
            want = getattr(ref, name)[idx]
            scale = np.maximum(1.0, np.abs(want)) if name == "theta" else reach[name]
            worst = max(worst, float(np.max(np.abs(getattr(c, name) - want) / (rtol * scale + atol))))
        out["samples"] = worst
    return out


def region(gamma: float) -> str:
    if gamma < 1e-3:
        return "γ < 1e-3"
    if gamma < 0.1:
        return "1e-3 ≤ γ < 0.1"
    if gamma <= 10:
        return "0.1 ≤ γ ≤ 10"
    return "γ > 10"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=2010)
    ap.add_argument("--quick", action="store_true", help="60 points")
    ap.add_argument("--tiny-atol", action="store_true", help="atol log-uniform over [1e-300, rtol·1e-2]")
    args = ap.parse_args(argv)
    n = 60 if args.quick else args.points
    rng = np.random.default_rng(args.seed)
    problems = draw(rng, n, args.tiny_atol)
    began = time.perf_counter()
    worst = {}  # (path, region) -> figure -> max ratio
    counts = {}  # path -> [converged and judged, not converged, wrong, converged with no reference]
    wrong = []
    same_path = {}
    nan_ok = True
    for i, p in enumerate(problems):
        for integ in INTEGRATORS:
            c = twolink.limit_cycle(p["stroke"], p["gamma"], drag_ratio=p["drag_ratio"], rtol=p["rtol"],
                                    atol=p["atol"], samples=SAMPLES, integrator=integ)
            path = c.integrator
            key = f"{integ}→{path}" if integ == "auto" else path
            cnt = counts.setdefault(key, [0, 0, 0, 0])
            if not c.converged:
                cnt[1] += 1
                nan_ok &= all(math.isnan(getattr(c, f)) for f in ("theta0", "dx", "dy", "efficiency", "mean_speed"))
                continue
            cnt[0] += 1
            ref, same = reference(p, path)
            if not ref.converged:
                cnt[0] -= 1
                cnt[3] += 1  # nothing to judge it against
                continue
            same_path[key] = same_path.get(key, 0) + same
            r = ratios(c, ref, p)
            w = worst.setdefault((key, region(p["gamma"])), {})
            for f, v in r.items():
                w[f] = max(w.get(f, 0.0), v)
            bad = {f: v for f, v in r.items() if v > K}
            if bad:
                cnt[2] += 1
                wrong.append((i, integ, path, p, bad, c.message))
        if (i + 1) % 100 == 0:
            print(f"... {i + 1}/{n} problems, {time.perf_counter() - began:.0f} s", file=sys.stderr, flush=True)

    atols = "atol log-uniform over [1e-300, rtol·1e-2]" if args.tiny_atol else "atol = rtol·1e-2"
    print(f"# Accuracy scan: {n} problems × {len(INTEGRATORS)} integrators, seed {args.seed}, {atols}, "
          f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.node()} ({platform.machine()}), "
          f"twolink {twolink.__version__}, {time.perf_counter() - began:.0f} s")
    print(f"contract: |error| <= K·(rtol·s + atol), K = {K:g}; worst error/tolerance ratio per path and region\n")
    print("| path | region | " + " | ".join(FIGURES) + " |")
    print("|---|---|" + "---|" * len(FIGURES))
    for (key, reg) in sorted(worst):
        w = worst[(key, reg)]
        print(f"| {key} | {reg} | " + " | ".join(f"{w[f]:.2g}" if f in w else "–" for f in FIGURES) + " |")
    print("\n| path | converged | not converged | converged but wrong (> K) | judged against the same path "
          "| converged, no reference converged |")
    print("|---|---|---|---|---|---|")
    for key in sorted(counts):
        a, b, c, d = counts[key]
        print(f"| {key} | {a} | {b} | {c} | {same_path.get(key, 0)} | {d} |")
    total_wrong = sum(v[2] for v in counts.values())
    print(f"\nconverged-but-wrong: {total_wrong}; not-converged figures all NaN: {nan_ok}")
    for i, integ, path, p, bad, msg in wrong[:20]:
        print(f"WRONG #{i} {integ}->{path} {p} {bad} {msg!r}")
    return 0 if total_wrong == 0 and nan_ok else 1


if __name__ == "__main__":
    sys.exit(main())

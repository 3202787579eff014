"""Where the time of limit cycles and maps with hydrodynamic interactions goes (issue 13):
each resistance model's table against RFT, by integrator, with the collocation points and the
Dormand-Prince right-hand sides each needs.

    PYTHONPATH=python python benches/hydro_speed.py [--n-alpha 24] [--n-gamma 24] [--strokes 150]
        [--aspect-ratios 20,100] [--auto-only]

Three workloads, single-threaded, best of three where timed:
- maps of the paper's sinusoid over α0 in [0.05, 6], γ in [0.1, 10] (log): every such stroke
  starts at α = 0, so it reaches a slender-body table's continuation below the valid range;
- sinusoids whose top comes within 3 lo of the valid range's upper edge without crossing it;
- random two-harmonic Fourier strokes inside the valid range (what `optimize_stroke` evaluates
  under a `Hydrodynamics`), γ log-uniform in [0.1, 10].
Prints Markdown tables (the README's "Hydrodynamic interactions" section quotes them).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import twolink
from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning


def best_of(n, f):
    out, best = None, float("inf")
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def inside_strokes(h: Hydrodynamics, n: int, rng) -> list:
    lo, hi = h.valid_alpha
    out = []
    while len(out) < n:
        c0 = rng.uniform(lo + 0.3, hi - 0.3)
        room = min(c0 - lo, hi - c0) * 0.95
        a, b = rng.normal(0, 1, 2) / [1, 2], rng.normal(0, 1, 2) / [1, 2]
        s = room * rng.uniform(0.2, 1) / (np.abs(a).sum() + np.abs(b).sum())
        out.append(twolink.Fourier(c0, list(a * s), list(b * s)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-alpha", type=int, default=24)
    ap.add_argument("--n-gamma", type=int, default=24)
    ap.add_argument("--strokes", type=int, default=150)
    ap.add_argument("--aspect-ratios", default="20,100", help="comma-separated L/R (default 20,100)")
    ap.add_argument("--auto-only", action="store_true", help="the auto path alone (no Dormand-Prince, no forced collocation)")
    args = ap.parse_args(argv)
    aspects = [float(v) for v in args.aspect_ratios.split(",")]
    integrators = ("auto",) if args.auto_only else ("auto", "dopri5", "collocation")
    warnings.simplefilter("ignore", HydrodynamicsWarning)
    a0 = np.linspace(0.05, 6.0, args.n_alpha)
    g = np.geomspace(0.1, 10.0, args.n_gamma)

    print(f"## Maps of the paper's sinusoid, {a0.size} × {g.size}, one thread\n")
    print("| model | L/R | integrator | ms per point | converged | collocation points (mean) | right-hand sides (mean) |")
    print("|---|---|---|---|---|---|---|")
    for aspect in aspects:
        for model in ("rft", "sbt"):
            h = Hydrodynamics(aspect, model, progress=False)
            for integ in integrators:
                if model == "rft" and integ != "auto":
                    continue
                dt, m = best_of(1 if integ == "collocation" else 3, lambda: twolink.efficiency_map(
                    a0, g, progress=False, threads=1, hydrodynamics=h, integrator=integ))
                pts = np.array([c.points for c in (twolink.limit_cycle(x, y, hydrodynamics=h, integrator=integ)
                                                   for x in a0[::4] for y in g[::4])])
                print(f"| {model} | {aspect:g} | {integ} | {1e3 * dt / m.nfev.size:.3f} | {m.converged.mean():.0%} | "
                      f"{pts.mean():.0f} | {m.nfev.mean():.0f} |", flush=True)

    print("\n## Sinusoids reaching within 3 lo of 2π - lo without crossing it (6 α0 × 4 γ), one thread\n")
    print("| model | L/R | right-hand sides (mean) | converged |")
    print("|---|---|---|---|")
    for aspect in aspects:
        lo, hi = Hydrodynamics(aspect, "sbt", progress=False).valid_alpha
        for model in ("rft", "sbt"):
            h = Hydrodynamics(aspect, model, progress=False)
            cs = [twolink.limit_cycle(x, y, hydrodynamics=h) for x in np.linspace(hi - 3 * lo, hi - 1e-3, 6)
                  for y in np.geomspace(0.1, 10.0, 4)]
            print(f"| {model} | {aspect:g} | {np.mean([c.nfev for c in cs]):.0f} | "
                  f"{np.mean([c.converged for c in cs]):.0%} |", flush=True)

    rng = np.random.default_rng(2010)
    gam = 10 ** rng.uniform(-1, 1, args.strokes)
    print(f"\n## {args.strokes} Fourier strokes inside the valid range, one thread\n")
    print("| model | L/R | integrator | ms per cycle | converged | by collocation | right-hand sides (mean) |")
    print("|---|---|---|---|---|---|---|")
    for aspect in aspects:
        strokes = inside_strokes(Hydrodynamics(aspect, "sbt", progress=False), args.strokes, rng)
        for model, integ in (("rft", "auto"), ("sbt", "auto"), ("sbt", "dopri5")):
            if integ not in integrators:
                continue
            h = Hydrodynamics(aspect, model, progress=False)
            dt, cs = best_of(3, lambda: [twolink.limit_cycle(s, y, hydrodynamics=h, integrator=integ)
                                         for s, y in zip(strokes, gam)])
            print(f"| {model} | {aspect:g} | {integ} | {1e3 * dt / len(cs):.3f} | {np.mean([c.converged for c in cs]):.0%} | "
                  f"{np.mean([c.integrator == 'collocation' for c in cs]):.0%} | {np.mean([c.nfev for c in cs]):.0f} |",
                  flush=True)


if __name__ == "__main__":
    main()

"""Regenerate the README's figures for "Gaits that go where you ask" (issue 14).

At γ = 0.3: the best upward Fourier gait (K = 3) against the best upward sinusoid
α = c + A sin t (c, A free in the same hinge range), for the directed efficiency and the
directed speed; then the design curve (the best upward efficiency against γ over [0.1, 10]).
Prints markdown tables with the date and the machine.

    PYTHONPATH=python python benches/gaits.py [--harmonics 3] [--starts 8] [--design-points 9]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time

import numpy as np
import scipy

import twolink
from twolink.optimize import optimize_design, optimize_stroke, stroke_limits


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        if names:
            cpu = names[0]
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}; "
            f"Python {platform.python_version()}, NumPy {np.__version__}, SciPy {scipy.__version__}, "
            f"twolink {twolink.__version__}")


def stroke_text(s) -> str:
    lo, hi, rate = stroke_limits(s)
    terms = [f"{s.c0:.4f}"]
    for k, (a, b) in enumerate(zip(s.a, s.b), start=1):
        if abs(a) > 5e-5:
            terms.append(f"{a:+.4f} cos {k}t".replace("cos 1t", "cos t"))
        if abs(b) > 5e-5:
            terms.append(f"{b:+.4f} sin {k}t".replace("sin 1t", "sin t"))
    return f"α = {' '.join(terms)} (α in [{lo:.3f}, {hi:.3f}], max abs dα/dt {rate:.3f})"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gamma", type=float, default=0.3)
    p.add_argument("--harmonics", type=int, default=3)
    p.add_argument("--starts", type=int, default=8)
    p.add_argument("--design-points", type=int, default=9)
    p.add_argument("--design-starts", type=int, default=4)
    p.add_argument("--speed-max-rate", type=float, default=np.pi,
                   help="the bound on max |dα/dt| for the speed objective (default π, the full-range sinusoid's): "
                   "without one, flapping faster (a sin kt stroke) always wins")
    p.add_argument("--workers", type=int, default=None)
    args = p.parse_args(argv)

    print(f"Measured {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC on {machine()}.")
    print()
    print(f"At γ = {args.gamma:g}, upward (+y, against gravity), K = {args.harmonics}, hinge range [0, 2π) "
          f"(kept 1e-3 rad from its ends); no rate bound for the efficiency, max |dα/dt| <= "
          f"{args.speed_max_rate:.4g} for the speed; {args.starts} SLSQP starts, rtol 1e-8.")
    print()
    print("| objective (upward) | best sinusoid c + A sin t | best gait | ratio | SLSQP status | time |")
    print("|---|---|---|---|---|---|")
    rows = []
    for objective in ("efficiency", "speed"):
        began = time.perf_counter()
        rate = args.speed_max_rate if objective == "speed" else None
        r = optimize_stroke(args.gamma, objective=objective, direction="up", harmonics=args.harmonics,
                            max_rate=rate, starts=args.starts, workers=args.workers)
        spent = time.perf_counter() - began
        fmt = (lambda v: f"E_up = {100 * v:.4f} %") if objective == "efficiency" else (lambda v: f"ŝ_up = {v:.5f} L σ")
        print(f"| {objective} | {fmt(r.sinusoid_value)} (c = {r.sinusoid.c0:.3f}, A = {r.sinusoid.b[0]:.3f}) "
              f"| {fmt(r.value)} | {r.ratio:.3f} | {r.status} ({r.message}) | {spent:.0f} s |")
        rows.append(r)
    print()
    for r in rows:
        c = r.cycle
        print(f"- {r.objective}: {stroke_text(r.stroke)}; (Δx', Δy') = ({c.dx:.4f}, {c.dy:.4f}) L per period, "
              f"E = {100 * c.efficiency:.4f} %")
    print()
    sys.stdout.flush()

    grid = np.geomspace(0.1, 10.0, args.design_points)
    began = time.perf_counter()
    d = optimize_design(grid, objective="efficiency", direction="up", harmonics=args.harmonics,
                        starts=args.design_starts, workers=args.workers)
    spent = time.perf_counter() - began
    print(f"Design curve: the best upward efficiency against γ (K = {args.harmonics}, {args.design_starts} starts "
          f"per γ plus the previous γ's best; {spent:.0f} s in all).")
    print()
    print("| γ | best upward gait E_up | best upward sinusoid E_up | ratio |")
    print("|---|---|---|---|")
    for g, v, s in zip(d.gammas, d.values, d.sinusoid_values):
        print(f"| {g:.3g} | {100 * v:.4f} % | {100 * s:.4f} % | {v / s:.3f} |")
    b = d.best
    print()
    print(f"Best design: γ = {b.gamma:.4g}, E_up = {100 * b.value:.4f} % "
          f"({b.ratio:.3f} × the best upward sinusoid there, {100 * b.sinusoid_value:.4f} %); {stroke_text(b.stroke)}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""twolink against what a Python user would write (benches/scipy_peer.py), in one run.

On a grid of (α0, γ) over α0 ∈ [0.5, 6], γ ∈ [0.1, 10] (log), at the same rtol and atol:
checks that both give the same limit cycle (θ0, Δx', Δy', ⟨P⟩, E, to a tolerance consistent
with rtol) and prints the time per point of each, their ratio, the geometric-mean ratio, and
the ratio for a whole map on all threads (`twolink._core.map_points`, threads=None).

    python benches/vs_scipy.py               # 5 x 5 points
    python benches/vs_scipy.py --quick       # 2 x 2 points, a few seconds
    python benches/vs_scipy.py --rtol 1e-10 --atol 1e-12 --method DOP853

Exit status 1 if any point disagrees or fails to converge. Times are wall-clock; twolink's is
the best (and median) of several timed blocks of many calls, the peer's the best of
--peer-repeats runs.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import scipy_peer  # noqa: E402
import twolink  # noqa: E402
from twolink import _core  # noqa: E402

KEYS = ("theta0", "dx", "dy", "mean_power", "efficiency")


def grid(n_alpha: int, n_gamma: int):
    alphas = np.linspace(0.5, 6.0, n_alpha)
    gammas = np.geomspace(0.1, 10.0, n_gamma)
    return [(float(a0), float(g)) for a0 in alphas for g in gammas]


def time_calls(fn, min_block: float, blocks: int = 5):
    """(best, median) seconds per call of fn(): `blocks` blocks of enough calls to last
    `min_block` seconds each."""
    reps = 1
    while True:
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        dt = time.perf_counter() - t
        if dt >= min_block or reps >= 1 << 20:
            break
        reps = max(2 * reps, int(reps * min_block / max(dt, 1e-9)) + 1)
    per = [dt / reps]
    for _ in range(blocks - 1):
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        per.append((time.perf_counter() - t) / reps)
    return min(per), statistics.median(per)


def difference(ours: dict, peer: dict) -> float:
    """The largest relative difference: θ0 on the scale max(|θ0|, 1), Δx' and Δy' on the scale
    |Δ| (one component may be near zero), ⟨P⟩ and E relative."""
    disp = math.hypot(peer["dx"], peer["dy"])
    scales = {"theta0": max(abs(peer["theta0"]), 1.0), "dx": disp, "dy": disp,
              "mean_power": abs(peer["mean_power"]), "efficiency": abs(peer["efficiency"])}
    return max(abs(ours[k] - peer[k]) / scales[k] for k in KEYS)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rtol", type=float, default=1e-8)
    p.add_argument("--atol", type=float, default=1e-10)
    p.add_argument("--method", default="RK45", help="solve_ivp method of the peer (default RK45)")
    p.add_argument("--quick", action="store_true", help="2 x 2 points and short timing blocks")
    p.add_argument("--n-alpha", type=int, default=5)
    p.add_argument("--n-gamma", type=int, default=5)
    p.add_argument("--peer-repeats", type=int, default=1)
    p.add_argument("--agree", type=float, default=None,
                   help="relative agreement required (default 100 rtol)")
    args = p.parse_args(argv)

    na, ng = (2, 2) if args.quick else (args.n_alpha, args.n_gamma)
    min_block = 0.005 if args.quick else 0.05
    agree = args.agree if args.agree is not None else 100.0 * args.rtol
    pts = grid(na, ng)
    rtol, atol = args.rtol, args.atol

    print(f"twolink {twolink.__version__} vs SciPy solve_ivp ({args.method}) peer: {len(pts)} points, "
          f"alpha0 in [0.5, 6], gamma in [0.1, 10], rtol={rtol:g}, atol={atol:g}, {os.cpu_count()} cores")
    print(f"{'alpha0':>6} {'gamma':>7} {'periods':>7} {'nfev':>13} {'twolink best':>12} {'median':>10}"
          f" {'peer':>10} {'ratio':>8} {'max rel diff':>12}")
    rows = []
    bad = []
    for a0, g in pts:
        c = twolink.limit_cycle(a0, g, rtol=rtol, atol=atol)
        ours = {k: getattr(c, k) for k in KEYS}
        best, med = time_calls(lambda: twolink.limit_cycle(a0, g, rtol=rtol, atol=atol), min_block)
        peer_times = []
        for _ in range(max(1, args.peer_repeats)):
            t = time.perf_counter()
            peer = scipy_peer.limit_cycle(a0, g, rtol=rtol, atol=atol, method=args.method)
            peer_times.append(time.perf_counter() - t)
        tp = min(peer_times)
        diff = difference(ours, peer)
        ok = c.converged and peer["converged"] and diff <= agree
        if not ok:
            bad.append((a0, g, diff, c.message))
        rows.append((a0, g, best, med, tp, diff))
        print(f"{a0:6.3f} {g:7.3f} {c.periods:>3d}/{peer['periods']:<3d} {c.nfev:>6d}/{peer['nfev']:<6d}"
              f" {best * 1e6:10.1f}us {med * 1e6:8.1f}us {tp * 1e3:8.2f}ms {tp / best:8.0f} {diff:12.2e}"
              + ("" if ok else "  DISAGREE"))

    ratios = [tp / best for _, _, best, _, tp, _ in rows]
    geo = math.exp(sum(math.log(x) for x in ratios) / len(ratios))
    peer_mean = sum(r[4] for r in rows) / len(rows)
    ours_mean = sum(r[2] for r in rows) / len(rows)

    # A whole map on all threads: the grid tiled until one call lasts long enough to time.
    a0s = np.array([a for a, _ in pts])
    gs = np.array([g for _, g in pts])
    tiles = max(1, math.ceil((0.05 if args.quick else 0.5) / (ours_mean * len(pts))))
    A, G = np.tile(a0s, tiles), np.tile(gs, tiles)

    def run_map():
        return _core.map_points(A, G, "sinusoid", [], drag_ratio=0.5, kinematics_name="closed_form",
                                rtol=rtol, atol=atol, max_periods=60, threads=None)

    m = run_map()
    map_diff = max(abs(m["theta0"][i] - twolink.limit_cycle(a0s[i], gs[i], rtol=rtol, atol=atol).theta0)
                   for i in range(len(pts)))
    map_times = []
    for _ in range(3):
        t = time.perf_counter()
        run_map()
        map_times.append((time.perf_counter() - t) / len(A))
    map_per_point = min(map_times)

    worst = max(r[5] for r in rows)
    print(f"geometric-mean ratio (peer / twolink, one thread): {geo:.0f}x; "
          f"mean per point: twolink {ours_mean * 1e6:.1f}us, peer {peer_mean * 1e3:.2f}ms")
    print(f"whole map on all threads (map_points, threads=None, {len(A)} points): {map_per_point * 1e6:.1f}us "
          f"per point, peer / map = {peer_mean / map_per_point:.0f}x (map vs single-call theta0 "
          f"difference {map_diff:.1e})")
    if bad or map_diff > 0.0:
        for a0, g, diff, msg in bad:
            print(f"DISAGREE at alpha0={a0:g} gamma={g:g}: max rel diff {diff:.2e} > {agree:.1e} {msg}")
        if map_diff > 0.0:
            print("DISAGREE: map_points and limit_cycle give different results")
        return 1
    print(f"agreement: all {len(pts)} points agree to {agree:.1e} (worst {worst:.2e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

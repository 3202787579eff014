"""The default map (120 x 120 points, `twolink map`'s grid) on Dask worker processes.

Runs the map locally on one thread (the reference, also checked bitwise against every Dask
run), then on a `LocalCluster(processes=True)` of 1 and 2 worker processes with one thread
each, for several tile sizes, and prints per run the wall time and the speed-up over one
worker; then the per-tile overhead (serialisation, scheduling, result assembly), the slope of
a least-squares line through (number of tiles, wall time on one worker), and the fixed cost
(its intercept minus the local one-thread time).

    python benches/dask_scaling.py                 # tiles 64, 256, 1024
    python benches/dask_scaling.py --tiles 256 --repeats 3

Times are the best of --repeats runs (wall clock). Nothing is asserted about speed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import twolink


def _best(f, repeats):
    best, out = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=120, help="grid points per axis (default 120)")
    p.add_argument("--tiles", type=lambda s: [int(x) for x in s.split(",")], default=[64, 256, 1024])
    p.add_argument("--repeats", type=int, default=2)
    args = p.parse_args(argv)
    import distributed

    a, g = np.linspace(0.05, 6.0, args.n), np.geomspace(0.1, 10.0, args.n)
    local, ref = _best(lambda: twolink.efficiency_map(a, g, threads=1, progress=False), args.repeats)
    n = a.size * g.size
    print(f"default map {args.n} x {args.n} = {n} points; local, 1 thread: {local:.3f} s ({local / n * 1e6:.1f} us a point)")
    print(f"{'tile':>6} {'tiles':>6} {'1 worker s':>11} {'2 workers s':>12} {'speed-up':>9}")
    counts, one = [], []
    clusters = {}
    try:
        for k in (1, 2):
            cluster = distributed.LocalCluster(n_workers=k, threads_per_worker=1, processes=True, dashboard_address=None)
            clusters[k] = (cluster, distributed.Client(cluster))
        for tile in args.tiles:
            walls = {}
            for k, (_, client) in clusters.items():
                ex = client.get_executor(pure=False)  # no reuse of an earlier run's results
                walls[k], m = _best(lambda: twolink.efficiency_map(a, g, threads=1, progress=False, executor=ex, tile=tile),
                                    args.repeats)
                if not all(np.array_equal(getattr(m, c), getattr(ref, c), equal_nan=True)
                           for c in ("efficiency", "theta0", "status")):
                    raise SystemExit(f"tile {tile}, {k} workers: the map differs from the local one")
            tiles = -(-n // tile)
            print(f"{tile:>6} {tiles:>6} {walls[1]:>11.3f} {walls[2]:>12.3f} {walls[1] / walls[2]:>9.2f}")
            counts.append(tiles)
            one.append(walls[1])
        if len(set(counts)) > 1:
            slope, intercept = np.polyfit(counts, one, 1)
            print(f"per-tile overhead {slope * 1e3:.2f} ms; fixed cost of a run {intercept - local:.3f} s")
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()


if __name__ == "__main__":
    main()

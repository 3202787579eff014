"""Memory of a sweep: peak resident memory of an N-point `twolink.sweep`, per point.

    python benches/sweep_memory.py                          # 10^6 points in memory (1000 x 1000)
    python benches/sweep_memory.py --points 1e7 --store /tmp/s.zarr --seconds 120
                                                            # into a store; stop after 120 s

Prints the resident set size after the imports and a warm-up sweep (the baseline), the peak
during the sweep (the maximum of getrusage's ru_maxrss and of samples every 0.2 s), their
difference per point, the result's own bytes per point (in memory), and with a store the
resident size sampled over time (flat: bounded whatever the size). --seconds stops the sweep
with a KeyboardInterrupt (as Ctrl-C), which keeps every chunk written; running the same
command again resumes. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import signal
import threading
import time

import numpy as np


def rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _stored(store, total) -> int:
    """Points in the finished chunks of a store (about: whole chunks), 0 if there is none."""
    if not store or not os.path.exists(os.path.join(store, "zarr.json")):
        return 0
    import zarr

    root = zarr.open_group(store, mode="r")
    return min(total, int(root["chunk_done"][:].sum()) * math.prod(root["status"].chunks))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=float, default=1e6, help="points (a square alpha0 x gamma grid; default 1e6)")
    p.add_argument("--store", default=None, help="a Zarr store path (default: in memory)")
    p.add_argument("--seconds", type=float, default=None, help="stop after this long (Ctrl-C semantics)")
    p.add_argument("--threads", type=int, default=None)
    args = p.parse_args(argv)
    import twolink

    n = int(round(math.sqrt(args.points)))
    a, g = np.linspace(0.05, 6.0, n), np.geomspace(0.1, 10.0, n)
    twolink.sweep(alpha0=a[:4], gamma=g[:4], progress=False)  # warm-up: every import, pools
    if args.store:
        import xarray  # noqa: F401  -- imported by open_sweep: part of the baseline
    before = _stored(args.store, n * n)
    base = rss()
    samples, stop = [], threading.Event()

    def watch():
        t0 = time.monotonic()
        while not stop.wait(0.2):
            samples.append((time.monotonic() - t0, rss()))

    threading.Thread(target=watch, daemon=True).start()
    if args.seconds:
        signal.signal(signal.SIGALRM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))
        signal.setitimer(signal.ITIMER_REAL, args.seconds)
    t = time.perf_counter()
    out, interrupted = None, False
    try:
        out = twolink.sweep(alpha0=a, gamma=g, store=args.store, threads=args.threads, progress=True)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - t
    signal.setitimer(signal.ITIMER_REAL, 0)
    stop.set()
    peak = max([resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024] + [s for _, s in samples])
    done = _stored(args.store, n * n) if args.store else n * n
    print(f"{n} x {n} = {n * n:,} points{' into ' + args.store if args.store else ' in memory'}; "
          f"{'stopped after' if interrupted else 'took'} {wall:.1f} s ({done:,} points done, {done - before:,} in this "
          f"run, {wall / max(done - before, 1) * 1e6:.1f} us a point)")
    print(f"resident memory: baseline {base / 1e6:.0f} MB, peak {peak / 1e6:.0f} MB, "
          f"peak - baseline {(peak - base) / 1e6:.0f} MB = {(peak - base) / (n * n):.0f} bytes a point of the sweep")
    if out is not None and not args.store:
        print(f"the result's arrays: {out.nbytes / out.status.size:.0f} bytes a point ({len(out.data)} columns)")
    if args.store and samples:
        picks = samples[:: max(1, len(samples) // 8)]
        print("resident memory over time: " + ", ".join(f"{t:.0f} s {r / 1e6:.0f} MB" for t, r in picks))


if __name__ == "__main__":
    main()

"""Wall time of the default `twolink map` (120 x 120 points, the figure and the data), end to end.

    python benches/map_wall.py                     # 7 runs of `python -m twolink map` in a scratch directory
    python benches/map_wall.py --runs 9 --against /work/main/python   # alternating with another checkout

Each run is a fresh interpreter (`python -m twolink map`, the progress bar on stderr, as a user
runs it), timed from the parent; runs alternate between this checkout and --against (another
PYTHONPATH), so both see the same load. The runs read and write bytecode (__pycache__) as an
installed package has it (pip compiles it), even where the environment sets
PYTHONDONTWRITEBYTECODE, and one untimed run per checkout comes first to write it. Prints best, median and range of the wall time and the
median CPU time (user + system, every thread) per checkout, and one
in-process breakdown (imports, sweep, data file, figure) of this checkout. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "python"

BREAKDOWN = r"""
import time
t0 = time.perf_counter()
import numpy
t1 = time.perf_counter()
from twolink.cli import DEFAULT_ALPHA0, DEFAULT_GAMMA, grid
from twolink.maps import efficiency_map
t2 = time.perf_counter()
a, g = grid(DEFAULT_ALPHA0, allow_log=False), grid(DEFAULT_GAMMA)
m = efficiency_map(a, g, progress=False)
t3 = time.perf_counter()
m.save("b.npz")
t4 = time.perf_counter()
from twolink.plot._render import save, warm_up
warm_up((a, g))
t5 = time.perf_counter()
from twolink.plot.fig4 import efficiency_map as draw
fig = draw(m)
t6 = time.perf_counter()
save(fig, "b.png", dpi=150, in_two=True)
t7 = time.perf_counter()
print(f"numpy {t1 - t0:.3f} s, twolink {t2 - t1:.3f} s, sweep {t3 - t2:.3f} s, npz {t4 - t3:.3f} s, "
      f"matplotlib import and the figure's frame {t5 - t4:.3f} s, drawing {t6 - t5:.3f} s, "
      f"rendering (two processes) and writing {t7 - t6:.3f} s (one after another, no overlap)")
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _environment(pythonpath: str) -> dict:
    """The runs' environment: this one, with ``pythonpath`` and bytecode allowed."""
    env = dict(os.environ, PYTHONPATH=pythonpath)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def once(pythonpath: str, where: str) -> tuple[float, float]:
    """(wall, CPU) seconds of one `python -m twolink map`."""
    env = _environment(pythonpath)
    cpu, began = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "twolink", "map"], cwd=where, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - began, _children_cpu() - cpu


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=7)
    p.add_argument("--against", default=None, metavar="PYTHONPATH", help="another checkout's python/ directory")
    args = p.parse_args()
    paths = {"this checkout": str(HERE)}
    if args.against:
        paths["against"] = args.against
    times = {k: [] for k in paths}
    with tempfile.TemporaryDirectory() as where:
        for path in paths.values():  # untimed: writes the bytecode, fills the file cache
            once(path, where)
        for _ in range(args.runs):
            for k, path in paths.items():
                times[k].append(once(path, where))
        for k, runs in times.items():
            ts, cpu = [w for w, _ in runs], [c for _, c in runs]
            print(f"{k} ({paths[k]}): wall best {min(ts):.2f} s, median {statistics.median(ts):.2f} s, "
                  f"range {min(ts):.2f}-{max(ts):.2f} s over {len(ts)} runs; CPU (all threads) median "
                  f"{statistics.median(cpu):.2f} s")
        subprocess.run([sys.executable, "-c", BREAKDOWN], cwd=where, env=_environment(str(HERE)), check=True)


if __name__ == "__main__":
    main()

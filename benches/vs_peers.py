"""twolink against the strongest peers, side by side on one pinned core (issue 12).

`taskset -c 0 python benches/vs_peers.py [--reps R] [--scipy-map-every K]`; unpinned with
`--threads-only` for the 2-thread map.

The problem: the paper's swimmer (drag ratio 1/2), the limit cycle and its θ0, Δx', Δy', ⟨P⟩
and efficiency, at rtol 1e-8, atol 1e-10, on the 25 points α0 ∈ linspace(0.5, 6, 5) ×
γ ∈ geomspace(0.1, 10, 5) ("per point": their total / 25) and on the 30×30 map α0 =
linspace(0.2, 6, 30) × γ = geomspace(0.1, 10, 30). Peers (optional: `pip install '.[peers]'`;
each one that is missing is skipped with the reason):

- numba + numbalsoda DOP853: a `cfunc` right-hand side, Newton on the period map in @njit code
  (numbalsoda builds from source and needs a Fortran compiler: `apt-get install gfortran`);
- numba, a hand-written @njit Dormand-Prince 5(4) with Newton on the period map;
- JAX + diffrax Dopri5, float64, the whole Newton iteration jit-compiled and vmapped over the
  points;
- SciPy solve_ivp RK45 (`benches/scipy_peer.py`; the map is timed on every K-th point and
  scaled, since it takes minutes).

Every peer runs Newton on θ(0) ↦ θ(2π) with the Floquet multiplier from ln μ = ∫ ∂C_θ/∂θ dt,
stopping at |step| ≤ rtol·max(1, |θ0|) + atol, then one period for the figures. Compile time is
excluded from the timings and reported. The timings run in R rounds, each timing every peer
once (SciPy in the first only) with twolink auto timed again after each: this VM's speed
changes by up to 1.7× within seconds (its host shares the core: CPU time varies as much as
wall time), so a ratio of two best-of-R times depends on which peer was lucky. Times are the
best of the R rounds; each ratio is the median over the rounds of the peer's time over
twolink auto's just before and just after it (with the range of the map's). "agrees" is the
largest difference from twolink auto over all points (θ0 absolute, ŝ, ⟨P⟩, E relative).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import twolink  # noqa: E402
from twolink import _core  # noqa: E402

TAU = 2.0 * math.pi
RTOL, ATOL = 1e-8, 1e-10
KEYS = ("theta0", "mean_speed", "mean_power", "efficiency")


def points25():
    a, g = np.meshgrid(np.linspace(0.5, 6.0, 5), np.geomspace(0.1, 10.0, 5), indexing="ij")
    return a.ravel(), g.ravel()


def map30():
    a, g = np.meshgrid(np.linspace(0.2, 6.0, 30), np.geomspace(0.1, 10.0, 30), indexing="ij")
    return a.ravel(), g.ravel()


def best_of(fn, reps):
    out, best = None, math.inf
    for _ in range(reps):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def figures(theta0, dx, dy, work):
    """The figures every peer reports, from θ0 and the period's Δx', Δy' and work."""
    speed = np.hypot(dx, dy) / TAU
    power = np.asarray(work) / TAU
    return {"theta0": np.asarray(theta0), "mean_speed": speed, "mean_power": power, "efficiency": speed * speed / power}


def difference(ours, peer):
    worst = 0.0
    for k in KEYS:
        a, b = np.asarray(ours[k], float), np.asarray(peer[k], float)
        d = np.abs(a - b) if k == "theta0" else np.abs(a - b) / np.abs(a)
        worst = max(worst, float(np.nanmax(np.where(np.isfinite(d), d, np.inf))))
    return worst


# --- twolink ---------------------------------------------------------------------------------

def twolink_runner(integrator, threads=1):
    def run(a, g):
        c = _core.map_points(np.ascontiguousarray(a), np.ascontiguousarray(g), "sinusoid", [], drag_ratio=0.5,
                             kinematics_name="closed_form", rtol=RTOL, atol=ATOL, max_periods=60,
                             threads=threads, integrator_name=integrator)
        return {k: c[k] for k in KEYS}
    return run


# --- numba peers -----------------------------------------------------------------------------

def numba_peers():
    """(hand-written Dormand-Prince runner, numbalsoda runner or the reason it is missing)."""
    import numba as nb
    from numba import njit

    @njit(inline="always")
    def model(t, th, a0, g):
        """α, α̇, C_θ, ∂C_θ/∂θ, b(α) α̇, and the dissipated power (Eq. 3-5 at η∥/η⊥ = 1/2)."""
        al = 0.5 * a0 * (1.0 + math.sin(t))
        ad = 0.5 * a0 * math.cos(t)
        ca = math.cos(al)
        sh, ch = math.sin(0.5 * al), math.cos(0.5 * al)
        k = 3.0 * g * (3.0 + ca) / (3.0 - ca)
        sp, cp = math.sin(0.5 * al - th), math.cos(0.5 * al - th)
        return al, ad, k * sp, -k * cp, sh, ch, ca

    @njit(inline="always")
    def full(t, y, a0, g, out):
        th = y[0]
        al, ad, ct, _, sh, ch, ca = model(t, th, a0, g)
        aa = sh / (3.0 - ca)
        rr = 2.0 * ch / (3.0 + ca)
        bb = aa - sh * sh * sh / (2.0 * (1.0 + ch * ch) ** 2)
        sth, cth = math.sin(th), math.cos(th)
        vx = -sth * aa * ad + rr * ct * cth
        vy = cth * aa * ad + rr * ct * sth
        p = 0.0
        for sign in (-1.0, 1.0):
            phi = th + sign * 0.5 * al
            ux, uy = -math.sin(phi), math.cos(phi)
            vn = -vx * uy + vy * ux
            vu = vx * ux + vy * uy
            w = ct + sign * 0.5 * ad
            p += vn * vn + vn * w + w * w / 3.0 + 0.5 * vu * vu
        out[0] = ct
        out[1] = -sth * bb * ad
        out[2] = cth * bb * ad
        out[3] = p

    @njit(inline="always")
    def rotation(t, y, a0, g, out):
        _, _, ct, dct, _, _, _ = model(t, y[0], a0, g)
        out[0] = ct
        out[1] = dct

    def make_dopri(f):
        # Dormand & Prince (1980) 5(4), FSAL, Hairer's controller (safety 0.9, factor in [0.2, 10]).
        c2, c3, c4, c5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
        a21 = 1 / 5
        a31, a32 = 3 / 40, 9 / 40
        a41, a42, a43 = 44 / 45, -56 / 15, 32 / 9
        a51, a52, a53, a54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
        a61, a62, a63, a64, a65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
        b1, b3, b4, b5, b6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
        e1, e3, e4, e5, e6, e7 = 71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40

        @njit
        def period(y0, a0, g, rtol, atol, h):
            n = y0.size
            y = y0.copy()
            k = np.empty((7, n))
            tmp = np.empty(n)
            ynew = np.empty(n)
            t = 0.0
            f(t, y, a0, g, k[0])
            nfev = 1
            while t < TAU:
                if t + h > TAU:
                    h = TAU - t
                for i in range(n):
                    tmp[i] = y[i] + h * a21 * k[0, i]
                f(t + c2 * h, tmp, a0, g, k[1])
                for i in range(n):
                    tmp[i] = y[i] + h * (a31 * k[0, i] + a32 * k[1, i])
                f(t + c3 * h, tmp, a0, g, k[2])
                for i in range(n):
                    tmp[i] = y[i] + h * (a41 * k[0, i] + a42 * k[1, i] + a43 * k[2, i])
                f(t + c4 * h, tmp, a0, g, k[3])
                for i in range(n):
                    tmp[i] = y[i] + h * (a51 * k[0, i] + a52 * k[1, i] + a53 * k[2, i] + a54 * k[3, i])
                f(t + c5 * h, tmp, a0, g, k[4])
                for i in range(n):
                    tmp[i] = y[i] + h * (a61 * k[0, i] + a62 * k[1, i] + a63 * k[2, i] + a64 * k[3, i] + a65 * k[4, i])
                f(t + h, tmp, a0, g, k[5])
                for i in range(n):
                    ynew[i] = y[i] + h * (b1 * k[0, i] + b3 * k[2, i] + b4 * k[3, i] + b5 * k[4, i] + b6 * k[5, i])
                f(t + h, ynew, a0, g, k[6])
                nfev += 6
                err = 0.0
                for i in range(n):
                    e = h * (e1 * k[0, i] + e3 * k[2, i] + e4 * k[3, i] + e5 * k[4, i] + e6 * k[5, i] + e7 * k[6, i])
                    sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
                    err += (e / sc) ** 2
                err = math.sqrt(err / n)
                if err <= 1.0:
                    t += h
                    y[:] = ynew
                    k[0, :] = k[6]
                    fac = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err ** -0.2))
                else:
                    fac = max(0.2, 0.9 * err ** -0.2)
                h *= fac
            return y, nfev

        return period

    period_rot = make_dopri(rotation)
    period_full = make_dopri(full)

    @njit
    def newton(a0, g, rtol, atol, integrate_map, integrate_full):
        kk = 6.0 * g
        th = a0 / 4.0 - a0 * kk / (4.0 * (1.0 + kk * kk))
        nfev = 0
        for _ in range(60):
            y, nf = integrate_map(th, a0, g, rtol, atol)
            nfev += nf
            f = y[0] - th
            mu = math.exp(y[1])
            step = f / (1.0 - mu) if (mu < 1.0 and abs(f / (1.0 - mu)) <= 1.0) else f
            th += step
            if abs(step) <= rtol * max(1.0, abs(th)) + atol:
                break
        y, nf = integrate_full(th, a0, g, rtol, atol)
        return th, y[1], y[2], y[3], nfev + nf

    @njit
    def dp_map(th, a0, g, rtol, atol):
        return period_rot(np.array([th, 0.0]), a0, g, rtol, atol, 1e-2)

    @njit
    def dp_full(th, a0, g, rtol, atol):
        return period_full(np.array([th, 0.0, 0.0, 0.0]), a0, g, rtol, atol, 1e-2)

    @njit
    def dp_points(a, g, rtol, atol):
        out = np.empty((a.size, 5))
        for i in range(a.size):
            th, dx, dy, w, nf = newton(a[i], g[i], rtol, atol, dp_map, dp_full)
            out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4] = th, dx, dy, w, nf
        return out

    def run_dp(a, g):
        o = dp_points(np.ascontiguousarray(a), np.ascontiguousarray(g), RTOL, ATOL)
        return figures(o[:, 0], o[:, 1], o[:, 2], o[:, 3]) | {"nfev": o[:, 4]}

    try:
        from numbalsoda import dop853
    except ImportError as e:
        return run_dp, f"numbalsoda missing ({e}); `pip install numbalsoda` (needs gfortran)"

    sig = nb.types.void(nb.types.double, nb.types.CPointer(nb.types.double), nb.types.CPointer(nb.types.double),
                        nb.types.CPointer(nb.types.double))

    @nb.cfunc(sig)
    def rhs_map(t, u, du, p):
        _, _, ct, dct, _, _, _ = model(t, u[0], p[0], p[1])
        du[0] = ct
        du[1] = dct

    @nb.cfunc(sig)
    def rhs_full(t, u, du, p):
        y = nb.carray(u, 4)
        out = nb.carray(du, 4)
        full(t, y, p[0], p[1], out)

    map_ptr, full_ptr = rhs_map.address, rhs_full.address
    ends = np.array([0.0, TAU])

    @njit
    def ls_map(th, a0, g, rtol, atol):
        usol, _ = dop853(map_ptr, np.array([th, 0.0]), ends, data=np.array([a0, g]), rtol=rtol, atol=atol)
        return usol[-1], 0

    @njit
    def ls_full(th, a0, g, rtol, atol):
        usol, _ = dop853(full_ptr, np.array([th, 0.0, 0.0, 0.0]), ends, data=np.array([a0, g]), rtol=rtol, atol=atol)
        return usol[-1], 0

    @njit
    def ls_points(a, g, rtol, atol):
        out = np.empty((a.size, 4))
        for i in range(a.size):
            th, dx, dy, w, _ = newton(a[i], g[i], rtol, atol, ls_map, ls_full)
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = th, dx, dy, w
        return out

    def run_ls(a, g):
        o = ls_points(np.ascontiguousarray(a), np.ascontiguousarray(g), RTOL, ATOL)
        return figures(o[:, 0], o[:, 1], o[:, 2], o[:, 3])

    return run_dp, run_ls


# --- JAX + diffrax ---------------------------------------------------------------------------

def jax_peer():
    import jax
    jax.config.update("jax_enable_x64", True)
    import diffrax
    import jax.numpy as jnp

    def model(t, th, a0, g):
        al = 0.5 * a0 * (1.0 + jnp.sin(t))
        ad = 0.5 * a0 * jnp.cos(t)
        ca = jnp.cos(al)
        k = 3.0 * g * (3.0 + ca) / (3.0 - ca)
        return al, ad, ca, k * jnp.sin(0.5 * al - th), -k * jnp.cos(0.5 * al - th)

    def f_map(t, y, args):
        _, _, _, ct, dct = model(t, y[0], *args)
        return jnp.stack([ct, dct])

    def f_full(t, y, args):
        a0, g = args
        th = y[0]
        al, ad, ca, ct, _ = model(t, th, a0, g)
        sh, ch = jnp.sin(0.5 * al), jnp.cos(0.5 * al)
        aa = sh / (3.0 - ca)
        rr = 2.0 * ch / (3.0 + ca)
        bb = aa - sh ** 3 / (2.0 * (1.0 + ch * ch) ** 2)
        sth, cth = jnp.sin(th), jnp.cos(th)
        vx = -sth * aa * ad + rr * ct * cth
        vy = cth * aa * ad + rr * ct * sth
        p = 0.0
        for sign in (-1.0, 1.0):
            phi = th + sign * 0.5 * al
            ux, uy = -jnp.sin(phi), jnp.cos(phi)
            vn = -vx * uy + vy * ux
            vu = vx * ux + vy * uy
            w = ct + sign * 0.5 * ad
            p = p + vn * vn + vn * w + w * w / 3.0 + 0.5 * vu * vu
        return jnp.stack([ct, -sth * bb * ad, cth * bb * ad, p])

    solver = diffrax.Dopri5()
    ctrl = diffrax.PIDController(rtol=RTOL, atol=ATOL)

    def period(f, y0, args):
        s = diffrax.diffeqsolve(diffrax.ODETerm(f), solver, 0.0, TAU, 1e-2, y0, args=args,
                                stepsize_controller=ctrl, max_steps=200_000, saveat=diffrax.SaveAt(t1=True))
        return s.ys[-1]

    def one(a0, g):
        kk = 6.0 * g
        th0 = a0 / 4.0 - a0 * kk / (4.0 * (1.0 + kk * kk))

        def cond(s):
            _, step, i = s
            return (jnp.abs(step) > RTOL * jnp.maximum(1.0, jnp.abs(s[0])) + ATOL) & (i < 60)

        def body(s):
            th, _, i = s
            y = period(f_map, jnp.stack([th, 0.0]), (a0, g))
            f = y[0] - th
            mu = jnp.exp(y[1])
            newton = f / (1.0 - mu)
            step = jnp.where((mu < 1.0) & (jnp.abs(newton) <= 1.0), newton, f)
            return th + step, step, i + 1

        th, _, _ = jax.lax.while_loop(cond, body, (th0, jnp.inf, 0))
        y = period(f_full, jnp.stack([th, 0.0, 0.0, 0.0]), (a0, g))
        return jnp.stack([th, y[1], y[2], y[3]])

    batch = jax.jit(jax.vmap(one))

    def run(a, g):
        o = np.asarray(batch(jnp.asarray(a), jnp.asarray(g)).block_until_ready())
        return figures(o[:, 0], o[:, 1], o[:, 2], o[:, 3])

    return run


# --- SciPy -----------------------------------------------------------------------------------

def scipy_run(a, g):
    import scipy_peer
    rs = [scipy_peer.limit_cycle(float(x), float(y), rtol=RTOL, atol=ATOL) for x, y in zip(a, g)]
    return {k: np.array([r[k] for r in rs]) for k in KEYS}


def default_map():
    """The default `twolink map`'s grid (120 × 120)."""
    from twolink.cli import DEFAULT_ALPHA0, DEFAULT_GAMMA, grid
    a, g = np.meshgrid(grid(DEFAULT_ALPHA0, allow_log=False), grid(DEFAULT_GAMMA), indexing="ij")
    return a.ravel(), g.ravel()


def threads_1_2(points, reps):
    """The map on one and on two threads in interleaved rounds: the best times, and the
    median over the rounds of one thread's time over two threads' (timed one after the
    other, so that both see the same machine)."""
    t1 = t2 = math.inf
    ratios, busy = [], []
    for _ in range(reps):
        a = best_of(lambda: twolink_runner("auto", threads=1)(*points), 1)[0]
        cpu = time.process_time()
        b = best_of(lambda: twolink_runner("auto", threads=2)(*points), 1)[0]
        busy.append((time.process_time() - cpu) / (2 * b))
        t1, t2 = min(t1, a), min(t2, b)
        ratios.append(a / b)
    return t1, t2, float(np.median(ratios)), float(np.median(busy))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5, help="runs of each timing; the best counts")
    ap.add_argument("--scipy-map-every", type=int, default=10, help="SciPy's map on every K-th point, scaled")
    ap.add_argument("--threads-only", action="store_true", help="only the 1- and 2-thread map (run unpinned)")
    args = ap.parse_args(argv)
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    print(f"# twolink {twolink.__version__} vs peers, rtol {RTOL:g}, atol {ATOL:g}; {platform.machine()}, "
          f"Python {platform.python_version()}, CPUs allowed {cpus}")
    p25, m30 = points25(), map30()
    reps = args.reps
    if args.threads_only:
        for label, pts in (("30×30", m30), ("120×120 (the default map)", default_map())):
            t1, t2, q, busy = threads_1_2(pts, reps)
            print(f"map {label}, auto: 1 thread {t1 * 1e3:.1f} ms, 2 threads {t2 * 1e3:.1f} ms (best of {reps}); "
                  f"2 threads {q:.2f}× faster (median of the rounds' ratios), both cores {100 * busy:.0f}% busy "
                  "(CPU time / 2 × wall)")
        return 0
    ref = {}
    rows = []  # (name, per point s, map s, agreement, compile s, note)

    # Every peer is set up (compiled, its answers compared) first; then the timings run in
    # rounds, each round timing every peer once, and each peer's best round counts. This VM's
    # speed changes by up to 1.7x from one minute to the next (its host shares the core), so
    # peers timed one after another would each see a different machine; interleaved, they
    # see the same ones.
    peers = []  # (name, run, compiled, map_every, note, replicate, first call s)

    def setup(name, run, compiled=True, map_every=1, note="", replicate=1):
        t0 = time.perf_counter()
        run(p25[0][:1], p25[1][:1])
        first = time.perf_counter() - t0
        peers.append((name, run, compiled, map_every, note, replicate, first))

    setup("twolink auto", twolink_runner("auto"), compiled=False, replicate=20)
    setup("twolink dopri5", twolink_runner("dopri5"), compiled=False, replicate=20)
    try:
        run_dp, run_ls = numba_peers()
    except ImportError as e:
        run_dp, run_ls = None, f"numba missing ({e})"
    if callable(run_ls):
        setup("numba + numbalsoda DOP853", run_ls)
    else:
        print(f"  skipped numbalsoda: {run_ls}")
    if run_dp is not None:
        setup("numba @njit Dormand-Prince 5(4)", run_dp)
    else:
        print(f"  skipped numba Dormand-Prince: {run_ls}")
    try:
        run_jax = jax_peer()
    except ImportError as e:
        print(f"  skipped JAX + diffrax: {e}")
    else:
        setup("JAX + diffrax Dopri5 (jit + vmap)", run_jax)
    try:
        import scipy  # noqa: F401
    except ImportError as e:
        print(f"  skipped SciPy: {e}")
    else:
        k = args.scipy_map_every
        setup("SciPy solve_ivp RK45", scipy_run, compiled=False, map_every=k,
              note=f"map timed on every {k}th point, ×{k}" if k > 1 else "")

    def per_point(name, run, replicate):
        # twolink's per point: the 25 points ×20 in one map_points call, amortising the
        # call's start (its watcher thread and pool, ~0.1 ms); 25 separate limit_cycle calls are timed below.
        if replicate > 1:
            t, out = best_of(lambda: run(np.tile(p25[0], replicate), np.tile(p25[1], replicate)), 1)
            return t / replicate / 25, {k: v[:25] for k, v in out.items()}
        t, out = best_of(lambda: run(*p25), 1)
        return t / 25, out

    best = {}
    outputs = {}
    paired = {}  # name -> [(per point ratio, map ratio)], one per round
    auto_name, auto_run, *_, auto_rep, _ = peers[0]

    def timed(name, run, map_every, replicate):
        t_pt, out_p = per_point(name, run, replicate)
        sub = (m30[0][::map_every], m30[1][::map_every])
        t_map, out_m = best_of(lambda: run(*sub), 1)
        t_map *= map_every
        b = best.setdefault(name, [math.inf, math.inf])
        b[0], b[1] = min(b[0], t_pt), min(b[1], t_map)
        outputs[name] = (out_p, out_m)
        return t_pt, t_map

    for r in range(reps):
        before = timed(auto_name, auto_run, 1, auto_rep)
        for name, run, compiled, map_every, note, replicate, first in peers[1:]:
            slow = map_every > 1  # SciPy: one round is enough (its ratios are in the thousands)
            if slow and r > 0:
                continue
            t_pt, t_map = timed(name, run, map_every, replicate)
            after = timed(auto_name, auto_run, 1, auto_rep)
            # The peer against twolink auto timed just before and just after it.
            paired.setdefault(name, []).append((t_pt / math.sqrt(before[0] * after[0]),
                                                t_map / math.sqrt(before[1] * after[1])))
            before = after
    for name, run, compiled, map_every, note, replicate, first in peers:
        t_pt, t_map = best[name]
        out_p, out_m = outputs[name]
        if not ref:
            ref["p"], ref["m"] = out_p, out_m
            agree = 0.0
        else:
            agree = max(difference(ref["p"], out_p),
                        difference({k: v[::map_every] for k, v in ref["m"].items()}, out_m))
        compile_s = max(0.0, first - t_pt) if compiled else 0.0
        rows.append((name, t_pt, t_map, agree, compile_s, note))
        print(f"  {name}: {t_pt * 1e3:.4f} ms per point, map {t_map * 1e3:.1f} ms, agrees to {agree:.1e}",
              flush=True)
    print(f"  (best of {reps} interleaved rounds; SciPy timed in one)")
    ratio = {name: (float(np.median([q[0] for q in v])), float(np.median([q[1] for q in v])),
                    min(q[1] for q in v), max(q[1] for q in v)) for name, v in paired.items()}

    # The Python call: 25 separate twolink.limit_cycle calls, and the overhead on one cheap
    # point (α0 = 0.5, γ = 1): the call less the Rust work (map_points over 2000 copies).
    a, g = p25
    one = np.full(2000, 0.5), np.full(2000, 1.0)
    t_calls = t_work = t_one = math.inf
    overheads = []
    for _ in range(max(reps, 9)):  # interleaved, as above; the median of the rounds' differences
        t_calls = min(t_calls, best_of(lambda: [twolink.limit_cycle(float(x), float(y), rtol=RTOL, atol=ATOL)
                                                for x, y in zip(a, g)], 1)[0])
        w = best_of(lambda: twolink_runner("auto")(*one), 1)[0]
        o = best_of(lambda: [twolink.limit_cycle(0.5, 1.0, rtol=RTOL, atol=ATOL) for _ in range(2000)], 1)[0]
        t_work, t_one = min(t_work, w), min(t_one, o)
        overheads.append((o - w) / 2000)
    overhead = float(np.median(overheads))
    # SciPy against twolink point by point: the geometric mean of the 25 ratios.
    geo = None
    if any(r[0].startswith("SciPy") for r in rows):
        import scipy_peer
        ratios = []
        for x, y in zip(a, g):
            x, y = float(x), float(y)
            ours_t, _ = best_of(lambda: [twolink.limit_cycle(x, y, rtol=RTOL, atol=ATOL) for _ in range(20)], 3)
            peer_t, _ = best_of(lambda: scipy_peer.limit_cycle(x, y, rtol=RTOL, atol=ATOL), 1)
            ratios.append(peer_t / (ours_t / 20))
        geo = (math.exp(np.mean(np.log(ratios))), min(ratios), max(ratios))
    two = len(cpus) >= 2
    if two:
        t1, t2, q2, _ = threads_1_2(m30, reps)
    ours = rows[0]
    compiled = [r for r in rows[2:] if not r[0].startswith("SciPy") and r[3] <= 1e-6]
    print()
    print("| peer (one thread) | per point | map 30×30 | twolink auto is faster by (point / map) "
          "| map ratio's range | agrees with twolink | compile |")
    print("|---|---|---|---|---|---|---|")
    for name, pt, mp, agree, comp, note in rows:
        if name == "twolink auto":
            ratio_s = range_s = agree_s = "—"
        else:
            q = ratio[name]
            ratio_s = f"{q[0]:.1f}× / {q[1]:.1f}×"
            range_s = f"{q[2]:.1f}–{q[3]:.1f}×" if len(paired[name]) > 1 else "one round"
            agree_s = f"{agree:.0e}"
        comp_s = f"{comp:.1f} s" if comp > 0 else ""
        extra = f" ({note})" if note else ""
        print(f"| {name}{extra} | {pt * 1e3:.3f} ms | {mp * 1e3:.0f} ms | {ratio_s} | {range_s} | {agree_s} | {comp_s} |")
    print(f"(times: the best of {reps} rounds; ratios: the median over the rounds of the peer's time over "
          "twolink auto's timed just before and just after it)")
    if compiled:
        f = min(compiled, key=lambda r: ratio[r[0]][0])
        fm = min(compiled, key=lambda r: ratio[r[0]][1])
        print(f"\nfastest agreeing compiled peer: per point {f[0]} ({ratio[f[0]][0]:.1f}×), "
              f"map {fm[0]} ({ratio[fm[0]][1]:.1f}×)")
    dp = [r for r in rows if r[0].startswith("numba @njit")]
    if dp:
        d, o = ratio[dp[0][0]], ratio[rows[1][0]]
        print(f"twolink dopri5 / numba Dormand-Prince (paired medians): per point {o[0] / d[0]:.2f}, "
              f"map {o[1] / d[1]:.2f}")
    if geo:
        print(f"SciPy RK45 / twolink.limit_cycle point by point: geometric mean {geo[0]:.0f}× "
              f"(from {geo[1]:.0f}× to {geo[2]:.0f}×)")
    print(f"twolink auto by 25 limit_cycle calls: {t_calls / 25 * 1e3:.4f} ms per point")
    print(f"limit_cycle overhead (the call less the Rust work, α0 = 0.5, γ = 1; median of the rounds): "
          f"{overhead * 1e6:.2f} µs (rounds {min(overheads) * 1e6:.1f} to {max(overheads) * 1e6:.1f}) "
          f"of {t_one / 2000 * 1e6:.2f} µs")
    if two:
        print(f"map with 2 threads: {t2 * 1e3:.1f} ms, {q2:.2f}× one thread ({t1 * 1e3:.1f} ms; median of the rounds' ratios)")
    else:
        print("map with 2 threads: skipped (one CPU allowed; run without taskset for it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

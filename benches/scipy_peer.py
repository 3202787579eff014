"""The SciPy peer: what a Python user would write for the buoyant two-link swimmer.

Written from docs/model.md alone, independently of the Rust core: the paper's closed form (Eq. 3-5
at the drag ratio η∥/η⊥ = 1/2) with scalar `math` calls, `scipy.integrate.solve_ivp` iterating
the period map θ(0) ↦ θ(2π) to its fixed point (secant steps, a plain fixed-point step where
the secant would step badly), then one period on the cycle for Δx', Δy' and the dissipated
work. Also a general-drag-ratio resistive-force solve in numpy (the 3×3 system of docs/model.md,
"Resistive-force theory") for cross-checks.

Used by `benches/vs_scipy.py` (timing) and by `tests/test_core.py` (physics cross-checks).
Dimensionless throughout: lengths in L, time in 1/σ, η⊥ = 1.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

TAU = 2.0 * math.pi


# --- The paper's closed form at η∥/η⊥ = 1/2 (Eq. 3-5) ---------------------------------------

def a(alpha: float) -> float:
    """a(α) = sin(α/2) / (3 - cos α): hinge speed along the medial line per unit α̇ (Eq. 3)."""
    return math.sin(0.5 * alpha) / (3.0 - math.cos(alpha))


def r(alpha: float) -> float:
    """r(α) = 2 cos(α/2) / (3 + cos α): the centre of buoyant rotation up the medial line (Eq. 4)."""
    return 2.0 * math.cos(0.5 * alpha) / (3.0 + math.cos(alpha))


def dr(alpha: float) -> float:
    """r'(α), by hand: with c = cos(α/2), s = sin(α/2), 3 + cos α = 2(1 + c²), so
    r = c / (1 + c²); dr/dc = (1 - c²)/(1 + c²)² = s²/(1 + c²)² and dc/dα = -s/2, hence
    r'(α) = -s³ / (2 (1 + c²)²)."""
    s, c = math.sin(0.5 * alpha), math.cos(0.5 * alpha)
    return -s * s * s / (2.0 * (1.0 + c * c) ** 2)


def b(alpha: float) -> float:
    """b(α) = a(α) + r'(α): translation of the centre of rotation per unit α̇ (Eq. 5)."""
    return a(alpha) + dr(alpha)


def c_theta(alpha: float, theta: float, gamma: float) -> float:
    """C_θ = 3γ (3 + cos α)/(3 - cos α) · sin(α/2 - θ), the buoyant rotation rate θ̇ (Eq. 3)."""
    ca = math.cos(alpha)
    return 3.0 * gamma * (3.0 + ca) / (3.0 - ca) * math.sin(0.5 * alpha - theta)


def dc_theta(alpha: float, theta: float, gamma: float) -> float:
    """∂C_θ/∂θ, the coefficient of the variational equation."""
    ca = math.cos(alpha)
    return -3.0 * gamma * (3.0 + ca) / (3.0 - ca) * math.cos(0.5 * alpha - theta)


def stroke(t: float, alpha0: float) -> tuple[float, float]:
    """The paper's stroke α(t) = α0/2 (1 + sin t) and α̇(t)."""
    return 0.5 * alpha0 * (1.0 + math.sin(t)), 0.5 * alpha0 * math.cos(t)


def hinge_velocity(alpha: float, alpha_dot: float, theta: float, gamma: float) -> tuple[float, float, float]:
    """(ẋ, ẏ, θ̇) of the hinge, Eq. 3."""
    ct = c_theta(alpha, theta, gamma)
    aa, rr = a(alpha), r(alpha)
    st, cth = math.sin(theta), math.cos(theta)
    return -st * aa * alpha_dot + rr * ct * cth, cth * aa * alpha_dot + rr * ct * st, ct


def centre_velocity(alpha: float, alpha_dot: float, theta: float) -> tuple[float, float]:
    """(ẋ', ẏ') of the centre of rotation, Eq. 5."""
    bb = b(alpha) * alpha_dot
    return -math.sin(theta) * bb, math.cos(theta) * bb


def _link_terms(alpha, alpha_dot, theta, vx, vy, theta_dot):
    """Per link (buoyant, drag): v·n, v·u at the hinge and ω. Links along e(θ ∓ α/2),
    e(φ) = (-sin φ, cos φ), n = ẑ × u; the point at arc length s moves at v + s ω n."""
    out = []
    for sign in (-1.0, 1.0):
        phi = theta + sign * 0.5 * alpha
        ux, uy = -math.sin(phi), math.cos(phi)
        nx, ny = -uy, ux
        out.append((vx * nx + vy * ny, vx * ux + vy * uy, theta_dot + sign * 0.5 * alpha_dot))
    return out


def power(alpha: float, alpha_dot: float, theta: float, gamma: float) -> float:
    """Dissipated power P = Σ_links ∫0..1 [(v·n)² + ½ (v·u)²] ds, with v·n = v_h·n + s ω:
    ∫ (v_h·n + s ω)² ds = (v_h·n)² + (v_h·n) ω + ω²/3."""
    vx, vy, td = hinge_velocity(alpha, alpha_dot, theta, gamma)
    p = 0.0
    for vn, vu, w in _link_terms(alpha, alpha_dot, theta, vx, vy, td):
        p += vn * vn + vn * w + w * w / 3.0 + 0.5 * vu * vu
    return p


def hinge_torque(alpha: float, alpha_dot: float, theta: float, gamma: float) -> float:
    """τ = -(drag moment on the drag arm about the hinge) = (v_h·n)/2 + ω_d/3."""
    vx, vy, td = hinge_velocity(alpha, alpha_dot, theta, gamma)
    vn, _, w = _link_terms(alpha, alpha_dot, theta, vx, vy, td)[1]
    return 0.5 * vn + w / 3.0


def linearised_theta0(alpha0: float, gamma: float) -> float:
    """θ(0) of the linearised cycle (Eq. 7), k = 6γ: the starting guess."""
    k = 6.0 * gamma
    return alpha0 / 4.0 - alpha0 * k / (4.0 * (1.0 + k * k))


# --- solve_ivp ----------------------------------------------------------------------------

def period_map(theta0: float, alpha0: float, gamma: float, *, rtol=1e-8, atol=1e-10, method="RK45",
               variational=False):
    """θ(2π) from θ(0) = theta0 (and dθ(2π)/dθ(0) if `variational`), with the solve_ivp result."""
    if variational:
        def rhs(t, y):
            al = 0.5 * alpha0 * (1.0 + math.sin(t))
            return [c_theta(al, y[0], gamma), dc_theta(al, y[0], gamma) * y[1]]
        y0 = [theta0, 1.0]
    else:
        def rhs(t, y):
            return [c_theta(0.5 * alpha0 * (1.0 + math.sin(t)), y[0], gamma)]
        y0 = [theta0]
    sol = solve_ivp(rhs, (0.0, TAU), y0, method=method, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sol.y[:, -1], sol


def one_period(theta0: float, alpha0: float, gamma: float, *, rtol=1e-8, atol=1e-10, method="RK45",
               full=False, dense_output=False):
    """One period from θ(0) = theta0, x' = y' = 0: the state [θ, x', y', W] (W = ∫P dt), and
    with `full` also [x, y (the hinge, Eq. 3), ∫τ α̇ dt, δθ]."""
    def rhs(t, y):
        al, ad = stroke(t, alpha0)
        th = y[0]
        xd, yd = centre_velocity(al, ad, th)
        out = [c_theta(al, th, gamma), xd, yd, power(al, ad, th, gamma)]
        if full:
            hx, hy, _ = hinge_velocity(al, ad, th, gamma)
            out += [hx, hy, hinge_torque(al, ad, th, gamma) * ad, dc_theta(al, th, gamma) * y[7]]
        return out
    y0 = [theta0, 0.0, 0.0, 0.0] + ([0.0, 0.0, 0.0, 1.0] if full else [])
    sol = solve_ivp(rhs, (0.0, TAU), y0, method=method, rtol=rtol, atol=atol, dense_output=dense_output)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sol


def fixed_point(alpha0: float, gamma: float, *, rtol=1e-8, atol=1e-10, method="RK45", theta_guess=None,
                max_periods=60, iteration="secant"):
    """The fixed point of the period map: (θ0, periods, nfev, converged).

    Converged when |θ(2π) - θ(0)| < 10 (rtol max(|θ0|, 1) + atol). `iteration`: "secant" (a
    plain fixed-point step θ0 ← θ(2π) first and wherever the secant step is unusable) or
    "fixed" (plain fixed-point iteration throughout).
    """
    th = linearised_theta0(alpha0, gamma) if theta_guess is None else float(theta_guess)
    prev = None  # (θ, F(θ)) of the previous iterate
    periods = nfev = 0
    while periods < max_periods:
        (p,), sol = period_map(th, alpha0, gamma, rtol=rtol, atol=atol, method=method)
        periods += 1
        nfev += sol.nfev
        f = p - th
        if abs(f) < 10.0 * (rtol * max(abs(th), 1.0) + atol):
            return p, periods, nfev, True
        step = None
        if iteration == "secant" and prev is not None and f != prev[1]:
            step = -f * (th - prev[0]) / (f - prev[1])
            if not (math.isfinite(step) and abs(step) <= 1.0):
                step = None
        prev = (th, f)
        th = p if step is None else th + step
    return th, periods, nfev, False


def limit_cycle(alpha0: float, gamma: float, rtol=1e-8, atol=1e-10, method="RK45", *, theta_guess=None,
                iteration="secant") -> dict:
    """The limit cycle at (α0, γ), drag ratio 1/2: fixed point of the period map, then one
    period on it. Returns theta0, dx, dy (Δx', Δy'), mean_speed ŝ, mean_power ⟨P⟩,
    efficiency E = ŝ²/⟨P⟩ (P_tow = 2 · ½ · ŝ²), periods, nfev, converged."""
    th0, periods, nfev, converged = fixed_point(alpha0, gamma, rtol=rtol, atol=atol, method=method,
                                                theta_guess=theta_guess, iteration=iteration)
    sol = one_period(th0, alpha0, gamma, rtol=rtol, atol=atol, method=method)
    _, dx, dy, work = sol.y[:, -1]
    speed = math.hypot(dx, dy) / TAU
    mean_power = work / TAU
    return {
        "theta0": th0,
        "dx": dx,
        "dy": dy,
        "mean_speed": speed,
        "mean_power": mean_power,
        "efficiency": 2.0 * 0.5 * speed * speed / mean_power,
        "periods": periods + 1,
        "nfev": nfev + sol.nfev,
        "converged": converged,
    }


# --- General drag ratio: the resistive-force 3×3 solve in numpy ------------------------------

def _unit(phi):
    return np.array([-math.sin(phi), math.cos(phi)])


def rft_system(alpha: float, theta: float, ratio: float):
    """The RFT balance of both links as K q + B α̇ = (0, 0, M_g), q = (ẋ, ẏ, θ̇).

    Per link (direction u, normal n = ẑ × u, angular velocity ω = θ̇ ± α̇/2, hinge velocity
    v), integrating f = -(v·n + s ω) n - ε (v·u) u over s ∈ [0, 1]:
      force   F = -(v·n) n - ε (v·u) u - (ω/2) n,
      moment  M = ∫ s u × f ds = -(v·n)/2 - ω/3 about the hinge (u × n = 1).
    Zero net force; zero net moment with the buoyant couple M_g = γ sin(α/2 - θ).
    Returns K (3×3) and B (3,): the rows of -(ΣF_x, ΣF_y, ΣM) in q and α̇.
    """
    K = np.zeros((3, 3))
    B = np.zeros(3)
    for sign in (-1.0, 1.0):  # buoyant arm (ω = θ̇ - α̇/2), drag arm (ω = θ̇ + α̇/2)
        u = _unit(theta + sign * 0.5 * alpha)
        n = np.array([-u[1], u[0]])
        K[:2, :2] += np.outer(n, n) + ratio * np.outer(u, u)
        K[:2, 2] += 0.5 * n
        K[2, :2] += 0.5 * n
        K[2, 2] += 1.0 / 3.0
        B[:2] += 0.5 * n * (0.5 * sign)
        B[2] += (0.5 * sign) / 3.0
    return K, B


def rft_velocity(alpha: float, theta: float, alpha_dot: float, gamma: float, ratio: float) -> np.ndarray:
    """(ẋ, ẏ, θ̇) of the hinge from the general RFT solve, any drag ratio."""
    K, B = rft_system(alpha, theta, ratio)
    rhs = -B * alpha_dot
    rhs[2] += gamma * math.sin(0.5 * alpha - theta)
    return np.linalg.solve(K, rhs)


# Gauss-Legendre nodes and weights on [0, 1]: 3 points integrate the quadratic integrands
# below exactly, independently of the hand integration in `rft_system`.
_GX, _GW = np.polynomial.legendre.leggauss(3)
_GX, _GW = 0.5 * (_GX + 1.0), 0.5 * _GW


def rft_link_loads(alpha, theta, alpha_dot, q, ratio):
    """By quadrature of the force density along each link, given q = (ẋ, ẏ, θ̇): a list of
    (force (2,), moment about the hinge, dissipated power) for the buoyant and the drag arm."""
    v = np.asarray(q[:2], dtype=float)
    out = []
    for sign in (-1.0, 1.0):
        u = _unit(theta + sign * 0.5 * alpha)
        n = np.array([-u[1], u[0]])
        w = q[2] + sign * 0.5 * alpha_dot
        F = np.zeros(2)
        M = P = 0.0
        for s, wt in zip(_GX, _GW):
            vs = v + s * w * n
            f = -(vs @ n) * n - ratio * (vs @ u) * u
            F += wt * f
            M += wt * s * (u[0] * f[1] - u[1] * f[0])
            P -= wt * (f @ vs)
        out.append((F, M, P))
    return out


def rft_power(alpha: float, theta: float, alpha_dot: float, gamma: float, ratio: float):
    """(dissipated power, hinge torque τ, hinge power τ α̇) from the RFT solve; τ is minus the
    drag moment on the drag arm about the hinge (the massless drag arm is in balance)."""
    q = rft_velocity(alpha, theta, alpha_dot, gamma, ratio)
    (_, _, pb), (_, md, pd) = rft_link_loads(alpha, theta, alpha_dot, q, ratio)
    tau = -md
    return pb + pd, tau, tau * alpha_dot


def rft_centre(alpha: float, ratio: float) -> tuple[float, float]:
    """(r, k) from the RFT solve: a unit couple and no shape change rotate the body at θ̇ = k
    about the point r up the medial line (body frame θ = 0: the hinge moves at (r θ̇, 0))."""
    K, _ = rft_system(alpha, 0.0, ratio)
    q = np.linalg.solve(K, np.array([0.0, 0.0, 1.0]))
    return q[0] / q[2], q[2]


def limit_cycle_rft(alpha0: float, gamma: float, drag_ratio: float, rtol=1e-8, atol=1e-10, method="DOP853",
                    theta_guess=None) -> dict:
    """The limit cycle at any drag ratio from the numpy RFT solve at every evaluation; the
    displacement is the hinge's (equal to the centre's over a closed cycle). Slow: for tests."""
    def theta_dot(t, th):
        al, ad = stroke(t, alpha0)
        return rft_velocity(al, th, ad, gamma, drag_ratio)[2]

    th = linearised_theta0(alpha0, gamma) if theta_guess is None else float(theta_guess)
    prev = None
    periods = 0
    converged = False
    while periods < 60:
        sol = solve_ivp(lambda t, y: [theta_dot(t, y[0])], (0.0, TAU), [th], method=method, rtol=rtol, atol=atol)
        periods += 1
        p = sol.y[0, -1]
        f = p - th
        if abs(f) < 10.0 * (rtol * max(abs(th), 1.0) + atol):
            th, converged = p, True
            break
        step = None
        if prev is not None and f != prev[1]:
            step = -f * (th - prev[0]) / (f - prev[1])
            if not (math.isfinite(step) and abs(step) <= 1.0):
                step = None
        prev = (th, f)
        th = p if step is None else th + step

    def rhs(t, y):
        al, ad = stroke(t, alpha0)
        q = rft_velocity(al, y[0], ad, gamma, drag_ratio)
        (_, _, pb), (_, _, pd) = rft_link_loads(al, y[0], ad, q, drag_ratio)
        return [q[2], q[0], q[1], pb + pd]

    sol = solve_ivp(rhs, (0.0, TAU), [th, 0.0, 0.0, 0.0], method=method, rtol=rtol, atol=atol)
    _, dx, dy, work = sol.y[:, -1]
    speed = math.hypot(dx, dy) / TAU
    return {"theta0": th, "dx": dx, "dy": dy, "mean_speed": speed, "mean_power": work / TAU,
            "efficiency": 2.0 * drag_ratio * speed * speed / (work / TAU), "periods": periods + 1,
            "converged": converged}

"""How many points the paper's sinusoid's integrands need under a slender-body table (issue 13):
RFT's as one Fourier series in t, against the slender-body table's as Chebyshev series on the
pieces between the crossings of the series' edge lo (each piece smooth, its points crowded at its
ends: what a multi-domain discretisation made for a kink at known times would use).

    PYTHONPATH=python python benches/hydro_points.py [--tol 1e-8]

For each stroke α(t) = α0 (1 - cos t)/2 the integrands are the rotation gain c(α), the power
D(α) α̇² and the translation rate b(α) α̇ (Eq. 5), sampled exactly from the tables
(`twolink.hydrodynamics.coefficients`). From a dense interpolant of each (4096 points in t, or
1025 Chebyshev points on a piece), a series needs as many points as it keeps coefficients when
those it leaves sum below tol times their total: N points keep N/2 Fourier modes, n points n
Chebyshev coefficients. The count printed is the largest over the three integrands.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from twolink import hydrodynamics as hd


def integrands(t, alpha0, aspect, model):
    alpha, rate = alpha0 * (1 - np.cos(t)) / 2, alpha0 * np.sin(t) / 2
    c = hd.coefficients(alpha, aspect, model=model)
    return [c["c"], c["D"] * rate**2, c["b"] * rate]


def fourier_points(f, tol, dense=4096):
    spec = np.abs(np.fft.rfft(f(2 * np.pi * np.arange(dense) / dense))) / dense
    total = spec.sum()
    return next(n for n in range(8, dense // 2, 8) if spec[n // 2:].sum() <= tol * total)


def chebyshev_points(f, a, b, tol, dense=1024):
    # The Chebyshev coefficients of the interpolant at `dense` + 1 Chebyshev points (a DCT of
    # the samples), then the same test as the Fourier one: the fewest kept, n + 1 points.
    x = np.cos(np.pi * np.arange(dense + 1) / dense)
    v = f(a + (b - a) * (x + 1) / 2)
    c = np.real(np.fft.rfft(np.concatenate([v, v[-2:0:-1]])))[: dense + 1] / dense
    c[0] /= 2
    c[-1] /= 2
    spec = np.abs(c)
    total = spec.sum()
    tails = np.cumsum(spec[::-1])[::-1]  # tails[n] = Σ_{k ≥ n} |c_k|
    return next(n for n in range(2, dense) if tails[n] <= tol * total)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tol", type=float, default=1e-8)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    alpha0s = (0.8, 1.3, 2.0, 3.0, 4.0, 5.0)
    print("| L/R | α0 | RFT, Fourier | slender-body, Chebyshev pieces | ratio |\n|---|---|---|---|---|")
    for aspect in (20.0, 100.0):
        lo = hd.Hydrodynamics(aspect, "sbt", progress=False).valid_alpha[0]
        for alpha0 in alpha0s:
            tc = np.arccos(1 - 2 * lo / alpha0)  # α = lo at ±tc
            rft = max(fourier_points(lambda t: integrands(t, alpha0, aspect, "rft")[i], args.tol) for i in range(3))
            sbt = max(sum(chebyshev_points(lambda t: integrands(t, alpha0, aspect, "sbt")[i], a, b, args.tol)
                          for a, b in ((-tc, tc), (tc, 2 * np.pi - tc))) for i in range(3))
            print(f"| {aspect:g} | {alpha0:g} | {rft} | {sbt} | {sbt / rft:.2f} |", flush=True)


if __name__ == "__main__":
    main()

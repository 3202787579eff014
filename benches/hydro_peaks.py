"""How the three efficiency peaks of the paper's Fig. 4 move when the links' hydrodynamic
interactions are included: efficiency maps over (α0, γ) under RFT with slender-body
coefficients ("rft") and under slender-body theory ("sbt") at L/R = 20 and 100, plus the
paper's RFT (η∥/η⊥ = 1/2). Each grid peak is refined by Nelder-Mead on the limit cycle.

    PYTHONPATH=python python benches/hydro_peaks.py [--n-alpha 90] [--n-gamma 70] [--out docs/hydrodynamics_fig4.png]

Prints a Markdown table (the README's "Hydrodynamic interactions" section) and draws the maps
side by side. γ = m g l/(η⊥ L³ σ) with the slender-body η⊥ = 4πμ/(ln(L/R) + ½) for both "rft"
and "sbt" (the same swimmer has the same γ), the paper's η⊥ for "paper".
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np
from scipy.optimize import minimize

import twolink
from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning


#: The paper's Fig. 4 range of α0 (the third peak sits on its edge).
A0_MAX = 6.0


def refine(a0, g, hyd):
    """The local efficiency maximum near (a0, g) with α0 <= 6: Nelder-Mead in (α0, ln γ)."""
    def neg(x):
        a, lg = x
        if not 0.02 < a <= A0_MAX:
            return 1.0
        c = twolink.limit_cycle(a, math.exp(lg), hydrodynamics=hyd, rtol=1e-10, atol=1e-12)
        return -c.efficiency if c.converged else 1.0

    r = minimize(neg, [a0, math.log(g)], method="Nelder-Mead",
                 options={"xatol": 1e-4, "fatol": 1e-12, "initial_simplex": [[a0, math.log(g)], [a0 - 0.05, math.log(g)],
                                                                             [a0, math.log(g) + 0.05]]})
    a, lg = r.x
    c = twolink.limit_cycle(a, math.exp(lg), hydrodynamics=hyd, rtol=1e-10, atol=1e-12)
    return a, math.exp(lg), c.efficiency, c.mean_speed, c.hydrodynamics_outside


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-alpha", type=int, default=90)
    ap.add_argument("--n-gamma", type=int, default=70)
    ap.add_argument("--out", default="docs/hydrodynamics_fig4.png")
    args = ap.parse_args(argv)
    a0 = np.linspace(0.05, A0_MAX, args.n_alpha)
    g = np.geomspace(0.1, 10.0, args.n_gamma)
    cases = [("paper", None), ("rft", 20.0), ("sbt", 20.0), ("rft", 100.0), ("sbt", 100.0)]
    maps, rows = {}, []
    for model, aspect in cases:
        hyd = Hydrodynamics(aspect or 100.0, model)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HydrodynamicsWarning)  # reported per peak below
            m = twolink.efficiency_map(a0, g, hydrodynamics=hyd, progress=False)
            t1 = time.perf_counter() - t0
            maps[(model, aspect)] = m
            peaks = [p for p in m.peaks(min_fraction=0.05) if p.gamma <= 1.5]
            for k, p in enumerate(peaks, 1):
                ra, rg, re, rs, out = refine(p.alpha0, p.gamma, hyd)
                rows.append((model, aspect, k, ra, rg, re, rs, out))
        print(f"{model:5s} L/R={aspect or '-'}: {m.converged.sum()}/{m.converged.size} converged, "
              f"{t1:.2f} s for {m.converged.size} points, {len(peaks)} peaks", flush=True)

    print()
    print("| model | L/R | peak | α0 | γ | E (%) | ŝ (L σ) | period outside valid α |")
    print("|---|---|---|---|---|---|---|---|")
    for model, aspect, k, ra, rg, re, rs, out in rows:
        print(f"| {model} | {aspect or '—'} | {k} | {ra:.3f} | {rg:.4f} | {100 * re:.4f} | {rs:.5f} | "
              f"{'—' if model != 'sbt' else f'{100 * out:.1f} %'} |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5), sharex=True, sharey=True, constrained_layout=True)
    for i, aspect in enumerate((20.0, 100.0)):
        vmax = max(np.nanmax(np.where(maps[(mo, aspect)].converged, maps[(mo, aspect)].efficiency, np.nan))
                   for mo in ("rft", "sbt")) * 100
        levels = np.linspace(0, vmax, 21)
        for j, model in enumerate(("rft", "sbt")):
            m, ax = maps[(model, aspect)], axes[i, j]
            e = np.where(m.converged, m.efficiency, np.nan) * 100
            cs = ax.contourf(m.alpha0, m.gamma, e.T, levels=levels, cmap="viridis")
            ax.contour(m.alpha0, m.gamma, e.T, levels=levels[::2], colors="k", linewidths=0.3)
            for mo, asp, k, ra, rg, re, rs, out in rows:
                if mo == model and asp == aspect:
                    ax.plot(ra, rg, "r*", ms=10)
                    ax.annotate(f"{100 * re:.3f}%", (ra, rg), textcoords="offset points", xytext=(5, 5), color="w", fontsize=8)
            ax.set_yscale("log")
            title = f"{'RFT (slender-body η⊥, η∥)' if model == 'rft' else 'slender-body theory, interactions'}, L/R = {aspect:g}"
            flagged = int((~m.hydrodynamics_valid).sum())
            if flagged:  # every sinusoid starts at α = 0: say so on the panel, not only in the README
                lo = Hydrodynamics(aspect, model).valid_alpha[0]
                title += f"\n{flagged} of {m.converged.size} points: their strokes leave α ∈ [{lo:.3g}, 2π − {lo:.3g}]: indicative"
            ax.set_title(title, fontsize=10)
            if i == 1:
                ax.set_xlabel("α0 (rad)")
            if j == 0:
                ax.set_ylabel("γ = m g l/(η⊥ L³ σ)")
        fig.colorbar(cs, ax=axes[i, :], label="efficiency E (%)")
    fig.savefig(args.out, dpi=120)
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()

"""The README's figures, recomputed: every number the README quotes outside "## Performance"
and "Gaits that go where you ask" (benches/gaits.py makes those), with the date and the machine.

`PYTHONPATH=python python benches/readme_figures.py [--out docs/readme-figures.md]
[--only SECTION ...] [--accuracy-quick] [--performance [--performance-args ARGS]]` prints a
Markdown report, one section per place in the README:

- fig4: the caption of Fig. 4: the peaks of the default `twolink map` (python/twolink/cli.py's
  DEFAULT_ALPHA0 × DEFAULT_GAMMA at the default tolerances), the fastest point, and the best E
  over γ along rows of α0 towards 2π (E keeps rising to the model's edge);
- collocation: "How it computes": collocation points and right-hand-side evaluations per cycle
  over the default map's points (`auto`), and the cycles quoted;
- physical: "Physical units": the glycerol swimmer, its SI figures and Reynolds numbers;
- accuracy: "Accuracy": the summary of docs/accuracy-scan.md (the output of
  `python benches/accuracy.py --points 2000`); with --accuracy-quick, a fresh 60-problem scan
  (`benches/accuracy.py --quick`) is run and summarised too;
- performance (only with --performance): the output of benches/vs_peers.py, or of
  benches/vs_scipy.py where that is absent, quoted as it is.

Each figure is computed, never copied; `tests/test_readme.py` checks the cheap ones against the
README's text. Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

import twolink
from twolink import cli

ROOT = Path(__file__).resolve().parents[1]
SCAN = ROOT / "docs" / "accuracy-scan.md"
SECTIONS = ("fig4", "collocation", "physical", "accuracy")

#: The glycerol swimmer of the README (SI): 1 cm links, R = 0.1 mm, a 10 mg arm with l = 1 mm.
GLYCEROL = dict(mu=1.0, length=0.01, radius=1e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1, density=1260.0)
GLYCEROL_ALPHA0 = 2.5
#: Rows of α0 along which the best E over γ is quoted, towards the model's edge 2π.
EDGE_ROWS = (6.0, 6.28, 2 * math.pi - 1e-3, 2 * math.pi - 1e-4, 2 * math.pi - 1e-8)
#: Cycles whose collocation counts the README quotes (the issue's example).
QUOTED_CYCLES = ((5.5423, 0.11253),)
EVALUATIONS_QUOTED = 600
#: Where the README quotes what a whole cycle costs by Dormand-Prince (α0, γ pairs).
DOPRI5_CYCLES = ((2.0, 0.3), (2.0, 10.0))  # the old README's "100-600 evaluations": how many cycles exceed it


def default_grid() -> tuple[np.ndarray, np.ndarray]:
    """The (α0, γ) grid of `twolink map` without options."""
    return cli.grid(cli.DEFAULT_ALPHA0, allow_log=False), cli.grid(cli.DEFAULT_GAMMA)


# --------------------------------------------------------------------------------------------
# The figures


def fig4() -> dict:
    """Peaks, fastest point and edge rows of the default map."""
    a, g = default_grid()
    m = twolink.efficiency_map(a, g, progress=False)
    speed = m.best("mean_speed")
    rows = []
    for alpha0 in EDGE_ROWS:
        r = twolink.efficiency_map([alpha0], g, progress=False)
        e, _, gamma = r.best("efficiency")
        s, _, s_gamma = r.best("mean_speed")
        rows.append(dict(alpha0=alpha0, efficiency=e, gamma=gamma, mean_speed=s, speed_gamma=s_gamma))
    return dict(alpha0=(float(a[0]), float(a[-1]), a.size), gamma=(float(g[0]), float(g[-1]), g.size),
                not_converged=int((~m.converged).sum()), points=m.converged.size,
                peaks=[p._asdict() for p in m.peaks()], best_speed=speed, rows=rows)


def collocation() -> dict:
    """Collocation points and evaluations per cycle over the default map (`auto`, per point)."""
    a, g = default_grid()
    integ, points, nfev = [], [], []
    for x in a:
        for y in g:
            c = twolink.limit_cycle(float(x), float(y))
            integ.append(c.integrator)
            points.append(c.points)
            nfev.append(c.nfev)
    integ, points, nfev = np.array(integ), np.array(points), np.array(nfev)
    out = {"cycles": integ.size}
    for name in np.unique(integ):
        sel = integ == name
        out[str(name)] = dict(count=int(sel.sum()), points=(int(points[sel].min()), int(points[sel].max())),
                              nfev=(int(nfev[sel].min()), int(np.median(nfev[sel])), int(nfev[sel].max())),
                              above=int((nfev[sel] > EVALUATIONS_QUOTED).sum()))
    out["quoted"] = []
    for alpha0, gamma in QUOTED_CYCLES:
        c = twolink.limit_cycle(alpha0, gamma)
        out["quoted"].append(dict(alpha0=alpha0, gamma=gamma, integrator=c.integrator, points=c.points, nfev=c.nfev))
    out["dopri5_cycles"] = []
    for alpha0, gamma in DOPRI5_CYCLES:
        c = twolink.limit_cycle(alpha0, gamma, integrator="dopri5")
        out["dopri5_cycles"].append(dict(alpha0=alpha0, gamma=gamma, nfev=c.nfev, periods=c.periods))
    return out


def physical() -> dict:
    """The glycerol swimmer: parameters, SI figures, Reynolds numbers at both speeds."""
    p = twolink.physical(**GLYCEROL)
    c, si = p.limit_cycle(GLYCEROL_ALPHA0)
    if not c.converged:
        raise RuntimeError(f"the glycerol swimmer's cycle did not converge: {c.message}")
    return dict(eta_perp=p.eta_perp, gamma=p.gamma, drag_ratio=p.drag_ratio, alpha0=GLYCEROL_ALPHA0, **si)


def scan_summary(text: str) -> dict:
    """The summary of an accuracy scan's output (benches/accuracy.py): its header, the worst
    error/tolerance ratio overall, over the scalar figures and per path, and the counts."""
    lines = text.splitlines()
    header = next((ln.lstrip("# ").strip() for ln in lines if ln.startswith("# Accuracy scan")), "")
    k = re.search(r"K = ([0-9.]+)", text)
    table = [ln for ln in lines if ln.startswith("|") and not ln.startswith("|---")]
    if len(table) < 2:
        raise ValueError("not the output of benches/accuracy.py: no ratio table")
    head = [h.strip() for h in table[0].strip("|").split("|")]
    worst = None  # (ratio, path, region, figure)
    worst_scalar = None
    per_path: dict[str, float] = {}
    counts = {}
    for row in table[1:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        if cells[0] == "path":  # the second table's header
            head2 = cells
            continue
        if len(cells) == len(head) and head[1] == "region" and not cells[1].isdigit():
            path, reg = cells[0], cells[1]
            for name, v in zip(head[2:], cells[2:]):
                r = float(v)
                per_path[path] = max(per_path.get(path, 0.0), r)
                if worst is None or r > worst[0]:
                    worst = (r, path, reg, name)
                if name != "samples" and (worst_scalar is None or r > worst_scalar[0]):
                    worst_scalar = (r, path, reg, name)
        else:
            counts[cells[0]] = dict(zip(head2[1:], (int(c) for c in cells[1:])))
    wrong = re.search(r"converged-but-wrong: (\d+); not-converged figures all NaN: (\w+)", text)
    return dict(header=header, K=float(k.group(1)) if k else math.nan, worst=worst, worst_scalar=worst_scalar,
                per_path=per_path, counts=counts,
                wrong=int(wrong.group(1)) if wrong else None, nan_ok=(wrong.group(2) == "True") if wrong else None)


def accuracy(quick: bool = False) -> dict:
    out = {"scan": scan_summary(SCAN.read_text(encoding="utf-8"))}
    if quick:
        r = subprocess.run([sys.executable, str(ROOT / "benches" / "accuracy.py"), "--quick"], capture_output=True,
                           text=True, env=_env())
        if r.returncode not in (0, 1):
            raise RuntimeError(f"benches/accuracy.py --quick failed:\n{r.stderr[-2000:]}")
        out["quick"] = scan_summary(r.stdout)
        out["quick_status"] = r.returncode
    return out


def performance(args: tuple[str, ...] = ()) -> str:
    """The output of the performance bench, as it prints it (benches/vs_peers.py, else vs_scipy.py)."""
    script = ROOT / "benches" / "vs_peers.py"
    if not script.exists():
        script = ROOT / "benches" / "vs_scipy.py"
    r = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, env=_env())
    command = " ".join(["python", f"benches/{script.name}", *args])
    return f"`{command}` (exit status {r.returncode}):\n\n" + "\n".join("    " + ln for ln in r.stdout.splitlines())


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "python"), env.get("PYTHONPATH")]))
    return env


# --------------------------------------------------------------------------------------------
# The README's wording of each figure: the phrases it must contain (tests/test_readme.py checks)


def sci(x: float, digits: int = 2) -> str:
    """x in the README's scientific notation with ``digits`` significant digits: 1.30e-5."""
    mant, exp = f"{x:.{digits - 1}e}".split("e")
    return f"{mant}e{int(exp)}"


def thousands(n: int) -> str:
    return f"{n:,}"


def phrases_fig4(f: dict) -> list[str]:
    p1, p2, p3 = f["peaks"][:3]
    rows = {round(r["alpha0"], 6): r for r in f["rows"]}
    r60, r628 = rows[6.0], rows[6.28]
    r_edge, r_edge4 = rows[round(2 * math.pi - 1e-3, 6)], rows[round(2 * math.pi - 1e-4, 6)]
    s, _, sg = f["best_speed"]
    return [f"{f['alpha0'][2]} × {f['gamma'][2]} limit cycles",
            f"The first (α0 ≈ {p1['alpha0']:.3g}, γ ≈ {p1['gamma']:.2g}, E ≈ {100 * p1['efficiency']:.3g} %)",
            f"the second (α0 ≈ {p2['alpha0']:.3g}, γ ≈ {p2['gamma']:.2g}, E ≈ {100 * p2['efficiency']:.3g} %)",
            f"E = {100 * r60['efficiency']:.3g} % at α0 = 6.0, {100 * r628['efficiency']:.4g} % at 6.28, "
            f"{100 * r_edge['efficiency']:.4g} % at 2π − 1e-3",
            f"{100 * r_edge4['efficiency']:.4g} % at 2π − 1e-4, all at γ ≈ {r_edge['gamma']:.2g}",
            f"{100 * rows[round(2 * math.pi - 1e-8, 6)]['efficiency']:.4g} % at 2π − 1e-8",
            f"ŝ = {s:.3g} L σ at γ ≈ {sg:.2g}",
            f"{f['not_converged']} of {thousands(f['points'])} points not converged"]


def phrases_collocation(c: dict) -> list[str]:
    co, dp = c["collocation"], c.get("dopri5")
    q = c["quoted"][0]
    lo, hi = c["dopri5_cycles"]
    rest = (f"The {thousands(dp['count'])} points where `auto` uses Dormand-Prince take {thousands(dp['nfev'][0])} to "
            f"{thousands(dp['nfev'][2])}" if dp else "`auto` uses it at every point")
    return [f"a whole cycle at α0 = {lo['alpha0']:g} takes {thousands(hi['nfev'])} evaluations at γ = {hi['gamma']:g} "
            f"against {thousands(lo['nfev'])} at γ = {lo['gamma']:g}",
            f"default map's {thousands(c['cycles'])} points",
            f"{co['points'][0]} to {co['points'][1]} points and {co['nfev'][0]} to {thousands(co['nfev'][2])} "
            f"right-hand-side evaluations per cycle (median {co['nfev'][1]})",
            f"{thousands(co['above'])} of its {thousands(co['count'])} cycles need more than {EVALUATIONS_QUOTED}",
            f"`limit_cycle({q['alpha0']}, {q['gamma']})`: {q['points']} points, {thousands(q['nfev'])} evaluations",
            rest]


def phrases_physical(p: dict) -> list[str]:
    return [f"η⊥ = {p['eta_perp']:.3g} Pa·s, γ = {p['gamma']:.3g} and drag ratio {p['drag_ratio']:.3g}",
            f"swims at {sci(p['mean_speed'], 3)} m/s ({1e3 * p['dx']:.2g} mm right",
            f"and {1e3 * p['dy']:.2g} mm up per stroke) at {1e9 * p['mean_power']:.3g} nW",
            f"is {sci(p['reynolds'], 2)} at the mean",
            f"and {p['reynolds_stroke']:.2g} at the fastest shape change"]


def phrases_accuracy(a: dict) -> list[str]:
    s = a["scan"]
    n = re.search(r"(\d+) problems × (\d+) integrators", s["header"])
    r, path, reg, _ = s["worst"]
    rs = s["worst_scalar"][0]
    same = {k: v.get("judged against the same path", 0) for k, v in s["counts"].items()}
    conv = {k: v.get("converged", 0) for k, v in s["counts"].items()}
    return [f"{thousands(int(n.group(1)))} problems × {n.group(2)} integrators, {s['wrong']} converged",
            "every not-converged result NaN" if s["nan_ok"] else "not-converged results with finite figures",
            f"the worst error {r:.2g} × (rtol·s + atol) ({path}'s {s['worst'][3]} at {reg}; {rs:.2g} × for the "
            f"scalar figures), against the K = {s['K']:g} promised",
            f"{same['dopri5']} of dopri5's {thousands(conv['dopri5'])} and {same['auto→dopri5']} of "
            f"auto→dopri5's {conv['auto→dopri5']}"]


PHRASES = {"fig4": phrases_fig4, "collocation": phrases_collocation, "physical": phrases_physical,
           "accuracy": phrases_accuracy}


# --------------------------------------------------------------------------------------------
# The report


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return (f"{platform.node()} ({cpu}, {os.cpu_count()} logical cores), Python {platform.python_version()}, "
            f"NumPy {np.__version__}, twolink {twolink.__version__}")


def commit() -> str:
    try:
        r = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           timeout=10)
        return r.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def report_fig4(f: dict) -> list[str]:
    a0, a1, na = f["alpha0"]
    g0, g1, ng = f["gamma"]
    out = ["## Fig. 4 (the README's caption; `twolink map` with its defaults)", "",
           f"grid α0 {a0:g}..{a1:.6g} ({na}) × γ {g0:g}..{g1:g} log ({ng}), rtol 1e-8: "
           f"{f['not_converged']} of {f['points']} points not converged", "",
           "| peak | α0 | γ | E (%) | ŝ (L σ) |", "|---|---|---|---|---|"]
    for n, p in enumerate(f["peaks"], 1):
        out.append(f"| {n} | {p['alpha0']:.4g} | {p['gamma']:.3g} | {100 * p['efficiency']:.4g} | {p['mean_speed']:.3g} |")
    s, sa, sg = f["best_speed"]
    out += ["", f"fastest point: ŝ = {s:.3g} L σ at α0 = {sa:.6g}, γ = {sg:.3g}", "",
            "best over the default γ grid, along rows of α0 towards 2π:", "",
            "| α0 | 2π − α0 | best E (%) | at γ | best ŝ (L σ) | at γ |", "|---|---|---|---|---|---|"]
    for r in f["rows"]:
        out.append(f"| {r['alpha0']:.6g} | {2 * math.pi - r['alpha0']:.2g} | {100 * r['efficiency']:.4g} | "
                   f"{r['gamma']:.3g} | {r['mean_speed']:.4g} | {r['speed_gamma']:.3g} |")
    return out


def report_collocation(c: dict) -> list[str]:
    out = ["## Collocation points and evaluations (\"How it computes\")", "",
           f"`limit_cycle(α0, γ)` (integrator auto, rtol 1e-8) at each of the default map's {c['cycles']} points:", "",
           "| path | cycles | points | evaluations min / median / max | cycles above "
           f"{EVALUATIONS_QUOTED} evaluations |", "|---|---|---|---|---|"]
    for name in ("collocation", "dopri5"):
        if name in c:
            d = c[name]
            pts = "—" if name == "dopri5" else f"{d['points'][0]}–{d['points'][1]}"
            out.append(f"| {name} | {d['count']} | {pts} | {d['nfev'][0]} / {d['nfev'][1]} / {d['nfev'][2]} | "
                       f"{d['above']} |")
    out.append("")
    for q in c["quoted"]:
        out.append(f"`limit_cycle({q['alpha0']}, {q['gamma']})`: {q['integrator']}, {q['points']} points, "
                   f"{q['nfev']} evaluations")
    for q in c["dopri5_cycles"]:
        out.append(f"`limit_cycle({q['alpha0']}, {q['gamma']}, integrator=\"dopri5\")`: {q['nfev']} evaluations "
                   f"over {q['periods']} periods")
    return out


def report_physical(p: dict) -> list[str]:
    return ["## Physical units (\"Beyond the paper\")", "",
            "`twolink.physical(" + ", ".join(f"{k}={v:g}" for k, v in GLYCEROL.items()) + f").limit_cycle({p['alpha0']})`:",
            "",
            f"η⊥ = {p['eta_perp']:.3g} Pa s, γ = {p['gamma']:.3g}, drag ratio {p['drag_ratio']:.3g}; "
            f"mean speed {p['mean_speed']:.3g} m/s, Δx' = {1e3 * p['dx']:.2g} mm, Δy' = {1e3 * p['dy']:.2g} mm "
            f"per stroke, mean power {1e9 * p['mean_power']:.3g} nW, E = {100 * p['efficiency']:.3g} %",
            f"Reynolds number ρUL/μ: {p['reynolds']:.2g} at the mean swimming speed, "
            f"{p['reynolds_stroke']:.2g} at the fastest shape change (U = L σ max|α̇|)"]


def _scan_lines(s: dict) -> list[str]:
    r, path, reg, name = s["worst"]
    rs, ps, gs, ns = s["worst_scalar"]
    out = [s["header"], "",
           f"worst error/(rtol·s + atol): {r:.2g} ({path}, {name}, {reg}); over the scalar figures "
           f"{rs:.2g} ({ps}, {ns}, {gs}); the contract allows K = {s['K']:g}", "",
           "worst per path: " + ", ".join(f"{k} {v:.2g}" for k, v in s["per_path"].items()), ""]
    for path, cnt in s["counts"].items():
        out.append(f"- {path}: " + ", ".join(f"{k} {v}" for k, v in cnt.items()))
    out += ["", f"converged but wrong: {s['wrong']}; not-converged figures all NaN: {s['nan_ok']}"]
    return out


def report_accuracy(a: dict) -> list[str]:
    out = ["## Accuracy (from docs/accuracy-scan.md, `python benches/accuracy.py --points 2000`)", ""]
    out += _scan_lines(a["scan"])
    if "quick" in a:
        out += ["", f"### A fresh quick scan (`benches/accuracy.py --quick`, exit status {a['quick_status']})", ""]
        out += _scan_lines(a["quick"])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="also write the report here (e.g. docs/readme-figures.md)")
    ap.add_argument("--only", nargs="+", choices=SECTIONS, default=None, help="only these sections")
    ap.add_argument("--accuracy-quick", action="store_true", help="also run benches/accuracy.py --quick")
    ap.add_argument("--performance", action="store_true",
                    help="also run the performance bench (benches/vs_peers.py, else vs_scipy.py; minutes)")
    ap.add_argument("--performance-args", default="", metavar="ARGS",
                    help="arguments for the performance bench, e.g. '--quick'")
    args = ap.parse_args(argv)
    sections = args.only or SECTIONS
    began = time.perf_counter()
    lines = ["# The README's figures", "",
             f"`python benches/readme_figures.py`, {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, commit {commit()}, "
             f"{machine()}", ""]
    try:
        for name in sections:
            print(f"... {name}", file=sys.stderr, flush=True)
            if name == "fig4":
                lines += report_fig4(fig4())
            elif name == "collocation":
                lines += report_collocation(collocation())
            elif name == "physical":
                lines += report_physical(physical())
            elif name == "accuracy":
                lines += report_accuracy(accuracy(args.accuracy_quick))
            lines.append("")
        if args.performance:
            print("... performance", file=sys.stderr, flush=True)
            lines += ["## Performance (\"## Performance\")", "", performance(tuple(args.performance_args.split())), ""]
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    lines.append(f"({time.perf_counter() - began:.0f} s)")
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    if args.out is not None:
        _write_atomic(args.out, text)
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


if __name__ == "__main__":
    raise SystemExit(main())

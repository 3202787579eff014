"""Smoke run of the SciPy comparison script (benches/vs_scipy.py --quick): it runs, both sides
agree, and it prints its table. Timings are printed, never asserted."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benches" / "vs_scipy.py"


def test_vs_scipy_quick():
    out = subprocess.run([sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert any(line.startswith("agreement: all 4 points agree") for line in lines), out.stdout
    assert any(line.startswith("geometric-mean ratio") for line in lines), out.stdout
    assert any(line.startswith("whole map on all threads") for line in lines), out.stdout
    assert "DISAGREE" not in out.stdout


def test_vs_scipy_reports_disagreement():
    """An impossible agreement tolerance makes the script fail loudly (exit status 1)."""
    out = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--agree", "1e-300"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "DISAGREE at alpha0=" in out.stdout

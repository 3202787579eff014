"""Ctrl-C during one long `limit_cycle` (issue 11): it was ignored for 4-8 s and then surfaced
as a PanicException; now the core asks for signals between Newton iterations and every few
thousand samples, and the call raises KeyboardInterrupt promptly, on both solvers."""

import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import signal, sys, time
signal.signal(signal.SIGINT, signal.default_int_handler)  # a background shell may ignore it
import twolink
twolink.limit_cycle(2, 0.3)
print("ready", flush=True)
t = time.perf_counter()
try:
    if sys.argv[1] == "trajectory":
        import numpy as np
        twolink.limit_cycle(2, 0.3).trajectory(np.linspace(0.0, 2 * np.pi, 10_000_000))
    else:
        twolink.limit_cycle(2, 0.3, samples=10_000_000, integrator=sys.argv[1])
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
"""


@pytest.mark.parametrize("integrator", ["collocation", "dopri5", "trajectory"])
def test_ctrl_c_stops_a_long_limit_cycle_promptly(integrator):
    p = subprocess.Popen([sys.executable, "-c", CHILD, integrator], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.3)
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
        waited = time.perf_counter() - sent
    finally:
        p.kill()
    assert "interrupted" in out, out + err
    assert "PanicException" not in err
    # The uninterrupted call takes several seconds; a prompt stop takes well under one.
    assert waited < 3.0, waited

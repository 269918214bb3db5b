"""Ctrl-C: each long call, on the first call of a fresh process, raises KeyboardInterrupt
within 0.5 s of SIGINT and leaves the interpreter usable."""

import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT

FIT_DATA = "{'frequency': np.linspace(6e3, 1.8e4, 400), 'mean_velocity_mm_per_s': np.linspace(1, 5, 400)}"
LONG_CALLS = {
    "evaluate": "stickslip.evaluate({'frequency': np.linspace(5e3, 2e4, 200000)})",
    "simulate": "stickslip.simulate({'min_settle_periods': 1000000, 'max_settle_periods': 1000000, 'max_steps': 1e10})",
    "sweep": "stickslip.sweep('amplitude', np.linspace(20, 160, 200000))",
    "fit": f"stickslip.fit({FIT_DATA}, ['friction_coefficient', 'damping', 'voltage_coefficient'])",
    "optimize": "stickslip.optimize(population=2000, generations=10**6, base={'steps_per_cycle': 256})",
}

PROGRAM = """
import sys, numpy as np, stickslip
print('ready', flush=True)
try:
    {call}
    print('finished', flush=True)
except KeyboardInterrupt:
    print('interrupted', flush=True)
    print(stickslip.simulate()['separated'], flush=True)
    sys.exit(3)
"""


@pytest.mark.parametrize("name", sorted(LONG_CALLS))
def test_ctrl_c_interrupts_the_first_call_within_half_a_second(name):
    program = PROGRAM.format(call=LONG_CALLS[name])
    p = subprocess.Popen([sys.executable, "-c", program], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # well inside the call, which runs for many seconds
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGINT)
        sent = time.monotonic()
        line = p.stdout.readline().strip()
        late = time.monotonic() - sent
        p.wait(timeout=60)
        # Read through the same buffers as readline (communicate would bypass them).
        out, err = p.stdout.read(), p.stderr.read()
    finally:
        p.kill()
    assert line == "interrupted", err
    assert late < 0.5, f"{name}: KeyboardInterrupt {late:.2f} s after SIGINT"
    # The interpreter goes on: a later call works, and nothing panicked.
    assert out.split() == ["False"] and p.returncode == 3, err
    assert "PanicException" not in err and "panicked" not in err

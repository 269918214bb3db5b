"""Evaluations per second from Python against the command line, on 8,000 Table 4 designs.

    python python/benches/throughput.py [path/to/stickslip]
"""

import json
import subprocess
import sys
import time

import numpy as np

import stickslip

N = 8000
BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/stickslip"
lines = (json.dumps({"frequency": 9306.0}) + "\n") * N

best_cli = best_py = float("inf")
for _ in range(3):
    t = time.perf_counter()
    subprocess.run([BIN, "evaluate"], input=lines, capture_output=True, text=True, check=True)
    best_cli = min(best_cli, time.perf_counter() - t)
    t = time.perf_counter()
    stickslip.evaluate({"frequency": np.full(N, 9306.0)})
    best_py = min(best_py, time.perf_counter() - t)
print(f"CLI evaluate: {N / best_cli:,.0f} designs/s ({best_cli:.3f} s)")
print(f"Python evaluate: {N / best_py:,.0f} designs/s ({best_py:.3f} s)")
print(f"Python / CLI time: {best_py / best_cli:.3f}")

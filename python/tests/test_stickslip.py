"""The Python module against the command line: the same numbers bit for bit, the same refusals.

The binary is found at $STICKSLIP_BIN, else target/release/stickslip of this repository.
"""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import stickslip
from conftest import BIN, ROOT


def cli(args, stdin=None):
    out = subprocess.run([BIN, *args], input=stdin, capture_output=True, text=True, check=True)
    return out.stdout


def seeded_designs(n, seed=11):
    rng = np.random.default_rng(seed)
    return {
        "horizontal_mass": rng.uniform(0.010, 0.100, n),
        "vertical_mass": rng.uniform(0.002, 0.020, n),
        "frequency": rng.uniform(5e3, 2e4, n),
        "phase": rng.uniform(0.0, np.pi, n),
        "amplitude": rng.uniform(20.0, 160.0, n),
    }


def test_evaluate_equals_the_command_line_bit_for_bit():
    designs = seeded_designs(1000)
    lines = [
        json.dumps({k: float(v[i]) for k, v in designs.items()}) for i in range(1000)
    ]
    rows = [json.loads(l) for l in cli(["evaluate"], "\n".join(lines) + "\n").splitlines()]
    ours = stickslip.evaluate(designs)
    assert len(rows) == 1000
    for figure in ["mean_velocity", "mean_power", "input_power", "min_normal_force"]:
        theirs = np.array([r.get(figure, np.nan) for r in rows], dtype=float)
        assert np.array_equal(ours[figure], theirs, equal_nan=True), figure
    assert all(("error" in r) == (e is not None) for r, e in zip(rows, ours["error"]))
    assert ours["separated"].dtype == bool and ours["settle_periods"].dtype == np.uint64


def test_simulate_and_trace_agree_with_the_command_line():
    theirs = json.loads(cli(["simulate", "--json", "--set", "frequency=11kHz"]))
    ours = stickslip.simulate({"frequency": "11 kHz"})
    for figure in ["mean_velocity", "mean_power", "input_power", "min_normal_force"]:
        assert ours[figure] == theirs[figure], figure
    csv = cli(["simulate", "--trace", "-", "--trace-duration", "2e-4", "--trace-rate", "1e6"])
    header, *rows = csv.strip().splitlines()
    cells = [r.split(",") for r in rows]
    t = stickslip.trace(duration=2e-4, rate=1e6)
    assert len(t["t"]) == len(cells) == 201
    assert np.array_equal(t["x"], np.array([float(c[1]) for c in cells]))
    assert np.array_equal(t["normal_force"], np.array([float(c[6]) for c in cells]))
    assert t["main_contact"] == [c[7] for c in cells]


def test_bad_input_raises_value_error_naming_the_key_and_range():
    with pytest.raises(ValueError, match=r"`frequency` must lie in \[1000, 50000\] Hz"):
        stickslip.evaluate({"frequency": [9e3, 1.0]})
    with pytest.raises(ValueError, match="unknown key `frequncy`"):
        stickslip.simulate({"frequncy": 1e4})
    with pytest.raises(ValueError, match="Hz, kHz, MHz"):
        stickslip.evaluate({"frequency": "9 kg"})
    with pytest.raises(ValueError, match=r"cannot be broadcast together: `frequency` \(2,\), `phase` \(3,\)"):
        stickslip.evaluate({"frequency": [9e3, 1e4], "phase": [1.0, 2.0, 3.0]})
    both = "given twice, as `friction_coefficient` and as `robot.friction_coefficient`"
    with pytest.raises(ValueError, match=both):
        stickslip.simulate({"friction_coefficient": 0.5, "robot.friction_coefficient": 1.0})
    with pytest.raises(ValueError, match=both):
        stickslip.evaluate({"friction_coefficient": [0.5], "robot.friction_coefficient": 1.0})
    with pytest.raises(ValueError, match="unknown figure `speed`"):
        stickslip.optimize(study={"objectives": ["max speed"]}, population=8, generations=1)


def test_units_presets_keys_and_sweep():
    assert stickslip.preset("table4")["frequency"] == 9306.0
    assert {k["key"] for k in stickslip.keys()} >= {"frequency", "phase", "seed"}
    r = stickslip.sweep("phase", ["0.25pi", "0.35pi"])
    assert r["mean_velocity"][1] == stickslip.simulate()["mean_velocity"]


def test_optimize_reports_each_generation_and_selects_a_design():
    seen = []
    r = stickslip.optimize(
        population=16, generations=3, seed=2, callback=lambda g, s: seen.append((g, s["evaluations"]))
    )
    assert [g for g, _ in seen] == [1, 2, 3]
    assert r["generations"] == 3 and len(r["population"]["frequency"]) == 16
    if r["selected"] is not None:
        assert 5e3 <= r["selected"]["frequency"] <= 2e4


def test_ctrl_c_during_optimize_returns_control():
    code = (
        "import stickslip, sys\n"
        "try:\n"
        "    stickslip.optimize(population=40, generations=10**6, callback=lambda g, s: print(g, flush=True))\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True); sys.exit(3)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "1"
    p.send_signal(signal.SIGINT)
    started = time.monotonic()
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 3 and "interrupted" in out
    assert time.monotonic() - started < 30


def test_fit_gives_the_command_lines_report():
    data = ROOT / "docs" / "fit-example.csv"
    preset = ROOT / "presets" / "prototype.toml"
    theirs = json.loads(cli(["fit", "--preset", str(preset), "--data", str(data),
                             "--free", "friction_coefficient,damping", "--json"]))
    ours = stickslip.fit(data, ["friction_coefficient", "damping"],
                         base=stickslip.load_preset(str(preset)))
    for key in ["friction_coefficient", "damping"]:
        assert ours["parameters"][key]["value"] == theirs["parameters"][key]["value"]
    assert ours["chi2"] == theirs["chi2"]
    with pytest.raises(ValueError, match="unknown key"):
        stickslip.fit(data, ["frictio"])

"""The documentation runs: the docstrings' examples (doctests), the sessions and notebook cells
of python/README.md, and the units the docstrings give are the engine's tables'."""

import doctest
import os
import re
import subprocess
import sys

import pytest

import stickslip
from conftest import ROOT

README = ROOT / "python" / "README.md"
CALLS = [stickslip.evaluate, stickslip.sweep, stickslip.simulate, stickslip.trace,
         stickslip.optimize, stickslip.fit]


def test_the_docstring_examples_run():
    results = doctest.testmod(stickslip, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert results.failed == 0
    assert results.attempted >= 20
    for call in CALLS:
        assert ">>> " in call.__doc__, f"{call.__name__} has no example"


def test_every_figure_is_documented_with_its_unit_from_the_table():
    for f in stickslip.figures():
        line = f"``{f['key']}`` ({f['unit'] or 'no unit'}): {f['doc']}"
        for call in [stickslip.evaluate, stickslip.simulate, stickslip.optimize]:
            assert line in call.__doc__, (call.__name__, line)
    for k in stickslip.keys():
        if k["section"] in ("robot", "drive"):
            assert f"``{k['key']}`` ({k['unit'] or 'no unit'})" in stickslip.evaluate.__doc__


def test_the_result_types_hold_the_tables_figures():
    figures = {f["key"] for f in stickslip.figures()}
    assert set(stickslip.Evaluation.__annotations__) == figures | {"settled", "settle_periods", "error"}
    assert figures <= set(stickslip.Simulation.__annotations__)
    s = stickslip.simulate()
    assert set(s) == set(stickslip.Simulation.__annotations__)
    assert set(s["energy_per_window"]) == set(stickslip.EnergyBalance.__annotations__)
    assert set(stickslip.evaluate({"frequency": [9e3]})) == set(stickslip.Evaluation.__annotations__)
    o = stickslip.optimize(population=8, generations=1)
    assert set(o) == set(stickslip.Optimization.__annotations__)


def test_the_readme_session_runs_and_shows_what_it_prints():
    text = README.read_text()
    sessions = re.findall(r"```pycon\n(.*?)```", text, re.S)
    assert sessions
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for i, session in enumerate(sessions):
            runner.run(parser.get_doctest(session, {}, f"README session {i}", str(README), 0))
    finally:
        os.chdir(cwd)
    assert runner.failures == 0 and runner.tries >= 10


def test_the_readme_notebook_cells_run():
    pytest.importorskip("matplotlib")
    cells = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(cells) >= 2
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", "\n".join(cells)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("fastest: ")

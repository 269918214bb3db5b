"""Shared by the tests: the repository root and the command line's binary."""

import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("STICKSLIP_BIN", str(ROOT / "target" / "release" / "stickslip"))

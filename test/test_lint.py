"""Lint: ruff (rules in ruff.toml) over the package, tests, benchmarks and docs scripts."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = Path(sys.executable).parent / "ruff"  # installed by scripts/setup.sh (requirements.txt)
    if not ruff.exists():  # (the GPU machine runs the solver tests with a bare Python)
        import pytest

        pytest.skip("ruff is not installed in this Python's environment")
    r = subprocess.run([str(ruff), "check", "--no-cache", "--output-format", "concise", "ice_melt_sim", "test", "bench",
                        "docs"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr

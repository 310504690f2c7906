"""The package type-checks: ``python -m mypy`` with the settings in pyproject.toml
([tool.mypy]: the ``wcmps`` package, the rung code in ``benchmarks/`` and ``scripts/``, the compiled
core through its stub wcmps/_core.pyi,
libraries without type information taken as untyped). A change that breaks an annotation
of the public API, or calls a function with the wrong arguments, fails here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mypy")

ROOT = Path(__file__).resolve().parents[1]


def test_the_package_type_checks(tmp_path) -> None:
    out = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache")],
                         capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert out.returncode == 0, out.stdout[-6000:] + out.stderr[-2000:]
    assert "Success" in out.stdout

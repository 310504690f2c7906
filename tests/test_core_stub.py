"""The compiled core's type stub (wcmps/_core.pyi) matches the module a user imports:
mypy's stubtest compares every name, class, property and enum member of the installed
``wcmps._core`` with the stub (read-only properties must be properties in the stub, stub-only
aliases private). pybind11's metaclass and AdvanceResult's placeholder constructor are
allowlisted, with the reason, in tests/stubtest_allowlist.txt."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mypy.stubtest")

ALLOWLIST = Path(__file__).with_name("stubtest_allowlist.txt")


def test_the_core_stub_matches_the_compiled_module(tmp_path) -> None:
    # from a folder without the source tree, whose wcmps/ has no compiled core
    out = subprocess.run([sys.executable, "-m", "mypy.stubtest", "wcmps._core", "--allowlist", str(ALLOWLIST)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]

"""The core headers compile without a warning under strict flags, in both builds the
project supports: the OpenMP build (the default) and the serial one (``WCMPS_OPENMP=OFF``,
or a compiler without OpenMP). The wheel's build uses ``-Wall -Wextra`` (CMakeLists.txt);
this check adds ``-Wpedantic -Wshadow`` and makes every warning an error. It compiles a
one-line translation unit that includes the whole core, syntax only (a few seconds)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CSRC = ROOT / "csrc"
FLAGS = ["-std=c++17", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Werror", "-fsyntax-only"]


def _compiler() -> str:
    for name in ("c++", "g++", "clang++"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no C++ compiler on PATH")


def _compile(tmp_path: Path, extra: list[str]) -> subprocess.CompletedProcess[str]:
    tu = tmp_path / "core_tu.cpp"
    tu.write_text('#include "core/solver.hpp"\nint main() { return 0; }\n')
    return subprocess.run([_compiler(), *FLAGS, *extra, f"-I{CSRC}", str(tu)],
                          capture_output=True, text=True, timeout=120)


def test_serial_core_compiles_without_warnings(tmp_path: Path) -> None:
    # -fopenmp-simd as in the wheel's options: the simd pragmas are read, no runtime
    r = _compile(tmp_path, ["-fopenmp-simd"])
    assert r.returncode == 0, r.stderr


def test_openmp_core_compiles_without_warnings(tmp_path: Path) -> None:
    probe = _compile(tmp_path, ["-fopenmp", "-DWCMPS_HAVE_OPENMP=1"])
    if probe.returncode != 0 and "omp.h" in probe.stderr:
        pytest.skip("the compiler has no OpenMP")
    assert probe.returncode == 0, probe.stderr

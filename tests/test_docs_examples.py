"""The documentation's runnable examples run as written.

The README's first Python block is run by ``tests/test_cli.py``; here: the example case file
through the command line to its own end time, the README's open-boundary block, and (slow,
``--full``) the user guide's tutorial blocks in sequence. Each runs in a subprocess in a
temporary folder, against the installed package.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _blocks(path: Path, lang: str = "python") -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", path.read_text(encoding="utf-8"), re.S)


def _run(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, env=env, timeout=timeout)


def test_example_case_runs_to_its_own_end_time(tmp_path: Path) -> None:
    """`wcmps run examples/sill_dam_break.py` with no options: the default resolution to T_END.

    With 0.5 m walls the splash off the sill left the scene's domain box at t = 0.49 s and
    the documented command exited with 3; the tank is now 1.0 m tall."""
    r = _run([sys.executable, "-m", "wcmps", "run", str(REPO / "examples" / "sill_dam_break.py"), "--no-output",
              "--no-progress", "--threads", "1"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "to t = 0.6 s" in r.stdout and "t = 0.6" in r.stdout.splitlines()[-1]


def test_readme_open_boundary_example_runs(tmp_path: Path) -> None:
    code = _blocks(REPO / "README.md")[1]
    assert "open_simulation" in code
    (tmp_path / "inlet.py").write_text(code)
    r = _run([sys.executable, "inlet.py"], tmp_path)
    assert r.returncode == 0, r.stderr
    m = re.search(r"'q': ([0-9.eE+-]+), 'depth': ([0-9.eE+-]+)", r.stdout)
    assert m, r.stdout
    q, depth = float(m.group(1)), float(m.group(2))
    assert q == pytest.approx(0.2, rel=0.05) and depth == pytest.approx(0.1, rel=0.05)  # what its comment says


@pytest.mark.slow
def test_user_guide_tutorial_runs_in_sequence(tmp_path: Path) -> None:
    """Sections 1-6 of the guide as one session: the tutorial's blocks build on each other.
    Before the probe block a fresh simulation is built, as its text says (``sim.run(t)`` runs
    *to* t, and the previous block left the simulation at t = 1.0)."""
    b = _blocks(REPO / "docs" / "user_guide.md")
    assert "Simulation(scene, params)" in b[2] and "rows.append" in b[4] and "CheckpointEvery" in b[6]
    fresh = b[2].split("sim.run")[0]
    code = "\n".join([*b[:4], fresh, b[4], "print('rows', len(df))", b[5], b[6], "print('end', sim.time)"])
    (tmp_path / "guide.py").write_text(code)
    r = _run([sys.executable, "guide.py"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "rows 41" in r.stdout and "end 2.0" in r.stdout
    assert (tmp_path / "out" / "particles.pvd").exists() and (tmp_path / "run" / "checkpoint.h5").exists()

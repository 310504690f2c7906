"""The documentation's runnable examples run as written.

The README's first Python block is run by ``tests/test_cli.py``; here: the example case files
through the command line, the README's open-boundary block, the embankment-weir example's
water balance, and (slow, ``--full``) the user guide's tutorial blocks in sequence and its weir
block against the numbers the guide quotes. Each runs in a subprocess in a
temporary folder, against the installed package.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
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
    """Sections 2-4 and 6 of the guide as one session: the tutorial's blocks build on each other
    (section 5's weir is a case of its own, below).
    Before the probe block a fresh simulation is built, as its text says (``sim.run(t)`` runs
    *to* t, and the previous block left the simulation at t = 1.0)."""
    b = _blocks(REPO / "docs" / "user_guide.md")
    assert "Simulation(scene, params)" in b[2] and "rows.append" in b[4] and "SectionFlux(x=0.75)" in b[5]
    checkpoint = next(x for x in b if "CheckpointEvery" in x)  # after the open-channel section's own block
    fresh = b[2].split("sim.run")[0]
    code = "\n".join([*b[:4], fresh, b[4], "print('rows', len(df))", b[5], checkpoint, "print('end', sim.time)"])
    (tmp_path / "guide.py").write_text(code)
    r = _run([sys.executable, "guide.py"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "rows 41" in r.stdout and "end 2.0" in r.stdout
    assert (tmp_path / "out" / "particles.pvd").exists() and (tmp_path / "run" / "checkpoint.h5").exists()


def _example(name: str):  # type: ignore[no-untyped-def]
    """The example file as a module, loaded the way ``wcmps run`` loads a case file."""
    from wcmps.sweep import load_case

    return load_case(REPO / "examples" / f"{name}.py").module


def test_embankment_weir_example_runs_from_the_command_line(tmp_path: Path) -> None:
    r = _run([sys.executable, "-m", "wcmps", "run", str(REPO / "examples" / "embankment_weir.py"), "--param",
              "spacing=0.02", "--t-end", "0.2", "--no-output", "--no-progress", "--threads", "1"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "t = 0.2" in r.stdout.splitlines()[-1]


def test_embankment_weir_example_keeps_its_water_and_measures_it() -> None:
    """The guide's open-channel example on a coarse lattice for 1 s: the inlet delivers the
    discharge asked, every particle is accounted for (fluid = initial + entered - removed),
    the nappe reaches the outlet, and the head and C come out finite."""
    ew = _example("embankment_weir")
    sim = ew.setup(0.02, threads=1)
    n0 = sim.n_fluid
    r, series = ew.run(sim, 1.0, progress=False)
    assert r.q_inlet == pytest.approx(ew.Q, rel=1e-12)
    assert sim.core.removed > 0 and sim.core.entered > 0
    assert sim.n_fluid == n0 + sim.core.entered - sim.core.removed
    assert series.shape[1] == 2 and np.all(np.isfinite(series[:, 1]))
    assert 0 < r.head < 0.2 and np.isfinite(r.C) and np.isfinite(r.q_crest) and r.q_crest > 0


@pytest.mark.slow
def test_user_guide_weir_block_gives_the_numbers_the_guide_states(tmp_path: Path) -> None:
    """Section 5's embankment weir as written (l0 = 0.01 m, 5 s, a few minutes): it prints
    the head, the crest discharge and C that the paragraph after it quotes (within 3 %, the
    drift within 2 mm: the run is deterministic on one machine, and the example script is
    bitwise the same case, but another CPU's rounding moves a long run)."""
    guide = (REPO / "docs" / "user_guide.md").read_text(encoding="utf-8")
    code = next(x for x in _blocks(REPO / "docs" / "user_guide.md") if "Outlet(x=1.0" in x)
    (tmp_path / "weir.py").write_text(code)
    r = _run([sys.executable, "weir.py"], tmp_path, timeout=1800)
    assert r.returncode == 0, r.stderr
    pattern = r"head ([0-9.]+) mm \(drift ([+-][0-9.]+) mm\), q over the crest ([0-9.]+) m2/s, C = ([0-9.]+)"
    got = re.search(pattern, r.stdout)
    stated = re.search(pattern, guide)
    assert got, r.stdout
    assert stated, "the guide's paragraph after the weir block no longer quotes the printed line"
    for g, w in zip(got.groups(), stated.groups()):
        if g.lstrip("+-") != g:  # the drift, a difference of two noisy means: within 2 mm
            assert float(g) == pytest.approx(float(w), abs=2.0), got.group(0)
        else:
            assert float(g) == pytest.approx(float(w), rel=0.03), got.group(0)


def test_user_guide_weir_block_is_the_example_case() -> None:
    """The guide's block and examples/embankment_weir.py build one case, bitwise (the guide
    quotes the script's numbers for the block): particles, parameters, inlet and outlet."""
    block = next(x for x in _blocks(REPO / "docs" / "user_guide.md") if "Outlet(x=1.0" in x)
    ns: dict[str, object] = {}
    exec(compile(block.split("sim.run(")[0], "guide_block", "exec"), ns)  # everything before the run
    a = ns["sim"].state()  # type: ignore[attr-defined]
    ew = _example("embankment_weir")
    sim = ew.setup(0.01)
    b = sim.state()
    for k in ("x", "y", "u", "v", "kind"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert ns["sim"].params == sim.params  # type: ignore[attr-defined]
    assert ns["sim"].inlets == sim.inlets and ns["sim"].outlets == sim.outlets  # type: ignore[attr-defined]
    assert ns["crest"].x == ew.X_CREST  # type: ignore[attr-defined]


def test_sluice_gate_example_keeps_its_water_and_contracts_the_jet(tmp_path: Path) -> None:
    """The gate example on a coarse lattice for 1 s: every particle is accounted for, the
    jet forms under the gate thinner than the opening and the upstream water deeper than
    it, the coefficients come out finite and Cv is at most about 1 (no energy gained
    between the reservoir and the jet); and the file runs as a case from the command line."""
    sg = _example("sluice_gate")
    sim = sg.setup(0.01, threads=1)
    n0 = sim.n_fluid
    r, series = sg.run(sim, 1.0, progress=False)
    assert sim.core.removed > 0 and sim.core.entered > 0
    assert sim.n_fluid == n0 + sim.core.entered - sim.core.removed
    assert r.q_inlet == pytest.approx(sg.design_discharge(), rel=1e-12)
    assert 0 < r.jet_depth < r.opening < r.upstream_depth
    assert all(np.isfinite([r.Cc, r.Cd, r.Cv, r.q_jet])) and r.q_jet > 0 and r.Cv < 1.05
    assert series.shape[1] == 3
    with pytest.raises(ValueError, match="opening must lie between"):
        sg.setup(0.01, opening=0.2)
    res = _run([sys.executable, "-m", "wcmps", "run", str(REPO / "examples" / "sluice_gate.py"), "--param",
                "spacing=0.01", "--t-end", "0.1", "--no-output", "--no-progress", "--threads", "1"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert "t = 0.1" in res.stdout.splitlines()[-1]

"""The study and maintenance scripts of ``scripts/`` answer ``--help`` and refuse bad
arguments with argparse's usage error (exit 2) before any work: an audit found one that
took ``--help`` for its output file (and wrote a file named ``--help`` into the checkout),
one that exited 0 on a missing folder, and several that ended a negative thread count in a
traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
ARGPARSE_SCRIPTS = sorted(p.name for p in SCRIPTS.glob("*.py") if "argparse" in p.read_text(encoding="utf-8"))


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    # from an empty folder: a script that wrongly takes an argument as a file name writes there
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120, cwd=tmp_path)


@pytest.mark.parametrize("name", ARGPARSE_SCRIPTS + ["reassemble_runs.py"])
def test_help_exits_0_and_writes_nothing(tmp_path: Path, name: str) -> None:
    r = _run(tmp_path, str(SCRIPTS / name), "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip()
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("args, message", [
    (["open_boundary_scene_digest.py"], "required: OUT_FILE"),
    (["migrate_input_hash.py", "no_such_folder"], "is not a folder"),
    (["carry_over_equivalent.py", "record", "--results", "no_such", "--work", "w", "--threads", "2"],
     "not a folder of stored results"),
    (["dahan_ghaleh_bed_suction.py", "--spacing", "0.4", "--threads", "-1", "--out", "x.json"], "--threads must be"),
    (["dahan_ghaleh_jet_energy.py", "--spacing", "0.3", "--threads", "-1", "--out", "x.json"], "--threads must be"),
    (["dahan_ghaleh_wall_roughness.py", "--spacing", "0.3", "--threads", "-1", "--out", "x.json"],
     "--threads must be"),
    (["dam_break_stabiliser_map.py", "--threads", "-1", "--out", "x.json"], "--threads must be"),
    (["dam_break_energy_budget.py", "--resolution", "20", "--threads", "0", "--out", "x.json"], "--threads must be"),
    (["hydrostatic_wall_pressure.py", "--threads", "0", "--out", "x.json"], "--threads must be"),
    (["broad_crested_wall_pressure.py", "--threads", "0", "--out", "x.json"], "--threads must be"),
    (["broad_crested_wall_pressure.py", "--head", "1.0", "--out", "x.json"], "--head values must be in"),
    (["ogee_wall_pressure.py", "--threads", "0", "--out", "x.json"], "--threads must be"),
    (["ogee_wall_pressure.py", "--resolution", "100", "--out", "x.json"], "--resolution values must be in"),
    (["perf_ab.py", "--sizes", "abc"], "--sizes must be comma-separated integers"),
    (["refined_walls.py", "--threads", "0", "--out", "x.json"], "--threads must be"),
    (["refined_walls.py", "--refinement", "5", "--out", "x.json"], "--refinement values must be in [1, 4]"),
    (["perf_ab.py", "--steps", "0"], "--steps and --repeats must be >= 1"),
    (["reassemble_runs.py", "only-one-argument"], ""),
])
def test_bad_arguments_are_a_usage_error_before_any_work(tmp_path: Path, args: list[str], message: str) -> None:
    r = _run(tmp_path, str(SCRIPTS / args[0]), *args[1:])
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    assert message in r.stderr and "Traceback" not in r.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("args, message", [
    (["--spacing", "-1"], "spacing must be a positive finite number"),
    (["--t-end", "0"], "--t-end must be > 0"),
    (["--png", "no_such_folder/w.png"], "its folder does not exist"),
])
def test_the_weir_example_refuses_bad_options_before_it_runs(tmp_path: Path, args: list[str], message: str) -> None:
    """An audit: a bad --png folder failed only after the whole run, --spacing -1 in a
    traceback, and --t-end 0 printed 'drift +nan'."""
    example = Path(__file__).resolve().parents[1] / "examples" / "embankment_weir.py"
    r = _run(tmp_path, str(example), *args)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr[-400:]
    assert not any(tmp_path.iterdir())

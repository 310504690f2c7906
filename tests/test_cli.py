"""The `wcmps` command line (wcmps.cli) and the README's API example."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Callable

import meshio
import numpy as np
import pytest

from wcmps import validation
from wcmps.cli import EXIT_CODES_HELP, PNG_FIELDS, main
from wcmps.sweep import make_simulation

REPO = Path(__file__).resolve().parents[1]

FAKE_RUNG = '''
"""A fake rung for the CLI tests: no simulation, results from its inputs."""
from wcmps.errors import SimulationDiverged

NAME = "{name}"
TITLE = "Fake rung {name}"
DESCRIPTION = "A fake rung."
RUNTIME = {{"quick": 1, "default": 600, "full": "about 2 h"}}
TARGETS = [{{"metric": "err", "op": "<=", "value": 0.1, "where": "finest", "label": "error"}},
           {{"metric": "err", "op": "<=", "value": 0.1, "where": "long", "label": "long run"}}]
MODE = "{mode}"


def inputs(level):
    return {{"mode": MODE}}


def run(level, *, results_dir, threads=0, progress=None):
    if MODE == "diverge":
        raise SimulationDiverged("velocity above the bound", step=7, time=0.01, particle_ids=[1],
                                 good_step=6, good_time=0.009, status="velocity")
    err = 0.05 if MODE == "pass" else 0.5
    run = {{"label": "n=10", "resolution": 10, "spacing": 0.1, "particles": 100, "steps": 10,
           "wall_s": 0.01, "threads": threads, "particle_steps_per_s": 1e5, "err": err}}
    return {{"runs": [run], "plots": [], "pareto": {{"error_metric": "err", "cost_metric": "wall_s"}}}}
'''


TANK_CASE = textwrap.dedent("""
    from wcmps import Rectangle, Scene, SolverParams
    scene = Scene(spacing=0.05)
    scene.add_box(0.0, 0.0, 0.5, 0.4)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.25))
    params = SolverParams(spacing=0.05, velocity_scale=1.6, artificial_viscosity=0.05)
    T_END = 0.01
""")
"""A case file with a module-level scene and params (no setup())."""


@pytest.fixture
def fake_rungs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """Three fake rungs (pass, miss, diverge) registered in the ladder."""
    pkg = tmp_path / "fake_rungs_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    rungs = {}
    for mode in ("pass", "miss", "diverge"):
        name = f"fake_{mode}"
        (pkg / f"{name}.py").write_text(FAKE_RUNG.format(name=name, mode=mode))
        rungs[name] = f"fake_rungs_pkg.{name}"
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(validation, "RUNGS", {**validation.RUNGS, **rungs})
    return rungs


def test_help_lists_commands_and_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("validate", "report", "run", "list", "bench", "sweep"):
        assert cmd in out
    assert EXIT_CODES_HELP.strip() in out
    assert main(["validate", "--help"]) == 0
    assert "--strict" in capsys.readouterr().out


def test_usage_errors_exit_2_without_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["validate", "--quick", "--full"]) == 2
    capsys.readouterr()
    assert main(["validate", "no_such_rung"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown rung 'no_such_rung'" in err and "Traceback" not in err
    assert main(["run", "hydrostatic", "--param", "resolution=8", "--param", "courant=3", "--t-end", "0.01"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wcmps: error: case 'hydrostatic' with resolution=8, courant=3: courant must be in (0, 1]")
    assert err.count("\n") == 1
    assert main(["run", "hydrostatic", "--param", "bogus=1", "--t-end", "0.01"]) == 2
    assert main(["run", "hydrostatic"]) == 2  # the rung has no T_END: --t-end needed
    assert "--t-end" in capsys.readouterr().err
    assert main(["report", "--results", "/nonexistent/results"]) == 2
    capsys.readouterr()
    assert main(["report", "--notes-file", "/nonexistent/notes.md"]) == 2
    assert "notes file /nonexistent/notes.md cannot be read" in capsys.readouterr().err
    capsys.readouterr()
    for bad in ("-5", "nan", "inf", "soon"):
        assert main(["validate", "hydrostatic", "--quick", "--time-budget", bad]) == 2
        err = capsys.readouterr().err
        assert "--time-budget" in err and "Traceback" not in err


def test_list_shows_runtime_estimates(fake_rungs: dict[str, str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("fake_pass"))
    assert "1 s" in line and "10 min" in line and "about 2 h" in line
    assert re.search(r"^hydrostatic\s+Hydrostatic tank\s+", out, re.M)


def test_validate_exit_codes_summary_and_report(fake_rungs: dict[str, str], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    res, rep = tmp_path / "res", tmp_path / "rep"
    args = ["--quick", "--results", str(res), "--out", str(rep), "--no-pdf"]
    assert main(["validate", "fake_pass", "fake_miss", *args]) == 0  # a miss is not an error...
    out = capsys.readouterr().out
    assert re.search(r"fake_pass\s+error\s+0\.05\s+<= 0\.1\s+finest\s+PASS", out)
    assert re.search(r"fake_miss\s+error\s+0\.5\s+<= 0\.1\s+finest\s+MISS", out)
    assert "fake_pass: 1 pass, 0 miss, 1 n/a (ran in" in out
    assert (res / "fake_pass.json").exists() and (rep / "validation.md").exists()
    md = (rep / "validation.md").read_text()
    assert "Fake rung fake_pass" in md and "Fake rung fake_miss" in md
    assert main(["validate", "fake_pass", "fake_miss", "--strict", *args]) == 1  # ...unless --strict
    out = capsys.readouterr().out
    assert "stored result, up to date" in out  # not rerun: same inputs and code
    assert main(["validate", "fake_pass", *args, "--strict", "--no-report"]) == 0
    capsys.readouterr()
    assert main(["validate", "fake_diverge", "fake_pass", *args]) == 3  # a failed rung does not stop the others
    cap = capsys.readouterr()
    assert "rung fake_diverge failed: simulation diverged at step 7" in cap.err and "Traceback" not in cap.err
    assert "fake_pass: 1 pass" in cap.out
    assert main(["report", "--results", str(res), "--out", str(tmp_path / "rep2"), "--no-pdf"]) == 0
    assert (tmp_path / "rep2" / "validation.md").exists()
    data = json.loads((res / "fake_miss.json").read_text())
    # the stored command rewrites this file: it names the folder, which is not the level's default
    assert data["level"] == "quick"
    assert data["provenance"]["elapsed_s"] >= 0.0  # the whole rung's wall time, for the report
    assert data["command"] == f"wcmps validate fake_miss --quick --results {res.resolve().as_posix()} --force"


def test_regenerate_command_names_the_folder_unless_it_is_the_default(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from wcmps.validation import Level, regenerate_command

    monkeypatch.chdir(tmp_path)
    assert regenerate_command("ogee", Level.DEFAULT, "results/default") == "wcmps validate ogee --force"
    assert regenerate_command("ogee", Level.FULL, tmp_path / "results") == "wcmps validate ogee --full --force"
    assert regenerate_command("ogee", "default", "results") == "wcmps validate ogee --results results --force"
    assert regenerate_command("ogee", "quick", "/elsewhere/r") == \
        "wcmps validate ogee --quick --results /elsewhere/r --force"


def test_run_rung_outputs_checkpoint_and_restart(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    base = ["run", "hydrostatic", "--param", "resolution=8", "--threads", "1", "--out", str(out),
            "--checkpoint-every", "0.01", "--output-every", "0.01", "--no-progress"]
    n = make_simulation("hydrostatic", {"resolution": 8}).n_active
    assert main([*base, "--t-end", "0.02"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "ok" and info["time"] == pytest.approx(0.02) and info["particles"] == n
    assert (out / "checkpoint.h5").exists() and (out / "particles.pvd").exists()
    vtus = sorted(out.glob("particles_*.vtu"))
    assert len(vtus) == 3  # t = 0, 0.01, 0.02
    mesh = meshio.read(vtus[-1])
    assert len(mesh.points) == n and {"pressure", "velocity", "kind"} <= set(mesh.point_data)
    capsys.readouterr()
    assert main([*base, "--t-end", "0.03", "--restart"]) == 0
    out_text = capsys.readouterr().out
    assert "restarted from" in out_text and "t = 0.02" in out_text
    assert "(4 VTU files, 2 of them by this run)" in out_text  # the collection (this run rewrote t = 0.02)
    info2 = json.loads((out / "run.json").read_text())
    assert info2["time"] == pytest.approx(0.03) and info2["step"] > info["step"]
    assert info2["steps_run"] == info2["step"] - info["step"]
    assert len(sorted(out.glob("particles_*.vtu"))) == 4


def test_run_restart_of_an_open_channel_continues_bitwise(tmp_path: Path) -> None:
    # inlets and outlets: the restart must enter the same particles at the same steps
    from wcmps import io

    def run(out: Path, t_end: str, *extra: str) -> None:
        assert main(["run", "open_channel", "--param", "resolution=4", "--threads", "1", "--out", str(out),
                     "--checkpoint-every", "0.0137", "--no-output", "--no-progress", "--t-end", t_end, *extra]) == 0

    run(tmp_path / "a", "0.0137")
    run(tmp_path / "a", "0.03", "--restart")
    run(tmp_path / "b", "0.03")
    a, b = (io.read_snapshot(tmp_path / d / "checkpoint.h5") for d in ("a", "b"))
    assert a["step"] == b["step"] and a["open_boundaries"]["next_id"] == b["open_boundaries"]["next_id"]
    for k in a["arrays"]:
        np.testing.assert_array_equal(a["arrays"][k], b["arrays"][k], err_msg=k)


def test_run_diverged_exit_3_keeps_last_good_state(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "div"
    rc = main(["run", "hydrostatic", "--param", "resolution=8", "--param", "velocity_bound=1e-6", "--threads", "1",
               "--t-end", "0.1", "--out", str(out), "--no-progress"])
    assert rc == 3
    err = capsys.readouterr().err
    assert err.startswith("wcmps: error: simulation diverged at step") and "Traceback" not in err
    assert (out / "last_good.vtu").exists()
    assert json.loads((out / "run.json").read_text())["status"] == "diverged"


def test_run_case_file_and_no_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    out = tmp_path / "o"
    assert main(["run", str(case), "--threads", "1", "--out", str(out), "--no-output", "--max-steps", "5"]) == 0
    assert "5 steps in" in capsys.readouterr().out
    assert not out.exists()
    example = REPO / "examples" / "sill_dam_break.py"
    assert main(["run", str(example), "--threads", "1", "--param", "resolution=6", "--t-end", "0.01",
                 "--out", str(out), "--fluid-only", "--no-progress"]) == 0
    assert meshio.read(out / "particles_00000.vtu").points.shape[0] == 6 * 5  # 0.24 x 0.3 m at l0 = 0.05


def test_run_png_draws_the_last_state(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from wcmps import plot

    assert set(PNG_FIELDS) == {f.value for f in plot.Field}  # the parser's copy of the fields
    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    out = tmp_path / "o"
    assert main(["run", str(case), "--threads", "1", "--out", str(out), "--no-output", "--max-steps", "3",
                 "--png", "speed"]) == 0
    png = out / "particles_speed.png"
    assert f"plot: {png}" in capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and sorted(p.name for p in out.iterdir()) == [png.name]
    # an unknown field is a usage error before anything runs
    assert main(["run", str(case), "--out", str(tmp_path / "x"), "--png", "pressure"]) == 2
    assert "invalid choice: 'pressure'" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_bench(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--sizes", "6", "--steps", "3", "--warmup", "1", "--threads", "1",
                 "--json", str(tmp_path / "b.json")]) == 0
    assert "particle-steps/s" in capsys.readouterr().out
    b = json.loads((tmp_path / "b.json").read_text())
    r = b["runs"][0]
    assert r["steps"] == 3 and r["particle_steps_per_s"] > 0
    # fluid particle-steps: the same wall time over the fluid particles only
    assert 0 < r["fluid_particles"] < r["particles"]
    assert r["fluid_particle_steps_per_s"] == pytest.approx(r["particle_steps_per_s"] * r["fluid_particles"] / r["particles"])
    assert main(["bench", "--sizes", "x"]) == 2


def test_console_script_and_module_entry_points(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    r = subprocess.run([sys.executable, "-m", "wcmps", "list"], cwd=tmp_path, capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0 and "hydrostatic" in r.stdout
    r = subprocess.run([sys.executable, "-m", "wcmps", "validate", "nope"], cwd=tmp_path, capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().startswith("wcmps: error: unknown rung")


def _readme_blocks(lang: str) -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    return re.findall(rf"```{lang}\n(.*?)```", text, re.S)


def test_readme_opens_with_the_two_commands() -> None:
    first = _readme_blocks("bash")[0].strip().splitlines()
    assert first == ['pip install . && wcmps validate --quick', 'pip install ".[test]" && pytest']
    ci = (REPO / ".ci" / "run").read_text()
    assert 'pip install ".[test]"' in ci and "\npytest\n" in ci and "wcmps validate --quick" in ci


def test_readme_api_example_runs(tmp_path: Path) -> None:
    code = _readme_blocks("python")[0]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env["MPLBACKEND"] = "Agg"
    (tmp_path / "example.py").write_text(code)
    r = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "fluid particles" in r.stdout and "front at x" in r.stdout
    assert (tmp_path / "sill_dam_break.png").stat().st_size > 10_000


def test_readme_exit_codes_match_the_cli() -> None:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    for code in ("0", "1", "2", "3", "4", "130"):
        assert re.search(rf"^\|\s*`?{code}`?\s*\|", text, re.M), f"exit code {code} missing from the README"


SILL = str(REPO / "examples" / "sill_dam_break.py")
TINY = ["--param", "resolution=5", "--no-progress", "--threads", "1", "--t-end", "0.01"]


@pytest.mark.parametrize("args, code, message", [
    # each of these once crashed, hung, exited 0 or 3, or printed a multi-line dump
    (["run", SILL, *TINY, "--no-output", "--threads", "100000"], 2, "threads must be at most 1024"),
    (["run", SILL, "--param", "resolution=5", "--no-output", "--t-end", "1e-300"], 2, "at least 1e-09 s"),
    (["run", SILL, "--param", "resolution", "--no-output", "--t-end", "0.01"], 2, "must look like NAME=VALUE"),
    (["run", SILL, *TINY, "--no-output", "--param", "resolution=6"], 2, "--param resolution given twice"),
    (["run", SILL, "--param", "resolution=abc", "--no-output", "--t-end", "0.01"], 2,
     "setup() argument resolution takes a number (its default is 15), got 'abc'"),
    (["run", SILL, "--param", "resolution=true", "--no-output", "--t-end", "0.01"], 2, "takes a number"),
    (["run", SILL, "--param", "resolution=0", "--no-output", "--t-end", "0.01"], 2,
     "setup(resolution=0) raised ZeroDivisionError"),
    (["run", SILL, *TINY, "--no-output", "--param", "free_slip=maybe"], 2, "free_slip is a flag: give true or false"),
    (["run", SILL, *TINY, "--no-output", "--param", "gravity=abc"], 2, "gravity=[0.0,-9.81]"),
    (["run", SILL, *TINY, "--no-output", "--param", "threads=2"], 2, "threads is set by the thread count"),
    (["run", SILL, *TINY, "--output-every", "1e-8"], 2, "would write"),
    (["sweep", SILL, "--param", "resolution=,", "--t-end", "0.01", "--no-progress"], 2, "has an empty value"),
    (["sweep", SILL, "--param", "resolution=5", "--t-end", "0.01", "--scheduler", "bogus"], 2, "tcp://host:port"),
    (["sweep", SILL, "--param", "bogus=1", "--t-end", "0.01", "--no-progress"], 2, "'bogus' is not a SolverParams field"),
    (["sweep", SILL, "--param", "resolution=abc", "--t-end", "0.01", "--no-progress"], 2, "takes a number"),
])
def test_bad_command_lines_get_one_clear_line_and_the_right_code(args: list[str], code: int, message: str,
                                                                 tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(args) == code
    out, err = capsys.readouterr()
    assert message in err.strip().splitlines()[-1] and "Traceback" not in err  # one line (after argparse's usage)
    assert "particles (" not in out  # refused before the run's banner: nothing was built or run
    assert not any(tmp_path.iterdir())  # and no folder was made


def test_bad_case_files_and_output_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    src = Path(SILL).read_text()
    cases = {"syntax.py": "def setup(:\n", "imports.py": "import no_such_module_here\n",
             "exits.py": "raise SystemExit(0)\n", "negative.py": src.replace("T_END = 0.6", "T_END = -1"),
             "text.py": src.replace("T_END = 0.6", 'T_END = "abc"'),
             "numeric_text.py": src.replace("T_END = 0.6", 'T_END = "0.1"')}
    expect = {"syntax.py": "failed to import: SyntaxError", "imports.py": "failed to import: ModuleNotFoundError",
              "exits.py": "called sys.exit(0) while being imported", "negative.py": "T_END must be a positive number",
              "text.py": "T_END must be a positive number", "numeric_text.py": "T_END must be a positive number"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        assert main(["run", name, "--param", "resolution=5", "--no-output", "--no-progress"]) == 2, name
        assert expect[name] in capsys.readouterr().err, name
    assert main(["run", str(tmp_path), "--no-output", "--t-end", "0.01"]) == 2
    assert "is a directory" in capsys.readouterr().err
    (tmp_path / "afile").write_text("")
    for out in ("afile", "afile/sub"):  # an output folder that cannot be made: exit 4 before the run
        assert main(["run", SILL, *TINY, "--out", out]) == 4, out
        assert "cannot write output to" in capsys.readouterr().err
        assert main(["sweep", SILL, "--param", "resolution=5", "--t-end", "0.01", "--no-progress", "--out", out]) == 4
        assert "cannot write sweep results to" in capsys.readouterr().err


def test_restart_problems_are_usage_errors_and_leave_nothing_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", SILL, *TINY, "--checkpoint-every", "0.005", "--out", "ck"]) == 0
    capsys.readouterr()
    # an end time before the checkpoint's: not a silent success
    assert main(["run", SILL, "--param", "resolution=5", "--no-progress", "--threads", "1", "--t-end", "0.005",
                 "--out", "ck", "--no-output", "--restart"]) == 2
    assert "after the end time 0.005 s" in capsys.readouterr().err
    # a collection that is not a PVD file is named, not parsed into a traceback nor overwritten
    (tmp_path / "ck" / "particles.pvd").write_text("<bad")
    assert main(["run", SILL, "--param", "resolution=5", "--no-progress", "--threads", "1", "--t-end", "0.02",
                 "--out", "ck", "--restart"]) == 2
    assert "ck/particles.pvd: it is not a readable PVD collection" in capsys.readouterr().err
    assert (tmp_path / "ck" / "particles.pvd").read_text() == "<bad"
    # a junk checkpoint: refused, and no empty collection is left in its folder
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "checkpoint.h5").write_text("junk")
    assert main(["run", SILL, *TINY, "--out", "junk", "--restart"]) == 2
    assert "checkpoint.h5" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "junk").iterdir()) == ["checkpoint.h5"]


def test_vectors_and_flags_from_the_command_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", SILL, *TINY, "--param", "gravity=[0,-1.62]", "--param", "free_slip=on", "--out", "g"]) == 0
    params = json.loads((tmp_path / "g" / "run.json").read_text())["params"]
    assert params["gravity"] == [0.0, -1.62] and params["free_slip"] is True


def test_run_stopped_by_max_steps_says_so_and_keeps_its_last_state(tmp_path: Path) -> None:
    example = REPO / "examples" / "sill_dam_break.py"
    out = tmp_path / "o"
    assert main(["run", str(example), "--threads", "1", "--param", "resolution=6", "--t-end", "1",
                 "--max-steps", "3", "--out", str(out), "--checkpoint-every", "0.5", "--no-progress"]) == 0
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"] == "max_steps" and summary["step"] == 3 and "before t_end" in summary["error"]
    frames = sorted(out.glob("particles_*.vtu"))
    assert len(frames) == 2  # t = 0 and the state it stopped in
    assert (out / "checkpoint.h5").exists()
    # a run that reaches its end time is "ok"
    assert main(["run", str(example), "--threads", "1", "--param", "resolution=6", "--t-end", "0.002",
                 "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "p" / "run.json").read_text())["status"] == "ok"


def test_bench_without_warmup(tmp_path: Path) -> None:
    assert main(["bench", "--sizes", "6", "--steps", "2", "--warmup", "0", "--threads", "1",
                 "--json", str(tmp_path / "b.json")]) == 0
    assert json.loads((tmp_path / "b.json").read_text())["runs"][0]["steps"] == 2
    assert main(["bench", "--sizes", "6", "--warmup", "-1"]) == 2


def test_spacing_of_a_case_without_setup_is_explained(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    case = tmp_path / "closed.py"
    case.write_text(TANK_CASE)  # module-level scene and params, no setup()
    assert main(["run", str(case), "--param", "spacing=0.03", "--no-output"]) == 2
    assert "only a setup() argument can change it" in capsys.readouterr().err


def test_report_input_errors_exit_2_and_validate_checks_its_folders_first(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    res = tmp_path / "res"
    res.mkdir()
    (res / "hydrostatic.json").write_text('{"schema": 1, "rung": "hydro')  # truncated
    assert main(["report", "--results", str(res), "--out", str(tmp_path / "rep"), "--no-pdf"]) == 2
    assert "malformed JSON" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["report", "--results", str(afile), "--out", str(tmp_path / "rep")]) == 2
    assert "is a file, not a directory" in capsys.readouterr().err
    (res / "hydrostatic.json").unlink()
    assert main(["report", "--results", str(res), "--out", str(tmp_path / "rep"), "--no-pdf",
                 "--studies", str(tmp_path / "nostudies")]) == 2
    assert f"--studies {tmp_path / 'nostudies'} is not a folder of study files" in capsys.readouterr().err
    assert main(["report", "--results", str(res), "--out", str(tmp_path / "rep"), "--no-pdf"]) == 0
    assert "the report lists no studies outside the ladder (give --studies DIR" in capsys.readouterr().out
    # an --out that cannot be written fails before any rung runs
    assert main(["validate", "hydrostatic", "--quick", "--results", str(tmp_path / "r"), "--out", str(afile)]) == 4
    assert not (tmp_path / "r" / "hydrostatic.json").exists()


def test_validate_table_and_report_evaluate_targets_alike() -> None:
    runs = [{"label": "a", "resolution": None, "x": 1.0}, {"label": "b", "resolution": None, "x": float("-inf")}]
    data = {"runs": runs, "targets": [
        {"metric": "x", "op": "!=", "value": 2.0, "where": "finest"},  # no resolution: the first run
        {"metric": "x", "op": "<=", "value": 0.5, "where": "all"},     # -inf in one run, the other misses: MISS
        {"metric": "x", "op": "<=", "value": 0.5, "where": "a"},
        {"metric": "x", "op": "<=", "value": 0.5, "where": "nowhere"}]}
    ev = validation.evaluate_targets(data)
    assert [t["passed"] for t in ev] == [True, False, False, None]
    assert ev[0]["measured"] == 1.0 and ev[2]["measured"] == 1.0


def test_a_restart_keeps_the_schedules_of_the_run_it_continues(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    """The guide's two-leg recipe gave no intervals, so the second leg wrote output every
    t_end / 20 of its own end time: other steps than the run it continued (0.79 m apart)."""
    from wcmps import io

    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress"]
    assert main([*base, "--t-end", "0.02", "--checkpoint-every", "0.01", "--out", str(tmp_path / "legs")]) == 0
    capsys.readouterr()
    assert main([*base, "--t-end", "0.04", "--out", str(tmp_path / "legs"), "--restart"]) == 0
    assert "restart: --output-every 0.001 and --checkpoint-every 0.01 s from" in capsys.readouterr().out
    info = json.loads((tmp_path / "legs" / "run.json").read_text())
    assert info["output_every"] == pytest.approx(0.001) and info["checkpoint_every"] == 0.01
    assert main([*base, "--t-end", "0.04", "--checkpoint-every", "0.01", "--output-every", "0.001",
                 "--out", str(tmp_path / "one")]) == 0
    a, b = (io.read_snapshot(tmp_path / d / "checkpoint.h5") for d in ("legs", "one"))
    assert a["step"] == b["step"]
    for k in a["arrays"]:
        np.testing.assert_array_equal(a["arrays"][k], b["arrays"][k], err_msg=k)


def test_a_restart_without_param_takes_the_param_values_of_the_run_it_continues(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A user audit: `--restart` after a `--param resolution=...` run built the case's default
    simulation and was refused by the checkpoint check ("spacing: checkpoint ..., simulation
    ..."), advice meant for the Python API. run.json records the values; a restart without
    --param now takes them, and the legs are bitwise one run."""
    from wcmps import io

    base = ["run", SILL, "--threads", "1", "--no-progress", "--output-every", "0.001", "--checkpoint-every", "0.01"]
    assert main([*base, "--param", "resolution=5", "--t-end", "0.01", "--out", str(tmp_path / "legs")]) == 0
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--out", str(tmp_path / "legs"), "--restart"]) == 0
    assert "restart: --param resolution=5 from" in capsys.readouterr().out
    assert json.loads((tmp_path / "legs" / "run.json").read_text())["overrides"] == {"resolution": 5}
    assert main([*base, "--param", "resolution=5", "--t-end", "0.02", "--out", str(tmp_path / "one")]) == 0
    a, b = (io.read_snapshot(tmp_path / d / "checkpoint.h5") for d in ("legs", "one"))
    assert a["step"] == b["step"]
    for k in a["arrays"]:
        np.testing.assert_array_equal(a["arrays"][k], b["arrays"][k], err_msg=k)
    # a --param given on the restart is the user's: used as given (here refused by the checkpoint)
    assert main([*base, "--param", "resolution=6", "--t-end", "0.03", "--out", str(tmp_path / "legs"),
                 "--restart"]) == 2
    assert "spacing" in capsys.readouterr().err


def test_legs_ending_where_the_schedule_overshoots_the_end_time_are_still_one_run(tmp_path: Path) -> None:
    """An audit: ten outputs of 0.001 s end at 0.010000000000000002, where one run to 0.02
    stops; a leg run to --t-end 0.01 stopped 2e-18 s earlier and its restart differed from
    the uninterrupted run in the last bits (x by 1e-11). The leg now ends on the grid."""
    from wcmps import io

    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--output-every", "0.001",
            "--checkpoint-every", "0.02"]
    assert main([*base, "--t-end", "0.01", "--out", str(tmp_path / "legs")]) == 0
    first = io.read_snapshot(tmp_path / "legs" / "checkpoint.h5")
    assert first["time"] == 0.010000000000000002
    assert main([*base, "--t-end", "0.02", "--out", str(tmp_path / "legs"), "--restart"]) == 0
    assert main([*base, "--t-end", "0.02", "--out", str(tmp_path / "one")]) == 0
    a, b = (io.read_snapshot(tmp_path / d / "checkpoint.h5") for d in ("legs", "one"))
    assert a["step"] == b["step"] and a["time"] == b["time"]
    for k in a["arrays"]:
        np.testing.assert_array_equal(a["arrays"][k], b["arrays"][k], err_msg=k)


def test_a_restart_from_the_previous_checkpoint_says_which_file(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ck"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--no-output",
            "--checkpoint-every", "0.005", "--out", str(out)]
    assert main([*base, "--t-end", "0.01"]) == 0
    latest = out / "checkpoint.h5"
    latest.write_bytes(latest.read_bytes()[: latest.stat().st_size // 2])  # a damaged latest checkpoint
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--restart"]) == 0
    cap = capsys.readouterr()
    assert cap.err.startswith("wcmps: warning: cannot read snapshot") and "RuntimeWarning" not in cap.err
    assert f"restarted from {out / 'checkpoint.prev.h5'}" in cap.out


def test_output_paths_that_are_folders_and_bench_sizes_are_refused_first(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    (out / "checkpoint.h5").mkdir(parents=True)  # it used to be written into: o/checkpoint.h5/checkpoint.h5
    assert main(["run", SILL, *TINY, "--checkpoint-every", "0.005", "--out", str(out)]) == 4
    assert "checkpoint.h5: it is a folder" in capsys.readouterr().err
    assert not any((out / "checkpoint.h5").iterdir()) and not (out / "run.json").exists()
    assert main(["bench", "--sizes", "6,100000", "--steps", "1", "--threads", "1"]) == 2  # exit 3 before
    assert "--sizes 100000" in capsys.readouterr().err
    (tmp_path / "b.json").mkdir()
    assert main(["bench", "--sizes", "6", "--steps", "1", "--threads", "1", "--json", str(tmp_path / "b.json")]) == 4
    cap = capsys.readouterr()
    assert "it is a folder" in cap.err and "particle-steps/s" not in cap.out  # before the measurement
    assert main(["run", "dam_break_map", "--t-end", "1"]) == 2
    assert "not a case to run or sweep" in capsys.readouterr().err


def test_a_closed_stdout_does_not_stop_a_run(tmp_path: Path) -> None:
    """`wcmps run ... | head -1` ended with "unexpected BrokenPipeError", exit 3."""
    with subprocess.Popen([sys.executable, "-m", "wcmps", "run", SILL, "--param", "resolution=5", "--threads", "1",
                           "--t-end", "0.01", "--no-progress", "--out", str(tmp_path / "o")],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path) as proc:
        assert proc.stdout is not None and proc.stderr is not None
        proc.stdout.close()  # the reader goes away before the first line
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=120) == 0, err
    assert "BrokenPipe" not in err
    assert json.loads((tmp_path / "o" / "run.json").read_text())["status"] == "ok"


def test_the_end_state_is_the_last_frame_and_the_previous_checkpoint_is_an_earlier_state(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An output interval that does not divide --t-end left the end state without a frame;
    the end-of-run checkpoint rewrote the state the schedule had just written, so
    checkpoint.prev.h5 held the same state as checkpoint.h5 (no earlier one to fall back on)."""
    from wcmps import io

    out = tmp_path / "o"
    assert main(["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--t-end", "0.01",
                 "--output-every", "0.003", "--checkpoint-every", "0.005", "--out", str(out)]) == 0
    times = [float(t) for t in re.findall(r'timestep="([^"]+)"', (out / "particles.pvd").read_text())]
    assert times == pytest.approx([0.0, 0.003, 0.006, 0.009, 0.01])
    latest, prev = io.read_snapshot(out / "checkpoint.h5"), io.read_snapshot(out / "checkpoint.prev.h5")
    assert latest["time"] == pytest.approx(0.01) and prev["time"] == pytest.approx(0.005)
    # a restart replaces the end frame with its own first one and goes on with the same schedule
    assert main(["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--t-end", "0.015",
                 "--out", str(out), "--restart"]) == 0
    times = [float(t) for t in re.findall(r'timestep="([^"]+)"', (out / "particles.pvd").read_text())]
    assert times == pytest.approx([0.0, 0.003, 0.006, 0.009, 0.01, 0.012, 0.015])


def test_a_rung_folder_a_user_adds_is_found_without_registration(tmp_path: Path, monkeypatch) -> None:
    """An audit: benchmarks/sloped_tank/case.py, installed, was "unknown rung" everywhere
    until its name was added to wcmps.validation.RUNGS. Folders with a case.py are found."""
    import importlib.util
    import types

    root = tmp_path / "benchmarks"
    for name in ("sloped_tank", "hydrostatic", "weirs", "not-a-name", "no_case"):
        (root / name).mkdir(parents=True)
    for name in ("sloped_tank", "hydrostatic", "not-a-name"):
        (root / name / "case.py").write_text("")
    real = importlib.util.find_spec
    spec = types.SimpleNamespace(submodule_search_locations=[str(root)])
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda n, *a: spec if n == "wcmps.benchmarks" else real(n, *a))
    mods = validation.rung_modules()
    assert list(mods)[:len(validation.RUNGS)] == list(validation.RUNGS)  # the ladder first, in its order
    assert mods["sloped_tank"] == "wcmps.benchmarks.sloped_tank.case"
    assert set(mods) - set(validation.RUNGS) == {"sloped_tank"}


# ============================================================================ failure handling (an audit)
def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}


def _wait_for(cond: Callable[[], bool], proc: subprocess.Popen, what: str, timeout: float = 120.0) -> None:
    import time

    deadline = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {what}: {proc.stderr.read().decode()[-2000:]}")  # type: ignore[union-attr]
        if time.monotonic() > deadline:  # pragma: no cover
            pytest.fail(f"no {what} within {timeout:.0f} s")
        time.sleep(0.02)


def _run_json(out: Path) -> dict:
    try:
        return json.loads((out / "run.json").read_text())
    except (OSError, ValueError):
        return {}


def _snapshot_time(path: Path) -> float:
    from wcmps import io
    from wcmps.errors import CheckpointError

    try:
        return io.read_snapshot(path, verify=False)["time"] if path.exists() else -1.0
    except CheckpointError:  # pragma: no cover - replaced atomically
        return -1.0


def _same_checkpoints(a: Path, b: Path) -> None:
    from wcmps import io

    sa, sb = io.read_snapshot(a), io.read_snapshot(b)
    assert (sa["step"], sa["time"]) == (sb["step"], sb["time"])
    for k in sa["arrays"]:
        np.testing.assert_array_equal(sa["arrays"][k], sb["arrays"][k], err_msg=k)


def test_a_killed_leg_leaves_its_schedule_for_the_next_restart(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    """run.json was written at the end only: a leg killed with SIGKILL left the previous
    leg's run.json, and the next --restart took that leg's schedule (output every 0.015 s,
    checkpoints every 0.1 s), not the killed leg's. It is now written when the run starts."""
    import signal

    out = tmp_path / "legs"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--out", str(out)]
    assert main([*base, "--t-end", "0.3", "--checkpoint-every", "0.1"]) == 0  # leg A
    capsys.readouterr()
    leg_b = [sys.executable, "-m", "wcmps", *base, "--restart", "--t-end", "400", "--output-every", "0.05",
             "--checkpoint-every", "0.2"]
    with subprocess.Popen(leg_b, cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE) as proc:
        try:
            _wait_for(lambda: _snapshot_time(out / "checkpoint.h5") >= 0.39, proc, "a checkpoint of leg B")
            info = _run_json(out)
            assert info["status"] == "running" and info["output_every"] == 0.05 and info["checkpoint_every"] == 0.2
            assert info["t_end"] == 400 and info["params"]["spacing"] == pytest.approx(0.06)
            os.kill(proc.pid, signal.SIGKILL)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert main([*base, "--restart", "--t-end", "0.8"]) == 0  # leg C
    assert "restart: --output-every 0.05 and --checkpoint-every 0.2 s from" in capsys.readouterr().out


def test_a_restart_without_run_json_warns_that_the_schedule_is_unknown(tmp_path: Path,
                                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--out", str(out)]
    assert main([*base, "--t-end", "0.01", "--checkpoint-every", "0.005", "--output-every", "0.002"]) == 0
    (out / "run.json").unlink()
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--restart"]) == 0
    cap = capsys.readouterr()
    assert "restarted from" in cap.out
    assert (f"wcmps: warning: no readable {out / 'run.json'}: the schedule of the run this continues is unknown;"
            " this run uses --output-every 0.001 and no checkpoints") in cap.err
    assert "bitwise that run only with the same --output-every and --checkpoint-every" in cap.err
    (out / "run.json").write_text("{trunc")  # unreadable: the same
    assert main([*base, "--t-end", "0.03", "--restart", "--checkpoint-every", "0.005"]) == 0
    assert "the schedule of the run this continues is unknown" in capsys.readouterr().err


def test_a_restart_says_when_run_json_holds_intervals_it_cannot_read(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--out", str(out)]
    assert main([*base, "--t-end", "0.01", "--checkpoint-every", "0.005", "--output-every", "0.002"]) == 0
    d = json.loads((out / "run.json").read_text())
    d.update(output_every="abc", checkpoint_every=-5)
    (out / "run.json").write_text(json.dumps(d))
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--restart", "--checkpoint-every", "0.005"]) == 0
    err = capsys.readouterr().err
    assert "holds no valid output_every ('abc'): this run uses the default for it" in err
    assert "checkpoint_every" not in err  # given on the command line: nothing to say about it


def test_sys_exit_in_a_case_is_a_failure_not_success(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """sys.exit(0) in setup() or in a callback once ended `wcmps run` (and a sweep) with
    exit status 0 and no word."""
    in_setup = tmp_path / "exit_setup.py"
    in_setup.write_text("import sys\ndef setup(spacing=0.05):\n    sys.exit(0)\n")
    assert main(["run", str(in_setup), "--t-end", "0.01", "--no-output", "--no-progress"]) == 2
    assert "setup() called sys.exit(0)" in capsys.readouterr().err
    in_callback = tmp_path / "exit_callback.py"
    in_callback.write_text(TANK_CASE.replace("    T_END = 0.01", "") + textwrap.dedent("""
        import sys
        from wcmps import Every, Simulation
        def setup():
            sim = Simulation(scene, params)
            sim.add_callback(Every(steps=3), lambda s: sys.exit(0) if s.step >= 3 else None)
            return sim
    """))
    out = tmp_path / "o"
    assert main(["run", str(in_callback), "--t-end", "0.01", "--out", str(out), "--no-progress"]) == 3
    assert "a callback called sys.exit(0) at step 3" in capsys.readouterr().err
    assert json.loads((out / "run.json").read_text())["status"] == "error"
    from wcmps.sweep import run_task
    res = run_task({"case": str(in_callback), "index": 0, "params": {}, "t_end": 0.01, "max_steps": None,
                    "threads": 1, "path": str(tmp_path / "task.json")})
    assert res["status"] == "error" and "sys.exit(0)" in res["error"] and res["steps"] == 3


def test_a_case_already_past_the_end_time_says_it_takes_no_step(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    case = tmp_path / "ran.py"
    case.write_text(TANK_CASE + textwrap.dedent("""
        from wcmps import Simulation
        def setup():
            sim = Simulation(scene, params)
            sim.run(0.01)
            return sim
    """))
    assert main(["run", str(case), "--t-end", "0.005", "--no-output", "--no-progress"]) == 0
    assert "not before --t-end 0.005 s: this run takes no step" in capsys.readouterr().err


def test_checkpoint_interval_is_bounded_like_the_output_interval(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", SILL, "--param", "resolution=5", "--t-end", "0.02", "--checkpoint-every", "1e-7",
                 "--no-output", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "--checkpoint-every 1e-07 s would write 2e+05 checkpoints" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_restart_refuses_to_write_over_frames_that_no_pvd_lists(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """With particles.pvd moved away (as the corrupt-pvd message said to), a restart wrote
    its frames over the particles_*.vtu left in the folder, from index 0."""
    out = tmp_path / "o"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--out", str(out),
            "--checkpoint-every", "0.005", "--output-every", "0.005"]
    assert main([*base, "--t-end", "0.01"]) == 0
    frames = {p.name: p.read_bytes() for p in out.glob("particles_*.vtu")}
    assert len(frames) == 3
    (out / "particles.pvd").rename(tmp_path / "moved.pvd")
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--restart"]) == 2
    err = capsys.readouterr().err
    assert f"{out} holds 3 VTU frame(s) (particles_*.vtu" in err and "no particles.pvd listing them" in err
    assert "Traceback" not in err and err.count("\n") == 1
    assert sorted(p.name for p in out.iterdir()) == before  # nothing written: no pvd, no run.json rewritten
    assert {p.name: p.read_bytes() for p in out.glob("particles_*.vtu")} == frames
    assert main([*base, "--t-end", "0.02", "--restart", "--no-output"]) == 0  # no frames written: allowed
    # a corrupt pvd: the message says to move its frames away too
    (out / "particles.pvd").write_text("<bad")
    assert main([*base, "--t-end", "0.03", "--restart"]) == 2
    assert "move it and the VTU files it lists (particles_*.vtu) away" in capsys.readouterr().err


def test_a_restart_without_the_latest_checkpoint_resumes_from_the_previous_one(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """checkpoint.h5 missing beside a valid checkpoint.prev.h5: "no checkpoint: starting from
    t = 0", and the run wrote over the frames and the previous checkpoint."""
    out = tmp_path / "o"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--output-every", "0.005",
            "--checkpoint-every", "0.005"]
    assert main([*base, "--t-end", "0.01", "--out", str(out)]) == 0
    (out / "checkpoint.h5").unlink()
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--out", str(out), "--restart"]) == 0
    cap = capsys.readouterr()
    assert f"restarted from {out / 'checkpoint.prev.h5'} at t = 0.005 s" in cap.out
    assert cap.err.startswith("wcmps: warning: snapshot file") and "does not exist; loaded the previous" in cap.err
    assert main([*base, "--t-end", "0.02", "--out", str(tmp_path / "one")]) == 0
    _same_checkpoints(out / "checkpoint.h5", tmp_path / "one" / "checkpoint.h5")


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
def test_a_signal_stops_a_run_with_its_state_checkpointed(signame: str, tmp_path: Path) -> None:
    """SIGTERM (what batch schedulers send) killed `wcmps run` with no run.json, no
    last_good.vtu and no message (rc -15); an interrupt lost the work since the last
    scheduled checkpoint. Both signals now stop the run at the end of the chunk of steps in
    progress, checkpoint that state, write last_good.vtu and run.json, and exit 130; the
    restart from that checkpoint is bitwise the uninterrupted run."""
    import signal

    out = tmp_path / "o"
    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--no-progress", "--output-every", "0.01",
            "--checkpoint-every", "100"]
    # `python -m wcmps`, with Ctrl-C's handler even where this test runs with SIGINT ignored (a background job)
    wcmps_m = ["-c", "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler);"
               " runpy.run_module('wcmps', run_name='__main__')"]
    with subprocess.Popen([sys.executable, *wcmps_m, *base, "--out", str(out), "--t-end", "500"],
                          cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        try:
            _wait_for(lambda: (out / "particles_00002.vtu").exists(), proc, "two frames")
            os.kill(proc.pid, getattr(signal, signame))
            stdout, stderr = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=60)
    err = stderr.decode()
    assert proc.returncode == 130, err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and 0.0 < info["time"] < 500
    what = "terminated (SIGTERM)" if signame == "SIGTERM" else "interrupted"
    assert err.startswith(f"wcmps: error: {what} at t = {info['time']:.6g} s (step {info['step']}); this state")
    assert f"is checkpointed in {out / 'checkpoint.h5'}: continue with --restart" in err and "Traceback" not in err
    from wcmps import io

    snap = io.read_snapshot(out / "checkpoint.h5")
    assert (snap["time"], snap["step"]) == (info["time"], info["step"])  # the state it stopped in
    assert meshio.read(out / "last_good.vtu").points.shape[0] == info["particles"]
    t2 = f"{math.ceil(info['time'] / 0.01) * 0.01 + 0.02:.2f}"
    assert main([*base, "--out", str(out), "--t-end", t2, "--restart"]) == 0
    assert main([*base, "--out", str(tmp_path / "one"), "--t-end", t2]) == 0
    _same_checkpoints(out / "checkpoint.h5", tmp_path / "one" / "checkpoint.h5")


def test_an_interrupt_restores_the_sigterm_handler_and_writes_the_state(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    import signal

    from wcmps.simulation import Simulation

    real_run = Simulation.run
    seen = []

    def interrupted(self, *a, **kw):  # Ctrl-C after some steps
        seen.append(signal.getsignal(signal.SIGTERM))
        real_run(self, 0.004)
        raise KeyboardInterrupt

    monkeypatch.setattr(Simulation, "run", interrupted)
    before = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "o"
    assert main(["run", SILL, *TINY, "--out", str(out), "--checkpoint-every", "0.005"]) == 130
    assert signal.getsignal(signal.SIGTERM) is before and seen[0] is not before  # installed for the run only
    err = capsys.readouterr().err
    assert "wcmps: error: interrupted at t = 0.004 s" in err and "is checkpointed in" in err
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"
    assert (out / "last_good.vtu").exists()
    from wcmps import io

    assert io.read_snapshot(out / "checkpoint.h5")["time"] == pytest.approx(0.004)


def test_a_full_disk_at_a_checkpoint_is_an_output_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """On a full disk h5py crashed the process while writing a checkpoint (rc 139). The
    free space is checked first: exit 4, run.json status output-error, no temporary file."""
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    calls = []

    def disk_usage(path):
        calls.append(path)
        return usage(10**12, 10**12 - 1000, 1000 if len(calls) > 1 else 10**11)  # room for the first only

    monkeypatch.setattr(shutil, "disk_usage", disk_usage)
    out = tmp_path / "o"
    assert main(["run", SILL, *TINY, "--out", str(out), "--checkpoint-every", "0.005"]) == 4
    err = capsys.readouterr().err
    assert "cannot write output to" in err and "No space left on device: checkpoint.h5 needs up to" in err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "output-error" and "No space left" in info["error"]
    assert not list(out.glob(".*.tmp")) and not (out / "last_good.vtu").exists()


def test_an_output_that_fails_at_close_is_an_output_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """A disk that fills up (or a folder made read-only) during a run with VTU output: the
    write failed, and the collection's last rewrite in cmd_run's `finally` raised again:
    "unexpected OSError", exit 3. It is an output error, exit 4."""
    import errno

    from wcmps import io

    real = io.write_vtu
    full = []

    def write_vtu(sim, path, **kw):
        if path.name == "particles_00002.vtu" or full:
            full.append(path)
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(sim, path, **kw)

    def pvd_write(self):
        if full:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        real_pvd_write(self)

    real_pvd_write = io.PvdWriter._write
    monkeypatch.setattr(io, "write_vtu", write_vtu)
    monkeypatch.setattr(io.PvdWriter, "_write", pvd_write)
    out = tmp_path / "o"
    assert main(["run", SILL, *TINY, "--out", str(out), "--output-every", "0.002"]) == 4
    err = capsys.readouterr().err
    assert err.startswith("wcmps: error: cannot write output to") and "unexpected" not in err
    assert json.loads((out / "run.json").read_text())["status"] == "output-error"


def test_traceback_does_not_ask_for_traceback(monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from wcmps import sweep as S

    def broken(*a, **kw):
        raise RuntimeError("a bug")

    monkeypatch.setattr(S, "make_simulation", broken)
    assert main(["run", SILL, *TINY, "--no-output"]) == 3
    assert capsys.readouterr().err.strip().endswith("a bug (rerun with --traceback for details)")
    assert main(["run", SILL, *TINY, "--no-output", "--traceback"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err
    assert err.strip().splitlines()[-1] == "wcmps: error: unexpected RuntimeError: a bug"


def test_a_run_in_a_log_prints_progress_lines_and_stays_bitwise(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Redirected to a log, `wcmps run` printed a start and an end line only. Where no bar
    shows it now prints a progress line at most every 30 s; the check rides on an
    Every(steps=...) schedule, which only splits the stepping: the run is bitwise the same."""
    import wcmps.cli as cli

    base = ["run", SILL, "--param", "resolution=5", "--threads", "1", "--t-end", "0.03", "--checkpoint-every", "0.03",
            "--output-every", "0.01"]
    assert main([*base, "--out", str(tmp_path / "short")]) == 0  # stderr is not a terminal here
    assert " left" not in capsys.readouterr().out  # a short run: no progress line
    monkeypatch.setattr(cli, "PROGRESS_INTERVAL_S", 0.0)  # a line at every check
    monkeypatch.setattr(cli, "PROGRESS_STEPS", 7)  # not the guard's 50: stops of its own
    assert main([*base, "--out", str(tmp_path / "lines")]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.endswith(" left")]
    assert len(lines) >= 5
    assert re.fullmatch(r"t = \S+ s of 0\.03 s \(\d+%\), step 7, \d+ s wall, about \S+ (s|min|h) left", lines[0])
    assert main([*base, "--out", str(tmp_path / "plain"), "--no-progress"]) == 0
    assert " left" not in capsys.readouterr().out
    _same_checkpoints(tmp_path / "lines" / "checkpoint.h5", tmp_path / "plain" / "checkpoint.h5")


def test_run_json_records_utc_timestamps_version_and_fluid_count(tmp_path: Path) -> None:
    """run.json had no timestamps at all (a sweep task's file has a UTC timestamp) and no
    wcmps version, so a results folder could not say when or with what it was made; its
    `particles` counts walls and ghosts too, with no fluid count beside it."""
    import datetime as dt

    import wcmps

    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    out = tmp_path / "o"
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    assert main(["run", str(case), "--threads", "1", "--out", str(out), "--no-progress", "--t-end", "0.01"]) == 0
    after = dt.datetime.now(dt.timezone.utc)
    info = json.loads((out / "run.json").read_text())
    started = dt.datetime.fromisoformat(info["started_utc"])
    finished = dt.datetime.fromisoformat(info["finished_utc"])
    assert started.utcoffset() == dt.timedelta(0) and finished.utcoffset() == dt.timedelta(0)
    assert info["started_utc"].endswith("Z") and info["finished_utc"].endswith("Z")
    assert before <= started <= finished <= after
    assert info["wcmps_version"] == wcmps.__version__
    sim = make_simulation(str(case), {})
    assert info["fluid_particles"] == sim.n_fluid and info["particles"] == sim.n_active
    assert info["restarted_from"] is None
    assert main(["run", str(case), "--threads", "1", "--out", str(out), "--no-progress", "--t-end", "0.02",
                 "--restart", "--checkpoint-every", "0.01"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["restarted_from"] is None  # no checkpoint there: it started from t = 0
    assert main(["run", str(case), "--threads", "1", "--out", str(out), "--no-progress", "--t-end", "0.03",
                 "--restart"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["restarted_from"]["path"] == str(out / "checkpoint.h5")
    assert info["restarted_from"]["time"] == pytest.approx(0.02) and info["restarted_from"]["step"] > 0


def test_a_fresh_run_into_a_used_folder_leaves_no_frames_or_last_good_state_of_the_old_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A second `wcmps run` into the same --out (the default runs/<case> is reused) rewrote
    particles.pvd but left the earlier run's higher-numbered particles_*.vtu beside it, and
    the last_good.vtu of an earlier diverged run beside a run that ended well: ParaView's
    file-series view of particles_*.vtu, or a glob in a script, mixed the two runs."""
    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    out = tmp_path / "o"
    base = ["run", str(case), "--threads", "1", "--out", str(out), "--no-progress"]
    assert main([*base, "--t-end", "0.01", "--param", "velocity_bound=1e-6"]) == 3  # diverges
    assert (out / "last_good.vtu").exists()
    assert main([*base, "--t-end", "0.01", "--output-every", "0.001"]) == 0
    assert not (out / "last_good.vtu").exists()
    assert len(list(out.glob("particles_*.vtu"))) == 11
    (out / "notes_particles_00020.vtu").write_text("a user's file")  # not a frame: kept
    capsys.readouterr()
    assert main([*base, "--t-end", "0.01", "--output-every", "0.005"]) == 0
    assert "removed 11 VTU frame(s) of an earlier run" in capsys.readouterr().out
    listed = [f for _, f in __import__("wcmps.io", fromlist=["read_pvd"]).read_pvd(out / "particles.pvd")]
    assert sorted(p.name for p in out.glob("particles_*.vtu")) == listed == [
        f"particles_{i:05d}.vtu" for i in range(3)]
    assert (out / "notes_particles_00020.vtu").exists()
    # a restart keeps the frames its collection lists and continues their numbering
    assert main([*base, "--t-end", "0.02", "--restart", "--checkpoint-every", "0.01"]) == 0
    assert len(list(out.glob("particles_*.vtu"))) == 5


def test_a_restart_from_the_previous_checkpoint_writes_the_latest_and_drops_the_frames_after_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A restart that fell back on checkpoint.prev.h5 (checkpoint.h5 missing) and ran to the
    loaded time said `checkpoint: OUT/checkpoint.h5` but wrote none (the state just loaded
    was taken as written), so the next --restart fell back again; the frames after the
    loaded time, dropped from particles.pvd, stayed on disk unlisted."""
    from wcmps import io

    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    out = tmp_path / "o"
    base = ["run", str(case), "--threads", "1", "--out", str(out), "--no-progress"]
    assert main([*base, "--t-end", "0.03", "--output-every", "0.005", "--checkpoint-every", "0.02"]) == 0
    assert io.read_snapshot(out / "checkpoint.prev.h5")["time"] == pytest.approx(0.02)
    (out / "checkpoint.h5").unlink()
    capsys.readouterr()
    assert main([*base, "--t-end", "0.02", "--restart"]) == 0
    text = capsys.readouterr()
    assert "loaded the previous checkpoint" in text.err and f"checkpoint: {out / 'checkpoint.h5'}" in text.out
    assert io.read_snapshot(out / "checkpoint.h5")["time"] == pytest.approx(0.02)
    assert io.read_snapshot(out / "checkpoint.prev.h5")["time"] == pytest.approx(0.02)
    listed = [f for _, f in io.read_pvd(out / "particles.pvd")]
    assert sorted(p.name for p in out.glob("particles_*.vtu")) == listed == [
        f"particles_{i:05d}.vtu" for i in range(5)]  # t = 0 ... 0.02; 0.025 and 0.03 gone
    capsys.readouterr()
    assert main([*base, "--t-end", "0.03", "--restart"]) == 0
    assert "loaded the previous checkpoint" not in capsys.readouterr().err


def test_resume_from_a_damaged_latest_does_not_turn_the_good_previous_one_into_it(tmp_path: Path) -> None:
    """After resume() fell back on checkpoint.prev.h5, the next checkpoint moved the damaged
    checkpoint.h5 over the good previous one (keep_previous rotates the latest): both files
    then held a damaged or a later state, and the good one was lost."""
    from wcmps import Every, io

    case = tmp_path / "tank.py"
    case.write_text(TANK_CASE)
    sim = make_simulation(str(case), {}, threads=1)
    ck = io.CheckpointEvery(tmp_path / "ck", Every(steps=10), keep_previous=True).attach(sim)
    sim.run(1.0, max_steps=20, progress=False)
    with open(ck.path, "r+b") as f:
        f.truncate(1000)
    fresh = make_simulation(str(case), {}, threads=1)
    rc = io.CheckpointEvery(tmp_path / "ck", Every(steps=10), keep_previous=True).attach(fresh)
    with pytest.warns(io.CheckpointFallbackWarning):
        rc.resume(fresh)
    assert fresh.step == 10
    fresh.run(1.0, max_steps=0, progress=False)  # the schedule's call at the restored step
    assert io.read_snapshot(rc.path)["step"] == 10 and io.read_snapshot(rc.previous)["step"] == 10
    fresh.run(1.0, max_steps=10, progress=False)
    assert io.read_snapshot(rc.path)["step"] == 20 and io.read_snapshot(rc.previous)["step"] == 10


def test_a_fresh_run_into_a_folder_with_an_earlier_runs_checkpoint_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Without --restart, a run into a folder holding checkpoints went on: its first
    checkpoint moved the earlier run's to checkpoint.prev.h5 (a later fallback would load the
    other run's state), and without --checkpoint-every a later --restart continued the other
    run. It is refused before anything is written or deleted; --restart still continues."""
    out = tmp_path / "ck"
    base = ["run", SILL, *TINY, "--checkpoint-every", "0.005", "--out", str(out)]
    assert main(base) == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    for extra in ([], ["--no-output"]):
        assert main(["run", SILL, *TINY, *extra, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "holds checkpoint.h5 and checkpoint.prev.h5 of an earlier run" in err and "--restart" in err
        assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before  # nothing touched
    (out / "checkpoint.prev.h5").unlink()
    assert main([*base, "--restart"]) == 0
    assert "restarted from" in capsys.readouterr().out

"""Parameter sweeps on a Dask local cluster on loopback (wcmps.sweep, `wcmps sweep`)."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest

from wcmps import ParameterError, Simulation
from wcmps.sweep import combinations, load_case, make_simulation, parse_param, parse_value, sweep

pytest.importorskip("distributed")

# A few hundred particles: the hydrostatic tank at H/l0 = 8 (about 300 particles), 0.05 s.
T_END = 0.05
COMBOS = [
    {"resolution": 8, "courant": 0.2},
    {"resolution": 8, "courant": 0.3},
    {"resolution": 8, "velocity_bound": 1e-6},  # deliberately divergent: the guard trips at once
    {"resolution": 8, "courant": 1.5},          # invalid: ParameterError inside the task
]

TANK_CASE = textwrap.dedent("""
    from wcmps import Rectangle, Scene, SolverParams
    scene = Scene(spacing=0.05)
    scene.add_box(0.0, 0.0, 0.5, 0.4)
    scene.add_fluid(Rectangle(0.0, 0.0, 0.5, 0.25))
    params = SolverParams(spacing=0.05, velocity_scale=1.6)
""")
"""A case file with a module-level scene and params (50 fluid particles; no T_END)."""


def test_parse_and_combinations() -> None:
    assert parse_value("3") == 3 and parse_value("0.2") == 0.2 and parse_value("1e-3") == 1e-3
    assert parse_value("True") is True and parse_value("none") is None and parse_value("min") == "min"
    assert parse_param("courant=0.1,0.2") == ("courant", [0.1, 0.2])
    for bad in ("courant", "=1", "a b=1", "courant="):
        with pytest.raises(ParameterError):
            parse_param(bad)
    grid = combinations({"a": [1, 2], "b": ["x", "y", "z"]})
    assert len(grid) == 6 and grid[0] == {"a": 1, "b": "x"} and grid[-1] == {"a": 2, "b": "z"}


def test_make_simulation_routes_parameters(tmp_path: Path) -> None:
    sim = make_simulation("hydrostatic", {"resolution": 8, "courant": 0.3}, threads=1)
    assert isinstance(sim, Simulation) and sim.params.courant == 0.3 and sim.threads == 1
    with pytest.raises(ParameterError, match="bogus") as info:
        make_simulation("hydrostatic", {"resolution": 8, "bogus": 1})
    assert "check the spelling" in str(info.value)  # a setup(**overrides) that hands it on to SolverParams
    with pytest.raises(ParameterError, match="unknown case"):
        load_case("no_such_rung")
    with pytest.raises(ParameterError, match="does not exist"):
        load_case(tmp_path / "missing.py")
    # a case file with module-level scene + params: overrides go to SolverParams
    f = tmp_path / "tank.py"
    f.write_text(TANK_CASE + "T_END = 0.02\n")
    spec = load_case(f)
    assert spec.t_end == 0.02
    sim = make_simulation(spec, {"courant": 0.25}, threads=1)
    assert sim.params.courant == 0.25
    with pytest.raises(ParameterError, match="unknown parameter"):
        make_simulation(spec, {"resolution": 3})
    (tmp_path / "empty.py").write_text("x = 1\n")
    with pytest.raises(ParameterError, match="neither setup"):
        load_case(tmp_path / "empty.py")
    # a case's measure must take the simulation: a wrong one is an error before any task runs
    bad = tmp_path / "bad_measure.py"
    bad.write_text(f.read_text() + "\ndef measure(sim, extra):\n    return {}\n")
    with pytest.raises(ParameterError, match="measure"):
        load_case(bad)
    good = tmp_path / "good_measure.py"
    good.write_text(f.read_text() + "\ndef measure(sim):\n    return {'n': sim.n_fluid}\n")
    assert load_case(good).measure is not None


OPEN_CASE = textwrap.dedent("""
    import numpy as np
    import wcmps
    from wcmps.defaults import default_params
    from wcmps.open_boundary import Inlet, Outlet, open_simulation

    T_END = 0.01

    def setup(spacing=0.02):  # takes neither threads nor SolverParams overrides
        scene = wcmps.Scene(spacing=spacing, domain=(-0.5, -0.2, 0.9, 0.6))
        scene.add_wall(np.array([[-0.3, 0.0], [0.7, 0.0]]))
        scene.add_fluid(wcmps.Rectangle(0.0, 0.0, 0.5, 0.06))
        params = default_params(spacing, velocity_scale=2.0, threads=2)
        return open_simulation(scene, params, inlets=[Inlet(x=0.0, bed=0.0, depth=0.06, velocity=1.0)],
                               outlets=[Outlet(x=0.55, y_min=-0.1)], store=500)
""")


def test_make_simulation_keeps_what_setup_built(tmp_path: Path) -> None:
    """A thread count that setup() does not take is set in place, so an open-boundary case
    keeps its inlets, outlets and store (a rebuild from its particles silently lost them:
    the buffer drifted through the domain with nothing entering); a SolverParams override
    that would need that rebuild is refused with what to do instead."""
    case = tmp_path / "open_case.py"
    case.write_text(OPEN_CASE)
    ref = make_simulation(str(case), {})
    sim = make_simulation(str(case), {}, threads=1)
    assert sim.threads == 1 and sim.params.threads == 1 and ref.threads == 2
    assert sim.core.capacity == ref.core.capacity and len(sim.inlets) == 1 and len(sim.outlets) == 1
    assert list(sim.core.inlet_travel) == list(ref.core.inlet_travel)
    sim.run(0.05, progress=False)
    assert sim.core.entered > 0  # the inlet works (a row enters every l0 / u = 0.02 s)
    with pytest.raises(ParameterError, match="inlets or outlets .* would lose"):
        make_simulation(str(case), {"courant": 0.1}, threads=1)
    with pytest.raises(ParameterError, match="does not take courant, and"):  # in the caller: no cluster, no folder
        sweep(str(case), {"courant": [0.1, 0.2]}, t_end=0.01, out_dir=tmp_path / "never")
    assert not (tmp_path / "never").exists()
    plain = tmp_path / "plain.py"  # scene and params at module level: a rebuild loses nothing
    plain.write_text(textwrap.dedent("""
        import numpy as np
        import wcmps
        from wcmps.defaults import default_params
        scene = wcmps.Scene(spacing=0.02).add_box(0.0, 0.0, 0.4, 0.3).add_fluid(wcmps.Rectangle(0.0, 0.0, 0.2, 0.1))
        params = default_params(0.02, velocity_scale=2.0, threads=2)
    """))
    sim = make_simulation(str(plain), {"courant": 0.1}, threads=1)
    assert sim.params.courant == 0.1 and sim.threads == 1


def test_a_rung_helper_named_measure_is_not_a_sweep_hook() -> None:
    # the performance rung's measure(n, re, threads, ...) times the core; a sweep must not call it
    spec = load_case("performance")
    assert callable(getattr(spec.module, "measure", None))
    assert spec.measure is None


# distributed may emit these itself while a cluster starts or stops; nothing else is filtered
DASK_WARNINGS = [
    "ignore::DeprecationWarning:distributed.*",
    "ignore::DeprecationWarning:dask.*",
    "ignore::ResourceWarning:distributed.*",
]


@pytest.mark.filterwarnings(*DASK_WARNINGS)
def test_sweep_on_local_cluster_reports_failures_per_task(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    table = sweep("hydrostatic", combos=COMBOS, t_end=T_END, out_dir=out, n_workers=2, progress=False)
    assert list(table["index"]) == [0, 1, 2, 3]
    assert list(table["status"]) == ["ok", "ok", "diverged", "error"]
    assert table.loc[2, "error"].startswith("simulation diverged")
    assert "courant" in table.loc[3, "error"]
    files = sorted(out.glob("*.json"))
    assert len(files) == 4  # every task wrote its own result file, failing ones too
    assert not list(out.glob("*.tmp")) and (out / "sweep.csv").exists()
    for i, f in enumerate(files):
        d = json.loads(f.read_text())
        assert d["format"] == "wcmps-sweep-task" and d["index"] == i and d["params"] == COMBOS[i]
        assert d["status"] == table.loc[i, "status"]
    ok = json.loads(files[0].read_text())
    ref = make_simulation("hydrostatic", {"resolution": 8})
    assert ok["time"] == pytest.approx(T_END) and ok["steps"] > 0 and ok["particles"] == ref.n_active
    assert ok["threads"] == 1 and ok["metrics"]["fluid_particles"] == ref.n_fluid
    assert ok["metrics"]["kinetic_energy_J_per_m"] >= 0.0
    # a second sweep reuses the finished tasks without contacting any scheduler
    again = sweep("hydrostatic", combos=COMBOS[:2], t_end=T_END, out_dir=out, scheduler="tcp://127.0.0.1:9",
                  progress=False)
    assert list(again["status"]) == ["ok", "ok"]
    assert list(again["steps"]) == list(table["steps"][:2])


def test_a_stored_task_is_reused_only_under_the_same_code(tmp_path: Path) -> None:
    """Reuse matched case, values, end time and step budget but not the code: a sweep rerun
    after editing its case file handed back the old file's results. The task now carries
    the case's code fingerprint (physics modules, core, wcmps version, the case file's bytes)."""
    from wcmps.sweep import _same_task, case_code, run_task

    case = tmp_path / "case.py"
    case.write_text(OPEN_CASE)
    code = case_code(load_case(case))
    assert code == case_code(load_case(case)) and code != case_code(load_case("hydrostatic"))
    task = {"case": str(case.resolve()), "index": 0, "params": {}, "t_end": 0.002, "max_steps": None,
            "threads": 1, "code": code, "path": str(tmp_path / "000.json")}
    res = run_task(task)
    assert res["status"] == "ok" and res["code"] == code
    assert json.loads(Path(task["path"]).read_text())["code"] == code
    assert _same_task(res, task)
    case.write_text(OPEN_CASE.replace("velocity=1.0", "velocity=1.5"))
    edited = dict(task, code=case_code(load_case(case)))
    assert edited["code"] != code and not _same_task(res, edited)
    assert not _same_task({k: v for k, v in res.items() if k != "code"}, task)  # a file from before: rerun


def _tasks_in_this_process(monkeypatch: pytest.MonkeyPatch) -> list[dict]:
    """Run a sweep's pending tasks in this process instead of on a Dask cluster; returns the
    list the tasks' parameters are appended to as they run."""
    from wcmps import sweep as S

    ran: list[dict] = []

    def local(pending, rows, keys, **_kw):
        for t in pending:
            ran.append(t["params"])
            rows[t["index"]] = S._row(S.run_task(t), keys, Path(t["path"]))

    monkeypatch.setattr(S, "_run_on_cluster", local)
    return ran


def test_an_extended_grid_reuses_the_tasks_it_already_has(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An audit: courant=0.2,0.3 then 0.1,0.2,0.3 reran all three (reuse looked only at the
    file of the task's new index) and left 000_courant=0.2 beside 001_courant=0.2. A done
    task is now found under any index and renumbered."""
    from wcmps import sweep as S

    ran = _tasks_in_this_process(monkeypatch)
    out = tmp_path / "s"
    kw = dict(t_end=0.002, out_dir=out, progress=False)
    S.sweep("hydrostatic", {"resolution": [8], "courant": [0.2, 0.3]}, **kw)
    assert len(ran) == 2
    table = S.sweep("hydrostatic", {"resolution": [8], "courant": [0.1, 0.2, 0.3]}, **kw)
    assert ran[2:] == [{"resolution": 8, "courant": 0.1}]  # only the new value ran
    assert sorted(p.name for p in out.glob("*.json")) == [
        "000_resolution=8_courant=0.1.json", "001_resolution=8_courant=0.2.json", "002_resolution=8_courant=0.3.json"]
    assert list(table["courant"]) == [0.1, 0.2, 0.3]


def test_sweep_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="empty"):
        sweep("hydrostatic", {}, t_end=0.1, out_dir=tmp_path)
    with pytest.raises(ParameterError, match="end time"):
        sweep("hydrostatic", {"courant": [0.2]}, out_dir=tmp_path)
    with pytest.raises(ParameterError, match="unknown case"):
        sweep("nope", {"courant": [0.2]}, t_end=0.1, out_dir=tmp_path)
    out = tmp_path / "never"  # refused before a cluster starts and before the folder is made
    with pytest.raises(ParameterError, match="end time"):
        sweep("hydrostatic", {"courant": [0.2]}, t_end="abc", out_dir=out)  # type: ignore[arg-type]
    for bad in (-1, 1.5, True):
        with pytest.raises(ParameterError, match="max_steps"):
            sweep("hydrostatic", {"courant": [0.2]}, t_end=0.1, max_steps=bad, out_dir=out)  # type: ignore[arg-type]
    for bad in (0, -2, 1.5, True):  # a local cluster of no (or -2) workers: before, accepted without a word
        with pytest.raises(ParameterError, match="n_workers"):
            sweep("hydrostatic", {"courant": [0.2]}, t_end=0.1, n_workers=bad, out_dir=out)  # type: ignore[arg-type]
    assert not out.exists()


@pytest.mark.filterwarnings(*DASK_WARNINGS)
def test_cli_sweep_with_scheduler_address(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from distributed import LocalCluster

    from wcmps.cli import main

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        out = tmp_path / "cli"
        rc = main(["sweep", "hydrostatic", "--param", "resolution=8", "--param", "courant=0.2,2.0",
                   "--t-end", str(T_END), "--out", str(out), "--scheduler", cluster.scheduler_address,
                   "--no-progress"])
    cap = capsys.readouterr()
    assert rc == 3  # one task failed; the other's result is kept
    assert "1 of 2 tasks ok" in cap.out
    assert "task 1 error" in cap.err and "Traceback" not in cap.err
    assert len(list(out.glob("*.json"))) == 2
    # no bar (not a terminal): a line per finished task as it finishes, not only the final table
    assert re.search(r"^task 0 \{'resolution': 8, 'courant': 0\.2\}: ok in \d+\.\d s$", cap.out, re.M)
    assert re.search(r"^task 1 \{'resolution': 8, 'courant': 2\.0\}: error in \d+\.\d s: .*courant", cap.out, re.M)


def test_parse_values_vectors_flags_and_empty_items() -> None:
    assert parse_param("gravity=[0,-9.81],[0,-1.62]") == ("gravity", [(0, -9.81), (0, -1.62)])
    assert parse_param("free_slip=on,off,yes,no") == ("free_slip", [True, False, True, False])
    for bad in ("resolution=,", "resolution=5,", "gravity=[0,-9.81", "gravity=0,-9.81]", "gravity=[0,]"):
        with pytest.raises(ParameterError):
            parse_param(bad)


def test_trial_builds_do_not_depend_on_the_order_of_the_values() -> None:
    """Only the first combination used to be test-built: courant=5,0.2 refused the whole
    sweep (exit 2) while courant=0.2,5 ran with one failed task (exit 3)."""
    from wcmps.sweep import _trial_builds

    spec = load_case("hydrostatic")
    for order in ([5.0, 0.2], [0.2, 5.0]):
        _trial_builds(spec, [{"resolution": 8, "courant": c} for c in order], 1)  # one builds: no error
    with pytest.raises(ParameterError, match="courant"):
        _trial_builds(spec, [{"resolution": 8, "courant": c} for c in (5.0, 7.0)], 1)  # none builds: refused


def test_a_task_stopped_by_its_step_budget_says_so(tmp_path: Path) -> None:
    """A task that ran out of max_steps before t_end was reported "ok", its metrics taken at
    the time it stopped."""
    from wcmps.sweep import STATUS_MAX_STEPS, _same_task, run_task

    task = {"case": "hydrostatic", "index": 0, "params": {"resolution": 8}, "t_end": 1.0, "max_steps": 3,
            "threads": 1, "code": "c", "path": str(tmp_path / "000.json")}
    res = run_task(task)
    assert res["status"] == STATUS_MAX_STEPS and res["steps"] == 3 and res["time"] < 1.0
    assert "stopped after 3 steps" in res["error"]
    assert json.loads(Path(task["path"]).read_text())["status"] == "max_steps"
    assert _same_task(res, task)  # the same budget gives the same stop: reused, not rerun
    assert not _same_task(res, dict(task, max_steps=4))
    done = run_task(dict(task, max_steps=None, t_end=0.002, path=str(tmp_path / "001.json")))
    assert done["status"] == "ok" and done["error"] is None


def _in_process_until(courant: float):
    """A stand-in for sweep's cluster: the tasks run in this process, in order, until the one
    with this Courant number, where a KeyboardInterrupt (Ctrl-C) stops the sweep."""
    from wcmps import sweep as S

    def local(pending, rows, keys, **_kw):
        for t in pending:
            if t["params"]["courant"] == courant:
                raise KeyboardInterrupt
            rows[t["index"]] = S._row(S.run_task(t), keys, Path(t["path"]))

    return local


def test_an_interrupted_extended_sweep_leaves_a_table_of_the_files_as_they_are(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An audit: courant=0.1,0.2 extended to 0.1,0.15,0.2 and interrupted while the new task
    ran left the old sweep.csv, whose rows named 001_courant=0.2 (renumbered to 002) by
    absolute path. The table is rewritten as soon as tasks are renumbered, with file names
    relative to the sweep folder."""
    import pandas as pd

    from wcmps import sweep as S

    monkeypatch.setattr(S, "_run_on_cluster", _in_process_until(courant=0.15))
    out = tmp_path / "s"
    kw = dict(t_end=0.002, out_dir=out, progress=False)
    first = S.sweep("hydrostatic", {"resolution": [8], "courant": [0.1, 0.2]}, **kw)
    assert list(first["file"]) == ["000_resolution=8_courant=0.1.json", "001_resolution=8_courant=0.2.json"]
    with pytest.raises(KeyboardInterrupt):
        S.sweep("hydrostatic", {"resolution": [8], "courant": [0.1, 0.15, 0.2]}, **kw)
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["courant"]) == [0.1, 0.2] and list(table["index"]) == [0, 2]
    for _, row in table.iterrows():
        assert not Path(row["file"]).is_absolute()
        d = json.loads((out / row["file"]).read_text())
        assert d["params"]["courant"] == row["courant"] and d["status"] == "ok"
        assert d["index"] == row["index"]  # the renumbered file holds its new index


def test_an_interrupted_sweep_writes_the_table_of_the_tasks_finished(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An audit: Ctrl-C during a fresh sweep left no sweep.csv for the tasks that had
    finished (their result files were there, the table was not)."""
    import pandas as pd

    from wcmps import sweep as S

    monkeypatch.setattr(S, "_run_on_cluster", _in_process_until(courant=0.2))
    out = tmp_path / "s"
    lines: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        S.sweep("hydrostatic", {"resolution": [8], "courant": [0.1, 0.2]}, t_end=0.002, out_dir=out,
                progress=False, log=lines.append)
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["courant"]) == [0.1] and list(table["status"]) == ["ok"]
    assert any("the 1 of 2 tasks finished so far" in ln for ln in lines)


@pytest.mark.parametrize("second", [["B", "A"], ["X", "A", "B"]])
def test_a_resumed_sweep_keeps_every_result_when_names_are_alike(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, second: list[str]) -> None:
    """An audit: file names were cut at 80 characters, so two tasks differing only in a late
    parameter got the same name but for the index, and a resumed sweep that reordered or
    extended the grid renamed the files one by one: a rename landed on a file still to move
    and deleted it (the log said 2 of 2 done; one result was gone). Long names now end in a
    hash of the whole, and the renumbering moves every file aside before it renames any."""
    from wcmps import sweep as S

    ran = _tasks_in_this_process(monkeypatch)
    base = {"resolution": 8, "smagorinsky_cs": 0.0, "artificial_viscosity": 0.0, "bulk_viscosity": 0.0,
            "viscosity": 1e-6}
    combo = {"A": {**base, "courant": 0.1}, "B": {**base, "courant": 0.2}, "X": {**base, "courant": 0.15}}
    assert len(S._slug(combo["A"])) <= 80 and S._slug(combo["A"]) != S._slug(combo["B"])
    out = tmp_path / "s"
    kw = dict(t_end=0.002, out_dir=out, progress=False)
    S.sweep("hydrostatic", combos=[combo["A"], combo["B"]], **kw)
    ran.clear()
    # the renumbering itself, names alike as they were (the slug's old cut at 80 characters)
    monkeypatch.setattr(S, "_slug", lambda params: "same_name")
    for f in out.glob("[0-9][0-9][0-9]_*.json"):
        f.rename(out / f"{f.name[:4]}same_name.json")
    table = S.sweep("hydrostatic", combos=[combo[k] for k in second], **kw)
    assert ran == ([combo["X"]] if "X" in second else [])  # A and B reused, not rerun
    files = sorted(p.name for p in out.glob("*.json"))
    assert files == [f"{i:03d}_same_name.json" for i in range(len(second))]
    assert not list(out.glob("*.moving"))
    for i, k in enumerate(second):
        d = json.loads((out / f"{i:03d}_same_name.json").read_text())
        assert d["params"]["courant"] == combo[k]["courant"] and d["index"] == i and d["status"] == "ok"
        assert table.loc[i, "courant"] == combo[k]["courant"]


def test_a_renumbering_stopped_half_way_is_found_again(tmp_path: Path) -> None:
    """A task file a resumed sweep had moved aside (``*.json.moving``) when it stopped is
    still a finished task to the next resume."""
    from wcmps import sweep as S

    (tmp_path / "001_a.json.0x1y.json.moving").write_text(json.dumps({"format": "wcmps-sweep-task", "status": "ok"}))
    (tmp_path / ".hidden.json.moving").write_text("{}")
    assert [p.name for p in S._task_files(tmp_path)] == ["001_a.json.0x1y.json.moving"]


def test_sweep_csv_holds_each_tasks_metrics(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """sweep.csv (and the table sweep() returns) had no measured values: the energies, the
    fluid count and the case's measure() were only in the per-task JSON files, so a
    convergence study read in pandas had to open every file. They are columns now, named as
    in the files' metrics (prefixed metric_ where a name is taken); NaN where a metric is
    null (a probe with no water)."""
    import pandas as pd

    from wcmps import sweep as S

    _tasks_in_this_process(monkeypatch)
    case = tmp_path / "tank.py"
    case.write_text(textwrap.dedent("""
        from wcmps import Rectangle, Scene, Simulation
        from wcmps.defaults import default_params
        from wcmps.probes import pressure_at, water_level
        def setup(resolution=5, threads=1, **overrides):
            l0 = 0.2 / resolution
            scene = Scene(spacing=l0)
            scene.add_box(0.0, 0.0, 0.2, 0.3)
            scene.add_fluid(Rectangle(0.0, 0.0, 0.2, 0.2))
            return Simulation(scene, default_params(l0, velocity_scale=2.0, threads=threads, **overrides))
        def measure(sim):
            return {"level_m": float(water_level(sim, 0.1)[0]), "p_air_Pa": float(pressure_at(sim, [[0.1, 0.29]])[0]),
                    "status": 1.0}
    """))
    out = tmp_path / "s"
    table = S.sweep(str(case), {"resolution": [4, 5]}, t_end=0.002, out_dir=out, progress=False)
    csv = pd.read_csv(out / "sweep.csv")
    for df in (table, csv):
        assert {"kinetic_energy_J_per_m", "potential_energy_J_per_m", "compression_energy_J_per_m",
                "max_speed_m_per_s", "fluid_particles", "level_m", "p_air_Pa", "metric_status"} <= set(df.columns)
        assert (df["compression_energy_J_per_m"] >= 0.0).all()
        assert list(df["status"]) == ["ok", "ok"]  # a metric does not overwrite a column of the table
        assert df["p_air_Pa"].isna().all()
        assert list(df.columns)[-2:] == ["error", "file"]
    for _, row in csv.iterrows():
        d = json.loads((out / row["file"]).read_text())
        assert row["level_m"] == pytest.approx(d["metrics"]["level_m"])
        assert row["fluid_particles"] == d["metrics"]["fluid_particles"] == row["resolution"] ** 2
        assert row["metric_status"] == 1.0


@pytest.mark.parametrize("kw, msg", [
    (dict(grid=[("courant", [0.1])]), "grid must be a mapping"),
    (dict(grid="courant"), "grid must be a mapping"),
    (dict(grid={1: [0.1]}), "grid keys must be parameter names"),
    (dict(combos={"courant": 0.1}), "combos must be a list of parameter mappings"),
    (dict(combos=[("courant", 0.1)]), "each combination must be a mapping"),
    (dict(combos=[{2: 0.1}]), "each combination must be a mapping"),
])
def test_a_grid_or_combos_of_the_wrong_shape_is_refused_with_a_message(tmp_path: Path, kw: dict, msg: str) -> None:
    """An audit: these raised bare TypeError / ValueError from itertools, dict() or sorted()."""
    from wcmps.sweep import sweep

    with pytest.raises(ParameterError, match=msg):
        sweep("hydrostatic", t_end=0.01, out_dir=tmp_path / "s", progress=False, **kw)
    assert not (tmp_path / "s").exists()


def test_a_failing_measure_keeps_the_built_in_metrics(tmp_path: Path) -> None:
    """An audit: when a case's measure() raised, the task was marked error (right) but its
    built-in metrics (energies, speed, fluid count) of the run that did finish were lost."""
    from wcmps.sweep import run_task

    f = tmp_path / "tank.py"
    f.write_text(TANK_CASE + textwrap.dedent("""
        T_END = 0.01

        def measure(sim):
            raise RuntimeError("probe broke")
    """))
    res = run_task({"case": str(f), "index": 0, "params": {}, "t_end": 0.01, "max_steps": None, "threads": 1,
                    "path": str(tmp_path / "000_default.json")})
    assert res["status"] == "error" and "measure() failed: RuntimeError: probe broke" in res["error"]
    assert res["metrics"]["fluid_particles"] == 50 and res["metrics"]["potential_energy_J_per_m"] > 0

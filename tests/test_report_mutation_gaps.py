"""Gaps a mutation test of the reporting and validation layer found: each test here fails
on a small change of that layer (a comparison at its boundary, the worst run of
``where: all``, staleness, the headline counts, skipped files, the targets a level keeps,
the input hash, the carry-over digest) that the other tests let through. Fast: no solver
runs, no figures."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from wcmps import validation
from wcmps.report import build_report
from wcmps.report import _load

from _scripts import install_fake_rung, load_script

C = load_script("carry_over_equivalent.py")
REPO = Path(__file__).resolve().parents[1]


def _target(metric: str = "x", op: str = "<=", value: float = 1.0, where: str | None = "finest") -> dict:
    t = {"metric": metric, "op": op, "value": value, "label": f"{metric} {op} {value}"}
    if where is not None:
        t["where"] = where
    return t


def _ev(runs: list[dict], **kw) -> _load.TargetResult:
    return _load.evaluate_target(_target(**kw), runs)


# --------------------------------------------------------------- comparisons at the boundary


@pytest.mark.parametrize("op, at, inside, outside", [
    ("<=", "PASS", 0.999, 1.001),
    ("<", "MISS", 0.999, 1.001),
    (">=", "PASS", 1.001, 0.999),
    (">", "MISS", 1.001, 0.999),
])
def test_each_operator_at_and_either_side_of_its_bound(op: str, at: str, inside: float, outside: float) -> None:
    for where in ("finest", "all", "a"):
        run = lambda x: [{"label": "a", "resolution": 10, "x": x}]  # noqa: E731
        assert _ev(run(1.0), op=op, where=where).status == at, (op, where)
        assert _ev(run(inside), op=op, where=where).status == "PASS", (op, where)
        assert _ev(run(outside), op=op, where=where).status == "MISS", (op, where)


def test_equality_is_to_rounding_not_to_a_loose_tolerance() -> None:
    one = [{"label": "a", "resolution": 1, "x": 1.0 + 1e-12}]
    off = [{"label": "a", "resolution": 1, "x": 1.0 + 1e-6}]
    assert _ev(one, op="==").status == "PASS" and _ev(one, op="!=").status == "MISS"
    assert _ev(off, op="==").status == "MISS" and _ev(off, op="!=").status == "PASS"


# --------------------------------------------------------------- which run is measured


def test_where_all_shows_the_worst_run_whether_all_pass_or_several_miss() -> None:
    passing = [{"label": f"r{i}", "resolution": i, "x": x} for i, x in enumerate([0.2, 0.9, 0.5])]
    t = _ev(passing, op="<=", value=1.0, where="all")
    assert (t.status, t.measured, t.run_label) == ("PASS", 0.9, "r1")
    missing = [{"label": f"r{i}", "resolution": i, "x": x} for i, x in enumerate([1.5, 3.0, 0.5, 2.0])]
    t = _ev(missing, op="<=", value=1.0, where="all")
    assert (t.status, t.measured, t.run_label) == ("MISS", 3.0, "r1")
    t = _ev([dict(r, x=-r["x"]) for r in missing], op=">=", value=-1.0, where="all")
    assert (t.status, t.measured, t.run_label) == ("MISS", -3.0, "r1")


def test_where_all_with_equality_shows_the_run_farthest_from_the_value() -> None:
    runs = [{"label": f"r{i}", "resolution": i, "x": x} for i, x in enumerate([1.0, 1.5, 3.0])]
    t = _ev(runs, op="==", value=1.0, where="all")
    assert (t.status, t.measured, t.run_label) == ("MISS", 3.0, "r2")


def test_a_target_without_where_is_read_on_the_finest_run() -> None:
    runs = [{"label": "coarse", "resolution": 10, "x": 5.0}, {"label": "fine", "resolution": 40, "x": 0.5}]
    t = _ev(runs, where=None)
    assert (t.status, t.where, t.run_label, t.measured) == ("PASS", "finest", "fine", 0.5)


def test_where_names_a_run_by_its_whole_label_not_a_prefix() -> None:
    runs = [{"label": "a/l0=20", "resolution": 20, "x": 0.5}]
    t = _ev(runs, where="a/l0=2")
    assert t.status == "n/a" and t.measured is None


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_a_target_value_that_is_not_finite_is_na(value: float) -> None:
    runs = [{"label": "a", "resolution": 1, "x": 0.5}]
    for where in ("finest", "all", "a"):
        assert _ev(runs, op="<=" if value > 0 or math.isnan(value) else ">=", value=value,
                   where=where).status == "n/a"


def test_a_rung_with_a_pass_and_an_na_is_not_a_pass() -> None:
    r = _load.Rung(Path("x.json"), {"rung": "x", "runs": []})
    r.targets = [_ev([{"label": "a", "resolution": 1, "x": 0.5}]), _ev([{"label": "a", "resolution": 1}])]
    assert [t.status for t in r.targets] == ["PASS", "n/a"] and r.verdict == "n/a"


# --------------------------------------------------------------- staleness and the report


H = "a" * 64


def _result(rung: str, h: str | None, targets: list[dict], runs: list[dict], **prov) -> dict:
    p = {"input_hash": h, **prov} if h is not None else dict(prov)
    return {"schema": 1, "rung": rung, "title": rung, "level": "quick", "provenance": p,
            "targets": targets, "runs": runs}


def _write(res: Path, d: dict, name: str | None = None) -> None:
    res.mkdir(exist_ok=True)
    (res / (name or f"{d['rung']}.json")).write_text(json.dumps(d), encoding="utf-8")


CARRY = [{"from_hash": "b" * 64, "to_hash": H, "from_revision": "1111111", "to_revision": "2222222",
          "cpu": "CPU", "threads": 2, "date": "2026-01-01", "evidence": "quick level bitwise identical"}]


def test_staleness_compares_the_whole_hash_and_a_carry_over_does_not_excuse_it(tmp_path: Path) -> None:
    res = tmp_path / "results"
    runs = [{"label": "a", "resolution": 1, "x": 0.5}]
    _write(res, _result("same_prefix", H[:12] + "c" * 52, [], runs))            # differs after 12 chars
    _write(res, _result("carried", "b" * 64, [], runs, carried_over=CARRY))      # carried, then changed again
    _write(res, _result("no_hash", None, [], runs))                              # no hash recorded
    _write(res, _result("current", H, [], runs, carried_over=CARRY))
    loaded = _load.load_results(res, {k: H for k in ("same_prefix", "carried", "no_hash", "current")})
    assert {r.rung: r.stale for r in loaded.rungs} == {"same_prefix": True, "carried": True, "no_hash": True,
                                                       "current": False}


def _rows(md: str, heading: str) -> list[list[str]]:
    start = md.index(heading)
    end = md.find("\n## ", start + len(heading))
    sec = md[start:] if end < 0 else md[start:end]
    return [[c.strip() for c in ln.strip().strip("|").split(" | ")] for ln in sec.splitlines()
            if ln.startswith("|") and not set(ln) <= set("|:- ")]


def test_the_report_counts_and_marks_what_it_read(tmp_path: Path) -> None:
    """Headline counts (n/a is not PASS; only stale rungs are stale), a stale rung that was
    once carried over reads STALE (not "carried over"), and a file without a schema is listed
    as skipped."""
    res = tmp_path / "results"
    runs = [{"label": "a", "resolution": 1, "x": 0.5}]
    _write(res, _result("fresh", H, [_target(), _target("y")], runs, carried_over=CARRY))   # PASS + n/a
    _write(res, _result("old", "b" * 64, [_target(value=0.1)], runs, carried_over=CARRY))   # MISS, stale
    _write(res, _result("unknown", H, [_target()], runs))                                   # not checked
    _write(res, {"runs": []}, "no_schema.json")
    _write(res, {"schema": True, "rung": "boolish", "runs": []}, "boolish.json")
    _write(res, {"stability_map_version": 1}, "fresh_stability.json")                     # a side file
    paths = build_report(res, tmp_path / "out", pdf=False, current_hashes={"fresh": H, "old": H})
    md = paths.markdown.read_text(encoding="utf-8")
    head = md.split("## Summary")[0]
    assert "3 rung(s), 4 target(s): 2 PASS, 1 MISS, 1 n/a; 1 stale rung(s); 1 rung(s) not checked" in head
    assert "2 results file(s) skipped" in head
    assert sorted(name for name, _ in paths.skipped) == ["boolish.json", "no_schema.json"]
    rows = _rows(md, "## Summary")
    si = rows[0].index("Stale")
    stale = {r[0]: r[si] for r in rows[1:] if r[0]}
    assert stale == {"fresh (`fresh`)": "current (carried over)", "old (`old`)": "STALE",
                     "unknown (`unknown`)": "not checked"}
    old = md[md.index("## 2. old"):md.index("## 3. unknown")]
    assert "inputs **STALE**" in old and "carried over a code change" not in old
    fresh = md[md.index("## 1. fresh"):md.index("## 2. old")]
    assert "targets met: **1/2** (n/a)" in fresh
    listed = md.split("Skipped files")[-1]
    assert "`no_schema.json`" in listed and "`boolish.json`" in listed and "fresh_stability" not in listed


# --------------------------------------------------------------- validate: levels, hashes


CASE = '''"""A fake rung for the levels and the up-to-date check."""
NAME = "fake_gap"
TITLE = "Fake gap rung"
DESCRIPTION = "A fake rung."
GAIN = 2.0
TARGETS = [
    {"metric": "err", "op": "<=", "value": 9.0, "where": "finest", "label": "ci bound", "levels": ["quick"]},
    {"metric": "err", "op": "<=", "value": 3.0, "where": "finest", "label": "accuracy", "levels": ["default", "full"]},
    {"metric": "err", "op": "<=", "value": 5.0, "where": "finest", "label": "every level"},
]


def inputs(level):
    return {"gain": GAIN}


def run(level, *, results_dir, threads=0, progress=None):
    return {"runs": [{"label": "n", "resolution": 1, "err": GAIN}], "plots": []}
'''


@pytest.fixture
def fake_rung(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    yield install_fake_rung(tmp_path, monkeypatch, "fake_gapbench", "fake_gap", CASE)
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_gapbench"]:
        del sys.modules[name]


def test_validate_stores_only_the_targets_of_its_level(fake_rung: Path, tmp_path: Path) -> None:
    for level, labels in (("quick", ["ci bound", "every level"]), ("default", ["accuracy", "every level"])):
        (r,) = validation.validate(["fake_gap"], level, tmp_path / level, threads=1, progress=False)
        assert [t["label"] for t in r.data["targets"]] == labels, level


def test_a_stored_result_is_rerun_when_the_code_changed(fake_rung: Path, tmp_path: Path) -> None:
    out = tmp_path / "res"
    (r,) = validation.validate(["fake_gap"], "quick", out, threads=1, progress=False)
    assert r.rerun
    (r,) = validation.validate(["fake_gap"], "quick", out, threads=1, progress=False)
    assert not r.rerun                                          # unchanged: up to date
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_gapbench"]:
        del sys.modules[name]
    (fake_rung / "case.py").write_text(CASE.replace("GAIN = 2.0", "GAIN = 2.5"))
    (r,) = validation.validate(["fake_gap"], "quick", out, threads=1, progress=False)
    assert r.rerun and r.data["runs"][0]["err"] == 2.5


def test_the_input_hash_follows_the_inputs_and_the_compiled_core(fake_rung: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from wcmps import _core

    h0 = validation.input_hash("fake_gap", "quick")
    mod = validation.rung_module("fake_gap")
    monkeypatch.setattr(mod, "inputs", lambda level: {"gain": 2.5})
    h1 = validation.input_hash("fake_gap", "quick")
    assert h1 != h0
    monkeypatch.setattr(_core, "core_source_hash", "another core", raising=False)
    assert validation.input_hash("fake_gap", "quick") != h1


PHYSICS = ("params.py", "defaults.py", "scene.py", "geometry.py", "builders.py", "simulation.py", "probes.py",
           "reference.py", "open_boundary.py", "section_flux.py", "lattice.py")
#: package modules a physics module may import without being hashed: exception classes, the
#: compiled core (its sources are hashed from csrc/) and checkpoint files (io)
NOT_PHYSICS = {"errors", "_core", "io"}


def test_every_module_a_physics_module_imports_is_hashed() -> None:
    """A physics module's own imports from the package (``from .lattice import ...``, also
    inside functions) are physics modules too: lattice.py, which places an inlet's rows, was
    first written outside the hashed list."""
    import ast

    pkg = Path(validation.__file__).parent
    assert set(PHYSICS) == set(validation._PHYSICS_MODULES)
    for f in PHYSICS:
        tree = ast.parse((pkg / f).read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                names = [node.module] if node.module else [a.name for a in node.names]
                for name in names:
                    assert name in NOT_PHYSICS or f"{name}.py" in PHYSICS, (f, name)


def test_a_code_change_of_any_physics_module_changes_the_input_hash(fake_rung: Path, tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The modules that compute a rung's numbers are read from the package folder: a copy
    of it stands in, and a line of code added to each in turn must change the hash (a line
    added to the CLI must not)."""
    pkg = Path(validation.__file__).parent
    copy = tmp_path / "pkg"
    copy.mkdir()
    for f in (*PHYSICS, "cli.py"):
        if (pkg / f).exists():
            (copy / f).write_text((pkg / f).read_text(encoding="utf-8"), encoding="utf-8")
    monkeypatch.setattr(validation, "__file__", str(copy / "validation.py"))
    for scheme, files in ((1, PHYSICS), (validation.HASH_SCHEME, ("builders.py",))):  # scheme 1: fast
        h0 = validation.input_hash("fake_gap", "quick", scheme=scheme)
        for f in files:
            assert (copy / f).exists(), f
            text = (copy / f).read_text(encoding="utf-8")
            (copy / f).write_text(text + "\n_MUTATION_GAP = 1\n", encoding="utf-8")
            assert validation.input_hash("fake_gap", "quick", scheme=scheme) != h0, (scheme, f)
            (copy / f).write_text(text, encoding="utf-8")
    h0 = validation.input_hash("fake_gap", "quick")
    (copy / "cli.py").write_text((copy / "cli.py").read_text() + "\n_MUTATION_GAP = 1\n")
    assert validation.input_hash("fake_gap", "quick") == h0


# --------------------------------------------------------------- carry-over digest


def _quick(**run) -> dict:
    base = {"label": "a", "front_error_mm": 0.0667, "simulated_s": 2.0, "hf_window_s": 0.012,
            "wall_p_peak_rel": 1.31, "wall_contacts": 17, "wall_crossings": 0, "wall_s": 1.0,
            "particle_steps_per_s": 7e6}
    return {"schema": 1, "rung": "dam_break", "level": "quick", "runs": [base | run],
            "tables": [{"title": "t", "columns": ["Courant", "wall crossings", "wall [s]"],
                        "rows": [[0.2, 3, 1.0]]}]}


def test_numbers_only_keeps_physics_keys_that_look_like_timings() -> None:
    n = C.numbers_only(_quick())
    assert n["runs"][0] == {"label": "a", "front_error_mm": 0.0667, "simulated_s": 2.0, "hf_window_s": 0.012,
                            "wall_p_peak_rel": 1.31, "wall_contacts": 17, "wall_crossings": 0}
    assert n["tables"][0]["columns"] == ["Courant", "wall crossings"] and n["tables"][0]["rows"] == [[0.2, 3]]
    for key, val in (("simulated_s", 2.1), ("wall_p_peak_rel", 1.32), ("wall_contacts", 18)):
        assert C.digest(_quick(**{key: val})) != C.digest(_quick()), key


def test_digest_leaves_out_every_timing_a_run_records() -> None:
    timings = {"wall_s": 9.0, "elapsed_s": 12.0, "particle_steps_per_s": 1e6, "timestamp": "later"}
    assert C.digest(_quick(**timings)) == C.digest(_quick())
    d = _quick()
    d["tables"][0]["rows"][0][2] = 7.0                  # the "wall [s]" column
    assert C.digest(d) == C.digest(_quick())


def test_only_the_top_level_command_and_pareto_are_left_out() -> None:
    """A run or table may carry a key named like a top-level one (``command``, ``pareto``,
    ``provenance``): it is data and stays in the digest."""
    assert C.digest(_quick(pareto=[1.0, 2.0])) != C.digest(_quick(pareto=[1.0, 2.5]))
    assert C.digest(_quick(command="a")) != C.digest(_quick(command="b"))


def test_a_label_shared_by_several_runs_is_read_on_the_worst_of_them() -> None:
    """docs/architecture.md: a target's value is the worst over the runs it applies to. A
    label target read only the last run with that label, hiding a failing one."""
    from wcmps.report._load import evaluate_target

    t = {"metric": "x", "op": "<=", "value": 1.0, "where": "a"}
    runs = [{"label": "a", "resolution": 10, "x": 5.0}, {"label": "a", "resolution": 20, "x": 0.1},
            {"label": "b", "resolution": 40, "x": 0.0}]
    r = evaluate_target(t, runs)
    assert (r.status, r.measured) == ("MISS", 5.0) and "2 runs labelled" in r.note
    assert evaluate_target(t, runs[1:]).status == "PASS"  # one run with the label: that run
    assert evaluate_target(t | {"where": "c"}, runs).status == "n/a"


# --------------------------------------------------------------- a researcher's audit (2026-12-24)


def test_a_missing_value_in_one_run_does_not_hide_another_runs_miss() -> None:
    # before: n/a on the first unreadable run, so --strict exited 0 over a clear MISS
    runs = [{"label": "a", "resolution": 1, "x": None}, {"label": "b", "resolution": 2, "x": 7.0}]
    r = _ev(runs, op="<=", value=0.0, where="all")
    assert r.status == "MISS" and r.measured == 7.0 and r.run_label == "b"
    assert "missing or not finite in 1 run(s) (a)" in r.note
    ok = [{"label": "a", "resolution": 1, "x": None}, {"label": "b", "resolution": 2, "x": 0.0}]
    assert _ev(ok, op="<=", value=0.0, where="all").status == "n/a"  # the unreadable run may miss


def test_a_numeric_label_and_markup_in_a_title_still_give_a_report(tmp_path: Path) -> None:
    # before: a target label 5 was an AttributeError (exit 3) and "<b>x & y" broke the PDF contents
    res = tmp_path / "results"
    res.mkdir()
    prov = {"wcmps_version": "0", "git_revision": "x", "timestamp": "2026-12-24T00:00:00+00:00", "threads": 1}
    data = {"schema": 1, "rung": "odd", "title": "<b>x & y", "level": "quick", "provenance": prov,
            "targets": [{"metric": "x", "op": "<=", "value": 1.0, "label": 5, "where": "all"}],
            "runs": [{"label": "a", "resolution": 1, "x": 0.5, "wall_time_s": 1.0, "particles": 10, "steps": 1}]}
    (res / "odd.json").write_text(json.dumps(data))
    paths = build_report(res, tmp_path / "out", pdf=True)
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")
    assert "| 5 |" in paths.markdown.read_text(encoding="utf-8").replace("|  5 |", "| 5 |")


@pytest.mark.parametrize("content, words", [(None, "cannot be read"), ("[1, 2]", "JSON object"),
                                            ("{\"a\": 1}", "JSON object")])
def test_a_bad_hashes_file_is_a_clear_error(tmp_path: Path, capsys, content, words) -> None:
    from wcmps.report import main

    res = tmp_path / "results"
    res.mkdir()
    h = tmp_path / "hashes.json"
    if content is not None:
        h.write_text(content)
    assert main(["--results", str(res), "--out", str(tmp_path / "out"), "--no-pdf", "--hashes", str(h)]) == 2
    assert words in capsys.readouterr().err


def test_validate_takes_a_string_as_one_rung_and_an_empty_list_as_none(tmp_path: Path) -> None:
    assert validation.validate([], results_dir=tmp_path / "r") == []
    with pytest.raises(validation.ParameterError, match="rung names"):
        validation.validate([1], results_dir=tmp_path / "r")  # type: ignore[list-item]
    with pytest.raises(Exception) as e:
        validation.validate("no_such_rung", results_dir=tmp_path / "r")
    assert "no_such_rung" in str(e.value) and "'n'" not in str(e.value)


def test_force_deletes_a_rungs_stored_runs(tmp_path: Path) -> None:
    cache = validation.RunCache("hydrostatic", tmp_path)
    cache.put({"a": 1}, {"x": 1.0})
    cache.put({"a": 2}, {"x": 2.0})
    assert cache.get({"a": 1}) == {"x": 1.0}
    assert cache.clear() == 2
    assert cache.get({"a": 1}) is None and cache.clear() == 0


def test_the_git_revision_is_unknown_outside_a_wcmps_checkout(tmp_path: Path, monkeypatch) -> None:
    import subprocess

    other = tmp_path / "other"
    other.mkdir()
    subprocess.run(["git", "init", "-q"], cwd=other, check=True)
    (other / "pyproject.toml").write_text('[project]\nname = "something-else"\n')
    subprocess.run(["git", "-c", "user.email=a@b", "-c", "user.name=a", "commit", "-q", "--allow-empty", "-m", "x"],
                   cwd=other, check=True)
    monkeypatch.chdir(other)
    assert validation._git_revision() == "unknown"
    monkeypatch.chdir(REPO)
    rev = validation._git_revision()
    assert rev != "unknown" or not (REPO / ".git").exists()
    # a wcmps checkout: an untracked file where the code lives makes it dirty, one elsewhere not
    mine = tmp_path / "mine"
    (mine / "benchmarks").mkdir(parents=True)
    subprocess.run(["git", "init", "-q"], cwd=mine, check=True)
    (mine / "pyproject.toml").write_text('[project]\nname = "wcmps"\n')
    subprocess.run(["git", "add", "pyproject.toml"], cwd=mine, check=True)
    subprocess.run(["git", "-c", "user.email=a@b", "-c", "user.name=a", "commit", "-q", "-m", "x"], cwd=mine, check=True)
    monkeypatch.chdir(mine)
    clean = validation._git_revision()
    assert clean != "unknown" and not clean.endswith("-dirty")
    (mine / "notes.txt").write_text("scratch")
    assert validation._git_revision() == clean
    (mine / "benchmarks" / "new_rung").mkdir()
    (mine / "benchmarks" / "new_rung" / "case.py").write_text("")
    assert validation._git_revision() == clean + "-dirty"

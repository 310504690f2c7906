"""RunCache: a rung's finished runs survive a failed or interrupted invocation, and only a
matching specification and code reuse them."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Iterator

import pytest

from wcmps import validation
from wcmps.validation import RunCache

RUNG = '''
"""A fake rung with three runs that logs each run it makes (no simulation)."""
from pathlib import Path

NAME = "fake_cached"
TITLE = "Fake cached rung"
DESCRIPTION = "Three runs, kept between invocations."
RUNTIME = {"quick": 1, "default": 1, "full": 1}
TARGETS = [{"metric": "err", "op": "<=", "value": 1.0, "where": "all", "label": "error"}]
LOG = Path(__file__).with_name("calls.txt")
FAIL = Path(__file__).with_name("fail_at")
VERSION = 1


def inputs(level):
    return {"runs": [1, 2, 3]}


def run(level, *, results_dir, threads=0, progress=None, cache=None):
    runs = []
    for n in (1, 2, 3):
        def one(n=n):
            if FAIL.exists() and int(FAIL.read_text()) == n:
                raise RuntimeError(f"run {n} failed")
            with open(LOG, "a") as fh:
                fh.write(f"{n}\\n")
            return {"label": f"n={n}", "resolution": n, "err": 0.1 * n, "version": VERSION}
        spec = {"n": n}
        runs.append(cache.run(spec, one) if cache is not None else one())
    return {"runs": runs, "plots": []}
'''


@pytest.fixture
def rung(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.syspath_prepend(str(tmp_path))
    yield from _fake_rung_package(tmp_path, "fake_cache_pkg", "fake_cached", RUNG, monkeypatch)


def _fake_rung_package(root: Path, package: str, rung: str, source: str,
                       monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Write ``root/package/rung.py``, register it as rung ``rung``, yield the folder, then
    forget the package's modules."""
    pkg = root / package
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / f"{rung}.py").write_text(source)
    monkeypatch.setattr(validation, "RUNGS", {**validation.RUNGS, rung: f"{package}.{rung}"})
    yield pkg
    for name in [m for m in sys.modules if m.startswith(package)]:
        del sys.modules[name]


def _calls(pkg: Path, log_name: str = "calls.txt") -> list[int]:
    log = pkg / log_name
    calls = [int(v) for v in log.read_text().split()] if log.exists() else []
    log.unlink(missing_ok=True)
    return calls


def _validate(tmp_path: Path, **kw: object) -> dict:
    (res,) = validation.validate(["fake_cached"], results_dir=tmp_path / "results", threads=1, **kw)
    return res.data


def test_a_failed_invocation_keeps_its_finished_runs(rung: Path, tmp_path: Path) -> None:
    (rung / "fail_at").write_text("2")
    with pytest.raises(RuntimeError, match="run 2 failed"):
        _validate(tmp_path)
    assert _calls(rung) == [1]
    assert not (tmp_path / "results" / "fake_cached.json").exists()
    (rung / "fail_at").unlink()
    data = _validate(tmp_path)  # resumes: run 1 from the cache
    assert _calls(rung) == [2, 3]
    assert data["provenance"]["cached_runs"] == 1
    assert [r["err"] for r in data["runs"]] == pytest.approx([0.1, 0.2, 0.3])
    data = _validate(tmp_path, force=True)  # --force runs everything again
    assert _calls(rung) == [1, 2, 3] and data["provenance"]["cached_runs"] == 0


def test_other_code_does_not_reuse_entries_another_thread_count_does(rung: Path, tmp_path: Path) -> None:
    _validate(tmp_path)
    assert _calls(rung) == [1, 2, 3]
    (tmp_path / "results" / "fake_cached.json").unlink()
    _validate(tmp_path)
    assert _calls(rung) == []  # all three from the cache
    (tmp_path / "results" / "fake_cached.json").unlink()
    (rung / "fake_cached.py").write_text(RUNG.replace("VERSION = 1", "VERSION = 2"))
    importlib.invalidate_caches()
    del sys.modules["fake_cache_pkg.fake_cached"]
    data = _validate(tmp_path)  # the code changed: every run again
    assert _calls(rung) == [1, 2, 3] and {r["version"] for r in data["runs"]} == {2}
    (tmp_path / "results" / "fake_cached.json").unlink()
    (res,) = validation.validate(["fake_cached"], results_dir=tmp_path / "results", threads=2)
    assert _calls(rung) == [] and res.data["provenance"]["cached_runs"] == 3  # each run keeps its own threads


def test_an_unreadable_entry_is_run_again(rung: Path, tmp_path: Path) -> None:
    cache = RunCache("fake_cached", tmp_path)
    calls: list[int] = []

    def fn() -> dict:
        calls.append(1)
        return {"x": 1.5}

    assert cache.run({"a": 1}, fn) == {"x": 1.5}
    assert cache.run({"a": 1}, fn) == {"x": 1.5} and len(calls) == 1
    assert cache.run({"a": 2}, fn) == {"x": 1.5} and len(calls) == 2  # another spec
    cache.path({"a": 1}).write_bytes(b"\x80\x04trunc")
    assert cache.run({"a": 1}, fn) == {"x": 1.5} and len(calls) == 3
    assert (cache.hits, cache.misses) == (1, 3)
    off = RunCache("fake_cached", tmp_path, enabled=False)
    off.run({"a": 1}, fn)
    assert len(calls) == 4


def test_provenance_names_the_cpu() -> None:
    """Results record the CPU model: a -march=native core reproduces its numbers bitwise on
    one CPU model, not across models."""
    from wcmps import validation

    cpu = validation.cpu_model()
    assert isinstance(cpu, str) and cpu.strip() and cpu == validation.cpu_model()
    assert validation.provenance("hydrostatic", validation.Level.QUICK, 1)["cpu"] == cpu


BUDGET_RUNG = '''
"""A fake study rung: three independent runs; takes a time budget, keeps portable entries
keyed by another rung's code."""
import time
from pathlib import Path

NAME = "fake_study"
TITLE = "Fake study"
DESCRIPTION = "Three runs gathered over invocations."
RUNTIME = {"quick": 1, "default": 1, "full": 1}
TARGETS = [{"metric": "complete", "op": "==", "value": 1, "where": "n=1", "label": "all run"}]
CACHE_CODE_OF = "fake_cached"
CACHE_PORTABLE = True
LOG = Path(__file__).with_name("study_calls.txt")


def inputs(level):
    return {"runs": [1, 2, 3]}


def run(level, *, results_dir, threads=0, progress=None, cache=None, budget_s=None):
    t0 = time.perf_counter()
    runs = []
    for n in (1, 2, 3):
        rec = cache.get({"n": n})
        if rec is None:
            if budget_s is not None and time.perf_counter() - t0 >= budget_s:
                continue
            with open(LOG, "a") as fh:
                fh.write(f"{n}\\n")
            rec = {"label": f"n={n}", "resolution": n, "err": float("nan") if n == 2 else 0.1 * n}
            cache.put({"n": n}, rec)
        runs.append(rec)
    complete = len(runs) == 3
    if runs and runs[0]["label"] == "n=1":
        runs[0] = dict(runs[0], complete=int(complete))
    return {"runs": runs, "plots": [], "complete": complete, "points_run": len(runs), "points_total": 3}
'''


@pytest.fixture
def study(rung: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """The study in a folder of its own beside the fake rung (as benchmarks/dam_break_map is
    beside benchmarks/dam_break): a folder's sources hash together."""
    yield from _fake_rung_package(rung.parent, "fake_study_pkg", "fake_study", BUDGET_RUNG, monkeypatch)


def _study_calls(pkg: Path) -> list[int]:
    return _calls(pkg, "study_calls.txt")


def test_a_time_budget_writes_an_incomplete_result_that_the_next_call_completes(study: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    (res,) = validation.validate(["fake_study"], results_dir=out, threads=1, time_budget=0.0)
    assert _study_calls(study) == [] and res.data["complete"] is False and res.data["runs"] == []
    # an incomplete result is never up to date: the next call runs (and would go on)
    (res,) = validation.validate(["fake_study"], results_dir=out, threads=1)
    assert res.rerun and _study_calls(study) == [1, 2, 3] and res.data["complete"] is True
    (res,) = validation.validate(["fake_study"], results_dir=out, threads=1)
    assert not res.rerun  # complete and current: stored
    # portable entries: JSON named by the key, NaN stored as null, keyed by the other rung's code
    files = sorted((out / "runs" / "fake_study").glob("*.json"))
    assert len(files) == 3
    import json

    entries = [json.loads(f.read_text()) for f in files]
    assert {e["code_of"] for e in entries} == {"fake_cached"} and all(e["format"] == "wcmps-run-cache" for e in entries)
    assert {e["spec"]["n"]: e["record"]["err"] for e in entries}[2] is None
    cache = RunCache("fake_study", out, code_of="fake_cached", portable=True)
    assert cache.get({"n": 3})["err"] == pytest.approx(0.3)
    # the key names the caching rung too: another study of the same code has its own entries
    assert cache.key({"n": 3}) != RunCache("fake_other", out, code_of="fake_cached").key({"n": 3})


def test_portable_entries_follow_the_code_they_name(study: Path, rung: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    validation.validate(["fake_study"], results_dir=out, threads=1)
    assert _study_calls(study) == [1, 2, 3]
    # editing the study itself keeps its runs (they are the other rung's)
    (study / "fake_study.py").write_text(BUDGET_RUNG.replace('TITLE = "Fake study"', 'TITLE = "Fake study v2"'))
    importlib.invalidate_caches()
    del sys.modules["fake_study_pkg.fake_study"]
    (res,) = validation.validate(["fake_study"], results_dir=out, threads=1)
    assert res.rerun and _study_calls(study) == [] and res.data["title"] == "Fake study v2"
    # editing the code that computes the runs does not
    (rung / "fake_cached.py").write_text(RUNG.replace("VERSION = 1", "VERSION = 2"))
    importlib.invalidate_caches()
    del sys.modules["fake_cache_pkg.fake_cached"]
    validation.validate(["fake_study"], results_dir=out, threads=1, force=False)
    assert _study_calls(study) == [1, 2, 3]


def test_a_corrupt_portable_entry_is_run_again(tmp_path: Path, rung: Path) -> None:
    cache = RunCache("fake_cached", tmp_path, portable=True)
    cache.put({"a": 1}, {"x": 1.0})
    assert cache.path({"a": 1}).suffix == ".json" and cache.get({"a": 1}) == {"x": 1.0}
    cache.path({"a": 1}).write_text('{"spec": ')
    assert cache.get({"a": 1}) is None


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "10"])
def test_a_bad_time_budget_is_refused(bad: object, tmp_path: Path) -> None:
    from wcmps.errors import ParameterError

    with pytest.raises(ParameterError, match="time_budget"):
        validation.validate(["hydrostatic"], results_dir=tmp_path, time_budget=bad)  # type: ignore[arg-type]

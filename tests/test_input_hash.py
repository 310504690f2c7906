"""The input hash that decides whether stored results are current (wcmps.validation):
prose edits leave it, code and reference-data edits change it, and the carry-over of
results stored under the earlier raw-bytes scheme."""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wcmps import validation
from wcmps.validation import normalised_source

from _scripts import install_fake_rung, load_script

REPO = Path(__file__).resolve().parents[1]

CASE = '''"""A fake rung: its module docstring."""
from __future__ import annotations

import csv
from pathlib import Path

NAME = "fake_hashed"
TITLE = "Fake hashed rung"
DESCRIPTION = "Prose the report prints: part of the code."  # a comment
TARGETS = []
GAIN = 2.0


def inputs(level):
    """A docstring."""
    return {"gain": GAIN}


def run(level, *, results_dir, threads=0, progress=None):
    # read the reference data
    rows = list(csv.reader((Path(__file__).parent / "data" / "ref.csv").read_text().splitlines()))
    return {"runs": [{"label": "n", "resolution": 1, "err": GAIN * len(rows)}], "plots": []}
'''


def test_comments_and_docstrings_are_ignored_code_is_not() -> None:
    base = normalised_source(CASE)
    assert "a comment" not in base and "docstring" not in base and "reference data" not in base
    assert "Prose the report prints" in base            # a string the code uses is code
    prose = (CASE.replace("# a comment", "# another comment, longer")
             .replace('"""A docstring."""', '"""A docstring\n\n    over three lines, with # a hash."""')
             .replace("# read the reference data", "# read it\n    # (two comment lines now)"))
    assert normalised_source(prose) == base
    assert normalised_source(CASE.replace("GAIN = 2.0", "GAIN = 2.5")) != base
    assert normalised_source(CASE.replace("Prose the report", "Prose that the report")) != base
    assert normalised_source(CASE.replace("# a comment", "")) == base
    # a '#' inside a string is not a comment
    assert normalised_source('x = "a # b"\n') != normalised_source('x = "a # c"\n')


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet=st.characters(blacklist_categories=("Cc", "Cs", "Zl", "Zp")), max_size=40))
def test_any_comment_text_is_ignored(comment: str) -> None:
    assert normalised_source(CASE.replace("# a comment", "# " + comment)) == normalised_source(CASE)


@pytest.fixture
def fake_rung(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A rung package laid out like the ladder's: <root>/fake_hashed/case.py with data/ref.csv."""
    root = tmp_path / "fake_bench"
    folder = root / "fake_hashed"
    (folder / "data").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (folder / "__init__.py").write_text("")
    (folder / "case.py").write_text(CASE)
    (folder / "data" / "ref.csv").write_text("# source: a test\n1,2\n3,4\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(validation, "RUNGS", {**validation.RUNGS, "fake_hashed": "fake_bench.fake_hashed.case"})
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_bench"]:  # another test's copy
        monkeypatch.delitem(sys.modules, name)
    yield folder
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_bench"]:
        del sys.modules[name]


def test_hash_follows_code_and_data_not_prose(fake_rung: Path) -> None:
    h0 = validation.input_hash("fake_hashed", "quick")
    s1 = validation.input_hash("fake_hashed", "quick", scheme=1)
    assert h0 != validation.input_hash("fake_hashed", "default")   # the level is an input
    case = fake_rung / "case.py"
    case.write_text(CASE.replace("# a comment", "# reworded"))
    assert validation.input_hash("fake_hashed", "quick") == h0
    assert validation.input_hash("fake_hashed", "quick", scheme=1) != s1  # the raw bytes saw it
    case.write_text(CASE)
    (fake_rung / "data" / "ref.csv").write_text("# source: a test\n1,2\n3,5\n")
    h1 = validation.input_hash("fake_hashed", "quick")
    assert h1 != h0                                                  # reference data is an input
    assert validation.input_hash("fake_hashed", "quick", scheme=1) == s1  # scheme 1 did not see it
    case.write_text(CASE.replace("GAIN = 2.0", "GAIN = 3.0"))
    assert validation.input_hash("fake_hashed", "quick") != h1


def _migrate_module():
    return load_script("migrate_input_hash.py")


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="needs the git checkout")
def test_migration_carries_over_only_results_of_unchanged_code(fake_rung: Path, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    res = tmp_path / "results"
    res.mkdir()
    prov = {"timestamp": "2026-12-16T00:00:00+00:00", "threads": 1}
    same = {"rung": "fake_hashed", "level": "quick",
            "provenance": prov | {"input_hash": validation.input_hash("fake_hashed", "quick", scheme=1)}, "runs": []}
    other = {"rung": "fake_hashed", "level": "default", "provenance": prov | {"input_hash": "0" * 64}, "runs": []}
    (res / "same.json").write_text(json.dumps(same, indent=1))
    (res / "other.json").write_text(json.dumps(other, indent=1))
    (res / "no_prov.json").write_text(json.dumps({"runs": []}))
    assert _migrate_module().main(res) == 0
    out = capsys.readouterr().out
    moved = json.loads((res / "same.json").read_text())
    assert moved["provenance"]["input_hash"] == validation.input_hash("fake_hashed", "quick")
    assert moved["provenance"]["input_hash_scheme1"] == same["provenance"]["input_hash"]
    assert json.loads((res / "other.json").read_text()) == other and "left as it is" in out
    _migrate_module().main(res)                                      # a second pass changes nothing
    assert "already on the current scheme" in capsys.readouterr().out



def test_results_name_the_code_as_it_was_when_the_rung_started(fake_rung: Path, tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """An installation changed while a long rung runs does not relabel its results."""
    mod = validation.rung_module("fake_hashed")
    before = validation.input_hash("fake_hashed", "quick")
    plain = mod.run

    def run(level, **kwargs):
        (fake_rung / "case.py").write_text(CASE.replace("GAIN = 2.0", "GAIN = 9.0"))  # edited mid-run
        return plain(level, **kwargs)

    monkeypatch.setattr(mod, "run", run)
    validation.validate(["fake_hashed"], "quick", tmp_path / "res", threads=1)
    data = json.loads((tmp_path / "res" / "fake_hashed.json").read_text())
    assert data["provenance"]["input_hash"] == before != validation.input_hash("fake_hashed", "quick")
    assert data["provenance"]["elapsed_s"] >= 0.0


CACHED_CASE = '''"""A fake rung whose runs go through the run cache."""
NAME = "fake_cached"
TITLE = "Fake cached rung"
DESCRIPTION = "A fake rung."
TARGETS = [{"metric": "err", "op": "<=", "value": 0.1, "where": "finest", "label": "error"}]
CALLS = []


def inputs(level):
    return {}


def run_one(n):
    CALLS.append(n)
    return {"label": f"n={n}", "resolution": n, "err": 1.0 / n}


def run(level, *, results_dir, threads=0, progress=None, cache=None):
    runs = [cache.run({"n": n}, lambda n=n: run_one(n)) for n in (10, 20)]
    return {"runs": runs, "plots": [], "tables": [{"title": "assembly v1", "columns": ["n"], "rows": [[1]]}]}
'''


def _reassemble_module():
    return load_script("reassemble_runs.py")


def test_reassembly_reuses_runs_only_when_the_run_code_is_unchanged(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    folder = install_fake_rung(tmp_path, monkeypatch, "fake_cbench", "fake_cached", CACHED_CASE)
    res = tmp_path / "results"
    validation.validate(["fake_cached"], "quick", res, threads=1)          # runs, cached
    old_hash = validation._code_hash(validation.rung_module("fake_cached"))  # what the cache was keyed with
    old_src = tmp_path / "old"
    old_src.mkdir()
    for f in folder.glob("*.py"):
        (old_src / f.name).write_text(f.read_text())
    ra = _reassemble_module()
    monkeypatch.setattr(validation, "RunCache", validation.RunCache)     # the script swaps it: undone after
    # an assembly-only edit (a new table title, a tighter target): the runs are reused, not rerun
    (folder / "case.py").write_text(CACHED_CASE.replace("assembly v1", "assembly v2").replace('"value": 0.1', '"value": 0.05'))
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_cbench"]:
        del sys.modules[name]
    mod = validation.rung_module("fake_cached")
    assert ra.main("fake_cached", "quick", res, old_src, old_hash) == 0
    data = json.loads((res / "fake_cached.json").read_text())
    assert mod.CALLS == [] and data["provenance"]["cached_runs"] == 2
    assert data["tables"][0]["title"] == "assembly v2" and data["targets"][0]["value"] == 0.05
    assert data["provenance"]["reassembled"]["old_code_hash"] == old_hash
    assert data["provenance"]["input_hash"] == validation.input_hash("fake_cached", "quick")
    # an edit to the code that makes a run: refused
    (folder / "case.py").write_text(CACHED_CASE.replace("1.0 / n", "2.0 / n"))
    with pytest.raises(SystemExit, match="code other than run"):
        ra.check_run_code_unchanged("fake_cached", old_src, old_hash)
    # a wrong old hash (other physics or core): refused
    with pytest.raises(SystemExit, match="do not give the old code hash"):
        ra.check_run_code_unchanged("fake_cached", old_src, "0" * 64)


SHARED_USER = '''"""A fake rung that imports from a shared sibling folder."""
from ..fake_shared import ref
from ..fake_shared.steady import WINDOW

NAME = "fake_user"
TITLE = "Fake user"
DESCRIPTION = "A fake rung."
TARGETS = []


def inputs(level):
    return {}


def run(level, *, results_dir, threads=0, progress=None):
    return {"runs": [{"label": "n", "resolution": 1, "err": ref.K * WINDOW}], "plots": []}
'''


@pytest.fixture
def shared_bench(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """<root>/fake_user/case.py importing <root>/fake_shared/{ref,steady}.py; fake_shared also
    holds other.py (a second rung's module, imported by nobody here), helper.py (imported by
    ref.py) and data/ref.csv."""
    root = tmp_path / "fake_sbench"
    user, shared = root / "fake_user", root / "fake_shared"
    (shared / "data").mkdir(parents=True)
    user.mkdir()
    for d in (root, user, shared):
        (d / "__init__.py").write_text("")
    (user / "case.py").write_text(SHARED_USER)
    (shared / "ref.py").write_text("from . import helper\nK = helper.BASE * 2\n")
    (shared / "helper.py").write_text("BASE = 1.5\n")
    (shared / "steady.py").write_text("WINDOW = 0.6\n")
    (shared / "other.py").write_text("from .ref import K\nGAIN = 3.0\n")
    (shared / "data" / "ref.csv").write_text("# source: a test\n1,2\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(validation, "RUNGS", {**validation.RUNGS, "fake_user": "fake_sbench.fake_user.case"})
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_sbench"]:
        monkeypatch.delitem(sys.modules, name)
    yield root
    for name in [m for m in sys.modules if m.split(".")[0] == "fake_sbench"]:
        del sys.modules[name]


def test_hash_reads_only_the_sibling_files_a_rung_imports(shared_bench: Path) -> None:
    mod = validation.rung_module("fake_user")
    srcs = validation._rung_sources(Path(mod.__file__))
    assert [(d.name, [f.name for f in fs]) for d, fs in srcs] == [
        ("fake_shared", ["__init__.py", "helper.py", "ref.py", "steady.py"]),   # helper: through ref
        ("fake_user", ["__init__.py", "case.py"])]
    h3, h2 = (validation.input_hash("fake_user", "quick", scheme=k) for k in (3, 2))
    shared = shared_bench / "fake_shared"
    (shared / "other.py").write_text("from .ref import K\nGAIN = 4.0\n")  # another rung's module
    assert validation.input_hash("fake_user", "quick") == h3
    assert validation.input_hash("fake_user", "quick", scheme=2) != h2      # the folder-level scheme saw it
    for f, edit in [("helper.py", "BASE = 2.5\n"), ("steady.py", "WINDOW = 0.5\n")]:
        before = validation.input_hash("fake_user", "quick")
        old = (shared / f).read_text()
        (shared / f).write_text(edit)
        assert validation.input_hash("fake_user", "quick") != before, f
        (shared / f).write_text(old)
    (shared / "data" / "ref.csv").write_text("# source: a test\n1,3\n")    # the folder's data: still read
    assert validation.input_hash("fake_user", "quick") != h3


def test_scheme_3_equals_scheme_2_for_a_rung_without_sibling_imports(fake_rung: Path) -> None:
    assert validation.input_hash("fake_hashed", "quick", scheme=3) == validation.input_hash("fake_hashed", "quick",
                                                                                             scheme=2)


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="needs the git checkout")
def test_migration_from_scheme_2(shared_bench: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    res = tmp_path / "results"
    res.mkdir()
    prov = {"timestamp": "2026-12-20T00:00:00+00:00", "threads": 1}
    s2 = validation.input_hash("fake_user", "quick", scheme=2)
    assert s2 != validation.input_hash("fake_user", "quick")
    (res / "user.json").write_text(json.dumps({"rung": "fake_user", "level": "quick",
                                               "provenance": prov | {"input_hash": s2}, "runs": []}))
    assert _migrate_module().main(res) == 0
    moved = json.loads((res / "user.json").read_text())
    assert moved["provenance"] == prov | {"input_hash": validation.input_hash("fake_user", "quick"),
                                          "input_hash_scheme2": s2}
    assert "carried over from scheme 2" in capsys.readouterr().out


def test_an_import_the_reading_cannot_resolve_takes_the_whole_folder(shared_bench: Path) -> None:
    case = shared_bench / "fake_user" / "case.py"
    case.write_text(SHARED_USER.replace("from ..fake_shared.steady import WINDOW",
                                          "from ..fake_shared.sub.mod import WINDOW"))  # a subpackage
    mod_file = case
    files = [f.name for d, fs in validation._rung_sources(mod_file) if d.name == "fake_shared" for f in fs]
    assert files == ["__init__.py", "helper.py", "other.py", "ref.py", "steady.py"]
    case.write_text(SHARED_USER.replace("from ..fake_shared import ref", "from .. import fake_shared"))
    files = [f.name for d, fs in validation._rung_sources(mod_file) if d.name == "fake_shared" for f in fs]
    assert files == ["__init__.py", "helper.py", "other.py", "ref.py", "steady.py"]


def test_the_ogee_rung_reads_the_weir_relations_not_the_broad_crested_rung() -> None:
    mod = validation.rung_module("ogee")
    read = {(d.name, f.name) for d, fs in validation._rung_sources(Path(mod.__file__)) for f in fs}
    assert {("weirs", "reference.py"), ("weirs", "steady.py"), ("ogee", "case.py")} <= read
    assert ("weirs", "broad_crested.py") not in read
    bc = validation.rung_module("broad_crested")  # its own folder: every file of it
    assert ("weirs", "broad_crested.py") in {(d.name, f.name) for d, fs in
                                             validation._rung_sources(Path(bc.__file__)) for f in fs}


def test_an_absolute_import_of_a_sibling_rung_counts_as_the_relative_one(shared_bench: Path) -> None:
    """An audit: `from wcmps.benchmarks.hydrostatic.case import _row_profile` in a new rung
    left its input hash unchanged by edits to hydrostatic/case.py (only `from ..` counted)."""
    f = shared_bench / "fake_user" / "abs_case.py"
    f.write_text("from wcmps.benchmarks.fake_shared.steady import WINDOW\n"
                 "import wcmps.benchmarks.fake_shared.helper\n"
                 "from wcmps.benchmarks import fake_shared\n"
                 "from wcmps import Scene\n")
    got = sorted({(p.parent.name, p.name) for p in validation._imported_files(f, shared_bench)})
    assert got == [("fake_shared", n) for n in ("__init__.py", "helper.py", "other.py", "ref.py", "steady.py")]
    f.write_text("from wcmps.benchmarks.fake_shared.steady import WINDOW\n")
    assert sorted(p.name for p in validation._imported_files(f, shared_bench)) == ["__init__.py", "steady.py"]

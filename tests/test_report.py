"""Tests of the validation report (wcmps.report) on a small synthetic results set.

The report package has no dependency on the compiled core, so it is loaded from
its files when ``import wcmps`` is not possible (source tree without _core).
"""
from __future__ import annotations

import importlib.util
import json
import re
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def _load_report():
    try:
        import wcmps.report as rep  # installed package, or source tree with _core built
        return rep
    except ImportError as exc:  # wcmps/__init__ needs the compiled core: only its absence falls back
        if "_core" not in str(exc):
            raise
    name = "_wcmps_report_under_test"
    if name in sys.modules:
        return sys.modules[name]
    pkg = REPO / "wcmps" / "report"
    spec = importlib.util.spec_from_file_location(name, pkg / "__init__.py",
                                                  submodule_search_locations=[str(pkg)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


rep = _load_report()
build_report = rep.build_report
ReportError = rep.ReportError

GOOD_HASH = "a" * 64
OLD_HASH = "b" * 64


# --------------------------------------------------------------------------- data


def _prov(h: str) -> dict:
    return {"wcmps_version": "0.1.0", "git_revision": "abc123", "machine": "test box",
            "python": "3.11.7", "threads": 2, "timestamp": "2025-01-02T03:04:05Z",
            "input_hash": h}


def _write_results(root: Path) -> Path:
    res = root / "results"
    (res / "snapshots").mkdir(parents=True)
    rng = np.random.default_rng(0)
    n = 400
    np.savez_compressed(res / "snapshots" / "dam_break_T1.npz",
                        x=rng.uniform(0, 0.5, n).astype(np.float32),
                        y=rng.uniform(0, 0.2, n).astype(np.float32),
                        c=rng.uniform(0, 2000, n).astype(np.float32),
                        wall_x=np.linspace(0, 0.5, 50, dtype=np.float32),
                        wall_y=np.full(50, -0.005, dtype=np.float32))
    t = np.linspace(0, 3, 31)
    dam = {
        "schema": 1, "rung": "dam_break",
        "title": "Dam break (Martin & Moyce 1952)",
        "description": "A water column of width *a* collapses; front against **Martin & Moyce**.",
        "level": "quick", "command": "wcmps validate dam_break --quick",
        "provenance": _prov(GOOD_HASH),
        "targets": [
            {"metric": "front_error_mm", "op": "<=", "value": 0.05, "where": "finest",
             "label": "front error vs Martin & Moyce"},
            {"metric": "height_error_pct", "op": "<=", "value": 2.0, "where": "all",
             "label": "residual height every run"},
            {"metric": "mass_drift", "op": "<", "value": 1e-6, "where": "a/l0=20",
             "label": "mass drift coarse"},
            {"metric": "not_measured", "op": "<=", "value": 1.0, "where": "finest",
             "label": "metric nobody wrote"},
        ],
        "runs": [
            {"label": "a/l0=20", "resolution": 20, "spacing": 0.0073, "particles": 1234,
             "steps": 5000, "wall_s": 12.3, "threads": 2, "particle_steps_per_s": 5.1e6,
             "front_error_mm": 0.087, "height_error_pct": 2.5, "mass_drift": 3.2e-7},
            {"label": "a/l0=40", "resolution": 40, "spacing": 0.00365, "particles": 4936,
             "steps": 10000, "wall_s": 45.6, "threads": 2, "particle_steps_per_s": 1.083e6,
             "front_error_mm": 0.031, "height_error_pct": 1.5, "mass_drift": 6.4e-7},
        ],
        "tables": [{"title": "Front at selected times", "columns": ["T [-]", "Z exp [-]", "Z [-]"],
                    "rows": [[0.5, 1.11, 1.125], [1.0, 1.44, 1.4375]],
                    "note": "digitised from Martin & Moyce (1952)"}],
        "plots": [
            {"id": "front", "kind": "line", "title": "Surge front", "xlabel": "T [-]",
             "ylabel": "Z [-]", "curves": [
                 {"label": "a/l0=40", "x": t.tolist(), "y": (1 + 0.5 * t**2).tolist(),
                  "style": "line"},
                 {"label": "experiment", "x": t[::5].tolist(), "y": (1 + 0.52 * t[::5]**2).tolist(),
                  "style": "markers"}],
             "hlines": [{"y": 4.0, "label": "tank end"}]},
            {"id": "snap_T1", "kind": "scatter", "title": "Pressure at T = 1", "xlabel": "x [m]",
             "ylabel": "y [m]", "clabel": "p [Pa]", "npz": "snapshots/dam_break_T1.npz"},
            {"id": "snap_T2", "kind": "scatter", "title": "Pressure at T = 2", "xlabel": "x [m]",
             "ylabel": "y [m]", "clabel": "p [Pa]", "npz": "snapshots/missing_T2.npz"},
        ],
        "pareto": {"error_metric": "front_error_mm", "cost_metric": "wall_s"},
    }
    ogee = {
        "schema": 1, "rung": "ogee",
        "title": "Ogee crest discharge", "description": "Free overflow over a WES crest.",
        "level": "default", "command": "wcmps validate ogee",
        "provenance": _prov(OLD_HASH),
        "targets": [
            {"metric": "discharge_coeff", "op": ">=", "value": 0.48, "where": "finest",
             "label": "discharge coefficient"},
            {"metric": "nan_metric", "op": "<=", "value": 1.0, "where": "all",
             "label": "NaN metric"},
            {"metric": "cd_error_pct", "op": "<=", "value": 3.0, "where": "all",
             "label": "Cd error"},
        ],
        "runs": [{"label": "H/l0=30", "resolution": 30, "spacing": 0.01, "particles": 20000,
                  "steps": 3000, "wall_s": 600.0, "threads": 2, "particle_steps_per_s": 1e8,
                  "discharge_coeff": 0.4712, "nan_metric": float("nan"), "cd_error_pct": 1.9}],
        "plots": [{"id": "bars", "kind": "bar", "title": "Cd by head", "categories": ["H1", "H2"],
                   "values": [0.47, 0.49], "ylabel": "Cd [-]"}],
        "pareto": {"error_metric": "cd_error_pct", "cost_metric": "wall_s"},
    }
    (res / "dam_break.json").write_text(json.dumps(dam), encoding="utf-8")
    (res / "ogee.json").write_text(json.dumps(ogee), encoding="utf-8")
    (res / "future.json").write_text(json.dumps({"schema": 2, "rung": "x"}), encoding="utf-8")
    return res


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    res = _write_results(root)
    t0 = time.perf_counter()
    paths = build_report(res, root / "reports",
                         current_hashes={"dam_break": GOOD_HASH, "ogee": "c" * 64},
                         machine_note="CI runner")
    elapsed = time.perf_counter() - t0
    return paths, paths.markdown.read_text(encoding="utf-8"), elapsed, res


def _section(md: str, heading: str) -> str:
    start = md.index(heading)
    nxt = md.find("\n## ", start + len(heading))
    return md[start:] if nxt < 0 else md[start:nxt]


def _table_rows(text: str) -> list[list[str]]:
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and not re.match(r"^\|[:\-| ]+\|$", line):
            rows.append([c.strip() for c in line.strip().strip("|").split(" | ")])
    return rows


# --------------------------------------------------------------------------- tests


def test_outputs_exist_and_are_fast(built):
    paths, md, elapsed, _ = built
    assert paths.markdown.name == "validation.md" and paths.markdown.is_file()
    assert paths.pdf is not None and paths.pdf.is_file()
    data = paths.pdf.read_bytes()
    assert data.startswith(b"%PDF") and data.rstrip().endswith(b"%%EOF")
    assert len(data) > 10_000
    assert elapsed < 20.0
    assert md.startswith("# wcmps validation report")


def test_every_linked_figure_exists(built):
    paths, md, _, _ = built
    links = re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", md)
    assert links, "no figures linked"
    for rel in links:
        assert (paths.markdown.parent / rel).is_file(), rel
    assert {p.name for p in paths.figures} == {Path(r).name for r in links}
    names = {Path(r).name for r in links}
    assert {"dam_break_front.png", "dam_break_snap_T1.png", "dam_break_pareto.png",
            "ogee_bars.png"} <= names
    for p in paths.figures:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary_statuses(built):
    _, md, _, _ = built
    summary = _section(md, "## Summary")
    rows = _table_rows(summary)
    header = rows[0]
    ti, ri, mi = header.index("Target"), header.index("Result"), header.index("Measured")
    got = {r[ti]: (r[ri], r[mi]) for r in rows[1:]}
    expected = {
        "front error vs Martin & Moyce": ("PASS", "0.031"),
        "residual height every run": ("MISS", "2.5"),       # worst run shown
        "mass drift coarse": ("PASS", "3.2e-7"),
        "metric nobody wrote": ("n/a", "–"),
        "discharge coefficient": ("MISS", "0.4712"),
        "NaN metric": ("n/a", "–"),
        "Cd error": ("PASS", "1.9"),
    }
    assert got == expected
    assert "Dam break (Martin & Moyce 1952)" in summary and "Ogee crest discharge" in summary
    assert "2 rung(s), 7 target(s): 3 PASS, 2 MISS, 2 n/a" in summary
    # where columns name the run actually used
    wi = header.index("Where")
    where = {r[ti]: r[wi] for r in rows[1:]}
    assert where["front error vs Martin & Moyce"] == "finest (a/l0=40)"
    assert where["residual height every run"] == "all (worst: a/l0=20)"
    assert where["mass drift coarse"] == "a/l0=20"


def test_numbers_match_json(built):
    _, md, _, res = built
    dam = json.loads((res / "dam_break.json").read_text())
    section = _section(md, "## 1. Dam break")
    runs = {r[0]: r for r in _table_rows(section.split("### Runs")[1].split("**Front")[0])}
    header = runs.pop("run")
    assert header[:7] == ["run", "resolution", "spacing [m]", "particles", "steps",
                          "wall time [s]", "particle-steps/s"]
    for run in dam["runs"]:
        row = dict(zip(header, runs[run["label"]]))
        assert row["particles"] == str(run["particles"])
        assert row["steps"] == str(run["steps"])
        assert float(row["wall time [s]"]) == pytest.approx(run["wall_s"])
        assert float(row["spacing [m]"]) == pytest.approx(run["spacing"], rel=1e-3)
        assert float(row["particle-steps/s"]) == pytest.approx(run["particle_steps_per_s"], rel=1e-3)
        for m in ("front_error_mm", "height_error_pct", "mass_drift"):
            assert float(row[m]) == pytest.approx(run[m], rel=1e-3)
    assert "threads" not in header           # same as provenance: not repeated
    assert "| 0.5 | 1.11 | 1.125 |" in section
    assert "digitised from Martin & Moyce (1952)" in section
    # the command rewrites this file where the report read it: the level and the folder
    assert "```sh\nwcmps validate dam_break --quick --results " in section
    assert "57.9 s (its runs only)" in section  # no recorded elapsed time: 12.3 + 45.6, said so


def test_total_wall_time_is_the_recorded_elapsed_time(tmp_path):
    """A rung whose provenance records the whole rung's time (runs, studies, plots) shows it,
    not the sum of its runs."""
    res = _write_results(tmp_path)
    dam = json.loads((res / "dam_break.json").read_text())
    dam["provenance"]["elapsed_s"] = 1234.0
    (res / "dam_break.json").write_text(json.dumps(dam))
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    section = _section(md, "## 1. Dam break")
    assert "total wall time 20.6 min" in section and "its runs only" not in section


def test_a_rung_with_cached_runs_shows_the_sum_of_its_runs(tmp_path):
    """When some runs came from the run cache the last invocation's time leaves them out:
    the total is the runs' own times."""
    res = _write_results(tmp_path)
    dam = json.loads((res / "dam_break.json").read_text())
    dam["provenance"].update({"elapsed_s": 1.5, "cached_runs": 2})
    (res / "dam_break.json").write_text(json.dumps(dam))
    total = sum(r["wall_s"] for r in dam["runs"])
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    section = _section(md, "## 1. Dam break")
    assert "its runs only" in section and "total wall time 1.5 s" not in section
    assert total > 1.5


def test_stale_marking(built):
    _, md, _, _ = built
    rows = _table_rows(_section(md, "## Summary"))
    si = rows[0].index("Stale")
    stale = {r[0]: r[si] for r in rows[1:] if r[0]}
    assert stale == {"Dam break (Martin & Moyce 1952) (`dam_break`)": "current",
                     "Ogee crest discharge (`ogee`)": "STALE"}
    ogee = _section(md, "## 2. Ogee crest discharge")
    assert "**STALE**" in ogee
    assert "**STALE**" not in _section(md, "## 1. Dam break")


def test_notes_and_appendix(built):
    _, md, _, res = built
    dam = _section(md, "## 1. Dam break")
    assert "missing_T2.npz" in dam and "not found" in dam       # missing npz noted
    ogee = _section(md, "## 2. Ogee crest discharge")
    assert "Pareto figure not drawn" in ogee and "fewer than 2 runs" in ogee
    app = _section(md, "## Appendix")
    assert "`future.json`" in app and "schema 2" in app
    # the closing command names the folders this report was built from (not the committed ones)
    assert f"Regenerate: `wcmps report --results {res} --out {res.parent / 'reports'}`" in app
    # each rung's command rewrites its file where the report read it (not results/<level>/)
    validation = pytest.importorskip("wcmps.validation")
    regenerate_command = validation.regenerate_command
    lvl = json.loads((res / "dam_break.json").read_text())["level"]
    assert regenerate_command("dam_break", lvl, res) in dam and "--results" in regenerate_command("dam_break", lvl, res)
    assert "CI runner" in md and "test box" in app and "abc123" in app


def test_no_hashes_means_no_stale_marking(tmp_path):
    res = _write_results(tmp_path)
    paths = build_report(res, tmp_path / "out", pdf=False)
    md = paths.markdown.read_text(encoding="utf-8")
    assert paths.pdf is None
    assert "STALE" not in md
    rows = _table_rows(_section(md, "## Summary"))
    hi = rows[0].index("Input hash")
    assert rows[1][hi] == "`" + GOOD_HASH[:10] + "…`"


def test_malformed_json_raises_naming_file(tmp_path):
    res = _write_results(tmp_path)
    text = (res / "ogee.json").read_text()
    (res / "ogee.json").write_text(text[: len(text) // 2])          # truncated write
    with pytest.raises(ReportError, match=r"ogee\.json.*malformed JSON"):
        build_report(res, tmp_path / "out", pdf=False)
    assert not (tmp_path / "out" / "validation.md").exists()        # nothing half-written
    assert issubclass(ReportError, ValueError)


def test_schema_violation_raises_naming_file(tmp_path):
    res = _write_results(tmp_path)
    d = json.loads((res / "dam_break.json").read_text())
    d["targets"][0]["op"] = "=<"
    (res / "dam_break.json").write_text(json.dumps(d))
    with pytest.raises(ReportError, match=r"dam_break\.json.*targets\[0\]\.op"):
        build_report(res, tmp_path / "out", pdf=False)


@pytest.mark.parametrize("edit, where", [
    (lambda d: d.update(complete=False, missing=3), r"'missing' must be a list"),
    (lambda d: d.update(complete="no"), r"'complete' must be true or false"),
    (lambda d: d["provenance"].update(threads=[1, 2]), r"provenance\.threads must be a number"),
    (lambda d: d["runs"][0].update(threads=[1, 2]), r"runs\[0\]\.threads must be a number"),
    (lambda d: d["targets"][0].update(op=[]), r"targets\[0\]\.op \[\] is not one of"),  # was: unhashable type
    (lambda d: d["targets"][0].update(op={}), r"targets\[0\]\.op \{\} is not one of"),
    # an audit: a text resolution made the finest run another one, with a PASS and no word
    (lambda d: d["runs"][0].update(resolution="80"), r"runs\[0\]\.resolution must be a number or null"),
    (lambda d: d["runs"][0].update(resolution=True), r"runs\[0\]\.resolution must be a number or null"),
    (lambda d: d.update(level="medium"), r"'level' must be one of quick, default, full"),
])
def test_fields_of_the_wrong_type_are_refused_before_any_figure(tmp_path, edit, where):
    """An audit: these crashed with a TypeError (rc 3) once the figures were already drawn,
    leaving the report folder half-updated."""
    res = _write_results(tmp_path)
    d = json.loads((res / "dam_break.json").read_text())
    d.setdefault("provenance", {})
    edit(d)
    (res / "dam_break.json").write_text(json.dumps(d))
    with pytest.raises(ReportError, match=r"dam_break\.json.*" + where):
        build_report(res, tmp_path / "out", pdf=False)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.png"))


def test_integers_beyond_the_float_range_are_read_not_crashed_on(tmp_path):
    """JSON allows an integer of any length: 10**400 raised OverflowError in float(), and one
    of more than 4300 digits a ValueError from json.loads that the loader did not catch."""
    assert rep.fmt_num(10**400) == "inf" and rep.fmt_num(-(10**400)) == "-inf"
    res = _write_results(tmp_path)
    d = json.loads((res / "dam_break.json").read_text())
    d["targets"][0]["value"] = 10**400
    (res / "dam_break.json").write_text(json.dumps(d))
    build_report(res, tmp_path / "out", pdf=False)  # reads the threshold as inf
    text = (res / "dam_break.json").read_text().replace(str(10**400), "1" * 5000)
    (res / "dam_break.json").write_text(text)
    with pytest.raises(ReportError, match=r"dam_break\.json: not readable as JSON"):
        build_report(res, tmp_path / "out2", pdf=False)


def test_missing_results_dir(tmp_path):
    with pytest.raises(ReportError, match="does not exist"):
        build_report(tmp_path / "nope", tmp_path / "out")


def test_number_format():
    f = rep.fmt_num
    assert [f(0.031), f(12.3), f(1234), f(5.1e6), f(3.2e-7), f(0.0), f(float("nan")),
            f(123456.7), f(2.0), f(True), f(None)] == \
        ["0.031", "12.3", "1234", "5.1e6", "3.2e-7", "0", "NaN", "1.235e5", "2", "yes", "–"]
    assert f(1.23456) == "1.235" and f(98765.4) == "98765" and f(-0.5) == "-0.5"
    assert f(9999.96) == "10000" and f(-9999.96) == "-10000"  # not "1e+04"


def test_stopped_runs_are_listed_with_the_solvers_message(tmp_path):
    res = _write_results(tmp_path)
    f = res / "ogee.json"
    d = json.loads(f.read_text(encoding="utf-8"))
    d["runs"][0]["stable"] = 0
    d["runs"][0]["message"] = "simulation diverged at step 7 (t = 0.5 s): particle left the domain box"
    f.write_text(json.dumps(d), encoding="utf-8")
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    assert "Runs that stopped before their end time" in md
    assert "particle left the domain box" in md
    # a results set without stopped runs has no such table
    md_ok = build_report(_write_results(tmp_path / "clean"), tmp_path / "out2", pdf=False).markdown.read_text(
        encoding="utf-8")
    assert "Runs that stopped" not in md_ok


def test_an_incomplete_study_is_marked(tmp_path):
    """A result written under a time budget (complete: false) says so in its section; a
    complete one does not."""
    res = _write_results(tmp_path)
    f = res / "ogee.json"
    d = json.loads(f.read_text(encoding="utf-8"))
    d.update({"complete": False, "points_run": 2, "points_total": 60, "missing": ["a", "b", "c"]})
    f.write_text(json.dumps(d), encoding="utf-8")
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    section = _section(md, "## 2. Ogee crest discharge")
    assert "**INCOMPLETE**: 2 of 60 runs" in section and "3 missing run(s)" in section
    assert "INCOMPLETE" not in _section(md, "## 1. Dam break")
    assert "; 1 INCOMPLETE rung(s)" in md.split("## Summary")[0]  # the headline says so too
    md = build_report(res, tmp_path / "out2", pdf=False, expected_rungs=["dam_break", "ogee", "hydrostatic"]
                      ).markdown.read_text(encoding="utf-8")
    assert "; 1 installed rung(s) without results (hydrostatic)" in md.split("## Summary")[0]


def test_pdf_column_widths_stay_positive_with_one_long_cell() -> None:
    # a narrow two-column data table with one long label: the table is not stretched over
    # the page, but never to less than its one-line widths (a column got a negative width)
    pytest.importorskip("reportlab")
    from wcmps.report._doc import Table
    from wcmps.report._pdf import FRAME_W, _fit

    t = Table(header=["scene", "Mpart-steps/s"],
              rows=[["default (laminar + bulk viscosity, no turbulence)", "9.91"],
                    ["laminar, artificial and bulk viscosity off (viscous pass and divergence skipped)", "17.38"]],
              numeric=[False, True])
    fit = _fit(t, FRAME_W)
    assert fit is not None
    _, widths = fit
    assert all(w > 0 for w in widths)
    assert sum(widths) <= FRAME_W + 1e-6


def test_studies_beside_the_report_are_listed_and_a_bad_one_does_not_stop_it(tmp_path):
    res = _write_results(tmp_path)
    out = tmp_path / "out"
    sdir = out / "studies"
    sdir.mkdir(parents=True)
    (sdir / "b_suction.json").write_text(json.dumps(
        {"description": "Bed pressure with suction walls.", "command": "python scripts/s.py --spacing 0.4",
         "cpu": "AMD EPYC", "records": [{"x": 1}, {"x": 2}, {"x": 3}]}))
    (sdir / "a_plain.json").write_text(json.dumps({"runs": [{"x": 1}]}))
    (sdir / "c_broken.json").write_text('{"runs": [')
    (sdir / "d_list.json").write_text("[1, 2]")
    paths = build_report(res, out, pdf=True)
    md = paths.markdown.read_text(encoding="utf-8")
    sec = _section(md, "# Studies outside the ladder")
    assert "[`b_suction.json`](studies/b_suction.json) (3 run(s), AMD EPYC): Bed pressure with suction walls." in sec
    assert "Made by `python scripts/s.py --spacing 0.4`." in sec
    assert "[`a_plain.json`](studies/a_plain.json) (1 run(s)): no description recorded" in sec
    assert sec.index("a_plain.json") < sec.index("b_suction.json")          # sorted by name
    rows = _table_rows(sec)
    assert ["`c_broken.json`", "not readable as JSON (JSONDecodeError)"] in rows
    assert ["`d_list.json`", "top level is a JSON list, not an object"] in rows
    assert md.index("# Studies outside the ladder") < md.index("## Appendix")
    assert paths.pdf is not None and paths.pdf.stat().st_size > 10_000


def test_no_studies_folder_means_no_studies_section(tmp_path):
    res = _write_results(tmp_path)
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    assert "Studies outside the ladder" not in md


def test_a_note_longer_than_a_page_still_gives_a_pdf(tmp_path):
    res = _write_results(tmp_path)
    note = " ".join(f"sentence {i} of a long machine note, with `code` and numbers 1.23 %." for i in range(300))
    paths = build_report(res, tmp_path / "out", pdf=True, machine_note=note)
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")
    md = paths.markdown.read_text(encoding="utf-8")
    assert "sentence 299 of a long machine note" in md


def test_results_carried_over_a_code_change_say_so_with_the_evidence(tmp_path):
    res = _write_results(tmp_path)
    dam = json.loads((res / "dam_break.json").read_text())
    dam["provenance"]["carried_over"] = [{
        "from_hash": OLD_HASH, "to_hash": GOOD_HASH, "from_revision": "1111111", "to_revision": "2222222",
        "cpu": "Test CPU, AVX2", "threads": 2, "date": "2026-12-22T16:00:00+00:00",
        "evidence": "quick level bitwise identical", "quick_digest": "d" * 64}]
    (res / "dam_break.json").write_text(json.dumps(dam))
    md = build_report(res, tmp_path / "out", pdf=False,
                      current_hashes={"dam_break": GOOD_HASH}).markdown.read_text(encoding="utf-8")
    rows = _table_rows(_section(md, "## Summary"))
    si = rows[0].index("Stale")
    assert rows[1][si] == "current (carried over)"
    section = _section(md, "## 1. Dam break")
    assert "inputs current (carried over a code change, see below)" in section
    assert ("Carried over without a rerun from git `1111111` to `2222222`" in section
            and "quick level bitwise identical, on Test CPU, AVX2 with 2 thread(s)" in section)
    # without the entry: plain "current", no carry line
    dam["provenance"].pop("carried_over")
    (res / "dam_break.json").write_text(json.dumps(dam))
    md = build_report(res, tmp_path / "out2", pdf=False,
                      current_hashes={"dam_break": GOOD_HASH}).markdown.read_text(encoding="utf-8")
    assert "carried over" not in md.lower()


def test_many_carries_are_one_line_in_the_section_and_a_table_in_the_appendix(tmp_path):
    res = _write_results(tmp_path)
    dam = json.loads((res / "dam_break.json").read_text())
    dam["provenance"]["carried_over"] = [{
        "from_hash": f"{k:x}" * 64, "to_hash": f"{k + 1:x}" * 64, "from_revision": f"{k}" * 7,
        "to_revision": f"{k + 1}" * 7, "cpu": "Test CPU, AVX2", "threads": 2,
        "date": f"2026-12-2{k}T16:00:00+00:00", "evidence": "quick level bitwise identical",
        "quick_digest": "d" * 64} for k in (1, 2, 3)]
    (res / "dam_break.json").write_text(json.dumps(dam))
    paths = build_report(res, tmp_path / "out", pdf=True, current_hashes={"dam_break": GOOD_HASH})
    md = paths.markdown.read_text(encoding="utf-8")
    section = _section(md, "## 1. Dam break")
    carry_lines = [ln for ln in section.splitlines() if "Carried over" in ln]
    assert len(carry_lines) == 1                        # one line, not one per carry
    assert "Carried over 3 code changes without a rerun" in section
    assert "The latest was carried from git `3333333` to `4444444`" in section
    assert "`1111111`" not in section                   # the older ones live in the appendix
    appendix = md.split("## Appendix: provenance")[1]
    rows = [r for r in _table_rows(appendix.split("**Carried over without a rerun**")[1])
            if r[0] == "`dam_break`"]
    assert [(r[2], r[3]) for r in rows] == [("`1111111`", "`2222222`"), ("`2222222`", "`3333333`"),
                                            ("`3333333`", "`4444444`")]
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")


def test_a_wide_runs_table_of_few_runs_is_turned_one_row_per_quantity(tmp_path):
    from wcmps.report import _doc

    res = _write_results(tmp_path)
    dam = json.loads((res / "dam_break.json").read_text())
    extra = {f"metric_{k:02d}": 0.5 + k for k in range(_doc.TRANSPOSE_MIN_COLUMNS)}
    for run in dam["runs"]:
        run.update(extra)
    (res / "dam_break.json").write_text(json.dumps(dam))
    paths = build_report(res, tmp_path / "out", pdf=True)
    md = paths.markdown.read_text(encoding="utf-8")
    rows = _table_rows(_section(md, "## 1. Dam break").split("### Runs")[1].split("**Front")[0])
    assert rows[0] == ["quantity", "a/l0=20", "a/l0=40"]
    by_name = {r[0]: r[1:] for r in rows[1:]}
    assert by_name["particles"] == ["1234", "4936"]
    assert by_name["front_error_mm"] == ["0.087", "0.031"]
    assert by_name["metric_03"] == ["3.5", "3.5"]
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")
    # many runs stay one row per run, however wide
    dam["runs"] = [dict(dam["runs"][0], label=f"r{k}") for k in range(_doc.TRANSPOSE_MAX_RUNS + 1)]
    (res / "dam_break.json").write_text(json.dumps(dam))
    md = build_report(res, tmp_path / "out2", pdf=False).markdown.read_text(encoding="utf-8")
    rows = _table_rows(_section(md, "## 1. Dam break").split("### Runs")[1].split("**Front")[0])
    assert rows[0][0] == "run" and len(rows) == _doc.TRANSPOSE_MAX_RUNS + 2


def test_nested_note_bullets_keep_their_level(tmp_path):
    res = _write_results(tmp_path)
    notes = "## Counts\n\n- **What counts.**\n  - twelve of them\n    continued\n  - one more\n- next top\n"
    paths = build_report(res, tmp_path / "out", pdf=True, notes=notes)
    sec = _section(paths.markdown.read_text(encoding="utf-8"), "## Notes on these results")
    assert "- **What counts.**\n  - twelve of them continued\n  - one more\n- next top" in sec
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")


def test_notes_file_becomes_a_section_after_the_summary(tmp_path):
    res = _write_results(tmp_path)
    notes = ("## Machines\n\nFirst paragraph, with `code` and **bold**.\nIts second line.\n\n"
             "- bullet one\n  continued here\n- bullet two\n\n## Changes\n\nLast paragraph.\n")
    paths = build_report(res, tmp_path / "out", pdf=True, notes=notes)
    md = paths.markdown.read_text(encoding="utf-8")
    assert paths.pdf is not None and paths.pdf.read_bytes().rstrip().endswith(b"%%EOF")
    i_sum, i_notes = md.index("## Summary"), md.index("## Notes on these results")
    assert i_sum < i_notes < md.index("## 1. Dam break")
    sec = _section(md, "## Notes on these results")
    assert "### Machines" in sec and "### Changes" in sec
    assert "First paragraph, with `code` and **bold**. Its second line." in sec
    assert "- bullet one continued here" in sec and "- bullet two" in sec
    assert "see *Notes on these results*" in md.split("## Summary")[0]  # the title page points there
    assert f"Regenerate: `wcmps report --results {res} --out {tmp_path / 'out'} --notes-file NOTES`" in md
    with_file = build_report(res, tmp_path / "out3", pdf=False, notes=notes, notes_file="reports/notes.md")
    assert (f"Regenerate: `wcmps report --results {res} --out {tmp_path / 'out3'} --notes-file reports/notes.md`"
            in with_file.markdown.read_text(encoding="utf-8"))
    # no notes: no section, no pointer
    md2 = build_report(res, tmp_path / "out2", pdf=False).markdown.read_text(encoding="utf-8")
    assert "Notes on these results" not in md2


def test_notes_headings_and_lists_are_found_inside_a_paragraph_too() -> None:
    """An audit: a '### sub' line became a heading that swallowed the text under it, and a
    '- ' line right after a paragraph's line was merged into the paragraph."""
    from wcmps.report._doc import Bullets, Heading, Para, notes_blocks

    blocks = notes_blocks("## Top\nA paragraph line.\n- b1\n  more of b1\n- b2\n### Sub\nText under it.\n")
    got = [(type(b).__name__, getattr(b, "text", None), getattr(b, "items", None),
            getattr(b, "level", None) if isinstance(b, Heading) else None) for b in blocks[1:]]
    assert got == [("Heading", "Top", None, 2), ("Para", "A paragraph line.", None, None),
                   ("Bullets", None, ["b1 more of b1", "b2"], None), ("Heading", "Sub", None, 3),
                   ("Para", "Text under it.", None, None)]
    assert isinstance(blocks[2], Para) and isinstance(blocks[3], Bullets)


def test_long_plot_titles_are_wrapped_short_ones_kept() -> None:
    from wcmps.report import _plots

    assert _plots.wrapped_title("Discharge coefficient") == "Discharge coefficient"
    assert _plots.wrapped_title(None) == "" and _plots.wrapped_title("") == ""
    long = "Approach reach: time-mean surface over the set head (inlet at -4 Hd; dotted: the head window)"
    lines = _plots.wrapped_title(long).split("\n")
    assert len(lines) == 2 and all(len(line) <= _plots.TITLE_WIDTH for line in lines)
    assert " ".join(lines) == long


def test_the_headline_names_what_it_did_not_count_or_check(tmp_path):
    res = _write_results(tmp_path)
    d = json.loads((res / "ogee.json").read_text())
    del d["targets"]  # a results file that lost its targets must not just drop out of the totals
    (res / "ogee.json").write_text(json.dumps(d))
    other = json.loads((res / "dam_break.json").read_text())
    other["rung"] = "foo_rung"  # a rung this wcmps does not have: no current hash to compare
    (res / "foo_rung.json").write_text(json.dumps(other))
    paths = build_report(res, tmp_path / "out", pdf=False, current_hashes={"dam_break": GOOD_HASH, "ogee": GOOD_HASH})
    head = paths.markdown.read_text(encoding="utf-8").split("## Summary")[0]
    assert "1 rung(s) without targets" in head
    assert "1 rung(s) not checked for staleness" in head
    assert "1 results file(s) skipped" in head  # future.json, another schema
    assert [name for name, _ in paths.skipped] == ["future.json"]


def test_the_command_says_which_results_files_it_skipped(tmp_path, capsys):
    """The report listed them under *Skipped files*, but `wcmps report` said nothing (exit 0)."""
    from wcmps.cli import main

    res = _write_results(tmp_path)
    assert main(["report", "--results", str(res), "--out", str(tmp_path / "out"), "--no-pdf"]) == 0
    err = capsys.readouterr().err
    assert f"wcmps: warning: skipped {res / 'future.json'}: schema" in err


@pytest.mark.parametrize("bad", [float("-inf"), float("inf")])
def test_a_non_finite_metric_is_na_never_pass(tmp_path, bad):
    res = _write_results(tmp_path)
    d = json.loads((res / "dam_break.json").read_text())
    d["runs"][1]["front_error_mm"] = bad  # the finest run; -inf <= 0.05 would read PASS
    d["runs"][0]["mass_drift"] = bad
    (res / "dam_break.json").write_text(json.dumps(d))
    loaded = rep.load_results(res)
    st = {t.metric: t.status for t in next(r for r in loaded.rungs if r.rung == "dam_break").targets}
    assert st["front_error_mm"] == "n/a" and st["mass_drift"] == "n/a"


def test_error_axes_are_labelled_relative_not_by_their_suffix():
    assert rep._axis_label("front_error_mm") == "front_error_mm (relative)"  # mm: Martin & Moyce
    assert rep._axis_label("wall_s") == "wall time [s]"
    assert rep._axis_label("depth_m") == "depth_m [m]"


def test_a_long_legend_goes_under_the_axes_and_the_colours_do_not_repeat(tmp_path, monkeypatch):
    """A 27-entry legend covered the Dahan Ghaleh jet's landing points, and past ten curves the
    default colour cycle gave two curves one colour."""
    from PIL import Image

    from wcmps.report import _plots

    def spec(n):
        return {"title": "t", "curves": [{"label": f"curve {i}", "x": [0, 1], "y": [i, i + 1]} for i in range(n)]}

    short, long = (_plots.render_line(spec(n), tmp_path / f"{n}.png")[0] for n in (3, 12))
    with Image.open(long) as a, Image.open(short) as b:
        assert a.size[1] > b.size[1]  # a band for the legend under the axes
    assert len(_plots._legend_labels(spec(12) | {"hlines": [{"y": 1, "label": "target"}]})) == 13
    assert _plots._palette(10) is None  # the default cycle's ten colours suffice
    assert len(set(_plots._palette(12)[:12])) == 12 and len(set(_plots._palette(27))) == 20
    import matplotlib.pyplot as plt

    captured = []
    real_plot = plt.Axes.plot

    def spy(self, *a, **kw):
        captured.append(kw)
        return real_plot(self, *a, **kw)

    monkeypatch.setattr(plt.Axes, "plot", spy)
    _plots.render_line(spec(27), tmp_path / "27.png")
    styles = [kw.get("linestyle") for kw in captured]
    assert styles[:20] == [None] * 20 and styles[20:] == [":"] * 7  # a curve sharing a colour is dotted


def test_particles_far_below_a_pixel_are_still_drawn_a_pixel_wide():
    """The 180 m spillway at 0.1 m spacing drew 0.4-pixel squares: scattered dots and no walls."""
    from wcmps.report import _plots

    side_px = _plots._marker_size(5.0, 180.0, 0.1) ** 0.5 * _plots.DPI / 72.0
    assert 1.0 <= side_px <= 1.5
    fine = _plots._marker_size(5.0, 0.6, 0.0018)  # the dam break's finest: about a spacing per marker, unchanged
    assert fine == pytest.approx((0.95 * 5.0 * 72.0 * 0.0018 / 0.6) ** 2)


def test_a_positive_series_set_by_a_few_peaks_is_drawn_on_a_log_axis(tmp_path):
    """The Dahan Ghaleh cavitation index (0.5 to 205, median 3.3) drew its 1.8 line and the
    bulk of the data squashed on the floor of a linear axis set by spikes under the nappe."""
    from wcmps.report import _plots

    x = list(range(100))
    spiky = [3.0] * 97 + [150.0, 200.0, 0.5]
    flat = [3.0 + 0.01 * i for i in range(100)]
    line = [{"y": 1.8, "label": "sigma = 1.8"}]
    note = _plots._auto_log_y({"hlines": line}, [np.asarray(spiky)])
    assert note is not None and "log y axis" in note and "0.5 to 200" in note
    assert _plots._auto_log_y({"hlines": line}, [np.asarray(flat)]) is None        # no peaks
    assert _plots._auto_log_y({}, [np.asarray([0.0] + spiky)]) is None             # a zero: not positive
    assert _plots._auto_log_y({"hlines": [{"y": -1.0}]}, [np.asarray(spiky)]) is None
    assert _plots._auto_log_y({"ylim": [0, 5]}, [np.asarray(spiky)]) is None       # the rung chose its axis
    assert _plots._auto_log_y({"logy": True}, [np.asarray(spiky)]) is None         # already log
    path, shown = _plots.render_line({"title": "sigma", "curves": [{"label": "run", "x": x, "y": spiky}],
                                      "hlines": line}, tmp_path / "s.png")
    assert path is not None and path.exists() and "log y axis" in shown
    _, plain = _plots.render_line({"title": "flat", "curves": [{"label": "run", "x": x, "y": flat}]},
                                  tmp_path / "f.png")
    assert "log" not in plain


@pytest.mark.parametrize("label, case", [
    ("He/Hd=1 Hd/l0=10", "He/Hd=1"), ("Q=600 dx=0.3 1:100", "Q=600 1:100"), ("a/l0=20", ""),
    ("h/L=0.10", "h/L=0.10"), ("supercritical 2% slope", "supercritical 2% slope"),
    ("N=80k re/l0=2.1 2 threads", "2 threads"),
])
def test_pareto_series_are_cases_without_their_resolution(label: str, case: str) -> None:
    """The run-time/error plot joined every run by cost, across heads and flow regimes;
    now only the runs of one case at several resolutions form a line."""
    from wcmps.report._plots import pareto_case

    assert pareto_case(label) == case


def test_a_pareto_of_a_cost_is_not_read_as_accuracy(tmp_path):
    res = _write_results(tmp_path)
    ogee = json.loads((res / "ogee.json").read_text())
    ogee["pareto"] = {"error_metric": "particle_steps_per_s", "cost_metric": "wall_s"}
    (res / "ogee.json").write_text(json.dumps(ogee))
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    ogee_part = _section(md, "## 2. Ogee")
    assert "a cost, not an error" in ogee_part and "more accurate" not in ogee_part
    assert "Lower is more accurate" in _section(md, "## 1. Dam break")


def test_the_margin_is_the_signed_distance_to_the_threshold() -> None:
    from wcmps.report._doc import target_margin
    from wcmps.report._load import TargetResult

    def t(op: str, value, measured, status: str = "PASS") -> TargetResult:
        return TargetResult("x", "m", op, value, "all", status, measured, "r")

    assert target_margin(t("<=", 0.03, 0.02614)) == "+13 %"       # 13 % of the threshold to spare
    assert target_margin(t(">=", 1e7, 9.78e6, "MISS")) == "-2.2 %"  # missed by 2.2 %
    assert target_margin(t(">=", 2.1, 2.107)) == "+0.3 %"
    assert target_margin(t("<", 0.25, 0.2497)) == "+0.1 %"
    assert target_margin(t("<", 0.25, 0.2499)) == "+0.04 %"
    assert target_margin(t("<=", 0.05, 0.1129, "MISS")) == "-126 %"
    for no in (t("==", 1, 1), t(">", 0.0, 0.46), t("<=", 0.05, None, "n/a"), t("<=", 0.05, float("nan"), "n/a")):
        assert target_margin(no) == ""


def test_a_rung_this_installation_lacks_gets_its_stored_command(tmp_path):
    """An audit: a results file of a rung not installed here was told to regenerate with
    `wcmps validate <rung>`, a command that cannot work; the stored command is shown."""
    res = _write_results(tmp_path)
    d = json.loads((res / "ogee.json").read_text())
    d.update(rung="not_a_rung_here", level="default", command="python make_not_a_rung.py --all")
    (res / "not_a_rung_here.json").write_text(json.dumps(d))
    md = build_report(res, tmp_path / "out", pdf=False).markdown.read_text(encoding="utf-8")
    block = md.split("`not_a_rung_here`", 2)[-1]
    assert "python make_not_a_rung.py --all" in block
    assert "wcmps validate not_a_rung_here" not in md


def test_a_figure_that_fails_to_write_leaves_no_part_file(tmp_path, monkeypatch):
    from PIL import Image

    def boom(self, fp, *a, **kw):
        Path(fp).write_bytes(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", boom)
    res = _write_results(tmp_path)
    build_report(res, tmp_path / "out", pdf=False)  # a figure that fails is reported in the text
    assert not list((tmp_path / "out").rglob("*.part"))


def test_the_report_levels_are_the_validation_levels() -> None:
    from wcmps.report._load import LEVELS
    from wcmps.validation import Level

    assert LEVELS == tuple(lv.value for lv in Level)


def test_a_run_without_a_finite_resolution_leaves_the_finest_unknown(tmp_path):
    """An audit: a run whose resolution was deleted or NaN counted as 0, so a coarser run
    became the 'finest' and its target read PASS."""
    from wcmps.report._load import finest_run

    runs = [{"label": "a", "resolution": 20}, {"label": "b", "resolution": 40}, {"label": "c"}]
    assert finest_run(runs) == (None, "run 'c' has no finite resolution: which run is the finest is not known")
    runs[2]["resolution"] = float("nan")
    assert finest_run(runs)[0] is None
    runs[2]["resolution"] = 80
    assert finest_run(runs)[0] is runs[2]
    assert finest_run([{"label": "a"}, {"label": "b"}]) == ({"label": "a"}, "no run has a resolution; first run used")


def test_a_sweep_folder_is_skipped_with_its_reason(tmp_path):
    """An audit: `wcmps report --results <a sweep folder>` failed on the first task file
    with "'rung' must be a non-empty string"."""
    res = _write_results(tmp_path)
    (res / "000_resolution=10.json").write_text(json.dumps({"format": "wcmps-sweep-task", "schema": 1,
                                                            "case": "hydrostatic", "status": "ok"}))
    paths = build_report(res, tmp_path / "out", pdf=False)
    assert ("000_resolution=10.json",
            "a task file of `wcmps sweep` (its table is sweep.csv), not a rung's results") in paths.skipped


def test_studies_come_from_the_folder_given(tmp_path):
    """An audit: with another --out the studies (read from OUT/studies) were left out without a
    word. --studies names the folder, and the regenerate command carries it."""
    res = _write_results(tmp_path)
    sdir = tmp_path / "st"
    sdir.mkdir()
    (sdir / "a_study.json").write_text(json.dumps({"description": "a what-if", "command": "python x.py",
                                                   "runs": [1, 2]}))
    md = build_report(res, tmp_path / "out", pdf=False, studies_dir=sdir).markdown.read_text(encoding="utf-8")
    assert "a_study.json" in md and f"--studies {sdir}" in md
    md = build_report(res, tmp_path / "out2", pdf=False).markdown.read_text(encoding="utf-8")
    assert "a_study.json" not in md

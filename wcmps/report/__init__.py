"""Validation report of wcmps: ``results/*.json`` -> ``reports/validation.{md,pdf}``.

The report is built from the results files alone (see ``docs/architecture.md``,
"Results files"); nothing is rerun and the compiled solver is not needed::

    from wcmps.report import build_report
    paths = build_report("results", "reports", current_hashes={"dam_break": "..."})

This package depends on NumPy, matplotlib and reportlab only (no other wcmps module).
"""
from __future__ import annotations

import datetime as _dt
import os
import re
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ._files import part_file
from ._load import (LoadedResults, ReportError, Rung, Study, TargetResult, as_float, fmt_num,
                    load_results, load_studies)

__all__ = ["build_report", "read_notes_file", "ReportPaths", "ReportError", "Rung", "Study", "TargetResult",
           "load_results", "load_studies", "fmt_num", "main"]


@dataclass(frozen=True)
class ReportPaths:
    """Where :func:`build_report` wrote its outputs."""

    markdown: Path
    pdf: Path | None
    figures: list[Path]
    skipped: tuple[tuple[str, str], ...] = ()  #: results files not read: (file name, reason)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "plot"


def _jobs(loaded: LoadedResults, fig_dir: Path) -> tuple[list[dict[str, Any]],
                                                           list[tuple[str, str, str, str]]]:
    """Figure jobs (picklable) and, for each, (rung, plot id or '' for pareto, title, name)."""
    from ._doc import target_hlines

    jobs: list[dict[str, Any]] = []
    index: list[tuple[str, str, str, str]] = []
    for r in loaded.rungs:
        used: set[str] = set()

        def name_for(pid: str) -> str:
            base = f"{r.rung}_{_safe(pid)}"
            name, k = base, 2
            while name in used:
                name, k = f"{base}_{k}", k + 1
            used.add(name)
            return name + ".png"

        for p in r.plots:
            name = name_for(p["id"])
            jobs.append({"kind": p.get("kind"), "spec": p, "out": str(fig_dir / name),
                         "results_dir": str(loaded.results_dir)})
            index.append((r.rung, p["id"], str(p.get("title") or p["id"]), name))
        if r.pareto:
            em, cm = r.pareto["error_metric"], r.pareto["cost_metric"]
            pts = [(str(run.get("label", f"run {i + 1}")), as_float(run.get(cm)),
                    as_float(run.get(em))) for i, run in enumerate(r.runs)]
            spec = {"title": f"{r.title}: run time against error",
                    "xlabel": _axis_label(cm), "ylabel": _axis_label(em),
                    "error_metric": em, "cost_metric": cm, "hlines": target_hlines(r, em)}
            name = name_for("pareto")
            jobs.append({"kind": "pareto", "spec": spec, "points": pts,
                         "out": str(fig_dir / name)})
            index.append((r.rung, "", spec["title"], name))
    return jobs, index


_UNITS = {"wall_s": "wall time [s]", "cpu_s": "CPU time [s]",
          "particle_steps": "particle-steps [-]", "particles": "particles [-]",
          "steps": "steps [-]"}


def _axis_label(metric: str) -> str:
    if metric in _UNITS:
        return _UNITS[metric]
    if "error" in metric:  # the rungs' errors are relative (front_error_mm: against Martin & Moyce)
        return f"{metric} (relative)"
    m = re.match(r"(.+)_(mm|m|s|pct|percent|pa|kpa|m3s|ms)$", metric, re.IGNORECASE)
    if m:
        unit = {"pct": "%", "percent": "%", "pa": "Pa", "kpa": "kPa", "m3s": "m³/s",
                "ms": "m/s"}.get(m.group(2).lower(), m.group(2))
        return f"{metric} [{unit}]"
    return metric


def _render_all(jobs: list[dict[str, Any]]) -> list[tuple[str | None, str]]:
    """Render the figure jobs: serially, or in ``WCMPS_REPORT_JOBS`` forked worker
    processes when that variable is set above 1 (POSIX, single-threaded parent)."""
    import multiprocessing as mp
    import threading

    from ._plots import render_job

    try:
        workers = int(os.environ.get("WCMPS_REPORT_JOBS", "1"))
    except ValueError:
        workers = 1
    workers = min(workers, len(jobs) // 2, 32)
    if workers >= 2 and "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        import concurrent.futures as cf

        try:
            with cf.ProcessPoolExecutor(max_workers=workers,
                                        mp_context=mp.get_context("fork")) as ex:
                return list(ex.map(render_job, jobs, chunksize=1))
        except (OSError, cf.process.BrokenProcessPool):  # no processes here: serial
            pass
    return [render_job(j) for j in jobs]


def read_notes_file(path: str | Path) -> str:
    """The text of a notes file for :func:`build_report` (``notes``); raises
    :class:`ReportError` naming the file when it cannot be read as UTF-8 text."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(f"the notes file {path} cannot be read: {exc}") from None


def regenerate_command(results_dir: str | Path, out_dir: str | Path, notes_file: str | Path | None = None,
                       has_notes: bool = False, studies_dir: str | Path | None = None) -> str:
    """The ``wcmps report`` command that rebuilds a report from these folders (a
    placeholder NOTES where notes were given without their file; ``--studies`` where the
    studies were read from another folder than ``out_dir/studies``)."""
    cmd = f"wcmps report --results {shlex.quote(str(results_dir))} --out {shlex.quote(str(out_dir))}"
    if studies_dir is not None:
        cmd += f" --studies {shlex.quote(str(studies_dir))}"
    if notes_file is not None:
        cmd += f" --notes-file {shlex.quote(str(notes_file))}"
    elif has_notes:
        cmd += " --notes-file NOTES"
    return cmd


def build_report(results_dir: str | Path = "results", out_dir: str | Path = "reports", *,
                 pdf: bool = True, current_hashes: Mapping[str, str] | None = None,
                 machine_note: str | None = None, notes: str | None = None,
                 notes_file: str | Path | None = None,
                 expected_rungs: Sequence[str] | None = None,
                 studies_dir: str | Path | None = None) -> ReportPaths:
    """Build ``out_dir/validation.md``, ``out_dir/validation.pdf`` and
    ``out_dir/figures/*.png`` from the schema-1 JSON files in ``results_dir``.

    ``current_hashes`` maps rung -> the input hash the current code would give;
    results whose ``provenance.input_hash`` differs are marked STALE.  The studies in
    ``studies_dir/*.json`` (default ``out_dir/studies``; see :class:`Study`) are listed in
    their own section; a missing default folder is no studies (the section is left out), a
    ``studies_dir`` given that is not a folder a :class:`ReportError`.
    ``machine_note`` is one line for the title page; ``notes`` (paragraphs separated by blank
    lines, ``- `` bullets, ``## `` sub-headings) becomes a *Notes on these results* section
    after the summary (``wcmps report --notes-file reports/notes.md``); ``notes_file``, the
    file they came from, only completes the report's closing *Regenerate* command;
    ``expected_rungs`` (the rungs installed) lets the headline name those with no results
    in ``results_dir``.  Raises
    :class:`ReportError` for a missing results directory or a malformed file.
    """
    from ._doc import FigureOutcome, build_blocks
    from ._markdown import render_markdown

    if studies_dir is not None and not Path(studies_dir).is_dir():  # before any figure is drawn
        raise ReportError(f"--studies {studies_dir} is not a folder of study files (*.json)")
    loaded = load_results(results_dir, current_hashes)
    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)

    jobs, index = _jobs(loaded, fig_dir)
    results = _render_all(jobs)
    figures: dict[str, list[FigureOutcome]] = {}
    pareto: dict[str, FigureOutcome | None] = {}
    produced: list[Path] = []
    for (rung, pid, title, name), (path, note) in zip(index, results):
        fo = FigureOutcome(pid, title, Path(path) if path else None, f"figures/{name}", note)
        if path:
            produced.append(Path(path))
        if pid == "":
            pareto[rung] = fo
        else:
            figures.setdefault(rung, []).append(fo)

    generated = _dt.datetime.now().astimezone()
    studies, studies_skipped = load_studies(out / "studies" if studies_dir is None else studies_dir)
    blocks = build_blocks(loaded, figures, pareto, hashes_given=current_hashes is not None,
                          machine_note=machine_note, generated=generated, studies=studies,
                          studies_skipped=studies_skipped, notes=notes, expected_rungs=expected_rungs,
                          regenerate=regenerate_command(results_dir, out_dir, notes_file if notes else None,
                                                        bool(notes and notes.strip()), studies_dir))
    md_path = out / "validation.md"
    with part_file(md_path) as tmp:
        tmp.write_text(render_markdown(blocks), encoding="utf-8")

    pdf_path: Path | None = None
    if pdf:
        from ._pdf import render_pdf

        pdf_path = render_pdf(blocks, out / "validation.pdf",
                              footer="wcmps validation report · generated "
                                     + generated.strftime("%Y-%m-%d %H:%M"))
    return ReportPaths(md_path, pdf_path, produced, tuple(loaded.skipped))


def main(argv: Sequence[str] | None = None) -> int:
    """``wcmps report`` / ``python -m wcmps.report``: build the report."""
    import argparse
    import json
    import sys

    ap = argparse.ArgumentParser(prog="wcmps report", description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results", help="results directory (default results)")
    ap.add_argument("--out", default="reports", help="output directory (default reports)")
    ap.add_argument("--no-pdf", action="store_true", help="write the Markdown report only")
    ap.add_argument("--hashes", help="JSON file mapping rung -> current input hash")
    ap.add_argument("--note", help="machine note for the title page")
    ap.add_argument("--notes-file", help="Markdown notes for a section after the summary")
    ap.add_argument("--studies", help="folder of study files (default OUT/studies)")
    a = ap.parse_args(argv)
    hashes = None
    if a.hashes:
        try:
            hashes = json.loads(Path(a.hashes).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            print(f"wcmps report: error: --hashes {a.hashes} cannot be read as JSON: {e}", file=sys.stderr)
            return 2
        if not isinstance(hashes, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                   for k, v in hashes.items()):
            print(f"wcmps report: error: --hashes {a.hashes} must hold a JSON object mapping rung -> input hash"
                  " (strings)", file=sys.stderr)
            return 2
    try:
        notes = read_notes_file(a.notes_file) if a.notes_file else None
        p = build_report(a.results, a.out, pdf=not a.no_pdf, current_hashes=hashes,
                         machine_note=a.note, notes=notes, notes_file=a.notes_file, studies_dir=a.studies)
    except ReportError as e:
        print(f"wcmps report: error: {e}", file=sys.stderr)
        return 2
    print(p.markdown)
    if p.pdf:
        print(p.pdf)
    return 0

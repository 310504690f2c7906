"""A small document model shared by the Markdown and PDF writers.

The content of the report is assembled once, as a list of blocks, and both
writers render the same blocks, so the two outputs cannot drift apart.
Text in blocks is simple inline Markdown (``**bold**``, ``*italic*``,
```code```, ``[text](url)``).
"""
from __future__ import annotations

import datetime as _dt
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ._load import OPS, LoadedResults, Rung, Study, TargetResult, fmt_duration, fmt_num

REGENERATE = "wcmps report --results results --out reports"

# ---------------------------------------------------------------------- blocks


@dataclass
class Heading:
    level: int           # 1 = section, 2 = subsection, 3 = minor
    text: str
    key: str = ""        # anchor / outline key


@dataclass
class Para:
    text: str
    style: str = "body"  # body | note | warning | meta


@dataclass
class Bullets:
    items: list[str]
    # nesting depth of each item (0 = top level); empty means every item at the top
    levels: list[int] = field(default_factory=list)

    def level(self, k: int) -> int:
        """The nesting depth of item ``k``."""
        return self.levels[k] if k < len(self.levels) else 0


@dataclass
class Code:
    text: str


@dataclass
class Table:
    header: list[str]
    rows: list[list[str]]
    title: str = ""
    note: str = ""
    # (column, first row, last row) ranges of body rows merged into one cell (PDF)
    spans: list[tuple[int, int, int]] = field(default_factory=list)
    # row index ranges that belong together (zebra shading by group)
    groups: list[tuple[int, int]] = field(default_factory=list)
    numeric: list[bool] = field(default_factory=list)   # right-align these columns
    repeat_cols: int = 1     # columns to repeat when a wide table is split (PDF)
    kind: str = "data"       # data | summary | kv


@dataclass
class Figure:
    path: Path           # absolute path of the PNG
    rel: str             # path relative to the report (figures/<name>.png)
    caption: str


@dataclass
class PageBreak:
    pass


@dataclass
class TitlePage:
    title: str
    subtitle: str
    meta: list[tuple[str, str]]
    verdict: str


Block = Heading | Para | Bullets | Code | Table | Figure | PageBreak | TitlePage


@dataclass
class FigureOutcome:
    """What happened to one requested figure."""

    plot_id: str
    title: str
    path: Path | None
    rel: str
    note: str


# ---------------------------------------------------------------------- helpers


def md_escape_cell(s: Any) -> str:
    """A table cell's text (any value a results file holds, as its str) with ``|`` escaped."""
    return str(s).replace("|", "\\|").replace("\n", " ")


def code(s: Any) -> str:
    s = str(s)
    return f"`{s}`" if "`" not in s else s


def short_hash(h: str | None, n: int = 12) -> str:
    if not h:
        return "–"
    return h[:n] + ("…" if len(h) > n else "")


def _uniq(values) -> list[str]:
    out: list[str] = []
    for v in values:
        if v is None or v == "":
            continue
        s = str(v)
        if s not in out:
            out.append(s)
    return out


def target_where(t: TargetResult) -> str:
    if t.where == "finest":
        return f"finest ({t.run_label})" if t.run_label else "finest"
    if t.where == "all":
        return f"all (worst: {t.run_label})" if t.run_label else "all"
    return t.where


def target_requirement(t: TargetResult) -> str:
    return f"{code(t.metric)} {OPS.get(t.op, t.op)} {fmt_num(t.value)}"


RUN_HEADERS = {
    "label": "run",
    "resolution": "resolution",
    "spacing": "spacing [m]",
    "particles": "particles",
    "steps": "steps",
    "wall_s": "wall time [s]",
    "particle_steps_per_s": "particle-steps/s",
    "threads": "threads",
}


def _cell(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, float, bool)) or v is None:
        return fmt_num(v)
    if isinstance(v, (list, tuple)):
        return ", ".join(_cell(x) for x in v)
    return str(v)


def _is_numeric_col(values: list[Any]) -> bool:
    vals = [v for v in values if v is not None]
    return bool(vals) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                              for v in vals)


# ---------------------------------------------------------------------- builder


def notes_blocks(notes: str) -> list[Block]:
    """The report's *Notes on these results* section from Markdown-like text: paragraphs
    separated by blank lines; lines that start with ``- `` are a bullet list (a line
    indented by two or more spaces before its ``- `` is an item nested under the item above
    it, one level per two spaces; a line that does not start with ``- `` continues the item
    before it), also right after a paragraph's last line; a line ``## Title`` is a
    sub-heading and ``### Title`` one level below it, wherever it stands."""
    out: list[Block] = [Heading(1, "Notes on these results", "notes")]

    def flush(para: list[str], items: list[str], levels: list[int]) -> None:
        if para:
            out.append(Para(" ".join(para)))
        if items:
            out.append(Bullets(list(items), list(levels) if any(levels) else []))
        para.clear()
        items.clear()
        levels.clear()

    for chunk in re.split(r"\n\s*\n", notes.strip()):
        para: list[str] = []
        items: list[str] = []
        levels: list[int] = []
        for ln in (ln.rstrip() for ln in chunk.strip("\n").splitlines() if ln.strip()):
            text = ln.strip()
            heading = re.match(r"(#{2,3}) (.*)", text)
            if heading:
                flush(para, items, levels)
                out.append(Heading(len(heading.group(1)), heading.group(2).strip(), f"notes-{len(out)}"))
            elif text.startswith("- "):
                if para:  # a list right after a paragraph's line: the paragraph ends there
                    flush(para, [], [])
                depth = (len(ln) - len(ln.lstrip(" "))) // 2
                depth = min(depth, levels[-1] + 1 if levels else 0)  # one level below the item above at most
                items.append(text[2:].strip())
                levels.append(depth)
            elif items:
                items[-1] += " " + text
            else:
                para.append(text)
        flush(para, items, levels)
    return out


def build_blocks(loaded: LoadedResults, figures: Mapping[str, list[FigureOutcome]],
                 pareto: Mapping[str, FigureOutcome | None], *,
                 hashes_given: bool, machine_note: str | None,
                 generated: _dt.datetime, studies: Sequence[Study] = (),
                 studies_skipped: Sequence[tuple[str, str]] = (),
                 notes: str | None = None, regenerate: str | None = None,
                 expected_rungs: Sequence[str] | None = None) -> list[Block]:
    rungs = loaded.rungs
    blocks: list[Block] = []
    has_notes = bool(notes and notes.strip())
    provs = [r.provenance for r in rungs]
    versions = _uniq(p.get("wcmps_version") for p in provs)
    revisions = _uniq(p.get("git_revision") for p in provs)
    machines = _uniq(p.get("machine") for p in provs)
    cpus = _uniq(p.get("cpu") for p in provs)
    threads = _uniq(p.get("threads") for p in provs)
    pythons = _uniq(p.get("python") for p in provs)
    stamps = sorted(_uniq(p.get("timestamp") for p in provs))

    all_t = [t for r in rungs for t in r.targets]
    n_pass = sum(t.status == "PASS" for t in all_t)
    n_miss = sum(t.status == "MISS" for t in all_t)
    n_na = sum(t.status == "n/a" for t in all_t)
    n_stale = sum(bool(r.stale) for r in rungs)
    verdict = (f"{len(rungs)} rung(s), {len(all_t)} target(s): {n_pass} PASS, "
               f"{n_miss} MISS, {n_na} n/a")
    if hashes_given:
        verdict += f"; {n_stale} stale rung(s)"
        n_unchecked = sum(r.stale is None for r in rungs)
        if n_unchecked:  # a rung this wcmps does not have, or one whose inputs it could not hash
            verdict += f"; {n_unchecked} rung(s) not checked for staleness"
    n_incomplete = sum(r.data.get("complete") is False for r in rungs)
    if n_incomplete:  # a study stopped by its time budget: its targets read only the runs it has
        verdict += f"; {n_incomplete} INCOMPLETE rung(s)"
    n_bare = sum(not r.targets for r in rungs)
    if n_bare:
        verdict += f"; {n_bare} rung(s) without targets"
    if loaded.skipped:
        verdict += f"; {len(loaded.skipped)} results file(s) skipped (see *Skipped files*)"
    missing = [n for n in (expected_rungs or ()) if n not in {r.rung for r in rungs}]
    if missing:  # a partial results folder: say what it does not hold
        verdict += f"; {len(missing)} installed rung(s) without results ({', '.join(missing)})"

    meta = [
        ("Generated", generated.strftime("%Y-%m-%d %H:%M %Z").strip()),
        ("wcmps version", ", ".join(versions) or "unknown"),
        ("Git revision", ", ".join(revisions) or "unknown"),
        ("Machine", "; ".join(machines) or "unknown"),
        ("CPU", "; ".join(cpus) or "not recorded (results from before 2026-12-16)"),
        ("Threads", ", ".join(threads) or "unknown"),
    ]
    if stamps:
        meta.append(("Results produced", stamps[0] if len(stamps) == 1
                     else f"{stamps[0]} to {stamps[-1]}"))
    meta.append(("Results directory", str(loaded.results_dir)))
    if machine_note:
        meta.append(("Note", machine_note))
    if has_notes:
        meta.append(("Notes", "how and where these results were made, and what changed between "
                              "runs: see *Notes on these results* after the summary"))
    blocks.append(TitlePage("wcmps validation report",
                            "Weakly-compressible MPS solver for free-surface hydraulics",
                            meta, verdict))

    # ------------------------------------------------------------ summary
    blocks.append(Heading(1, "Summary", "summary"))
    if not rungs:
        blocks.append(Para("No schema-1 results files were found; nothing to report.", "warning"))
    else:
        blocks.append(Para(
            f"**{verdict}.** Each target is checked on the run named in *where*: "
            "*finest* is the run with the largest resolution, *all* requires every run "
            "to pass (the worst run is shown), otherwise the run with that label. "
            "A target whose metric is missing or NaN is *n/a*, never PASS. *Margin* is the "
            "distance of the measured value from its threshold, relative to the threshold, "
            "positive on the passing side (a PASS by a small margin is not a margin a rerun on "
            "another machine keeps; empty for an equality or a threshold of 0)."
            + (" A rung is **STALE** when its results were produced from inputs whose "
               "hash differs from what the current code gives; rerun its command."
               if hashes_given else
               " No current input hashes were given, so staleness was not checked; "
               "the input hash of each result is shown.")))
        blocks.append(summary_table(rungs, hashes_given))
    if has_notes:
        blocks.extend(notes_blocks(notes or ""))

    # ------------------------------------------------------------ rungs
    for i, r in enumerate(rungs, 1):
        blocks.append(PageBreak())
        blocks.extend(rung_blocks(i, r, figures.get(r.rung, []), pareto.get(r.rung),
                                  hashes_given))

    # ------------------------------------------------------------ studies
    if studies or studies_skipped:
        blocks.append(PageBreak())
        blocks.extend(study_blocks(studies, studies_skipped))

    # ------------------------------------------------------------ appendix
    blocks.append(PageBreak())
    blocks.append(Heading(1, "Appendix: provenance", "appendix"))
    kv = [["Machine(s)", "; ".join(machines) or "unknown"],
          ["Threads", ", ".join(threads) or "unknown"],
          ["wcmps version(s)", ", ".join(versions) or "unknown"],
          ["Git revision(s)", ", ".join(revisions) or "unknown"],
          ["Python", ", ".join(pythons) or "unknown"],
          ["Report generated", generated.isoformat(timespec="seconds")]]
    if machine_note:
        kv.append(["Note", machine_note])
    blocks.append(Table(["Item", "Value"], kv, kind="kv"))
    if rungs:
        rows = []
        for r in rungs:
            p = r.provenance
            row = [code(r.rung), code(r.path.name), _cell(p.get("timestamp") or "–"),
                   _cell(p.get("wcmps_version") or "–"), _cell(p.get("git_revision") or "–"),
                   _cell(p.get("threads") if p.get("threads") is not None else "–"),
                   code(short_hash(r.input_hash, 16)) if r.input_hash else "–"]
            if hashes_given:
                row.append(code(short_hash(r.current_hash, 16)) if r.current_hash
                           else "not given")
            rows.append(row)
        header = ["Rung", "File", "Timestamp", "Version", "Revision", "Threads", "Input hash"]
        if hashes_given:
            header.append("Current hash")
        blocks.append(Table(header, rows, title="Results files", repeat_cols=1))
        carried = carried_over_table(rungs)
        if carried is not None:
            blocks.append(carried)
    blocks.append(Heading(2, "Skipped files", "skipped"))
    if loaded.skipped:
        blocks.append(Table(["File", "Reason"],
                            [[code(f), why] for f, why in loaded.skipped], kind="kv"))
    else:
        blocks.append(Para("None: every `*.json` file in the results directory was read.",
                           "note"))
    # with the notes this report was built with (their file, by convention reports/notes.md)
    regen = regenerate or (REGENERATE + (" --notes-file reports/notes.md" if has_notes else ""))
    blocks.append(Para(f"Regenerate: `{regen}`"))
    return blocks


def study_blocks(studies: Sequence[Study], skipped: Sequence[tuple[str, str]]) -> list[Block]:
    """The studies kept beside the report: what each is, how many runs, how to remake it."""
    out: list[Block] = [Heading(1, "Studies outside the ladder", "studies"), Para(
        "Evidence made by the scripts in `scripts/` and kept in `studies/` beside this report; "
        "the rung READMEs and the note cite their numbers. They have no targets and are not "
        "checked for staleness: each records what it ran.")]
    items = []
    for st in studies:
        head = f"[`{st.path.name}`](studies/{st.path.name})"
        facts = [f"{st.runs} run(s)" if st.runs is not None else None, st.cpu]
        facts_s = ", ".join(f for f in facts if f)
        desc = st.description or "no description recorded (see the script that wrote it)"
        line = f"{head}{f' ({facts_s})' if facts_s else ''}: {desc}"
        if st.command:
            line += f" Made by `{st.command}`."
        items.append(line)
    if items:
        out.append(Bullets(items))
    if skipped:
        out.append(Table(["File", "Reason"], [[code(f), why] for f, why in skipped], kind="kv",
                         title="Unreadable study files"))
    return out


def target_margin(t: TargetResult) -> str:
    """How far the measured value sits from its threshold, relative to it, signed so that
    a positive margin is on the passing side (``+13 %``: 13 % of the threshold to spare;
    ``-2.2 %``: missed by 2.2 %). Empty for an equality target, a threshold of 0 or no
    measurement (no relative distance to state)."""
    v, m = t.value, t.measured
    if (t.op not in ("<=", "<", ">=", ">") or m is None or isinstance(v, bool)
            or not isinstance(v, (int, float)) or v == 0 or not math.isfinite(m)):
        return ""
    rel = (v - m) / abs(v) if t.op in ("<=", "<") else (m - v) / abs(v)
    pct = 100.0 * rel
    if abs(pct) >= 9.95:
        return f"{pct:+.0f} %"
    return f"{pct:+.1f} %" if abs(pct) >= 0.095 else f"{pct:+.2f} %"


def summary_table(rungs: list[Rung], hashes_given: bool) -> Table:
    header = ["Rung", "Level", "Target", "Requirement", "Where", "Measured", "Result", "Margin",
              "Wall time", "Stale" if hashes_given else "Input hash"]
    rows: list[list[str]] = []
    spans: list[tuple[int, int, int]] = []
    groups: list[tuple[int, int]] = []
    for r in rungs:
        first = len(rows)
        if hashes_given:
            inputs = "STALE" if r.stale else ("current" if r.stale is False else "not checked")
            if r.stale is False and r.carried_over:
                inputs += " (carried over)"
        else:
            inputs = code(short_hash(r.input_hash, 10)) if r.input_hash else "–"
        rung_cell = f"{r.title} ({code(r.rung)})"
        common = [rung_cell, r.level or "–"]
        tail = [fmt_duration(r.wall_total), inputs]
        if not r.targets:
            rows.append(common + ["no targets", "–", "–", "–", "–", ""] + tail)
        for j, t in enumerate(r.targets):
            mid = [t.label, target_requirement(t), target_where(t),
                   fmt_num(t.measured) if t.measured is not None else "–", t.status, target_margin(t)]
            if j == 0:
                rows.append(common + mid + tail)
            else:
                rows.append(["", ""] + mid + ["", ""])
        last = len(rows) - 1
        groups.append((first, last))
        if last > first:
            for col in (0, 1, 8, 9):
                spans.append((col, first, last))
    return Table(header, rows, spans=spans, groups=groups, kind="summary",
                 numeric=[False, False, False, False, False, True, False, True, True, False])


def rung_blocks(i: int, r: Rung, figs: list[FigureOutcome], par: FigureOutcome | None,
                hashes_given: bool) -> list[Block]:
    b: list[Block] = [Heading(1, f"{i}. {r.title}", f"rung-{r.rung}")]
    if r.stale:
        b.append(Para(f"**STALE**: these results were produced from inputs with hash "
                      f"{code(short_hash(r.input_hash, 16))}, but the current code gives "
                      f"{code(short_hash(r.current_hash, 16))}. Rerun the command below "
                      "before relying on them.", "warning"))
    if r.data.get("complete") is False:
        missing = r.data.get("missing") or []
        b.append(Para(f"**INCOMPLETE**: {r.data.get('points_run', '?')} of {r.data.get('points_total', '?')} runs "
                      "have been made (a time budget stopped the study); the command below goes on with the "
                      f"{len(missing) or 'missing'} missing run(s) and keeps the finished ones.", "warning"))
    nt = len(r.targets)
    npass = sum(t.status == "PASS" for t in r.targets)
    line = (f"Rung {code(r.rung)} · level **{r.level or '–'}** · "
            + (f"targets met: **{npass}/{nt}** ({r.verdict})" if nt else "no targets")
            + f" · total wall time {fmt_duration(r.wall_total)}"
            + ("" if not r.runs_summed or r.wall_total is None else " (its runs only)"))
    if hashes_given:
        line += " · inputs " + ("**STALE**" if r.stale else
                                "current" if r.stale is False else "not checked")
        if r.stale is False and r.carried_over:
            line += " (carried over a code change, see below)"
    b.append(Para(line, "meta"))
    for para in re.split(r"\n\s*\n", r.description.strip()):
        if para.strip():
            lines = [ln.strip() for ln in para.strip().splitlines()]
            if all(ln.startswith(("- ", "* ")) for ln in lines):
                b.append(Bullets([ln[2:].strip() for ln in lines]))
            else:
                b.append(Para(" ".join(lines)))
    cmd = regenerate_command_for(r)
    if cmd:
        b.append(Para("Regenerate these results with:"))
        b.append(Code(cmd))
    b.append(Para("Provenance: " + provenance_line(r), "note"))
    if r.carried_over:
        b.append(Para(carried_over_summary(r), "note"))

    # targets
    if r.targets:
        b.append(Heading(2, "Targets", f"{r.rung}-targets"))
        rows = [[t.label, target_requirement(t), target_where(t),
                 fmt_num(t.measured) if t.measured is not None else "–", t.status, target_margin(t),
                 t.note if t.status == "n/a" or t.note.startswith("no run has") else ""]
                for t in r.targets]
        header = ["Target", "Requirement", "Where", "Measured", "Result", "Margin", "Note"]
        numeric = [False, False, False, True, False, True, False]
        if not any(row[-1] for row in rows):
            header, numeric, rows = header[:-1], numeric[:-1], [row[:-1] for row in rows]
        b.append(Table(header, rows, numeric=numeric))

    # runs
    b.append(Heading(2, "Runs", f"{r.rung}-runs"))
    if r.runs:
        b.append(runs_table(r))
        stopped = [[_cell(run.get("label")), msg] for run in r.runs
                   if not run.get("stable", 1) and (msg := str(run.get("message") or "").strip())]
        if stopped:
            b.append(Table(["run", "why it stopped (the solver's message)"], stopped,
                           title="Runs that stopped before their end time",
                           note="their measurements are n/a (never a made-up number); targets over all runs "
                                "read MISS"))
    else:
        b.append(Para("This rung has no runs.", "note"))

    # extra tables
    for tb in r.tables:
        cols = [str(c) for c in tb["columns"]]
        rows = [[_cell(v) for v in row] for row in tb["rows"]]
        numeric = [_is_numeric_col([row[k] for row in tb["rows"]]) for k in range(len(cols))]
        b.append(Table(cols, rows, title=str(tb.get("title") or ""),
                       note=str(tb.get("note") or ""), numeric=numeric))

    # plots
    if figs:
        b.append(Heading(2, "Figures", f"{r.rung}-figures"))
    for k, f in enumerate(figs, 1):
        cap = f"Figure {i}.{k}: {f.title or f.plot_id}"
        if f.path is not None:
            b.append(Figure(f.path, f.rel, cap + (f" ({f.note})" if f.note else "")))
        else:
            b.append(Para(f"{cap}: {f.note}.", "warning"))

    # pareto
    if r.pareto:
        em, cm = r.pareto["error_metric"], r.pareto["cost_metric"]
        b.append(Heading(2, "Run time against error", f"{r.rung}-pareto"))
        reading = ("Lower is more accurate and left is cheaper; an error that grows with "
                   "resolution shows as a line rising to the right." if "error" in em.lower() else
                   f"Lower is better (a cost, not an error: {code(em)}) and left is cheaper.")
        b.append(Para(f"Each run ({len(r.runs)} in all) as a point of {code(em)} "
                      f"against {code(cm)}, log-log; a line joins the runs of one case at its "
                      f"resolutions (never different cases). {reading}", "body"))
        if par is not None and par.path is not None:
            cap = f"Figure {i}.{len(figs) + 1}: {em} against {cm}"
            b.append(Figure(par.path, par.rel, cap + (f" ({par.note})" if par.note else "")))
        else:
            note = par.note if par is not None else "no data"
            b.append(Para(f"Pareto figure not drawn: {note}.", "note"))
    return b


# A runs table wider than this many columns, with at most TRANSPOSE_MAX_RUNS runs, is
# printed turned: one row per quantity and one column per run (70 columns of 7 runs read
# as a wall; 70 rows of 7 columns read as a list).
TRANSPOSE_MIN_COLUMNS = 16
TRANSPOSE_MAX_RUNS = 10


def runs_table(r: Rung) -> Table:
    """Every run's recorded fields: one row per run, or, for a wide table of few runs, one
    row per field (``TRANSPOSE_MIN_COLUMNS``)."""
    cols = r.common_columns() + r.metric_columns()
    header = [RUN_HEADERS.get(c, c) for c in cols]
    if len(cols) > TRANSPOSE_MIN_COLUMNS and len(r.runs) <= TRANSPOSE_MAX_RUNS and cols[0] == "label":
        labels = [_cell(run.get("label")) for run in r.runs]
        rows = [[header[k]] + [_cell(run.get(c)) if c in run else "–" for run in r.runs]
                for k, c in enumerate(cols) if c != "label"]
        return Table(["quantity"] + labels, rows, numeric=[False] + [True] * len(labels),
                     repeat_cols=1,
                     note=f"one column per run ({len(labels)}) and one row per recorded quantity "
                          f"({len(rows)})")
    rows = [[_cell(run.get(c)) if c in run else "–" for c in cols] for run in r.runs]
    numeric = [c != "label" and _is_numeric_col([run.get(c) for run in r.runs]) for c in cols]
    return Table(header, rows, numeric=numeric, repeat_cols=1)


def regenerate_command_for(r: Rung) -> str:
    """The command that rewrites this results file where the report read it (its level, and
    ``--results`` unless the folder is the level's default); the stored command for a file
    of an unknown level or of a rung this installation does not have."""
    try:
        from ..validation import Level, regenerate_command
    except ImportError:  # the report loaded on its own (no compiled core): the stored command
        return r.command
    if r.level not in {lv.value for lv in Level}:
        return r.command
    try:  # a study gathered from committed run entries is regenerated without --force (keeps them)
        from ..validation import rung_module

        keep = bool(getattr(rung_module(r.rung), "CACHE_PORTABLE", False))
    except Exception:  # noqa: BLE001 - a rung not installed here: `wcmps validate` cannot make it
        return r.command
    return regenerate_command(r.rung, r.level, r.path.parent, force=not keep)


def provenance_line(r: Rung) -> str:
    p = r.provenance
    parts = []
    if p.get("wcmps_version"):
        parts.append(f"wcmps {p['wcmps_version']}")
    if p.get("git_revision"):
        parts.append(f"git {code(p['git_revision'])}")
    if p.get("machine"):
        parts.append(str(p["machine"]))
    if p.get("cpu"):
        parts.append(str(p["cpu"]))
    if p.get("python"):
        parts.append(f"Python {p['python']}")
    if p.get("threads") is not None:
        parts.append(f"{p['threads']} thread(s)")
    if p.get("timestamp"):
        parts.append(str(p["timestamp"]))
    parts.append(f"input hash {code(short_hash(r.input_hash, 16))}" if r.input_hash
                 else "no input hash")
    return " · ".join(parts) if parts else "none recorded"


CARRY_EVIDENCE_NOTE = ("The evidence is the quick level only; `scripts/carry_over_equivalent.py` "
                       "says what that covers.")


_CARRY_KEYS = ("from_revision", "to_revision", "from_hash", "to_hash", "date", "evidence", "cpu", "threads")


def _carry_fields(c: dict[str, Any]) -> dict[str, str]:
    """A carry entry's fields as text, ``?`` where one is missing or empty."""
    return {k: str(c[k]) if c.get(k) not in (None, "") else "?" for k in _CARRY_KEYS}


def _carry_facts(c: dict[str, Any]) -> str:
    """'from git A to B (input hash X to Y, date): evidence, on CPU with T thread(s).'"""
    f = _carry_fields(c)
    return (f"from git {code(f['from_revision'])} to {code(f['to_revision'])} "
            f"(input hash {code(short_hash(f['from_hash'], 12))} to {code(short_hash(f['to_hash'], 12))}, "
            f"{f['date']}): {f['evidence']}, on {f['cpu']} with {f['threads']} thread(s).")


def carried_over_line(c: dict[str, Any]) -> str:
    """One code change a rung's results were carried over (not rerun), with its evidence."""
    return f"Carried over without a rerun {_carry_facts(c)} {CARRY_EVIDENCE_NOTE}"


def carried_over_summary(r: Rung) -> str:
    """The rung section's line on its carries: the latest in full; with more than one, how
    many there are and where the appendix lists them all."""
    carries = r.carried_over
    if len(carries) == 1:
        return carried_over_line(carries[0])
    return (f"Carried over {len(carries)} code changes without a rerun, all listed in the appendix "
            f"(*Carried over without a rerun*). The latest was carried {_carry_facts(carries[-1])} "
            + CARRY_EVIDENCE_NOTE)


def carried_over_table(rungs: Sequence[Rung]) -> Table | None:
    """Every carry of every rung, one row each, oldest first within a rung."""
    rows: list[list[str]] = []
    groups: list[tuple[int, int]] = []
    for r in rungs:
        if not r.carried_over:
            continue
        first = len(rows)
        for c in r.carried_over:
            f = _carry_fields(c)
            rows.append([code(r.rung), f["date"], code(f["from_revision"]), code(f["to_revision"]),
                         f"{code(short_hash(f['from_hash'], 12))} to {code(short_hash(f['to_hash'], 12))}",
                         f"{f['cpu']}, {f['threads']} thread(s)", f["evidence"]])
        groups.append((first, len(rows) - 1))
    if not rows:
        return None
    return Table(["Rung", "Date", "From git", "To git", "Input hash", "Checked on", "Evidence"], rows,
                 title="Carried over without a rerun",
                 note="Each row is a code change that changed a rung's input hash and was shown not to "
                      "change its results, so the stored results were kept. " + CARRY_EVIDENCE_NOTE,
                 groups=groups, repeat_cols=1)


def target_hlines(r: Rung, metric: str) -> list[dict[str, Any]]:
    """Horizontal lines for the Pareto figure: targets on its error metric."""
    out = []
    for t in r.targets:
        v = t.value
        if t.metric == metric and isinstance(v, (int, float)) and not isinstance(v, bool) \
                and math.isfinite(v) and v > 0 and t.op in ("<=", "<"):
            out.append({"y": float(v), "label": f"target {OPS[t.op]} {fmt_num(v)} ({t.where})"})
    return out

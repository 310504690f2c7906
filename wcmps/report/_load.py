"""Loading, validating and evaluating ``results/<rung>.json`` files.

This module depends only on the standard library and NumPy-free Python so that
the report can be built from results alone, without the compiled solver.
The schema is documented in ``docs/architecture.md`` ("Results files").
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

SCHEMA_VERSION = 1
#: The levels a results file may name (``wcmps.validation.Level``'s values; a test keeps them equal).
LEVELS = ("quick", "default", "full")

#: Operators a target may use, with their display symbol.
OPS: dict[str, str] = {"<=": "≤", "<": "<", ">=": "≥", ">": ">", "==": "=", "!=": "≠"}

#: Run fields that have a fixed place in the runs table (in this order).
COMMON_RUN_FIELDS = ("label", "resolution", "spacing", "particles", "steps",
                     "wall_s", "particle_steps_per_s")

PLOT_KINDS = ("line", "scatter", "bar")


class ReportError(ValueError):
    """The results cannot be turned into a report (missing directory, bad file)."""


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class TargetResult:
    """A target evaluated against the runs of its rung."""

    label: str
    metric: str
    op: str
    value: Any
    where: str
    status: str            # "PASS", "MISS" or "n/a"
    measured: float | None  # the value compared (worst one for where="all")
    run_label: str | None   # the run the measured value comes from
    note: str = ""          # why n/a, or which run was used

    @property
    def requirement(self) -> str:
        return f"{self.metric} {OPS.get(self.op, self.op)} {fmt_num(self.value)}"


@dataclass
class Rung:
    """One validated results file."""

    path: Path
    data: dict[str, Any]
    targets: list[TargetResult] = field(default_factory=list)
    stale: bool | None = None      # None: no current hash known
    current_hash: str | None = None

    # convenience accessors -------------------------------------------------
    @property
    def rung(self) -> str:
        return self.data["rung"]

    @property
    def title(self) -> str:
        return self.data.get("title") or self.rung

    @property
    def description(self) -> str:
        return self.data.get("description") or ""

    @property
    def level(self) -> str:
        return str(self.data.get("level") or "")

    @property
    def command(self) -> str:
        return self.data.get("command") or ""

    @property
    def provenance(self) -> dict[str, Any]:
        return self.data.get("provenance") or {}

    @property
    def runs(self) -> list[dict[str, Any]]:
        return self.data.get("runs") or []

    @property
    def tables(self) -> list[dict[str, Any]]:
        return self.data.get("tables") or []

    @property
    def plots(self) -> list[dict[str, Any]]:
        return self.data.get("plots") or []

    @property
    def pareto(self) -> dict[str, Any] | None:
        return self.data.get("pareto") or None

    @property
    def input_hash(self) -> str | None:
        h = self.provenance.get("input_hash")
        return str(h) if h not in (None, "") else None

    @property
    def carried_over(self) -> list[dict[str, Any]]:
        """The code changes these results were carried over without a rerun
        (``scripts/carry_over_equivalent.py``: the rung's quick level gave bitwise the same
        numbers before and after), oldest first; [] when none (or malformed)."""
        c = self.provenance.get("carried_over")
        return [e for e in c if isinstance(e, dict)] if isinstance(c, list) else []

    @property
    def elapsed(self) -> float | None:
        """The rung's whole wall time (runs, studies, plots) as ``validate`` measured it;
        None for results written before it was recorded."""
        v = as_float(self.provenance.get("elapsed_s"))
        return v if v is not None and math.isfinite(v) else None

    @property
    def runs_summed(self) -> bool:
        """Whether :attr:`wall_total` is the sum of the runs' own times: no whole-rung time
        recorded, or some runs were taken from the run cache (made by earlier invocations,
        so the last invocation's time does not include them)."""
        cached = as_float(self.provenance.get("cached_runs"))
        return self.elapsed is None or bool(cached and cached > 0)

    @property
    def wall_total(self) -> float | None:
        """The rung's whole wall time where recorded, else (or where runs came from the run
        cache) the sum of its runs' ``wall_s`` (then studies kept outside ``runs`` are not
        counted: see :attr:`elapsed`)."""
        if not self.runs_summed:
            return self.elapsed
        vals = [v for v in (as_float(r.get("wall_s")) for r in self.runs) if v is not None and math.isfinite(v)]
        return sum(vals) if vals else None

    @property
    def verdict(self) -> str:
        st = [t.status for t in self.targets]
        if not st:
            return "no targets"
        if "MISS" in st:
            return "MISS"
        if all(s == "PASS" for s in st):
            return "PASS"
        return "n/a"

    def metric_columns(self) -> list[str]:
        """Numeric scalar run keys other than the common ones, in first-seen order."""
        cols: list[str] = []
        for run in self.runs:
            for k, v in run.items():
                if k in COMMON_RUN_FIELDS or k in cols:
                    continue
                if is_number(v) or isinstance(v, bool):
                    cols.append(k)
        # per-run threads are only interesting when they differ from provenance
        if "threads" in cols:
            prov = self.provenance.get("threads")
            vals = {r.get("threads") for r in self.runs}
            if vals <= {prov} or (len(vals) == 1 and prov is None):
                cols.remove("threads")
        return cols

    def common_columns(self) -> list[str]:
        cols = ["label"]
        for k in COMMON_RUN_FIELDS[1:]:
            if any(k in r for r in self.runs):
                cols.append(k)
        return cols


@dataclass
class LoadedResults:
    rungs: list[Rung]
    skipped: list[tuple[str, str]]   # (file name, reason)
    results_dir: Path


@dataclass(frozen=True)
class Study:
    """A study kept beside the report (``<report folder>/studies/*.json``): evidence outside
    the ladder, made by a script, that a rung's README or the report's note cites. The report
    lists it; it has no targets."""

    path: Path
    description: str | None   # its own ``description``, when it records one
    command: str | None       # the command that made it, when recorded
    runs: int | None          # entries under ``runs`` or ``records``
    cpu: str | None


# ------------------------------------------------------------------ formatting


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _int_as_float(v: int) -> float:
    """An int as a float; one beyond the float range (JSON allows any length) as +-inf."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def as_float(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, int):
        return _int_as_float(v)
    if isinstance(v, float):
        return v
    return None


def _strip_mantissa(m: str) -> str:
    if "." in m:
        m = m.rstrip("0").rstrip(".")
    return m


def fmt_num(v: Any, sig: int = 4) -> str:
    """Format a value for a table: 4 significant digits, compact scientific
    notation (``5.1e6``, ``3.2e-5``) for very small or large magnitudes,
    integers in full."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        if abs(v) < 10**9:
            return str(v)
        v = _int_as_float(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v == 0.0:
            return "0"
        a = abs(v)
        if a < 1e-3 or a >= 1e5:
            m, e = f"{v:.{sig - 1}e}".split("e")
            return f"{_strip_mantissa(m)}e{int(e)}"
        if a >= 10**sig:          # 12345.6 -> "12346" rather than "1.235e4"
            return f"{v:.0f}"
        s = f"{v:.{sig}g}"
        if "e" in s:              # 9999.96 rounds up to "1e+04": the integer instead
            return f"{v:.0f}"
        return s
    return str(v)


def fmt_duration(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "–"
    if seconds < 60:
        return f"{fmt_num(float(seconds), 3)} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


# ------------------------------------------------------------------ validation


def _fail(path: Path, msg: str) -> ReportError:
    return ReportError(f"{path}: {msg}")


def _check_type(path: Path, where: str, v: Any, types: tuple[type, ...], what: str) -> None:
    if not isinstance(v, types) or (bool not in types and isinstance(v, bool) and int in types):
        raise _fail(path, f"{where} must be {what}, got {type(v).__name__} {v!r:.60}")


def _check_numlist(path: Path, where: str, v: Any) -> None:
    _check_type(path, where, v, (list,), "a list of numbers")
    for i, x in enumerate(v):
        if x is not None and not is_number(x):
            raise _fail(path, f"{where}[{i}] must be a number or null, got {x!r:.60}")


def _number_or_null(v: Any) -> bool:
    return v is None or is_number(v)


def validate(path: Path, d: dict[str, Any]) -> None:
    """Raise ReportError naming the file and the problem if ``d`` does not follow
    the schema-1 layout closely enough to report on it."""
    if not isinstance(d.get("rung"), str) or not d["rung"].strip():
        raise _fail(path, "'rung' must be a non-empty string")
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", d["rung"]):
        raise _fail(path, f"'rung' {d['rung']!r} may only contain letters, digits, '_', '-', '.'")
    for key in ("title", "description", "level", "command"):
        if key in d and d[key] is not None and not isinstance(d[key], str):
            raise _fail(path, f"'{key}' must be a string")
    if d.get("level") is not None and d["level"] not in LEVELS:
        raise _fail(path, f"'level' must be one of {', '.join(LEVELS)}, got {d['level']!r:.60}"
                          " (the level a rung's targets are read at)")
    if "provenance" in d and d["provenance"] is not None:
        _check_type(path, "'provenance'", d["provenance"], (dict,), "an object")
        if not _number_or_null(d["provenance"].get("threads")):
            raise _fail(path, "provenance.threads must be a number or null")
    if "complete" in d and not isinstance(d["complete"], bool):
        raise _fail(path, "'complete' must be true or false")
    if d.get("missing") is not None:
        _check_type(path, "'missing'", d["missing"], (list,), "a list")
    if "runs" not in d:
        raise _fail(path, "'runs' is missing")
    _check_type(path, "'runs'", d["runs"], (list,), "a list")
    for i, run in enumerate(d["runs"]):
        _check_type(path, f"runs[{i}]", run, (dict,), "an object")
        if "label" in run and not isinstance(run["label"], (str, int, float)):
            raise _fail(path, f"runs[{i}].label must be a string")
        if not _number_or_null(run.get("threads")):
            raise _fail(path, f"runs[{i}].threads must be a number or null")
        if not _number_or_null(run.get("resolution")):  # is_number: a bool is not one
            raise _fail(path, f"runs[{i}].resolution must be a number or null (the 'finest' run is the one with"
                              f" the largest), got {run.get('resolution')!r:.60}")
    for key in ("targets", "tables", "plots"):
        if d.get(key) is not None:
            _check_type(path, f"'{key}'", d[key], (list,), "a list")
    for i, t in enumerate(d.get("targets") or []):
        w = f"targets[{i}]"
        _check_type(path, w, t, (dict,), "an object")
        if not isinstance(t.get("metric"), str):
            raise _fail(path, f"{w}.metric must be a string")
        if not isinstance(t.get("op"), str) or t.get("op") not in OPS:
            raise _fail(path, f"{w}.op {t.get('op')!r} is not one of {', '.join(OPS)}")
        if "value" not in t or not (is_number(t["value"]) or isinstance(t["value"], bool)):
            raise _fail(path, f"{w}.value must be a number")
        if "where" in t and not isinstance(t["where"], str):
            raise _fail(path, f"{w}.where must be a string")
    for i, tb in enumerate(d.get("tables") or []):
        w = f"tables[{i}]"
        _check_type(path, w, tb, (dict,), "an object")
        cols = tb.get("columns")
        _check_type(path, f"{w}.columns", cols, (list,), "a list")
        _check_type(path, f"{w}.rows", tb.get("rows"), (list,), "a list")
        for j, row in enumerate(tb["rows"]):
            _check_type(path, f"{w}.rows[{j}]", row, (list,), "a list")
            if len(row) != len(cols):
                raise _fail(path, f"{w}.rows[{j}] has {len(row)} cells but there are "
                                  f"{len(cols)} columns")
    ids: set[str] = set()
    for i, p in enumerate(d.get("plots") or []):
        w = f"plots[{i}]"
        _check_type(path, w, p, (dict,), "an object")
        pid = p.get("id")
        if not isinstance(pid, str) or not pid:
            raise _fail(path, f"{w}.id must be a non-empty string")
        if pid in ids:
            raise _fail(path, f"{w}.id {pid!r} is used twice")
        ids.add(pid)
        kind = p.get("kind")
        if kind == "line":
            curves = p.get("curves", [])
            _check_type(path, f"{w}.curves", curves, (list,), "a list")
            for j, c in enumerate(curves):
                cw = f"{w}.curves[{j}]"
                _check_type(path, cw, c, (dict,), "an object")
                _check_numlist(path, f"{cw}.x", c.get("x"))
                _check_numlist(path, f"{cw}.y", c.get("y"))
                if len(c["x"]) != len(c["y"]):
                    raise _fail(path, f"{cw}: x has {len(c['x'])} points, y has {len(c['y'])}")
            for j, h in enumerate(p.get("hlines") or []):
                _check_type(path, f"{w}.hlines[{j}]", h, (dict,), "an object")
                if not is_number(h.get("y")):
                    raise _fail(path, f"{w}.hlines[{j}].y must be a number")
        elif kind == "scatter":
            if not isinstance(p.get("npz"), str):
                raise _fail(path, f"{w}.npz must be a path string")
        elif kind == "bar":
            cats = p.get("categories")
            _check_type(path, f"{w}.categories", cats, (list,), "a list")
            series = p.get("series")
            if series is None:
                _check_numlist(path, f"{w}.values", p.get("values"))
                series = [{"values": p["values"]}]
            _check_type(path, f"{w}.series", series, (list,), "a list")
            for j, s in enumerate(series):
                _check_type(path, f"{w}.series[{j}]", s, (dict,), "an object")
                _check_numlist(path, f"{w}.series[{j}].values", s.get("values"))
                if len(s["values"]) != len(cats):
                    raise _fail(path, f"{w}: {len(cats)} categories but "
                                      f"{len(s['values'])} values")
        # unknown kinds are reported in the text, not rejected (forward compatible)
    par = d.get("pareto")
    if par is not None:
        _check_type(path, "'pareto'", par, (dict,), "an object")
        for k in ("error_metric", "cost_metric"):
            if not isinstance(par.get(k), str):
                raise _fail(path, f"pareto.{k} must be a string")


# ------------------------------------------------------------------ targets


def _compare(x: float, op: str, v: float) -> bool:
    if op == "<=":
        return x <= v
    if op == "<":
        return x < v
    if op == ">=":
        return x >= v
    if op == ">":
        return x > v
    close = math.isclose(x, v, rel_tol=1e-9, abs_tol=1e-12)
    return close if op == "==" else not close


def finest_run(runs: list[dict[str, Any]]) -> tuple[dict[str, Any] | None, str]:
    """The run with the largest ``resolution`` (the first one on ties). Where some runs
    have a finite resolution and others do not (missing, null or NaN), which run is the
    finest is not known: None with a note (the target reads n/a), not the finest of the
    others. Without any resolution, the first run."""
    if not runs:
        return None, "no runs"
    got = [as_float(r.get("resolution")) for r in runs]
    res = [x if x is not None and math.isfinite(x) else math.nan for x in got]
    finite = [not math.isnan(x) for x in res]
    if not any(finite):
        return runs[0], ("no run has a resolution; first run used"
                         if all(r.get("resolution") is None for r in runs) else "")
    if not all(finite):
        lacking = runs[finite.index(False)]
        return None, (f"run {str(lacking.get('label', '?'))!r} has no finite resolution: which run is the finest"
                      " is not known")
    return runs[max(range(len(runs)), key=lambda k: res[k])], ""  # max: the first one on ties


def evaluate_target(t: Mapping[str, Any], runs: list[dict[str, Any]]) -> TargetResult:
    metric, op, value = t["metric"], t["op"], t["value"]
    where = t.get("where") or "finest"
    label = t.get("label") or metric
    v = as_float(value)
    if v is not None and math.isinf(v) and isinstance(value, int):
        value = v  # an integer beyond the float range: carried on as the inf it reads as

    def na(note: str, measured: float | None = None, run_label: str | None = None):
        return TargetResult(label, metric, op, value, where, "n/a", measured, run_label, note)

    if v is None or not math.isfinite(v):
        return na("target value is not a finite number")
    labelled = [r for r in runs if str(r.get("label")) == where] if where not in ("all", "finest") else []
    if where == "all" or len(labelled) > 1:  # several runs with one label: the worst of them, as for all
        pool_runs = runs if where == "all" else labelled
        if not pool_runs:
            return na("no runs")
        vals: list[tuple[float, dict[str, Any]]] = []
        missing: list[str] = []
        for r in pool_runs:
            x = as_float(r.get(metric))
            if x is None or not math.isfinite(x):
                missing.append(str(r.get("label", "?")))
            else:
                vals.append((x, r))
        failing = [(x, r) for x, r in vals if not _compare(x, op, v)]
        if missing and not failing:  # a run that cannot be read may be the one that misses
            return na(f"{metric} missing or not finite in run {missing[0]}"
                      + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
        pool = failing or vals
        worst, worst_run = pool[0]
        for x, r in pool[1:]:
            if _worse(x, worst, op, v):
                worst, worst_run = x, r
        note = "worst of all runs" if where == "all" else f"worst of the {len(pool_runs)} runs labelled {where!r}"
        if missing:  # a MISS stands whatever the unreadable runs hold
            note += f"; {metric} missing or not finite in {len(missing)} run(s) ({', '.join(missing[:3])})"
        return TargetResult(label, metric, op, value, where, "MISS" if failing else "PASS",
                            worst, str(worst_run.get("label", "")), note)
    if where == "finest":
        run, note = finest_run(runs)
        if run is None:
            return na(note)
    else:
        if not labelled:
            return na(f"no run labelled {where!r}")
        run, note = labelled[0], ""
    x = as_float(run.get(metric))
    rl = str(run.get("label", ""))
    if x is None or not math.isfinite(x):
        return na(f"{metric} missing or not finite in run {rl}", None, rl)
    return TargetResult(label, metric, op, value, where,
                        "PASS" if _compare(x, op, v) else "MISS", x, rl, note)


def _worse(x: float, cur: float, op: str, v: float) -> bool:
    if op in ("<=", "<"):
        return x > cur
    if op in (">=", ">"):
        return x < cur
    return abs(x - v) > abs(cur - v)


# ------------------------------------------------------------------ loading


def load_results(results_dir: str | Path,
                 current_hashes: Mapping[str, str] | None = None) -> LoadedResults:
    rdir = Path(results_dir)
    if not rdir.exists():
        raise ReportError(f"results directory {rdir} does not exist "
                          "(run `wcmps validate` first)")
    if not rdir.is_dir():
        raise ReportError(f"results path {rdir} is not a directory")
    rungs: list[Rung] = []
    skipped: list[tuple[str, str]] = []
    seen: dict[str, Path] = {}
    for path in sorted(rdir.glob("*.json")):
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as e:
            raise ReportError(f"{path}: not valid UTF-8 ({e})") from None
        except OSError as e:
            raise ReportError(f"{path}: cannot be read ({e})") from None
        if not text.strip():
            raise ReportError(f"{path}: file is empty (truncated write?)")
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ReportError(f"{path}: malformed JSON at line {e.lineno}, column {e.colno}: "
                              f"{e.msg} (corrupt or truncated file?)") from None
        except ValueError as e:  # an integer literal beyond Python's digit limit
            raise ReportError(f"{path}: not readable as JSON ({e})") from None
        if not isinstance(d, dict):
            skipped.append((path.name, f"top level is a JSON {type(d).__name__}, not an object"))
            continue
        if d.get("format") == "wcmps-sweep-task":  # a `wcmps sweep` output folder, not a rung's results
            skipped.append((path.name, "a task file of `wcmps sweep` (its table is sweep.csv), not a rung's results"))
            continue
        if "schema" not in d:
            if "stability_map_version" not in d:  # a rung's side file (its map is in the rung's tables)
                skipped.append((path.name, "no 'schema' key"))
            continue
        if d["schema"] != SCHEMA_VERSION or isinstance(d["schema"], bool):
            skipped.append((path.name, f"schema {d['schema']!r}, this report reads schema "
                                       f"{SCHEMA_VERSION}"))
            continue
        validate(path, d)
        if d["rung"] in seen:
            raise ReportError(f"{path}: rung {d['rung']!r} is also in {seen[d['rung']]}")
        seen[d["rung"]] = path
        rung = Rung(path=path, data=d)
        rung.targets = [evaluate_target(t, rung.runs) for t in (d.get("targets") or [])]
        if current_hashes is not None and rung.rung in current_hashes:
            rung.current_hash = str(current_hashes[rung.rung])
            rung.stale = rung.input_hash != rung.current_hash
        rungs.append(rung)
    return LoadedResults(rungs, skipped, rdir)


def load_studies(folder: str | Path) -> tuple[list[Study], list[tuple[str, str]]]:
    """The studies in ``folder`` (sorted by name) and the files that could not be read as one
    (name, reason). A missing folder is no studies. A bad study file never stops the report:
    it is listed with its reason instead."""
    sdir = Path(folder)
    studies: list[Study] = []
    skipped: list[tuple[str, str]] = []
    if not sdir.is_dir():
        return studies, skipped
    for path in sorted(sdir.glob("*.json")):
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:  # UnicodeDecodeError and JSONDecodeError among them
            skipped.append((path.name, f"not readable as JSON ({type(e).__name__})"))
            continue
        if not isinstance(d, dict):
            skipped.append((path.name, f"top level is a JSON {type(d).__name__}, not an object"))
            continue

        def text(key: str) -> str | None:
            v = d.get(key)
            return v.strip() or None if isinstance(v, str) else None

        entries = next((d[k] for k in ("runs", "records") if isinstance(d.get(k), (list, dict))), None)
        studies.append(Study(path, text("description"), text("command"),
                             len(entries) if entries is not None else None, text("cpu")))
    return studies, skipped

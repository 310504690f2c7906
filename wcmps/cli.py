"""The ``wcmps`` command line: a thin layer over the Python API.

Subcommands: ``validate``, ``report``, ``run``, ``list``, ``bench``, ``sweep``
(``wcmps COMMAND --help`` for each). Errors raised by wcmps are printed as one line
(``wcmps: error: ...``) without a traceback; ``--traceback`` shows it.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import signal
import sys
import tempfile
import threading
import time
import traceback
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

__all__ = ["main", "EXIT_OK", "EXIT_MISS", "EXIT_USAGE", "EXIT_FAILED", "EXIT_OUTPUT", "EXIT_INTERRUPTED"]

EXIT_OK = 0           #: the command ran (validate: targets may have missed unless --strict)
EXIT_MISS = 1         #: validate --strict: at least one target missed
EXIT_USAGE = 2        #: bad arguments or input: unknown rung/case/option, invalid parameter, missing file
EXIT_FAILED = 3       #: a simulation failed: diverged, or a rung/case/task raised while running
EXIT_OUTPUT = 4       #: the report or an output file could not be written/built
EXIT_INTERRUPTED = 130  #: interrupted (Ctrl-C; for `run` also SIGTERM)

EXIT_CODES_HELP = """\
exit codes:
  0    the command ran (validate: even if targets missed, unless --strict)
  1    validate --strict: at least one target missed
  2    usage or input error (bad option, unknown rung or case, a case file that
       does not import or (run) a setup() that fails on its parameters, invalid
       parameter, missing file, a restart that cannot continue)
  3    a simulation failed (diverged, or a rung, case or sweep task raised while
       running; for sweep: at least one task did not finish, the others' results
       are kept)
  4    the report or an output file could not be written (run, sweep and
       validate check their output folders first)
  130  interrupted (Ctrl-C; `run` also on SIGTERM, after writing run.json,
       last_good.vtu and, with --checkpoint-every, a checkpoint of the state)
"""


class CliError(Exception):
    """An error with its exit code, printed as one line."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def _err(msg: str) -> None:
    print(f"wcmps: error: {msg}", file=sys.stderr)


def _info(msg: str) -> None:
    try:
        print(msg, flush=True)
    except BrokenPipeError:  # the reader went away (`wcmps run ... | head`): the command goes on, quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan"
        if v == 0:
            return "0"
        a = abs(v)
        return f"{v:.3g}" if 1e-3 <= a < 1e5 else f"{v:.2e}"
    return str(v)


def _table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    cells = [[str(h) for h in headers]] + [[c if isinstance(c, str) else _fmt(c) for c in r] for r in rows]
    w = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * x for x in w))
    return "\n".join(lines)


def _int_at_least(text: str, lo: int, message: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < lo:
        raise argparse.ArgumentTypeError(message.format(v))
    return v


def _positive_int(text: str) -> int:
    return _int_at_least(text, 1, "expected an integer >= 1, got {}")


def _nonnegative_int(text: str) -> int:
    return _int_at_least(text, 0, "expected an integer >= 0, got {}")


def _threads(text: str) -> int:
    from .sweep import MAX_THREADS

    v = _int_at_least(text, 0, "threads must be >= 0 (0 = all processors), got {}")
    if v > MAX_THREADS:
        raise argparse.ArgumentTypeError(f"threads must be at most {MAX_THREADS}, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def _end_time(text: str) -> float:
    from .sweep import MIN_END_TIME

    v = _positive_float(text)
    if v < MIN_END_TIME:
        raise argparse.ArgumentTypeError(f"expected an end time of at least {MIN_END_TIME:g} s, got {text!r}")
    return v


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not vals or any(v < 2 for v in vals):
        raise argparse.ArgumentTypeError(f"expected comma-separated integers >= 2, got {text!r}")
    return vals


# ============================================================================ helpers
def _writable_dir(path: Path, what: str = "output") -> None:
    """Create ``path`` and check that a file can be written there, before any run starts."""
    if path.exists() and not path.is_dir():
        raise CliError(f"cannot write {what} to {path}: it is a file, not a folder", EXIT_OUTPUT)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".wcmps-write-test.", dir=path)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise CliError(f"cannot write {what} to {path}: {exc.strerror or exc}", EXIT_OUTPUT) from None


def _utc_now() -> str:
    """The current time in UTC, ISO 8601 to the second with a ``Z`` (``2026-12-24T18:40:00Z``)."""
    import datetime as dt

    return dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _wcmps_version() -> str:
    from . import __version__

    return str(__version__)


def _progress(args: argparse.Namespace) -> bool | None:
    return False if getattr(args, "no_progress", False) else None


def _level(args: argparse.Namespace) -> str:
    if getattr(args, "quick", False):
        return "quick"
    if getattr(args, "full", False):
        return "full"
    return "default"


def current_hashes(results_dir: Path) -> dict[str, str]:
    """rung -> the input hash the installed code gives for the level of its stored result."""
    from .validation import available_rungs, input_hash

    avail = set(available_rungs())
    out: dict[str, str] = {}
    for p in sorted(Path(results_dir).glob("*.json")):
        try:
            d = json.loads(p.read_text(encoding="utf-8"))
            rung, level = d["rung"], d["level"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if isinstance(rung, str) and rung in avail:  # anything else the report's own check refuses
            try:
                out[rung] = input_hash(rung, level)
            except Exception:  # noqa: BLE001 - a rung that cannot hash is simply not marked
                continue
    return out


def _build_report(results: Path, out: Path, *, pdf: bool, note: str | None = None,
                  notes: str | None = None, notes_file: str | None = None, studies: Path | None = None) -> Any:
    from .report import ReportError, build_report

    try:
        from .validation import available_rungs

        paths = build_report(results, out, pdf=pdf, current_hashes=current_hashes(results), machine_note=note,
                             notes=notes, notes_file=notes_file, expected_rungs=available_rungs(),
                             studies_dir=studies)
        for name, why in paths.skipped:  # listed in the report too (Skipped files), but said here as well
            print(f"wcmps: warning: skipped {results / name}: {why}", file=sys.stderr)
        return paths
    except ReportError as exc:  # a results or notes file it cannot read: an input error
        raise CliError(f"the report could not be built: {exc}", EXIT_USAGE) from None
    except OSError as exc:
        raise CliError(f"the report could not be written to {out}: {exc}", EXIT_OUTPUT) from None


# ============================================================================ validate
def _summary_rows(name: str, data: dict[str, Any]) -> tuple[list[list[Any]], dict[str, int]]:
    from .validation import evaluate_targets

    rows = []
    counts = {"pass": 0, "miss": 0, "n/a": 0}
    for t in evaluate_targets(data):
        res = "PASS" if t["passed"] is True else "MISS" if t["passed"] is False else "n/a"
        counts[res.lower()] += 1
        rows.append([name, t.get("label", t["metric"]), t["measured"], f"{t['op']} {_fmt(t['value'])}",
                     t.get("where", "finest"), res])
    return rows, counts


def cmd_validate(args: argparse.Namespace) -> int:
    from .errors import SimulationDiverged, WcmpsError
    from .validation import Level, available_rungs, rung_modules, validate

    level = _level(args)
    from .validation import default_dirs

    d_res, d_out = default_dirs(level)
    results = Path(args.results) if args.results else d_res
    out = Path(args.out) if args.out else d_out
    avail = available_rungs()
    names = list(dict.fromkeys(args.rungs)) if args.rungs else avail
    known = rung_modules()  # one scan of the installed rung folders
    for n in names:
        if n not in known:
            raise CliError(f"unknown rung {n!r}; known rungs: {', '.join(known)} (see `wcmps list`)", EXIT_USAGE)
        if n not in avail:
            raise CliError(f"rung {n!r} is not available in this installation; available: {', '.join(avail)}",
                           EXIT_USAGE)
    if not names:
        raise CliError("no rung is available in this installation", EXIT_USAGE)
    if args.time_budget is not None and not (math.isfinite(args.time_budget) and args.time_budget >= 0):
        raise CliError(f"--time-budget must be a number of seconds >= 0, got {args.time_budget}", EXIT_USAGE)
    _writable_dir(results, "results")  # before the runs: a folder that cannot be written fails now
    if not args.no_report:
        _writable_dir(out, "the report")
    _info(f"wcmps validate: {', '.join(names)} at level {level} -> {results}/")
    failures: list[tuple[str, str]] = []
    done: list[tuple[str, dict[str, Any], bool, float]] = []
    for n in names:
        t0 = time.perf_counter()
        try:
            r = validate([n], Level(level), results, force=args.force, threads=args.threads,
                         progress=_progress(args), log=_info, time_budget=args.time_budget)
        except SimulationDiverged as exc:
            failures.append((n, str(exc)))
            continue
        except WcmpsError as exc:
            failures.append((n, str(exc)))
            continue
        except OSError as exc:
            raise CliError(f"cannot write results to {results}: {exc}", EXIT_OUTPUT) from None
        except Exception as exc:  # noqa: BLE001 - a rung that crashes must not stop the ladder
            if args.traceback:
                traceback.print_exc()
            failures.append((n, f"{type(exc).__name__}: {exc}"))
            continue
        done.append((n, r[0].data, r[0].rerun, time.perf_counter() - t0))
    rows: list[list[Any]] = []
    misses = 0
    lines = []
    for n, data, rerun, wall in done:
        rr, c = _summary_rows(n, data)
        rows += rr
        misses += c["miss"]
        how = f"ran in {wall:.1f} s" if rerun else "stored result, up to date (--force reruns)"
        if data.get("complete") is False:
            how += f"; INCOMPLETE: {data.get('points_run')} of {data.get('points_total')} runs (rerun to go on)"
        lines.append(f"{n}: {c['pass']} pass, {c['miss']} miss, {c['n/a']} n/a ({how})")
    if rows:
        _info("")
        _info(_table(["rung", "target", "measured", "target value", "where", "result"], rows))
        _info("")
    for ln in lines:
        _info(ln)
    for n, msg in failures:
        _err(f"rung {n} failed: {msg}")
    if not args.no_report and done:
        paths = _build_report(results, out, pdf=not args.no_pdf)
        _info(f"report: {paths.markdown}" + (f" and {paths.pdf}" if paths.pdf else ""))
    if failures:
        return EXIT_FAILED
    if args.strict and misses:
        _info(f"{misses} target(s) missed (--strict)")
        return EXIT_MISS
    return EXIT_OK


# ============================================================================ report
def cmd_report(args: argparse.Namespace) -> int:
    notes = None
    if args.notes_file:
        from .report import ReportError, read_notes_file

        try:
            notes = read_notes_file(args.notes_file)
        except ReportError as exc:
            raise CliError(str(exc), EXIT_USAGE) from None
    results = Path(args.results)
    if results.exists() and not results.is_dir():
        raise CliError(f"--results {results} is a file, not a directory of results (*.json)", EXIT_USAGE)
    if not results.is_dir():
        raise CliError(f"results directory {results} does not exist (run `wcmps validate` first,"
                       " or give --results DIR)", EXIT_USAGE)
    if not any(results.glob("*.json")):
        print(f"wcmps: warning: {results} holds no results (*.json): the report will say there is nothing to"
              " report", file=sys.stderr)
    studies = Path(args.studies) if args.studies else None
    if studies is None and not (Path(args.out) / "studies").is_dir():
        _info(f"no studies folder {Path(args.out) / 'studies'}: the report lists no studies outside the ladder"
              " (give --studies DIR, e.g. reports/studies)")
    t0 = time.perf_counter()
    paths = _build_report(results, Path(args.out), pdf=not args.no_pdf, note=args.note, notes=notes,
                          notes_file=args.notes_file, studies=studies)
    _info(f"report: {paths.markdown}" + (f" and {paths.pdf}" if paths.pdf else "")
          + f" ({len(paths.figures)} figures, {time.perf_counter() - t0:.1f} s)")
    return EXIT_OK


# ============================================================================ run
def _params_from(args_params: Sequence[str] | None) -> dict[str, Any]:
    from .errors import WcmpsError
    from .sweep import parse_param

    out: dict[str, Any] = {}
    for text in args_params or []:
        try:
            name, vals = parse_param(text)
        except WcmpsError as exc:
            raise CliError(str(exc), EXIT_USAGE) from None
        if len(vals) != 1:
            raise CliError(f"--param {text!r}: `run` takes one value per parameter (use `wcmps sweep` for lists;"
                           " a vector goes in brackets, NAME=[X,Y])", EXIT_USAGE)
        if name in out:
            raise CliError(f"--param {name} given twice", EXIT_USAGE)
        out[name] = vals[0]
    return out


MAX_OUTPUTS = 100_000  #: the most VTU files one `wcmps run` may be asked to write

PROGRESS_INTERVAL_S = 30.0
"""The least wall time [s] between two progress lines of ``wcmps run`` where no progress bar
shows (stderr not a terminal: a batch job's log); a run shorter than this prints none."""

PROGRESS_STEPS = 50
"""How often [steps] ``wcmps run`` looks whether a progress line is due: an
``Every(steps=...)`` schedule, which only splits the stepping into chunks (bitwise the same
run; an ``Every(dt=...)`` schedule would shorten steps and change the results). 50 is the
core's default divergence-guard interval, at whose steps the stepping stops anyway."""


class _Terminated(KeyboardInterrupt):
    """SIGTERM (what batch schedulers send) during ``wcmps run``: handled as Ctrl-C is."""


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """For the duration: SIGTERM raises :class:`_Terminated` (a KeyboardInterrupt) in the
    main thread, so a run stops at the end of the chunk of steps in progress and writes what
    an interrupted run writes. The previous handler is restored after. Nothing is changed
    outside the main thread (where no handler can be installed)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "SIGTERM"):
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old if old is not None else signal.SIG_DFL)


def _duration(seconds: float) -> str:
    """Seconds as ``41 s``, ``12 min`` or ``3.1 h`` (``?`` when not finite)."""
    if not math.isfinite(seconds):
        return "?"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min" if seconds < 7200 \
        else f"{seconds / 3600:.1f} h"


class _ProgressLines:
    """A callback (on ``Every(steps=PROGRESS_STEPS)``) that prints one line, at most every
    :data:`PROGRESS_INTERVAL_S` of wall time: the simulated time, the fraction of the end
    time, the step, the wall time and an estimate of the time left. It reads the simulation
    only."""

    def __init__(self, t_end: float) -> None:
        self.t_end = t_end
        self.lines = 0
        self._start: tuple[float, float] | None = None  # wall clock and simulated time at the first call
        self._last = 0.0

    def __call__(self, sim: Any) -> None:
        now = time.monotonic()
        if self._start is None:  # the start of the run
            self._start = (now, sim.time)
            self._last = now
            return
        if now - self._last < PROGRESS_INTERVAL_S:
            return
        self._last = now
        w0, t0 = self._start
        wall, done = now - w0, sim.time - t0
        left = wall * max(self.t_end - sim.time, 0.0) / done if done > 0 else math.nan
        frac = sim.time / self.t_end if self.t_end > 0 else 1.0
        self.lines += 1
        _info(f"t = {sim.time:.6g} s of {self.t_end:g} s ({100 * frac:.0f}%), step {sim.step},"
              f" {_duration(wall)} wall, about {_duration(left)} left")


def _previous_run(out: Path) -> dict[str, Any] | None:
    """For ``--restart``: ``out/run.json`` of the run it continues, None when it cannot be
    read as a JSON object (a run writes it when it starts, so a run killed part-way leaves it)."""
    try:
        prev = json.loads((out / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return prev if isinstance(prev, dict) else None


def _previous_schedule(prev: dict[str, Any] | None, path: Path, output_every: float | None,
                       checkpoint_every: float | None) -> tuple[float | None, float | None, bool]:
    """For ``--restart``: the output and checkpoint intervals of the run that wrote
    ``path`` (``prev``, its :func:`_previous_run`), for those not given on the command line,
    and whether its schedule is known. Callbacks land the steps on their times, so a
    continuation with other intervals takes other steps than the run it continues (not
    bitwise one uninterrupted run)."""
    if prev is None or not ({"output_every", "checkpoint_every"} & set(prev)):
        return output_every, checkpoint_every, False

    def interval(key: str) -> float | None:
        v = prev.get(key)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0 \
            else None

    bad = [k for k, given in (("output_every", output_every), ("checkpoint_every", checkpoint_every))
           if not given and prev.get(k) is not None and interval(k) is None]
    if bad:  # a hand-edited or damaged file: say so, as for a missing one
        print(f"wcmps: warning: {path} holds no valid {' or '.join(bad)}"
              f" ({', '.join(repr(prev.get(k)) for k in bad)}): this run uses the default for it"
              " (give the interval on the command line)", file=sys.stderr)
    taken = []
    if not output_every and (output_every := interval("output_every")):
        taken.append(f"--output-every {output_every:g}")
    if not checkpoint_every and (checkpoint_every := interval("checkpoint_every")):
        taken.append(f"--checkpoint-every {checkpoint_every:g}")
    if taken:
        _info(f"restart: {' and '.join(taken)} s from {path} (the run it continues)")
    return output_every, checkpoint_every, True


def _previous_overrides(prev: dict[str, Any] | None, path: Path) -> dict[str, Any]:
    """For ``--restart`` without ``--param``: the ``--param`` values of the run that wrote
    ``path`` (``prev``, its :func:`_previous_run`: its ``overrides``), so that the
    continuation builds the simulation the checkpoint came from; {} when it holds none."""
    over = prev.get("overrides") if prev is not None else None
    if not isinstance(over, dict) or not all(isinstance(k, str) for k in over):
        return {}
    if over:
        shown = " ".join(f"--param {k}={json.dumps(v)}" for k, v in over.items())
        _info(f"restart: {shown} from {path} (the run it continues)")
    return over


_FRAME_NAME = re.compile(r"particles_[0-9]{5,}\.vtu")


def _frame_files(out: Path) -> list[Path]:
    """The ``particles_NNNNN.vtu`` frames a run's VTU output writes that ``out`` holds, sorted."""
    if not out.is_dir():
        return []
    return sorted(p for p in out.iterdir() if _FRAME_NAME.fullmatch(p.name) and p.is_file())


def _refuse_unlisted_frames(out: Path) -> None:
    """A restart with VTU output into ``out`` whose ``particles_*.vtu`` frames no
    ``particles.pvd`` lists (moved away, deleted): it would number its frames from 0 and
    write over them. Refused (usage error) before anything is built or written."""
    if (out / "particles.pvd").exists():
        return
    frames = _frame_files(out)
    if frames:
        raise CliError(f"{out} holds {len(frames)} VTU frame(s) (particles_*.vtu, e.g. {frames[0].name}) but no"
                       " particles.pvd listing them: this restart would write its frames over them from"
                       " particles_00000.vtu. Move the particles_*.vtu files away (or put back the particles.pvd"
                       " that lists them), write to another folder (--out), or give --no-output", EXIT_USAGE)


def _refuse_earlier_checkpoints(out: Path) -> None:
    """A fresh run (not ``--restart``) into a folder that holds an earlier run's checkpoints
    is refused: its first checkpoint would move the earlier one to ``checkpoint.prev.h5``,
    where a later ``--restart`` could fall back on a state of the other run, and without
    ``--checkpoint-every`` a later ``--restart`` would continue the other run. Nothing is
    deleted: the user says which run the folder is for."""
    found = [n for n in ("checkpoint.h5", "checkpoint.prev.h5") if (out / n).is_file()]
    if found:
        raise CliError(f"{out} holds {' and '.join(found)} of an earlier run: --restart continues that run; to start"
                       f" afresh remove {'them' if len(found) > 1 else 'it'} or give another --out", EXIT_USAGE)


def _remove_stale_frames(out: Path) -> None:
    """Before a fresh run (not ``--restart``) writes a new ``particles.pvd`` into ``out``:
    remove the ``particles_NNNNN.vtu`` frames an earlier run left there. This run numbers
    its frames from 0 and writes over the first ones anyway; the others would stay beside a
    collection that does not list them (ParaView's file-series view of ``particles_*.vtu``,
    or a glob in a script, would mix the two runs)."""
    stale = _frame_files(out)
    for p in stale:
        p.unlink()
    if stale:
        _info(f"removed {len(stale)} VTU frame(s) of an earlier run from {out} (particles_*.vtu; --restart"
              " continues a run instead)")


PNG_FIELDS = ("p", "speed", "u", "v", "n")
"""The fields ``run --png`` colours by: the values of :class:`wcmps.plot.Field` (listed here so
that building the parser imports no plotting)."""


def _write_png(sim: Any, out: Path, field: str) -> Path | None:
    """The particles of ``sim`` as ``out/particles_<field>.png`` (no display needed); None,
    with a warning, when there is nothing to draw (no water left)."""
    from matplotlib.figure import Figure

    from . import plot
    from .errors import WcmpsError

    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    try:
        plot.particles(sim, field, ax=fig.add_subplot())
    except WcmpsError as exc:
        print(f"wcmps: warning: no plot written: {exc}", file=sys.stderr)
        return None
    path = out / f"particles_{field}.png"
    fig.savefig(path, dpi=150)
    return path


def cmd_run(args: argparse.Namespace) -> int:
    from . import io
    from .errors import SimulationDiverged, WcmpsError
    from .simulation import Every
    from .sweep import load_case, make_simulation, stopped_early, write_json_atomic

    overrides = _params_from(args.param)
    try:
        spec = load_case(args.case)
        t_end = args.t_end if args.t_end is not None else spec.t_end
        if t_end is None:
            raise CliError(f"case {spec.name!r} has no default end time (T_END): give --t-end SECONDS", EXIT_USAGE)
        out = Path(args.out) if args.out else Path("runs") / spec.name
        output_every, checkpoint_every = args.output_every, args.checkpoint_every
        schedule_known = True
        if args.restart:  # the intervals not given are the previous run's: the same steps as one uninterrupted run
            prev = _previous_run(out)
            output_every, checkpoint_every, schedule_known = _previous_schedule(prev, out / "run.json", output_every,
                                                                                checkpoint_every)
            if not args.param:  # and so are its --param values: the simulation its checkpoint came from
                overrides = _previous_overrides(prev, out / "run.json")
        every = None
        if not args.no_output:
            every = output_every if output_every else t_end / 20
            if t_end / every > MAX_OUTPUTS:
                raise CliError(f"--output-every {every:g} s would write {t_end / every:.3g} VTU files to t = {t_end:g} s"
                               f" (at most {MAX_OUTPUTS}): give a larger interval", EXIT_USAGE)
        if checkpoint_every and t_end / checkpoint_every > MAX_OUTPUTS:
            raise CliError(f"--checkpoint-every {checkpoint_every:g} s would write {t_end / checkpoint_every:.3g}"
                           f" checkpoints to t = {t_end:g} s (at most {MAX_OUTPUTS}): give a larger interval",
                           EXIT_USAGE)
        if args.restart and (out / "checkpoint.h5").exists() and not (out / "checkpoint.h5").is_file():
            raise CliError(f"{out / 'checkpoint.h5'} is not a file: it cannot be a checkpoint to restart from",
                           EXIT_USAGE)
        if args.restart and every is not None:
            _refuse_unlisted_frames(out)
        if not args.restart:
            _refuse_earlier_checkpoints(out)
        sim = make_simulation(spec, overrides, threads=args.threads)
    except WcmpsError as exc:
        raise CliError(str(exc), EXIT_USAGE) from None
    if not args.restart and sim.time >= t_end:  # a setup() that ran its simulation already: nothing to step
        print(f"wcmps: warning: the case's simulation is at t = {sim.time:g} s, not before --t-end {t_end:g} s:"
              " this run takes no step (give a later --t-end)", file=sys.stderr)
    if not args.no_output or checkpoint_every or args.png:
        _writable_dir(out)  # before the run: a folder that cannot be written fails now, not after it
    for name, wanted in (("checkpoint.h5", bool(checkpoint_every)), ("run.json", True)):
        target = out / name
        if wanted and target.exists() and not target.is_file():  # it would be written into, or fail at the end
            raise CliError(f"cannot write {target}: it is a folder, not a file", EXIT_OUTPUT)
    ck = None
    vtu = None
    pvd_path = out / "particles.pvd"
    pvd_was_there = pvd_path.exists()
    try:
        if every is not None and not args.restart:  # a fresh particles.pvd: no frame of an earlier run beside it
            _remove_stale_frames(out)
        if every is not None:
            vtu = io.VtuOutput(out, Every(dt=every), fluid_only=args.fluid_only, append=args.restart).attach(sim)
        if checkpoint_every:
            ck = io.CheckpointEvery(out / "checkpoint.h5", Every(dt=checkpoint_every), keep_previous=True)
            ck.attach(sim)
    except WcmpsError as exc:
        raise CliError(str(exc), EXIT_USAGE) from None
    except OSError as exc:
        raise CliError(f"cannot write output to {out}: {exc}", EXIT_OUTPUT) from None
    progress_lines = None
    if _progress(args) is None and not sys.stderr.isatty():  # a log, not a terminal: lines instead of a bar
        progress_lines = _ProgressLines(t_end)
        sim.add_callback(Every(steps=PROGRESS_STEPS), progress_lines)  # before a resume: on the steps' grid

    def refuse_restart(message: str) -> CliError:
        if vtu is not None and not pvd_was_there:  # a refused restart leaves no empty collection behind
            vtu.close()
            pvd_path.unlink(missing_ok=True)
        return CliError(message, EXIT_USAGE)

    restarted_from: dict[str, Any] | None = None  # run.json: the checkpoint this leg continues
    if args.restart:
        path = out / "checkpoint.h5"
        loader = ck or io.CheckpointEvery(path, keep_previous=True)
        if path.exists() or loader.previous.is_file():  # a missing latest one: the previous one, with a warning
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", io.CheckpointFallbackWarning)
                    loader.resume(sim)
            except WcmpsError as exc:
                raise refuse_restart(str(exc)) from None
            for w in caught:  # the latest checkpoint was damaged: one line, not a Python warning
                print(f"wcmps: warning: {w.message}", file=sys.stderr)
            loaded = loader.loaded_from or path
            if sim.time > t_end * (1 + 1e-12):
                raise refuse_restart(f"the checkpoint {loaded} is at t = {sim.time:.6g} s, after the end time"
                                     f" {t_end:g} s: give a later --t-end to continue it")
            if not schedule_known:
                given = ([f"--output-every {every:g}"] if every is not None else ["no VTU output"]) \
                    + [f"--checkpoint-every {checkpoint_every:g}" if checkpoint_every else "no checkpoints"]
                print(f"wcmps: warning: no readable {out / 'run.json'}: the schedule of the run this continues is"
                      f" unknown; this run uses {' and '.join(given)}, and the continuation is bitwise that run"
                      " only with the same --output-every and --checkpoint-every as it had", file=sys.stderr)
            _info(f"restarted from {loaded} at t = {sim.time:.6g} s (step {sim.step})")
            restarted_from = {"path": str(loaded), "time": sim.time, "step": sim.step}
        else:
            _info(f"no checkpoint at {path}: starting from t = 0")
    _info(f"wcmps run {spec.name}: {sim.n_active} particles ({sim.n_fluid} fluid), l0 = {sim.params.spacing:g} m,"
          f" c0 = {sim.params.sound_speed:g} m/s, {sim.threads} thread(s), to t = {t_end:g} s"
          + (f" or {args.max_steps} steps" if args.max_steps else ""))
    status, message = "ok", None
    code = EXIT_OK
    png: Path | None = None
    t_end = sim.aligned_end_time(t_end)  # legs that restart from a checkpoint stay bitwise one run
    if progress_lines is not None:
        progress_lines.t_end = t_end
    writes_summary = not args.no_output or ck is not None

    started_utc = _utc_now()

    def summary(status: str, message: str | None) -> dict[str, Any]:
        st = sim.stats
        return {"case": spec.name, "status": status, "error": message, "time": sim.time, "step": sim.step,
                "t_end": t_end, "output_every": every, "checkpoint_every": checkpoint_every,
                "particles": sim.n_active, "fluid_particles": sim.n_fluid, "threads": sim.threads,
                "steps_run": st.steps, "wall_s": st.wall_s, "particle_steps_per_s": st.particle_steps_per_s,
                "started_utc": started_utc, "finished_utc": None if status == "running" else _utc_now(),
                "restarted_from": restarted_from, "wcmps_version": _wcmps_version(),
                "params": sim.params.to_dict(), "overrides": overrides}

    if writes_summary:  # now, not only at the end: a restart after a kill reads this run's schedule
        try:
            write_json_atomic(out / "run.json", summary("running", None))
        except OSError as exc:
            raise CliError(f"cannot write output to {out}: {exc}", EXIT_OUTPUT) from None
    if not args.no_output and (out / "last_good.vtu").is_file():  # an earlier run's: this one writes its own
        (out / "last_good.vtu").unlink()
        _info(f"removed {out / 'last_good.vtu'} of an earlier run")
    interrupt_note = ""
    with _sigterm_as_interrupt():  # SIGTERM (a batch scheduler) stops the run as Ctrl-C does
        try:
            sim.run(t_end, max_steps=args.max_steps, progress=_progress(args))
            stopped = stopped_early(sim, t_end, args.max_steps)
            if stopped:  # the step budget ran out first
                status, message = "max_steps", stopped
            if vtu is not None and (not vtu.pvd.entries or vtu.pvd.entries[-1][0] < sim.time * (1 - 1e-12)):
                vtu(sim)  # the state it ended in, as the last frame (an interval that does not divide t_end, or max_steps)
        except SimulationDiverged as exc:
            status, message, code = "diverged", str(exc), EXIT_FAILED
        except KeyboardInterrupt as exc:
            status, code = "interrupted", EXIT_INTERRUPTED
            message = "terminated (SIGTERM)" if isinstance(exc, _Terminated) else "interrupted"
        except OSError as exc:  # an output or checkpoint written during the run
            status, message, code = "output-error", f"cannot write output to {out}: {exc}", EXIT_OUTPUT
        except SystemExit as exc:  # a callback of the case called sys.exit(): a failed run, not wcmps's exit status
            status, code = "error", EXIT_FAILED
            message = (f"a callback called sys.exit({exc.code!r}) at step {sim.step}, t = {sim.time:g} s: a case stops"
                       " a run by raising an exception (or with --max-steps / --t-end)")
        except BaseException as exc:  # a wcmps error or a bug: run.json says so, main() reports it
            if vtu is not None:
                with contextlib.suppress(OSError):
                    vtu.close()
            if writes_summary:
                with contextlib.suppress(OSError):
                    write_json_atomic(out / "run.json", summary("error", f"{type(exc).__name__}: {exc}"))
            raise
        if vtu is not None:
            try:
                vtu.close()
            except OSError as exc:  # the collection's last rewrite (a full disk, a read-only folder)
                if status in ("ok", "max_steps"):
                    status, message, code = "output-error", f"cannot write output to {out}: {exc}", EXIT_OUTPUT
        if ck is not None and status in ("ok", "max_steps"):
            try:
                ck(sim)  # the end state, unless the schedule has just written it (checkpoint.prev.h5 stays the one before)
            except (OSError, WcmpsError) as exc:  # a full disk (found before writing), a failed read-back
                status, message, code = "output-error", f"cannot write the checkpoint {ck.path}: {exc}", EXIT_OUTPUT
        elif ck is not None and status == "interrupted":  # at most the chunk of steps in progress is lost
            if not io.state_is_finite(sim):
                interrupt_note = (f"; the state is not finite: no checkpoint written, {ck.path} holds the last one"
                                  " (continue with --restart)")
            else:
                try:
                    ck(sim)
                    interrupt_note = f"; this state is checkpointed in {ck.path}: continue with --restart"
                except (OSError, WcmpsError) as exc:
                    interrupt_note = (f"; the state could not be checkpointed ({exc}): {ck.path} holds the last"
                                      " checkpoint (continue with --restart)")
        try:
            if status not in ("ok", "max_steps", "output-error") and not args.no_output:
                io.write_vtu(sim, out / "last_good.vtu", fluid_only=args.fluid_only)
            if writes_summary:
                write_json_atomic(out / "run.json", summary(status, message))
            png = _write_png(sim, out, args.png) if args.png and status != "output-error" else None
        except OSError as exc:
            raise CliError(f"cannot write output to {out}: {exc}", EXIT_OUTPUT) from None
    _info(f"t = {sim.time:.6g} s, step {sim.step}: {sim.stats.steps} steps in {sim.stats.wall_s:.2f} s,"
          f" {_fmt(sim.stats.particle_steps_per_s)} particle-steps/s")
    if vtu is not None:
        frames, written = len(vtu.pvd.entries), len(vtu.files)
        _info(f"output: {vtu.pvd.path} ({frames} VTU files" + (f", {written} of them by this run)" if written != frames else ")"))
    if ck is not None and status in ("ok", "max_steps"):
        _info(f"checkpoint: {ck.path}")
    if png is not None:
        _info(f"plot: {png}" + ("" if status in ("ok", "max_steps") else " (the last good state)"))
    if status == "max_steps":
        _info((message or "stopped at the step limit") + (" (continue with --restart)" if ck is not None else ""))
    if code == EXIT_OUTPUT:
        _err(message or "output error")
    elif code == EXIT_FAILED:
        _err(message or "diverged")
        if not args.no_output:
            _info(f"the last good state is in {out / 'last_good.vtu'}")
    elif code == EXIT_INTERRUPTED:
        _err(f"{message} at t = {sim.time:.6g} s (step {sim.step})" + interrupt_note)
    return code


# ============================================================================ list
def _runtime_text(v: Any) -> str:
    if v is None:
        return "?"
    if isinstance(v, (int, float)):
        return _duration(float(v))
    return str(v)


def cmd_list(args: argparse.Namespace) -> int:
    from .validation import available_rungs, rung_module, rung_modules

    avail = set(available_rungs())
    rows = []
    for name in rung_modules():
        if name not in avail:
            if args.all:
                rows.append([name, "(not installed)", "-", "-", "-"])
            continue
        try:
            mod = rung_module(name)
        except Exception as exc:  # noqa: BLE001 - listing must not fail on one broken rung
            rows.append([name, f"(cannot import: {type(exc).__name__})", "?", "?", "?"])
            continue
        rt = getattr(mod, "RUNTIME", None)
        rt = rt if isinstance(rt, dict) else {}
        rows.append([name, str(getattr(mod, "TITLE", "")), _runtime_text(rt.get("quick")),
                     _runtime_text(rt.get("default")), _runtime_text(rt.get("full"))])
    _info(_table(["rung", "title", "quick", "default", "full"], rows))
    _info("\nruntime estimates per level (on 2 cores unless the estimate says otherwise) from each rung's"
          " RUNTIME; ? = not stated")
    return EXIT_OK


# ============================================================================ bench
def bench_case(size: int, *, threads: int = 0) -> Any:
    """A dam-break-like box for throughput: a column a x 2a (a = 0.25 m, a/l0 = size)
    at the left of a 4a wide tank, with the solver defaults."""
    from .defaults import default_params
    from .geometry import Rectangle
    from .scene import Scene
    from .simulation import Simulation

    a = 0.25
    l0 = a / size
    scene = Scene(spacing=l0)
    scene.add_box(0.0, 0.0, 4 * a, 2.5 * a)
    scene.add_fluid(Rectangle(0.0, 0.0, a, 2 * a))
    params = default_params(l0, velocity_scale=math.sqrt(2 * 9.81 * 2 * a), threads=threads)
    return Simulation(scene, params)


def cmd_bench(args: argparse.Namespace) -> int:
    from .errors import WcmpsError

    if args.json:  # before the measurement: a path that cannot be written fails now, not after it
        target = Path(args.json)
        if target.is_dir():
            raise CliError(f"cannot write {target}: it is a folder, not a file", EXIT_OUTPUT)
        _writable_dir(target.parent, what=str(target))
    from .scene import MAX_SCENE_PARTICLES

    for size in args.sizes:  # all of them before the first measurement
        if 2 * size * size > MAX_SCENE_PARTICLES:  # the column alone holds 2 (a/l0)^2 particles
            raise CliError(f"--sizes {size}: a column of a/l0 = {size} holds {2 * size * size:.3g} particles, more"
                           f" than a scene may ({MAX_SCENE_PARTICLES:.3g})", EXIT_USAGE)
    rows = []
    results = []
    for size in args.sizes:
        try:
            sim = bench_case(size, threads=args.threads)
        except WcmpsError as exc:  # a size the scene cannot hold: an input error, not a failed run
            raise CliError(f"--sizes {size}: {exc}", EXIT_USAGE) from None
        if args.warmup:
            sim.run(1e9, max_steps=args.warmup, progress=False)  # max_steps ends these runs
        s0, w0, p0 = sim.stats.steps, sim.stats.wall_s, sim.stats.particle_steps
        sim.run(1e9, max_steps=args.steps, progress=False)
        steps = sim.stats.steps - s0
        wall = sim.stats.wall_s - w0
        pps = (sim.stats.particle_steps - p0) / wall if wall > 0 else math.nan
        fluid_pps = pps * sim.n_fluid / sim.n_active  # the particles advanced (walls and ghosts are cost)
        rows.append([size, sim.n_fluid, sim.n_active, sim.threads, steps, wall, fluid_pps, pps])
        results.append({"a_over_l0": size, "fluid_particles": sim.n_fluid, "particles": sim.n_active,
                        "threads": sim.threads, "steps": steps, "wall_s": wall,
                        "fluid_particle_steps_per_s": fluid_pps, "particle_steps_per_s": pps})
    _info(_table(["a/l0", "fluid particles", "particles", "threads", "steps", "wall [s]",
                  "fluid particle-steps/s", "particle-steps/s"], rows))
    if args.json:
        from .sweep import write_json_atomic

        try:
            write_json_atomic(args.json, {"bench": "dam-break box", "runs": results})
        except OSError as exc:
            raise CliError(f"cannot write {args.json}: {exc}", EXIT_OUTPUT) from None
    return EXIT_OK


# ============================================================================ sweep
def cmd_sweep(args: argparse.Namespace) -> int:
    from .errors import WcmpsError
    from .sweep import STATUS_MAX_STEPS, STATUS_OK, parse_param, sweep

    grid: dict[str, list[Any]] = {}
    try:
        for text in args.param or []:
            name, vals = parse_param(text)
            if name in grid:
                raise CliError(f"--param {name} given twice", EXIT_USAGE)
            grid[name] = vals
        if not grid:
            raise CliError("give at least one --param NAME=V1,V2,...", EXIT_USAGE)
        if args.scheduler is not None and "://" not in args.scheduler and not re.search(r":\d+$", args.scheduler):
            raise CliError(f"--scheduler {args.scheduler!r}: give the address as tcp://host:port", EXIT_USAGE)
        # sweep() checks the case and every combination before it makes the folder (exit 2),
        # then that the folder can be made and written (an OSError: exit 4), before any task runs
        table = sweep(args.case, grid, t_end=args.t_end, out_dir=args.out, scheduler=args.scheduler,
                      n_workers=args.workers, threads=args.threads, max_steps=args.max_steps, force=args.force,
                      progress=_progress(args), log=_info)
    except WcmpsError as exc:
        raise CliError(str(exc), EXIT_USAGE) from None
    except OSError as exc:  # a task file or sweep.csv
        raise CliError(f"cannot write sweep results to {args.out}: {exc}", EXIT_OUTPUT) from None
    cols = [c for c in table.columns if c not in ("file", "error", "index")]
    _info("")
    _info(_table(["task"] + cols, [[r["index"]] + [r[c] for c in cols] for _, r in table.iterrows()]))
    budget = table[table["status"] == STATUS_MAX_STEPS]
    bad = table[(table["status"] != STATUS_OK) & (table["status"] != STATUS_MAX_STEPS)]
    _info(f"\n{len(table) - len(bad) - len(budget)} of {len(table)} tasks ok"
          + (f", {len(budget)} stopped by --max-steps before --t-end (status max_steps: their metrics are at the"
             " time they reached)" if len(budget) else "")
          + f"; results in {Path(args.out) / 'sweep.csv'} and one JSON file per task")
    for _, r in bad.iterrows():
        _err(f"task {r['index']} {r['status']}: {r['error']}")
    return EXIT_FAILED if len(bad) else EXIT_OK


# ============================================================================ parser
def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="wcmps", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="wcmps: a 2D weakly compressible MPS solver for free-surface hydraulics.",
        epilog=EXIT_CODES_HELP + "\nRun `wcmps COMMAND --help` for the options of a command.")
    from . import __version__

    ap.add_argument("--version", action="version", version=f"wcmps {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--traceback", action="store_true", help="show full tracebacks of unexpected errors")
    thr = argparse.ArgumentParser(add_help=False)
    thr.add_argument("--threads", type=_threads, default=0, metavar="N",
                     help="OpenMP threads (default 0 = all processors)")
    prog = argparse.ArgumentParser(add_help=False)
    prog.add_argument("--no-progress", action="store_true", help="no progress bars (default: on a terminal)")

    def add(name: str, help_: str, parents: list[argparse.ArgumentParser]) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help_, description=help_, parents=[common] + parents,
                              formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXIT_CODES_HELP)

    p = add("validate", "run validation rungs, print pass/miss against their targets and build the report",
            [thr, prog])
    p.add_argument("rungs", nargs="*", metavar="RUNG", help="rungs to run (default: all available, `wcmps list`)")
    lv = p.add_mutually_exclusive_group()
    lv.add_argument("--quick", action="store_true", help="the quick level (CI, minutes)")
    lv.add_argument("--full", action="store_true", help="the full level (hours: finer resolutions, larger maps)")
    p.add_argument("--results", metavar="DIR",
                   help="results folder (default: results/ for --full, results/quick/ for --quick,"
                        " results/default/ otherwise)")
    p.add_argument("--out", metavar="DIR",
                   help="report folder (default: reports/ for --full, reports/quick/ for --quick,"
                        " reports/default/ otherwise)")
    p.add_argument("--force", action="store_true", help="rerun rungs whose stored results are up to date")
    p.add_argument("--time-budget", type=float, metavar="SECONDS",
                   help="for a rung of many independent runs (dam_break_map): start no new run after SECONDS and"
                        " write what it has (marked incomplete); the next invocation runs the rest")
    p.add_argument("--no-report", action="store_true", help="do not build the report")
    p.add_argument("--no-pdf", action="store_true", help="build the Markdown report only")
    p.add_argument("--strict", action="store_true", help="exit with 1 when a target is missed")
    p.set_defaults(func=cmd_validate)

    p = add("report", "build the Markdown/PDF validation report from stored results (reruns nothing)", [])
    p.add_argument("--results", default="results", metavar="DIR", help="results folder (default results)")
    p.add_argument("--out", default="reports", metavar="DIR", help="report folder (default reports)")
    p.add_argument("--no-pdf", action="store_true", help="write the Markdown report only")
    p.add_argument("--note", help="a machine note for the title page")
    p.add_argument("--notes-file", metavar="FILE",
                   help="Markdown notes (paragraphs, '- ' bullets, '## ' and '### ' headings) for a section after the summary"
                        " (the committed report: reports/notes.md)")
    p.add_argument("--studies", metavar="DIR",
                   help="folder of study files for the report's 'Studies outside the ladder' (default OUT/studies;"
                        " the committed ones: reports/studies)")
    p.set_defaults(func=cmd_report)

    p = add("run", "run a rung's setup() or a case file to a time, writing VTU/PVD output and checkpoints",
            [thr, prog])
    p.add_argument("case", metavar="CASE", help="a rung name (`wcmps list`) or a Python file defining setup()"
                                               " (returning a Simulation or (scene, params)) or scene and params")
    p.add_argument("--t-end", type=_end_time, metavar="SECONDS",
                   help="end time [s] (default: the case's T_END)")
    p.add_argument("--max-steps", type=_positive_int, metavar="N", help="stop after N steps")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/<case>)")
    p.add_argument("--output-every", type=_positive_float, metavar="SECONDS",
                   help="VTU output interval [s] (default t_end/20)")
    p.add_argument("--no-output", action="store_true", help="write no VTU/PVD output (nor last_good.vtu), and no run.json unless --checkpoint-every is given (a restart reads it)")
    p.add_argument("--fluid-only", action="store_true", help="write only fluid particles to the VTU files")
    p.add_argument("--png", metavar="FIELD", choices=PNG_FIELDS,
                   help="also write OUT/particles_FIELD.png: the last state's particles, the water coloured by"
                        " FIELD (p, speed, u, v or n; wcmps.plot.particles)")
    p.add_argument("--checkpoint-every", type=_positive_float, metavar="SECONDS",
                   help="write OUT/checkpoint.h5 (atomically, previous kept) every SECONDS and at the end")
    p.add_argument("--restart", action="store_true",
                   help="continue from OUT/checkpoint.h5 if it exists, or from checkpoint.prev.h5 if that one is"
                        " missing or damaged (appending to the PVD); the intervals and --param values not given"
                        " are those of the run it continues (OUT/run.json)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a setup() argument or SolverParams field (repeatable; true/false for flags, [X,Y] for"
                        " a vector such as gravity)")
    p.set_defaults(func=cmd_run)

    p = add("list", "list the validation rungs with their runtime estimates per level", [])
    p.add_argument("--all", action="store_true", help="also list rungs not installed")
    p.set_defaults(func=cmd_list)

    p = add("bench", "a short throughput measurement (dam-break box, particle-steps/s)", [thr])
    p.add_argument("--sizes", type=_int_list, default=[20, 40, 80], metavar="A1,A2,...",
                   help="column widths a/l0 (default 20,40,80)")
    p.add_argument("--steps", type=_positive_int, default=100, metavar="N", help="timed steps per size (default 100)")
    p.add_argument("--warmup", type=_nonnegative_int, default=10, metavar="N", help="untimed steps first (default 10)")
    p.add_argument("--json", metavar="FILE", help="also write the numbers to FILE")
    p.set_defaults(func=cmd_bench)

    p = add("sweep", "a parameter sweep / convergence study as independent runs on a Dask cluster", [prog])
    p.add_argument("case", metavar="CASE", help="a rung name or a case file (as for `run`)")
    p.add_argument("--param", action="append", metavar="NAME=V1,V2,...",
                   help="values of a setup() argument or SolverParams field (repeatable; all combinations run)")
    p.add_argument("--t-end", type=_end_time, metavar="SECONDS",
                   help="end time of each run [s] (default: the case's T_END)")
    p.add_argument("--max-steps", type=_positive_int, metavar="N", help="step budget of each run")
    p.add_argument("--out", default="sweep", metavar="DIR", help="result folder (default sweep)")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="a running Dask scheduler, tcp://host:port (default: a local cluster on 127.0.0.1)")
    p.add_argument("--workers", type=_positive_int, metavar="N",
                   help="worker processes of the local cluster (default: the CPU count; either way at most the"
                        " number of tasks to run)")
    p.add_argument("--threads", type=_threads, default=1, metavar="N", help="OpenMP threads per task (default 1)")
    p.add_argument("--force", action="store_true", help="rerun tasks already done successfully in DIR")
    p.set_defaults(func=cmd_sweep)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wcmps`` command; returns the exit code."""
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    if not getattr(args, "command", None):
        ap.print_help(sys.stderr)
        return EXIT_USAGE
    from .errors import WcmpsError

    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except CliError as exc:
        _err(str(exc))
        return exc.code
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_INTERRUPTED
    except WcmpsError as exc:
        if args.traceback:
            traceback.print_exc()
        _err(str(exc))
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - one line, not a traceback, unless asked
        if args.traceback:
            traceback.print_exc()
        _err(f"unexpected {type(exc).__name__}: {exc}" + ("" if args.traceback else " (rerun with --traceback for details)"))
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

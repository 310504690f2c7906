"""The validation ladder: run rungs, attach provenance, write ``results/<rung>.json``.

Each rung lives in ``benchmarks/<rung>/case.py`` (installed as ``wcmps.benchmarks``) and
exposes ``NAME``, ``TITLE``, ``DESCRIPTION``, ``TARGETS``, ``inputs(level) -> dict`` (the
parameters that define its results) and ``run(level, *, results_dir, threads, progress)
-> dict`` (optionally taking ``cache``, ``budget_s`` and ``log`` too; the rung's
``runs``, ``tables``, ``plots`` and ``pareto`` entries, see ``docs/architecture.md``).
"""

from __future__ import annotations

import ast
import datetime as _dt
import enum
import hashlib
import importlib
import inspect
import json
import math
import os
import pickle
import re
import platform
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Callable, Iterable

import numpy as np

from .errors import CheckpointError, ParameterError, SimulationDiverged

if TYPE_CHECKING:
    from .simulation import Simulation

__all__ = ["Level", "default_dirs", "regenerate_command", "RUNGS", "rung_modules", "rung_module", "input_hash", "validate", "load_results", "RungResult", "RunCache"]


class Level(str, enum.Enum):
    """How much of a rung to run: ``QUICK`` for CI (minutes), ``DEFAULT`` (the committed
    report, about 4 h for the whole ladder on one thread), ``FULL`` (finer resolutions and
    larger maps; many hours)."""

    QUICK = "quick"
    DEFAULT = "default"
    FULL = "full"


def default_dirs(level: Level | str) -> tuple[Path, Path]:
    """The results and report folders ``wcmps validate`` uses for a level when none is given:
    ``results``/``reports`` for the full level, ``results/<level>``/``reports/<level>``
    otherwise (relative to the working directory)."""
    lv = Level(level)
    if lv == Level.FULL:
        return Path("results"), Path("reports")
    return Path("results") / lv.value, Path("reports") / lv.value


def regenerate_command(rung: str, level: Level | str, results_dir: str | Path, *, force: bool = True) -> str:
    """The ``wcmps validate`` command that rewrites ``results_dir/<rung>.json``: the level's
    flag, and ``--results`` (relative to the working directory where it lies inside it)
    unless the folder is the level's default; ``--force`` unless ``force`` is false (a study
    gathered from committed run entries, which ``--force`` would discard)."""
    lv = Level(level)
    cmd = f"wcmps validate {rung}" + ("" if lv == Level.DEFAULT else f" --{lv.value}")
    target = Path(results_dir).resolve()
    if target != default_dirs(lv)[0].resolve():
        try:
            shown = target.relative_to(Path.cwd().resolve()).as_posix()
        except ValueError:
            shown = target.as_posix()
        cmd += f" --results {shown}"
    return cmd + (" --force" if force else "")


#: Rung name -> module (in ladder order).
RUNGS: dict[str, str] = {
    "hydrostatic": "wcmps.benchmarks.hydrostatic.case",
    "dam_break": "wcmps.benchmarks.dam_break.case",
    "dam_break_map": "wcmps.benchmarks.dam_break_map.case",
    "open_channel": "wcmps.benchmarks.open_channel.case",
    "broad_crested": "wcmps.benchmarks.weirs.broad_crested",
    "ogee": "wcmps.benchmarks.ogee.case",
    "dahan_ghaleh": "wcmps.benchmarks.dahan_ghaleh.case",
    "performance": "wcmps.benchmarks.performance.case",
}


def rung_modules() -> dict[str, str]:
    """Rung name -> case module: :data:`RUNGS` (the ladder, in its order) and then, by name,
    every other folder of the installed ``wcmps.benchmarks`` package that has a
    ``case.py`` (a rung a user adds as ``benchmarks/<name>/case.py`` is found without being
    registered here)."""
    out = dict(RUNGS)
    known = {m.rsplit(".", 2)[-2] for m in RUNGS.values() if m.endswith(".case")}
    try:
        spec = importlib.util.find_spec("wcmps.benchmarks")  # type: ignore[attr-defined]
    except ModuleNotFoundError:
        spec = None
    for root in (spec.submodule_search_locations or []) if spec is not None else []:
        for case in sorted(Path(root).glob("*/case.py")):
            name = case.parent.name
            if name.isidentifier() and name not in out and name not in known:
                out[name] = f"wcmps.benchmarks.{name}.case"
    return out


def available_rungs() -> list[str]:
    """Rungs whose case module is installed."""
    out = []
    for name, mod in rung_modules().items():
        try:
            importlib.util.find_spec(mod)  # type: ignore[attr-defined]
        except ModuleNotFoundError:
            continue
        if importlib.util.find_spec(mod) is not None:  # type: ignore[attr-defined]
            out.append(name)
    return out


def rung_module(name: str) -> ModuleType:
    """Import a rung's case module by rung name."""
    mods = rung_modules()
    if name not in mods:
        raise ParameterError(f"unknown rung {name!r}; known: {', '.join(mods)} (a rung is a folder"
                             " benchmarks/<name>/ with a case.py, installed with the package)")
    try:
        return importlib.import_module(mods[name])
    except ModuleNotFoundError as exc:
        raise ParameterError(f"rung {name!r} is not available in this installation ({exc})") from None


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, enum.Enum):
        return o.value
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


# The Python modules whose code changes the numbers a rung produces (the CLI, report,
# io and sweep layers do not, so editing them does not make results stale).
_PHYSICS_MODULES = ("params.py", "defaults.py", "scene.py", "geometry.py", "builders.py",
                    "simulation.py", "probes.py", "reference.py", "open_boundary.py", "section_flux.py",
                    "lattice.py")


def _rung_folders(mod_file: Path) -> list[Path]:
    """The rung's own folder and the sibling benchmark folders its modules import from
    (``from ..weirs import reference``), found by parsing the imports, transitively."""
    root = mod_file.parent.parent
    seen: list[Path] = []
    todo = [mod_file.parent]
    while todo:
        folder = todo.pop()
        if folder in seen or not folder.is_dir():
            continue
        seen.append(folder)
        for f in sorted(folder.glob("*.py")):
            for node in ast.walk(ast.parse(f.read_text())):
                if isinstance(node, ast.ImportFrom) and node.level == 2 and node.module:
                    todo.append(root / node.module.split(".")[0])
    return sorted(seen)


def docstring_nodes(tree: ast.AST) -> list[ast.Expr]:
    """The statements of ``tree`` that are module, class or function docstrings."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                out.append(first)
    return out


def _docstring_starts(tree: ast.AST) -> set[tuple[int, int]]:
    """(line, column) where each module, class and function docstring begins."""
    return {(d.value.lineno, d.value.col_offset) for d in docstring_nodes(tree)}


def normalised_source(text: str) -> str:
    """Python source as the input hash sees it: comments and docstrings removed, trailing
    blanks and empty lines dropped. Editing prose (a comment, a docstring) then leaves a
    rung's results current; any change to code, constants or strings the code uses (a
    rung's ``DESCRIPTION``, a target's label) does not. Positions come from the tokenizer
    and the parser, so the result is the same on every Python this package supports."""
    import io
    import tokenize

    starts = _docstring_starts(ast.parse(text))
    drop: list[tuple[tuple[int, int], tuple[int, int]]] = []
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT or (tok.type == tokenize.STRING and tok.start in starts):
            drop.append((tok.start, tok.end))
    lines = text.splitlines()
    for (l0, c0), (l1, c1) in reversed(drop):  # spans do not overlap; cut from the end
        if l0 == l1:
            lines[l0 - 1] = lines[l0 - 1][:c0] + lines[l0 - 1][c1:]
        else:
            lines[l0 - 1] = lines[l0 - 1][:c0]
            lines[l1 - 1] = lines[l1 - 1][c1:]
            for k in range(l0, l1 - 1):
                lines[k] = ""
    return "\n".join(ln.rstrip() for ln in lines if ln.strip())


def _data_files(folder: Path) -> list[Path]:
    """The reference data a rung folder carries (``*.csv`` at any depth): its errors are
    measured against them, so they are inputs too."""
    return sorted(f for f in folder.rglob("*.csv") if "__pycache__" not in f.parts)


HASH_SCHEME = 3
"""The input-hash scheme in use (see :func:`_code_hash`)."""


def _imported_files(f: Path, root: Path) -> list[Path]:
    """The benchmark source files ``f`` imports by relative import: ``from ..weirs import
    reference`` (a module of a sibling folder, or a name of its ``__init__``), ``from
    ..weirs.steady import x``, ``from . import geometry`` and ``from .geometry import x``; a
    sibling folder's ``__init__.py`` too (importing it runs it). The absolute forms
    ``from wcmps.benchmarks.weirs import reference`` and ``import
    wcmps.benchmarks.weirs.steady`` count as the relative ones."""
    out: list[Path] = []
    prefix = "wcmps.benchmarks"
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):  # import wcmps.benchmarks.<folder>[.<module>]
            for alias in node.names:
                if alias.name.startswith(prefix + "."):
                    node = ast.ImportFrom(module=alias.name[len(prefix) + 1:], names=[], level=2)
                    break
            else:
                continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module is not None and (
                node.module == prefix or node.module.startswith(prefix + ".")):
            node = ast.ImportFrom(module=node.module[len(prefix) + 1:] or None, names=node.names, level=2)
        if not isinstance(node, ast.ImportFrom) or node.level not in (1, 2):
            continue
        if node.level == 2:
            if not node.module:  # ``from .. import weirs``: the whole folder
                for alias in node.names:
                    out.extend(sorted((root / alias.name).glob("*.py")))
                continue
            parts = node.module.split(".")
            folder = root / parts[0]
            out.append(folder / "__init__.py")
            rest = parts[1:]
        else:
            folder = f.parent
            rest = node.module.split(".") if node.module else []
        if rest:
            cands = [folder / f"{rest[0]}.py"]
        else:
            cands = [folder / f"{alias.name}.py" for alias in node.names]
            cands = [c if c.exists() else folder / "__init__.py" for c in cands]
        if all(c.exists() for c in cands):
            out.extend(cands)
        else:  # an import this reading does not resolve (a subpackage): the whole folder, as scheme 2
            out.extend(sorted(folder.glob("*.py")))
    return [g for g in out if g.exists() and not g.name.startswith("test_")]


def _rung_sources(mod_file: Path, *, scheme: int = HASH_SCHEME) -> list[tuple[Path, list[Path]]]:
    """The benchmark folders whose code a rung runs, each with the Python files of it that
    the input hash reads, folders and files in sorted order.

    ``scheme=3`` (in use): every file of the rung's own folder (not ``test_*``) and, from
    the sibling folders, only the files those import (transitively), so that editing the
    broad-crested rung (``weirs/broad_crested.py``) leaves the ogee rung, which imports
    ``weirs/reference.py`` and ``weirs/steady.py``, current. ``scheme<=2``: every file of
    every folder the rung's folder imports from (:func:`_rung_folders`)."""
    own = mod_file.parent
    if scheme <= 2:
        return [(d, [f for f in sorted(d.glob("*.py")) if not f.name.startswith("test_")])
                for d in _rung_folders(mod_file)]
    root = own.parent
    files = {f for f in own.glob("*.py") if not f.name.startswith("test_")}
    todo = sorted(files)
    while todo:
        for g in _imported_files(todo.pop(), root):
            if g not in files:
                files.add(g)
                todo.append(g)
    folders = sorted({f.parent for f in files})
    return [(d, sorted(f for f in files if f.parent == d)) for d in folders]


def _code_hash(mod: ModuleType, *, scheme: int = HASH_SCHEME) -> str:
    """Hash of the rung's package sources (with the benchmark files it imports from) and
    their folders' reference data, the physics modules and the compiled core's sources.

    ``scheme=3`` (the one in use) hashes Python files through :func:`normalised_source`,
    includes the folders' data files, and reads from a sibling folder only the files the
    rung imports (:func:`_rung_sources`); for a rung that imports no sibling file it gives
    the same hash as ``scheme=2``, which read every file of such a folder. ``scheme=1`` is the
    earlier raw-bytes hash of the Python files alone. The older schemes are kept so that
    results stored under them can be carried over when the code they were made from is
    unchanged (``scripts/migrate_input_hash.py``)."""
    from . import _core

    def src(f: Path) -> bytes:
        return f.read_bytes() if scheme == 1 else normalised_source(f.read_text(encoding="utf-8")).encode()

    h = hashlib.sha256()
    pkg = Path(__file__).parent
    for name in _PHYSICS_MODULES:
        f = pkg / name
        if f.exists():
            h.update(src(f))
    mod_file = getattr(mod, "__file__", None)
    if mod_file:
        for folder, files in _rung_sources(Path(mod_file), scheme=scheme):
            for f in files:
                h.update(src(f))
            if scheme >= 2:
                for f in _data_files(folder):
                    h.update(f.relative_to(folder).as_posix().encode() + b"\0" + f.read_bytes())
    h.update(str(getattr(_core, "core_source_hash", "unknown")).encode())
    return h.hexdigest()


def input_hash(name: str, level: Level | str, *, scheme: int = HASH_SCHEME) -> str:
    """Hash of what defines a rung's results at a level: its inputs, the code and the
    reference data (``scheme``: see :func:`_code_hash`); for a study rung whose runs another
    rung computes (``CACHE_CODE_OF``), that rung's code too."""
    from . import __version__

    mod = rung_module(name)
    lv = Level(level)
    blob = json.dumps({"rung": name, "level": lv.value, "inputs": mod.inputs(lv), "version": __version__},
                      sort_keys=True, default=_json_default)
    code = _code_hash(mod, scheme=scheme)
    other = getattr(mod, "CACHE_CODE_OF", None)  # a study whose runs another rung's code computes
    if other and other != name:
        code += _code_hash(rung_module(other), scheme=scheme)
    return hashlib.sha256((blob + code).encode()).hexdigest()


class RunCache:
    """Finished runs of one rung kept on disk, so that a long level can be assembled over
    several invocations: a rung stopped part-way (interrupted, a later run diverged, the
    machine went away) resumes at its first unfinished run, and a run shared by two levels
    (same specification) is made once.

    An entry lives in ``results_dir/runs/<rung>/`` under a key made of the run's
    specification (a JSON-able dict of what the rung passes to its run) and the rung's code
    hash (its sources, the physics modules and the compiled core: the input hash less the
    level); it is used only when both match. The thread count is not in the key: a run
    made on 1 thread is reused by an invocation on 2 (each run records its own ``threads``;
    results are deterministic for a fixed thread count, so a bitwise rerun needs the same
    count and ``--force``). ``enabled=False`` (``validate --force``) runs every run again
    and overwrites its entry; ``validate(force=True)`` first deletes the rung's entries
    (:meth:`clear`), so that a forced run stopped by its time budget leaves no old point
    for the next invocation to take. Entries are pickles written by this machine's
    runs: do not put files from elsewhere there. A truncated or unreadable entry is treated
    as missing. ``rm -r results/runs`` clears the cache.

    ``code_of``: the rung whose code computes each run, when that is not the caching rung
    itself (a study rung that only calls another rung's run function and assembles the
    records): the key then takes that rung's code hash, so editing the study's assembly
    keeps its runs. ``portable=True`` stores each entry as JSON (``<key>.json``; the record
    must be JSON-able, non-finite numbers become null) instead of a pickle: such entries can
    be committed and carried between machines, so a study of many hours can be gathered over
    several sessions.
    """

    def __init__(self, rung: str, results_dir: str | Path, *, enabled: bool = True,
                 code_of: str | None = None, portable: bool = False) -> None:
        self.rung = rung
        self.folder = Path(results_dir) / "runs" / rung
        self.enabled = enabled
        self.code_of = code_of or rung
        self.portable = portable
        self._code = _code_hash(rung_module(self.code_of))
        self.hits = 0
        self.misses = 0

    def key(self, spec: dict[str, Any]) -> str:
        blob = json.dumps({"rung": self.rung, "spec": spec}, sort_keys=True, default=_json_default)
        return hashlib.sha256((blob + self._code).encode()).hexdigest()[:24]

    def path(self, spec: dict[str, Any]) -> Path:
        return self.folder / f"{self.key(spec)}.{'json' if self.portable else 'pkl'}"

    def get(self, spec: dict[str, Any]) -> dict[str, Any] | None:
        """The stored record of a run with this specification, or None."""
        p = self.path(spec)
        if not self.enabled or not p.exists():
            return None
        try:
            if self.portable:
                entry = json.loads(p.read_text())
            else:
                with open(p, "rb") as fh:
                    entry = pickle.load(fh)
        except Exception:  # truncated or unreadable: run again
            return None
        if not isinstance(entry, dict) or entry.get("spec") != json.loads(json.dumps(spec, default=_json_default)):
            return None
        rec = entry.get("record")
        return rec if isinstance(rec, dict) else None

    def put(self, spec: dict[str, Any], record: dict[str, Any]) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        p = self.path(spec)
        entry = {"spec": json.loads(json.dumps(spec, default=_json_default)), "record": record, "rung": self.rung}
        if self.portable:
            from . import __version__

            entry = {"format": "wcmps-run-cache", "version": 1, "rung": self.rung, "code_of": self.code_of,
                     "code_hash": self._code, "spec": entry["spec"],
                     "made": {"wcmps_version": __version__, "cpu": cpu_model(),
                              "timestamp": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")},
                     "record": json_safe(record)}
            _write_atomic(p, json.dumps(entry, indent=1, sort_keys=True, default=_json_default, allow_nan=False))
            return
        tmp = p.with_suffix(".tmp")
        with open(tmp, "wb") as fh:
            pickle.dump(entry, fh, protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)

    def clear(self) -> int:
        """Delete every stored entry of this rung (all levels and code versions); returns
        how many were deleted."""
        n = 0
        if self.folder.is_dir():
            for f in self.folder.iterdir():
                if f.is_file() and f.suffix in (".json", ".pkl", ".tmp", ".part"):
                    f.unlink()
                    n += 1
        return n

    def run(self, spec: dict[str, Any], fn: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        """The stored record for ``spec`` if there is one, else ``fn()``, stored."""
        rec = self.get(spec)
        if rec is not None:
            self.hits += 1
            return rec
        self.misses += 1
        rec = fn()
        self.put(spec, rec)
        return rec


def _git_revision() -> str:
    """The short git revision (``-dirty`` with uncommitted changes) of the wcmps checkout the
    command runs in, or "unknown": outside a git checkout of wcmps (its top level's
    ``pyproject.toml`` naming the project ``wcmps``) the revision of whatever repository
    the working directory is in says nothing about the code that ran."""
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, timeout=5,
                             cwd=os.getcwd())
        if top.returncode != 0 or not _is_wcmps_checkout(Path(top.stdout.strip())):
            return "unknown"
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=os.getcwd())
        if out.returncode == 0:
            # dirty: a change to a tracked file anywhere, or an untracked file where the code
            # lives (a new rung folder or module is part of what ran; notes and scratch are not)
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                   text=True, timeout=5, cwd=os.getcwd()).stdout.strip()
            dirty = dirty or subprocess.run(
                ["git", "status", "--porcelain", "--untracked-files=all", "--", *_CODE_PATHS], capture_output=True,
                text=True, timeout=5, cwd=top.stdout.strip()).stdout.strip()
            return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return "unknown"


_CODE_PATHS = ("wcmps", "benchmarks", "csrc", "CMakeLists.txt", "pyproject.toml")
"""Where an untracked file makes a checkout's revision "-dirty" (what the package is built from)."""


def _is_wcmps_checkout(top: Path) -> bool:
    try:
        text = (top / "pyproject.toml").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    return re.search(r'(?m)^\s*name\s*=\s*"wcmps"\s*$', text) is not None


def cpu_model() -> str:
    """The processor's model name (Linux ``/proc/cpuinfo``; else ``platform.processor()``),
    with its widest vector extension (``AVX-512`` or ``AVX2``) where the CPU has one. A core built with -march=native
    (the default) vectorises for the CPU it was built on, so the last bits of every result,
    and through a chaotic flow its later digits, differ between CPU models: the same code
    reproduces its numbers bitwise on one machine, not across machines."""
    model, flags = "", ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, val = line.partition(":")
                key = key.strip()
                if key == "model name" and not model:
                    model = val.strip()
                elif key == "flags" and not flags:
                    flags = val
                if model and flags:
                    break
    except OSError:
        pass
    model = model or platform.processor() or "unknown CPU"
    fl = set(flags.split())
    simd = "AVX-512" if "avx512f" in fl else "AVX2" if "avx2" in fl else ""
    return f"{model}, {simd}" if simd else model


def provenance(name: str, level: Level, threads: int, *, input_hash_: str | None = None) -> dict[str, Any]:
    """Where and from what a rung's results come. ``input_hash_``: the hash taken before the
    rung ran (``validate`` passes it), so that the record names the code that made the
    results even if the installation changes while a long rung runs."""
    from . import __version__

    return {
        "wcmps_version": __version__,
        "git_revision": _git_revision(),
        "machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs, {platform.system()})",
        "cpu": cpu_model(),
        "python": platform.python_version(),
        "threads": threads,
        "timestamp": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "input_hash": input_hash_ if input_hash_ is not None else input_hash(name, level),
    }


@dataclass
class RungResult:
    name: str
    path: Path
    data: dict[str, Any]
    rerun: bool


def load_results(path: str | Path) -> dict[str, Any]:
    """Read a results JSON file, raising CheckpointError if it is truncated or corrupt."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise CheckpointError(f"results file {p} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"results file {p} is truncated or corrupt: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != 1 or "runs" not in data:
        raise CheckpointError(f"results file {p} is not a wcmps results file (schema 1 with runs)")
    return data


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def json_safe(o: Any) -> Any:
    """``o`` with non-finite floats replaced by None and numpy scalars and arrays by Python
    numbers and lists, so that ``json.dumps(..., allow_nan=False)`` writes standard JSON (the
    results files; the study scripts in ``scripts/`` use it too)."""
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    if isinstance(o, np.ndarray):
        return json_safe(o.tolist())
    if isinstance(o, (float, np.floating)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def write_study(path: str | Path, data: dict[str, Any]) -> None:
    """Write a study file of ``scripts/`` (``reports/studies/*.json``): standard JSON through
    :func:`json_safe`, one-space indent, atomically, its folder made if missing."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(p, json.dumps(json_safe(data), indent=1, allow_nan=False) + "\n")


def run_study(sim: "Simulation", t_end: float) -> tuple[str, float]:
    """Run a study script's simulation to ``t_end`` (no progress bar) and return its status,
    ``"ok"`` or ``"diverged: <the guard's message>"`` (the simulation keeps its last good
    state, so what was measured up to there is still written), and the wall time [s]."""
    start = time.perf_counter()
    try:
        sim.run(t_end, progress=False)
        status = "ok"
    except SimulationDiverged as err:
        status = f"diverged: {err}"
    return status, time.perf_counter() - start


def merge_study_record(path: str | Path, record: dict[str, Any], key: Callable[[dict[str, Any]], Any], *,
                       description: str, command: str, order: Callable[[dict[str, Any]], Any] | None = None,
                       cpu_summary: bool = False, fields: dict[str, Any] | None = None) -> dict[str, Any]:
    """Merge one record into a study file (a JSON object with a ``records`` list; a new file
    if there is none): the stored record with the same ``key`` is replaced, the records are
    sorted by ``order`` (left in their order if None), ``description`` and ``command`` are
    set, so are the top-level ``fields`` (the study's constants) if given, and with
    ``cpu_summary`` ``cpu`` lists the records' CPUs. Writes the file (:func:`write_study`)
    and returns what it wrote."""
    p = Path(path)
    data = json.loads(p.read_text()) if p.exists() else {"records": []}
    data["description"] = description
    data["command"] = command
    data.update(fields or {})
    k = key(record)
    data["records"] = [x for x in data["records"] if key(x) != k] + [record]
    if order is not None:
        data["records"].sort(key=order)
    if cpu_summary:
        data["cpu"] = " / ".join(sorted({str(x.get("cpu")) for x in data["records"]}))
    write_study(p, data)
    return data


def level_targets(mod: ModuleType, level: Level | str) -> list[dict[str, Any]]:
    """The rung module's ``TARGETS`` that apply at ``level``: a target may name the levels
    it applies to (``"levels"``); without that it applies at every level."""
    lv = Level(level).value
    return [t for t in mod.TARGETS if lv in t.get("levels", [x.value for x in Level])]


def validate(rungs: Iterable[str] | None = None, level: Level | str = Level.DEFAULT,
             results_dir: str | Path = "results", *, force: bool = False, threads: int = 0,
             progress: bool | None = None, log: Callable[[str], None] | None = None,
             time_budget: float | None = None) -> list[RungResult]:
    """Run rungs (all available by default; a string is one rung's name, an empty list none)
    and write ``results_dir/<rung>.json``.

    A rung whose stored result has the same input hash and level is not rerun unless
    ``force``. A rung whose ``run`` takes a ``cache`` gets a :class:`RunCache` and takes
    the runs it finished before from it (not with ``force``); the results then say how many
    (``provenance.cached_runs``). ``time_budget`` [s]: a rung whose ``run`` takes a
    ``budget_s`` (a study of many independent runs) starts no new run once that much time
    has gone and writes what it has, with ``"complete": false``; such a result is never
    "up to date", so the next invocation goes on with the missing runs. Returns one
    :class:`RungResult` per rung.
    """
    if time_budget is not None and not (isinstance(time_budget, (int, float)) and math.isfinite(time_budget)
                                        and time_budget >= 0):
        raise ParameterError(f"time_budget must be a number of seconds >= 0, got {time_budget!r}")
    lv = Level(level)
    if rungs is None:
        names = available_rungs()
    elif isinstance(rungs, str):  # one rung's name, not its letters
        names = [rungs]
    else:
        names = list(rungs)
        if not all(isinstance(n, str) for n in names):
            raise ParameterError(f"rungs must be rung names (strings) or None (all), got {rungs!r}")
    out_dir = Path(results_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "snapshots").mkdir(exist_ok=True)
    from . import _core

    nthreads = threads if threads > 0 else _core.hardware_threads()
    results = []
    for name in names:
        mod = rung_module(name)
        path = out_dir / f"{name}.json"
        h = input_hash(name, lv)
        if not force and path.exists():
            try:
                old = load_results(path)
                if (old.get("provenance", {}).get("input_hash") == h and old.get("level") == lv.value
                        and old.get("complete", True) is not False):
                    if log:
                        log(f"{name}: up to date ({path}), not rerun (use --force)")
                    results.append(RungResult(name, path, old, rerun=False))
                    continue
            except CheckpointError:
                pass
        if log:
            log(f"{name}: running ({lv.value})")
        kwargs: dict[str, Any] = {}
        if "cache" in inspect.signature(mod.run).parameters:  # a rung that keeps its runs between invocations
            kwargs["cache"] = RunCache(name, out_dir, enabled=not force, code_of=getattr(mod, "CACHE_CODE_OF", None),
                                       portable=bool(getattr(mod, "CACHE_PORTABLE", False)))
            if force:  # discard, not only skip: a budgeted forced run must not leave old points to reuse
                gone = kwargs["cache"].clear()
                if gone and log:
                    log(f"{name}: --force: {gone} stored run(s) deleted from {kwargs['cache'].folder}")
        params = inspect.signature(mod.run).parameters
        if "budget_s" in params:
            kwargs["budget_s"] = time_budget
        if "log" in params:
            kwargs["log"] = log
        t0 = time.perf_counter()
        body = mod.run(lv, results_dir=out_dir, threads=nthreads, progress=progress, **kwargs)
        elapsed = time.perf_counter() - t0  # the whole rung: its runs, studies and plots
        if "cache" in kwargs and log and kwargs["cache"].hits:
            log(f"{name}: {kwargs['cache'].hits} run(s) taken from {kwargs['cache'].folder}, "
                f"{kwargs['cache'].misses} run")
        data = {
            "schema": 1,
            "rung": name,
            "title": mod.TITLE,
            "description": mod.DESCRIPTION,
            "level": lv.value,
            "command": regenerate_command(name, lv, out_dir, force=not getattr(mod, "CACHE_PORTABLE", False)),
            "provenance": provenance(name, lv, nthreads, input_hash_=h) | {"elapsed_s": elapsed} | (
                {"cached_runs": kwargs["cache"].hits} if "cache" in kwargs else {}),
            "targets": level_targets(mod, lv),
            **body,
        }
        data = json_safe(data)
        _write_atomic(path, json.dumps(data, indent=1, default=_json_default))
        results.append(RungResult(name, path, data, rerun=True))
    return results


def evaluate_targets(data: dict[str, Any]) -> list[dict[str, Any]]:
    """Evaluate a results dict's targets: list of {**target, measured, passed}, ``passed``
    True (PASS), False (MISS) or None (n/a: the metric missing or not finite, no run to
    read it on). The rule is the report's (:func:`wcmps.report._load.evaluate_target`), so
    ``validate``'s table and the report always agree; ``measured`` is the value compared
    (the worst run's for ``where="all"``)."""
    from .report._load import evaluate_target

    runs = [r for r in data.get("runs", []) if isinstance(r, dict)]
    out = []
    for t in data.get("targets", []):
        res = evaluate_target(t, runs)
        out.append({**t, "measured": res.measured, "passed": {"PASS": True, "MISS": False}.get(res.status)})
    return out

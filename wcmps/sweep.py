"""Parameter sweeps and convergence studies: independent runs distributed by Dask.

A sweep runs one *case* (a rung name such as ``"hydrostatic"``, or the path of a Python
case file, see :func:`load_case`) once per parameter combination, each run a separate
task on a ``dask.distributed`` cluster::

    from wcmps.sweep import sweep
    table = sweep("hydrostatic", {"courant": [0.1, 0.2], "resolution": [10, 20]},
                  t_end=0.5, out_dir="sweep_out")
    print(table[["courant", "resolution", "status", "wall_s"]])

By default a :class:`distributed.LocalCluster` is started on loopback (``127.0.0.1``)
with one single-threaded worker process per core, and closed at the end; pass
``scheduler="tcp://host:port"`` to use a running cluster instead (the workers must have
wcmps installed and see ``out_dir`` and any case file under the same paths, e.g. on a
shared file system).

Each task writes its own result file ``out_dir/<NNN>_<name=value_...>.json`` (the name part
at most 80 characters, a longer one ending in a hash of the whole) atomically
(a temporary file in ``out_dir``, then ``os.replace``), whatever its outcome, and
returns its status. A failing task (a divergent parameter, an invalid value, a worker
that died) is reported in its row of the returned table and in its file; the other
tasks go on. The table (a pandas DataFrame, one row per task) is also written to
``out_dir/sweep.csv``.

Result file fields (``"format": "wcmps-sweep-task"``, ``"schema": 1``): ``case``,
``index``, ``params`` (the swept values), ``t_end``, ``max_steps``, ``code`` (the
fingerprint of :func:`case_code`), ``status`` (``ok``; ``max_steps``: the step budget ran
out before ``t_end``, the metrics are at ``time``; ``diverged``, ``error`` or ``failed``),
``error`` (message or null; for ``max_steps`` where it stopped), ``diverged_at`` (``{"step", "time"}``, for a
diverged task only), ``time`` [s]
reached, ``steps``, ``particles``, ``wall_s``, ``particle_steps_per_s``, ``threads``,
``metrics`` (at the end, or at the last good state of a diverged run:
``kinetic_energy_J_per_m``, ``potential_energy_J_per_m``, ``compression_energy_J_per_m``
(the Tait equation's, :meth:`Simulation.energies`), ``max_speed_m_per_s``,
``fluid_particles``, plus whatever the case's optional ``measure(sim)`` returns) and
``provenance`` (wcmps version, host, Python, timestamp).

Dask is needed only here: ``pip install "wcmps[sweep]"`` (it is in the ``test`` extra
too).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import importlib.util
import inspect
import itertools
import json
import math
import numbers
import os
import platform
import re
import sys
import tempfile
import time as _time
from dataclasses import dataclass, fields
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from .errors import GeometryError, ParameterError, SimulationDiverged, WcmpsError
from .params import MAX_THREADS  # the most OpenMP threads a task may ask for

if TYPE_CHECKING:  # pandas is imported where a table is made (a worker needs none)
    import pandas as pd

__all__ = ["CaseSpec", "load_case", "check_overrides", "make_simulation", "parse_value", "parse_param",
           "combinations", "run_task", "write_json_atomic", "MIN_END_TIME", "MAX_THREADS",
           "sweep", "STATUS_OK", "STATUS_DIVERGED", "STATUS_ERROR", "STATUS_FAILED",
           "STATUS_MAX_STEPS", "stopped_early"]

STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"  #: the divergence guard stopped the run (SimulationDiverged)
STATUS_ERROR = "error"        #: the case raised (invalid parameter, geometry error, bug)
STATUS_FAILED = "failed"      #: the task never returned (worker died, cluster lost)
STATUS_MAX_STEPS = "max_steps"  #: the step budget (max_steps) ran out before t_end: metrics at the time reached

MIN_END_TIME = 1e-9  #: the shortest end time [s] a case or the command line may ask for (far below any time step)


# ============================================================================ cases
@dataclass
class CaseSpec:
    """A loaded case: a rung module or a user's case file."""

    name: str
    module: ModuleType
    source: str  # "rung" or the absolute path of the case file

    @property
    def t_end(self) -> float | None:
        """The case's default end time (module attribute ``T_END``), if it has one."""
        t = getattr(self.module, "T_END", None)
        if t is None:
            return None
        try:
            v = float(t)
        except (TypeError, ValueError):
            v = math.nan
        # a number only: text such as "0.1" would convert, but is a typo in a case file
        if not isinstance(t, numbers.Real) or isinstance(t, bool) or not math.isfinite(v) or v < MIN_END_TIME:
            raise ParameterError(f"case {self.name!r}: T_END must be a positive number of seconds"
                                 f" (at least {MIN_END_TIME:g}), got {t!r}")
        return v

    @property
    def measure(self) -> Callable[[Any], Mapping[str, Any]] | None:
        """The case's ``measure(sim)``, or None. A rung's module-level ``measure`` that does
        not take one simulation (the performance rung's timing helper) is not a sweep hook."""
        m = getattr(self.module, "measure", None)
        return m if callable(m) and _takes_one_argument(m) else None


def _signature(func: Callable[..., Any] | None) -> inspect.Signature | None:
    """``func``'s signature, or None where it has none to read (a builtin, a C function)."""
    if func is None:
        return None
    try:
        return inspect.signature(func)
    except (TypeError, ValueError):
        return None


def _takes_one_argument(func: Callable[..., Any]) -> bool:
    """Whether ``func(sim)`` is a valid call (one positional argument, nothing else required)."""
    sig = _signature(func)
    if sig is None:  # no signature: assume it does
        return True
    try:
        sig.bind(object())
    except TypeError:
        return False
    return True


def _load_file(path: Path) -> ModuleType:
    path = path.resolve()
    tag = hashlib.sha1(str(path).encode()).hexdigest()[:10]
    modname = f"wcmps_case_{re.sub(r'[^0-9A-Za-z_]', '_', path.stem)}_{tag}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    if spec is None or spec.loader is None:
        raise ParameterError(f"cannot load case file {path}: not a Python file")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    try:
        spec.loader.exec_module(mod)
    except SystemExit as exc:
        sys.modules.pop(modname, None)
        raise ParameterError(f"case file {path} called sys.exit({exc.code!r}) while being imported: a case file"
                             " defines setup() (or scene and params) and runs nothing at import") from None
    except Exception as exc:
        sys.modules.pop(modname, None)
        raise ParameterError(f"case file {path} failed to import: {type(exc).__name__}: {exc}") from exc
    except BaseException:  # KeyboardInterrupt
        sys.modules.pop(modname, None)
        raise
    return mod


def load_case(case: str | os.PathLike[str]) -> CaseSpec:
    """Load a case: a rung name (``wcmps list``) or the path of a Python file.

    A case file defines either ``setup(**kwargs)`` returning a
    :class:`~wcmps.Simulation` (or a ``(scene, params)`` pair), or module-level ``scene``
    (a :class:`~wcmps.Scene`) and ``params`` (a :class:`~wcmps.SolverParams`). Optional:
    ``T_END`` (default end time [s]) and ``measure(sim) -> dict`` (metrics for sweeps).
    Raises :class:`ParameterError` for an unknown rung or a file that defines neither.
    """
    from .validation import rung_module, rung_modules

    rungs = rung_modules()
    s = os.fspath(case)
    if s in rungs:
        mod = rung_module(s)
        if not callable(getattr(mod, "setup", None)):
            cases = sorted(r for r in rungs if callable(getattr(rung_module(r), "setup", None)))
            raise ParameterError(f"rung {s!r} has no setup() function, so it is not a case to run or sweep (it"
                                 f" times or maps other runs: `wcmps validate {s}`); the rungs that are cases:"
                                 f" {', '.join(cases)}")
        return CaseSpec(s, mod, "rung")
    p = Path(s)
    if p.suffix == ".py" or os.sep in s or "/" in s:
        if p.is_dir():
            raise ParameterError(f"case {s} is a directory: give a Python case file (or a rung name)")
        if not p.is_file():
            raise ParameterError(f"case file {s} does not exist")
        mod = _load_file(p)
        has_setup = callable(getattr(mod, "setup", None))
        if not has_setup and not (hasattr(mod, "scene") and hasattr(mod, "params")):
            raise ParameterError(f"case file {s} defines neither setup() nor scene and params")
        m = getattr(mod, "measure", None)
        if m is not None and not (callable(m) and _takes_one_argument(m)):
            raise ParameterError(f"case file {s}: measure must be a function measure(sim) -> dict "
                                 "taking the finished simulation as its one argument")
        return CaseSpec(p.stem, mod, str(p.resolve()))
    raise ParameterError(f"unknown case {s!r}: give a rung name ({', '.join(rungs)}) or a path to a .py file")


def _param_fields() -> set[str]:
    from .params import SolverParams

    return {f.name for f in fields(SolverParams)} - {"extra", "spacing"}


def _field_defaults() -> dict[str, Any]:
    from dataclasses import MISSING

    from .params import SolverParams

    return {f.name: f.default for f in fields(SolverParams) if f.default is not MISSING}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _check_value_types(case: str, ov: Mapping[str, Any], setup: Callable[..., Any] | None) -> None:
    """Reject a value whose kind cannot be meant, before it reaches setup() or the core: for
    a SolverParams field (one that setup() does not declare itself), a flag that is not
    true/false, a vector that is not numbers of the field's length, a number field given
    something else (None where the field may be None); for a setup() argument with a default,
    a value of another kind than the default's: a number, a flag or text
    (``resolution=true`` would otherwise run as resolution 1)."""
    sig = _signature(setup)
    own = set(sig.parameters) if sig is not None else set()
    defaults = _field_defaults()
    for k, v in ov.items():
        if k in own or k not in defaults or k in ("threads", "extra"):
            continue
        d = defaults[k]
        if isinstance(d, bool):
            if not isinstance(v, (bool, np.bool_)):
                raise ParameterError(f"{k} is a flag: give true or false, got {v!r}")
        elif isinstance(d, tuple):
            vec = np.asarray(v, dtype=object) if isinstance(v, (tuple, list, np.ndarray)) else None
            if vec is None or vec.shape != (len(d),) or not all(_is_number(x) for x in vec):
                raise ParameterError(f"{k} is a vector of {len(d)} numbers: give it in brackets, e.g."
                                     f" {k}=[{','.join(repr(float(x)) for x in d)}], got {v!r}")
        elif (_is_number(d) or d is None) and not isinstance(d, str) and not _is_number(v) \
                and not (d is None and v is None):
            raise ParameterError(f"{k} takes a number{' (or none)' if d is None else ''}, got {v!r}")
    if sig is None:
        return
    for k, v in ov.items():
        prm = sig.parameters.get(k)
        if prm is None or prm.default is inspect.Parameter.empty or prm.default is None:
            continue
        d = prm.default
        if isinstance(d, bool):
            ok, what = isinstance(v, (bool, np.bool_)), "true or false"
        elif _is_number(d):
            ok, what = _is_number(v), "a number"
        elif isinstance(d, str):
            ok, what = isinstance(v, str), "text"
        else:
            continue
        if not ok:
            raise ParameterError(f"case {case!r}: setup() argument {k} takes {what} (its default is {d!r}),"
                                 f" got {v!r}")


def _accepts(func: Callable[..., Any]) -> tuple[set[str], bool]:
    """Keyword names a function accepts, and whether it takes **kwargs."""
    sig = _signature(func)
    if sig is None:
        return set(), True
    names = {n for n, p in sig.parameters.items()
             if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)}
    var = any(p.kind == inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values())
    return names, var


def check_overrides(case: CaseSpec, overrides: Mapping[str, Any]) -> None:
    """Raise :class:`ParameterError` for an override the case cannot take, before anything
    is built: a name that is neither a ``setup()`` argument (unless it takes ``**kwargs``)
    nor a :class:`~wcmps.SolverParams` field, or a value of the wrong kind (see
    :func:`make_simulation`)."""
    setup = getattr(case.module, "setup", None)
    setup = setup if callable(setup) else None
    if setup is not None:
        names, var = _accepts(setup)
        rest = set() if var else set(overrides) - names
    else:
        rest = set(overrides)
    unknown = sorted(rest - _param_fields())
    if unknown:
        hint = ("; spacing sets the scene's lattice, so only a setup() argument can change it (give the case"
                " a setup(spacing=...) or resolution argument)") if "spacing" in unknown else ""
        if setup is not None:
            acc = ", ".join(sorted(_accepts(setup)[0] - {"threads"}))
            use = f"use setup() arguments ({acc}) or SolverParams fields"
        else:
            use = "the case defines scene and params (no setup()), so only SolverParams fields can be set"
        raise ParameterError(f"unknown parameter(s) {', '.join(unknown)} for case {case.name!r}: {use}{hint}")
    _check_value_types(case.name, overrides, setup)


def make_simulation(case: CaseSpec | str | os.PathLike[str], overrides: Mapping[str, Any] | None = None,
                    *, threads: int | None = None) -> Any:
    """Build the :class:`~wcmps.Simulation` of a case with some parameters changed.

    ``overrides`` go to the case's ``setup()`` where it accepts them by name (or takes
    ``**kwargs``); the others must be :class:`~wcmps.SolverParams` fields and are
    applied with ``params.replace`` and a rebuild of the simulation from its scene (or
    particle set). With ``threads`` the simulation uses that many OpenMP threads: passed to
    ``setup`` when it accepts ``threads``, else set on the built simulation in place (not
    also as an override).

    A rebuild would lose what ``setup()`` added to its simulation, so it is refused
    (:class:`ParameterError`, naming the parameters ``setup()`` should accept) for one with
    inlets or outlets, callbacks, a capacity of its own, divergence settings, a state past
    step 0 or a type other than :class:`~wcmps.Simulation`.

    Raises :class:`ParameterError` before building anything for an unknown name or a value
    of the wrong kind (:func:`check_overrides`), and with the case and the overrides named
    when ``setup()`` rejects them or raises.
    """
    from .params import SolverParams
    from .scene import Scene
    from .simulation import Simulation, check_thread_count

    spec = case if isinstance(case, CaseSpec) else load_case(case)
    ov = dict(overrides or {})
    mod = spec.module
    setup = getattr(mod, "setup", None)
    if threads is not None:
        if not isinstance(threads, (int, np.integer)) or isinstance(threads, bool) or not 0 <= threads <= MAX_THREADS:
            raise ParameterError(f"threads must be an integer from 0 (all processors) to {MAX_THREADS}, got {threads!r}")
        if "threads" in ov:
            raise ParameterError("threads is set by the thread count (--threads), not as a parameter")
        threads = int(threads)
        check_thread_count(threads)  # before setup() builds anything
    check_overrides(spec, ov)
    rest: dict[str, Any] = {}
    if callable(setup):
        names, var = _accepts(setup)
        kw = {k: v for k, v in ov.items() if var or k in names}
        rest = {k: v for k, v in ov.items() if k not in kw}
        if threads is not None and (var or "threads" in names):
            kw["threads"] = threads
        given = ", ".join(f"{k}={v!r}" for k, v in ov.items())
        sig = _signature(setup)
        try:
            if sig is not None:  # no signature: let the call tell
                sig.bind(**kw)
        except TypeError as exc:
            raise ParameterError(f"case {spec.name!r}: setup() cannot be called with"
                                 f" ({', '.join(sorted(kw)) or 'no arguments'}): {exc}") from None
        try:
            obj = setup(**kw)
        except (ParameterError, GeometryError) as exc:
            if not given:
                raise
            raise type(exc)(f"case {spec.name!r} with {given}: {exc}") from exc
        except WcmpsError:
            raise
        except SystemExit as exc:  # not the exit status of wcmps (0 would read as success)
            raise ParameterError(f"case {spec.name!r}: setup({given}) called sys.exit({exc.code!r}): setup() returns"
                                 " a Simulation or raises an exception") from None
        except Exception as exc:
            hint = (": check the spelling of the parameter names (setup() arguments or SolverParams fields)"
                    if isinstance(exc, TypeError) and "unexpected keyword argument" in str(exc) else "")
            raise ParameterError(f"case {spec.name!r}: setup({given}) raised {type(exc).__name__}: {exc}{hint}") from exc
        if isinstance(obj, Simulation):
            sim = obj
        elif isinstance(obj, tuple) and len(obj) == 2 and isinstance(obj[1], SolverParams):
            sim = Simulation(obj[0], obj[1])
        else:
            raise ParameterError(f"setup() of case {spec.name!r} returned {type(obj).__name__}:"
                                 " return a Simulation or a (scene, params) pair")
    else:
        scene, params = getattr(mod, "scene"), getattr(mod, "params")
        if not isinstance(scene, Scene) or not isinstance(params, SolverParams):
            raise ParameterError(f"case {spec.name!r}: scene must be a Scene and params a SolverParams")
        sim = Simulation(scene, params)
        rest = ov
    if threads is not None and sim.params.threads != threads and not rest:
        # the thread count alone needs no rebuild: the core takes it in place, so what
        # setup() built (inlets, outlets, store, callbacks) is kept
        sim.set_threads(int(threads))
    elif rest:
        not_taken = sorted(rest)  # what setup() did not take (the thread count is not among them)
        if threads is not None:
            rest["threads"] = threads
        sim = _rebuilt(spec.name, sim, sim.params.replace(**rest), not_taken)
    return sim


def _rebuilt(case: str, sim: Any, params: Any, names: list[str]) -> Any:
    """``sim`` built anew with ``params``: only for a simulation made of a scene (or particle
    set) and parameters alone. One that ``setup()`` gave open boundaries, callbacks or other
    settings would lose them silently in a rebuild (an inlet's buffer drifting through the
    domain with nothing entering): that is refused, naming what to do instead."""
    from .simulation import DENSITY_BOUND, Simulation

    kept = []
    if type(sim) is not Simulation:
        kept.append(f"the type {type(sim).__name__}")
    if sim.step != 0:
        kept.append(f"a state at step {sim.step}")
    if getattr(sim, "inlets", ()) or getattr(sim, "outlets", ()) or list(sim.core.inlet_travel):
        kept.append("inlets or outlets")
    if sim._scheduled:
        kept.append("callbacks")
    if int(sim.core.capacity) != len(sim.particles):
        kept.append("a particle capacity")
    if sim.on_divergence is not None or sim.density_bound != DENSITY_BOUND:
        kept.append("divergence settings")
    if kept:
        raise ParameterError(f"case {case!r}: setup() does not take {', '.join(names)}, and the simulation it"
                             f" returns has {' and '.join(kept)} that a rebuild with other parameters would lose:"
                             " let setup() accept them (for instance **overrides passed on to its SolverParams)")
    return Simulation(sim.scene if sim.scene is not None else sim.particles, params)


# ============================================================================ parameters
_TRUE = ("true", "yes", "on")
_FALSE = ("false", "no", "off")


def parse_value(text: str) -> Any:
    """``"3"`` -> 3, ``"0.2"`` -> 0.2, ``"true"`` / ``"yes"`` / ``"on"`` -> True (``false``,
    ``no``, ``off`` -> False), ``"none"`` -> None, ``"[0,-9.81]"`` -> ``(0, -9.81)`` (a
    vector, brackets or parentheses), else the string."""
    t = text.strip()
    low = t.lower()
    if low in _TRUE or low in _FALSE:
        return low in _TRUE
    if low in ("none", "null"):
        return None
    if len(t) >= 2 and (t[0], t[-1]) in (("[", "]"), ("(", ")")):
        items = _split_top(t[1:-1])
        if any(not x.strip() for x in items):
            raise ParameterError(f"empty item in the vector {text!r}")
        return tuple(parse_value(x) for x in items)
    for conv in (int, float):
        try:
            return conv(t)
        except ValueError:
            pass
    return t


def parse_param(text: str) -> tuple[str, list[Any]]:
    """``"courant=0.1,0.2"`` -> ``("courant", [0.1, 0.2])``."""
    name, sep, vals = text.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier() or not vals.strip():
        raise ParameterError(f"--param must look like NAME=VALUE[,VALUE...], got {text!r}")
    items = _split_top(vals)
    if any(not v.strip() for v in items):
        raise ParameterError(f"--param {text!r} has an empty value: give NAME=V1,V2,... with no empty item")
    return name, [parse_value(v) for v in items]


def _split_top(text: str) -> list[str]:
    """Split on the commas outside brackets and parentheses (``"[0,-1],[0,-2]"`` -> two
    items); unbalanced brackets are an error."""
    items, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
            if depth < 0:
                raise ParameterError(f"unbalanced brackets in {text!r}")
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    if depth != 0:
        raise ParameterError(f"unbalanced brackets in {text!r}")
    items.append(cur)
    return items


def combinations(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """All combinations of a parameter grid (the Cartesian product, first key slowest).
    Raises ParameterError for a grid that is not a mapping of parameter names to lists."""
    if not isinstance(grid, Mapping):
        raise ParameterError(f"the grid must be a mapping of parameter names to lists of values, e.g."
                             f" {{'courant': [0.1, 0.2]}}, got {type(grid).__name__}")
    keys = list(grid)
    for k in keys:
        if not isinstance(k, str):
            raise ParameterError(f"grid keys must be parameter names (strings), got {k!r}")
        if isinstance(grid[k], (str, bytes)) or not isinstance(grid[k], Iterable):
            raise ParameterError(f"grid values of {k!r} must be a list of values")
    return [dict(zip(keys, vals)) for vals in itertools.product(*(list(grid[k]) for k in keys))]


# ============================================================================ one task
def _slug(params: Mapping[str, Any]) -> str:
    """The parameters as a file-name part: at most 80 characters, the tail of a longer one
    replaced by a hash of the whole, so tasks that differ late in a long list of
    parameters still get different names."""
    s = "_".join(f"{k}={v}" for k, v in params.items())
    s = re.sub(r"[^0-9A-Za-z=.+-]+", "_", s).strip("_")
    if len(s) > 80:
        s = s[:71] + "-" + hashlib.sha256(s.encode()).hexdigest()[:8]
    return s or "default"


def _jsonable(o: Any) -> Any:
    if isinstance(o, Mapping):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        f = float(o)
        return f if math.isfinite(f) else None
    if o is None or isinstance(o, str):
        return o
    return str(o)


def _chmod_as_created(path: str | os.PathLike[str]) -> None:
    """Give a mkstemp file (mode 0600) the mode a plain open() would (0666 less the umask),
    so results on a shared folder are readable by others as the VTU and HDF5 files are."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


@contextlib.contextmanager
def _replaced_atomically(path: Path) -> Iterator[str]:
    """A temporary file next to ``path`` (with the mode a plain open() gives) for the body to
    write, renamed over ``path`` when the body returns and removed when it raises: ``path`` is
    always either the old file or the whole new one."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        _chmod_as_created(tmp)
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_json_atomic(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write JSON to a temporary file next to ``path``, fsync it, then rename it over ``path``."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with _replaced_atomically(p) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        json.dump(_jsonable(data), fh, indent=1, allow_nan=False)
        fh.flush()
        os.fsync(fh.fileno())
    return p


def _metrics(sim: Any) -> dict[str, Any]:
    """The metrics every task records (a case's ``measure()`` adds its own in run_task)."""
    from .scene import Kind

    k = sim.view("kind") == Kind.FLUID
    e = sim.energies()
    sp = np.hypot(sim.view("u")[k], sim.view("v")[k])
    return {"kinetic_energy_J_per_m": e["kinetic"], "potential_energy_J_per_m": e["potential"],
            "compression_energy_J_per_m": e["compression"],
            "max_speed_m_per_s": float(sp.max()) if len(sp) else math.nan, "fluid_particles": int(k.sum())}


def _provenance() -> dict[str, Any]:
    from . import __version__

    return {"wcmps_version": __version__, "host": platform.node(), "python": platform.python_version(),
            "timestamp": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}


def stopped_early(sim: Any, t_end: float, max_steps: int | None) -> str | None:
    """After ``sim.run(t_end, max_steps=max_steps)``: why it stopped before ``t_end`` (the
    step budget ran out), or None when it reached it."""
    if sim.time < t_end * (1 - 1e-12):
        return f"stopped after {max_steps} steps at t = {sim.time:.6g} s, before t_end = {t_end:g} s"
    return None


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one sweep task and write its result file; never raises for a case failure.

    ``task`` keys: ``case`` (rung name or absolute file path), ``index``, ``params``,
    ``t_end``, ``max_steps`` (or None), ``threads``, ``path`` (the result file).
    Returns the result dict written to ``path``.
    """
    params = dict(task["params"])
    res: dict[str, Any] = {
        "format": "wcmps-sweep-task", "schema": 1, "case": task["case"], "index": int(task["index"]),
        "params": params, "t_end": float(task["t_end"]), "max_steps": task.get("max_steps"),
        "code": task.get("code"), "status": STATUS_OK, "error": None, "time": None, "steps": 0, "particles": None, "wall_s": 0.0,
        "particle_steps_per_s": None, "threads": None, "metrics": {}, "provenance": _provenance(),
    }
    sim = None
    spec = None
    w0 = _time.perf_counter()
    try:
        spec = load_case(task["case"])
        sim = make_simulation(spec, params, threads=task.get("threads"))
        res["particles"] = sim.n_active
        res["threads"] = sim.threads
        sim.run(float(task["t_end"]), max_steps=task.get("max_steps"), progress=False)
        stopped = stopped_early(sim, float(task["t_end"]), task.get("max_steps"))
        if stopped:
            res["status"], res["error"] = STATUS_MAX_STEPS, stopped
    except SimulationDiverged as exc:
        res["status"] = STATUS_DIVERGED
        res["error"] = str(exc)
        res["diverged_at"] = {"step": exc.step, "time": exc.time}
    except Exception as exc:  # noqa: BLE001 - reported per task, the sweep goes on
        res["status"] = STATUS_ERROR
        res["error"] = f"{type(exc).__name__}: {exc}" if not isinstance(exc, WcmpsError) else str(exc)
    except SystemExit as exc:  # a callback of the case: this task failed, the sweep goes on
        res["status"] = STATUS_ERROR
        res["error"] = f"the case called sys.exit({exc.code!r}) during the run"
    res["wall_s"] = _time.perf_counter() - w0
    if sim is not None:
        res["time"] = sim.time
        res["steps"] = sim.step
        res["particle_steps_per_s"] = sim.stats.particle_steps_per_s
        try:
            res["metrics"] = _metrics(sim)
            measure = spec.measure if spec is not None else None
            if measure is not None:
                # the case's own metrics on top; if they fail, the built-in ones are kept
                res["metrics"].update(dict(measure(sim)))
        except Exception as exc:  # noqa: BLE001
            if res["status"] == STATUS_OK:
                res["status"] = STATUS_ERROR
                res["error"] = f"measure() failed: {type(exc).__name__}: {exc}"
    write_json_atomic(task["path"], res)
    return _jsonable(res)


# ============================================================================ the sweep
def _row(res: Mapping[str, Any], keys: Sequence[str], path: Path | None) -> dict[str, Any]:
    """The table row of a task's result; ``file`` is the result file's name, relative to the
    sweep folder that holds it (the table stays right when the folder is moved)."""
    row: dict[str, Any] = {"index": res["index"]}
    for k in keys:
        row[k] = res.get("params", {}).get(k)
    row.update({"status": res["status"], "time_s": res.get("time"), "steps": res.get("steps"),
                "particles": res.get("particles"), "wall_s": res.get("wall_s"),
                "particle_steps_per_s": res.get("particle_steps_per_s")})
    metrics = res.get("metrics")
    for k, v in (metrics.items() if isinstance(metrics, Mapping) else ()):
        name = str(k)
        if name in row or name in ("error", "file"):  # a metric named like a column: prefixed
            name = f"metric_{name}"
        row[name] = math.nan if v is None else v  # null in the file (a NaN metric, a dry probe)
    row.update({"error": res.get("error"), "file": Path(path).name if path is not None else None})
    return row


def _task_line(task: Mapping[str, Any], res: Mapping[str, Any]) -> str:
    """One line on a finished task: index, parameters, status, wall time (and the error)."""
    wall = res.get("wall_s")
    line = f"task {task['index']} {task['params']}: {res['status']}"
    if isinstance(wall, (int, float)) and math.isfinite(wall):
        line += f" in {wall:.1f} s"
    if res["status"] != STATUS_OK and res.get("error"):
        line += f": {res['error']}"
    return line


def _write_table(rows: Mapping[int, Mapping[str, Any]], out: Path) -> pd.DataFrame:
    """The table of ``rows`` (by index), written atomically to ``out/sweep.csv``."""
    import pandas as pd

    table = pd.DataFrame([rows[i] for i in sorted(rows)])
    last = [c for c in ("error", "file") if c in table]  # after the metrics, whichever task has them
    table = table[[c for c in table.columns if c not in last] + last]
    for col in ("steps", "particles"):
        if col in table:
            table[col] = table[col].astype("Int64")
    with _replaced_atomically(out / "sweep.csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


def _trial_builds(spec: CaseSpec, combos: Sequence[Mapping[str, Any]], threads: int) -> None:
    """In the caller, before a cluster starts: for each set of swept names, build the
    simulations of its combinations in order until one builds, so that a name the case
    cannot take (one a ``setup()`` with ``**kwargs`` passes on and fails on) or a
    simulation that cannot be rebuilt with a SolverParams field (:func:`make_simulation`)
    is an error now (the first combination's), not an error in every task. A value that
    fails for its own sake (``courant=1.5``) beside one that builds stays that task's
    error, whatever the order of the values; a sweep none of whose combinations builds is
    refused."""
    groups: dict[frozenset[str], list[Mapping[str, Any]]] = {}
    for c in combos:
        groups.setdefault(frozenset(c), []).append(c)
    for group in groups.values():
        first: Exception | None = None
        for c in group:
            try:
                make_simulation(spec, c, threads=threads)
                break
            except (WcmpsError, TypeError, ValueError) as exc:
                first = first or exc
        else:
            assert first is not None  # a group holds at least one combination
            raise first


def case_code(spec: CaseSpec) -> str:
    """A fingerprint of the code a case's runs depend on: the physics modules and the compiled
    core (as the validation input hash reads them), the wcmps version, and the case itself
    (a rung's sources and data, or the case file's bytes) and this module. A stored sweep
    result is reused only under the same fingerprint, so editing a case file or upgrading
    wcmps reruns it. Not covered: local modules a case file imports, and, with a remote
    scheduler, the workers' own installation (the fingerprint is the caller's): use
    ``force=True`` after changing those."""
    from types import SimpleNamespace

    from . import __version__
    from .validation import _code_hash

    h = hashlib.sha256(__version__.encode())
    h.update(Path(__file__).read_bytes())  # the task runner and its metrics
    if spec.source == "rung":
        h.update(_code_hash(spec.module).encode())
    else:
        h.update(_code_hash(SimpleNamespace()).encode())  # type: ignore[arg-type]
        h.update(Path(spec.source).read_bytes())
    return h.hexdigest()


def _task_files(out: Path) -> dict[Path, dict[str, Any]]:
    """The sweep task files in ``out`` (``NNN_<params>.json`` of format wcmps-sweep-task)."""
    found: dict[Path, dict[str, Any]] = {}
    # (*.json.moving: a task file a resumed sweep was renumbering when it stopped)
    for q in sorted([*out.glob("[0-9][0-9][0-9]_*.json"), *out.glob("[0-9][0-9][0-9]_*.json.moving")]):
        try:
            old = json.loads(q.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(old, dict) and old.get("format") == "wcmps-sweep-task":
            found[q] = old
    return found


def _same_task(old: Mapping[str, Any], task: Mapping[str, Any]) -> bool:
    return (old.get("format") == "wcmps-sweep-task" and old.get("status") in (STATUS_OK, STATUS_MAX_STEPS)
            and old.get("case") == task["case"] and old.get("params") == _jsonable(task["params"])
            and old.get("t_end") == float(task["t_end"]) and old.get("max_steps") == task.get("max_steps")
            and old.get("code") is not None and old.get("code") == task.get("code"))


def sweep(case: str | os.PathLike[str], grid: Mapping[str, Sequence[Any]] | None = None, *,
          t_end: float | None = None, out_dir: str | os.PathLike[str] = "sweep",
          combos: Sequence[Mapping[str, Any]] | None = None, scheduler: str | None = None,
          client: Any = None, n_workers: int | None = None, threads: int = 1, max_steps: int | None = None,
          force: bool = False, progress: bool | None = None,
          log: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Run ``case`` once per parameter combination on a Dask cluster.

    Args:
        case: a rung name or the path of a case file (see :func:`load_case`).
        grid: ``{name: [values]}``; every combination is run (see :func:`combinations`).
        t_end: end time of each run [s] (default: the case's ``T_END``).
        out_dir: where the result files and ``sweep.csv`` go.
        combos: an explicit list of combinations instead of (or after) the grid's.
        scheduler: address of a running scheduler (``tcp://host:port``); default: a
            LocalCluster on 127.0.0.1 with ``n_workers`` (default: the CPU count, at
            most the number of tasks) single-threaded worker processes.
        client: an existing ``distributed.Client`` to use (then ``scheduler`` is ignored).
        threads: OpenMP threads per task (default 1: one task per core).
        max_steps: step budget of each run (None: no limit).
        force: rerun every task. Without it a task is not rerun when its result file
            holds a successful ("ok") run of the same case, parameters, ``t_end`` and
            ``max_steps`` under the same code (:func:`case_code`: an edited case file, rung
            or core, or another wcmps version, reruns it), or one that stopped on that same
            step budget ("max_steps"); failed, diverged and errored tasks are always rerun.
        progress: a tqdm bar (default: when stderr is a terminal).
        n_workers: worker processes of the local cluster (default: the CPU count; either way at most
            the number of tasks); not used with ``scheduler`` or ``client``.
        log: called with progress messages: the cluster start, the tasks reused, and one
            line per finished task (index, parameters, status, wall time and any error):
            every task when no progress bar shows, else the tasks that did not end "ok".

    Returns a DataFrame with one row per task: ``index``, the swept parameters,
    ``status``, ``time_s``, ``steps``, ``particles``, ``wall_s``,
    ``particle_steps_per_s``, the task's ``metrics`` (one column each, named as in the
    result file, ``metric_<name>`` where the name is already a column; NaN where a task
    has none or a metric was not finite), ``error``, ``file`` (the result file's name in
    ``out_dir``).
    ``sweep.csv`` holds the same table; when reused tasks are renumbered (a grid extended
    or reordered) it is rewritten at once with the tasks done so far, so an interrupted
    sweep never leaves a table naming files that have moved. Raises :class:`ParameterError`, before
    any cluster starts and before ``out_dir`` is made, for an unknown case, a missing or
    non-positive ``t_end``, a bad ``max_steps`` or ``threads``, an empty sweep or a
    parameter the case cannot take (:func:`check_overrides`: an unknown name, a value of
    the wrong kind; then trial builds of each set of swept names' combinations until one
    builds, which catch a name a ``setup(**kwargs)`` fails on and a simulation that
    cannot be rebuilt: the first combination's error when none builds); ``OSError`` when ``out_dir`` cannot be made or written (a file:
    ``NotADirectoryError``). Task failures do not raise.
    """
    spec = load_case(case)  # fail early, in the caller, on an unknown case
    case_id = spec.name if spec.source == "rung" else spec.source
    todo = combinations(grid) if grid else []
    if combos is not None and (isinstance(combos, (str, bytes, Mapping)) or not isinstance(combos, Iterable)):
        raise ParameterError(f"combos must be a list of parameter mappings, got {type(combos).__name__}"
                             " (wrap a single combination in [...])")
    for c in combos or []:
        if not isinstance(c, Mapping) or not all(isinstance(k, str) for k in c):
            raise ParameterError(f"each combination must be a mapping of parameter names to values, got {c!r:.80}")
    todo += [dict(c) for c in (combos or [])]
    if not todo:
        raise ParameterError("the sweep is empty: give a grid (--param NAME=V1,V2) or combinations")
    if t_end is None:
        if spec.t_end is None:
            raise ParameterError(f"case {spec.name!r} defines no T_END: give the sweep an end time (t_end=, --t-end,"
                                 f" at least {MIN_END_TIME:g} s)")
        t_end = spec.t_end
    t_num = t_end if _is_number(t_end) else math.nan
    if not math.isfinite(float(t_num)) or float(t_num) < MIN_END_TIME:
        raise ParameterError(f"the sweep needs a positive end time t_end (--t-end, at least {MIN_END_TIME:g} s);"
                             f" got {t_end!r}")
    if max_steps is not None and (not isinstance(max_steps, (int, np.integer)) or isinstance(max_steps, bool)
                                  or max_steps < 0):
        raise ParameterError(f"max_steps must be an integer >= 0 or None, got {max_steps!r}")
    if not isinstance(threads, (int, np.integer)) or isinstance(threads, bool) or not 0 <= threads <= MAX_THREADS:
        raise ParameterError(f"threads per task must be an integer from 0 to {MAX_THREADS}, got {threads!r}")
    threads = int(threads)
    if n_workers is not None and (not isinstance(n_workers, (int, np.integer)) or isinstance(n_workers, bool)
                                  or n_workers < 1):
        raise ParameterError(f"n_workers must be an integer >= 1 or None (the CPU count), got {n_workers!r}")
    for c in todo:  # in the caller, before a cluster starts: a bad name or value fails every task alike
        if "threads" in c:
            raise ParameterError("threads is set by the thread count per task (--threads), not swept")
        check_overrides(spec, c)
    _trial_builds(spec, todo, threads)
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out_dir} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    fd, probe = tempfile.mkstemp(prefix=".sweep-write-test.", dir=out)  # OSError now, not after the runs
    os.close(fd)
    os.unlink(probe)
    keys: list[str] = []
    for c in todo:
        keys += [k for k in c if k not in keys]
    code = case_code(spec)
    tasks: list[dict[str, Any]] = []
    for i, c in enumerate(todo):
        tasks.append({"case": case_id, "index": i, "params": c, "t_end": float(t_end), "max_steps": max_steps,
                      "threads": threads, "code": code, "path": str(out / f"{i:03d}_{_slug(c)}.json")})

    rows: dict[int, dict[str, Any]] = {}
    pending = []
    renumbered = False
    done = {} if force else _task_files(out)  # finished task files, whatever index they were written under
    moves: list[tuple[dict[str, Any], Path, dict[str, Any]]] = []
    for t in tasks:
        p = Path(t["path"])
        found = None
        if p in done and _same_task(done[p], t):
            found = p
        else:  # a grid extended or reordered: the same task under another index
            found = next((q for q, old in done.items() if _same_task(old, t)), None)
        if found is None:
            pending.append(t)
        elif found == p:
            rows[t["index"]] = _row(done.pop(found), keys, p)
        else:
            moves.append((t, found, done.pop(found)))
    # Renumbered with this sweep's order in two phases: every moving file aside first, then
    # each to its new name. Moved one by one, a file could land on the name of one still to
    # move (a reordered grid, or two names alike) and delete it.
    staged = []
    for t, found, old in moves:
        fd, name = tempfile.mkstemp(prefix=Path(t["path"]).name + ".", suffix=".json.moving", dir=out)
        os.close(fd)
        aside = Path(name)  # a name of its own: a leftover .moving file is never overwritten
        os.replace(found, aside)
        staged.append((t, aside, old))
    for t, aside, old in staged:
        p = Path(t["path"])
        os.replace(aside, p)
        old = {**old, "index": t["index"]}  # and the index it holds with it
        write_json_atomic(p, old)
        renumbered = True
        rows[t["index"]] = _row(old, keys, p)
    if log and len(pending) < len(tasks):
        log(f"{len(tasks) - len(pending)} of {len(tasks)} tasks already done in {out}, not rerun (force=True, or --force on the command line, reruns them)")
    if renumbered:  # the old sweep.csv names files that have moved: the tasks done so far, before any runs
        _write_table(rows, out)

    if pending:
        try:
            _run_on_cluster(pending, rows, keys, scheduler=scheduler, client=client, n_workers=n_workers,
                            progress=progress, log=log)
        except BaseException:  # an interrupt (Ctrl-C) or a lost cluster: the table of the tasks finished so far
            if rows:
                try:
                    _write_table(rows, out)
                    if log:
                        log(f"{out / 'sweep.csv'}: the {len(rows)} of {len(tasks)} tasks finished so far (the same"
                            " command runs the others)")
                except OSError:
                    pass
            raise
    return _write_table(rows, out)


def _run_on_cluster(pending: list[dict[str, Any]], rows: dict[int, dict[str, Any]], keys: list[str], *,
                    scheduler: str | None, client: Any, n_workers: int | None, progress: bool | None,
                    log: Callable[[str], None] | None) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:  # pragma: no cover - depends on the installation
        raise ParameterError('sweeps need dask.distributed: pip install "wcmps[sweep]"') from None

    cluster = None
    own_client = client is None
    try:
        if client is None:
            if scheduler:
                if log:
                    log(f"connecting to the scheduler at {scheduler}")
                try:
                    client = Client(scheduler, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            else:
                n = n_workers or os.cpu_count() or 1
                n = max(1, min(int(n), len(pending)))
                if log:
                    log(f"starting a local Dask cluster on 127.0.0.1 with {n} worker process(es)")
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None)
                client = Client(cluster)
        futures = {}
        for t in pending:
            f = client.submit(run_task, t, pure=False, key=f"wcmps-sweep-{t['index']}-{os.urandom(4).hex()}")
            futures[f] = t
        if progress is None:
            progress = sys.stderr.isatty()
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=len(futures), unit="task", desc="sweep")
        try:
            for f in as_completed(list(futures)):
                t = futures[f]
                try:
                    res = f.result()
                    path: Path | None = Path(t["path"])
                except Exception as exc:  # noqa: BLE001 - the task never returned: record it
                    res = {"format": "wcmps-sweep-task", "schema": 1, "case": t["case"], "index": t["index"],
                           "params": t["params"], "t_end": t["t_end"], "max_steps": t["max_steps"],
                           "code": t.get("code"), "status": STATUS_FAILED, "error": f"{type(exc).__name__}: {exc}", "time": None,
                           "steps": None, "particles": None, "wall_s": None, "particle_steps_per_s": None,
                           "threads": t["threads"], "metrics": {}, "provenance": _provenance()}
                    try:
                        path = write_json_atomic(t["path"], res)
                    except OSError:
                        path = None
                rows[t["index"]] = _row(res, keys, path)
                if bar is not None:
                    bar.update(1)
                if log and (bar is None or res["status"] != STATUS_OK):  # no bar (a log): every task
                    log(_task_line(t, res))
        finally:
            if bar is not None:
                bar.close()
    finally:
        if own_client and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

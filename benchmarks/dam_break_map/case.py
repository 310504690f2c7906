"""Dam-break stability map: the issue's grid of Courant number, c0/U and re/l0 (issue 3).

Physics
    The dam break of the ``dam_break`` rung (column a x 2a, a = 0.146 m, in a tank 4a wide;
    its ``run_one``, unchanged), run to T = t sqrt(2g/a) = 6, through the impact on the right
    wall and the run-up, once for every point of the grid

        Courant number  0.1, 0.2, 0.3, 0.4, 0.5
        c0 / U          10, 15, 20, 30          (U = sqrt(2 g 2a) = 2.39 m/s)
        re / l0         2.1, 3.1, 4.0

    at a/l0 = 40: 60 runs, everything else at the solver defaults (the ladder default is
    Courant 0.2, c0/U = 15, re/l0 = 3.1). The ``dam_break`` rung carries a reduced map (21
    points at a/l0 = 20) at its default level; this rung is the issue's full grid.

Measurements (per point, from ``dam_break.run_one``)
    stable, diverged_T, diverged_reason   whether the run reached T = 6; if not, when and why
                     the divergence guard stopped it (the solver's SimulationDiverged reason)
    front_error_mm   mean relative deviation of the surge front from Martin & Moyce Table 2
                     (no time shift), height_error_mm against Table 6 (no Koshizuka & Oka or
                     Lethe comparison: see ``dam_break.RELEASE_POINT_FIELDS``)
    wall_p_hf_rms_rel  RMS of the high-frequency part of the right-wall probe / (rho g 2a):
                     the pressure noise
    wall_p_peak_rel, energy_growth, steps, wall_s, particles  as in the dam_break rung
    neighbours_stable  (default point only) the fraction of the grid points one step from
                     the default in any of the three parameters (the 3 x 3 x 3 box around
                     it: 26 points) that are stable: the default's margin

Reference
    Issue 3: "the default parameters must sit well inside the stable region"; read here as:
    the default and all 26 neighbours of it in the grid stable.

Runtime
    The runs are independent: ``--threads N`` runs N of them at once, each on one thread
    (so every point is the same deterministic one-thread run whatever N is). quick: 3
    points at a/l0 = 10 to T = 5, seconds. default and full: the 60 points at a/l0 = 40,
    about 4 h of one core of the 2.0 GHz Xeon VM (the 60 points: 14669 s, 36-1109 s a
    point; diverging points stop early), likely about 1 h on the AMD EPYC VM. Each
    finished point is kept as a JSON entry in ``results/runs/dam_break_map/``
    (``RunCache``, portable, keyed by the dam_break rung's code), which is committed, so the map can be gathered over several
    sessions: ``wcmps validate dam_break_map --time-budget S`` starts no new point after S
    seconds and writes the map with what it has (``complete`` false, the missing points
    listed); the next invocation runs only the missing points.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from wcmps.defaults import DEFAULTS
from wcmps.validation import Level, RunCache

from ..dam_break import case as db

NAME = "dam_break_map"
TITLE = "Dam-break stability map (Courant x c0/U x re/l0)"
CACHE_CODE_OF = "dam_break"   #: each point is the dam_break rung's run: keyed by that rung's code
CACHE_PORTABLE = True          #: JSON entries, committed, so the map can be gathered over sessions
COURANT = (0.1, 0.2, 0.3, 0.4, 0.5)
SOUND = (10.0, 15.0, 20.0, 30.0)
KERNEL = (2.1, 3.1, 4.0)
DEFAULT_POINT = (DEFAULTS["courant"], DEFAULTS["sound_speed_factor"], DEFAULTS["re_ratio"])
RUNTIME = {"quick": "~15 s", "default": "~1 h of 1 EPYC core, ~4 h of 1 Xeon core (resumable)", "full": "as default"}
DESCRIPTION = (
    "The dam break of the dam_break rung (column a x 2a, a = 0.146 m, tank 4a wide) run to T = 6 (through the "
    "impact on the right wall) for every point of the issue's grid: Courant 0.1 to 0.5, c0/U = 10, 15, 20, 30 "
    "(U = sqrt(2 g 2a)) and re/l0 = 2.1, 3.1, 4.0, at a/l0 = 40 (60 runs, one thread each). A point is stable "
    "when it reaches T = 6; a diverged point records when and why the solver's divergence guard stopped it. Front "
    "error against Martin & Moyce Table 2 (no time shift) and the right-wall pressure noise (RMS of the "
    "high-frequency part / rho g 2a) per point. The default (Courant 0.2, c0/U = 15, re/l0 = 3.1) has margin when "
    "all 26 grid points one step from it are stable.")


def description(level: Level) -> str:
    """DESCRIPTION as it reads for ``level``: the quick level runs a few points of the grid
    at a coarser resolution and an earlier end time, and says so."""
    if level != Level.QUICK:
        return DESCRIPTION
    g = _grid(level)
    return (DESCRIPTION
            .replace("for every point of the issue's grid", "for a few points of the issue's grid")
            .replace("run to T = 6 (through the impact on the right wall)", f"run to T = {g['T_end']:g} (the impact on "
                     "the right wall)")
            .replace("at a/l0 = 40 (60 runs, one thread each)", f"at a/l0 = {g['resolution']} (the quick level: "
                     f"{len(g['points'])} of the grid's 60 points, one thread each)")
            .replace("when it reaches T = 6", f"when it reaches T = {g['T_end']:g}")
            .replace("has margin when all 26 grid points one step from it are stable",
                     "has margin, at this level, when the other points run are stable"))


def label(courant: float, factor: float, rer: float) -> str:
    """The run label of a grid point, e.g. ``C=0.2 c0/U=15 re/l0=3.1``."""
    return f"C={courant:g} c0/U={factor:g} re/l0={rer:g}"


_DEFAULT_LABEL = label(*DEFAULT_POINT)
TARGETS = [
    {"metric": "stable", "op": "==", "value": 1, "where": _DEFAULT_LABEL, "label": "the default point is stable"},
    {"metric": "neighbours_stable", "op": "==", "value": 1.0, "where": _DEFAULT_LABEL,
     "label": "every grid point one step from the default is stable (margin)"},
    {"metric": "complete", "op": "==", "value": 1, "where": _DEFAULT_LABEL, "label": "the whole grid has been run"},
]


def _grid(level: Level) -> dict[str, Any]:
    """Resolution, T_end and the points in the order they run: the default kernel first,
    around the default c0/U, each line from the largest Courant (the cheapest) down."""
    if level == Level.QUICK:
        pts = [DEFAULT_POINT, (0.5, 10.0, 2.1), (0.3, 20.0, 4.0)]
        return {"resolution": 10, "T_end": 5.0, "points": pts}
    pts = [(c, f, r) for r in (3.1, 2.1, 4.0) for f in (15.0, 10.0, 20.0, 30.0) for c in sorted(COURANT, reverse=True)]
    return {"resolution": 40, "T_end": 6.0, "points": pts}


def inputs(level: Level) -> dict[str, Any]:
    g = _grid(level)
    return {"grid": {k: (list(map(list, v)) if k == "points" else v) for k, v in g.items()},
            "default_point": list(DEFAULT_POINT), "dam_break": db.inputs(Level.QUICK)["params"]}


def _spec(point: tuple[float, float, float], resolution: int, t_end: float) -> dict[str, Any]:
    c, f, r = point
    return {"resolution": resolution, "T_end": t_end, "courant": c, "sound_speed_factor": f, "re_ratio": r}


def run_point(spec: dict[str, Any]) -> dict[str, Any]:
    """One grid point on one thread: the dam_break run's public record (no series), less the
    comparisons a stability record does not carry (``dam_break.RELEASE_POINT_FIELDS``)."""
    r = db.run_one(spec["resolution"], spec["T_end"], threads=1, progress=False, courant=spec["courant"],
                   sound_speed_factor=spec["sound_speed_factor"], re_ratio=spec["re_ratio"])
    return {k: v for k, v in r.items() if not k.startswith("_") and k not in db.RELEASE_POINT_FIELDS}


def rederive(result: dict[str, Any]) -> dict[str, Any]:
    """A stored map of the code before 2026-12-25 as the current code writes it from the same
    runs: its records lose ``dam_break.RELEASE_POINT_FIELDS``, which counted the reference's
    release point and cannot be recomputed without a series (``scripts/carry_over_equivalent.py
    --rederive`` checks on the quick level that this gives what a rerun gives, bitwise).
    Changes ``result`` in place and returns it."""
    for r in result.get("runs", []):
        for k in db.RELEASE_POINT_FIELDS:
            r.pop(k, None)
    return result


def _neighbours(point: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """Grid points one step from ``point`` in any of the three axes (the 3 x 3 x 3 box)."""
    axes = (COURANT, SOUND, KERNEL)
    idx = [ax.index(v) for ax, v in zip(axes, point)]
    out = []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            for dk in (-1, 0, 1):
                if di == dj == dk == 0:
                    continue
                ii = (idx[0] + di, idx[1] + dj, idx[2] + dk)
                if all(0 <= i < len(ax) for i, ax in zip(ii, axes)):
                    out.append(tuple(ax[i] for i, ax in zip(ii, axes)))
    return out  # type: ignore[return-value]


def _gather(specs: list[dict[str, Any]], *, workers: int, cache: RunCache | None, budget_s: float | None,
            log: Callable[[str], None] | None) -> dict[int, dict[str, Any]]:
    """Records by point index: from the cache, else run (``workers`` at once), stored as
    each finishes; no new point starts once ``budget_s`` is spent."""
    t0 = time.perf_counter()
    done: dict[int, dict[str, Any]] = {}
    todo = []
    for i, s in enumerate(specs):
        rec = cache.get(s) if cache is not None else None
        if rec is not None:
            cache.hits += 1  # type: ignore[union-attr]
            done[i] = rec
        else:
            todo.append(i)

    def finish(i: int, rec: dict[str, Any]) -> None:
        done[i] = rec
        if cache is not None:
            cache.misses += 1
            cache.put(specs[i], rec)
        if log:
            s = specs[i]
            log(f"{label(s['courant'], s['sound_speed_factor'], s['re_ratio'])}: stable={rec['stable']} "
                f"front_err={rec['front_error_mm']:.4f} hf={rec['wall_p_hf_rms_rel']:.3g} {rec['wall_s']:.0f}s "
                f"({len(done)}/{len(specs)})")

    def spent() -> bool:
        return budget_s is not None and time.perf_counter() - t0 >= budget_s

    if workers <= 1:
        for i in todo:
            if spent():
                break
            finish(i, run_point(specs[i]))
        return done
    failure: BaseException | None = None
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        queue = list(todo)
        running: dict[cf.Future[dict[str, Any]], int] = {}
        while queue or running:
            while failure is None and queue and len(running) < workers and not spent():
                i = queue.pop(0)
                running[pool.submit(run_point, specs[i])] = i
            if not running:
                break
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                i = running.pop(fut)
                try:
                    finish(i, fut.result())
                except Exception as exc:  # noqa: BLE001 - keep the points still running, then raise
                    failure = failure or exc
    if failure is not None:
        raise failure
    return done


def _cell(m: dict[str, Any] | None) -> str:
    if m is None:
        return "not run"
    if not m["stable"]:
        t = m.get("diverged_T")
        return f"DIVERGED T={t:.2f}" if isinstance(t, (int, float)) and math.isfinite(t) else "DIVERGED"
    fe, hf = m.get("front_error_mm"), m.get("wall_p_hf_rms_rel")
    fe_s = f"{100 * fe:.1f} %" if isinstance(fe, (int, float)) and math.isfinite(fe) else "-"
    hf_s = f"{hf:.2f}" if isinstance(hf, (int, float)) and math.isfinite(hf) else "-"
    return f"{fe_s} / {hf_s}"


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None,
        log: Callable[[str], None] | None = None, cache: RunCache | None = None,
        budget_s: float | None = None) -> dict[str, Any]:
    g = _grid(level)
    res, t_end, points = g["resolution"], g["T_end"], [tuple(p) for p in g["points"]]
    specs = [_spec(p, res, t_end) for p in points]
    done = _gather(specs, workers=max(1, threads), cache=cache, budget_s=budget_s, log=log)
    by_point = {points[i]: rec for i, rec in done.items()}
    complete = len(done) == len(points)

    runs = []
    for i, p in enumerate(points):
        if i not in done:
            continue
        r = dict(done[i])
        r.update({"label": label(*p), "courant": p[0], "c0_over_U": p[1], "re_over_l0": p[2],
                  "default": p == DEFAULT_POINT})
        r["message"] = r.pop("diverged_reason", "")
        if p == DEFAULT_POINT:
            nb = _neighbours(p) if level != Level.QUICK else [q for q in points if q != p]
            have = [by_point[q]["stable"] for q in nb if q in by_point]
            r["neighbours_stable"] = float(np.mean(have)) if len(have) == len(nb) else math.nan
            r["neighbours_run"] = len(have)
            r["neighbours_total"] = len(nb)
            r["complete"] = int(complete)
        runs.append(r)
    missing = [label(*points[i]) for i in range(len(points)) if i not in done]

    # ---------------------------------------------------------------- tables
    tables = []
    for rer in sorted({p[2] for p in points}):
        cs = sorted({p[0] for p in points if p[2] == rer})
        fs = sorted({p[1] for p in points if p[2] == rer})
        rows = [[f"{c:g}"] + [(_cell(by_point.get((c, f, rer))) if (c, f, rer) in points else "")
                              + (" (default)" if (c, f, rer) == DEFAULT_POINT else "") for f in fs] for c in cs]
        tables.append({"title": f"Stability map at a/l0 = {res}, re/l0 = {rer:g}, to T = {t_end:g}",
                       "columns": ["Courant"] + [f"c0/U = {f:g}" for f in fs], "rows": rows,
                       "note": "cell: front error against Martin & Moyce (no time shift) / wall-pressure noise RMS "
                               "over rho g 2a; DIVERGED T = when the divergence guard stopped the run"})
    nst = sum(1 for m in done.values() if m["stable"])
    summary = f"{len(done)} of {len(points)} points run, {nst} stable."
    if missing:
        summary += (" INCOMPLETE: not run yet: " + "; ".join(missing) + ". The next `wcmps validate dam_break_map` "
                    f"runs only these (the finished points are in {Path(results_dir) / 'runs' / NAME}/).")
    tables.append({"title": "Map summary", "columns": ["points", "run", "stable", "diverged", "complete"],
                   "rows": [[len(points), len(done), nst, len(done) - nst, "yes" if complete else "NO"]],  # type: ignore[list-item]  # a table row: numbers and text
                   "note": summary})

    # ---------------------------------------------------------------- plots
    plots = []
    for metric, ylab, pid in (("front_error_mm", "front error vs M&M [-]", "map_front"),
                              ("wall_p_hf_rms_rel", "wall p noise RMS / (rho g 2a) [-]", "map_noise")):
        curves = []
        for rer in sorted({p[2] for p in points}):
            for f in sorted({p[1] for p in points}):
                pts = sorted((p[0], m.get(metric) if m["stable"] else None) for p, m in by_point.items()
                             if p[2] == rer and p[1] == f)
                if len(pts) >= 2:
                    curves.append({"label": f"re/l0={rer:g}, c0/U={f:g}", "x": [q[0] for q in pts],
                                   "y": [q[1] for q in pts], "style": "line+markers"})
        if curves:
            plots.append({"id": pid, "kind": "line", "xlabel": "Courant number [-]", "ylabel": ylab,
                          "title": f"Stability map at a/l0 = {res}: {ylab.split(' [')[0]} (gaps = diverged)",
                          "curves": curves})
    return {"runs": runs, "tables": tables, "plots": plots, "complete": complete, "description": description(level),
            "points_total": len(points), "points_run": len(done), "missing": missing,
            "pareto": {"error_metric": "front_error_mm", "cost_metric": "wall_s"}}

"""Performance: particle-steps per second of the core, per pass, and how the cost grows.

Physics
    The dam-break column (a x 2a, a = 0.146 m, tank 4a x 3a) with the ladder's default
    parameters, timed over the same number of steps (``steps``) from rest after a short
    warm-up at every size, so every size is timed in the same flow state (the column just
    released, particles still on their lattice). The flow state matters, measured: once the
    column has collapsed (T = t sqrt(2g/a) = 0.5) the same scene cost 2.3x as much per
    particle-step with the same neighbour count, until the core was built with
    -fno-math-errno (CMakeLists.txt); the ``developed`` block keeps measuring it. Timing each
    size over an equal particle-step budget instead (as this rung did before) ran the small
    sizes far into the collapse and the large ones not at all, and mixed that state effect
    into the size effect.

Measurements (per configuration: fluid particle target N, re/l0, threads)
    fluid_particle_steps_per_s
                            fluid particles x steps / wall time, best of ``repeats``
                            timings (the machine may be shared), more for a short window:
                            at least MIN_TIMED_S of timed steps in all per configuration
                            (each repeat from rest, so the flow state stays the same; the
                            repeats made are in the record): the targets' measure. The
                            1- and 2-thread repeats of a size are taken in turn, as are the
                            three scenes of the skip measurement (since 2026-12-24: a 2-core
                            VM's speed moved by a quarter between runs minutes apart, and
                            the speedup is a ratio of two best-ofs)
    repeat_spread           best over worst timing of a record's repeats, minus 1: how much
                            the machine moved while it was timed
    ns_per_fluid_particle_step
                            the inverse, in nanoseconds
    particle_steps_per_s    active particles (fluid + wall + ghost) x steps / wall time, as
                            every rung records it; ns_per_particle_step its inverse
    pass_ns                 the core's own per-pass timers, ns per active particle-step
    identical_1_vs_2        the 2-thread state equals the 1-thread state bitwise after the
                            timed steps (the loops are deterministic and thread-count
                            independent by construction: this checks it); NaN (its
                            target n/a) on a machine with one processor, where only one
                            thread count runs
    developed               ns per particle-step at T = 0.5 (column collapsed, surge running)
                            for 5k to 80k, against the same size just released
    Also: the 2-thread speedup per size and re/l0; the variation of the cost per
    particle-step over the sizes (same flow state); the skip of physics a scene does not need (same
    scene with the Smagorinsky model on / off, viscosity on / off); and the compiled
    operators against the plain-NumPy reference (``wcmps.reference``) at small N.

Targets (issue 7)
    >= 1e7 particle-steps/s at ~80k particles, re/l0 = 2.1, 2 threads; >= 1.8x from 1 to
    2 threads there; cost per particle-step within 25 % from 5k to 320k particles;
    turbulence off measurably faster than on. A speedup above SUPERLINEAR_LIMIT (1.1) times
    the thread count is not a measurement (a 1-thread timing slowed by other load): it is
    stored as NaN, so its target reads n/a, with the raw ratio in speedup_2_threads_raw.

Which particles a particle-step counts
    The sizes N are fluid particles, and the targets count fluid particle-steps: the
    particles that are advanced each step, the N a user sizes a case by. The wall and ghost
    particles are overhead that count towards the cost, not the work: a ghost row has no pair
    loop at all, a wall row only the number density and the wall-pressure sum. Counted as
    particles they flatter the small sizes, where they are many (23 % of the active particles
    at 5k, 3.6 % at 320k), so the cost per *active* particle-step rose about 33 % from 5k to
    320k while the cost per fluid particle-step stayed within about 7 % (before the core
    changes of 2026-12-15). Both are recorded; the per-active variation is in the cost table.
    (Until 2026-12-15 the rung's targets counted active particles: 80k throughput then read
    7.5 % higher than per fluid particle.)

Runtime (2 cores)
    quick: 5k and 20k, re/l0 = 2.1, seconds. default: 5k to 320k, re/l0 2.1 and 3.1,
    1 and 2 threads, a few minutes. full: more repeats.
"""

from __future__ import annotations

import math
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from wcmps import Rectangle, Scene, Simulation, _core
from wcmps import reference as R
from wcmps.defaults import default_params
from wcmps.validation import Level

NAME = "performance"
TITLE = "Performance of the core"
DESCRIPTION = (
    "Throughput of the compiled core on the dam-break column with the default parameters: "
    "fluid particle-steps per second (the targets' measure; the active particle-steps, walls and "
    "ghosts included, are recorded beside it) for 5k to 320k fluid particles, re/l0 = 2.1 and 3.1, 1 and 2 threads, best of several "
    "timings; the cost of each pass; the 2-thread speedup; the cost of the Smagorinsky "
    "and viscous passes when a scene asks for them; and the compiled operators against "
    "the plain-NumPy reference. Wall times depend on the machine and its load: the "
    "provenance block names the machine."
)
TARGETS = [
    {"metric": "fluid_particle_steps_per_s", "op": ">=", "value": 1.0e7, "where": "N=80k re/l0=2.1 2 threads",
     "label": "fluid particle-steps/s at 80k, re/l0 = 2.1, 2 threads"},
    {"metric": "speedup_2_threads", "op": ">=", "value": 1.8, "where": "N=80k re/l0=2.1 2 threads",
     "label": "speedup 1 -> 2 threads at ~80k"},
    {"metric": "cost_variation", "op": "<", "value": 0.25, "where": "N=80k re/l0=2.1 2 threads",
     "label": "cost per fluid particle-step variation, 5k to 320k (re/l0 = 2.1, 1 thread)"},
    {"metric": "turbulence_skip_gain", "op": ">", "value": 0.0, "where": "N=80k re/l0=2.1 2 threads",
     "label": "turbulence off faster than on (relative gain)"},
    {"metric": "identical_1_vs_2", "op": "==", "value": 1, "where": "all",
     "label": "1- and 2-thread states identical"},
]

A = 0.146
#: A 2-thread speedup above this times the thread count is not a measurement: a 1-thread
#: timing slowed by other load on the machine (two cores cannot give more than twice the work).
#: Such a speedup is stored as NaN (its target reads n/a) with the raw ratio beside it.
SUPERLINEAR_LIMIT = 1.1

RUNTIME = {"quick": "~30 s", "default": "~7 min", "full": "~12 min"}
G = 9.81
_PASSES = ("neighbors", "viscous", "predict", "pressure", "correct", "shift", "open")


def setup(*, fluid_particles: int = 20000, re_ratio: float = 2.1, threads: int = 1, **overrides: Any) -> Simulation:
    """The dam-break column with about ``fluid_particles`` fluid particles."""
    l0 = A / math.sqrt(fluid_particles / 2.0)
    scene = Scene(spacing=l0)
    scene.add_box(0.0, 0.0, 4 * A, 3 * A)
    scene.add_fluid(Rectangle(0.0, 0.0, A, 2 * A))
    params = default_params(l0, velocity_scale=math.sqrt(2 * G * 2 * A), re_ratio=re_ratio, threads=threads)
    if overrides:
        params = params.replace(**overrides)
    return Simulation(scene, params)


def _levels(level: Level) -> dict[str, Any]:
    if level == Level.QUICK:
        return {"sizes": [5000, 20000], "res": [2.1], "threads": [1, 2], "repeats": 1, "steps": 40,
                "skip_steps": 40, "developed": [5000]}
    if level == Level.DEFAULT:
        return {"sizes": [5000, 20000, 80000, 320000], "res": [2.1, 3.1], "threads": [1, 2], "repeats": 3,
                "steps": 60, "skip_steps": 250, "developed": [5000, 20000, 80000]}
    return {"sizes": [5000, 20000, 80000, 320000], "res": [2.1, 3.1], "threads": [1, 2], "repeats": 5,
            "steps": 120, "skip_steps": 500, "developed": [5000, 20000, 80000]}


def inputs(level: Level) -> dict[str, Any]:
    return {"levels": _levels(level), "params": setup(fluid_particles=2000).params.to_dict() | {"spacing": None}}


def _label(n: int, re: float, th: int) -> str:
    return f"N={n // 1000}k re/l0={re:g} {th} thread" + ("s" if th > 1 else "")


def _time_steps(sim: Simulation, steps: int) -> tuple[float, dict[str, float]]:
    sim.core.reset_timers()
    t0 = time.perf_counter()
    sim.run(1e9, max_steps=steps)
    wall = time.perf_counter() - t0
    return wall, dict(sim.core.timers())


MIN_TIMED_S = 1.0
"""The least timed wall time per configuration, over all its repeats: a 5k window of 60 steps
lasts about 0.06 s, short enough for a busy VM to move its best of 3 by half (293 against
189-210 ns per fluid particle-step on 2026-12-22); more repeats of the same window, each from
rest, leave the flow state alone."""
MAX_REPEATS = 30


def _record(best: dict[str, Any], worst_pps: float, done: int, sim: Simulation, steps: int, re: float,
            threads: int) -> dict[str, Any]:
    ps = sim.n_active * steps
    fluid_pps = best["particle_steps_per_s"] * sim.n_fluid / sim.n_active
    return {
        "fluid_particles": sim.n_fluid, "particles": sim.n_active, "steps": steps, "threads": threads, "repeats": done,
        "re_ratio": re, "spacing": sim.params.spacing, "wall_s": best["wall_s"],
        "fluid_particle_steps_per_s": fluid_pps,
        "ns_per_fluid_particle_step": 1e9 / fluid_pps,
        "particle_steps_per_s": best["particle_steps_per_s"],
        "ns_per_particle_step": 1e9 / best["particle_steps_per_s"],
        # best over worst timing - 1: how much the machine moved over this record's repeats
        "repeat_spread": best["particle_steps_per_s"] / worst_pps - 1.0,
        "pass_ns": {k: 1e9 * best["timers"].get(k, 0.0) / ps for k in _PASSES},
    }


def measure_interleaved(n: int, re: float, variants: dict[str, tuple[int, dict[str, Any]]], *, steps: int,
                        repeats: int, warmup: int = 20) -> dict[str, tuple[dict[str, Any], Simulation]]:
    """Best-of-``repeats`` throughput of ``steps`` steps after ``warmup`` steps for each
    variant (name -> (threads, solver overrides)) of the ``n`` scene, the variants' repeats
    taken in turn (A B A B ...), so that a stretch of a slower machine falls on all of them
    rather than on one: a 2-core VM's speed moves by a quarter within minutes (2026-12-24),
    and a ratio of two best-ofs taken minutes apart (the speedup, the skip gain) read that
    move. Each variant gets more repeats (at most MAX_REPEATS) while its timed total is below
    MIN_TIMED_S. Returns each variant's record and its last simulation."""
    best: dict[str, dict[str, Any]] = {}
    worst: dict[str, float] = {}
    timed = {k: 0.0 for k in variants}
    done = {k: 0 for k in variants}
    sims: dict[str, Simulation] = {}

    def wants(k: str) -> bool:
        return done[k] < repeats or (timed[k] < MIN_TIMED_S and done[k] < MAX_REPEATS)

    while any(wants(k) for k in variants):
        for k, (threads, overrides) in variants.items():
            if not wants(k):
                continue
            sims.pop(k, None)  # free the last one before building the next
            sim = setup(fluid_particles=n, re_ratio=re, threads=threads, **overrides)
            sim.run(1e9, max_steps=warmup)
            wall, timers = _time_steps(sim, steps)
            pps = sim.n_active * steps / wall
            if k not in best or pps > best[k]["particle_steps_per_s"]:
                best[k] = {"particle_steps_per_s": pps, "wall_s": wall, "timers": timers}
            worst[k] = min(worst.get(k, math.inf), pps)
            timed[k] += wall
            done[k] += 1
            sims[k] = sim
    return {k: (_record(best[k], worst[k], done[k], sims[k], steps, re, variants[k][0]), sims[k])
            for k in variants}


def measure(n: int, re: float, threads: int, *, steps: int, repeats: int, warmup: int = 20,
            **overrides: Any) -> tuple[dict[str, Any], Simulation]:
    """Best-of-``repeats`` throughput of one configuration (``measure_interleaved`` with one
    variant)."""
    return measure_interleaved(n, re, {"only": (threads, overrides)}, steps=steps, repeats=repeats,
                               warmup=warmup)["only"]


def _developed(n: int, steps: int, repeats: int, released: dict[str, Any]) -> dict[str, Any]:
    """Cost per particle-step of the ``n`` scene at T = t sqrt(2g/a) = 0.5 (1 thread, re/l0 2.1),
    best of ``repeats`` consecutive windows of ``steps`` steps, next to the just-released cost."""
    sim = setup(fluid_particles=n, re_ratio=2.1, threads=1)
    sim.run(0.5 / math.sqrt(2.0 * G / A))
    steps_to_state = sim.step
    best = min(_time_steps(sim, steps)[0] for _ in range(repeats))
    ns = 1e9 * best / (sim.n_active * steps)
    return {"fluid_particles": sim.n_fluid, "steps_to_state": steps_to_state, "ns_released": released["ns_per_particle_step"],
            "ns_developed": ns, "ns_developed_fluid": 1e9 * best / (sim.n_fluid * steps),
            "ratio": ns / released["ns_per_particle_step"]}


def _operators_vs_reference(n_side: int = 40, re_ratio: float = 3.1) -> dict[str, Any]:
    """Compiled number density + gradient + Laplacian vs the NumPy reference, same points."""
    rng = np.random.default_rng(1)
    l0 = 0.01
    g = (np.arange(n_side) + 0.5) * l0
    x, y = np.meshgrid(g, g)
    x = x.ravel() + rng.uniform(-0.1, 0.1, x.size) * l0
    y = y.ravel() + rng.uniform(-0.1, 0.1, y.size) * l0
    f = np.sin(3 * x) + y**2
    re = re_ratio * l0
    n0, lam = R.lattice_constants(re, l0)

    def compiled() -> None:
        _core.number_density(x, y, re)
        _core.gradient(x, y, f, re, n0)
        _core.laplacian(x, y, f, re, n0, lam)

    def numpy_ref() -> None:
        R.number_density(x, y, re)
        R.gradient(x, y, f, re, n0)
        R.laplacian(x, y, f, re, n0, lam)

    def best(fn, k: int) -> float:
        ts = []
        for _ in range(k):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts)

    tc, tr = best(compiled, 10), best(numpy_ref, 3)
    err = float(np.max(np.abs(_core.laplacian(x, y, f, re, n0, lam) - R.laplacian(x, y, f, re, n0, lam))))
    return {"points": int(x.size), "compiled_s": tc, "numpy_s": tr, "ratio": tr / tc, "max_abs_diff_laplacian": err}


def run(level: Level, *, results_dir: Path, threads: int = 0, progress: bool | None = None) -> dict[str, Any]:
    lv = _levels(level)
    hw = _core.hardware_threads()
    thread_set = [t for t in lv["threads"] if t <= max(hw, 1)] or [1]
    runs: list[dict[str, Any]] = []
    by_key: dict[tuple[int, float, int], dict[str, Any]] = {}
    for re in lv["res"]:
        for n in lv["sizes"]:
            states = {}
            measured = measure_interleaved(n, re, {f"{th}": (th, {}) for th in thread_set}, steps=lv["steps"],
                                           repeats=lv["repeats"])
            for th in thread_set:
                rec, sim = measured[f"{th}"]
                st = sim.state()
                states[th] = (st.x, st.y, st.u, st.v, st.p)
                rec["label"] = _label(n, re, th)
                rec["resolution"] = n
                rec["size"] = n
                by_key[(n, re, th)] = rec
                runs.append(rec)
            if len(states) > 1:
                a, b = states[thread_set[0]], states[thread_set[-1]]
                same = int(all(np.array_equal(u, v) for u, v in zip(a, b)))
            else:  # one thread count (a machine with one processor): nothing compared, the target reads n/a
                same = math.nan  # type: ignore[assignment]  # NaN where one thread count cannot be compared (n/a)
            for th in thread_set:
                by_key[(n, re, th)]["identical_1_vs_2"] = same
    # speedup and cost growth
    for (n, re, th), rec in by_key.items():
        one = by_key.get((n, re, 1))
        sp = rec["particle_steps_per_s"] / one["particle_steps_per_s"] if one and th > 1 else None
        if sp is not None and sp > SUPERLINEAR_LIMIT * th:  # not a measurement: the target reads n/a
            rec["speedup_2_threads_raw"] = sp
            sp = math.nan
        rec["speedup_2_threads"] = sp
    growth, growth_active = {}, {}
    for re in lv["res"]:
        for th in thread_set:
            key = f"re/l0={re:g} {th} thread(s)"
            costs = [by_key[(n, re, th)]["ns_per_fluid_particle_step"] for n in lv["sizes"]]
            growth[key] = max(costs) / min(costs) - 1.0
            costs = [by_key[(n, re, th)]["ns_per_particle_step"] for n in lv["sizes"]]
            growth_active[key] = max(costs) / min(costs) - 1.0
    cost_var = growth.get("re/l0=2.1 1 thread(s)", math.nan)
    # skipped physics: turbulence and viscosity on/off at the 80k (or largest) size
    n_skip = 80000 if 80000 in lv["sizes"] else lv["sizes"][-1]
    th_skip = thread_set[-1]
    steps_skip = lv["skip_steps"]
    # every viscous term off: laminar and artificial (the viscous pass is skipped) and bulk
    # (the number-density pass then skips the divergence); the three taken in turn
    skipped = measure_interleaved(n_skip, 2.1, {
        "base": (th_skip, {}), "turbulence": (th_skip, {"smagorinsky_cs": 0.12}),
        "no_viscosity": (th_skip, {"viscosity": 0.0, "artificial_viscosity": 0.0, "bulk_viscosity": 0.0})},
        steps=steps_skip, repeats=lv["repeats"])
    base, turb, novisc = (skipped[k][0] for k in ("base", "turbulence", "no_viscosity"))
    skip = {
        "size": n_skip, "threads": th_skip,
        "default_pps": base["particle_steps_per_s"],
        "turbulence_on_pps": turb["particle_steps_per_s"],
        "viscosity_off_pps": novisc["particle_steps_per_s"],
        "turbulence_skip_gain": base["particle_steps_per_s"] / turb["particle_steps_per_s"] - 1.0,
        "viscous_skip_gain": novisc["particle_steps_per_s"] / base["particle_steps_per_s"] - 1.0,
        "open_boundaries": ("the open-boundary pass runs only for scenes with inlets or outlets (solver.hpp "
                            "step()); this closed-tank scene never enters it (its timer reads 0)"),
    }
    for rec in runs:
        rec["cost_variation"] = cost_var
        rec["turbulence_skip_gain"] = skip["turbulence_skip_gain"]
    developed = [_developed(n, lv["steps"], lv["repeats"], by_key[(n, 2.1, 1)]) for n in lv["developed"]
                 if (n, 2.1, 1) in by_key]
    ops = _operators_vs_reference()
    # plots
    pps_curves, cost_curves = [], []
    for re in lv["res"]:
        for th in thread_set:
            xs = [by_key[(n, re, th)]["fluid_particles"] for n in lv["sizes"]]
            pps_curves.append({"label": f"re/l0={re:g}, {th} thread(s)", "x": xs,
                               "y": [by_key[(n, re, th)]["fluid_particle_steps_per_s"] for n in lv["sizes"]],
                               "style": "line"})
    # the throughput target holds at one point (80k, re/l0 2.1, 2 threads): drawn there, not as a line over all sizes
    target_point = [{"label": "target >= 1e7 (80k, re/l0 2.1, 2 threads)",
                     "x": [by_key[key]["fluid_particles"]], "y": [1e7], "style": "markers"}
                    for key in [(80000, 2.1, 2)] if key in by_key]
    idle = []  # passes that did not run in the timed steps: no point on a log axis, named in the title
    for p in ("viscous", "pressure", "correct", "neighbors", "shift", "predict"):
        xs = [by_key[(n, 2.1, thread_set[0])]["fluid_particles"] for n in lv["sizes"]]
        ys = [by_key[(n, 2.1, thread_set[0])]["pass_ns"][p] for n in lv["sizes"]]
        if not any(y > 0 for y in ys):
            idle.append(p)
            continue
        cost_curves.append({"label": p, "x": xs, "y": [y if y > 0 else math.nan for y in ys], "style": "line"})
    idle_text = (f"; not run in the timed steps: {', '.join(idle)}" if idle else "")
    plots = [
        {"id": "throughput", "kind": "line", "title": "Throughput of the core", "logx": True,
         "xlabel": "fluid particles [-]", "ylabel": "fluid particle-steps per second [1/s]",
         "curves": pps_curves + target_point},
        {"id": "pass_cost", "kind": "line", "title": f"Cost per pass (re/l0 = 2.1, 1 thread{idle_text})", "logx": True,
         "logy": True, "xlabel": "fluid particles [-]", "ylabel": "ns per active particle-step [ns]",
         "curves": cost_curves},
    ]
    lo_k, hi_k = lv["sizes"][0] // 1000, lv["sizes"][-1] // 1000
    static_share = [1.0 - by_key[(n, 2.1, thread_set[0])]["fluid_particles"] / by_key[(n, 2.1, thread_set[0])]["particles"]
                    for n in lv["sizes"]]
    rows = [[r["label"], r["fluid_particles"], r["particles"], r["steps"], f"{r['wall_s']:.2f}",
             f"{r['fluid_particle_steps_per_s'] / 1e6:.3f}", f"{r['ns_per_fluid_particle_step']:.0f}",
             f"{r['particle_steps_per_s'] / 1e6:.2f}", f"{r['ns_per_particle_step']:.0f}",
             _speedup_cell(r), f"{100 * r['repeat_spread']:.0f}"] for r in runs]
    tables = [
        {"title": "Throughput", "columns": ["configuration", "fluid particles", "active particles", "steps",
                                            "wall [s]", "fluid Mpart-steps/s", "ns/fluid part-step",
                                            "active Mpart-steps/s", "ns/active part-step", "2-thread speedup",
                                            "repeat spread [%]"],
         "rows": rows,
         "note": f"best of at least {lv['repeats']} timings (more where they add up to under {MIN_TIMED_S:g} s: each "
                 f"record's repeats), the 1- and 2-thread timings of a size taken in turn; repeat spread: best "
                 f"over worst timing - 1. Each timing is over the just-released column, in which the neighbour list is not "
                 f"rebuilt (its cost is in the developed-state table); machine: "
                 f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs"},
        {"title": f"Cost growth (max/min - 1 of the cost per particle-step over the sizes {lo_k}k to {hi_k}k)",
         "columns": ["configuration", "per fluid particle-step", "per active particle-step"],
         "rows": [[k, f"{v:.2f}", f"{growth_active[k]:.2f}"] for k, v in growth.items()],
         "note": ("the targets count fluid particle-steps (see the rung's docstring): the wall and ghost "
                  f"particles, cheap rows, are {100 * static_share[0]:.1f} % of the active particles at {lo_k}k "
                  f"and {100 * static_share[-1]:.1f} % at {hi_k}k, so per active particle the small sizes look "
                  "cheaper than their work")},
        {"title": "Physics a scene does not need is skipped",
         "columns": ["scene", "active Mpart-steps/s"],
         "rows": [["default (laminar + bulk viscosity, no turbulence)", f"{skip['default_pps'] / 1e6:.2f}"],
                  ["Smagorinsky on (Cs = 0.12)", f"{skip['turbulence_on_pps'] / 1e6:.2f}"],
                  ["laminar, artificial and bulk viscosity off (viscous pass and divergence skipped)",
                   f"{skip['viscosity_off_pps'] / 1e6:.2f}"]],
         "note": skip["open_boundaries"]},
        {"title": "Flow state: the same scene just released and at T = 0.5 (re/l0 = 2.1, 1 thread)",
         "columns": ["fluid particles", "steps to T = 0.5", "ns/active part-step released",
                     "ns/active part-step at T = 0.5", "ratio", "ns/fluid part-step at T = 0.5"],
         "rows": [[d["fluid_particles"], d["steps_to_state"], f"{d['ns_released']:.0f}", f"{d['ns_developed']:.0f}",
                   f"{d['ratio']:.2f}", f"{d['ns_developed_fluid']:.0f}"] for d in developed],
         "note": ("same particle count, same neighbour-list size (pairs per row within re + skin: lattice 20, "
                  "collapsed 17-19), same code. The cause, found by a standalone loop on a jittered lattice: "
                  "std::sqrt with errno semantics (without -fno-math-errno the vectorised loops took a slow, "
                  "value-dependent path once the distances left their lattice values: 35 -> 148 ns per row "
                  "at 10 % jitter). The core is built with -fno-math-errno since. The second cause (2026-12-15): "
                  "vectorised int8 gathers of the particle flags (kind in the divergence term, the surface flag "
                  "in the corrector), which ran 2-3x slower per row off the lattice; the pair loops no longer "
                  "gather int8 flags there (operators.hpp). The remaining ratio is what this table shows. Not the "
                  "cause (measured): the cell ordering, denormal numbers, row-length variation. The cost-growth "
                  "target compares sizes in the same (released) state.")},
        {"title": "Compiled operators vs the NumPy reference",
         "columns": ["points", "compiled [ms]", "NumPy [ms]", "ratio", "max |diff| Laplacian"],
         "rows": [[ops["points"], f"{ops['compiled_s'] * 1e3:.2f}", f"{ops['numpy_s'] * 1e3:.1f}",
                   f"{ops['ratio']:.0f}", f"{ops['max_abs_diff_laplacian']:.1e}"]]},
    ]
    return {"runs": runs, "plots": plots, "tables": tables, "skip": skip, "cost_growth": growth,
            "cost_growth_active": growth_active,
            "developed": developed,
            "operators_vs_reference": ops,
            "pareto": {"error_metric": "ns_per_fluid_particle_step", "cost_metric": "wall_s"}}


def _speedup_cell(r: dict[str, Any]) -> str:
    sp = r.get("speedup_2_threads")
    if sp is None:
        return ""
    if math.isnan(sp):
        return f"n/a (raw {r.get('speedup_2_threads_raw', math.nan):.2f}: a disturbed 1-thread timing)"
    return f"{sp:.2f}"


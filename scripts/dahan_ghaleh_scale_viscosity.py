"""Scale study of the Dahan Ghaleh rung: what makes the 1:100 twin differ from the prototype
(not a rung: its output is evidence for the rung's ``scale_agreement`` row).

The rung's model-scale twin divides every length by 100, and times and velocities by 10:
Froude similarity. Everything the solver derives from the scene follows that scaling
(c0 from the velocity scale, the bulk viscosity zeta = alpha_b c0 l0, the time step, the
gravity ramp), except one physical constant: the water's kinematic viscosity, 1e-6 m2/s at
both scales. Reynolds similarity would need it 100^1.5 = 1000 times smaller at 1:100. At
0.3 m prototype spacing the laminar wall shear nu U / l0 against the driving weight of a
layer is about 2 % at 1:100 and 2e-5 at prototype, so the water's viscosity alone could
account for the twin's 2-3 % differences.

This script reruns the rung's own ``run_one`` (600 m3/s, 0.3 m prototype spacing, 60 s
prototype) with the viscosity changed and nothing else:

- ``proto``:        prototype, water viscosity (the rung's run, as a baseline on this machine)
- ``model``:        1:100, water viscosity (the rung's twin, baseline)
- ``model_froude``: 1:100, viscosity 1e-6 / 1000 (the twin in full Froude similarity, i.e.
                    with the prototype's Reynolds number)
- ``proto_model``:  prototype, viscosity 1e-6 * 1000 (the prototype with the twin's Reynolds
                    number)

If the viscosity is the cause, ``model_froude`` falls on ``proto`` and ``proto_model`` on
``model``. Each record holds the six rows, their spread over the averaging window and the
relative differences of the rows from ``proto`` (the rung's ``scale_agreement`` measure: the
worst of them).

Run from the repository root, against the installed package::

    python scripts/dahan_ghaleh_scale_viscosity.py --case model_froude proto_model --threads 1

Results merge into ``reports/studies/dahan_ghaleh_scale_viscosity.json`` (one record per
case); deterministic for a fixed thread count (and the same for one and two threads); the
JSON records the threads and the CPU. Two invocations can run side by side with their own
``--out`` files and be combined afterwards with ``--merge A.json B.json`` (no runs). Each
write also compares the pairs below (``pairs``), and the cases against the rung's stored
runs at the same spacing in ``--results`` (default ``results/dahan_ghaleh.json``), which may
come from another machine.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from wcmps.benchmarks.dahan_ghaleh import case as dg
from wcmps.defaults import DEFAULTS
from wcmps.validation import cpu_model, json_safe

DISCHARGE = 600.0
SPACING = 0.3
T_END = 60.0
SCALE = 100.0
NU = float(DEFAULTS["viscosity"])
REYNOLDS_RATIO = SCALE**1.5  # prototype Reynolds number / model Reynolds number at equal nu
CASES: dict[str, tuple[float, float]] = {  # name: (scale, viscosity)
    "proto": (1.0, NU),
    "model": (SCALE, NU),
    "model_froude": (SCALE, NU / REYNOLDS_RATIO),
    "proto_model": (1.0, NU * REYNOLDS_RATIO),
}
KEYS = ("label", "spacing", "scale", "particles", "steps", "wall_s", "threads", "stable", "message",
        *dg._ROWS, *(f"{k}_std" for k in ("toe_depth", "toe_velocity", "bucket_depth", "bucket_velocity")),
        *(f"{k}_error" for k in dg._ROWS))


def differences(rec: dict[str, Any], base: dict[str, Any]) -> dict[str, float]:
    """Relative difference of each of the six rows of ``rec`` from ``base`` (NaN where either
    is not finite or the base is 0), and their worst absolute value as ``worst``."""
    d: dict[str, float] = {}
    for k in dg._ROWS:
        a, b = rec.get(k, math.nan), base.get(k, math.nan)
        ok = isinstance(a, (int, float)) and isinstance(b, (int, float)) and math.isfinite(a) and math.isfinite(b)
        d[k] = a / b - 1.0 if ok and b != 0 else math.nan
    finite = [abs(v) for v in d.values() if math.isfinite(v)]
    d["worst"] = max(finite) if finite else math.nan
    return d


PAIRS = (  # (name, case, against)
    ("model_froude vs proto (the same flow in other units: rounding only)", "model_froude", "proto"),
    ("proto_model vs model (the same flow in other units: rounding only)", "proto_model", "model"),
    ("model vs proto (the rung's twin against its prototype, one machine)", "model", "proto"),
    ("proto_model vs proto (viscosity x 1000 at prototype scale)", "proto_model", "proto"),
    ("model vs model_froude (viscosity x 1000 at 1:100)", "model", "model_froude"),
)


def pairs(records: list[dict[str, Any]], stored: dict[str, dict[str, Any]]) -> dict[str, dict[str, float]]:
    """The row differences of each pair in ``PAIRS`` whose two cases are in ``records``, and
    of ``proto`` / ``model`` against the rung's stored run of the same label (``stored``)."""
    by = {r["case"]: r for r in records}
    out = {name: differences(by[a], by[b]) for name, a, b in PAIRS if a in by and b in by}
    for case in ("proto", "model"):
        if case in by and by[case].get("label") in stored:
            out[f"{case} vs the rung's stored run {by[case]['label']!r}"] = differences(by[case], stored[by[case]["label"]])
    return out


def _write(out: Path, records: list[dict[str, Any]], results: Path) -> None:
    data: dict[str, Any] = {"description": __doc__.split("\n\n")[0].replace("\n", " "),
                            "command": "python scripts/dahan_ghaleh_scale_viscosity.py --case CASE [CASE ...] --threads 1",
                            "records": sorted(records, key=lambda x: list(CASES).index(x["case"]))}
    cpus = sorted({str(x.get("cpu")) for x in records})
    data["cpu"] = " / ".join(cpus)  # one name when every run had the same CPU
    base = next((x for x in data["records"] if x["case"] == "proto"), None)
    for x in data["records"]:
        x["difference_from_proto"] = differences(x, base) if base is not None else None
    stored: dict[str, dict[str, Any]] = {}
    if results.exists():
        rung = json.loads(results.read_text())
        stored = {r["label"]: r for r in rung.get("runs", []) if r.get("spacing") == SPACING
                  and r.get("discharge") == DISCHARGE}
        data["stored_results"] = {"file": str(results), "provenance": rung.get("provenance", {})}
    data["pairs"] = pairs(data["records"], stored)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(json_safe(data), indent=1, allow_nan=False) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--case", nargs="+", choices=sorted(CASES), help="which runs")
    ap.add_argument("--merge", nargs="+", type=Path, help="combine these outputs into --out (no runs)")
    ap.add_argument("--results", type=Path, default=Path("results/dahan_ghaleh.json"),
                    help="the rung's stored results, compared where present")
    ap.add_argument("--threads", type=int, default=1, help="OpenMP threads (default 1)")
    ap.add_argument("--out", type=Path, default=Path("reports/studies/dahan_ghaleh_scale_viscosity.json"))
    a = ap.parse_args(argv)
    if a.threads < 0:
        ap.error("threads must be >= 0")
    if bool(a.case) == bool(a.merge):
        ap.error("give either --case or --merge")
    if a.merge:
        recs: dict[str, dict[str, Any]] = {}
        for f in a.merge:
            for r in json.loads(f.read_text())["records"]:
                recs[r["case"]] = r  # a later file wins
        _write(a.out, list(recs.values()), a.results)
        return 0
    for name in a.case:
        scale, nu = CASES[name]
        r = dg.run_one(DISCHARGE, SPACING, T_END, scale=scale, threads=a.threads, progress=False, viscosity=nu)
        rec = {k: r.get(k) for k in KEYS}
        rec.update(case=name, viscosity=nu, discharge=DISCHARGE, t_end=T_END, cpu=cpu_model())
        old = json.loads(a.out.read_text())["records"] if a.out.exists() else []
        _write(a.out, [x for x in old if x["case"] != name] + [rec], a.results)
        print(json.dumps({k: rec[k] for k in ("case", "label", "viscosity", *dg._ROWS, "wall_s")}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

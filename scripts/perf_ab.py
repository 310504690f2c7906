"""A/B timing of two builds of the core on one machine, with the performance rung's own
measurement (``benchmarks/performance/case.measure``: the dam-break column, default
parameters, best of ``--repeats`` timings of ``--steps`` steps).

Run it alternately with each build, so that both see the machine in the same state: the
installed package, and another revision's wheel unzipped into a folder put first on
PYTHONPATH (``pip wheel . --no-build-isolation --no-deps -w WHEELS`` in a worktree of that
revision, then ``python -m zipfile -e WHEELS/wcmps-*.whl SITE``)::

    cd /tmp && for i in 1 2; do
        python /repo/scripts/perf_ab.py --label new
        PYTHONPATH=SITE python /repo/scripts/perf_ab.py --label old
    done

Prints one JSON line per call: ns per active particle-step per size/threads and the core's
source hash (so the line says which build ran). Timings only; nothing is written.
"""
from __future__ import annotations

import argparse
import json

from wcmps import _core
from wcmps.benchmarks.performance.case import measure


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--label", default="", help="a name for this build in the output line")
    ap.add_argument("--sizes", default="20000,80000", help="fluid particle counts, comma-separated")
    ap.add_argument("--threads", default="1,2", help="thread counts, comma-separated")
    ap.add_argument("--re-ratio", type=float, default=2.1, help="re / l0 (the throughput target's 2.1)")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)

    def counts(text: str, what: str) -> list[int]:
        try:
            vals = [int(s) for s in text.split(",")]
        except ValueError:
            ap.error(f"--{what} must be comma-separated integers, got {text!r}")
        if not vals or min(vals) < 1:
            ap.error(f"--{what} must all be >= 1, got {text!r}")
        return vals

    sizes, threads = counts(a.sizes, "sizes"), counts(a.threads, "threads")
    if a.steps < 1 or a.repeats < 1:
        ap.error(f"--steps and --repeats must be >= 1, got {a.steps} and {a.repeats}")
    out: dict[str, float] = {}
    for n in sizes:
        for th in threads:
            r, _ = measure(n, a.re_ratio, th, steps=a.steps, repeats=a.repeats)
            out[f"{n}/{th}"] = round(1e9 / r["particle_steps_per_s"], 1)
    print(json.dumps({"label": a.label, "core": _core.core_source_hash[:12], "ns_per_active_particle_step": out}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

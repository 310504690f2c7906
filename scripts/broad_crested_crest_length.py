"""Crest-length and resolution study of the broad-crested weir rung (not a rung: its output
is evidence for the rung's rule that every head is resolved by at least 12 spacings, which
it met only then at h/L = 0.1, and for what the rung's full level would give).

The rung's two low cases share the head h = 0.06 m and differ only in crest length
(0.6 m for h/L = 0.1, 0.3 m for h/L = 0.2). By default this script runs that pair, with
the rung's own ``run_one`` (same scene, solver defaults, 6 s, same head probe and C), at
the spacings given, and merges one record per (head, spacing, crest length) into a JSON
file, so the difference in C between the two crests can be read against resolution h/l0.
``--head`` runs another of the rung's heads (0.105 and 0.15 m on the 0.3 m crest are its
h/L = 0.35 and 0.5 cases) at the given spacings: with ``--spacing 0.005`` that is the
rung's full-level case, one at a time.

Run from the repository root, against the installed package (``python scripts/...`` puts
``scripts/``, not the source tree, first on the path); the two crests may run at once,
one core each, and both write the same JSON (under a lock)::

    python scripts/broad_crested_crest_length.py --spacing 0.005 --crest 0.6 --threads 1
    python scripts/broad_crested_crest_length.py --spacing 0.005 --crest 0.3 --threads 1

and the two higher heads of the rung at its full-level spacing (a separate file)::

    python scripts/broad_crested_crest_length.py --head 0.105 --crest 0.3 --spacing 0.005 --threads 1 \\
        --out reports/studies/broad_crested_fine_spacing.json
    python scripts/broad_crested_crest_length.py --head 0.15 --crest 0.3 --spacing 0.005 --threads 1 \\
        --out reports/studies/broad_crested_fine_spacing.json

Results are deterministic for a fixed thread count; the JSON records the threads and
the CPU the run had.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import sys
from pathlib import Path

from wcmps.benchmarks.weirs import broad_crested as bc
from wcmps.validation import cpu_model

HEAD = 0.06
KEYS = ("label", "head_bos", "crest_length", "spacing", "resolution", "head", "head_drift", "head_std", "C", "C_bos",
        "C_error", "particles", "steps", "wall_s", "threads", "stable", "message")


#: What the report's studies section shows for the file this script writes.
META = {"description": __doc__.split("\n\n")[0].replace("\n", " "),   # as the other study scripts write it
        "command": "python scripts/broad_crested_crest_length.py --spacing S [--head H] [--crest L] --threads 1 "
                   "[--out F]"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--spacing", type=float, nargs="+", required=True, help="particle spacings l0 [m]")
    ap.add_argument("--head", type=float, default=HEAD,
                    help="the case's head h (Bos' head for the inlet discharge) [m] (default: the rung's 0.06)")
    ap.add_argument("--crest", type=float, nargs="+", default=[2 * bc.L_CREST, bc.L_CREST],
                    help="crest lengths [m] (default: the rung's 0.6 and 0.3)")
    ap.add_argument("--t-end", type=float, default=6.0, help="simulated time [s] (the rung's 6 s)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("reports/studies/broad_crested_crest_length.json"))
    a = ap.parse_args(argv)
    if a.head <= 0 or any(s <= 0 for s in a.spacing) or any(c <= 0 for c in a.crest) or a.t_end <= 0 or a.threads < 1:
        ap.error("--head, spacings, crest lengths, --t-end and --threads must be positive")
    for dx in a.spacing:
        for L in a.crest:
            r = bc.run_one(a.head, dx, a.t_end, crest_length=L, threads=a.threads, progress=False)
            rec = {k: r[k] for k in KEYS} | {"t_end": a.t_end, "cpu": cpu_model()}
            print(json.dumps(rec), flush=True)
            a.out.parent.mkdir(parents=True, exist_ok=True)
            with open(a.out.with_name(f".{a.out.name}.lock"), "w") as lock:  # two runs may write at once
                fcntl.flock(lock, fcntl.LOCK_EX)
                data = json.loads(a.out.read_text()) if a.out.exists() else {"runs": []}
                data.update(META)
                data["runs"] = [x for x in data["runs"] if not (x["head_bos"] == a.head and x["spacing"] == dx
                                                                and x["crest_length"] == L and x["t_end"] == a.t_end)]
                data["runs"].append(rec)
                data["runs"].sort(key=lambda x: (x["head_bos"], -x["spacing"], x["crest_length"]))
                a.out.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

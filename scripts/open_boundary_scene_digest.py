"""Digest of the initial state of every run of the open-boundary rungs' default and full
levels (Dahan Ghaleh full; ogee, broad-crested and open channel default and full, with their
studies): positions, velocities, pressures, kinds, ids, capacity, the inlets' travel and the
parameters, one line per run, written as JSON to the file named on the command line.

Beside ``scripts/carry_over_equivalent.py``, whose evidence is the quick level: run it with
the old code and with the new (``PYTHONPATH=<old install> python ...``) and compare the two
files, to see that a change to the input checks accepts every scene a longer level builds
and builds it bitwise the same (2026-12-22: all 49 identical, none refused, 0c0a108 against
the day's last code).

    cd /tmp && python /repo/scripts/open_boundary_scene_digest.py new.json
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from typing import Any

import numpy as np

from wcmps import validation as v
from wcmps.validation import Level

LEVELS = (("dahan_ghaleh", Level.FULL), ("ogee", Level.DEFAULT), ("ogee", Level.FULL),
          ("broad_crested", Level.DEFAULT), ("broad_crested", Level.FULL),
          ("open_channel", Level.DEFAULT), ("open_channel", Level.FULL))


#: SolverParams fields added after the digests were first compared, with the value that
#: reproduces the earlier behaviour: left out of the digest at that value, so a digest of a
#: run that does not use the field is comparable with one written before it existed
#: (wall_refinement: 2026-12-25).
LATER_FIELDS: dict[str, Any] = {"wall_refinement": 1}


def state_digest(sim: Any) -> str:
    h = hashlib.sha256()
    for k in ("x", "y", "u", "v", "p", "kind", "id"):
        h.update(np.ascontiguousarray(sim.view(k)).tobytes())
    h.update(str((sim.core.capacity, sim.n_active, list(sim.core.inlet_travel))).encode())
    params = {k: v for k, v in sim.params.to_dict().items() if not (k in LATER_FIELDS and v == LATER_FIELDS[k])}
    h.update(json.dumps(params, sort_keys=True).encode())
    return h.hexdigest()[:16]


def setups(rung: str, lv: Level) -> list[dict[str, Any]]:
    """The keyword arguments of the rung's ``setup`` for every run of the level."""
    m = v.rung_module(rung)
    L = m._levels(lv)
    if rung == "dahan_ghaleh":
        return [dict(discharge=q, spacing=dx, scale=s) for q, dx, s in L["runs"]]
    if rung == "ogee":
        st = L["inlet_study"]
        return ([dict(head_ratio=r, resolution=res) for r, res in L["runs"]]
                + [dict(head_ratio=1.0, resolution=st["resolution"], inlet_depth_factor=f) for f in st["factors"]])
    if rung == "broad_crested":
        st = L["alpha_study"]
        spacing = getattr(m, "case_spacing", lambda hd, dx, _: dx)  # the per-head spacing rule, where the rung has it
        return ([dict(head=hd, spacing=spacing(hd, L["spacing"], L.get("min_head_cells")), crest_length=cl)
                 for hd, cl in L["cases"]]
                + [dict(head=st["head"], spacing=st["spacing"], artificial_viscosity=a) for a in st["alphas"]])
    return [dict(velocity=m.CASES[c]["U"], slope=m.CASES[c]["slope"], resolution=L["resolution"],
                 imposed_level=m.CASES[c].get("imposed_level", False)) for c in L["cases"]]


def main(out_file: str) -> int:
    out: dict[str, str] = {}
    for rung, lv in LEVELS:
        m = v.rung_module(rung)
        for sp in setups(rung, lv):
            key = f"{rung}/{lv.value}/{json.dumps(sp, sort_keys=True)}"
            try:
                out[key] = state_digest(m.setup(threads=1, **sp))
            except Exception as e:  # a scene the checks refuse: recorded, the others still built
                out[key] = f"ERROR {type(e).__name__}: {e}"
            print(key, out[key], flush=True)
    with open(out_file, "w", encoding="utf-8") as f:
        json.dump(out, f, indent=1)
    return 0


def _cli(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0].replace("\n", " "))
    ap.add_argument("out_file", metavar="OUT_FILE", help="the JSON file to write (one digest per run)")
    a = ap.parse_args(argv)
    if a.out_file.startswith("-"):
        ap.error(f"OUT_FILE {a.out_file!r} looks like an option: name a file")
    return main(a.out_file)


if __name__ == "__main__":
    sys.exit(_cli())

"""Carry stored results over from an earlier input-hash scheme to the current one, without
rerunning anything.

Schemes (``wcmps.validation._code_hash``): 1, the raw bytes of the Python files; 2, comments
and docstrings ignored, reference data included, every file of the sibling benchmark folders
a rung imports from; 3 (current), as 2 but only the sibling files the rung imports.

A result is carried over only when its stored hash equals the hash, under an earlier scheme,
of the code installed now, which proves that the code it was made from is the code here (the
files an earlier scheme read include those the current one reads); from scheme 1 also only
when no reference data file of its rung folders changed in git after the result was produced
(scheme 1 did not hash them). Its ``provenance.input_hash`` is then replaced by the current
hash and the old one kept as ``provenance.input_hash_scheme<k>``. Every other result is left
as it is (and shows as stale, as before).

Run with the package installed from this tree:

    cd /tmp && python /path/to/repo/scripts/migrate_input_hash.py /path/to/repo/results

(from /tmp, because the source tree has no compiled core and would shadow the package).
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import subprocess
import sys
from pathlib import Path

from wcmps import validation as v


def _last_data_change(repo: Path, rung: str) -> dt.datetime | None:
    """The newest git commit time of any reference data file in the rung's folders."""
    mod = v.rung_module(rung)
    if mod.__file__ is None:
        raise SystemExit(f"{rung}: its module has no source file")
    newest = None
    for folder in v._rung_folders(Path(mod.__file__)):
        src = repo / "benchmarks" / folder.name
        out = subprocess.run(["git", "log", "-1", "--format=%cI", "--", f"{src.as_posix()}/*.csv",
                              f"{src.as_posix()}/**/*.csv"], capture_output=True, text=True, cwd=repo,
                             check=True).stdout.strip()
        if out:
            t = dt.datetime.fromisoformat(out)
            newest = t if newest is None or t > newest else newest
    return newest


def main(results: Path) -> int:
    repo = Path(__file__).resolve().parents[1]
    for path in sorted(results.glob("*.json")):
        data = json.loads(path.read_text())
        prov = data.get("provenance") if isinstance(data, dict) else None
        if not prov or "input_hash" not in prov or "rung" not in data:
            print(f"{path.name}: no input hash, left as it is")
            continue
        rung, level, stored = data["rung"], data["level"], prov["input_hash"]
        new = v.input_hash(rung, level)
        if stored == new:
            print(f"{path.name}: already on the current scheme")
            continue
        old = next((k for k in range(v.HASH_SCHEME - 1, 0, -1) if stored == v.input_hash(rung, level, scheme=k)),
                   None)
        if old is None:
            print(f"{path.name}: made from other code (stale under every scheme), left as it is")
            continue
        changed = _last_data_change(repo, rung) if old == 1 else None
        made = dt.datetime.fromisoformat(prov["timestamp"])
        if changed is not None and changed >= made:
            print(f"{path.name}: reference data changed at {changed} after the result ({made}), left as it is")
            continue
        prov[f"input_hash_scheme{old}"] = stored
        prov["input_hash"] = new
        path.write_text(json.dumps(data, indent=1))
        print(f"{path.name}: carried over from scheme {old} ({stored[:12]}... -> {new[:12]}...)")
    return 0


def _cli(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0].replace("\n", " "))
    ap.add_argument("results", metavar="RESULTS_DIR", type=Path,
                    help="the results folder whose *.json files are carried over (rewritten in place)")
    a = ap.parse_args(argv)
    if not a.results.is_dir():
        ap.error(f"{a.results} is not a folder")
    if not any(a.results.glob("*.json")):
        ap.error(f"{a.results} holds no results (*.json)")
    return main(a.results)


if __name__ == "__main__":
    sys.exit(_cli())

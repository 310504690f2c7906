"""Carry stored results over a code change that leaves every number of the rungs' quick
levels bitwise the same, without rerunning the long levels.

The input hash (``wcmps.validation.input_hash``) marks a result stale at any change of
the code that computes it, including one that cannot change the numbers of a valid run (a
check that rejects bad input earlier, a guard against a hang in a degenerate schedule).
Rerunning the whole ladder after such a change takes many hours. This script gives the
evidence instead, in two phases on one machine with one thread count:

1. ``record``, with the code that made the stored results installed: for every stored
   result whose ``provenance.input_hash`` equals the installed code's hash (so the
   installed code is the code that made it), run the rung's quick level and write the
   digest of its numbers (``record.json`` in ``--work``);
2. install the changed code; ``carry``: run each recorded rung's quick level again, and
   where its digest equals the recorded one (every number of every run, table and series
   bitwise equal; wall times and other timings left out) and the stored result has not
   changed since ``record``, replace ``provenance.input_hash`` by the new code's hash and
   append the evidence to ``provenance.carried_over`` (old and new hash, both git
   revisions, CPU, thread count, date, the rung's quick-level digest). The report names it
   under the rung. Every other result is left as it is (and shows as stale).

``--description`` (carry only) also accepts a change of the rung's ``description`` alone:
where the quick level's digest differs from the record's but the two agree once the
top-level ``description`` is left out (the prose that says what the rung measures), the
stored result is carried over and its ``description`` replaced by the new code's for the
stored level (a rung's ``description(level)`` where it has one, else its one constant), the
evidence saying so. Use it for a correction of that prose
(it may not describe a change of what runs: the quick numbers must still be bitwise the
same).

The evidence is the quick level: a change that alters only what a longer level runs
(a finer resolution, another discharge) would pass unseen, so use this only for changes
meant to leave valid runs alone, and say which in the commit. A rung whose numbers are
timings (``performance``) is never carried: rerun it (seconds).

    cd /tmp && python /repo/scripts/carry_over_equivalent.py record --results /repo/results \\
        --work /tmp/eq_old --threads 2
    # install the changed code, then
    cd /tmp && python /repo/scripts/carry_over_equivalent.py carry --results /repo/results \\
        --work /tmp/eq_new --record /tmp/eq_old/record.json --threads 2

``--rederive`` (carry only) accepts a change that adds fields computed from what a result
already stores (a metric of a stored series): for a rung with a ``rederive(result)``, the
old code's quick result (kept by ``record``) completed by it, with the new code's targets
and description, must be bitwise the new code's quick result; the stored result is then
completed the same way. The new field is then the one a rerun would give from the same
runs, without the rerun.

(from /tmp, because the source tree has no compiled core and would shadow the package).
``record --rung NAME`` (repeatable) records only the named rungs, for a change that touches
one rung's code.
"""
from __future__ import annotations

import argparse
import copy
import datetime as dt
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

from wcmps import validation as v

NEVER_CARRY = frozenset({"performance"})
"""Rungs whose measured numbers are timings: a digest that leaves timings out says nothing."""

_TIMING_KEY = re.compile(r"(^|_)wall_s$|^wall_time|elapsed|per_s$|timestamp")
_TIMING_COLUMN = re.compile(r"^(wall s|wall time.*|wall \[s\]|.*steps ?/ ?s.*|run time.*)$", re.IGNORECASE)
_LEFT_OUT = frozenset({"provenance", "command", "pareto"})  # where and when, not what


def numbers_only(data: Any, *, top: bool = True) -> Any:
    """``data`` (a rung's result) less what differs between two runs of the same code on
    one machine: provenance, the regenerate command, timings (keys such as ``wall_s``,
    ``elapsed_s``, ``particle_steps_per_s``; table columns such as ``wall s``) and the
    run-time-against-error summary."""
    if isinstance(data, dict):
        out = {}
        cols = data.get("columns") if isinstance(data.get("columns"), list) else None
        drop = {i for i, c in enumerate(cols or []) if isinstance(c, str) and _TIMING_COLUMN.match(c.strip())}
        for k, val in data.items():
            if (top and k in _LEFT_OUT) or _TIMING_KEY.search(k):
                continue
            if cols is not None and drop and k == "columns":
                out[k] = [c for i, c in enumerate(cols) if i not in drop]
            elif cols is not None and drop and k == "rows" and isinstance(val, list):
                out[k] = [[c for i, c in enumerate(r) if i not in drop] if isinstance(r, list) else r for r in val]
            else:
                out[k] = numbers_only(val, top=False)
        return out
    if isinstance(data, list):
        return [numbers_only(x, top=False) for x in data]
    return data


def digest(data: dict[str, Any], *, description: bool = True) -> str:
    """SHA-256 of :func:`numbers_only` of a result, floats written exactly (``repr``);
    ``description=False`` leaves the top-level ``description`` out too."""
    n = numbers_only(data)
    if not description:
        n.pop("description", None)
    return hashlib.sha256(json.dumps(n, sort_keys=True, allow_nan=True).encode()).hexdigest()


def _git_rev(repo: Path) -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=repo)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                           text=True, cwd=repo).stdout.strip()
    return (out.stdout.strip() or "unknown") + ("-dirty" if dirty else "")


def _stored(results: Path) -> dict[str, tuple[Path, dict[str, Any]]]:
    out = {}
    for path in sorted(results.glob("*.json")):
        try:
            data = v.load_results(path)
        except Exception:  # a rung's side file (no schema) or not a result
            continue
        out[data["rung"]] = (path, data)
    return out


def _quick(rung: str, work: Path, threads: int) -> dict[str, Any]:
    res = v.validate([rung], v.Level.QUICK, work, force=True, threads=threads, progress=False)
    return res[0].data


def record(results: Path, work: Path, threads: int, repo: Path, only: list[str] | None = None,
           revision: str | None = None) -> int:
    work.mkdir(parents=True, exist_ok=True)
    rec: dict[str, Any] = {"cpu": v.cpu_model(), "threads": threads, "git_revision": revision or _git_rev(repo),
                           "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"), "rungs": {}}
    stored_all = _stored(results)
    for rung in only or []:
        if rung not in stored_all:
            print(f"--rung {rung}: no stored result of that rung in {results}", file=sys.stderr)
            return 2
    for rung, (path, data) in stored_all.items():
        if only and rung not in only:
            continue
        stored = data["provenance"].get("input_hash")
        if rung in NEVER_CARRY:
            print(f"{rung}: its numbers are timings, never carried (rerun it)")
            continue
        if stored != v.input_hash(rung, data["level"]):
            print(f"{rung}: {path.name} was not made by the installed code (stale already), not recorded")
            continue
        q = _quick(rung, work, threads)
        quick_file = work / f"{rung}.quick.json"  # the whole quick result, for --rederive
        quick_file.write_text(json.dumps(q, indent=1))
        rec["rungs"][rung] = {"stored_hash": stored, "quick_digest": digest(q),
                              "quick_digest_without_description": digest(q, description=False),
                              "quick_result": quick_file.name}
        print(f"{rung}: recorded (quick digest {rec['rungs'][rung]['quick_digest'][:12]}...)")
    (work / "record.json").write_text(json.dumps(rec, indent=1))
    print(f"wrote {work / 'record.json'}")
    return 0


def _description(rung: str, level: str, quick: dict[str, Any]) -> str | None:
    """The new code's description for the stored result's level: the rung module's
    ``description(level)`` where it has one (a rung whose quick level says what it leaves
    out), else the one constant the quick run wrote."""
    fn = getattr(v.rung_module(rung), "description", None)
    return fn(v.Level(level)) if callable(fn) else quick.get("description")


def _rederived(rung: str, level: str, data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a result of the old code) as the new code would write it from the same runs:
    the rung's ``rederive`` adds what it computes from the stored series, and the targets and
    the description are the new code's for ``level``."""
    mod = v.rung_module(rung)
    out = v.json_safe(mod.rederive(copy.deepcopy(data)))
    out["targets"] = v.level_targets(mod, level)
    out["description"] = _description(rung, level, {"description": mod.DESCRIPTION})
    return out


def carry(results: Path, work: Path, threads: int, repo: Path, record_file: Path, *,
          description: bool = False, rederive: bool = False) -> int:
    rec = json.loads(record_file.read_text())
    if rec["cpu"] != v.cpu_model() or rec["threads"] != threads:
        print(f"the record was made on {rec['cpu']} with {rec['threads']} thread(s); this is {v.cpu_model()} "
              f"with {threads}: digests are bitwise only on one machine and thread count", file=sys.stderr)
        return 2
    stored_all = _stored(results)
    work.mkdir(parents=True, exist_ok=True)
    to_rev = _git_rev(repo)  # before this writes anything (a rewritten result would read as "dirty")
    carried = 0
    for rung, r in rec["rungs"].items():
        if rung not in stored_all:
            print(f"{rung}: no stored result any more, skipped")
            continue
        path, data = stored_all[rung]
        prov = data["provenance"]
        if prov.get("input_hash") != r["stored_hash"]:
            print(f"{rung}: {path.name} changed since the record, left as it is")
            continue
        new = v.input_hash(rung, data["level"])
        if new == r["stored_hash"]:
            print(f"{rung}: code unchanged, nothing to carry")
            continue
        q = _quick(rung, work, threads)
        d = digest(q)
        evidence = "quick level bitwise identical (every number of its runs, tables and series; timings left out)"
        derived = None
        if d != r["quick_digest"] and rederive and callable(getattr(v.rung_module(rung), "rederive", None)) \
                and r.get("quick_result"):
            old_quick = json.loads((record_file.parent / r["quick_result"]).read_text())
            if digest(_rederived(rung, "quick", old_quick)) == d:
                derived = _rederived(rung, data["level"], data)
        if derived is not None:
            evidence = ("the old code's quick level, completed by the new code's rederive() from its own stored "
                        "series (targets and description the new code's), is bitwise the new code's quick level "
                        "(every number of its runs, tables and series; timings left out); the stored result "
                        "completed the same way")
            data = derived
            prov = data["provenance"]
        elif d != r["quick_digest"]:
            text_only = (description and "quick_digest_without_description" in r
                         and digest(q, description=False) == r["quick_digest_without_description"])
            if not text_only:
                print(f"{rung}: quick level differs ({d[:12]}... vs {r['quick_digest'][:12]}...), left stale:"
                      " rerun it")
                continue
            evidence = ("quick level bitwise identical but for the rung's description (every number of its runs, "
                        "tables and series; timings left out); the description replaced by the new code's")
            data["description"] = _description(rung, data["level"], q)
        prov.setdefault("carried_over", []).append({
            "from_hash": r["stored_hash"], "to_hash": new, "from_revision": rec["git_revision"],
            "to_revision": to_rev, "cpu": rec["cpu"], "threads": threads,
            "recorded": rec["date"], "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
            "evidence": evidence, "quick_digest": d})
        prov["input_hash"] = new
        v._write_atomic(path, json.dumps(data, indent=1))
        carried += 1
        print(f"{rung}: carried over ({r['stored_hash'][:12]}... -> {new[:12]}...)")
    print(f"{carried} result(s) carried over")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("phase", choices=("record", "carry"))
    ap.add_argument("--results", type=Path, required=True, help="the stored results folder")
    ap.add_argument("--work", type=Path, required=True, help="a scratch folder for the quick runs")
    ap.add_argument("--threads", type=int, required=True, help="OpenMP threads (the same in both phases)")
    ap.add_argument("--record", type=Path, help="carry: the record.json that `record` wrote")
    ap.add_argument("--rung", action="append", dest="rungs", metavar="NAME",
                    help="record: only this rung (repeat for more; default: every stored rung)")
    ap.add_argument("--description", action="store_true",
                    help="carry: also carry a rung whose quick level differs in its description only, and"
                         " replace the stored description by the new code's")
    ap.add_argument("--revision", help="record: the git revision of the installed code, where it is not this"
                                       " checkout's HEAD (an older tree's wheel on PYTHONPATH)")
    ap.add_argument("--rederive", action="store_true",
                    help="carry: also carry a rung with a rederive() whose quick level equals the recorded one"
                         " completed by rederive() (fields the new code computes from stored series), and"
                         " complete the stored result the same way")
    a = ap.parse_args(argv)
    repo = Path(__file__).resolve().parents[1]
    if a.revision and a.phase != "record":
        ap.error("--revision applies to record")
    if a.rungs and a.phase != "record":
        ap.error("--rung applies to record (carry takes the rungs its record holds)")
    if (a.description or a.rederive) and a.phase != "carry":
        ap.error("--description and --rederive apply to carry")
    if a.threads < 1:  # 0 would mean "all processors" to validate(): not a count to repeat
        ap.error(f"--threads must be a thread count >= 1 (the same in both phases), got {a.threads}")
    if not a.results.is_dir() or not any(a.results.glob("*.json")):
        ap.error(f"--results {a.results} is not a folder of stored results (*.json)")
    if a.phase == "carry" and a.record is not None and not a.record.is_file():
        ap.error(f"--record {a.record} does not exist: run the record phase first")
    if a.phase == "record":
        return record(a.results, a.work, a.threads, repo, a.rungs, a.revision)
    if a.record is None:
        ap.error("carry needs --record")
    return carry(a.results, a.work, a.threads, repo, a.record, description=a.description, rederive=a.rederive)


if __name__ == "__main__":
    sys.exit(main())

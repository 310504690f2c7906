"""Rebuild a rung's results from its cached runs after a change to the rung's assembly code
only (its targets, tables, plots and docstrings), without running the simulations again.

A cached run (``results/runs/<rung>/``, ``wcmps.validation.RunCache``) is keyed by its
specification and the code hash of the rung as it ran, so any edit to the rung folder hides
it. This script takes the cached runs anyway, but only after checking that the code which
makes a run is the code installed now:

1. ``OLD_SOURCES`` (a copy of the rung folder's ``*.py`` as it ran) with the physics modules
   and compiled core installed now gives ``OLD_CODE_HASH``, the code hash the runs were keyed
   with (``validation._code_hash``, under either hash scheme: 1 for runs made before
   2026-12-16's scheme 2): so the physics modules and the core are those of the runs;
2. every module of the installed rung folder parses to the same statements as its copy in
   ``OLD_SOURCES``, except, in the rung module, its ``run`` function (which assembles the
   finished runs), its ``TARGETS``, its ``RUNTIME`` (read by ``wcmps list`` only) and
   docstrings.

Then ``wcmps.validation.validate`` runs the rung with a cache that answers from the old keys
and refuses to simulate (a missing run is an error, not a silent rerun); the results record
``cached_runs`` and ``provenance.reassembled`` (the old code hash and this script's name).

    cd /tmp && python /path/to/repo/scripts/reassemble_runs.py dahan_ghaleh full \\
        /path/to/repo/results /path/to/old_sources "$(cat /path/to/old_sources/code_hash_scheme1.txt)"

(from /tmp: the source tree has no compiled core and would shadow the installed package).
"""
from __future__ import annotations

import ast
import json
import sys
import types
from pathlib import Path
from typing import Any, Callable

from wcmps import validation as v


def _statements(path: Path, *, skip: tuple[str, ...]) -> list[str]:
    """The module's top-level statements as parse trees, without docstrings and the named
    functions / assignments."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = {id(d) for d in v.docstring_nodes(tree)}
    out = []
    for node in tree.body:
        if id(node) in docs:
            continue  # module docstring
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name in skip:
            continue
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id in skip for t in targets):
                continue
        for sub in ast.walk(node):  # drop nested docstrings
            if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and sub.body and id(sub.body[0]) in docs:
                sub.body = sub.body[1:] or [ast.Pass()]
        out.append(ast.dump(node, include_attributes=False))
    return out


def check_run_code_unchanged(rung: str, old_sources: Path, old_code_hash: str) -> None:
    """Raise SystemExit unless the code that makes the rung's runs is unchanged (see above)."""
    mod = v.rung_module(rung)
    if mod.__file__ is None:
        raise SystemExit(f"{rung}: its module has no source file")
    mod_file = Path(mod.__file__)
    folder = mod_file.parent
    if v._rung_folders(mod_file) != [folder]:
        raise SystemExit(f"{rung}: imports sibling benchmark folders; this script handles one folder")
    fake = types.ModuleType("old_sources")
    fake.__file__ = str(old_sources / mod_file.name)
    if old_code_hash not in (v._code_hash(fake, scheme=1), v._code_hash(fake, scheme=2)):
        raise SystemExit("the old sources with the installed physics modules and core do not give the old code "
                         "hash: the physics modules, the core or the copy differ from the runs'")
    old = sorted(p.name for p in old_sources.glob("*.py"))
    new = sorted(p.name for p in folder.glob("*.py") if not p.name.startswith("test_"))
    if old != new:
        raise SystemExit(f"the rung folder's modules changed: {old} -> {new}")
    for name in new:
        skip = ("run", "TARGETS", "RUNTIME") if name == mod_file.name else ()
        if _statements(old_sources / name, skip=skip) != _statements(folder / name, skip=skip):
            raise SystemExit(f"{name}: code other than run(), TARGETS, RUNTIME and docstrings changed; rerun the rung")


def main(rung: str, level: str, results: Path, old_sources: Path, old_code_hash: str) -> int:
    check_run_code_unchanged(rung, old_sources, old_code_hash)

    class OldKeyCache(v.RunCache):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.enabled = True
            self._code = old_code_hash

        def clear(self) -> int:  # validate(force=True) discards a rung's runs: these are what is reassembled
            return 0

        def run(self, spec: dict[str, Any], fn: Callable[[], dict[str, Any]]) -> dict[str, Any]:
            rec = self.get(spec)
            if rec is None:
                raise SystemExit(f"no cached run for {spec}: refusing to simulate")
            self.hits += 1
            return rec

    v.RunCache = OldKeyCache  # type: ignore[misc]
    res = v.validate([rung], level, results, force=True, log=print)[0]
    data = json.loads(res.path.read_text())
    data["provenance"]["reassembled"] = {
        "old_code_hash": old_code_hash,
        "by": "scripts/reassemble_runs.py",
        "note": "runs taken from the cache made by the rung before an edit to its assembly code only "
                "(run(), TARGETS, docstrings); the code that makes a run was checked unchanged",
    }
    res.path.write_text(json.dumps(data, indent=1))
    print(f"{res.path}: {data['provenance'].get('cached_runs')} cached runs reassembled")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0)
    if len(sys.argv) != 6:
        print(__doc__, file=sys.stderr)
        sys.exit(2)  # a usage error, as argparse exits
    sys.exit(main(sys.argv[1], sys.argv[2], Path(sys.argv[3]), Path(sys.argv[4]), sys.argv[5]))

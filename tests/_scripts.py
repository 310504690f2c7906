"""Helpers for tests: load a script of ``scripts/`` as a module (scripts are not a package),
and install a fake rung for the validation layer."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def load_script(filename: str) -> ModuleType:
    """``scripts/<filename>`` executed as a fresh module named after it (``_script_<stem>``)."""
    path = SCRIPTS / filename
    spec = importlib.util.spec_from_file_location(f"_script_{path.stem}", path)
    assert spec is not None and spec.loader is not None, path
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def install_fake_rung(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, package: str, rung: str,
                      case_source: str) -> Path:
    """``<tmp_path>/<package>/<rung>/case.py`` = ``case_source``, importable, registered in
    ``wcmps.validation.RUNGS`` under ``rung`` (undone with ``monkeypatch``); returns the
    rung's folder. Modules of ``package`` left from an earlier call are dropped first."""
    import sys

    from wcmps import validation

    folder = tmp_path / package / rung
    folder.mkdir(parents=True)
    (folder.parent / "__init__.py").write_text("")
    (folder / "__init__.py").write_text("")
    (folder / "case.py").write_text(case_source)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(validation, "RUNGS", {**validation.RUNGS, rung: f"{package}.{rung}.case"})
    for name in [m for m in sys.modules if m.split(".")[0] == package]:
        monkeypatch.delitem(sys.modules, name)
    return folder

"""The type stubs of the compiled core name what the core has."""

from __future__ import annotations

import ast
from pathlib import Path

from wcmps import _core

STUB = Path(__file__).resolve().parents[1] / "wcmps" / "_core.pyi"


def _stub_names() -> dict[str, set[str]]:
    tree = ast.parse(STUB.read_text())
    names: dict[str, set[str]] = {"": set()}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            names[""].add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.target.id[0].islower():
            names[""].add(node.target.id)
        elif isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and not item.name.startswith("__"):
                    members.add(item.name)
                elif (isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)
                      and not item.target.id.startswith("__")):  # e.g. an enum's __members__
                    members.add(item.target.id)
            names[node.name] = members
    return names


def test_stub_names_exist_in_the_core() -> None:
    names = _stub_names()
    for fn in names.pop(""):
        assert hasattr(_core, fn), fn
    assert {"Solver", "Config", "Status", "PressureGradient", "AdvanceResult"} <= set(names)
    for cls, members in names.items():
        obj = getattr(_core, cls)
        for m in members:
            assert hasattr(obj, m), f"{cls}.{m}"


def test_every_public_member_of_the_core_classes_is_in_the_stub() -> None:
    names = _stub_names()
    for cls in ("Config", "Solver", "Status", "PressureGradient", "AdvanceResult"):
        public = {a for a in dir(getattr(_core, cls)) if not a.startswith("_")}
        assert public == names[cls], cls

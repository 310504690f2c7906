"""The compiled core's source hash (``_core.core_source_hash``, CMakeLists.txt) is the hash
of its headers without their ``//`` comments plus its floating-point options: stored results
stay current across comment edits and go stale with any code or option change."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

from wcmps import _core

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "csrc" / "core"


def _strip(text: str) -> str:
    # the three REGEX REPLACE steps of CMakeLists.txt, in order
    text = re.sub(r"\n[ \t]*//[^\n]*", "", text)
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"[ \t]+\n", "\n", text)


def _fp_options() -> str:
    m = re.search(r"set\(WCMPS_FP_OPTIONS ([^)]*)\)", (ROOT / "CMakeLists.txt").read_text())
    assert m, "WCMPS_FP_OPTIONS not found in CMakeLists.txt"
    return ";".join(m.group(1).split())  # a CMake list expanded in a quoted argument


def _hash() -> str:
    text = "".join(_strip(f.read_text()) for f in sorted(CORE.glob("*.hpp")))
    return hashlib.sha256((text + _fp_options()).encode()).hexdigest()


def test_core_has_no_block_comments_or_slashes_in_strings() -> None:
    for f in sorted(CORE.glob("*.hpp")):
        text = f.read_text()
        assert "/*" not in text, f"{f.name}: /* */ comment (the hash strips // comments only)"
        for line in text.splitlines():
            code = line.split("//", 1)[0]
            assert code.count('"') % 2 == 0, f"{f.name}: a // inside a string literal: {line!r}"


def test_comment_stripping() -> None:
    src = "int a;  // trailing\n    // whole line\n  int b;\t\n// last\n"
    assert _strip(src) == "int a;\n  int b;\n"
    assert _strip(src) == _strip(src.replace("whole line", "another comment"))
    assert _strip(src) != _strip(src.replace("int b", "int c"))


def test_installed_core_matches_these_sources() -> None:
    if _core.core_source_hash == "unknown":
        pytest.skip("core built without a source hash")
    assert _core.core_source_hash == _hash(), (
        "the installed core was built from other sources: reinstall (pip install .)")

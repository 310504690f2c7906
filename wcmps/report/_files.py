"""Writing the report's files: each is written to ``<name>.part`` beside it and renamed over
it when complete, so a reader never sees half a file, and a write that fails leaves neither
a ``.part`` file nor a changed target behind."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def part_file(out: Path) -> Iterator[Path]:
    """The ``.part`` path for the body to write; renamed over ``out`` when the body returns,
    removed when it raises."""
    tmp = out.with_name(out.name + ".part")
    try:
        yield tmp
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise

"""pytest configuration of the test suite (``pytest``).

``--full`` also runs the tests marked ``slow`` (a minute or more each, e.g. the user guide's
whole tutorial); without it they are skipped, as in ``pytest benchmarks``. The ``slow``
marker is declared in ``pyproject.toml``.
"""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    try:
        parser.addoption("--full", action="store_true", default=False,
                         help="also run the slow tests (and, under benchmarks/, the default level of every rung)")
    except ValueError:  # benchmarks/conftest.py added it (pytest tests benchmarks)
        pass


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="slow: run with --full")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

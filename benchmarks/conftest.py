"""pytest configuration of the validation ladder (``pytest benchmarks``).

``--full`` runs the tests marked ``slow`` (the default level of each rung, minutes to
hours); without it they are skipped. The ``slow`` marker itself is declared in
``pyproject.toml``.
"""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    try:
        parser.addoption("--full", action="store_true", default=False,
                         help="also run the slow ladder tests (the default level of every rung)")
    except ValueError:  # tests/conftest.py added it (pytest tests benchmarks)
        pass


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="slow: run with --full")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

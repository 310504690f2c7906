"""pytest configuration shared by the test suite (``pytest``) and the validation ladder
(``pytest benchmarks``): it sits at the repository root, so both load it.

``--full`` also runs the tests marked ``slow`` (under tests/: a minute or more each, e.g. the
user guide's whole tutorial; under benchmarks/: the default level of every rung, minutes to
hours); without it they are skipped. The ``slow`` marker is declared in ``pyproject.toml``.
"""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--full", action="store_true", default=False,
                     help="also run the slow tests (under benchmarks/: the default level of every rung)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="slow: run with --full")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

"""The docstring examples of the pure core run (STYLE.md: docstrings that run)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import pmk_net

PURE = ["pmk_net.vocab", "pmk_net.errors", "pmk_net.transport.keys", "pmk_net.robot.moves"]
for pkg in ("pmk_net.knowledge", "pmk_net.wire", "pmk_net.reasoning", "pmk_net.planning"):
    module = importlib.import_module(pkg)
    PURE += [m.name for m in pkgutil.walk_packages(module.__path__, pkg + ".")]


@pytest.mark.parametrize("name", sorted(set(PURE)))
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"

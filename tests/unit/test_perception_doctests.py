"""The docstring examples of geometry, the camera model and perception run."""

import doctest
import importlib

import pytest

MODULES = ["pmk_net.geometry", "pmk_net.sim.camera", "pmk_net.perception.detect",
           "pmk_net.perception.observe", "pmk_net.perception.track",
           "pmk_net.perception.pictures"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"

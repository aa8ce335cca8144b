"""The examples in the derivations' docstrings run."""
import doctest
import importlib

import pytest

MODULES = ["hybrid8", "hybrid8.robot", "hybrid8.robot_schema", "hybrid8.status", "hybrid8.dh", "hybrid8.trig", "hybrid8.serial", "hybrid8.parallel",
           "hybrid8.generator.tree"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name))
    assert result.attempted > 0 and result.failed == 0

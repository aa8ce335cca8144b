"""The examples in the derivations' docstrings run."""
import doctest
import importlib

import pytest

MODULES = ["derive.robot", "derive.dh", "derive.trig", "derive.serial", "derive.parallel",
           "derive.generator"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name))
    assert result.attempted > 0 and result.failed == 0

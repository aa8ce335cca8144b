"""The generator: programs of the derivations -> CSE -> C and NumPy printers -> templates.

Modules: :mod:`~hybrid8.generator.emit` (lowering, CSE, operation counts),
:mod:`~hybrid8.generator.printers` (C and NumPy), :mod:`~hybrid8.generator.render` (templates),
:mod:`~hybrid8.generator.tree` (the whole tree: :func:`generate_tree`, :func:`write_tree`,
:func:`check_tree`), :mod:`~hybrid8.generator.files` (atomic writing),
:mod:`~hybrid8.generator.batch` (the compiled batch entry points) and
:mod:`~hybrid8.generator.runtime` (generated NumPy in memory).

The names of :mod:`~hybrid8.generator.tree` are importable from here; they are loaded on first
use, so that importing :mod:`hybrid8.generator.files` (as the command line does for every
output) does not import SymPy and the derivations (about a second).
"""
from __future__ import annotations

import importlib

__all__ = ["generate_tree", "write_tree", "check_tree", "generated_origin", "GeneratedTree",
           "OutputError"]


def __getattr__(name: str):
    if name == "OutputError":
        from .files import OutputError
        return OutputError
    if name in __all__:
        return getattr(importlib.import_module(".tree", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

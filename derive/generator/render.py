"""Render programs through the Jinja2 templates into the generated tree.

Templates receive plain data only (names, signatures, already printed lines of code); every
decision is taken here. The output depends only on the robot file and the derivations: no
time, no version, no absolute path, no set ordering.
"""
from __future__ import annotations

import textwrap
import time
from dataclasses import dataclass
from importlib import resources

import jinja2
import sympy as sp

from ..kinematics import GEOMETRY
from ..robot_schema import key_of
from ..program import STATUS, STATUS_MEANING, Program
from ..robot import Robot
from .emit import count_operations, lower
from .printers import CPrinter, NumPyPrinter, c_lines, float_literal, numpy_lines, numpy_overflow_lines

__all__ = ["GeneratedTree", "render_tree", "environment"]


#: (lo, hi) of each run-time length, from the robot-file schema (the C refuses others).
GEOMETRY_BOUNDS = {name: key_of(*key.split(".")).bounds for name, key, _ in GEOMETRY}


def environment() -> jinja2.Environment:
    """The Jinja environment: StrictUndefined, trim_blocks, lstrip_blocks, templates of
    ``hybrid8.templates`` (the project's templates/ folder)."""
    root = resources.files("hybrid8.templates")
    return jinja2.Environment(loader=jinja2.FunctionLoader(
        lambda name: root.joinpath(name).read_text(encoding="utf-8")),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)


@dataclass
class GeneratedTree:
    """files: relative path -> text; operations: function -> {mul, add, div, call};
    seconds: derivation + generation wall time per stage (not written into any file)."""
    files: dict[str, str]
    operations: dict[str, dict[str, int]]
    seconds: dict[str, float]


def _c_function(program: Program, lowered, prefix: str) -> dict:
    real = f"{prefix}real"
    rename = {name: f"{name}_real" for name in program.int_inputs}
    rename.update({name: f"geometry_{name}" for name, _ in program.parameters})
    printer = CPrinter(rename)
    status_names = {k: f"{prefix.upper()}E_{k}" for k in STATUS if k != "OK"}
    params = [f"const {prefix}geometry *geometry"] if program.parameters else []
    for array in program.inputs:
        params.append(f"const {real} {array.name}{_c_dims(array)}")
    for name in program.int_inputs:
        params.append(f"int {name}")
    for array in program.outputs:
        params.append(f"{real} {array.name}{_c_dims(array)}")
    prologue = []
    finite = []
    for a in program.inputs:
        each = " && ".join(f"isfinite({a.name}[{k}])" for k in range(a.size))
        finite.append(f"({a.name} == NULL || ({each}))" if a.optional else each)
    used = {str(s) for op in lowered for part in op[1:] if isinstance(part, sp.Basic)
            for s in part.free_symbols}
    for array in program.inputs:
        for k in range(array.size):
            if f"{array.name}_{k}" in used:
                value = (f"({array.name} != NULL) ? {array.name}[{k}] : H8_R(0.0)" if array.optional
                         else f"{array.name}[{k}]")
                prologue.append(f"const {real} {array.name}_{k} = {value};")
    checks = []
    if program.parameters:
        # The geometry: present, finite, lengths within the robot file's bounds (schema).
        checks.append(f"if (geometry == NULL) return {status_names['BAD_ARGUMENT']};")
        finite = [f"isfinite(geometry->{name})" for name, _ in program.parameters] + finite
        positive = " && ".join(
            f"geometry->{name} >= H8_R({float_literal(GEOMETRY_BOUNDS[name][0])}) && "
            f"geometry->{name} <= H8_R({float_literal(GEOMETRY_BOUNDS[name][1])})"
            for name, _ in program.parameters)
        prologue[:0] = [f"const {real} geometry_{name} = geometry->{name};"
                        for name, _ in program.parameters if f"{name}" in used]
    checks.append("if (!(" + " && ".join(finite) + f")) return {status_names['NONFINITE']};")
    if program.parameters:
        checks.append(f"if (!({positive})) return {status_names['BAD_ARGUMENT']};")
    for name in program.int_inputs:
        checks.append(f"if ({name} != 1 && {name} != -1) return {status_names['BAD_ARGUMENT']};")
        prologue.append(f"const {real} {name}_real = ({real}){name};")
    outputs = {a.name: (a.shape, a.flat) for a in program.outputs}
    body = c_lines(lowered, printer, outputs, status_names, real, program.check_outputs)
    for array in program.outputs:
        if array.optional:
            body = [f"if ({array.name} != NULL) {line}" if line.startswith(f"{array.name}[") else line
                    for line in body]
    ops = count_operations(lowered)
    failures = ["NONFINITE"] + (["BAD_ARGUMENT"] if program.int_inputs or program.parameters else [])
    for op in lowered:
        status = {"sqrt": op[-1], "require": op[-1], "check": op[-1]}.get(op[0])
        if status and status not in failures:
            failures.append(status)
    if program.check_outputs:
        failures.append("OVERFLOW")
    return {
        "name": f"{prefix}{program.name}",
        "doc_lines": textwrap.wrap(f"{prefix}{program.name}: {program.doc}.", 92),
        "failures": ", ".join(status_names[k] for k in failures),
        "signature": f"int {prefix}{program.name}({', '.join(params)})",
        "doc": program.doc,
        "arrays": [(a.name, "x".join(map(str, a.shape)), a.doc) for a in program.inputs + program.outputs],
        "int_inputs": program.int_inputs,
        "returns": (f"{program.solutions} (the number of solutions) on success"
                    if program.solutions else "0 on success"),
        "success": str(program.solutions or 0),
        "ops": f"{ops['mul']} mul, {ops['add']} add, {ops['div']} div, {ops['call']} calls",
        "lines": checks + prologue + body,
    }


def _c_dims(array) -> str:
    if array.flat or len(array.shape) == 1:
        return f"[{array.size}]"
    return "".join(f"[{n}]" for n in array.shape)


def _numpy_function(program: Program, lowered) -> dict:
    printer = NumPyPrinter()
    fails = (any(op[0] in ("sqrt", "require", "check") for op in lowered) or bool(program.int_inputs)
             or program.check_outputs)
    outputs = {a.name: (a.shape, a.flat) for a in program.outputs}
    ops = count_operations(lowered)
    returns = [a.name for a in program.outputs] + (["status"] if fails else [])
    return {
        "name": program.name,
        "params": ([a.name for a in program.inputs if not a.optional] + [f"{n}=1" for n in program.int_inputs]
                   + [f"{a.name}=None" for a in program.inputs if a.optional]),
        "optional": [(a.name, a.size) for a in program.inputs if a.optional],
        "doc": program.doc,
        "inputs": [(a.name, a.size, "x".join(map(str, a.shape)), a.doc) for a in program.inputs],
        "int_inputs": program.int_inputs,
        "outputs": [(a.name, a.size, repr(tuple(a.shape)), "x".join(map(str, a.shape)), a.doc)
                    for a in program.outputs],
        "returns": ", ".join(returns),
        "return_expr": ", ".join([f"{a.name}.reshape(batch + {tuple(a.shape)!r})" for a in program.outputs]
                                 + (["status"] if fails else [])),
        "fails": fails,
        "ops": f"{ops['mul']} mul, {ops['add']} add, {ops['div']} div, {ops['call']} calls",
        "lines": numpy_lines(lowered, printer, outputs)
        + (numpy_overflow_lines(outputs) if program.check_outputs else []),
    }


def _banner(robot: Robot, template: str) -> list[str]:
    return [
        "Generated by hybrid8 (derive/) -- do not edit by hand; regenerate with `hybrid8 generate`.",
        f"Robot: {robot.name}, robot file {robot.source} (sha256 {robot.sha256[:16]}).",
        f"Template: templates/{template}.",
    ]


def render_tree(robot: Robot, groups: dict[str, list[Program]], glue: dict) -> GeneratedTree:
    """The whole generated tree for the programs of ``robot``.

    ``groups``: module name ("kinematics", "dynamics") -> programs; each group becomes one
    NumPy module, all of them one C header and source. ``glue`` holds the printed constants that
    the hand-written composition functions of the templates need (e.g. ``L0``)."""
    if isinstance(groups, list):
        groups = {"kinematics": groups}
    programs = [p for group in groups.values() for p in group]
    env = environment()
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    lowered = {p.name: lower(p) for p in programs}
    seconds["cse"] = time.perf_counter() - start
    start = time.perf_counter()
    prefix = robot.prefix
    c_functions = [_c_function(p, lowered[p.name], prefix) for p in programs if not p.parameters]
    geometry_functions = [_c_function(p, lowered[p.name], prefix) for p in programs if p.parameters]
    py_functions = {kind: [_numpy_function(p, lowered[p.name]) for p in group]
                    for kind, group in groups.items() if kind != "geometry"}
    operations = {p.name: dict(count_operations(lowered[p.name])) for p in programs}
    status = [(f"{prefix.upper()}E_{k}", v, STATUS_MEANING[k]) for k, v in STATUS.items() if k != "OK"]
    header = f"{prefix}robot.h"
    geometry_header = f"{prefix}robot_geometry.h"
    geometry = [(name, float_literal(getattr(robot.serial if key.startswith("serial") else robot.parallel,
                                             key.split(".")[1])), doc) for name, key, doc in GEOMETRY]
    common = {"prefix": prefix, "PREFIX": prefix.upper(), "robot": robot.name, "geometry": geometry,
              "status": status, "status_py": list(STATUS.items()), "header": header,
              "geometry_header": geometry_header,
              "glue": {k: float_literal(v) for k, v in glue.items()}}
    files = {}
    for template, path, functions in [
            ("c/robot.h.jinja", f"c/{header}", c_functions),
            ("c/robot.c.jinja", f"c/{prefix}robot.c", c_functions),
            ("c/robot_geometry.h.jinja", f"c/{prefix}robot_geometry.h", geometry_functions),
            ("c/robot_geometry.c.jinja", f"c/{prefix}robot_geometry.c", geometry_functions),
            ("cmake/CMakeLists.txt.jinja", "c/CMakeLists.txt", []),
            ("python/kinematics.py.jinja", "python/kinematics.py", py_functions["kinematics"]),
            ("python/dynamics.py.jinja", "python/dynamics.py", py_functions.get("dynamics", [])),
            ("python/__init__.py.jinja", "python/__init__.py", [])]:
        files[path] = env.get_template(template).render(
            banner=_banner(robot, template), functions=functions, **common)
    seconds["render"] = time.perf_counter() - start
    return GeneratedTree(files=files, operations=operations, seconds=seconds)

"""Render programs through the Jinja2 templates into the generated tree.

Templates receive plain data only (names, signatures, already printed lines of code); every
decision is taken here. The output depends only on the robot file and the derivations: no
time, no version, no absolute path, no set ordering.
"""
from __future__ import annotations

import textwrap
import time
from dataclasses import dataclass
from decimal import Decimal
from importlib import resources

import jinja2
import sympy as sp

from ..kinematics import GEOMETRY
from ..robot_schema import key_of
from ..program import DTYPES, STATUS, STATUS_MEANING, TOLERANCES, Call, CosSin, Count, Program
from ..robot import Robot
from .groups import group as group_named
from .groups import numpy_groups
from .emit import Atan2s, check_float_range, count_operations, gather_atan2, lower
from .printers import (LINE_WIDTH, CPrinter, NumPyPrinter, ScalarPrinter, c_atan2_names,
                       c_call_names, c_cos_sin_names, c_lines, float_literal, input_slice,
                       numpy_call_names, numpy_cos_sin_buffers, numpy_lines, numpy_overflow_lines,
                       returns_status, scalar_lines, scalar_supported, wrap)

__all__ = ["GeneratedTree", "render_tree", "render_printed", "print_program", "environment"]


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


#: Columns at which the templates place a function's body lines (c/robot.c.jinja,
#: python/_functions.py.jinja): the printed lines are wrapped to fit LINE_WIDTH there.
C_BODY_INDENT = 4
NUMPY_BODY_INDENT = 12
SCALAR_BODY_INDENT = 4


def _wrap_all(lines, indent: int, python: bool = False) -> list[str]:
    return [part for line in lines for part in wrap(line, indent, python=python)]


def _wrap_text(text: str, first: str, rest: str, width: int = LINE_WIDTH) -> str:
    """``text`` wrapped to ``width`` when placed after ``first`` (a template's text before it
    on the line); continuation lines start with ``rest``. Returns the text with newlines."""
    lines = textwrap.wrap(text, width, initial_indent=first, subsequent_indent=rest,
                          break_on_hyphens=False, break_long_words=False)
    return "\n".join(lines)[len(first):] if lines else ""


def _return_expr(parts: list[str], column: int = 11) -> str:
    """What follows ``return `` (ending at ``column``) in the NumPy template: the values, in
    parentheses and broken over lines (indented ``column`` - 3) when the line would be too
    long."""
    text = ", ".join(parts)
    if column + len(text) <= LINE_WIDTH:
        return text
    lines = wrap(f"({text})", column, python=True)
    return "\n".join([lines[0]] + [" " * (column - 3) + line.lstrip() for line in lines[1:]])


def _c_signature(name: str, params: list[str]) -> str:
    """``int name(params)``, broken after commas (aligned under the first parameter) when it is
    longer than a line."""
    head = f"int {name}("
    line = head + ", ".join(params) + ")"
    if len(line) <= LINE_WIDTH:
        return line
    lines, current = [], head
    for k, param in enumerate(params):
        piece = param + (", " if k < len(params) - 1 else ")")
        if len(current) + len(piece.rstrip()) > LINE_WIDTH and current.strip() != head.strip():
            lines.append(current.rstrip())
            current = " " * len(head)
        current += piece
    lines.append(current)
    return "\n".join(lines)


def _ops_text(ops, lowered=()) -> str:
    """The operation count, and the functions called (whose operations are their own)."""
    callees = sorted({step.program.name for step in lowered if isinstance(step, Call)})
    return (f"{ops['mul']} mul, {ops['add']} add, {ops['div']} div, {ops['call']} calls, "
            f"{ops['select']} selects" + (f" (+ {', '.join(callees)})" if callees else ""))


def _failures(program: Program, lowered) -> list[str]:
    """The statuses the function can fail with, in the order the code checks them (a call's
    own in its place)."""
    failures = ["NONFINITE"] + (["BAD_ARGUMENT"] if program.int_inputs or program.parameters
                                else [])
    for step in lowered:
        found = (_failures(step.program, step.program.steps) if isinstance(step, Call)
                 else step.failures())
        failures.extend(status for status in found if status not in failures)
    if program.check_outputs and "OVERFLOW" not in failures:
        failures.append("OVERFLOW")
    return failures


def _shape_text(array, output: bool = False) -> str:
    """The shape an array has in the C signature's documentation (a scalar output is an array
    of one element)."""
    if array.scalar:
        return "1" if output else "scalar"
    return "x".join(map(str, array.shape))


def _c_function(program: Program, lowered, prefix: str, operations) -> dict:
    """The C function's texts for the templates (everything printed and wrapped here);
    operations: the lowered steps' :func:`count_operations`."""
    real = f"{prefix}real"
    macro = prefix.upper()
    name = f"{prefix}{program.c_function}"
    rename = {n: f"{n}_real" for n in program.int_inputs}
    rename.update({n: f"geometry_{n}" for n, _ in program.parameters})
    rename.update({f"{a.name}_0": a.name for a in program.inputs if a.scalar})
    lowered = gather_atan2(lowered)          # the C's vector atan2 (same operation count)
    for step in lowered:
        if isinstance(step, CosSin):
            rename.update(c_cos_sin_names(step))
        elif isinstance(step, Call):
            rename.update(c_call_names(step, real))
        elif isinstance(step, Atan2s):
            rename.update(c_atan2_names(step))
    printer = CPrinter(rename, macro)
    status_names = {k: f"{macro}E_{k}" for k in STATUS if k != "OK"}
    params = [f"const {prefix}geometry *geometry"] if program.parameters else []
    for array in program.inputs:
        params.append(f"{real} {array.name}" if array.scalar
                      else f"const {real} {array.name}{_c_dims(array)}")
    for n in program.int_inputs:
        params.append(f"int {n}")
    for array in program.outputs:
        ctype = real if DTYPES[array.dtype][0] == "real" else "int"
        params.append(f"{ctype} {array.name}{_c_dims(array)}")
    inputs = {a.name: (a.size, a.optional) for a in program.inputs if not a.scalar}
    used = set()
    for step in lowered:
        if isinstance(step, CosSin) and input_slice(step.angles, inputs) is not None:
            continue          # the kernel reads the input array itself
        for expr in _read_elementwise(step, inputs):
            used |= {str(sym) for sym in sp.sympify(expr).free_symbols}
    prologue = []
    finite = []
    for a in program.inputs:
        if a.scalar:
            finite.append(f"isfinite({a.name})")
            continue
        each = " && ".join(f"isfinite({a.name}[{k}])" for k in range(a.size))
        finite.append(f"({a.name} == NULL || ({each}))" if a.optional else each)
    for array in program.inputs:
        if array.scalar:
            continue                          # used by its own name
        for k in range(array.size):
            if f"{array.name}_{k}" in used:
                value = (f"({array.name} != NULL) ? {array.name}[{k}] : {macro}R(0.0)"
                         if array.optional else f"{array.name}[{k}]")
                prologue.append(f"const {real} {array.name}_{k} = {value};")
    checks = []
    if program.parameters:
        # The geometry: present, finite, lengths within the robot file's bounds (schema).
        checks.append(f"if (geometry == NULL) return {status_names['BAD_ARGUMENT']};")
        finite = [f"isfinite(geometry->{n})" for n, _ in program.parameters] + finite
        positive = " && ".join(
            f"geometry->{n} >= {macro}R({float_literal(GEOMETRY_BOUNDS[n][0])}) && "
            f"geometry->{n} <= {macro}R({float_literal(GEOMETRY_BOUNDS[n][1])})"
            for n, _ in program.parameters)
        prologue[:0] = [f"const {real} geometry_{n} = geometry->{n};"
                        for n, _ in program.parameters if n in used]
    checks.append("if (!(" + " && ".join(finite) + f")) return {status_names['NONFINITE']};")
    if program.parameters:
        checks.append(f"if (!({positive})) return {status_names['BAD_ARGUMENT']};")
    for n in program.int_inputs:
        checks.append(f"if ({n} != 1 && {n} != -1) return {status_names['BAD_ARGUMENT']};")
        prologue.append(f"const {real} {n}_real = ({real}){n};")
    outputs = {a.name: a for a in program.outputs}
    body = c_lines(lowered, printer, outputs, status_names, real, program.check_outputs, inputs)
    ops = _ops_text(operations, lowered)
    count = next((step for step in lowered if isinstance(step, Count)), None)
    returns = (f"{count.doc} on success" if count else
               f"{program.solutions} (the number of solutions) on success"
               if program.solutions else "0 on success")
    return {
        "name": name,
        "doc_lines": textwrap.wrap(f"{name}: {program.doc}.", 92),
        "failures": _wrap_text(", ".join(status_names[k] for k in _failures(program, lowered)),
                               f" * Returns {returns}; fails with ", " *   ", LINE_WIDTH - 1),
        "signature": _c_signature(name, params),
        "doc": program.doc,
        "arrays": [(a.name, _shape_text(a, output),
                    _wrap_text(a.doc, f" *   {a.name} [{_shape_text(a, output)}]: ", " *       "))
                   for output, arrays in ((False, program.inputs), (True, program.outputs))
                   for a in arrays],
        "int_inputs": program.int_inputs,
        "returns": returns,
        "success": "count" if count else str(program.solutions or 0),
        "ops": ops,
        "lines": _wrap_all(checks + prologue + body, C_BODY_INDENT),
    }


def _read_elementwise(step, inputs: dict):
    """The expressions of ``step`` that the C reads element by element (a Call passes an input
    array that it reads whole by its name, see :func:`hybrid8.generator.printers.c_lines`)."""
    if not isinstance(step, Call):
        return step.expressions
    values = step.by_array(step.inputs)
    return [e for a in step.program.inputs for e in values[a.name]
            if a.scalar or input_slice(values[a.name], inputs) is None]


def _numpy_output_shape_text(array) -> str:
    """The shape of a NumPy function's output array: (...,) for a scalar, else (..., r x c)."""
    if not array.shape:
        return "(...,)"
    return f"(..., {'x'.join(map(str, array.shape))})"


def _numpy_shape_text(array) -> str:
    """The shapes a NumPy function accepts for an input array."""
    if array.scalar:
        return "(...,) or a number"
    if len(array.shape) > 1:
        return f"(..., {', '.join(map(str, array.shape))}) or (..., {array.size})"
    return f"(..., {array.size})"


def _numpy_result(array) -> str:
    """An output as the NumPy function returns it: its shape, its dtype."""
    text = f"{array.name}.reshape(batch + {tuple(array.shape)!r})"
    dtype = DTYPES[array.dtype][2]
    return f"{text}.astype({dtype})" if dtype else text


def _c_dims(array) -> str:
    if array.flat or len(array.shape) == 1:
        return f"[{array.size}]"
    return "".join(f"[{n}]" for n in array.shape)


def _numpy_function(program: Program, lowered, operations) -> dict:
    """The NumPy function's texts for the templates (operations as for :func:`_c_function`)."""
    rename = {}
    for step in lowered:
        if isinstance(step, Call):
            rename.update(numpy_call_names(step))
    printer = NumPyPrinter(rename)
    fails = returns_status(program)
    outputs = {a.name: a for a in program.outputs}
    early = {step.array for step in lowered if getattr(step, "early", False)}
    returns = [a.name for a in program.outputs] + (["status"] if fails else [])
    inputs = list(program.inputs)
    sizes = {a.name: (a.size, a.optional) for a in inputs if not a.scalar}
    return {
        "name": program.name,
        "params": ([a.name for a in inputs if not a.optional and a.default is None]
                   + [f"{n}=1" for n in program.int_inputs]
                   + [f"{a.name}={a.default}" for a in inputs if a.default is not None]
                   + [f"{a.name}=None" for a in inputs if a.optional]),
        "optional": [(a.name, a.size) for a in inputs if a.optional],
        "doc": _wrap_text(program.doc + ".", '    """', "    ")[:-1],
        "inputs": [(a.name, a.size, _numpy_shape_text(a),
                    _wrap_text(a.doc, f"    {a.name}: {_numpy_shape_text(a)} ", "        "))
                   for a in inputs],
        "fills": [(a.name, DTYPES[a.dtype][1]) for a in program.outputs if a.name not in early],
        "int_inputs": program.int_inputs,
        "outputs": [(a.name, a.size, repr(tuple(a.shape)), _numpy_output_shape_text(a),
                     _wrap_text(a.doc, f"    {a.name}: {_numpy_output_shape_text(a)} ", "        "))
                    for a in program.outputs],
        "returns": ", ".join(returns),
        "return_expr": _return_expr([_numpy_result(a) for a in program.outputs]
                                    + (["status"] if fails else [])),
        "fails": fails,
        "unpack": wrap(f"({', '.join(a.name for a in inputs)},), batch = _inputs("
                       + ", ".join(f'("{a.name}", {a.name}, {tuple(a.shape)!r})' for a in inputs)
                       + ")", 4, python=True),
        "ops": _wrap_text(_ops_text(operations, lowered) + ".",
                          "    Cost per evaluation: ", "        "),
        "lines": _wrap_all(numpy_lines(lowered, printer, outputs, sizes)
                           + (numpy_overflow_lines(outputs) if program.check_outputs else []),
                           NUMPY_BODY_INDENT, python=True),
        "cos_sin": numpy_cos_sin_buffers(lowered, sizes),
        "input_names": [a.name for a in inputs],
        "one": _scalar_function(program, lowered, fails),
    }


def _scalar_function(program: Program, lowered, fails: bool) -> dict | None:
    """The texts of the NumPy module's path for one configuration (``_<name>_one`` on Python
    floats, printed from the same lowered steps) and of its selection in the public function;
    None for a program that :func:`hybrid8.generator.printers.scalar_supported` refuses (it is
    then evaluated as a batch of one)."""
    if not scalar_supported(program, lowered):
        return None
    outputs = [a.name for a in program.outputs]
    select = ("one = _one(" + ", ".join(f"({a.name}, {a.size})" if len(a.shape) == 1 else
                                        f"({a.name}, {a.size}, {tuple(a.shape)!r})"
                                        for a in program.inputs) + ")"
              + "".join(f" if _one_mode({n}) else None" for n in program.int_inputs))
    status = ["np.array(failure.args[0], np.int8)"] if fails else []
    failed = [f"np.full({tuple(a.shape)!r}, np.nan)" for a in program.outputs] + status
    done = [f"np.array({a.name})" if len(a.shape) == 1 else
            f"np.array({a.name}).reshape({tuple(a.shape)!r})" for a in program.outputs]
    done += ["np.array(OK, np.int8)"] if fails else []
    return {
        "select": wrap(select, 4, python=True),
        "args": ", ".join(["*one"] + [f"float({n})" for n in program.int_inputs]),
        "failed": _return_expr(failed, 19),
        "params": ", ".join([a.name for a in program.inputs] + list(program.int_inputs)),
        "finite": [f"if not _finite_one({a.name}): raise _Failed(NONFINITE)"
                   for a in program.inputs],
        "lines": _wrap_all(scalar_lines(lowered, ScalarPrinter(), outputs,
                                        program.check_outputs),
                           SCALAR_BODY_INDENT, python=True),
        "return": _return_expr(done),
    }


def print_program(program: Program, prefix: str) -> dict:
    """One program lowered (CSE) and printed: ``{"name", "runtime_geometry", "c", "numpy",
    "operations"}``, plain data (the C and NumPy texts for the templates, the operation
    count), so that programs can be printed in worker processes."""
    lowered = lower(program)
    check_float_range(program.name, lowered)
    operations = count_operations(lowered)          # counted once: a tenth of the printing time
    return {"name": program.name, "runtime_geometry": bool(program.parameters),
            "c": _c_function(program, lowered, prefix, operations),
            "numpy": (_numpy_function(program, lowered, operations)
                      if program.numpy and not program.parameters else None),
            "operations": dict(operations),
            "constants": [_constant(c, prefix) for c in program.constants]}


def _normal(value: float) -> float:
    """``value``, or 0 where its magnitude is below float's smallest normal number (2^-126):
    a constant of the generated code is a normal number in both builds."""
    return 0.0 if abs(value) < 2.0 ** -126 else float(value)


def _constant(constant, prefix: str) -> dict:
    """A :class:`hybrid8.program.Constant` printed for the templates."""
    macro = prefix.upper()
    count = len(constant.values)
    names = ", ".join(constant.names)
    return {"name": f"{prefix}{constant.name}", "py_name": constant.name,
            "NAME": f"{macro}{constant.name.upper()}_COUNT", "PY_NAME": constant.name.upper(),
            "count": count, "doc": [" * " + line for line in textwrap.wrap(
                constant.doc + " (0 below 2^-126 in magnitude), in the order " + names + ".",
                LINE_WIDTH - 3)],
            "py_doc": constant.doc, "names": list(constant.names),
            "c_values": [f"{macro}R({float_literal(_normal(v))})" for v in constant.values],
            "py_values": [float_literal(_normal(v)) for v in constant.values],
            "py_doc_lines": textwrap.wrap(constant.doc + "; values below float's smallest normal "
                                          "number in magnitude are 0", LINE_WIDTH - 4),
            "signature": f"int {prefix}{constant.name}({prefix}real out[{count}])"}


def _banner(robot: Robot, template: str) -> list[str]:
    return [
        "Generated by hybrid8 (derive/) -- do not edit by hand; regenerate with "
        "`hybrid8 generate`.",
        f"Robot: {robot.name}, robot file {robot.source} (sha256 {robot.sha256[:16]}).",
        f"Template: templates/{template}.",
    ]


def render_tree(robot: Robot, groups: dict[str, list[Program]]) -> GeneratedTree:
    """The whole generated tree for the programs of ``robot``.

    ``groups``: group name (:data:`hybrid8.generator.groups.GROUPS`) -> programs; each group
    with a NumPy module becomes that module, all of them one C header and source (the
    runtime-geometry programs: their own pair)."""
    if isinstance(groups, list):
        groups = {"kinematics": groups}
    start = time.perf_counter()
    printed = {kind: [print_program(p, robot.prefix) for p in group]
               for kind, group in groups.items()}
    tree = render_printed(robot, printed)
    tree.seconds["cse"] = time.perf_counter() - start - tree.seconds["render"]
    return tree


def _c_scientific(value: float) -> str:
    """The shortest round-tripping decimal of ``value`` in scientific notation with an unpadded
    exponent (``1e-4``, ``2.44140625e-4``), as the C writes its tolerances."""
    return format(Decimal(float_literal(value)).normalize(), "e")


def render_printed(robot: Robot, printed: dict[str, list[dict]]) -> GeneratedTree:
    """The generated tree from programs already printed by :func:`print_program` (by group, as
    :func:`render_tree`)."""
    start = time.perf_counter()
    env = environment()
    functions = [f for group in printed.values() for f in group]
    prefix = robot.prefix
    macro = prefix.upper()
    c_functions = [f["c"] for f in functions if not f["runtime_geometry"]]
    geometry_functions = [f["c"] for f in functions if f["runtime_geometry"]]
    modules = numpy_groups()
    py_functions = {kind: [f["numpy"] for f in group if f["numpy"] is not None]
                    for kind, group in printed.items() if kind in modules}
    c_constants = [c for f in functions for c in f.get("constants", [])]
    py_constants = {kind: [c for f in group for c in f.get("constants", [])]
                    for kind, group in printed.items() if kind in modules}
    operations = {f["name"]: f["operations"] for f in functions}
    status = [(f"{macro}E_{k}", v, _wrap_text(STATUS_MEANING[k] + " */",
                                              f"#define {macro}E_{k} ({v}) /* ", "   ")[:-3])
              for k, v in STATUS.items() if k != "OK"]
    header = f"{prefix}robot.h"
    geometry_header = f"{prefix}robot_geometry.h"
    geometry = [(name, float_literal(getattr(robot.serial if key.startswith("serial")
                                             else robot.parallel, key.split(".")[1])), doc)
                for name, key, doc in GEOMETRY]
    common = {"prefix": prefix, "PREFIX": macro, "robot": robot.name, "geometry": geometry,
              "status": status, "status_py": list(STATUS.items()), "header": header,
              "geometry_header": geometry_header, "modules": sorted(modules),
              "tolerances": [(name, _c_scientific(t.double), _c_scientific(t.single), t.doc)
                             for name, t in TOLERANCES.items()],
              "tolerances_py": [(name, float_literal(t.double)) for name, t in TOLERANCES.items()]}
    files = {}
    for template, path, group, constants in [
            ("c/robot.h.jinja", f"c/{header}", c_functions, c_constants),
            ("c/robot.c.jinja", f"c/{prefix}robot.c", c_functions, c_constants),
            ("c/robot_geometry.h.jinja", f"c/{prefix}robot_geometry.h", geometry_functions, []),
            ("c/robot_geometry.c.jinja", f"c/{prefix}robot_geometry.c", geometry_functions, []),
            ("cmake/CMakeLists.txt.jinja", "c/CMakeLists.txt", [], []),
            *[(group_named(name).template, f"python/{name}.py", py_functions.get(name, []),
               py_constants.get(name, [])) for name in modules],
            ("python/__init__.py.jinja", "python/__init__.py", [], [])]:
        files[path] = env.get_template(template).render(
            banner=_banner(robot, template), functions=group, constants=constants, **common)
    return GeneratedTree(files=files, operations=operations,
                         seconds={"render": time.perf_counter() - start})

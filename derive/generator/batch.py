"""Batch entry points over the generated C: one loop over N states per generated function.

The batch source is rendered from the programs' metadata alone (names, input and output
arrays and their sizes, integer inputs, optional arrays), through
``templates/c/robot_batch.c.jinja``; nothing here is written per function. It is a build
artefact of :mod:`hybrid8.app.compiled` (compiled into a shared library and called through
ctypes), not part of the committed generated tree.

Each generated function ``{prefix}NAME`` gets ``{prefix}batch_NAME``::

    void h8_batch_fk(ptrdiff_t n,
                     const h8_real *phi, ptrdiff_t phi_row, ptrdiff_t phi_col,
                     const h8_real *theta, ptrdiff_t theta_row, ptrdiff_t theta_col,
                     const int *mode, ptrdiff_t mode_row,
                     h8_real *p, h8_real *T, signed char *status);

- an input array is read as ``x[i * x_row + k * x_col]`` for state i, element k (strides in
  elements: a NumPy view, a broadcast row (stride 0) or a non-contiguous slice is read in
  place); an optional input may be NULL (zeros, as in the scalar function);
- a scalar real input (a tolerance) is ``tol[i * tol_row]``;
- an integer input (the assembly mode) is ``mode[i * mode_row]``;
- outputs are contiguous, state after state (``(n, size)`` row-major; integer ones ``int``);
  where the scalar function fails, the state's outputs are NaN (integers -1, booleans 0), as
  in the generated NumPy, except an output that the function writes also on failure;
- ``status[i]`` is 0 on success (an IK count counts as success), else the negative status.

:func:`batch_signatures` gives the same metadata as plain data (JSON-able), for the ctypes
side; :func:`render_batch` gives the C source.

>>> from hybrid8.program import Array, Program, Sqrt
>>> program = Program("f", "a test", [Array("x", (2,))], [Array("y", (2, 2), flat=False)],
...                   steps=[Sqrt(None, 0, 1)], int_inputs=["mode"])
>>> signature = batch_signatures({"kinematics": [program]}, "h8_")["functions"][0]
>>> signature["symbol"], signature["inputs"], signature["outputs"], signature["status"]
('h8_batch_f', [['x', 2, False, [2]]], [['y', [2, 2], 'real', False]], True)
"""
from __future__ import annotations

import math

from ..program import DTYPES, TOLERANCES, Output, Program
from ..robot import Robot
from .printers import returns_status
from .render import environment

__all__ = ["ABI_VERSION", "batch_signatures", "render_batch", "returns_status", "c_function"]

#: Changes whenever the calling convention of the batch entry points changes.
ABI_VERSION = 3

TEMPLATE = "c/robot_batch.c.jinja"


def c_function(program: Program) -> str:
    """The C function's name without prefix (a program may name its C function differently
    from its NumPy one)."""
    return getattr(program, "c_function", None) or program.name



def batch_signatures(groups: dict[str, list[Program]], prefix: str) -> dict:
    """The batch entry points as plain data: ``{"abi": ABI_VERSION, "prefix": prefix,
    "functions": [...]}``, one entry per program (runtime-geometry programs excluded), each
    ``{"module", "name" (NumPy), "c_name", "symbol", "inputs": [[name, size, optional, shape]],
    "scalars": [[name, default value or None]], "int_inputs": [name], "outputs": [[name,
    shape, dtype, early]], "status": bool}`` in the order of the C arguments (arrays, scalars,
    integers, outputs); ``order`` lists the real inputs as the scalar function takes them.
    C conveniences without a NumPy function (``Program.numpy`` false) get none."""
    functions = []
    for module, programs in groups.items():
        for program in programs:
            if program.parameters or not program.numpy:
                continue
            early = {s.array for s in program.steps if isinstance(s, Output) and s.early}
            functions.append({
                "module": module,
                "name": program.name,
                "c_name": c_function(program),
                "symbol": f"{prefix}batch_{c_function(program)}",
                "inputs": [[a.name, a.size, a.optional, list(a.shape)] for a in program.inputs
                           if not a.scalar],
                "scalars": [[a.name, TOLERANCES[a.default].double if a.default else None]
                            for a in program.inputs if a.scalar],
                "order": [a.name for a in program.inputs],
                "int_inputs": list(program.int_inputs),
                "outputs": [[a.name, list(a.shape), a.dtype, a.name in early]
                            for a in program.outputs],
                "status": returns_status(program),
            })
    return {"abi": ABI_VERSION, "prefix": prefix, "functions": functions}


def _function(entry: dict, prefix: str) -> dict:
    """Printed parameters and loop-body lines of one batch entry point."""
    real = f"{prefix}real"
    params = ["ptrdiff_t n"]
    lines = []
    arguments = {}
    for name, size, optional, _ in entry["inputs"]:
        params.append(f"const {real} *{name}, ptrdiff_t {name}_row, ptrdiff_t {name}_col")
        gather = (f"if ({name}_col != 1) {{ for (k = 0; k < {size}; ++k) {name}_buffer[k] = "
                  f"{name}_i[k * {name}_col]; {name}_i = {name}_buffer; }}")
        lines.append(f"{real} {name}_buffer[{size}];")
        if optional:
            lines.append(f"const {real} *{name}_i = {name};")
            lines.append(f"if ({name} != NULL) {{ {name}_i = {name} + i * {name}_row; {gather} }}")
        else:
            lines.append(f"const {real} *{name}_i = {name} + i * {name}_row;")
            lines.append(gather)
        arguments[name] = f"{name}_i"
    for name, _ in entry["scalars"]:
        params.append(f"const {real} *{name}, ptrdiff_t {name}_row")
        arguments[name] = f"{name}[i * {name}_row]"
    ordered = [arguments[name] for name in entry["order"]]
    for name in entry["int_inputs"]:
        params.append(f"const int *{name}, ptrdiff_t {name}_row")
        ordered.append(f"{name}[i * {name}_row]")
    fill = []
    for name, shape, dtype, early in entry["outputs"]:
        size = math.prod(shape)
        ctype, value = ((real, f"({real})NAN") if DTYPES[dtype][0] == "real"
                        else ("int", DTYPES[dtype][1]))
        params.append(f"{ctype} *{name}")
        row = f"{name} + i * {size}"
        # shape: [size] for a flat C parameter (T[16]), the dimensions for a nested one
        # (phi[8][3] takes a pointer to rows of 3)
        inner = "".join(f"[{d}]" for d in shape[1:])
        ordered.append(row if len(shape) <= 1 else f"({ctype} (*){inner})({row})")
        statement = f"for (k = 0; k < {size}; ++k) {name}[i * {size} + k] = {value};"
        if early:            # written by the function also where it fails: filled before
            lines.append(statement)
        else:
            fill.append(statement)
    params.append("signed char *status")
    lines.append(f"const int result = {prefix}{entry['c_name']}({', '.join(ordered)});")
    lines.append("if (result < 0) {")
    lines.extend(f"    {line}" for line in fill)
    lines.append("    status[i] = (signed char)result;")
    lines.append("} else {")
    lines.append("    status[i] = 0;")
    lines.append("}")
    return {"symbol": entry["symbol"], "name": f"{prefix}{entry['c_name']}", "params": params,
            "lines": lines}


def render_batch(robot: Robot, groups: dict[str, list[Program]]) -> tuple[str, dict]:
    """(C source of the batch entry points, :func:`batch_signatures`) for the programs of
    ``robot``. The source includes ``{prefix}robot.c`` (one translation unit, so the compiler
    may inline the kernels into the loops)."""
    prefix = robot.prefix
    signatures = batch_signatures(groups, prefix)
    flat = {p.name: p for programs in groups.values() for p in programs}
    functions = []
    for entry in signatures["functions"]:
        program = flat[entry["name"]]
        # A nested C parameter (phi[8][3]) takes a pointer to rows; a flat one (T[16]) a pointer.
        entry_c = dict(entry)
        entry_c["outputs"] = [[a.name, list(a.shape) if (not a.flat and len(a.shape) >= 2)
                               else [a.size], dtype, early]
                              for a, (_, _, dtype, early) in zip(program.outputs,
                                                                 entry["outputs"])]
        functions.append(_function(entry_c, prefix))
    text = environment().get_template(TEMPLATE).render(
        banner=[
            "Generated by hybrid8 (derive/generator/batch.py) -- a build artefact of "
            "hybrid8.compiled, not committed.",
            f"Robot: {robot.name}, robot file {robot.source} (sha256 {robot.sha256[:16]}).",
            f"Template: templates/{TEMPLATE}.",
        ],
        source=f"{prefix}robot.c", prefix=prefix, PREFIX=prefix.upper(), abi=ABI_VERSION,
        functions=functions)
    return text, signatures

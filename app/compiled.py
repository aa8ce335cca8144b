"""The generated C as a compiled batch path from NumPy: ``from hybrid8 import compiled``.

    from hybrid8 import compiled
    T = compiled.kinematics.serial_fk(theta)              # theta (..., 5) -> T (..., 4, 4)
    tau, f_base, status = compiled.dynamics.serial_rnea(theta, dtheta, ddtheta, base_acc)
    mine = compiled.load("mine.toml")                     # another robot file
    p, T, status = mine.kinematics.fk(phi, theta)

``compiled.kinematics`` and ``compiled.dynamics`` have the functions, arguments, returns,
shapes, broadcasting and statuses of ``hybrid8.generated.kinematics`` and ``.dynamics``
(outputs NaN where ``status != 0``); the loop over the states runs in C. Each generated
function ``NAME`` of the C library gets a batch entry point ``{prefix}batch_NAME``
(:mod:`hybrid8.generator.batch`, rendered from the programs' metadata through
``templates/c/robot_batch.c.jinja``); the inputs are read in place from the NumPy arrays
(any row and element strides, broadcast rows included; a copy is made only for a wrong dtype,
a misaligned array or a broadcast that no single stride describes), the outputs are written
straight into the returned arrays. Every public function of the NumPy modules is a program,
so each has its batch entry point (``serial_ik6`` and ``ik6`` that of the C
``serial_ik6_masked`` and ``ik6_masked``: the same outputs, integer ones converted); a public
function without one would be the generated NumPy function itself, run with the compiled
functions in place of the NumPy ones it calls.

Threads: batches of at least 2 x 16384 states are split into k contiguous chunks run on k
threads (the C runs without the GIL, and holds no global state); the results are the same
bitwise. k is ``$HYBRID8_THREADS``, else the number of cores this process may run on
(``os.sched_getaffinity``); ``HYBRID8_THREADS=1`` keeps every batch on the calling thread.

Why ctypes: it is in the standard library, so the only build dependency is a C compiler (no
cffi, no Python headers, no build of an extension module per Python version); the library is
plain C with a C ABI, and one call crosses into C per batch, so ctypes' per-call overhead (a
few microseconds) is paid once per batch, not per state. ctypes releases the GIL during the
call.

The build: on first use (or first ``load`` of a robot file) the C sources, the batch source
and the argument metadata (``signatures.json``) are written to a temporary folder in the cache
and compiled there into one shared library (``-O3 -march=native -fno-tree-slp-vectorize
-std=c99 -ffp-contract=off``: no fused multiply-add, so that the results are bitwise those of
the scalar C functions built anywhere without FMA; see DEFAULT_FLAGS);
the folder is renamed into place when complete, so an interrupted or concurrent build never
leaves a half-built library. The cache folder is ``$HYBRID8_CACHE``, else
``$XDG_CACHE_HOME/hybrid8``, else ``~/.cache/hybrid8``; an entry is keyed by the SHA-256 of the
C sources (for the embedded robot the committed ``generated/c`` files; for a robot file its
text and the derivation sources that turn it into C), the batch generator and template, the
compiler's identity, the flags and the CPU. ``$CC`` chooses the compiler (default: the first of
``cc``, ``gcc``, ``clang`` on PATH), ``$HYBRID8_CFLAGS`` replaces the optimisation flags
(default as above, or ``-O3`` where the compiler refuses ``-march=native``).
Building takes a few seconds for the embedded robot (its programs are derived once to render
the batch source, about 4 s, then a 1-2 s compile) and 10-20 s for another robot file
(derivation, CSE and the compile); progress is printed on stderr. Later uses load the cached
library in milliseconds, without importing SymPy.

Where no C compiler exists, using ``compiled.kinematics`` (or ``load``) raises
:class:`CompilerError` with a one-line message; the pure NumPy modules
``hybrid8.generated.kinematics`` / ``.dynamics`` (and ``hybrid8.load_numpy``) remain the
fallback, with the same functions and results equal to round-off.
"""
from __future__ import annotations

import ctypes
import json
import math
import os
import sys
import time
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .compiled_cache import (  # noqa: F401 (the flags: documented here, defined there)
    ABI_VERSION, DEFAULT_FLAGS, FIXED_FLAGS, LIBRARY, MODULES, PORTABLE_FLAGS, CompilerError,
    Damaged, _derivation_text, _flags, _key, _say, build, cache_folder, compiler, ensure)

__all__ = ["CompilerError", "CompiledRobot", "load", "cache_folder", "compiler", "threads",
           *MODULES]


@dataclass
class CompiledRobot:
    """The compiled modules of one robot: ``kinematics``, ``dynamics`` (every group with a
    NumPy module, :mod:`hybrid8.generator.groups`: module objects with the functions of the
    generated NumPy modules, also in ``modules`` by name), ``robot``
    (:class:`hybrid8.robot.Robot`) and ``folder`` (the cache folder holding the library, its
    sources and signatures)."""
    robot: object
    folder: Path
    modules: dict

    def __getattr__(self, name: str):
        modules = self.__dict__.get("modules") or {}
        if name in modules:
            return modules[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")



def _programs(robot) -> dict:
    """The programs of every group with a NumPy module (:mod:`hybrid8.generator.groups`)."""
    from ..generator.groups import derive_group
    return {kind: derive_group(kind, robot) for kind in MODULES}


def _declared(header: str, prefix: str, program) -> bool:
    """Whether ``header`` declares the program's C function with its parameters' names in
    order (inputs, integer inputs, outputs)."""
    import re
    from ..generator.batch import c_function
    match = re.search(rf"\bint\s+{re.escape(prefix + c_function(program))}\s*\(([^()]*)\)\s*;", header)
    if match is None:
        return False
    names = [re.findall(r"\w+", part.split("[")[0])[-1] for part in match.group(1).split(",")]
    wanted = ([a.name for a in program.inputs] + list(program.int_inputs)
              + [a.name for a in program.outputs])
    return names == wanted


def _embedded_build(robot, folder: Path, header: str, source: str) -> None:
    from ..generator.batch import render_batch
    _say(f"building the compiled library of robot {robot.name} once (cached in {folder.parent})")
    start = time.perf_counter()
    # Only the programs whose C prototype in the committed header has the program's parameter
    # names in order (the committed tree is what the derivations give, `generate --check`;
    # this keeps a tree that is being changed buildable: the others stay NumPy).
    programs, stale = {}, []
    for kind, group in _programs(robot).items():
        declared = [_declared(header, robot.prefix, p) for p in group]
        programs[kind] = [p for p, ok in zip(group, declared) if ok]
        stale += [p.name for p, ok in zip(group, declared) if not ok]
    if stale:
        _say(f"generated/c does not match the derivations for {', '.join(stale)} (run "
             "`hybrid8 generate`); those stay NumPy")
    batch, signatures = render_batch(robot, programs)
    _say(f"derived the batch entry points in {time.perf_counter() - start:.1f} s; compiling")
    prefix = robot.prefix
    build(folder, {f"{prefix}robot.h": header, f"{prefix}robot.c": source,
                    f"{prefix}robot_batch.c": batch,
                    "signatures.json": json.dumps(signatures, indent=1) + "\n"},
           f"{prefix}robot_batch.c")


def _robot_file_build(robot, folder: Path) -> None:
    from ..generator.batch import render_batch
    from ..generator.render import render_tree
    _say(f"building the compiled library of robot {robot.name} ({robot.source}) once "
         f"(cached in {folder.parent}); deriving")
    start = time.perf_counter()
    programs = _programs(robot)
    _say(f"derived in {time.perf_counter() - start:.1f} s; CSE and rendering")
    tree = render_tree(robot, programs)
    batch, signatures = render_batch(robot, programs)
    _say(f"rendered in {time.perf_counter() - start:.1f} s; compiling")
    prefix = robot.prefix
    files = {f"{prefix}robot.h": tree.files[f"c/{prefix}robot.h"],
             f"{prefix}robot.c": tree.files[f"c/{prefix}robot.c"],
             f"{prefix}robot_batch.c": batch,
             "signatures.json": json.dumps(signatures, indent=1) + "\n"}
    for kind in MODULES:
        files[f"{kind}.py"] = tree.files[f"python/{kind}.py"]
    build(folder, files, f"{prefix}robot_batch.c")


# --------------------------------------------------------------------------- calling

_MISSING = object()


_CHAR = ctypes.c_char


def _pointer(array: np.ndarray) -> int:
    """The address of the array's first element (through the buffer protocol where the array
    allows it, which is several times faster than ``array.ctypes.data``)."""
    try:
        return ctypes.addressof(_CHAR.from_buffer(array))
    except (TypeError, ValueError, BufferError):
        return array.ctypes.data


#: The integer input (mode) +1, -1 and invalid (0, which the C refuses) as one broadcast value.
_MODES = {1: np.ones(1, dtype=np.intc), -1: -np.ones(1, dtype=np.intc)}


def _rows(value: np.ndarray, batch: tuple, n: int, size: int) -> np.ndarray:
    """``value`` (..., size) float64 as an (n, size) array with element-multiple strides,
    a view wherever NumPy can give one."""
    if value.shape[:-1] != batch:
        value = np.broadcast_to(value, batch + (size,))
    rows = value.reshape(n, size)
    if (rows.strides[0] % 8 or rows.strides[1] % 8 or _pointer(rows) % 8) and n:
        rows = np.ascontiguousarray(rows)
    return rows


def threads() -> int:
    """The number of threads a batch is split over: ``$HYBRID8_THREADS``, else the cores this
    process may run on (the C runs without the GIL, so each thread uses a core); a value that
    is not a positive integer counts as unset. Batches below 2 x 16384 states run on the
    calling thread."""
    try:
        if int(os.environ["HYBRID8_THREADS"]) >= 1:
            return int(os.environ["HYBRID8_THREADS"])
    except (KeyError, ValueError):
        pass
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):           # no affinity call on this system
        return max(1, os.cpu_count() or 1)


_MIN_CHUNK = 16384
_pool = (None, 0)      # (ThreadPoolExecutor, its number of workers)


def _run(cfunction, call: list, n: int, layout: list) -> None:
    """Call the batch entry point on all n states: at once, or in contiguous chunks on
    ``threads()`` threads (each chunk's pointers advanced by its first state)."""
    count = min(threads(), n // _MIN_CHUNK)
    if count <= 1:
        cfunction(*call)
        return
    global _pool
    import concurrent.futures
    if _pool[1] < count:
        _pool = (concurrent.futures.ThreadPoolExecutor(max_workers=count), count)
    bounds = [n * k // count for k in range(count + 1)]
    jobs = []
    for start, stop in zip(bounds[:-1], bounds[1:]):
        part = [stop - start]
        for value, how in zip(call[1:], layout):
            if how is None or value is None:
                part.append(value)
            elif how[0] == "strided":
                part.append(value + start * call[how[1]] * how[2])
            else:
                part.append(value + start * how[1])
        jobs.append(_pool[0].submit(cfunction, *part))
    for job in jobs:
        job.result()


def _real_or_none(value):
    """``value`` as a float64 array, or None where it is not real numbers (a masked array, a
    ragged sequence, str, bool, complex, object): the caller then lets the NumPy module raise
    its TypeError or ValueError naming the argument."""
    if isinstance(value, np.ma.MaskedArray):
        return None
    try:
        value = np.asarray(value)
    except ValueError:
        return None
    if value.dtype.kind not in "fiu":
        return None
    return value.astype(np.float64, copy=False)


def _entry_point(cfunction, entry: dict, numpy_function=None):
    """The NumPy-compatible Python function of one batch entry point (signature metadata from
    :func:`hybrid8.generator.batch.batch_signatures`)."""
    import inspect
    inputs = [(name, int(size), bool(optional)) for name, size, optional, _ in entry["inputs"]]
    matrices = {name: tuple(shape) for name, _, _, shape in entry["inputs"] if len(shape) > 1}
    scalars = [(name, default) for name, default in entry.get("scalars", [])]
    ints = list(entry["int_inputs"])
    # (name, shape, size, C element type, the dtype NumPy returns it as)
    outputs = [(name, tuple(shape), math.prod(shape),
                np.float64 if dtype == "real" else np.intc,
                {"real": None, "int": np.int64, "bool": bool}[dtype])
               for name, shape, dtype, _ in entry["outputs"]]
    with_status = bool(entry["status"])
    order = ([k for k, item in enumerate(inputs) if not item[2]], [k for k, item in enumerate(inputs) if item[2]])
    names = ([inputs[k][0] for k in order[0]] + ints + [name for name, _ in scalars]
             + [inputs[k][0] for k in order[1]])
    defaults = ({name: 1 for name in ints} | {inputs[k][0]: None for k in order[1]}
                | {name: default for name, default in scalars})
    position = {name: k for k, name in enumerate(names)}
    function_name = entry["name"]
    argtypes = [ctypes.c_ssize_t] + [ctypes.c_void_p, ctypes.c_ssize_t, ctypes.c_ssize_t] * len(inputs)
    argtypes += [ctypes.c_void_p, ctypes.c_ssize_t] * (len(scalars) + len(ints))
    argtypes += [ctypes.c_void_p] * (len(outputs) + 1)
    cfunction.argtypes = argtypes
    cfunction.restype = None
    #: per argument after n: which strides argument gives its per-state step (index into call),
    #: the item size, or a fixed per-state size (outputs, status); None for the strides themselves
    layout = []
    for k in range(len(inputs)):
        layout += [("strided", 2 + 3 * k, 8), None, None]
    base = 1 + 3 * len(inputs)
    for k in range(len(scalars)):
        layout += [("strided", base + 2 * k + 1, 8), None]
    base += 2 * len(scalars)
    for k in range(len(ints)):
        layout += [("strided", base + 2 * k + 1, np.dtype(np.intc).itemsize), None]
    layout += [("fixed", np.dtype(ctype).itemsize * size) for _, _, size, ctype, _ in outputs]
    layout += [("fixed", 1)]

    def refuse(args, kwargs):
        """Arguments the fast path does not take: the NumPy function raises its own error
        (the same exception and message by construction); should it accept them after all, its
        result is returned (the same values)."""
        if numpy_function is None:
            raise TypeError(f"{function_name}: invalid arguments")
        return numpy_function(*args, **kwargs)

    def function(*args, **kwargs):
        if len(args) > len(names):
            return refuse(args, kwargs)
        values = list(args) + [_MISSING] * (len(names) - len(args))
        for key, value in kwargs.items():
            k = position.get(key)
            if k is None or values[k] is not _MISSING:
                return refuse(args, kwargs)
            values[k] = value
        for k, name in enumerate(names):
            if values[k] is _MISSING:
                if name not in defaults:
                    return refuse(args, kwargs)
                values[k] = defaults[name]
        arrays = []
        for name, size, optional in inputs:
            value = values[position[name]]
            if value is None and optional:
                arrays.append(None)
                continue
            if type(value) is not np.ndarray or value.dtype != np.float64:
                value = _real_or_none(value)
                if value is None:
                    return refuse(args, kwargs)
            shape = matrices.get(name)
            if shape and value.shape[max(value.ndim - len(shape), 0):] == shape:
                value = value.reshape(value.shape[:value.ndim - len(shape)] + (size,))
            if value.ndim == 0 or value.shape[-1] != size:
                return refuse(args, kwargs)
            arrays.append(value)
        reals = []
        for name, _ in scalars:
            value = _real_or_none(values[position[name]])
            if value is None:
                return refuse(args, kwargs)
            reals.append(value)
        shapes = [a.shape[:-1] for a in arrays if a is not None] + [a.shape for a in reals]
        batch = shapes[0]
        if any(shape != batch for shape in shapes):
            try:
                batch = np.broadcast_shapes(*shapes)
            except ValueError:
                return refuse(args, kwargs)
        n = math.prod(batch)
        call = [n]
        keep = []
        for (name, size, _), array in zip(inputs, arrays):
            if array is None:
                call += [None, 0, 0]
                continue
            rows = _rows(array, batch, n, size)
            keep.append(rows)
            call += [_pointer(rows), rows.strides[0] // 8, rows.strides[1] // 8]
        for value in reals:
            try:
                value = np.broadcast_to(value, batch).reshape(n)
            except ValueError:
                return refuse(args, kwargs)
            if n and (value.strides[0] % 8 or _pointer(value) % 8):
                value = np.ascontiguousarray(value)
            keep.append(value)
            call += [_pointer(value), value.strides[0] // 8 if n else 0]
        for name in ints:
            mode = values[position[name]]
            if type(mode) is int and mode in _MODES:          # the common scalar case
                call += [_pointer(_MODES[mode]), 0]
                continue
            if isinstance(mode, np.ma.MaskedArray):
                return refuse(args, kwargs)
            mode = np.asarray(mode)
            if mode.dtype.kind not in "fiu":
                return refuse(args, kwargs)
            code = np.where(mode == 1, 1, np.where(mode == -1, -1, 0)).astype(np.intc)
            try:
                code = np.broadcast_to(code, batch).reshape(n)
            except ValueError:
                return refuse(args, kwargs)
            keep.append(code)
            call += [_pointer(code), code.strides[0] // code.itemsize if n else 0]
        results = [np.empty((n, size), dtype=ctype) for _, _, size, ctype, _ in outputs]
        status = np.empty(n, dtype=np.int8)
        call += [_pointer(r) for r in results] + [_pointer(status)]
        if n:
            _run(cfunction, call, n, layout)
        shaped = [r.reshape(batch + shape) if dtype is None else
                  r.reshape(batch + shape).astype(dtype)
                  for r, (_, shape, _, _, dtype) in zip(results, outputs)]
        if with_status:
            return (*shaped, status.reshape(batch))
        return shaped[0] if len(shaped) == 1 else tuple(shaped)

    function.__name__ = function.__qualname__ = function_name
    parameters = [inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                    default=defaults.get(name, inspect.Parameter.empty))
                  for name in names]
    function.__signature__ = inspect.Signature(parameters)
    doc = getattr(numpy_function, "__doc__", None) or f"{function_name} (see hybrid8.generated)."
    function.__doc__ = doc.rstrip() + "\n\n    Compiled: the loop over the states runs in C.\n"
    return function


def _module(name: str, numpy_module: types.ModuleType, compiled: dict) -> types.ModuleType:
    """A module with the public functions of ``numpy_module``: the compiled ones where a batch
    entry point exists, the others (hand-composed in the NumPy template) rebound onto a copy of
    the NumPy module's namespace in which the compiled functions replace the NumPy ones."""
    namespace = dict(vars(numpy_module))
    namespace.update(compiled)
    module = types.ModuleType(f"hybrid8.compiled.{name}", (numpy_module.__doc__ or "").split("\n")[0]
                              + "\n\nCompiled (hybrid8.compiled): the same functions, looped in C.")
    public = list(getattr(numpy_module, "__all__", []))
    # an alias in the NumPy module (one function under two names) is compiled under both
    by_object = {id(getattr(numpy_module, name)): function for name, function in compiled.items()
                 if hasattr(numpy_module, name)}
    for attribute, value in vars(numpy_module).items():
        if attribute.isupper():                       # status codes, tolerances, L0
            setattr(module, attribute, value)
    for attribute in public:
        if attribute in compiled:
            value = compiled[attribute]
        elif id(getattr(numpy_module, attribute)) in by_object:
            value = by_object[id(getattr(numpy_module, attribute))]
            namespace[attribute] = value
        elif not isinstance(getattr(numpy_module, attribute), types.FunctionType):
            value = getattr(numpy_module, attribute)          # a constant (names)
        else:
            original = getattr(numpy_module, attribute)
            value = types.FunctionType(original.__code__, namespace, original.__name__,
                                       original.__defaults__, original.__closure__)
            value.__kwdefaults__ = original.__kwdefaults__
            value.__doc__ = original.__doc__
            value.__qualname__ = original.__qualname__
            namespace[attribute] = value
        setattr(module, attribute, value)
    module.__all__ = public
    module.numpy_module = numpy_module
    module.compiled = dict(compiled)        # every batch entry point by its program's name
    return module


def _open(folder: Path, robot, numpy_modules: dict) -> CompiledRobot:
    """The compiled modules of a verified cache entry. Raises :class:`Damaged` where its
    metadata or library do not fit together (the entry is then rebuilt), CompilerError where
    the library computes in another precision than double (the flags' doing: a rebuild would
    give the same)."""
    try:
        signatures = json.loads((folder / "signatures.json").read_text(encoding="utf-8"))
        prefix = signatures["prefix"]
        functions = signatures["functions"]
        if not isinstance(prefix, str) or not isinstance(functions, list):
            raise TypeError(prefix)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise Damaged(f"signatures.json is unreadable or malformed ({type(error).__name__})") from None
    try:
        library = ctypes.CDLL(str(folder / LIBRARY))
    except OSError as error:
        raise Damaged(f"the library does not load: {error}") from None
    try:
        return _bind(folder, robot, numpy_modules, library, signatures)
    except Damaged:
        _dlclose(library)
        raise


def _dlclose(library) -> None:
    """Unload a library that is being rebuilt, so that loading the same path again gives the
    new one (the loader reuses an open library of the same name)."""
    try:
        import _ctypes
        _ctypes.dlclose(library._handle)
    except (ImportError, AttributeError, OSError):
        pass


def _exported(library, name: str):
    try:
        function = library[name]
    except AttributeError:
        raise Damaged(f"the library lacks {name}") from None
    function.restype, function.argtypes = ctypes.c_int, []
    return function


def _bind(folder: Path, robot, numpy_modules: dict, library, signatures: dict) -> CompiledRobot:
    prefix = signatures["prefix"]
    abi = _exported(library, f"{prefix}batch_abi")()
    if signatures.get("abi") != ABI_VERSION or abi != ABI_VERSION:
        raise Damaged("a library of another calling convention")
    real_size = _exported(library, f"{prefix}batch_real_size")()
    if real_size != ctypes.sizeof(ctypes.c_double):
        kind = {4: "float", 16: "long double"}.get(real_size, f"{real_size}-byte")
        raise CompilerError(
            f"hybrid8.compiled: the library in {folder} computes in {kind} ({prefix}real is "
            f"{real_size} bytes), the compiled path in double; remove -D{prefix.upper()}FLOAT "
            f"(or what changes {prefix}real) from HYBRID8_CFLAGS or CC")
    compiled: dict[str, dict] = {kind: {} for kind in MODULES}
    try:
        for entry in signatures["functions"]:
            kind = entry["module"]
            numpy_function = getattr(numpy_modules[kind], entry["name"], None)
            try:
                cfunction = library[entry["symbol"]]
            except AttributeError:
                raise Damaged(f"the library lacks {entry['symbol']}") from None
            compiled[kind][entry["name"]] = _entry_point(cfunction, entry, numpy_function)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
        raise Damaged(f"signatures.json is malformed ({type(error).__name__})") from None
    modules = {kind: _module(kind, numpy_modules[kind], compiled[kind]) for kind in MODULES}
    for module in modules.values():
        module.library = library
    return CompiledRobot(robot=robot, folder=folder, modules=modules)


def _source_module(name: str, path: Path) -> types.ModuleType:
    module = types.ModuleType(name)
    try:
        exec(compile(path.read_text(encoding="utf-8"), str(path), "exec"), module.__dict__)
    except (OSError, ValueError, SyntaxError) as error:
        raise Damaged(f"{path.name} does not load ({type(error).__name__})") from None
    return module


# --------------------------------------------------------------------------- public API

_loaded: dict[str, CompiledRobot] = {}


def load(robot_file=None) -> CompiledRobot:
    """The compiled modules of a robot file (None: the embedded robot), built on first use
    and cached (see the module docstring). Returns a :class:`CompiledRobot` with
    ``kinematics`` and ``dynamics``.

    Raises :class:`hybrid8.robot.RobotFileError` for a bad robot file, :class:`CompilerError`
    (one line) where no C compiler exists or the build fails."""
    from ..robot import load_robot
    robot = load_robot(robot_file) if robot_file is not None else load_robot()
    default = load_robot()
    if robot.sha256 == default.sha256:
        return _load_embedded(default)
    key = f"{robot.sha256}:{os.environ.get('HYBRID8_CACHE', '')}"
    if key in _loaded:
        return _loaded[key]
    folder = cache_folder() / f"{robot.name}-{_key(robot.sha256.encode(), _derivation_text())}"
    def open_entry(folder):
        numpy_modules = {kind: _source_module(kind, folder / f"{kind}.py") for kind in MODULES}
        return _open(folder, robot, numpy_modules)
    _loaded[key] = ensure(folder, lambda folder: _robot_file_build(robot, folder), open_entry)
    return _loaded[key]


def _load_embedded(robot) -> CompiledRobot:
    import importlib

    import hybrid8
    key = f"<embedded>:{os.environ.get('HYBRID8_CACHE', '')}"
    if key in _loaded:
        return _loaded[key]
    c_dir = hybrid8.c_sources()
    prefix = robot.prefix
    header = (c_dir / f"{prefix}robot.h").read_text(encoding="utf-8")
    source = (c_dir / f"{prefix}robot.c").read_text(encoding="utf-8")
    folder = cache_folder() / f"{robot.name}-{_key(header.encode(), source.encode())}"
    numpy_modules = {kind: importlib.import_module(f"hybrid8.generated.{kind}") for kind in MODULES}
    _loaded[key] = ensure(folder, lambda folder: _embedded_build(robot, folder, header, source),
                          lambda folder: _open(folder, robot, numpy_modules))
    return _loaded[key]


def __getattr__(name: str):
    """``kinematics`` and ``dynamics`` of the embedded robot, built on first access."""
    if name in MODULES:
        value = getattr(_load_embedded_default(), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(MODULES))


def _load_embedded_default() -> CompiledRobot:
    from ..robot import load_robot
    return _load_embedded(load_robot())


def main(argv=None) -> int:
    """``python3 -m hybrid8.app.compiled [ROBOT_FILE]``: build (or find) the compiled library of
    the embedded robot or of ROBOT_FILE and print its cache folder; one-line errors, status 2."""
    from ..robot import RobotFileError
    args = sys.argv[1:] if argv is None else list(argv)
    if len(args) > 1 or any(a.startswith("-") for a in args):
        print("usage: python3 -m hybrid8.app.compiled [ROBOT_FILE]", file=sys.stderr)
        return 2
    try:
        built = load(args[0] if args else None)
    except (CompilerError, RobotFileError) as error:
        print(error, file=sys.stderr)
        return 2
    print(built.folder)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

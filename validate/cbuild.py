"""Build the generated C library and call it from Python (a validation helper, not a test).

``load()`` compiles ``generated/c/*.c`` into a shared library (``-O2 -fPIC -shared``, double or
float, plus any extra flags), caches it in a temporary directory keyed by a hash of the sources,
the compiler and the flags, and returns a :class:`CLibrary` whose attributes are thin ctypes
wrappers, one per function of the header::

    lib = load()                           # double; load("float") for -DH8_FLOAT (symbols _f32)
    status, out = lib.serial_fk(theta)     # theta: (5,) or (..., 5)
    out["T"]                               # (16,) or (..., 16), the C shape; see CFunction.shapes

The wrappers are generic: the prototypes are parsed from the header, where they are regular:
``const h8_real x[N]`` (input array), ``h8_real y[N]`` / ``h8_real y[R][C]`` / ``int b[N]`` /
``h8_real *d`` (outputs), ``int mode`` / ``h8_real tol`` (scalar inputs). So new functions
(dynamics: ``h8_serial_rnea``, ``h8_parallel_id``, ``h8_id``) work without edits here, including
optional pointers: pass ``None`` for an input array to pass NULL, and ``name=None`` as a keyword
to pass NULL for an output (it is then ``None`` in the result).

Inputs may carry leading batch dimensions (broadcast against each other); the wrapper loops in
Python over the batch and returns a status array of the batch shape and outputs of shape
``batch + C shape``. Outputs are pre-filled with ``fill`` (default NaN, ints -999999) so that a
caller can check that a failing call leaves them untouched.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["ROOT", "C_DIR", "HEADER", "SOURCES", "STRICT_FLAGS", "CompileError", "CParam",
           "CFunction", "CLibrary", "which", "missing", "parse_header", "compile_c",
           "build_library", "load", "cache_dir", "status_names", "real_prefix", "symbol_suffix"]

ROOT = Path(__file__).resolve().parents[1]
C_DIR = ROOT / "generated" / "c"
HEADER = C_DIR / "h8_robot.h"
SOURCES = tuple(sorted(C_DIR.glob("*.c")))

#: The warning set of the firmware build (docs/c_api.md): must compile clean.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow",
                "-Wconversion", "-Wdouble-promotion", "-Wcast-qual", "-Wstrict-prototypes",
                "-Wmissing-prototypes")

INT_FILL = -999999


class CompileError(RuntimeError):
    """A compiler or linker run failed; the message holds the command and its output."""



def cpu_has(flag: str) -> bool:
    """Whether /proc/cpuinfo lists ``flag`` (False where it cannot be read)."""
    try:
        return re.search(rf"\b{flag}\b", Path("/proc/cpuinfo").read_text()) is not None
    except OSError:
        return False


def kernel_builds(fma_define: str) -> list[tuple[str, list[str]]]:
    """The (compiler, flags) builds in which the trigonometric kernels' accuracy is measured:
    gcc -O2; on x86-64 with AVX2 and FMA also gcc -O3 -march=native in GNU C (-ffp-contract=fast:
    the compiler fuses a*b + c on its own) and in ISO C with ``fma_define`` (the kernels' own
    fma() calls); clang -O2."""
    import platform
    builds = [("gcc", ["-std=c99", "-O2"])]
    if platform.machine() in ("x86_64", "AMD64") and cpu_has("avx2") and cpu_has("fma"):
        builds.append(("gcc", ["-std=gnu99", "-O3", "-march=native"]))
        builds.append(("gcc", ["-std=c99", "-O3", "-march=native", fma_define]))
    builds.append(("clang", ["-std=c99", "-O2"]))
    return builds

def which(tool: str) -> str | None:
    """Full path of ``tool`` on PATH, or None."""
    return shutil.which(tool)


def missing(*tools: str) -> list[str]:
    """The tools of ``tools`` that are not on PATH (for ``pytest.skip`` messages)."""
    return [t for t in tools if which(t) is None]


def default_cc() -> str:
    """``$CC`` if set, else gcc, else cc, else clang."""
    if os.environ.get("CC"):
        return os.environ["CC"]
    for cc in ("gcc", "cc", "clang"):
        if which(cc):
            return cc
    return "cc"


def cache_dir() -> Path:
    """``$H8_CBUILD_CACHE`` or ``<tmp>/hybrid8-cbuild-<uid>``: built libraries, keyed by hash."""
    path = os.environ.get("H8_CBUILD_CACHE")
    if path:
        root = Path(path)
    else:
        uid = os.getuid() if hasattr(os, "getuid") else 0
        root = Path(tempfile.gettempdir()) / f"hybrid8-cbuild-{uid}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def compile_c(cmd: list[str], *, cwd: Path | None = None, timeout: float = 120.0) \
        -> subprocess.CompletedProcess:
    """Run a compiler command; raise :class:`CompileError` with its output on failure."""
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise CompileError(f"command failed ({proc.returncode}): {' '.join(map(str, cmd))}\n"
                           f"{proc.stdout}{proc.stderr}")
    return proc


def wrapper_library(tag: str, source: str, cc: str, flags: list[str]) -> ctypes.CDLL:
    """A test translation unit ``source`` built by ``cc`` with ``flags`` into a shared library
    (cached under :func:`cache_dir`, keyed by the source, compiler and flags; built under a
    temporary name and renamed, so concurrent runs never load a half-written file), loaded."""
    key = hashlib.sha256("\0".join([source, cc, *flags]).encode()).hexdigest()[:16]
    out = cache_dir() / f"{tag}-{key}.so"
    if not out.exists():
        tmp = out.with_suffix(f".{os.getpid()}-{time.monotonic_ns()}.tmp")
        wrapper = cache_dir() / f"{tag}-wrapper-{key}.c"
        wrapper.write_text(source)
        try:
            compile_c([cc, *flags, "-fPIC", "-shared", f"-I{C_DIR}", wrapper, "-o", tmp, "-lm"])
            tmp.replace(out)
        finally:
            if tmp.exists():
                tmp.unlink()
    return ctypes.CDLL(str(out))


def kernel_loop_lines(text: str, signature: str, block_macro: str, span: int = 120) -> set[int]:
    """Line numbers (1-based) in ``text`` of the loops ``for (j = 0; j < <block_macro>; ++j) {``
    within ``span`` lines after the kernel's ``signature``."""
    start = text.index(signature)
    lines = text[:start].count("\n")
    body = text[start:].split("\n")
    return {lines + i + 1 for i, line in enumerate(body[:span])
            if re.match(rf"\s*for \(j = 0; j < {block_macro}; \+\+j\) \{{$", line)}


def gcc_vectorised_lines(source: str, flags: list[str], folder: Path) -> set[int]:
    """Line numbers of ``source`` (a test translation unit) whose loops gcc reports as
    vectorised (``-fopt-info-vec-optimized``) when compiling it with ``flags``."""
    wrapper = folder / "kernel_wrapper.c"
    wrapper.write_text(source)
    proc = compile_c(["gcc", "-std=c99", *flags, "-fopt-info-vec-optimized", f"-I{C_DIR}", "-c",
                      wrapper, "-o", folder / "kernel_wrapper.o"])
    return {int(m.group(1)) for m in re.finditer(
        rf"{re.escape(wrapper.name)}:(\d+):\d+: optimized: loop vectorized", proc.stderr)}


def _sources_digest(paths) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).name.encode())
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def _compiler_id(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True,
                              timeout=30).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return cc


def build_library(real: str = "double", extra_flags=(), *, cc: str | None = None,
                  c_dir: Path = C_DIR) -> Path:
    """Compile every ``*.c`` of ``c_dir`` into a shared library and return its path.

    ``real``: "double" or "float" (``-DH8_FLOAT``, i.e. ``-D<PREFIX>FLOAT``); ``extra_flags``
    are appended after ``-std=c99 -O2 -fPIC -shared``. Cached by the hash of the sources, the
    header, the compiler and the flags; the file appears atomically (parallel runs are safe)."""
    if real not in ("double", "float"):
        raise ValueError(f"real must be 'double' or 'float', got {real!r}")
    cc = cc or default_cc()
    c_dir = Path(c_dir)
    sources = sorted(c_dir.glob("*.c"))
    headers = sorted(c_dir.glob("*.h"))
    if not sources:
        raise FileNotFoundError(f"no C sources in {c_dir}")
    prefix = real_prefix(headers[0].read_text()) if headers else "h8_"
    flags = ["-std=c99", "-O2", "-fPIC", "-shared"]
    if real == "float":
        flags.append(f"-D{prefix.upper()}FLOAT")
    flags += list(extra_flags)
    key = hashlib.sha256("\0".join([_sources_digest(sources + headers), _compiler_id(cc), cc]
                                   + flags).encode()).hexdigest()[:20]
    out = cache_dir() / f"lib{prefix}robot-{real}-{key}.so"
    if out.exists():
        return out
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    os.close(fd)
    try:
        compile_c([cc, *flags, f"-I{c_dir}", *sources, "-o", tmp, "-lm"])
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


# --------------------------------------------------------------------------- header parsing

@dataclass(frozen=True)
class CParam:
    """One parameter of a prototype. ``kind``: "in" (const array or pointer), "out" (non-const
    array or pointer) or "scalar" (by value); ``base``: "real" or "int"; ``shape``: the C array
    dimensions (``()`` for scalars and plain pointers, which point to one element);
    ``nullable``: the header comment above the prototype says this pointer may be NULL
    (``name [..]: ... NULL ...`` or ``name (may be NULL)``)."""
    name: str
    kind: str
    base: str
    shape: tuple[int, ...]
    pointer: bool = False
    nullable: bool = False

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


@dataclass
class CFunction:
    """A parsed prototype. ``shapes``: name -> documented shape (the header comment's
    ``name [4x4]``, else the C shape), for reshaping to the NumPy module's layout."""
    cname: str
    name: str
    params: list[CParam]
    shapes: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @property
    def inputs(self) -> list[CParam]:
        return [p for p in self.params if p.kind in ("in", "scalar")]

    @property
    def outputs(self) -> list[CParam]:
        return [p for p in self.params if p.kind == "out"]


_PROTO = re.compile(r"(/\*(?:(?!\*/).)*\*/\s*)?\bint\s+(\w+)\s*\(([^()]*)\)\s*;", re.S)
_PARAM = re.compile(r"^(const\s+)?(\w+)\s*(\*?)\s*(\w+)\s*((?:\[\s*\d+\s*\])*)$")
_DOC_SHAPE = re.compile(r"^\s*\*\s+(\w+)\s+\[(\d+(?:x\d+)*)\]:", re.M)


def _documented_nullable(comment: str, name: str) -> bool:
    for line in comment.splitlines():
        m = re.match(r"^\s*\*\s+(\w+)\s+\[[\dx]+\]:(.*)$", line)
        if m and m.group(1) == name and re.search(r"\bNULL\b", m.group(2)):
            return True
    flat = " ".join(comment.split())
    return bool(re.search(rf"(?<![\w]){re.escape(name)}(?:\[\w+\])?\s*\(may be NULL\)", flat))


def real_prefix(header_text: str) -> str:
    """The symbol prefix (``h8_``) from ``typedef double <prefix>real;``."""
    m = re.search(r"typedef\s+double\s+(\w*)real\s*;", header_text)
    if not m:
        raise ValueError("header has no 'typedef double <prefix>real;'")
    return m.group(1)


def symbol_suffix(header_text: str, real: str) -> str:
    """The suffix of the symbols behind the public names in a ``real`` build: ``"_f32"`` for
    float (``#define <PREFIX>SYMBOL_SUFFIX "_f32"`` in the header's float branch), ``""`` for
    double."""
    if real == "double":
        return ""
    m = re.search(r'#define\s+\w*SYMBOL_SUFFIX\s+"(\w+)"', header_text)
    if not m:
        raise ValueError("header has no float SYMBOL_SUFFIX")
    return m.group(1)


def status_names(header_text: str) -> dict[str, int]:
    """``#define <PREFIX>E_NAME (-k)`` and ``<PREFIX>OK`` of the header: name -> value."""
    return {m.group(1): int(m.group(2)) for m in
            re.finditer(r"#define\s+(\w+(?:_E_\w+|_OK))\s+\(?(-?\d+)\)?", header_text)}


def parse_header(text: str) -> dict[str, CFunction]:
    """Every ``int <prefix>name(...);`` prototype of the header: name (without prefix) ->
    :class:`CFunction`. Raises ValueError on a parameter it cannot classify, so that a new,
    irregular signature is noticed rather than mis-called."""
    prefix = real_prefix(text)
    real = f"{prefix}real"
    functions = {}
    comments = [(c.start(), c.end()) for c in re.finditer(r"/\*.*?\*/", text, re.S)]
    for m in _PROTO.finditer(text):
        comment, cname, args = m.group(1) or "", m.group(2), m.group(3)
        if not cname.startswith(prefix) or any(a <= m.start(2) < b for a, b in comments):
            continue
        # only the comment directly above (the regex may have swallowed earlier text)
        comment = comment[comment.rfind("/*"):]
        params = []
        for raw in args.split(","):
            raw = " ".join(raw.split())
            if not raw or raw == "void":
                continue
            pm = _PARAM.match(raw)
            if not pm:
                raise ValueError(f"{cname}: cannot parse parameter {raw!r}")
            const, ctype, star, name, dims = pm.groups()
            if ctype == real:
                base = "real"
            elif ctype == "int":
                base = "int"
            else:
                raise ValueError(f"{cname}: unsupported parameter type {ctype!r} in {raw!r}")
            shape = tuple(int(d) for d in re.findall(r"\d+", dims))
            if shape or star:
                kind = "in" if const else "out"
            else:
                kind = "scalar"
            params.append(CParam(name, kind, base, shape, bool(star)))
        params = [CParam(p.name, p.kind, p.base, p.shape, p.pointer,
                         p.kind != "scalar" and _documented_nullable(comment, p.name))
                  for p in params]
        shapes = {p.name: p.shape for p in params}
        for dm in _DOC_SHAPE.finditer(comment):
            name, dims = dm.group(1), tuple(int(d) for d in dm.group(2).split("x"))
            if name in shapes and int(np.prod(dims)) == int(np.prod(shapes[name] or (1,))):
                shapes[name] = dims
        functions[cname[len(prefix):]] = CFunction(cname, cname[len(prefix):], params, shapes)
    return functions


# --------------------------------------------------------------------------- ctypes wrappers

class Outputs(dict):
    """Output arrays by name, in prototype order; also as attributes (``out.T``)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


class _Wrapper:
    """Callable for one C function: ``f(*inputs, fill=nan, **named)`` -> ``(status, Outputs)``."""

    def __init__(self, lib: "CLibrary", fn: CFunction):
        self.lib, self.fn = lib, fn
        self.cfunc = getattr(lib.dll, fn.cname + lib.symbol_suffix)
        self.cfunc.restype = ctypes.c_int
        real_c = ctypes.c_float if lib.real == "float" else ctypes.c_double
        self.cfunc.argtypes = [
            (ctypes.c_int if p.base == "int" else real_c) if p.kind == "scalar" else ctypes.c_void_p
            for p in fn.params]
        self.__doc__ = f"{fn.cname}({', '.join(p.name for p in fn.params)})"
        self.__name__ = fn.name

    def __repr__(self):
        return f"<C {self.__doc__}>"

    def __call__(self, *args, fill=None, **named):
        fn, real = self.fn, self.lib.dtype
        inputs = fn.inputs
        if len(args) > len(inputs):
            raise TypeError(f"{fn.cname} takes {len(inputs)} inputs, got {len(args)}")
        values = {p.name: a for p, a in zip(inputs, args)}
        for k, v in named.items():
            if k not in {p.name for p in fn.params}:
                raise TypeError(f"{fn.cname} has no parameter {k!r}")
            if k in values:
                raise TypeError(f"{fn.cname}: {k!r} given twice")
            values[k] = v
        absent = [p.name for p in inputs if p.name not in values]
        if absent:
            raise TypeError(f"{fn.cname}: missing {absent}")
        # convert and find the batch shape
        arrays, batch_shapes = {}, []
        for p in inputs:
            v = values[p.name]
            if v is None:
                if p.kind == "scalar":
                    raise TypeError(f"{fn.cname}: scalar {p.name!r} cannot be None")
                arrays[p.name] = None
                continue
            dtype = np.intc if p.base == "int" else real
            a = np.asarray(v, dtype=dtype)
            if p.kind == "scalar":
                batch_shapes.append(a.shape)
            else:
                if a.shape[a.ndim - len(p.shape):] == p.shape and a.ndim >= len(p.shape):
                    batch_shapes.append(a.shape[:a.ndim - len(p.shape)])
                elif a.ndim >= 1 and a.shape[-1] == p.size:
                    a = a.reshape(a.shape[:-1] + p.shape) if p.shape else a[..., 0]
                    batch_shapes.append(a.shape[:a.ndim - len(p.shape)])
                elif a.ndim >= 2 and p.shape == (p.size,) and a.shape[-2] * a.shape[-1] == p.size:
                    a = a.reshape(a.shape[:-2] + p.shape)       # e.g. T as (..., 4, 4)
                    batch_shapes.append(a.shape[:-1])
                else:
                    raise ValueError(f"{fn.cname}: {p.name} must end in shape {p.shape}, "
                                     f"got {a.shape}")
            arrays[p.name] = a
        batch = np.broadcast_shapes(*batch_shapes) if batch_shapes else ()
        n = int(np.prod(batch)) if batch else 1
        flat_in = {}
        for p in inputs:
            a = arrays[p.name]
            if a is None:
                flat_in[p.name] = None
            elif p.kind == "scalar":
                flat_in[p.name] = np.broadcast_to(a, batch).reshape(n)
            else:
                flat_in[p.name] = np.ascontiguousarray(
                    np.broadcast_to(a, batch + p.shape).reshape(n, p.size))
        outs = {}
        for p in fn.outputs:
            if p.name in values and values[p.name] is None:
                outs[p.name] = None
                continue
            if p.base == "int":
                outs[p.name] = np.full((n, p.size), INT_FILL if fill is None else fill,
                                       dtype=np.intc)
            else:
                outs[p.name] = np.full((n, p.size), np.nan if fill is None else fill,
                                       dtype=real)
        status = np.empty(n, dtype=np.int64)
        cfunc = self.cfunc
        ptrs = {k: (None if v is None else (v.ctypes.data, v.strides[0]))
                for k, v in list(flat_in.items()) + list(outs.items())
                if not (v is not None and v.ndim == 1)}
        scalars = {k: v for k, v in flat_in.items() if v is not None and v.ndim == 1}
        for i in range(n):
            call = []
            for p in fn.params:
                if p.kind == "scalar":
                    call.append(scalars[p.name][i].item())
                else:
                    ptr = ptrs[p.name]
                    call.append(None if ptr is None else ptr[0] + i * ptr[1])
            status[i] = cfunc(*call)
        result = Outputs()
        for p in fn.outputs:
            o = outs[p.name]
            result[p.name] = None if o is None else o.reshape(batch + (p.shape or ()))
        if batch == ():
            return int(status[0]), result
        return status.reshape(batch), result


class CLibrary:
    """A loaded build of the generated C: ``lib.<name>`` or ``lib.h8_<name>`` is the wrapper
    of each function of the header; ``lib.functions``: name -> :class:`CFunction`;
    ``lib.status``: status macro -> value; ``lib.dtype``: numpy real type."""

    def __init__(self, path: Path, real: str = "double", header: Path = HEADER):
        self.path = Path(path)
        self.real = real
        self.dtype = np.float32 if real == "float" else np.float64
        text = Path(header).read_text()
        self.prefix = real_prefix(text)
        self.symbol_suffix = symbol_suffix(text, real)
        self.functions = parse_header(text)
        self.status = status_names(text)
        self.dll = ctypes.CDLL(str(self.path))
        self._wrappers = {}

    def __getattr__(self, name):
        if name.startswith("_") and not name.startswith(self.__dict__.get("prefix", "h8_")):
            raise AttributeError(name)
        key = name[len(self.prefix):] if name.startswith(self.prefix) else name
        if key not in self.functions:
            raise AttributeError(f"{name}: not a function of {self.path.name}")
        if key not in self._wrappers:
            self._wrappers[key] = _Wrapper(self, self.functions[key])
        return self._wrappers[key]

    def __dir__(self):
        return list(super().__dir__()) + list(self.functions)

    def __repr__(self):
        return f"<CLibrary {self.real} {self.path}>"


@lru_cache(maxsize=None)
def _load(real: str, extra_flags: tuple, cc: str | None, c_dir: str) -> CLibrary:
    path = build_library(real, extra_flags, cc=cc, c_dir=Path(c_dir))
    header = sorted(Path(c_dir).glob("*.h"))[0]
    return CLibrary(path, real, header)


def load(real: str = "double", extra_flags=(), *, cc: str | None = None,
         c_dir: Path = C_DIR) -> CLibrary:
    """Build (or reuse) and load the library: see :func:`build_library`. Cached per process."""
    return _load(real, tuple(extra_flags), cc, str(c_dir))

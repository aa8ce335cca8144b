"""The generated C compiles clean under the firmware warning set, in double and in float.

- ``test_strict_compile``: ``generated/c/*.c`` with gcc and clang at ``-std=c99 -Wall -Wextra
  -Werror -pedantic -Wshadow -Wconversion -Wdouble-promotion -Wcast-qual -Wstrict-prototypes
  -Wmissing-prototypes`` (cbuild.STRICT_FLAGS), at -O0 and -O2 (some warnings need the
  optimiser), double and ``-DH8_FLOAT``;
- ``test_header_standalone``: a translation unit that includes only the header, as C99 under the
  same flags and as C++ (the header's ``extern "C"`` block);
- ``test_float_build_is_single_precision``: the float build uses float literals and the f math
  functions only: the preprocessed source (system headers stubbed out) has no unsuffixed
  floating constant and no call of a double math function, the object's undefined symbols are
  ``sinf``/``cosf``/... only, and (x86-64) its assembly has no double-precision instruction;
- ``test_double_build_symbols``: the double object needs nothing beyond libm's double functions
  (and the compiler's memcpy/memset): freestanding apart from <math.h>;
- ``test_refuses_fast_math``: the sources stop with ``#error`` under -ffast-math, -Ofast and
  -ffinite-math-only (gcc and clang): the NaN/Inf status checks need IEEE arithmetic;
- ``test_public_symbols_per_precision``: every prototype of both headers is defined under its
  public name in the double object and under the name plus ``_f32`` in the float object;
- ``test_mixed_precision_does_not_link``: a caller built for double linked to the float library
  (and the reverse) fails to link, naming the missing symbol; matching pairs link and run.
"""
from __future__ import annotations

import platform
import re
from pathlib import Path
import subprocess

import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

SOURCES = [str(p) for p in cbuild.SOURCES]
HEADER = cbuild.HEADER
PREFIX = cbuild.real_prefix(HEADER.read_text())
FLOAT_DEFINE = f"-D{PREFIX.upper()}FLOAT"
MATH = ("sin", "cos", "tan", "sqrt", "atan2", "atan", "asin", "acos", "fabs", "pow", "exp",
        "log", "hypot", "fmod", "floor", "ceil", "sincos", "round", "fmin", "fmax", "copysign",
        "fma")
#: symbols a C compiler may emit calls to even in freestanding code
COMPILER_SUPPORT = {"memcpy", "memset", "memmove"}


def _need(tool):
    if cbuild.missing(tool):
        pytest.skip(f"{tool} not on PATH")


def _defines(real):
    return [FLOAT_DEFINE] if real == "float" else []


@pytest.mark.parametrize("opt", ["-O0", "-O2"])
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_strict_compile(cc, real, opt, tmp_path):
    _need(cc)
    for src in SOURCES:
        cbuild.compile_c([cc, *cbuild.STRICT_FLAGS, opt, *_defines(real), f"-I{cbuild.C_DIR}",
                          "-c", src, "-o", tmp_path / "out.o"])


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc,cxx", [("gcc", "g++"), ("clang", "clang++")])
def test_header_standalone(cc, cxx, real, tmp_path):
    _need(cc)
    tu = tmp_path / "only_header.c"
    tu.write_text(f'#include "{HEADER.name}"\n'
                  f"int use_{PREFIX}header(void);\n"
                  f"int use_{PREFIX}header(void) {{ return (int)sizeof({PREFIX}real); }}\n")
    cbuild.compile_c([cc, *cbuild.STRICT_FLAGS, *_defines(real), f"-I{cbuild.C_DIR}", "-c", tu,
                      "-o", tmp_path / "h.o"])
    if cbuild.missing(cxx):
        return
    cpp = tmp_path / "only_header.cpp"
    cpp.write_text(tu.read_text())
    cbuild.compile_c([cxx, "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic",
                      *_defines(real), f"-I{cbuild.C_DIR}", "-c", cpp, "-o", tmp_path / "hpp.o"])


def _undefined(obj, nm="nm"):
    out = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def _unsuffixed_float_constants(text):
    """Floating constants (with a '.' or an exponent) not followed by an f/F suffix."""
    pattern = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)"
                         r"([fFlL]?)(?![\w.])")
    return sorted({m.group(1) for m in pattern.finditer(text) if m.group(2) not in ("f", "F")})


def test_float_build_is_single_precision(tmp_path):
    cc = cbuild.default_cc()
    _need(cc)
    _need("nm")
    # 1. preprocessed source, with the system headers replaced by empty stubs
    stubs = tmp_path / "stubs"
    stubs.mkdir()
    for name in ("math.h", "stddef.h", "stdint.h"):
        (stubs / name).write_text("")
    problems = []
    for src in SOURCES:
        text = cbuild.compile_c([cc, "-E", "-P", "-nostdinc", f"-I{stubs}", f"-I{cbuild.C_DIR}",
                                 FLOAT_DEFINE, src]).stdout
        doubles = _unsuffixed_float_constants(text)
        if doubles:
            problems.append(f"{src}: double constants in the float build: {doubles[:10]}")
        calls = sorted(set(re.findall(r"\b(" + "|".join(MATH) + r")\s*\(", text)))
        if calls:
            problems.append(f"{src}: double math functions in the float build: {calls}")
        if not re.search(r"\bsinf\s*\(", text):
            problems.append(f"{src}: no sinf call at all -- did the macro mapping change?")
    # 2. undefined symbols of the object (-O0: no libcall folding hides anything; -O2: the
    #    compiler may turn sinf+cosf into sincosf, which is fine)
    for opt in ("-O0", "-O2"):
        for src in SOURCES:
            obj = tmp_path / f"float{opt}-{Path(src).stem}.o"
            cbuild.compile_c([cc, "-std=c99", opt, FLOAT_DEFINE, f"-I{cbuild.C_DIR}", "-c",
                              src, "-o", obj])
            bad = sorted(s for s in _undefined(obj) if s not in COMPILER_SUPPORT
                         and not (s.endswith("f") and s[:-1] in MATH))
            if bad:
                problems.append(f"float object {opt} of {src} needs non-float symbols: {bad}")
    # 3. x86-64: no double-precision SSE instruction in the float assembly
    if platform.machine() in ("x86_64", "AMD64"):
        asm = "".join(cbuild.compile_c([cc, "-std=c99", "-O2", FLOAT_DEFINE, f"-I{cbuild.C_DIR}",
                                        "-S", "-o", "-", src]).stdout for src in SOURCES)
        dp = sorted(set(re.findall(r"^\s+(v?(?:add|sub|mul|div|sqrt|min|max|u?comi|cvtss2|"
                                   r"cvtsi2|movap|fmadd\w*)sd)\b", asm, re.M)))
        if dp:
            problems.append(f"double-precision instructions in the float build: {dp}")
    assert not problems, "\n".join(problems)


def test_double_build_symbols(tmp_path):
    cc = cbuild.default_cc()
    _need(cc)
    _need("nm")
    for src in SOURCES:
        obj = tmp_path / f"double-{Path(src).stem}.o"
        cbuild.compile_c([cc, "-std=c99", "-O2", f"-I{cbuild.C_DIR}", "-c", src, "-o", obj])
        bad = sorted(s for s in _undefined(obj) if s not in COMPILER_SUPPORT and s not in MATH
                     and not s.startswith(PREFIX))   # the geometry file may call the folded API
        assert not bad, f"{src} needs more than <math.h>: {bad}"


FAST_MATH_FLAGS = [["-ffast-math"], ["-Ofast"], ["-ffinite-math-only"]]


@pytest.mark.parametrize("flags", FAST_MATH_FLAGS, ids=lambda f: " ".join(f))
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_refuses_fast_math(cc, flags, tmp_path):
    _need(cc)
    for src in SOURCES:
        for real in ("double", "float"):
            # the #error fires in the preprocessor: -E is enough (and fast)
            proc = subprocess.run([cc, "-std=c99", "-O2", *flags, *_defines(real),
                                   f"-I{cbuild.C_DIR}", "-E", src, "-o", str(tmp_path / "x.i")],
                                  capture_output=True, text=True)
            assert proc.returncode != 0, f"{cc} {flags} compiled {src} ({real})"
            assert "IEEE" in proc.stderr and "#error" in proc.stderr, proc.stderr


def _defined(obj, nm="nm"):
    out = subprocess.run([nm, "-g", "--defined-only", str(obj)], capture_output=True, text=True,
                         check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def test_public_symbols_per_precision(tmp_path):
    cc = cbuild.default_cc()
    _need(cc)
    _need("nm")
    suffix = cbuild.symbol_suffix(HEADER.read_text(), "float")
    assert suffix, "the float build needs a symbol suffix"
    public = set()
    for header in sorted(cbuild.C_DIR.glob("*.h")):
        code = re.sub(r"/\*.*?\*/", " ", header.read_text(), flags=re.S)
        public |= set(re.findall(rf"\bint\s+({PREFIX}\w+)\s*\(", code))
    assert {f.cname for f in cbuild.parse_header(HEADER.read_text()).values()} <= public
    assert f"{PREFIX}fk" in public and f"{PREFIX}geometry_default" in public
    for real in ("double", "float"):
        defined = set()
        for src in SOURCES:
            obj = tmp_path / f"{real}-{Path(src).stem}.o"
            cbuild.compile_c([cc, "-std=c99", "-O0", *_defines(real), f"-I{cbuild.C_DIR}",
                              "-c", src, "-o", obj])
            defined |= _defined(obj)
        expected = {name + (suffix if real == "float" else "") for name in public}
        assert expected <= defined, f"{real}: missing {sorted(expected - defined)}"
        ours = {name for name in defined if name.startswith(PREFIX)}
        assert ours == expected, f"{real}: unexpected public symbols {sorted(ours - expected)}"


CALLER = f"""#include <stdio.h>
#include "{HEADER.name}"
int main(void)
{{
    const {PREFIX}real theta[5] = {{0.1, 0.2, 0.3, 0.4, 0.5}};
    {PREFIX}real T[16];
    const int status = {PREFIX}serial_fk(theta, T);
    printf("%d %.6f\\n", status, (double)T[3]);
    return status;
}}
"""


@pytest.mark.parametrize("caller,library", [("double", "float"), ("float", "double"),
                                            ("double", "double"), ("float", "float")])
def test_mixed_precision_does_not_link(caller, library, tmp_path):
    cc = cbuild.default_cc()
    _need(cc)
    objects = []
    for src in SOURCES:
        obj = tmp_path / f"lib-{Path(src).stem}.o"
        cbuild.compile_c([cc, "-std=c99", "-O0", *_defines(library), f"-I{cbuild.C_DIR}", "-c",
                          src, "-o", obj])
        objects.append(obj)
    archive = tmp_path / "librobot.a"
    subprocess.run(["ar", "rcs", str(archive), *map(str, objects)], check=True)
    main = tmp_path / "main.c"
    main.write_text(CALLER)
    exe = tmp_path / "main"
    proc = subprocess.run([cc, "-std=c99", *_defines(caller), f"-I{cbuild.C_DIR}", str(main),
                           str(archive), "-lm", "-o", str(exe)], capture_output=True, text=True)
    if caller != library:
        assert proc.returncode != 0, "a mixed-precision program linked"
        missing = f"{PREFIX}serial_fk" + ("_f32" if caller == "float" else "")
        assert missing in proc.stderr, proc.stderr
    else:
        assert proc.returncode == 0, proc.stderr
        run = subprocess.run([str(exe)], capture_output=True, text=True)
        assert run.returncode == 0 and run.stdout.startswith("0 "), run.stdout

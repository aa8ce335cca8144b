"""The generated C's vector sin/cos kernel, ``<prefix>sincos_n`` (templates/c/_math.c.jinja),
against an independent reference: sin/cos in x87 extended precision (``numpy.longdouble``,
64-bit significand), itself checked against mpmath at 200 bits on a subsample.

The kernel is static in the generated sources, so a test translation unit holds
``generated/c/<prefix>robot.c`` up to the end of the kernel and exports it. Every build below is measured:

- accuracy, in ulps of the correctly rounded result (|kernel - reference| / ulp(reference
  rounded to the build's type)), over

  * the joint range: 200 000 uniform draws in [-2 pi, 2 pi] plus a regular grid of 100 001 points;
  * the whole fast range |x| <= bound (1e5 in double, 6000 in float): uniform draws and
    log-uniform magnitudes down to the smallest normal number;
  * the hardest inputs of the argument reduction: for every k with |k pi/2| <= bound, the
    floating-point numbers nearest to k pi/2 and their neighbours (the smallest |x - k pi/2|;
    in double these send their call to libm, checked bitwise below);
  * beyond the bound and non-finite (the libm fallback; NaN and +-Inf give NaN).

  The samples are passed in calls of 8 entries (a generated function's call has at most 8), so
  that an entry that sends its call to libm takes only its neighbours along.

  Worst measured (gcc 12 -O2, -O3 -march=native with contraction, -O3 -march=native
  -DH8_USE_FMA, clang 14 -O2): double 0.79 ulp (0.785 with Horner's scheme, 0.792 with
  Estrin's), float
  0.86 ulp; an exhaustive ad hoc run over
  every float in [-6000, 6000] against double libm gave 0.87 (sin) and 0.88 (cos) ulp
  (docs/c_runtime.md). Asserted: ``MAX_ULP`` = 1 ulp, both precisions.
- the value of one entry does not depend on n, on its position in the array or on the other
  entries (unless one of them sends the whole call to libm);
- gcc vectorises the kernel's loop at -O2 and -O3 (``-fopt-info-vec-optimized``);
- the float kernel is single precision: no double-precision instruction in its x86-64 assembly
  and no ``__aeabi_d*`` helper in its Cortex-M4F object.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import platform
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

HEADER_TEXT = cbuild.HEADER.read_text()
PREFIX = cbuild.real_prefix(HEADER_TEXT)
SOURCE = cbuild.C_DIR / f"{PREFIX}robot.c"
FLOAT_DEFINE = f"-D{PREFIX.upper()}FLOAT"
FMA_DEFINE = f"-D{PREFIX.upper()}USE_FMA"
MAX_ULP = 1.0
BOUND = {"double": 1e5, "float": 6000.0}
DTYPE = {"double": np.float64, "float": np.float32}
LD = np.longdouble
EXTENDED = np.finfo(LD).nmant >= 63



def _kernel_source(text: str) -> str:
    """The generated source up to the end of the kernel (header include, <math.h>, the
    internal macros and <prefix>sincos_n), without the functions after it: compiles fast."""
    start = text.index(f"static void {PREFIX}sincos_n(int n, const {PREFIX}real *x, "
                       f"{PREFIX}real *c, {PREFIX}real *s)\n{{")
    return text[:text.index("\n}\n", start) + 3]


KERNEL = _kernel_source(SOURCE.read_text())
WRAPPER = KERNEL + f"""
void test_sincos(int n, const {PREFIX}real *x, {PREFIX}real *c, {PREFIX}real *s);
void test_sincos(int n, const {PREFIX}real *x, {PREFIX}real *c, {PREFIX}real *s)
{{
    {PREFIX}sincos_n(n, x, c, s);
}}
/* calls of 8 entries (the length of a generated function's call, at most): an entry that sends
 * its call to libm takes only its 7 neighbours along */
void test_sincos_calls(int n, const {PREFIX}real *x, {PREFIX}real *c, {PREFIX}real *s);
void test_sincos_calls(int n, const {PREFIX}real *x, {PREFIX}real *c, {PREFIX}real *s)
{{
    int i;
    for (i = 0; i < n; i += 8) {PREFIX}sincos_n(n - i < 8 ? n - i : 8, x + i, c + i, s + i);
}}
"""


BUILDS = cbuild.kernel_builds(FMA_DEFINE)


def _wrapper_file(tmp: Path) -> Path:
    path = tmp / "sincos_wrapper.c"
    path.write_text(WRAPPER)
    return path


def _library(cc: str, flags: list[str], real: str):
    if cbuild.missing(cc):
        pytest.skip(f"{cc} not on PATH")
    flags = flags + ([FLOAT_DEFINE] if real == "float" else [])
    lib = cbuild.wrapper_library(f"sincos-{real}", WRAPPER, cc, flags)
    whole, calls = lib.test_sincos, lib.test_sincos_calls
    for fn in (whole, calls):
        fn.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        fn.restype = None

    def sincos(x, chunked=False):
        """cos, sin of x: one call of the kernel, or (chunked) calls of 8 entries."""
        x = np.ascontiguousarray(x, dtype=DTYPE[real])
        c = np.full_like(x, np.nan)
        s = np.full_like(x, np.nan)
        (calls if chunked else whole)(int(x.size), x.ctypes.data, c.ctypes.data, s.ctypes.data)
        return c, s
    return sincos


def _reference(x):
    """cos, sin of x (exactly as given) in extended precision."""
    xl = np.asarray(x).astype(LD)
    return np.cos(xl), np.sin(xl)


def _ulps(got, ref, dtype):
    """|got - ref| in ulps of ref rounded to dtype (the ulp of the correctly rounded result)."""
    rounded = ref.astype(dtype)
    ulp = np.spacing(np.abs(rounded)).astype(LD)
    ulp = np.where(rounded == 0, LD(np.finfo(dtype).smallest_subnormal), ulp)
    return np.abs(got.astype(LD) - ref) / ulp


def _samples(real, rng):
    dtype, bound = DTYPE[real], BOUND[real]
    tiny = float(np.finfo(dtype).tiny)
    joint = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 200_000),
                            np.linspace(-2 * np.pi, 2 * np.pi, 100_001)])
    magnitude = np.exp(rng.uniform(np.log(tiny), np.log(bound), 100_000))
    full = np.concatenate([rng.uniform(-bound, bound, 150_000),
                           magnitude * rng.choice([-1.0, 1.0], magnitude.size), [bound, -bound]])
    k = np.arange(1, int(bound / (np.pi / 2)) + 1)
    near = (k * (np.pi / 2)).astype(dtype)
    near = np.concatenate([near, np.nextafter(near, dtype(np.inf)),
                           np.nextafter(near, dtype(-np.inf))])
    near = np.concatenate([near, -near, [0.0]])
    near = near[np.abs(near) <= bound]
    return {"joint range": joint.astype(dtype), "full range": full.astype(dtype),
            "near k pi/2": near.astype(dtype)}


@pytest.mark.skipif(not EXTENDED, reason="numpy.longdouble is not x87 extended precision here")
def test_reference_against_mpmath():
    """The extended-precision reference is itself within 1/100 ulp (double) of mpmath."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.prec = 200
    rng = np.random.default_rng(7)
    k = rng.integers(1, int(1e5 / (np.pi / 2)), 300)
    x = np.concatenate([rng.uniform(-1e5, 1e5, 300), (k * (np.pi / 2)).astype(np.float64)])
    c, s = _reference(x)
    for xi, ci, si in zip(x, c, s):
        for got, exact in ((ci, mpmath.cos(mpmath.mpf(float(xi)))),
                           (si, mpmath.sin(mpmath.mpf(float(xi))))):
            ulp = np.spacing(abs(float(exact)))
            # longdouble -> mpmath via its shortest round-tripping decimal (within 2^-64)
            err = abs(mpmath.mpf(np.format_float_positional(got, unique=True)) - exact)
            assert err <= ulp / 100, (xi, err / ulp)


@pytest.mark.skipif(not EXTENDED, reason="numpy.longdouble is not x87 extended precision here")
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc,flags", BUILDS, ids=[" ".join([c] + f) for c, f in BUILDS])
def test_accuracy(cc, flags, real):
    sincos = _library(cc, flags, real)
    rng = np.random.default_rng(list(f"{cc}{flags}{real}".encode()))
    worst = {}
    for label, x in _samples(real, rng).items():
        c, s = sincos(x, chunked=True)
        rc, rs = _reference(x)
        for name, got, ref in (("cos", c, rc), ("sin", s, rs)):
            err = _ulps(got, ref, DTYPE[real])
            i = int(np.argmax(err))
            worst[f"{label} {name}"] = (float(err[i]), float(x[i]))
    print(f"\n{cc} {' '.join(flags)} {real}: worst ulp " +
          ", ".join(f"{k} {v[0]:.3f} (x={v[1]:.9g})" for k, v in worst.items()))
    bad = {k: v for k, v in worst.items() if not v[0] <= MAX_ULP}
    assert not bad, f"more than {MAX_ULP} ulp: {bad}"


@pytest.mark.parametrize("real", ["double", "float"])
def test_fallback_and_nonfinite(real):
    """Beyond the bound or non-finite: libm for the whole call; NaN/Inf in -> NaN out."""
    sincos = _library("gcc", ["-std=c99", "-O2"], real)
    dtype, bound = DTYPE[real], BOUND[real]
    big = np.array([np.nextafter(dtype(bound), dtype(np.inf)), -2 * bound, 1e7, -3.0e8,
                    float(np.finfo(dtype).max)], dtype=dtype)
    c, s = sincos(big)
    if EXTENDED:
        rc, rs = _reference(big)
        assert _ulps(c, rc, dtype).max() <= MAX_ULP and _ulps(s, rs, dtype).max() <= MAX_ULP
    for bad in (np.nan, np.inf, -np.inf):
        x = np.array([0.3, bad, -1.2, 2.0, 5.5], dtype=dtype)
        c, s = sincos(x)
        assert np.isnan(c[1]) and np.isnan(s[1])
        finite = np.array([0, 2, 3, 4])
        assert np.all(np.isfinite(c[finite])) and np.all(np.isfinite(s[finite]))
        if EXTENDED:
            rc, rs = _reference(x[finite])
            assert _ulps(c[finite], rc, dtype).max() <= MAX_ULP
            assert _ulps(s[finite], rs, dtype).max() <= MAX_ULP


def test_double_entries_next_to_a_multiple_of_half_pi_go_to_libm():
    """In double an entry within 1.5e-8 |k| of k pi/2 (k != 0) sends its call to libm (the
    two-piece reduction would not be accurate there): every entry is then libm's, bitwise."""
    sincos = _library("gcc", ["-std=c99", "-O2"], "double")
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    for name in ("sin", "cos"):
        getattr(libm, name).restype = ctypes.c_double
        getattr(libm, name).argtypes = [ctypes.c_double]
    near = [np.pi / 2, -np.pi, 3 * np.pi / 2 + 1e-9, np.nextafter(np.pi, 4.0)]
    for x0 in near:
        x = np.array([0.3, -1.2, x0, 2.0, 5.5])
        c, s = sincos(x)
        assert [libm.cos(v) for v in x] == list(c) and [libm.sin(v) for v in x] == list(s)
    # far enough (3e-8 from pi/2, k = 1: 2^-26 = 1.5e-8): the kernel, still within 1 ulp
    x = np.array([0.3, np.pi / 2 + 3e-8])
    c, s = sincos(x)
    if EXTENDED:
        rc, rs = _reference(x)
        assert _ulps(c, rc, np.float64).max() <= MAX_ULP and _ulps(s, rs, np.float64).max() <= MAX_ULP


@pytest.mark.parametrize("real", ["double", "float"])
def test_independent_of_length_and_position(real):
    """Block edges: the result of an entry is the same for every n and position."""
    sincos = _library("gcc", ["-std=c99", "-O2"], real)
    rng = np.random.default_rng(3)
    x = rng.uniform(-2 * np.pi, 2 * np.pi, 40).astype(DTYPE[real])
    c_all, s_all = sincos(x)
    for n in range(0, 20):
        for start in (0, 1, 3, 7):
            c, s = sincos(x[start:start + n])
            np.testing.assert_array_equal(c, c_all[start:start + n])
            np.testing.assert_array_equal(s, s_all[start:start + n])


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("opt", ["-O2", "-O3"])
def test_gcc_vectorises_the_kernel(opt, real, tmp_path):
    if cbuild.missing("gcc"):
        pytest.skip("gcc not on PATH")
    signature = (f"static void {PREFIX}sincos_n(int n, const {PREFIX}real *x, "
                 f"{PREFIX}real *c, {PREFIX}real *s)\n{{")
    lines = cbuild.kernel_loop_lines(WRAPPER, signature, f"{PREFIX.upper()}SINCOS_BLOCK")
    assert lines, "kernel loop not found in the generated source"
    vectorised = cbuild.gcc_vectorised_lines(
        WRAPPER, [opt, *([FLOAT_DEFINE] if real == "float" else [])], tmp_path)
    assert lines & vectorised, f"gcc {opt} did not vectorise the kernel loop (lines {lines})"


def test_float_kernel_is_single_precision(tmp_path):
    wrapper = _wrapper_file(tmp_path)
    problems = []
    if platform.machine() in ("x86_64", "AMD64") and not cbuild.missing("gcc"):
        for flags in (["-O2"], ["-O3", "-march=haswell", FMA_DEFINE]):
            asm = cbuild.compile_c(["gcc", "-std=c99", *flags, FLOAT_DEFINE, f"-I{cbuild.C_DIR}",
                                    "-S", "-o", "-", wrapper]).stdout
            body = asm[asm.index("test_sincos:"):]
            body = body[:body.index(".cfi_endproc")]
            dp = sorted(set(re.findall(r"^\s+(v?(?:add|sub|mul|div|sqrt|min|max|u?comi|cvtss2|"
                                       r"cvtsi2|movap|fmadd\w*|fmsub\w*|fnmadd\w*)[sp]d)\b",
                                       body, re.M)))
            if dp:
                problems.append(f"double-precision instructions with {flags}: {dp}")
    if not cbuild.missing("arm-none-eabi-gcc", "arm-none-eabi-nm"):
        obj = tmp_path / "cm4.o"
        cbuild.compile_c(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16",
                          "-mfloat-abi=hard", "-O2", "-std=c99", FLOAT_DEFINE, FMA_DEFINE,
                          f"-I{cbuild.C_DIR}", "-c", wrapper, "-o", obj])
        undefined = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True,
                                   text=True, check=True).stdout.split()
        helpers = sorted(s for s in undefined if s.startswith("__aeabi_d"))
        if helpers:
            problems.append(f"Cortex-M4F float kernel needs double helpers: {helpers}")
    if not problems and cbuild.missing("gcc") and cbuild.missing("arm-none-eabi-gcc"):
        pytest.skip("neither gcc nor arm-none-eabi-gcc on PATH")
    assert not problems, "\n".join(problems)

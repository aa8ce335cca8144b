"""The generated C's vector atan2 kernel, ``<prefix>atan2_n`` (templates/c/_math.c.jinja), against
an independent reference: atan2 in x87 extended precision (``numpy.longdouble``, 64-bit
significand), itself checked against mpmath at 200 bits on a subsample.

The kernel is static in the generated sources, so a test translation unit holds
``generated/c/<prefix>robot.c`` up to the end of the kernel and exports it. Every build of
validate/test_c_trig.py is measured:

- accuracy, in ulps of the correctly rounded result (|kernel - reference| / ulp(reference
  rounded to the build's type)), over

  * the joint range as the inverse kinematics uses it: (y, x) = rho (sin a, cos a) for 200 000
    uniform angles a in [-pi, pi] and a regular grid of 100 001, rho log-uniform in [1e-3, 1e3];
  * the whole fast range |x|, |y| <= bound (1e38 in double, 1e37 in float): independent
    log-uniform magnitudes from the smallest subnormal up, random signs;
  * the seams of the reduction: |y|/|x| next to 7/16, 11/16 and 1 (a few ulps either side), both
    orders and all four sign combinations;
  * signed zeros against every sign of the other argument (C99: atan2(+-0, +0) = +-0,
    atan2(+-0, -0) = +-pi, atan2(y, +-0) = +-pi/2), compared exactly;
  * beyond the bound and non-finite (the libm fallback, the whole call): libm's values.

  Worst measured (gcc 12 -O2, -O3 -march=native with contraction, -O3 -march=native
  -DH8_USE_FMA, clang 14 -O2): see docs/c_runtime.md. Asserted: ``MAX_ULP``.
- the value of one entry does not depend on its position or on the other entries (unless one of
  them sends the whole call to libm); the samples are passed in calls of 8 (a generated
  function's call: the kernel's block), as the wrapper below does;
- gcc vectorises the kernel's loop at -O2 and -O3 (``-fopt-info-vec-optimized``);
- the float kernel is single precision (no double-precision instruction on x86-64).
"""
from __future__ import annotations

import ctypes
import platform
import re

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
#: Asserted bound, both precisions (the measured worst is below; docs/c_runtime.md).
MAX_ULP = {"double": 1.6, "float": 1.6}
BOUND = {"double": 1e38, "float": 1e37}
DTYPE = {"double": np.float64, "float": np.float32}
LD = np.longdouble
EXTENDED = np.finfo(LD).nmant >= 63
SIGNATURE = (f"static void {PREFIX}atan2_n(int n, const {PREFIX}real *restrict y, "
             f"const {PREFIX}real *restrict x,\n")


def _kernel_source(text: str) -> str:
    """The generated source up to the end of the atan2 kernel (header include, <math.h>, the
    internal macros, the sin/cos and atan2 kernels), without the functions after it."""
    start = text.index(SIGNATURE)
    return text[:text.index("\n}\n", start) + 3]


KERNEL = _kernel_source(SOURCE.read_text())
WRAPPER = KERNEL + f"""
/* any n, as the generated functions call the kernel: in calls of 8 (the block), the last one
 * padded with atan2(0, 1) */
void test_atan2(int n, const {PREFIX}real *y, const {PREFIX}real *x, {PREFIX}real *a);
void test_atan2(int n, const {PREFIX}real *y, const {PREFIX}real *x, {PREFIX}real *a)
{{
    int i, j;
    for (i = 0; i < n; i += 8) {{
        {PREFIX}real yb[8], xb[8], ab[8];
        for (j = 0; j < 8; ++j) {{
            yb[j] = i + j < n ? y[i + j] : 0;
            xb[j] = i + j < n ? x[i + j] : 1;
        }}
        {PREFIX}atan2_n(8, yb, xb, ab);
        for (j = 0; j < 8 && i + j < n; ++j) a[i + j] = ab[j];
    }}
}}
"""


BUILDS = cbuild.kernel_builds(FMA_DEFINE)


def _library(cc: str, flags: list[str], real: str):
    if cbuild.missing(cc):
        pytest.skip(f"{cc} not on PATH")
    flags = flags + ([FLOAT_DEFINE] if real == "float" else [])
    fn = cbuild.wrapper_library(f"atan2-{real}", WRAPPER, cc, flags).test_atan2
    fn.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    fn.restype = None

    def atan2(y, x):
        y = np.ascontiguousarray(y, dtype=DTYPE[real])
        x = np.ascontiguousarray(x, dtype=DTYPE[real])
        a = np.full_like(y, np.nan)
        fn(int(y.size), y.ctypes.data, x.ctypes.data, a.ctypes.data)
        return a
    return atan2


def _reference(y, x):
    """atan2(y, x) of the values exactly as given, in extended precision."""
    return np.arctan2(np.asarray(y).astype(LD), np.asarray(x).astype(LD))


def _ulps(got, ref, dtype):
    """|got - ref| in ulps of ref rounded to dtype (the ulp of the correctly rounded result)."""
    rounded = ref.astype(dtype)
    ulp = np.spacing(np.abs(rounded)).astype(LD)
    ulp = np.where(rounded == 0, LD(np.finfo(dtype).smallest_subnormal), ulp)
    return np.abs(got.astype(LD) - ref) / ulp


def _seams(dtype):
    """(y, x) with |y|/|x| within a few ulps of 7/16, 11/16 and 1, both orders, all signs."""
    x = np.geomspace(1e-3, 1e3, 41).astype(dtype)
    ys = []
    for t in (7 / 16, 11 / 16, 1.0):
        y0 = (x * dtype(t)).astype(dtype)
        for steps in range(-3, 4):
            y = y0.copy()
            for _ in range(abs(steps)):
                y = np.nextafter(y, dtype(np.inf) if steps > 0 else dtype(0))
            ys.append(y)
    y = np.concatenate(ys)
    xx = np.tile(x, len(ys))
    y, xx = np.concatenate([y, xx]), np.concatenate([xx, y])          # both orders
    sy = np.repeat([1, 1, -1, -1], y.size)
    sx = np.repeat([1, -1, 1, -1], y.size)
    return (np.tile(y, 4) * sy).astype(dtype), (np.tile(xx, 4) * sx).astype(dtype)


def _samples(real, rng):
    dtype, bound = DTYPE[real], BOUND[real]
    angle = np.concatenate([rng.uniform(-np.pi, np.pi, 200_000), np.linspace(-np.pi, np.pi, 100_001)])
    rho = np.exp(rng.uniform(np.log(1e-3), np.log(1e3), angle.size))
    joint = ((rho * np.sin(angle)).astype(dtype), (rho * np.cos(angle)).astype(dtype))
    tiny = float(np.finfo(dtype).smallest_subnormal)

    def magnitudes(n):
        return np.exp(rng.uniform(np.log(tiny), np.log(bound), n)) * rng.choice([-1.0, 1.0], n)
    full = (magnitudes(300_000).astype(dtype), magnitudes(300_000).astype(dtype))
    return {"joint range": joint, "full range": full, "seams": _seams(dtype)}


@pytest.mark.skipif(not EXTENDED, reason="numpy.longdouble is not x87 extended precision here")
def test_reference_against_mpmath():
    """The extended-precision reference is itself within 1/100 ulp (double) of mpmath."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.prec = 200
    rng = np.random.default_rng(11)
    y = np.concatenate([rng.standard_normal(300), np.exp(rng.uniform(-600, 600, 300))])
    x = np.concatenate([rng.standard_normal(300), np.exp(rng.uniform(-600, 600, 300))
                        * rng.choice([-1.0, 1.0], 300)])
    for yi, xi, got in zip(y, x, _reference(y, x)):
        exact = mpmath.atan2(mpmath.mpf(float(yi)), mpmath.mpf(float(xi)))
        ulp = np.spacing(abs(float(exact)))
        err = abs(mpmath.mpf(np.format_float_positional(got, unique=True)) - exact)
        assert err <= mpmath.mpf(float(ulp)) / 100, (yi, xi, err / ulp)


@pytest.mark.skipif(not EXTENDED, reason="numpy.longdouble is not x87 extended precision here")
@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("cc,flags", BUILDS, ids=[" ".join([c] + f) for c, f in BUILDS])
def test_accuracy(cc, flags, real):
    atan2 = _library(cc, flags, real)
    rng = np.random.default_rng(list(f"{cc}{flags}{real}".encode()))
    worst = {}
    for label, (y, x) in _samples(real, rng).items():
        err = _ulps(atan2(y, x), _reference(y, x), DTYPE[real])
        i = int(np.argmax(err))
        worst[label] = (float(err[i]), float(y[i]), float(x[i]))
    print(f"\n{cc} {' '.join(flags)} {real}: worst ulp " +
          ", ".join(f"{k} {v[0]:.3f} (y={v[1]:.9g}, x={v[2]:.9g})" for k, v in worst.items()))
    bad = {k: v for k, v in worst.items() if not v[0] <= MAX_ULP[real]}
    assert not bad, f"more than {MAX_ULP[real]} ulp: {bad}"


@pytest.mark.parametrize("real", ["double", "float"])
def test_signed_zeros_and_axes(real):
    """C99's special values: exactly libm's for every sign of zero and the axes."""
    atan2 = _library("gcc", ["-std=c99", "-O2"], real)
    dtype = DTYPE[real]
    values = np.array([0.0, -0.0, 1.0, -1.0, 3e-30, -2.5], dtype=dtype)
    y, x = (a.ravel() for a in np.meshgrid(values, values))
    got = atan2(y, x)
    want = np.arctan2(y, x)
    zero = want == 0
    np.testing.assert_array_equal(np.signbit(got[zero]), np.signbit(want[zero]))
    assert _ulps(got, want.astype(LD), dtype).max() <= MAX_ULP[real]
    exact = (y == 0) | (x == 0)          # zeros and axes: 0, +-pi/2, +-pi rounded
    np.testing.assert_array_equal(got[exact], want[exact])


@pytest.mark.parametrize("real", ["double", "float"])
def test_fallback_and_nonfinite(real):
    """Beyond the bound or non-finite: libm for the whole call (C99 values for Inf, NaN)."""
    atan2 = _library("gcc", ["-std=c99", "-O2"], real)
    dtype, bound = DTYPE[real], BOUND[real]
    big = np.nextafter(dtype(bound), dtype(np.inf))
    y = np.array([0.3, big, -1.0, np.inf, -np.inf, np.nan, 1.0, np.inf, 2.0], dtype=dtype)
    x = np.array([-1.2, 1.0, big, 1.0, np.inf, 1.0, np.nan, -np.inf, -np.inf], dtype=dtype)
    got = atan2(y, x)
    want = np.arctan2(y, x)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    ok = ~np.isnan(want)
    assert _ulps(got[ok], want[ok].astype(LD), dtype).max() <= 1.0
    assert np.isnan(got[5]) and np.isnan(got[6])


@pytest.mark.parametrize("real", ["double", "float"])
def test_independent_of_length_and_position(real):
    """The result of an entry is the same for every length and position of the call."""
    atan2 = _library("gcc", ["-std=c99", "-O2"], real)
    rng = np.random.default_rng(5)
    y, x = (rng.standard_normal(40).astype(DTYPE[real]) for _ in range(2))
    whole = atan2(y, x)
    for n in range(0, 20):
        for start in (0, 1, 3, 7):
            np.testing.assert_array_equal(atan2(y[start:start + n], x[start:start + n]),
                                          whole[start:start + n])


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("opt", ["-O2", "-O3"])
def test_gcc_vectorises_the_kernel(opt, real, tmp_path):
    if cbuild.missing("gcc"):
        pytest.skip("gcc not on PATH")
    lines = cbuild.kernel_loop_lines(WRAPPER, SIGNATURE, f"{PREFIX.upper()}ATAN2_BLOCK", span=80)
    assert len(lines) == 1, "kernel loop not found in the generated source"
    vectorised = cbuild.gcc_vectorised_lines(
        WRAPPER, [opt, *([FLOAT_DEFINE] if real == "float" else [])], tmp_path)
    assert lines <= vectorised, f"gcc {opt} did not vectorise the kernel loop (lines {lines})"


def test_float_kernel_is_single_precision(tmp_path):
    if platform.machine() not in ("x86_64", "AMD64") or cbuild.missing("gcc"):
        pytest.skip("x86-64 gcc needed")
    wrapper = tmp_path / "atan2_wrapper.c"
    wrapper.write_text(WRAPPER)
    for flags in (["-O2"], ["-O3", "-march=haswell", FMA_DEFINE]):
        asm = cbuild.compile_c(["gcc", "-std=c99", *flags, FLOAT_DEFINE, f"-I{cbuild.C_DIR}",
                                "-S", "-o", "-", wrapper]).stdout
        body = asm[asm.index("test_atan2:"):]
        body = body[:body.index(".cfi_endproc")]
        dp = sorted(set(re.findall(r"^\s+(v?(?:add|sub|mul|div|sqrt|min|max|u?comi|cvtss2|"
                                   r"cvtsi2|movap|fmadd\w*|fmsub\w*|fnmadd\w*)[sp]d)\b", body, re.M)))
        assert not dp, f"double-precision instructions with {flags}: {dp}"

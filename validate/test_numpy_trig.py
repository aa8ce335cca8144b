"""The generated NumPy's cosines and sines (``_cos_sin``, ``_cos_sin_one`` of
templates/python/_helpers.py.jinja): the half-angle tangent t = tan(x/2),
cos = (1 - t)(1 + t)/(1 + t^2), sin = 2t/(1 + t^2), against sin and cos in x87 extended
precision (``numpy.longdouble``, 64-bit significand; within 1/100 ulp of mpmath, see
test_c_trig.py).

Stated (module docstrings, docs/performance.md): absolute error <= 3 * 2^-53 over the joint
range, the whole range the C kernel covers fast (|x| <= 1e5) and, against mpmath, up to 1e300;
NaN and +-Inf give NaN; the
single-configuration helper is bitwise the array helper; ``LIBM_COS_SIN = True`` gives libm's
values (np.cos/np.sin and math.cos/math.sin, equal) on both paths.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid8.generated import dynamics as dyn
from hybrid8.generated import kinematics as kin

BOUND = 3 * 2.0**-53
LD = np.longdouble
EXTENDED = np.finfo(LD).nmant >= 63


def _samples():
    rng = np.random.default_rng(20261220)
    joint = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 400_000),
                            np.linspace(-2 * np.pi, 2 * np.pi, 100_001)])
    wide = np.concatenate([rng.uniform(-1e5, 1e5, 200_000),
                           10.0 ** rng.uniform(-300, 5, 100_000) * rng.choice([-1.0, 1.0], 100_000)])
    k = np.arange(-64, 65)
    special = np.concatenate([k * (np.pi / 2), np.nextafter(k * (np.pi / 2), np.inf),
                              np.nextafter(k * (np.pi / 2), -np.inf), [0.0, -0.0, 5e-324, 1e-300]])
    return {"joint range": joint, "|x| <= 1e5": wide, "near k pi/2": special}


@pytest.mark.skipif(not EXTENDED, reason="numpy.longdouble is not x87 extended precision here")
@pytest.mark.parametrize("module", [kin, dyn], ids=["kinematics", "dynamics"])
def test_half_angle_cos_sin_within_the_stated_bound(module):
    worst = {}
    for label, x in _samples().items():
        cos, sin = module._cos_sin(x)
        exact_cos, exact_sin = np.cos(x.astype(LD)), np.sin(x.astype(LD))
        worst[label] = (float(np.max(np.abs(cos.astype(LD) - exact_cos))) / 2.0**-53,
                        float(np.max(np.abs(sin.astype(LD) - exact_sin))) / 2.0**-53)
    print("\nworst |error| / 2^-53 (cos, sin): " +
          ", ".join(f"{k} {c:.2f} {s:.2f}" for k, (c, s) in worst.items()))
    assert all(max(pair) * 2.0**-53 <= BOUND for pair in worst.values()), worst
    # tiny angles keep their sine: sin x = x to the last bit below 2^-27 (a subnormal x/2 may
    # lose bits: 5e-324 gives 0, an absolute error of 5e-324)
    tiny = np.array([1e-300, -1e-20, 3e-9, 2.2250738585072014e-308])   # normal numbers
    np.testing.assert_array_equal(module._cos_sin(tiny)[1], tiny)


def test_a_single_number_and_a_batch_agree():
    """A 0-d angle (a number) gives a (2,) array, the same bits as the same angle in a batch."""
    x = np.array([0.3, -2.9, 1e4])
    batch = kin._cos_sin(x)
    for k, v in enumerate(x):
        np.testing.assert_array_equal(kin._cos_sin(float(v)), batch[:, k])


def test_nonfinite_angles_give_nan():
    with np.errstate(all="ignore"):
        out = kin._cos_sin(np.array([np.nan, np.inf, -np.inf]))
    assert np.isnan(out).all()


@pytest.mark.parametrize("libm", [False, True], ids=["half-angle", "libm"])
def test_single_configuration_helper_is_bitwise_the_array_helper(libm, monkeypatch):
    monkeypatch.setattr(kin, "LIBM_COS_SIN", libm)
    x = np.concatenate([np.random.default_rng(5).uniform(-7.0, 7.0, 5000), [np.pi, -np.pi, 0.0]])
    cos, sin = kin._cos_sin(x)
    for start in range(0, len(x), 5):
        angles = x[start:start + 5].tolist()
        one = kin._cos_sin_one(*angles)
        n = len(angles)
        assert one[:n] == cos[start:start + n].tolist() and one[n:] == sin[start:start + n].tolist()
    if libm:
        np.testing.assert_array_equal(cos, np.cos(x))
        np.testing.assert_array_equal(sin, np.sin(x))
        assert cos.tolist() == [math.cos(v) for v in x] and sin.tolist() == [math.sin(v) for v in x]


def test_libm_switch_changes_only_the_last_bits(monkeypatch):
    """The same FK both ways: within the bound's propagation (a 1 m arm: a few 1e-16 m)."""
    theta = np.random.default_rng(9).uniform(-np.pi, np.pi, (2000, 5))
    half_angle = kin.serial_fk(theta)
    monkeypatch.setattr(kin, "LIBM_COS_SIN", True)
    libm = kin.serial_fk(theta)
    difference = float(np.abs(half_angle - libm).max())
    assert 0.0 < difference <= 2e-15, difference


def test_single_configuration_helper_refuses_nonfinite_angles():
    """As math.cos does for an infinity: a ValueError, on which a _<name>_one call hands the
    configuration to the array path (which gives NaN and the status); no NumPy warning."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bad in (math.inf, -math.inf, math.nan):
            with pytest.raises(ValueError):
                kin._cos_sin_one(0.3, bad)


def test_huge_angles_within_the_stated_bound():
    """Beyond the C kernel's range (1e5 .. 1e300 rad, where x87 extended precision is no
    reference any more): against mpmath at 200 bits, 400 log-uniform draws."""
    import mpmath
    rng = np.random.default_rng(31)
    x = 10.0 ** rng.uniform(5, 300, 400) * rng.choice([-1.0, 1.0], 400)
    cos, sin = kin._cos_sin(x)
    with mpmath.workprec(200):
        worst = max(max(abs(float(mpmath.cos(mpmath.mpf(v))) - c), abs(float(mpmath.sin(mpmath.mpf(v))) - s))
                    for v, c, s in zip(x.tolist(), cos.tolist(), sin.tolist()))
    assert worst <= BOUND, worst / 2.0**-53

"""Every robot file that validates generates working code (issue 8, item 4), property-based.

A Hypothesis strategy draws robot files with every key varied: gravity, a/b/r/h, distinct leg
angles beta, mode, phi_limits, the three lumped masses, L0..L3, each link's mass, centre of mass,
inertia (a positive-definite tensor from principal moments obeying the triangle inequality,
turned by a random rotation) and limits, the C prefix and the robot name; numbers are drawn
log-uniformly across the schema bounds and, one time in four, exactly at a bound. A draw that
``load_robot`` refuses is rejected with ``hypothesis.assume`` (and counted: the strategy aims at
valid files, so most must pass: ``test_strategy_draws_mostly_valid_files``).

For each valid file the whole tree is generated (``generate_tree``), then:

- every numeric literal of the C source is zero or a normal float32 (the float build folds
  the same literals with an ``f`` suffix), read from the printed text independently of the
  generator's own check, and every number of the NumPy is finite;
- the C compiles in double and in float (``-DPREFIX_FLOAT``), -O2, and loads;
- at random states within the joint limits the NumPy agrees with an independent formulation:
  the Pinocchio model of validate/reference_pinocchio.py built from the same TOML (arm FK,
  Jacobian, RNEA with a platform acceleration and a tool wrench) and, for the parallel robot, the
  loop closure Gamma_i = |C_i - B_i|^2 - b^2 written here from the geometry (for the FK and every
  IK solution; one IK solution reproduces the actuator angles); the parallel IK reports
  SINGULAR only at a leg singular relative to its size (|(A, B)| <= 1e-3 of 2 a (a + b), its
  bound where the platform is reachable);
- the double C agrees with the NumPy, and the float C agrees with the NumPy to float precision;
  at well-conditioned states (both singularity measures above 1e-3, float 0.05) the C's
  parallel FK succeeds, and its parallel IK succeeds and closes the loops wherever every leg's
  |(A, B)| is above that share of 2 a (a + b), whatever the robot's size.

Error model and tolerances (all relative to a magnitude scale, not to the result, since results
can cancel; lengths span 1e-3..100 m, so a result can be 1e-5 of its scale):

- arm kinematics: the position is a sum of terms bounded by the lengths, so its rounding error
  is a few ulps of S = L0 + L1 + L2 + L3 (L0 enters through the Pinocchio reference, which
  subtracts it back): |dT| <= 1e-12 S on positions and Jacobian rows 0-2, 1e-12 on rotations;
- RNEA: every term is bounded by ``dynamics_scale`` (masses times lever arms times gravity,
  platform and centripetal accelerations, plus inertia norms times angular rates/accelerations);
  |d tau| <= 1e-11 times it (about 50 ulps per operation chain of ~200 operations);
- loop closure: Gamma is a difference of squares of vectors of size P = a + b + r + h + |p|, so
  its rounding is a few ulps of P^2; the FK solves a 2x2 linear system whose determinant is
  proportional to the sines of the leg-angle differences, so the platform error is amplified by
  kappa = 1 / min |sin((beta_i - beta_j) / 2)|: |Gamma| <= 1e-11 kappa P^2;
- C double vs NumPy: the same expressions, but the C's sin/cos kernel differs from libm in the
  last bit; kinematics 1e-11 of the scale, dynamics 1e-10 of it, and the parallel functions only
  at states with both singularity measures above 1e-3 (near a singularity the amplification is
  unbounded) with the tolerance divided by the smaller measure;
- C float vs NumPy: inputs rounded to float (relative 6e-8) and ~200 float operations: 2e-4 of
  the scales above (a few thousand float ulps), parallel functions divided by the measure as
  above, at states with both measures above 0.05.

The largest scaled errors are printed (``pytest -s``, by ``test_refusal_rate``) and collected
in ``WORST``; the refused draws and other counts in ``COUNTS``.

Findings of this test (robot files that validated and then misbehaved), all fixed, each kept
as a test:

- scale: the generated code compared dimensional quantities with the absolute TINY (1e-12 in
  double, 1e-9 in float): the parallel IK a leg's A^2 + B^2 (m^4), so a millimetre robot got
  SINGULAR at legs far from singular; the FK's Newton check bounded its step by an absolute
  10 micrometres, so the float C's parallel FK of a 100 m robot (round-off about 1e-4 m)
  returned SINGULAR at half of its well-conditioned states. Every singularity test is now
  relative to the robot's size (``test_singularity_tests_scale_with_the_robot``: the paper robot
  at 1/100 and 50 times its size behave the same, also next to and at leg singularities);
- float range: a nonzero number of tiny magnitude validated and became a literal that is not a
  normal float32 (a product of inertia of 1e-48 left by a rotation's round-off, a com entry of
  2^-128), and products of small valid numbers underflowed (gravity 1e-30 m/s^2 times a 1 mg
  link 1 mm away: 1e-39): the loader refuses nonzero magnitudes below each key's smallest
  (1e-30; 1e-9 for offsets, gravity and leg angles: ``test_entry_below_the_float_range_is_refused``)
  and the strategy flushes such draws to 0. A file whose numbers were all normal
  (``FOUND_SUBNORMAL``) folded ((h - r)^2 + a^2 - b^2)^2 = 2.8e-39 in the parallel IK (h - r =
  2.3e-10 m, a = b): the IK now names C before squaring it
  (``test_normal_inputs_fold_to_normal_float_constants``); behind both, the generator refuses a
  file that would fold a constant outside float's normal range, naming its keys
  (``test_folded_constant_outside_float_range_is_refused``);
- found by ``HYBRID8_EXPLORE=1``-style draws: a leg angle (-70.36022035798095 deg) that
  ``nsimplify`` turned into an algebraic number, whose trigsimp took 12 GB
  (``test_leg_angles_are_folded_exactly``), and cos^2 + sin^2 of a leg angle left unreduced,
  folded into 1e-40 constants of the FK (now reduced in ``ParallelRobot.constraints``; the
  generator's check refused that file before);
- the FK's elimination: the float C's FK of an explored robot (``ELIMINATION``) returned
  SINGULAR at well-conditioned states: it divided by the z component of the line of the
  sphere differences, small where the two assembly modes have nearly equal heights. It now
  intersects the planes pivot-free (``test_float_fk_solves_every_well_conditioned_state``,
  also for the paper robot, which failed at 1 of 8065 such states).
"""
from __future__ import annotations

import concurrent.futures
import io
import math
import os
import re
import tempfile
import tokenize
import tomllib
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, Phase, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

reference_pinocchio = pytest.importorskip("reference_pinocchio")

from hybrid8.generator import generate_tree  # noqa: E402
from hybrid8.generator.runtime import module_from_source  # noqa: E402
from hybrid8.robot import RobotFileError, load_robot, reserved_prefix  # noqa: E402
from hybrid8.robot_schema import (ANGLE, GRAVITY, INERTIA, LENGTH, MASS, OFFSET,  # noqa: E402
                                   SMALLEST, SMALLEST_PHYSICAL, key_of)

pytestmark = pytest.mark.skipif(bool(cbuild.missing(cbuild.default_cc())), reason="no C compiler")

FLT_MIN = float(np.finfo(np.float32).tiny)          # smallest normal float32
FLT_MAX = float(np.finfo(np.float32).max)
N_STATES = 24
#: nonzero magnitudes below the schema's smallest are flushed to 0 by the strategy (the loader
#: refuses them: test_entry_below_the_float_range_is_refused); offsets, gravity and leg angles
#: have the larger SMALLEST_PHYSICAL
TINY_ENTRY = SMALLEST
WORST: dict[str, float] = {}
COUNTS = {"drawn": 0, "refused": 0, "generated": 0}
REFUSALS: list[str] = []


# --------------------------------------------------------------------------- the strategy

def _flush(value: float, smallest: float = TINY_ENTRY) -> float:
    """0 for nonzero magnitudes below ``smallest`` (refused by the loader), else value."""
    return 0.0 if abs(value) < smallest else value


def _flush_physical(value: float) -> float:
    return _flush(value, SMALLEST_PHYSICAL)


def _log_uniform(lo: float, hi: float):
    """Floats in [lo, hi] (lo > 0), log-uniform; one time in four exactly lo or hi or a
    relative 1e-9 inside them."""
    inner = st.floats(math.log10(lo), math.log10(hi)).map(lambda e: min(hi, max(lo, 10.0 ** e)))
    edges = st.sampled_from([lo, hi, lo * (1 + 1e-9), hi * (1 - 1e-9)])
    return st.one_of(inner, inner, inner, edges)


LENGTHS = _log_uniform(*LENGTH)
MASSES = _log_uniform(*MASS)


def _signed(magnitude_lo: float, hi: float):
    """Zero, or +-log-uniform magnitude in [magnitude_lo, hi]."""
    return st.one_of(st.just(0.0), st.tuples(st.sampled_from([-1.0, 1.0]),
                                             _log_uniform(magnitude_lo, hi)).map(lambda t: t[0] * t[1]))


def _limits(lo: float, hi: float):
    """[lo, hi] degrees, lo < hi, within the angle bounds; sometimes exactly at them."""
    return st.one_of(
        st.tuples(st.floats(lo, hi).map(_flush), st.floats(lo, hi).map(_flush))
        .filter(lambda t: t[0] != t[1])
        .map(lambda t: [min(t), max(t)]),
        st.just([lo, hi]))


@st.composite
def rotations(draw):
    """A rotation matrix (3, 3) from a drawn unit quaternion (or the identity)."""
    if draw(st.booleans()):
        return np.eye(3)
    q = np.array(draw(st.tuples(*[st.floats(-1, 1)] * 4)))
    norm = np.linalg.norm(q)
    if norm < 1e-3:
        return np.eye(3)
    w, x, y, z = q / norm
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@st.composite
def inertias(draw):
    """[Ixx, Iyy, Izz, Ixy, Ixz, Iyz] kg m^2: principal moments I1, I2 log-uniform (1e-12 .. the
    schema's 1e6, ratio at most 1e6), I3 between |I1 - I2| and I1 + I2 (triangle inequality, kept
    off its ends so the tensor stays positive definite), turned by a random rotation."""
    top = INERTIA[1]
    i1 = draw(_log_uniform(1e-12, top))
    i2 = draw(_log_uniform(max(1e-12, i1 * 1e-6), min(top, i1 * 1e6)))
    lo, hi = abs(i1 - i2), min(i1 + i2, top)
    i3 = lo + (hi - lo) * draw(st.floats(0.05, 0.95))
    rot = draw(rotations())
    tensor = rot @ np.diag([i1, i2, i3]) @ rot.T
    tensor = (tensor + tensor.T) / 2
    values = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
    # round-off of the rotation leaves products of inertia such as 1e-48: those validate but
    # are not float32 numbers (the finding of test_entry_below_the_float_range_is_refused);
    # flushed to 0 here so that the other properties are tested
    return [_flush(float(np.clip(v, *INERTIA))) for v in values]


@st.composite
def links(draw):
    return {"mass": draw(MASSES),
            "com": [draw(_signed(1e-3, OFFSET[1])) for _ in range(3)],
            "inertia": draw(inertias()),
            "limits": draw(_limits(*ANGLE))}


def _assembly_gap(a, r, h, phi_lo, phi_hi):
    """min over phi in [lo, hi] (degrees) of |r - h + a cos phi|: the rods must be at least this
    long for the robot to assemble (shapes the draw of b; the schema decides)."""
    phi = np.radians(np.linspace(phi_lo, phi_hi, 721))
    return float(np.min(np.abs(r - h + a * np.cos(phi))))


@st.composite
def robot_files(draw):
    """(TOML text, parsed dict) of a robot file meant to validate."""
    a, r = draw(LENGTHS), draw(LENGTHS)
    # h free, or near r (r - h + a cos(phi) must come within b <= 100 m for the robot to assemble)
    h = draw(st.one_of(LENGTHS, st.floats(0.3, 3.0).map(lambda f: min(LENGTH[1], max(LENGTH[0], r * f)))))
    centre = _flush(draw(st.floats(-300.0, 300.0)))
    phi_limits = []
    for _ in range(3):           # three legs' travel, all containing `centre` (a common angle)
        lo = _flush(draw(st.one_of(st.floats(ANGLE[0], centre), st.just(ANGLE[0]))))
        hi = _flush(draw(st.one_of(st.floats(centre, ANGLE[1]), st.just(ANGLE[1]))))
        if lo == hi:
            lo, hi = max(ANGLE[0], lo - 1.0), min(ANGLE[1], hi + 1.0)
        phi_limits.append([lo, hi])
    gap = _assembly_gap(a, r, h, max(x[0] for x in phi_limits), min(x[1] for x in phi_limits))
    shaped = st.floats(1.0, 20.0).map(lambda f: min(LENGTH[1], max(LENGTH[0], gap * f + 0.1 * a)))
    b = draw(st.one_of(LENGTHS, shaped, shaped, shaped, shaped, shaped))
    start = _flush_physical(draw(st.floats(ANGLE[0], 0.0)))
    gaps = [draw(st.one_of(st.floats(1.0, 180.0), st.floats(1e-3, 1.0))) for _ in range(2)]
    beta = [start, start + gaps[0], start + gaps[0] + gaps[1]]
    beta = [_flush_physical(min(ANGLE[1], x)) for x in draw(st.permutations(beta))]
    doc = {
        "robot": {"name": draw(st.from_regex(r"[A-Za-z][A-Za-z0-9_]{0,31}", fullmatch=True)),
                  "gravity": [_flush_physical(draw(st.one_of(st.floats(*GRAVITY),
                                                             st.sampled_from(GRAVITY))))
                              for _ in range(3)]},
        "parallel": {"a": a, "b": b, "r": r, "h": h, "beta": beta,
                     "mode": draw(st.sampled_from([1, -1])), "phi_limits": phi_limits,
                     "m_p": draw(MASSES), "m_a": draw(MASSES), "m_b": draw(MASSES)},
        "serial": {"L0": draw(st.one_of(st.just(0.0), _log_uniform(1e-3, 100.0))),
                   "L1": draw(LENGTHS), "L2": draw(LENGTHS), "L3": draw(LENGTHS),
                   "link": [draw(links()) for _ in range(5)]},
        # a prefix of the schema's form outside the name spaces C and POSIX reserve
        "codegen": {"prefix": draw(st.from_regex(r"[a-z][a-z0-9]{0,14}_", fullmatch=True)
                                   .filter(lambda prefix: reserved_prefix(prefix) is None))},
    }
    return to_toml(doc), doc


def _toml_value(value) -> str:
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, bool):
        raise TypeError(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"


def to_toml(doc: dict) -> str:
    """The TOML text of a robot dict (the few shapes a robot file has)."""
    out = []
    for table in ("robot", "parallel", "serial", "codegen"):
        out.append(f"[{table}]")
        out += [f"{k} = {_toml_value(v)}" for k, v in doc[table].items() if k != "link"]
        if table == "serial":
            for link in doc["serial"]["link"]:
                out.append("[[serial.link]]")
                out += [f"{k} = {_toml_value(v)}" for k, v in link.items()]
        out.append("")
    text = "\n".join(out)
    assert tomllib.loads(text)["serial"]["L1"] == doc["serial"]["L1"]
    return text


def _load_or_reject(text: str):
    COUNTS["drawn"] += 1
    try:
        return load_robot(text=text)
    except RobotFileError as error:
        COUNTS["refused"] += 1
        REFUSALS.append(str(error).split(": ", 1)[1][:90])
        assume(False)


# --------------------------------------------------------------------------- explicit extremes

def _extreme(length: float, mass: float, gravity: float, moment: float, prefix: str, name: str,
             beta=(0.0, 120.0, 240.0), limits=(-360.0, 360.0), com=None) -> str:
    """A robot file with every length ``length``, every mass ``mass``, gravity ``gravity`` on
    each axis, diagonal inertias ``moment`` and angle limits ``limits``."""
    com = length if com is None else com
    link = {"mass": mass, "com": [com, -com, com], "inertia": [moment, moment, moment, 0.0, 0.0, 0.0],
            "limits": list(limits)}
    doc = {"robot": {"name": name, "gravity": [gravity, -gravity, gravity]},
           "parallel": {"a": length, "b": length, "r": length, "h": length, "beta": list(beta),
                        "mode": -1, "phi_limits": [list(limits)] * 3, "m_p": mass, "m_a": mass,
                        "m_b": mass},
           "serial": {"L0": length, "L1": length, "L2": length, "L3": length,
                      "link": [dict(link) for _ in range(5)]},
           "codegen": {"prefix": prefix}}
    return to_toml(doc)


#: every length and mass at its lower bound; every one at its upper bound (gravity too, tiny
#: inertias at the lower end); leg angles 1e-3 degrees apart with mixed extremes
SMALLEST = _extreme(LENGTH[0], MASS[0], 0.0, 1e-12, "a_", "a")
LARGEST = _extreme(LENGTH[1], MASS[1], GRAVITY[1], INERTIA[1], "zzzzzzzzzzzzzz9_",
                   "Z" + "z9_" * 10 + "a", com=OFFSET[1])
CLOSE_LEGS = _extreme(0.5, 1.0, GRAVITY[0], 1e-3, "legs_", "close_legs",
                      beta=(-360.0, -359.999, 120.0), limits=(-200.0, 200.0))

#: a file the derandomized search drew in CI (Hypothesis 6.177.1): arms of 1 mm on rods of
#: 100 m whose spheres' centres lie on a circle 99.994 m wide, so the platform assembles only in
#: a sliver 1 m below the base and none of the base-parameter search's random platform positions
#: reached it (the equal-angle states then required 0.1 % of room; they require any room now)
THIN_SLIVER = """\
[robot]
name = "lU"
gravity = [-3.218759921265587, 590.0680955634025, -1000.0]

[parallel]
a = 0.001000000001
b = 100.0
r = 99.9999999
h = 0.005585988816563232
beta = [2.0, 0.0, 182.0]
mode = 1
phi_limits = [[-224.94319048083725, 299.58813257200467], [-360.0, 158.04595245823302], [-71.20169141618595, 360.0]]
m_p = 1.0
m_a = 1.000000001e-06
m_b = 11274.436436057566

[serial]
L0 = 0.07504867381020901
L1 = 1.0
L2 = 0.001214199919330711
L3 = 0.9999999999999999
[[serial.link]]
mass = 0.5451000312992326
com = [0.0, -0.001, 0.0]
inertia = [1.0000000010000002e-12, 1.5488166189124796e-10, 1.5508604861039666e-10, 0.0, 0.0, 0.0]
limits = [-198.30501314541328, 270.9435836137378]
[[serial.link]]
mass = 99999.9999999998
com = [-10.69349584964974, 0.001, 0.0]
inertia = [7.79339764605527e-11, 1.0430465730917853e-10, 1.2852971166472466e-10, -6.238644300978349e-11, 4.503163685620096e-11, 3.651251666571915e-11]
limits = [-360.0, 360.0]
[[serial.link]]
mass = 0.14065592912895553
com = [100.0, 0.0, 100.0]
inertia = [972186.3766841735, 624518.3069128344, 403295.4133325211, 102193.47369920366, -128827.26500976988, 473340.04490061634]
limits = [-134.99311002420447, 114.93948999519051]
[[serial.link]]
mass = 100000.0
com = [10.0, 0.0, 0.0]
inertia = [0.0011246698969517477, 1.0, 1.000492459582861, 0.0, 0.0, 0.0]
limits = [-360.0, 360.0]
[[serial.link]]
mass = 1e-06
com = [1.725346268484402, 1.0, 100.0]
inertia = [1.0, 1e-06, 1.0000001682856827, 0.0, 0.0, 0.0]
limits = [-189.3534153683449, 82.05013607485904]

[codegen]
prefix = "ml5ewbmc0_"
"""


# --------------------------------------------------------------------------- checks

_C_NUMBER = re.compile(r"(?<![\w.])(0[xX][0-9a-fA-F]*\.?[0-9a-fA-F]*[pP][-+]?\d+|"
                       r"(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)[fFlLuU]*(?![\w.])")


def c_literals(source: str) -> list[float]:
    """Every numeric literal of C ``source`` outside comments and string literals."""
    code = re.sub(r"/\*.*?\*/|//[^\n]*|\"(?:\\.|[^\"\\])*\"", " ", source, flags=re.S)
    out = []
    for text in _C_NUMBER.findall(code):
        out.append(float.fromhex(text) if text[:2].lower() == "0x" else float(text))
    return out


def python_numbers(source: str) -> list[float]:
    """Every numeric literal of Python ``source``."""
    return [float(eval(tok.string)) for tok in tokenize.generate_tokens(io.StringIO(source).readline)
            if tok.type == tokenize.NUMBER and not tok.string.endswith(("j", "J"))]


def check_literals(tree) -> int:
    c_files = [k for k in tree.files if k.endswith((".c", ".h"))]
    count = 0
    for path in c_files:
        values = np.array(c_literals(tree.files[path]))
        count += values.size
        bad = values[~np.isfinite(values) | (np.abs(values) > FLT_MAX)]
        assert bad.size == 0, f"{path}: literals not finite float32: {bad[:5].tolist()}"
        # every nonzero literal a normal float32 (the generator refuses a file otherwise:
        # this reads the printed text independently of that check)
        tiny = values[(values != 0) & (np.abs(values) < FLT_MIN)]
        assert tiny.size == 0, f"{path}: literals below FLT_MIN: {np.unique(tiny)[:5].tolist()}"
    for path in [k for k in tree.files if k.endswith(".py")]:
        values = np.array(python_numbers(tree.files[path]))
        assert np.isfinite(values).all(), f"{path}: non-finite literal"
    return count


def build_both(tree, prefix: str, directory: Path):
    """Write the folded C library's two files, build double and float concurrently."""
    for name in (f"{prefix}robot.c", f"{prefix}robot.h"):
        (directory / name).write_text(tree.files[f"c/{name}"])
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda real: cbuild.build_library(real, c_dir=directory),
                              ("double", "float")))
    header = directory / f"{prefix}robot.h"
    return (cbuild.CLibrary(paths[0], "double", header), cbuild.CLibrary(paths[1], "float", header))


def record(label: str, value: float, tol: float) -> None:
    WORST[label] = max(WORST.get(label, 0.0), value)
    assert value <= tol, f"{label}: scaled error {value:.3g} > {tol:g}"


def closure(par, phi, p):
    """Gamma_i = |C_i - B_i|^2 - b^2 (..., 3), written from the geometry (paper eq. 37)."""
    beta = np.radians(np.array(par.beta))
    u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)      # (3 legs, 3)
    z = np.array([0.0, 0.0, 1.0])
    phi = np.asarray(phi)[..., :, None]
    B = par.r * u + par.a * (np.cos(phi) * u + np.sin(phi) * z)
    C = np.asarray(p)[..., None, :] + par.h * u
    return np.sum((C - B) ** 2, axis=-1) - par.b ** 2


def dynamics_scale(robot, dtheta, ddtheta, base_acc, f_tool):
    """(n,) a bound on the magnitude of every term of the arm's RNEA, N m (see the docstring)."""
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    w = np.abs(dtheta).sum(axis=-1)
    alpha = np.abs(ddtheta).sum(axis=-1)
    g = np.linalg.norm(robot.gravity) + np.linalg.norm(base_acc, axis=-1)
    total = np.zeros(len(w))
    for link in s.links:
        lever = reach + np.abs(link.com).sum()
        total += link.mass * lever * (g + (w * w + alpha) * lever)
        total += np.abs(link.inertia).sum() * (w * w + alpha)
    total += np.linalg.norm(f_tool[:, :3], axis=-1) * reach + np.linalg.norm(f_tool[:, 3:], axis=-1)
    return total


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def check_robot(text: str) -> None:
    robot = _load_or_reject(text)
    tree = generate_tree(robot)
    COUNTS["generated"] += 1
    check_literals(tree)
    kin = module_from_source("kinematics", tree.files["python/kinematics.py"])
    dyn = module_from_source("dynamics", tree.files["python/dynamics.py"])
    ref = reference_pinocchio.build(tomllib.loads(text))
    with tempfile.TemporaryDirectory() as tmp:
        lib, flib = build_both(tree, robot.prefix, Path(tmp))
        compare_all(robot, kin, dyn, ref, lib, flib)


def compare_all(robot, kin, dyn, ref, lib, flib) -> None:
    rng = np.random.default_rng(int(robot.sha256[:8], 16))
    n = N_STATES
    par, ser = robot.parallel, robot.serial
    lim = np.radians(np.array(robot.joint_limits_deg))
    q = rng.uniform(lim[:, 0], lim[:, 1], (n, 8))
    phi, theta = q[:, :3], q[:, 3:]
    S = ser.L0 + ser.L1 + ser.L2 + ser.L3

    # ---- arm kinematics vs Pinocchio
    T = kin.serial_fk(theta)
    J = kin.serial_jacobian(theta)
    T_ref = np.array([ref.serial_tool_pose(t) for t in theta])
    J_ref = np.array([ref.serial_jacobian(t) for t in theta])
    record("fk rotation vs Pinocchio", float(np.abs(T[:, :3, :3] - T_ref[:, :3, :3]).max()), 1e-12)
    record("fk position vs Pinocchio / S", float(np.abs(T[:, :3, 3] - T_ref[:, :3, 3]).max() / S), 1e-12)
    record("jacobian linear vs Pinocchio / S", float(np.abs(J[:, :3] - J_ref[:, :3]).max() / S), 1e-12)
    record("jacobian angular vs Pinocchio", float(np.abs(J[:, 3:] - J_ref[:, 3:]).max()), 1e-12)

    # ---- arm RNEA on the accelerating platform vs Pinocchio
    dtheta = rng.uniform(-3, 3, (n, 5))
    ddtheta = rng.uniform(-10, 10, (n, 5))
    base_acc = rng.uniform(-10, 10, (n, 3))
    mass = sum(link.mass for link in ser.links)
    f_tool = np.concatenate([rng.uniform(-1, 1, (n, 3)) * mass * 10.0,
                             rng.uniform(-1, 1, (n, 3)) * mass * 10.0 * S], axis=1)
    tau, f_base, status = dyn.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    assert (status == 0).all()
    scale = dynamics_scale(robot, dtheta, ddtheta, base_acc, f_tool)
    force_scale = scale / (ser.L1 + ser.L2 + ser.L3)
    tau_ref, f_ref = np.empty((n, 5)), np.empty((n, 6))
    for k in range(n):
        tau_ref[k], f_ref[k] = ref.rnea(np.zeros(3), np.zeros(3), base_acc[k], theta[k], dtheta[k],
                                        ddtheta[k], (f_tool[k, :3], f_tool[k, 3:]))
    record("rnea tau vs Pinocchio / scale", float((np.abs(tau - tau_ref).max(1) / scale).max()), 1e-11)
    record("rnea base force vs Pinocchio / scale",
           float((np.abs(f_base[:, :3] - f_ref[:, :3]).max(1) / force_scale).max()), 1e-11)
    record("rnea base moment vs Pinocchio / scale",
           float((np.abs(f_base[:, 3:] - f_ref[:, 3:]).max(1) / scale).max()), 1e-11)

    # ---- parallel robot: loop closure of the FK and of every IK solution
    betas = np.radians(np.array(par.beta))
    kappa = 1.0 / min(abs(math.sin((betas[i] - betas[j]) / 2)) for i in range(3) for j in range(i))
    p, pstatus = kin.parallel_fk(phi, par.mode)
    ok = pstatus == 0
    # states near an assembling configuration, so that even a narrow workspace is sampled
    phi_eq = _assembling_phi(par)
    if phi_eq is not None:
        near = phi_eq + rng.normal(0, 1e-3, (n, 3))
        near = np.clip(near, np.radians(np.array(par.phi_limits))[:, 0],
                       np.radians(np.array(par.phi_limits))[:, 1])
        p2, s2 = kin.parallel_fk(near, par.mode)
        phi = np.where(ok[:, None], phi, near)
        p = np.where(ok[:, None], p, p2)
        ok = ok | (s2 == 0)
    COUNTS.setdefault("parallel states", 0)
    COUNTS["parallel states"] += int(ok.sum())
    P = par.a + par.b + par.r + par.h + np.linalg.norm(p, axis=-1)
    if ok.any():
        gamma = closure(par, phi[ok], p[ok])
        record("parallel_fk closure / (kappa P^2)",
               float((np.abs(gamma).max(1) / (kappa * P[ok] ** 2)).max()), 1e-11)
        phis, istatus = kin.parallel_ik(p[ok])
        leg_r2 = leg_coefficients(par, p[ok])
        # SINGULAR only at a leg singular relative to its size: |(A, B)| of every leg above
        # 1e-3 of 2 a (a + b) (its bound where reachable) must be solved (the generated
        # threshold is TINY = 1e-12 times (2 a (a + b))^2 on |(A, B)|^2, 1e-6 on |(A, B)|)
        singular = istatus == -3
        assert np.isin(istatus, (0, -3)).all(), np.unique(istatus)
        relative = np.sqrt(leg_r2.min(-1)) / (2 * par.a * (par.a + par.b))
        COUNTS["parallel IK SINGULAR"] = COUNTS.get("parallel IK SINGULAR", 0) + int(singular.sum())
        assert not (singular & (relative > 1e-3)).any(), relative[singular]
        good = istatus == 0
        COUNTS["parallel IK solved"] = COUNTS.get("parallel IK solved", 0) + int(good.sum())
        if good.any():
            gam = closure(par, phis[good], p[ok][good][:, None, :])          # (m, 8, 3)
            record("parallel_ik closure / P^2",
                   float((np.abs(gam).max((1, 2)) / P[ok][good] ** 2).max()), 1e-11)
            found = np.abs(wrap(phis[good] - phi[ok][good][:, None, :])).max(-1).min(-1)
            record("parallel_ik reproduces phi (rad)", float(found.max()), 1e-6)

    # ---- C double and float vs NumPy
    _c_vs_numpy(robot, kin, dyn, lib, 1e-11, 1e-10, 1e-3, "C double", q, ok, phi, S,
                (dtheta, ddtheta, base_acc, f_tool, scale, force_scale))
    _c_vs_numpy(robot, kin, dyn, flib, 2e-4, 2e-4, 0.05, "C float", q, ok, phi, S,
                (dtheta, ddtheta, base_acc, f_tool, scale, force_scale))


def leg_coefficients(par, p):
    """(..., 3) A_i^2 + B_i^2 of each leg's IK equation A cos(phi) + B sin(phi) = C, m^4, with
    A = 2 a (C_i - A_i) . u_i and B = 2 a (C_i - A_i) . z (written from eq. 37)."""
    beta = np.radians(np.array(par.beta))
    u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)
    d = np.asarray(p)[..., None, :] + (par.h - par.r) * u            # C_i - A_i, (..., 3, 3)
    A = 2 * par.a * np.sum(d * u, axis=-1)
    B = 2 * par.a * d[..., 2]
    return A * A + B * B


def _assembling_phi(par):
    """(3,) equal actuator angles (rad) inside the limits where the robot assembles, or None."""
    lo = max(x[0] for x in par.phi_limits)
    hi = min(x[1] for x in par.phi_limits)
    grid = np.radians(np.linspace(lo, hi, 721))
    radius = np.abs(par.r - par.h + par.a * np.cos(grid))
    inside = np.flatnonzero(radius < par.b * (1 - 1e-6))
    if inside.size == 0:
        return None
    return np.full(3, grid[inside[inside.size // 2]])


def _c_vs_numpy(robot, kin, dyn, lib, tol_kin, tol_dyn, min_measure, label, q, ok, phi, S, dyn_in):
    dtheta, ddtheta, base_acc, f_tool, scale, force_scale = dyn_in
    par = robot.parallel
    theta = q[:, 3:]
    theta_c = theta.astype(lib.dtype).astype(float)      # the inputs the C really gets
    st_, out = lib.serial_fk(theta)
    assert (st_ == 0).all()
    T = kin.serial_fk(theta_c).reshape(-1, 16)
    rot = np.array([0, 1, 2, 4, 5, 6, 8, 9, 10])
    record(f"{label} serial_fk rotation", float(np.abs(out["T"][:, rot] - T[:, rot]).max()), tol_kin)
    record(f"{label} serial_fk position / S",
           float(np.abs(out["T"][:, [3, 7, 11]] - T[:, [3, 7, 11]]).max() / S), tol_kin)
    st_, out = lib.serial_jacobian(theta)
    J = kin.serial_jacobian(theta_c).reshape(-1, 30)
    record(f"{label} serial_jacobian / S", float(np.abs(out["J"][:, :15] - J[:, :15]).max() / S), tol_kin)
    record(f"{label} serial_jacobian angular", float(np.abs(out["J"][:, 15:] - J[:, 15:]).max()), tol_kin)

    cast = [x.astype(lib.dtype).astype(float) for x in (dtheta, ddtheta, base_acc, f_tool)]
    st_, out = lib.serial_rnea(theta, dtheta, ddtheta, base_acc, f_tool)
    assert (st_ == 0).all()
    tau, f_base, _ = dyn.serial_rnea(theta_c, *cast)
    record(f"{label} serial_rnea tau / scale",
           float((np.abs(out["tau"] - tau).max(1) / scale).max()), tol_dyn)
    record(f"{label} serial_rnea base force / scale",
           float((np.abs(out["f_base"][:, :3] - f_base[:, :3]).max(1) / force_scale).max()), tol_dyn)

    if not ok.any():
        return
    phi = phi[ok]
    phi_c = phi.astype(lib.dtype).astype(float)
    Jp, measures, jstatus = kin.parallel_jacobian(phi_c, par.mode)
    measure = np.min(np.abs(np.nan_to_num(measures)), axis=-1)
    good = (jstatus == 0) & (measure > min_measure)
    COUNTS.setdefault(f"{label} well-conditioned parallel states", 0)
    COUNTS[f"{label} well-conditioned parallel states"] += int(good.sum())
    if not good.any():
        return
    phi, phi_c, measure = phi[good], phi_c[good], measure[good]
    p, _ = kin.parallel_fk(phi_c, par.mode)
    st_, out = lib.parallel_fk(phi, par.mode)
    # a well-conditioned state must succeed, whatever the robot's size (the singularity tests
    # and the FK's Newton check are relative to it)
    assert (st_ == 0).all(), (label, robot.name, st_)
    P = par.a + par.b + par.r + par.h + np.linalg.norm(p, axis=-1)
    record(f"{label} parallel_fk * measure / P",
           float((np.abs(out["p"] - p).max(1) * measure / P).max()), tol_kin)
    # the parallel IK at those platforms: solved wherever every leg's |(A, B)| is above
    # min_measure of 2 a (a + b); its solutions close the loops
    relative = np.sqrt(leg_coefficients(par, p).min(-1)) / (2 * par.a * (par.a + par.b))
    sure = relative > min_measure
    if sure.any():
        st_, out_ik = lib.parallel_ik(p[sure])
        assert (st_ == 8).all(), (label, robot.name, st_)
        gam = closure(par, out_ik["phi"], p[sure][:, None, :])
        record(f"{label} parallel_ik closure * measure / P^2",
               float((np.abs(gam).max((1, 2)) * relative[sure] / P[sure] ** 2).max()), tol_kin)
    # the platform torques: the same kinematics times the lumped masses and the arm's force
    m = len(phi)
    dphi = np.full((m, 3), 0.5)
    ddphi = np.full((m, 3), -1.0)
    f_platform = f_tool[:m, :3]
    Q, lam, qstatus = dyn.parallel_id(phi_c, dphi, ddphi, f_platform.astype(lib.dtype).astype(float))
    st_, out = lib.parallel_id(phi, dphi, ddphi, f_platform)
    assert (st_ == qstatus).all(), (label, st_, qstatus)
    both = (qstatus == 0) & (out["Q"] == out["Q"]).all(-1)
    # magnitude of every term: masses times (gravity + accelerations, which with these rates
    # are at most 1.25 a <= P in m/s^2) plus the applied force, times the lever a, divided by
    # the smaller singularity measure (the Jacobian's inverse)
    total = par.m_p + 3 * (par.m_a + par.m_b)
    q_scale = (total * (np.linalg.norm(robot.gravity) + P) + np.abs(f_platform).sum(1)) * par.a / measure
    if both.any():
        record(f"{label} parallel_id Q / scale",
               float((np.abs(out["Q"][both] - Q[both]).max(1) / q_scale[both]).max()), tol_dyn)


# The suite draws the same files every run (a CI run must not fail on a new draw it never saw
# before); HYBRID8_EXPLORE=1 draws new ones, for a search session.
_SETTINGS = dict(deadline=None, database=None,
                 derandomize=os.environ.get("HYBRID8_EXPLORE", "") != "1",
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                        HealthCheck.data_too_large])


# the explicit files (SMALLEST, LARGEST, CLOSE_LEGS, THIN_SLIVER) are checked in
# validate/test_robot_files_extremes.py, beside these draws on another worker
@settings(max_examples=3, phases=(Phase.explicit, Phase.reuse, Phase.generate), **_SETTINGS)
@given(robot_files())
def test_valid_robot_files_generate_working_code(drawn):
    check_robot(drawn[0])


# always derandomized: the refusal rate of random draws varied between 28 and 55 of 100 from run
# to run; the same 100 draws every run make the count below a fixed, reviewable fact
@settings(max_examples=100, **dict(_SETTINGS, derandomize=True))
@given(robot_files())
def test_strategy_draws_mostly_valid_files(drawn):
    """The strategy is worth something only if most of its files validate: count the refusals
    (independently of the slow test above) and check the draws load."""
    COUNTS["strategy drawn"] = COUNTS.get("strategy drawn", 0) + 1
    try:
        load_robot(text=drawn[0])
    except RobotFileError as error:
        COUNTS["strategy refused"] = COUNTS.get("strategy refused", 0) + 1
        REFUSALS.append(str(error).split(": ", 1)[1][:90])


def test_refusal_rate():
    """Run after the strategy test (file order): the only refusals are rods too short for the
    drawn a, r, h and phi limits to assemble, and at least a tenth of the draws validate."""
    drawn = COUNTS.get("strategy drawn", 0)
    if drawn == 0:
        pytest.skip("the strategy test did not run in this session")
    refused = COUNTS.get("strategy refused", 0)
    print(f"strategy: {refused} of {drawn} drawn files refused; generated and checked "
          f"{COUNTS['generated']} ({COUNTS['refused']} of {COUNTS['drawn']} refused there)")
    for label, value in sorted(WORST.items()):
        print(f"  worst {label}: {value:.3g}")
    kinds = {}
    for reason in REFUSALS:
        kinds[reason[:40]] = kinds.get(reason[:40], 0) + 1
    print("  refusals:", kinds)
    print("  counts:", COUNTS)
    # Every key of every draw is within its schema entry, so the only refusal allowed is the one
    # cross-key check the strategy does not model exactly (whether the parallel robot can
    # assemble); any other refusal is the validator refusing a valid value. The share of such
    # refusals depends on Hypothesis's version (25 and 64 of the same 100 derandomized draws with
    # two versions), so it is only required to leave most of the work to the other tests.
    assert all(reason.startswith("[parallel] b: the parallel robot cannot assemble")
               for reason in REFUSALS), kinds
    assert refused < 0.9 * drawn, kinds


def _scaled_paper_robot(factor: float, name: str) -> str:
    """The paper robot (the embedded file) with every length and offset times ``factor``."""
    from hybrid8.robot import default_robot_text
    doc = tomllib.loads(default_robot_text())
    doc["robot"]["name"] = name
    for key in ("a", "b", "r", "h"):
        doc["parallel"][key] *= factor
    for key in ("L0", "L1", "L2", "L3"):
        doc["serial"][key] *= factor
    for link in doc["serial"]["link"]:
        link["com"] = [c * factor for c in link["com"]]
        link.pop("description", None)
    doc["robot"].pop("description", None)
    doc.setdefault("codegen", {"prefix": "h8_"})
    return to_toml(doc)


#: the paper robot at 1/100 (a = 10 mm, h = 1 mm) and at 50 times its size (a = 50 m)
SMALL, LARGE = 1e-2, 50.0


def test_singularity_tests_scale_with_the_robot():
    """A robot of millimetres and one of tens of metres behave the same relative to their size
    (the generated singularity tests are relative: Require/Normalize scales, the FK's Newton
    check). The paper robot at 1/100 and at 50 times its size: at the same actuator angles the
    parallel FK has the same status and the same platform position relative to the size; at the
    same platform positions (relative) the parallel IK has the same status and angles, also at
    legs exactly singular (SINGULAR for both) and 1e-4 .. 1e-2 of the size away from it, which
    must be solved or unreachable, never SINGULAR; the arm's 5-D IK likewise.

    Before (absolute TINY = 1e-12 on |(A, B)|^2, m^4), the 1/100 robot's IK reported SINGULAR
    wherever |(A, B)| < 1e-6 m^2, i.e. within 2.4e-3 of its size of a leg singularity: every
    near-singular leg here."""
    from hybrid8.generator.runtime import numpy_module
    from hybrid8.kinematics import (arm_of, parallel_fk_program, parallel_ik_program,
                                    parallel_jacobian_program, parallel_of, serial_fk_program)
    from hybrid8.serial_ik import serial_ik5_program

    def kinematics(robot):               # only the functions used here (half the derivation)
        par, arm = parallel_of(robot), arm_of(robot)
        return numpy_module(robot, "kinematics", [
            parallel_fk_program(par), parallel_ik_program(par), parallel_jacobian_program(par),
            serial_fk_program(arm), serial_ik5_program(arm)])

    small = load_robot(text=_scaled_paper_robot(SMALL, "small"))
    large = load_robot(text=_scaled_paper_robot(LARGE, "large"))
    kin_s, kin_l = kinematics(small), kinematics(large)
    par = small.parallel
    rng = np.random.default_rng(88)
    lim = np.radians(np.array(par.phi_limits))
    phi = rng.uniform(lim[:, 0], lim[:, 1], (3000, 3))
    for mode in (1, -1):
        p_s, st_s = kin_s.parallel_fk(phi, mode)
        p_l, st_l = kin_l.parallel_fk(phi, mode)
        assert (st_s == st_l).all()
        ok = st_s == 0
        assert ok.sum() > 300
        _, measures, _ = kin_s.parallel_jacobian(phi[ok], mode)
        measure = np.abs(measures).min(-1)
        error = np.abs(p_l[ok] / LARGE - p_s[ok] / SMALL).max(-1) * measure
        assert error.max() <= 1e-12 * (par.a + par.b + par.r + par.h) / SMALL

    # platform positions (in units of the robot's size): from the FK, and next to each leg's
    # singularity, where C_i - A_i = p + (h - r) u_i is perpendicular to the leg's plane (A = B = 0)
    unit = p_s[ok][:200] / SMALL
    beta = np.radians(np.array(par.beta))
    u = np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], -1)
    w = np.stack([-np.sin(beta), np.cos(beta), np.zeros(3)], -1)
    size = (par.a + par.b + par.r + par.h) / SMALL
    # |p + (h - r) u_i| = sqrt(b^2 - a^2): the leg singular and reachable (its link is free)
    free = np.sqrt(par.b ** 2 - par.a ** 2) / SMALL
    exact, near = [], []
    for i in range(3):
        for t in [-free, free] + list(np.linspace(-0.3, 0.3, 5) * size):
            at = ((par.r - par.h) / SMALL) * u[i] + t * w[i]
            exact.append(at)
            for offset in (1e-4, 1e-3, 1e-2):
                for direction in (u[i], -u[i], np.array([0.0, 0.0, 1.0])):
                    near.append(at + offset * size * direction)
    exact, near = np.array(exact), np.array(near)
    results = {}
    for label, points in (("fk", unit), ("exact", exact), ("near", near)):
        phi_s, ist_s = kin_s.parallel_ik(points * SMALL)
        phi_l, ist_l = kin_l.parallel_ik(points * LARGE)
        assert (ist_s == ist_l).all(), label
        both = ist_s == 0
        assert np.abs(wrap(phi_s[both] - phi_l[both])).max(initial=0.0) <= 1e-9, label
        results[label] = ist_s
    assert (results["fk"] == 0).all()
    assert (results["exact"] == kin_s.SINGULAR).all()
    assert not (results["near"] == kin_s.SINGULAR).any()
    assert (results["near"] == 0).sum() >= 20         # solved, not only unreachable

    # the arm's 5-D IK at tool poses of the FK, scaled alike
    theta = rng.uniform(*np.radians(np.array(small.joint_limits_deg)[3:]).T, (200, 5))
    T = kin_s.serial_fk(theta)
    th_s, st5_s = kin_s.serial_ik5(T[:, :3, 3], T[:, :3, 0])
    th_l, st5_l = kin_l.serial_ik5(T[:, :3, 3] * (LARGE / SMALL), T[:, :3, 0])
    assert (st5_s == 0).all() and (st5_l == 0).all()
    assert np.abs(wrap(th_s - th_l)).max() <= 1e-9


@pytest.mark.parametrize("key, value, smallest", [
    ("inertia", 1e-45, "1e-30"), ("gravity", 1e-10, "1e-09"), ("com", 2.0 ** -128, "1e-09"),
    ("beta", 1e-12, "1e-09"), ("L0", 1e-10, "1e-09")])
def test_entry_below_the_float_range_is_refused(key, value, smallest):
    """Every number the generated code folds must be a normal float32 or zero, also in products:
    the schema refuses a nonzero entry below its key's smallest magnitude, e.g. the product of
    inertia 1e-45 that a rotated tensor's round-off leaves (found by the property test above
    before its strategy flushed such entries), or a gravity component of 1e-30 m/s^2, which with
    a 1 mg link 1 mm away folded to 1e-39 (now at least 1e-9 m/s^2; offsets 1 nm, leg angles
    1e-9 deg)."""
    doc = tomllib.loads(CLOSE_LEGS)
    if key == "inertia":
        doc["serial"]["link"][2]["inertia"] = [1e-3, 1e-3, 1e-3, value, 0.0, 0.0]
    elif key == "gravity":
        doc["robot"]["gravity"] = [value, 0.0, -9.81]
    elif key == "com":
        doc["serial"]["link"][0]["com"] = [value, 0.0, 0.1]
    elif key == "beta":
        doc["parallel"]["beta"] = [value, 120.0, 240.0]
    else:
        doc["serial"]["L0"] = value
    with pytest.raises(RobotFileError, match=f"must be 0 or of magnitude at least {smallest}"):
        load_robot(text=to_toml(doc))


#: found by the property test: every number of this file is normal and within the bounds, yet
#: the generated C folded a constant of 2.8e-39, below FLT_MIN (subnormal in the float build):
#: ((h - r)^2 + a^2 - b^2)^2 of the parallel IK's expanded C^2, with h - r = 2.3e-10 m and a = b
FOUND_SUBNORMAL = '[robot]\nname = "tCJBF0T"\ngravity = [609.80535253518, -449.9622125696251, -1000.0]\n\n[parallel]\na = 0.001\nb = 0.001\nr = 1.0\nh = 1.0000000002302585\nbeta = [-73.10314294648543, -71.10313294648543, -75.10314294648543]\nmode = 1\nphi_limits = [[-360.0, 360.0], [-360.0, 341.55972965386655], [0.0, 360.0]]\nm_p = 0.3768712518710504\nm_a = 79.43282347242814\nm_b = 0.0004457217204649376\n\n[serial]\nL0 = 0.0\nL1 = 0.001\nL2 = 0.01863620856163017\nL3 = 0.001000000001\n[[serial.link]]\nmass = 1e-06\ncom = [-38.37041710604124, -99.9999999, 1.0]\ninertia = [4.596769825666601e-09, 1e-12, 4.5976253882091704e-09, 0.0, 0.0, 0.0]\nlimits = [-360.0, 360.0]\n[[serial.link]]\nmass = 4.6425445333393105\ncom = [-1.0, -0.004473961589144652, -0.001]\ninertia = [999999.9990000001, 8.066866353287685, 999998.5414739375, 0.0, 0.0, -1.7235778776394013]\nlimits = [-60.0, -12.448697587648383]\n[[serial.link]]\nmass = 1065.0886885332304\ncom = [-0.001000000001, 1.0, 0.0]\ninertia = [4.739093205228827e-11, 2.322438818171717e-10, 2.5513329851937906e-10, 8.747062310951897e-11, 5.031171681113724e-11, -2.017952743567785e-11]\nlimits = [-360.0, 360.0]\n[[serial.link]]\nmass = 0.2564215589012214\ncom = [1.0, -0.001, -1.0]\ninertia = [9.321300412524733, 999999.9990000001, 999996.6561851946, 0.0, 0.0, 0.0]\nlimits = [-360.0, 360.0]\n[[serial.link]]\nmass = 0.03656951375955052\ncom = [0.0, 0.0, 0.0]\ninertia = [0.6450224514906016, 0.6967095684761145, 0.6582689796433359, 0.3281178047568063, -0.3482913142542787, 0.32193749172821545]\nlimits = [0.0, 217.58822419163346]\n\n[codegen]\nprefix = "uuz_"\n'


def test_normal_inputs_fold_to_normal_float_constants():
    """The file above now folds only normal float constants: the IK names C before squaring
    it (hybrid8.trig.solve_cos_sin), so the smallest constant is (h - r)^2 + a^2 - b^2, which
    for lengths of at least 1 mm is 0 or at least ulp(1e-3)^2 = 4.7e-38."""
    tree = generate_tree(load_robot(text=FOUND_SUBNORMAL))
    values = np.concatenate([np.array(c_literals(text)) for path, text in tree.files.items()
                             if path.endswith((".c", ".h"))])
    tiny = values[(values != 0) & (np.abs(values) < FLT_MIN)]
    assert tiny.size == 0, np.unique(tiny)


def test_folded_constant_outside_float_range_is_refused(monkeypatch):
    """The generator's own check (hybrid8.generator.emit.check_float_range), the safety net
    behind the schema's bounds: a folded constant outside float's normal range refuses the file
    with one line naming the keys folded into the function. Exercised by narrowing the range
    (no valid file is known to fold such a constant any more)."""
    import sympy as sp
    from hybrid8.generator import emit
    from hybrid8.generator.render import print_program
    from hybrid8.program import Array, Let, Output, Program
    x = Array("x", (1,))
    y = sp.Symbol("y", real=True)
    for number, bad in ((sp.Rational(1, 10**39), True), (sp.Rational(1, 10**37), False),
                        (sp.Integer(0), False), (sp.Float(1e39), True)):
        program = Program("demo", "demo", [x], [Array("out", (1,))],
                          [Let(y, number * x.symbols()[0] + 1), Output("out", 0, y)])
        if bad:
            with pytest.raises(emit.FoldedConstantError, match="demo would fold the constant"):
                print_program(program, "h8_")
        else:
            print_program(program, "h8_")
    monkeypatch.setattr(emit, "FLOAT_NORMAL", (1e-2, 1e3))
    with pytest.raises(RobotFileError) as error:
        generate_tree(load_robot(text=SMALLEST), jobs=1)
    message = str(error.value)
    assert "\n" not in message and message.startswith("robot file <text>: ")
    assert "outside float's normal range (0.01 .. 1e+03)" in message
    assert re.search(r"\[serial\] L1, L2, L3, \[serial.link\] mass, com, inertia, \[robot\] gravity"
                     r"|\[parallel\] a, b, r, h, beta", message), message


def test_leg_angles_are_folded_exactly():
    """Found by HYBRID8_EXPLORE=1: beta = -70.36022035798095 deg validated, and the generator
    worker then took 12 GB and was killed. The folding ran each angle through
    ``sympy.nsimplify``, which made it -62720000 2^(2/59) 3^(47/59) 5^(7/59) 7^(27/59) /
    1162261467 (pi/180 rad), 4.8e-15 deg off the file's value, whose cos and sin trigsimp
    expands without bound. Leg angles are now folded as the file's decimals exactly (pi times
    a rational), and the parallel IK of such a robot derives in about a second."""
    import sympy as sp
    from hybrid8.builder import Builder
    from hybrid8.kinematics import parallel_of
    doc = tomllib.loads(CLOSE_LEGS)
    beta = [-7.396638717719661, -210.51747917213393, -70.36022035798095]
    doc["parallel"]["beta"] = beta
    par = parallel_of(load_robot(text=to_toml(doc)))
    assert list(par.beta) == [sp.pi * sp.Rational(repr(x)) / 180 for x in beta]
    legs = par.ik_steps(list(par.p), Builder([]))
    assert len(legs) == 3


def _with_parallel(text: str, **parallel) -> str:
    doc = tomllib.loads(text)
    doc["parallel"].update(parallel)
    return to_toml(doc)


#: found by HYBRID8_EXPLORE=1 (the parallel section of the draw whose leg angle took 12 GB,
#: test_leg_angles_are_folded_exactly; its other keys CLOSE_LEGS's): its float C FK returned
#: SINGULAR at 24 of 589 states whose singularity measures both exceed 0.05 (double: none);
#: the elimination of X and Y divided by a 2x2 determinant of 1e-4 .. 3e-2 of its scale there
#: (a nearly horizontal line of intersection of the sphere differences), which the mechanism's
#: measures do not see
ELIMINATION = _with_parallel(
    CLOSE_LEGS, a=1.8917472914413591, b=1.0, r=0.9073076693184393, h=0.001000000001,
    beta=[-7.396638717719661, -210.51747917213393, -70.36022035798095], mode=1,
    phi_limits=[[-360.0, 360.0], [-360.0, 360.0], [-360.0, 120.0]])


def _parallel_c(robot, directory: Path):
    """The float C build and the NumPy module of the parallel FK and Jacobian of ``robot``
    alone (a quarter of the generation's time)."""
    from hybrid8.generator.render import render_tree
    from hybrid8.kinematics import parallel_fk_program, parallel_jacobian_program, parallel_of
    par = parallel_of(robot)
    programs = [parallel_fk_program(par), parallel_jacobian_program(par)]
    tree = render_tree(robot, {"kinematics": programs})
    for name in (f"{robot.prefix}robot.c", f"{robot.prefix}robot.h"):
        (directory / name).write_text(tree.files[f"c/{name}"])
    library = cbuild.CLibrary(cbuild.build_library("float", c_dir=directory), "float",
                              directory / f"{robot.prefix}robot.h")
    return library, module_from_source("kinematics", tree.files["python/kinematics.py"])


@pytest.mark.parametrize("name", ["ELIMINATION", "paper", "SMALLEST", "LARGEST", "CLOSE_LEGS",
                                  "FOUND_SUBNORMAL"])
def test_float_fk_solves_every_well_conditioned_state(name, tmp_path):
    """The float C's parallel FK succeeds at every state of a dense sample (uniform in the
    actuator limits, and around an assembling configuration) whose singularity measures both
    exceed 0.05, in both assembly modes, and its platform closes the loops (Gamma written
    here from the geometry) and agrees with the double NumPy to float precision (2e-4 of the
    size, divided by the measure, as the property test). Before the FK intersected the
    planes of the sphere differences pivot-free, ELIMINATION failed at 24 of 589 such states."""
    from hybrid8.robot import default_robot_text
    text = default_robot_text() if name == "paper" else globals()[name]
    robot = load_robot(text=text)
    par = robot.parallel
    lib, kin = _parallel_c(robot, tmp_path)
    rng = np.random.default_rng(2024)
    lim = np.radians(np.array(par.phi_limits))
    phi = rng.uniform(lim[:, 0], lim[:, 1], (6000, 3))
    centre = _assembling_phi(par)
    if centre is not None:
        phi = np.concatenate([phi, centre + rng.normal(0, 0.05, (6000, 3))])
    phi = phi.astype(np.float32).astype(float)            # the inputs the float C gets
    betas = np.radians(np.array(par.beta))
    kappa = 1.0 / min(abs(math.sin((betas[i] - betas[j]) / 2)) for i in range(3) for j in range(i))
    for mode in (1, -1):
        _, measures, jstatus = kin.parallel_jacobian(phi, mode)
        measure = np.min(np.abs(np.nan_to_num(measures)), axis=-1)
        good = (jstatus == 0) & (measure > 0.05)
        assert good.sum() >= 20, (name, mode, int(good.sum()))   # FOUND_SUBNORMAL: 25, 20
        status, out = lib.parallel_fk(phi[good], mode)
        assert (status == 0).all(), (name, mode, int((status != 0).sum()), int(good.sum()))
        p, _ = kin.parallel_fk(phi[good], mode)
        P = par.a + par.b + par.r + par.h + np.linalg.norm(p, axis=-1)
        m = measure[good]
        assert (np.abs(out["p"] - p).max(-1) * m / P).max() <= 2e-4, name
        gamma = np.abs(closure(par, phi[good], out["p"])).max(-1)
        assert (gamma * m / (kappa * P ** 2)).max() <= 2e-4, name

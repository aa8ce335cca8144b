"""The robot description: load a TOML robot file, validate it, freeze it.

This module knows nothing of SymPy or of output formats: it turns a robot file into
plain frozen dataclasses of floats, or raises :class:`RobotFileError` naming the bad key.

>>> robot = load_robot()            # the embedded default, the paper's robot
>>> robot.name, robot.serial.L1, robot.parallel.beta
('paper', 0.31, (0.0, 120.0, 240.0))
>>> load_robot(text='[robot]\\nname = "x"\\n')
Traceback (most recent call last):
...
hybrid8.robot.RobotFileError: robot file <text>: [parallel]: missing table
"""
from __future__ import annotations

import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .robot_schema import OPTIONAL_TABLES, SCHEMA, SMALLEST, TABLES, Key, key_of

__all__ = ["RobotFileError", "Robot", "ParallelGeometry", "SerialGeometry", "SerialLink",
           "load_robot", "default_robot_text"]

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")
PREFIX = re.compile(r"[a-z][a-z0-9]{0,14}_")
#: Name spaces that the C standard (C11 7.31, C23 cr_) or POSIX reserve for a header: the
#: generated C defines upper-case macros PREFIX + NAME (M_PI for the prefix m_) and lower-case
#: functions and types prefix + name, so a prefix opening one of these spaces may collide with
#: a header that the code or its caller includes; [FRWX]_ would define F_OK ... X_OK of
#: <unistd.h> (the generated OK status). (pattern on the upper- or lower-case prefix, the
#: header)
RESERVED_PREFIXES = tuple((re.compile(pattern), upper, header) for pattern, upper, header in (
    (r"E[0-9A-Z]", True, "<errno.h>"), (r"FE_", True, "<fenv.h>"), (r"LC_", True, "<locale.h>"),
    (r"SIG", True, "<signal.h>"), (r"PRI|SCN", True, "<inttypes.h>"),
    (r"M_|FP_|MATH_", True, "<math.h>"), (r"FLT_|DBL_|LDBL_|DECIMAL_", True, "<float.h>"),
    (r"ATOMIC_", True, "<stdatomic.h>"), (r"TIME_", True, "<time.h>"),
    (r"TSS_|ONCE_|THRD_|MTX_", True, "<threads.h>"), (r"[FRWX]_", True, "<unistd.h>"), (r"(is|to)[a-z]", False, "<ctype.h>"),
    (r"(str|mem|wcs)[a-z]", False, "<string.h>, <stdlib.h>"), (r"cr_", False, "<math.h>"),
    (r"atomic_", False, "<stdatomic.h>"), (r"(cnd|mtx|thrd|tss)_", False, "<threads.h>"),
))


def reserved_prefix(prefix: str) -> str | None:
    """Where ``prefix`` opens a reserved name space: ``"M_... (<math.h>)"``; else None."""
    for pattern, upper, header in RESERVED_PREFIXES:
        match = pattern.match(prefix.upper() if upper else prefix)
        if match:
            return f"{match.group(0)}... ({header})"
    return None


class RobotFileError(ValueError):
    """A robot file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class SerialLink:
    """One link of the arm, quantities in its modified-DH frame i.

    mass: kg; com: (3,) m; inertia: (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) kg m^2 about the centre of
    mass; limits: (lo, hi) joint travel in degrees.
    """
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]
    limits: tuple[float, float]


@dataclass(frozen=True)
class ParallelGeometry:
    """Tsai's 3-DOF translational parallel robot (paper §II, eq. 37).

    Lengths a, b, r, h in m; beta (3,) leg angles in degrees; mode = +1 or -1 assembly mode;
    phi_limits (3, 2) in degrees; lumped masses m_p, m_a, m_b in kg (paper eqs. 38-46).
    """
    a: float
    b: float
    r: float
    h: float
    beta: tuple[float, float, float]
    mode: int
    phi_limits: tuple[tuple[float, float], ...]
    m_p: float
    m_a: float
    m_b: float


@dataclass(frozen=True)
class SerialGeometry:
    """The 5R arm (paper Table I): L0 platform-to-arm-base offset along z, L1, L2, L3 in m."""
    L0: float
    L1: float
    L2: float
    L3: float
    links: tuple[SerialLink, ...]


@dataclass(frozen=True)
class Robot:
    """A validated robot: name, gravity (3,) m/s^2 in the ground frame, the two parts, and
    where it came from (``source`` is a display name: the file's base name or ``<default>``;
    ``sha256`` hashes the file's text; ``prefix`` is the C symbol prefix)."""
    name: str
    gravity: tuple[float, float, float]
    parallel: ParallelGeometry
    serial: SerialGeometry
    prefix: str
    source: str
    sha256: str

    @property
    def joint_limits_deg(self) -> tuple[tuple[float, float], ...]:
        """(8, 2): limits of q = (phi1..3, theta1..5) in degrees."""
        return tuple(self.parallel.phi_limits) + tuple(link.limits for link in self.serial.links)


def default_robot_text() -> str:
    """The embedded default robot file (the paper's robot), as text."""
    return resources.files("hybrid8").joinpath("default_robot.toml").read_text(encoding="utf-8")


#: A non-zero number of smaller magnitude is refused: it would be subnormal or zero in float
#: (the default of each key's ``smallest``; offsets and gravity have a larger one).
SMALLEST_NONZERO = SMALLEST


def _fail(source: str, where: str, key: str, message: str) -> RobotFileError:
    return RobotFileError(f"robot file {source}: [{where}] {key}: {message}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _numbers(source, where, key: Key, value, length: int, label: str) -> tuple[float, ...]:
    """``length`` finite numbers within the key's bounds (one number: length 0)."""
    items = [value] if length == 0 else value
    if length and (not isinstance(value, list) or len(value) != length):
        raise _fail(source, where, label, f"must be a list of {length} numbers, got {value!r}")
    out = []
    for index, item in enumerate(items):
        name = label if length == 0 else f"{label}[{index}]"
        if not _is_number(item):
            raise _fail(source, where, name, f"must be a number, got {item!r}")
        item = float(item)
        if not math.isfinite(item):
            raise _fail(source, where, name, f"must be finite, got {item!r}")
        if key.bounds is not None:
            lo, hi = key.bounds
            if key.kind == "number" and lo > 0 and item <= 0:
                raise _fail(source, where, name, f"must be positive, got {item!r}")
            if not lo <= item <= hi:
                raise _fail(source, where, name, f"must lie in [{lo:g}, {hi:g}] {key.unit}, "
                                                 f"got {item!r}")
        if item != 0 and abs(item) < key.smallest:
            # below float's range, or folded with others into a subnormal float constant
            raise _fail(source, where, name, f"must be 0 or of magnitude at least "
                                             f"{key.smallest:g} {key.unit}, got {item!r} "
                                             "(write 0)")
        out.append(item)
    return tuple(out)


def _limits_pair(source, where, key: Key, value, label: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise _fail(source, where, label, f"must be [lo, hi] in degrees, got {value!r}")
    lo, hi = _numbers(source, where, key, value, 2, label)
    if not lo < hi:
        raise _fail(source, where, label, f"lower limit must be below the upper one, got {value!r}")
    return lo, hi


def _value(source: str, where: str, key: Key, value):
    """One key's value, validated against its schema entry."""
    name = key.name
    if key.kind == "number":
        return _numbers(source, where, key, value, 0, name)[0]
    if key.kind == "vector":
        return _numbers(source, where, key, value, key.length, name)
    if key.kind == "limits":
        return _limits_pair(source, where, key, value, name)
    if key.kind == "limits3":
        if not isinstance(value, list) or len(value) != 3:
            raise _fail(source, where, name, f"must be three [lo, hi] pairs, got {value!r}")
        return tuple(_limits_pair(source, where, key, v, f"{name}[{i}]") for i, v in enumerate(value))
    if key.kind == "mode":
        if isinstance(value, bool) or value not in (1, -1):
            raise _fail(source, where, name, f"must be 1 (larger Z_p) or -1, got {value!r}")
        return int(value)
    if key.kind == "identifier":
        if not isinstance(value, str) or not IDENTIFIER.fullmatch(value):
            raise _fail(source, where, name, "must be an identifier (letters, digits, _; at most 32 "
                                             f"characters, starting with a letter), got {value!r}")
        return value
    if key.kind == "prefix":
        if not isinstance(value, str) or not PREFIX.fullmatch(value):
            raise _fail(source, where, name, "must be lower-case letters and digits ending in '_' "
                                             f"(at most 16 characters, e.g. 'h8_'), got {value!r}")
        reserved = reserved_prefix(value)
        if reserved:
            raise _fail(source, where, name, f"{value!r} gives names in {reserved}, which C or "
                                             "POSIX reserve for that header (m_ would define M_PI "
                                             "of <math.h>); choose another, e.g. 'h8_'")
        return value
    if key.kind == "text":
        if not isinstance(value, str):
            raise _fail(source, where, name, f"must be a string, got {value!r}")
        return value
    raise AssertionError(key.kind)


def _table(source: str, table: str, raw, where: str) -> dict:
    """Every key of one table, validated; absent keys take their documented default."""
    if not isinstance(raw, dict):
        raise RobotFileError(f"robot file {source}: [{where}]: must be a table")
    keys = {key.name: key for key in SCHEMA if key.table == table}
    for name in raw:
        if name not in keys:
            raise _fail(source, where, name, f"unknown key (allowed: {', '.join(sorted(keys))})")
    values = {}
    for name, key in keys.items():
        if name in raw:
            values[name] = _value(source, where, key, raw[name])
        elif key.required:
            raise _fail(source, where, name, f"missing key ({key.meaning.split(';')[0]}"
                                             f"{', ' + key.unit if key.unit else ''})")
        else:
            values[name] = key.default
    return values


def _check_inertia(source: str, where: str, inertia: tuple[float, ...]) -> None:
    """Positive definite, and the principal moments satisfy the triangle inequality
    (I1 + I2 >= I3 and permutations: a real body's second moments)."""
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(tensor)
    if not moments[0] > 1e-12 * max(abs(moments[-1]), 1e-300):
        raise _fail(source, where, "inertia", f"inertia tensor must be positive definite, got "
                                              f"{list(inertia)} (principal moments {moments.tolist()})")
    slack = 1e-12 * moments[-1]
    if moments[0] + moments[1] < moments[2] - slack:
        raise _fail(source, where, "inertia", "inertia violates the triangle inequality of the "
                    f"principal moments {moments.tolist()} (I1 + I2 >= I3), got {list(inertia)}")


def _check_assembly(source: str, par: ParallelGeometry) -> None:
    """The three rod spheres must meet for some actuator angle inside the limits.

    With equal actuator angles phi the sphere centres B_i - h u_i lie on a circle of radius
    |r - h + a cos(phi)| at one height, so the spheres (radius b) meet iff that radius <= b.
    """
    lo = max(lim[0] for lim in par.phi_limits)
    hi = min(lim[1] for lim in par.phi_limits)
    if lo > hi:
        raise _fail(source, "parallel", "phi_limits", "the legs' limits share no common angle")
    best = math.inf
    steps = 720
    for k in range(steps + 1):
        phi = math.radians(lo + (hi - lo) * k / steps)
        best = min(best, abs(par.r - par.h + par.a * math.cos(phi)))
    if best > par.b:
        raise _fail(source, "parallel", "b", f"the parallel robot cannot assemble: rods of length "
                    f"b = {par.b} m cannot reach the platform (the rod sphere centres are at least "
                    f"{best:.4g} m from the axis for phi within the limits)")
    betas = [math.radians(x) for x in par.beta]
    for i in range(3):
        for j in range(i + 1, 3):
            if abs(math.sin((betas[i] - betas[j]) / 2)) < 1e-6:
                raise _fail(source, "parallel", "beta", f"legs {i + 1} and {j + 1} sit at the same angle")


def load_robot(path: str | Path | None = None, *, text: str | None = None,
               prefix: str | None = None) -> Robot:
    """Load and validate a robot file; no argument gives the embedded default (the paper's).

    Every key is checked against :data:`hybrid8.robot_schema.SCHEMA`: a missing required key,
    an unknown key, a wrong type or a value out of range raises RobotFileError (a ValueError)
    with one line naming the file and the key.
    """
    if path is not None and text is None:
        if str(path) == "":
            raise RobotFileError("robot file: the path is empty")
        path = Path(path)
        source = re.sub(r"[^A-Za-z0-9_.-]", "_", path.name)
        try:
            raw = path.read_bytes()
        except OSError as error:
            raise RobotFileError(f"robot file {path}: cannot read it ({error.strerror})") from None
        try:
            text = raw.decode("utf-8-sig")          # a byte-order mark is accepted
        except UnicodeDecodeError as error:
            raise RobotFileError(f"robot file {path}: not UTF-8 text (byte {error.start})") from None
    elif text is None:
        text = default_robot_text()
        source = "<default>"
    else:
        source = "<text>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise RobotFileError(f"robot file {source}: not valid TOML: {error}") from None
    for name in data:
        if name not in TABLES or name == "serial.link":
            raise RobotFileError(f"robot file {source}: [{name}]: unknown table (allowed: "
                                 "robot, parallel, serial, codegen)")
    for name in TABLES:
        if name != "serial.link" and name not in data and name not in OPTIONAL_TABLES:
            raise RobotFileError(f"robot file {source}: [{name}]: missing table")
    rob = _table(source, "robot", data["robot"], "robot")
    pr = _table(source, "parallel", data["parallel"], "parallel")
    par = ParallelGeometry(a=pr["a"], b=pr["b"], r=pr["r"], h=pr["h"], beta=tuple(pr["beta"]),
                           mode=pr["mode"], phi_limits=tuple(tuple(x) for x in pr["phi_limits"]),
                           m_p=pr["m_p"], m_a=pr["m_a"], m_b=pr["m_b"])
    _check_assembly(source, par)

    serial_raw = data["serial"]
    if not isinstance(serial_raw, dict):
        raise RobotFileError(f"robot file {source}: [serial]: must be a table")
    serial_raw = dict(serial_raw)
    links_raw = serial_raw.pop("link", None)
    sr = _table(source, "serial", serial_raw, "serial")
    if links_raw is None:
        raise _fail(source, "serial", "link", "missing: five [[serial.link]] tables, link 1 first")
    if not isinstance(links_raw, list) or len(links_raw) != 5:
        raise _fail(source, "serial", "link", "must be five [[serial.link]] tables, got "
                    f"{len(links_raw) if isinstance(links_raw, list) else links_raw!r}")
    links = []
    for index, raw in enumerate(links_raw):
        where = f"serial.link #{index + 1}"
        lr = _table(source, "serial.link", raw, where)
        _check_inertia(source, where, lr["inertia"])
        links.append(SerialLink(mass=lr["mass"], com=lr["com"], inertia=lr["inertia"],
                                limits=lr["limits"]))
    serial = SerialGeometry(L0=sr["L0"], L1=sr["L1"], L2=sr["L2"], L3=sr["L3"], links=tuple(links))

    cg = _table(source, "codegen", data.get("codegen", {}), "codegen")
    chosen = cg["prefix"] if prefix is None else _value(source, "codegen", key_of("codegen", "prefix"),
                                                        prefix)
    return Robot(name=rob["name"], gravity=rob["gravity"], parallel=par, serial=serial,
                 prefix=chosen, source=source, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())

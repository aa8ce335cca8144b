"""The robot description: load a TOML robot file, validate it, freeze it.

This module knows nothing of SymPy or of output formats: it turns a robot file into
plain frozen dataclasses of floats, or raises :class:`RobotFileError` naming the bad key.

>>> robot = load_robot()            # the embedded default, the paper's robot
>>> robot.name, robot.serial.L1, robot.parallel.beta
('paper', 0.31, (0.0, 120.0, 240.0))
>>> load_robot(text='[robot]\\nname = "x"\\n')
Traceback (most recent call last):
...
derive.robot.RobotFileError: robot file <text>: [robot] gravity: missing key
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

__all__ = ["RobotFileError", "Robot", "ParallelGeometry", "SerialGeometry", "SerialLink",
           "load_robot", "default_robot_text"]

IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
PREFIX = re.compile(r"^[a-z][a-z0-9]{0,15}_$")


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
    return resources.files("derive").joinpath("default_robot.toml").read_text(encoding="utf-8")


class _Reader:
    """Typed access to one TOML table with errors that name the key."""

    def __init__(self, source: str, table: dict, path: str):
        self.source, self.table, self.path = source, table, path

    def fail(self, key: str, message: str) -> RobotFileError:
        where = f"[{self.path}] {key}" if self.path else key
        return RobotFileError(f"robot file {self.source}: {where}: {message}")

    def get(self, key: str, default=None, required=True):
        if key not in self.table:
            if required:
                raise self.fail(key, "missing key")
            return default
        return self.table[key]

    def number(self, key: str, *, positive=False, nonnegative=False, default=None) -> float:
        value = self.get(key, default, required=default is None)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value!r}")
        if positive and value <= 0:
            raise self.fail(key, f"must be positive, got {value!r}")
        if nonnegative and value < 0:
            raise self.fail(key, f"must not be negative, got {value!r}")
        return value

    def vector(self, key: str, length: int, default=None) -> tuple[float, ...]:
        value = self.get(key, default, required=default is None)
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(key, f"must be a list of {length} numbers, got {value!r}")
        out = []
        for index, item in enumerate(value):
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise self.fail(f"{key}[{index}]", f"must be a finite number, got {item!r}")
            out.append(float(item))
        return tuple(out)

    def sub(self, key: str, required=True) -> "_Reader":
        value = self.get(key, {}, required=required)
        if not isinstance(value, dict):
            raise self.fail(key, "must be a table")
        return _Reader(self.source, value, f"{self.path}.{key}" if self.path else key)

    def unknown(self, allowed: set[str]) -> None:
        for key in self.table:
            if key not in allowed:
                raise self.fail(key, f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _limits(reader: _Reader, key: str, value, default) -> tuple[float, float]:
    if value is None:
        value = default
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in value)):
        raise reader.fail(key, f"must be [lo, hi] in degrees, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise reader.fail(key, f"lower limit must be below the upper one, got {value!r}")
    return lo, hi


def _check_inertia(reader: _Reader, key: str, inertia: tuple[float, ...]) -> None:
    """Positive definite, and the principal moments satisfy the triangle inequality
    (I1 + I2 >= I3 and permutations: a real body's second moments)."""
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(tensor)
    if not moments[0] > 0:
        raise reader.fail(key, f"inertia tensor must be positive definite, got {list(inertia)} "
                               f"(principal moments {moments.tolist()})")
    slack = 1e-12 * moments[-1]
    if moments[0] + moments[1] < moments[2] - slack:
        raise reader.fail(key, "inertia violates the triangle inequality of the principal "
                               f"moments {moments.tolist()} (I1 + I2 >= I3), got {list(inertia)}")


def _check_assembly(reader: _Reader, par: ParallelGeometry) -> None:
    """The three rod spheres must meet for some actuator angle inside the limits.

    With equal actuator angles phi the sphere centres B_i - h u_i lie on a circle of radius
    |r - h + a cos(phi)| at one height, so the spheres (radius b) meet iff that radius <= b.
    """
    lo = max(lim[0] for lim in par.phi_limits)
    hi = min(lim[1] for lim in par.phi_limits)
    if lo > hi:
        raise reader.fail("phi_limits", "the legs' limits share no common angle")
    best = math.inf
    steps = 720
    for k in range(steps + 1):
        phi = math.radians(lo + (hi - lo) * k / steps)
        best = min(best, abs(par.r - par.h + par.a * math.cos(phi)))
    if best > par.b:
        raise reader.fail("b", f"the parallel robot cannot assemble: rods of length b = {par.b} m "
                               f"cannot reach the platform (the rod sphere centres are at least "
                               f"{best:.4g} m from the axis for phi within the limits)")
    betas = [math.radians(x) for x in par.beta]
    for i in range(3):
        for j in range(i + 1, 3):
            if abs(math.sin((betas[i] - betas[j]) / 2)) < 1e-6:
                raise reader.fail("beta", f"legs {i + 1} and {j + 1} sit at the same angle")


def load_robot(path: str | Path | None = None, *, text: str | None = None,
               prefix: str | None = None) -> Robot:
    """Load and validate a robot file; no argument gives the embedded default (the paper's).

    Raises RobotFileError (a ValueError) with a message naming the file and the key.
    """
    if path is not None and text is None:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise RobotFileError(f"robot file {path}: cannot read it ({error.strerror})") from None
        source = re.sub(r"[^A-Za-z0-9_.-]", "_", path.name)
    elif text is None:
        text = default_robot_text()
        source = "<default>"
    else:
        source = "<text>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise RobotFileError(f"robot file {source}: not valid TOML: {error}") from None
    top = _Reader(source, data, "")
    top.unknown({"robot", "parallel", "serial", "codegen"})

    rob = top.sub("robot")
    rob.unknown({"name", "gravity", "description"})
    name = rob.get("name")
    if not isinstance(name, str) or not IDENTIFIER.match(name):
        raise rob.fail("name", "must be an identifier (letters, digits, _; at most 32 "
                               f"characters, starting with a letter), got {name!r}")
    gravity = rob.vector("gravity", 3)

    pr = top.sub("parallel")
    pr.unknown({"a", "b", "r", "h", "beta", "mode", "phi_limits", "m_p", "m_a", "m_b"})
    mode = pr.get("mode", 1, required=False)
    if mode not in (1, -1) or isinstance(mode, bool):
        raise pr.fail("mode", f"must be 1 (larger Z_p) or -1, got {mode!r}")
    phi_limits_raw = pr.get("phi_limits", [[-60.0, 150.0]] * 3, required=False)
    if not isinstance(phi_limits_raw, list) or len(phi_limits_raw) != 3:
        raise pr.fail("phi_limits", f"must be three [lo, hi] pairs, got {phi_limits_raw!r}")
    par = ParallelGeometry(
        a=pr.number("a", positive=True), b=pr.number("b", positive=True),
        r=pr.number("r", positive=True), h=pr.number("h", positive=True),
        beta=pr.vector("beta", 3, default=[0.0, 120.0, 240.0]), mode=int(mode),
        phi_limits=tuple(_limits(pr, f"phi_limits[{i}]", v, None) for i, v in enumerate(phi_limits_raw)),
        m_p=pr.number("m_p", positive=True, default=3.0),
        m_a=pr.number("m_a", positive=True, default=0.8),
        m_b=pr.number("m_b", positive=True, default=0.25),
    )
    _check_assembly(pr, par)

    sr = top.sub("serial")
    sr.unknown({"L0", "L1", "L2", "L3", "link"})
    links_raw = sr.get("link", None, required=False)
    links = []
    if links_raw is None:
        links_raw = [{} for _ in range(5)]
    if not isinstance(links_raw, list) or len(links_raw) != 5:
        raise sr.fail("link", f"must be five [[serial.link]] tables, got "
                              f"{len(links_raw) if isinstance(links_raw, list) else links_raw!r}")
    for index, raw in enumerate(links_raw):
        if not isinstance(raw, dict):
            raise sr.fail(f"link[{index}]", "must be a table")
        lr = _Reader(source, raw, f"serial.link #{index + 1}")
        lr.unknown({"mass", "com", "inertia", "limits", "description"})
        inertia = lr.vector("inertia", 6, default=[1e-3, 1e-3, 1e-3, 0.0, 0.0, 0.0])
        _check_inertia(lr, "inertia", inertia)
        links.append(SerialLink(
            mass=lr.number("mass", positive=True, default=1.0),
            com=lr.vector("com", 3, default=[0.0, 0.0, 0.0]),
            inertia=inertia,
            limits=_limits(lr, "limits", raw.get("limits"), [-180.0, 180.0]),
        ))
    serial = SerialGeometry(L0=sr.number("L0", nonnegative=True), L1=sr.number("L1", positive=True),
                            L2=sr.number("L2", positive=True), L3=sr.number("L3", positive=True),
                            links=tuple(links))

    cg = top.sub("codegen", required=False)
    cg.unknown({"prefix"})
    chosen = prefix if prefix is not None else cg.get("prefix", "h8_", required=False)
    if not isinstance(chosen, str) or not PREFIX.match(chosen):
        raise cg.fail("prefix", "must be lower-case letters and digits ending in '_' "
                                f"(at most 16 characters, e.g. 'h8_'), got {chosen!r}")
    return Robot(name=name, gravity=gravity, parallel=par, serial=serial, prefix=chosen,
                 source=source, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())

"""The robot-file schema: one declarative table of every key, its type, unit, range, default and
meaning. It drives the validation in :mod:`hybrid8.robot` and the reference table of the README
(:func:`schema_markdown`; a test checks that the README holds exactly that table).

A table in code rather than a validation library: the checks that matter here are physical
(ranges in SI units, inertia tensors, whether the parallel robot can assemble) and must name the
key in one line; a generic library's messages would have to be rewritten anyway, and the table
is short. Cross-key checks live in :mod:`hybrid8.robot` after the per-key ones.

>>> [key.name for key in SCHEMA if key.table == "serial"]
['L0', 'L1', 'L2', 'L3']
>>> key_of("parallel", "mode").default
1
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Key", "SCHEMA", "TABLES", "REQUIRED", "key_of", "schema_markdown", "SMALLEST",
           "SMALLEST_PHYSICAL"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Marks a key without a default: leaving it out is an error naming it.
REQUIRED = _Required()

#: Bounds shared by several keys. Lengths from 1 mm to 100 m and masses from 1 mg to 100 t keep
#: every folded constant of the generated code (products such as m L^2 and g m L) finite in
#: single precision. A number that may be 0 must otherwise have a magnitude of at least the
#: key's ``smallest``: 1e-30 for most (below, it would be subnormal in float itself), 1e-9 for
#: offsets (a centre of mass, L0: 1 nm), gravity components (1e-10 g) and leg angles (1e-9 deg),
#: which the derivations multiply with each other and with masses and lengths (m c_x c_y,
#: g m c, sin beta_i sin beta_j a b: at least 1e-24 so, while gravity 1e-30 with a 1 mg link
#: 1 mm away folded to 1e-39, subnormal in float). The generator
#: checks every folded constant anyway (hybrid8.generator.emit.check_float_range) and refuses a
#: file, naming its keys, rather than print one outside float's normal range.
LENGTH = (1e-3, 100.0)
MASS = (1e-6, 1e5)
ANGLE = (-360.0, 360.0)
INERTIA = (-1e6, 1e6)
OFFSET = (-100.0, 100.0)
GRAVITY = (-1000.0, 1000.0)
#: The smallest non-zero magnitude of a number by default, and of an offset or gravity component.
SMALLEST = 1e-30
SMALLEST_PHYSICAL = 1e-9


@dataclass(frozen=True)
class Key:
    """One key of the robot file.

    table: the TOML table (``serial.link`` for each of the five ``[[serial.link]]`` tables);
    kind: ``number``, ``vector`` (``length`` numbers), ``limits`` ([lo, hi], lo < hi),
    ``limits3`` (three such pairs), ``mode`` (1 or -1), ``identifier``, ``prefix``, ``text``;
    bounds: inclusive (lo, hi) for every number of the value, or None;
    default: the value when the key is absent, or REQUIRED;
    smallest: the smallest magnitude of a non-zero number (where the bounds allow 0)."""
    table: str
    name: str
    kind: str
    unit: str
    meaning: str
    bounds: tuple[float, float] | None = None
    length: int = 1
    default: object = REQUIRED
    smallest: float = SMALLEST

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


SCHEMA: tuple[Key, ...] = (
    Key("robot", "name", "identifier", "", "identifier (a letter, then letters, digits, `_`; at "
        "most 32), appears in banners"),
    Key("robot", "gravity", "vector", "m/s²", "gravity, ground frame", GRAVITY, 3,
        smallest=SMALLEST_PHYSICAL),
    Key("robot", "description", "text", "", "free text", default=""),
    Key("parallel", "a", "number", "m", "input link length", LENGTH),
    Key("parallel", "b", "number", "m", "parallelogram rod length", LENGTH),
    Key("parallel", "r", "number", "m", "base radius (base centre to input joint)", LENGTH),
    Key("parallel", "h", "number", "m", "platform radius (platform centre to rod joint)", LENGTH),
    Key("parallel", "beta", "vector", "deg", "leg angles on the base", ANGLE, 3,
        default=(0.0, 120.0, 240.0), smallest=SMALLEST_PHYSICAL),
    Key("parallel", "mode", "mode", "", "assembly mode: 1 = larger platform height Z_p, "
        "-1 = smaller", default=1),
    Key("parallel", "phi_limits", "limits3", "deg", "actuator travel per leg, [lo, hi] each "
        "(default chosen: both leg branches of the paper's example, 65–124°, fit)", ANGLE,
        default=((-60.0, 150.0),) * 3),
    Key("parallel", "m_p", "number", "kg", "platform mass (the paper's lumped model)", MASS),
    Key("parallel", "m_a", "number", "kg", "one input link, a uniform rod", MASS),
    Key("parallel", "m_b", "number", "kg", "one parallelogram rod, split to its ends", MASS),
    Key("serial", "L0", "number", "m", "platform centre to arm base, along z", (0.0, 100.0),
        smallest=SMALLEST_PHYSICAL),
    Key("serial", "L1", "number", "m", "upper arm", LENGTH),
    Key("serial", "L2", "number", "m", "forearm", LENGTH),
    Key("serial", "L3", "number", "m", "wrist centre to tool point", LENGTH),
    Key("serial.link", "mass", "number", "kg", "link mass", MASS),
    Key("serial.link", "com", "vector", "m", "centre of mass in DH frame i", OFFSET, 3,
        smallest=SMALLEST_PHYSICAL),
    Key("serial.link", "inertia", "vector", "kg m²", "`[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` about the "
        "centre of mass, frame i axes; the tensor's entries (I[0][1] = Ixy); positive definite, "
        "triangle inequality", INERTIA, 6),
    Key("serial.link", "limits", "limits", "deg", "joint travel [lo, hi]", ANGLE),
    Key("serial.link", "description", "text", "", "free text", default=""),
    Key("codegen", "prefix", "prefix", "", "C symbol prefix: lower-case letters and digits "
        "ending in `_`, at most 16", default="h8_"),
)

#: The tables in file order; ``serial.link`` is an array of exactly five tables.
TABLES = ("robot", "parallel", "serial", "serial.link", "codegen")
#: Tables that may be left out entirely (every key in them has a default).
OPTIONAL_TABLES = ("codegen",)


def key_of(table: str, name: str) -> Key:
    """The schema entry of ``[table] name``."""
    for key in SCHEMA:
        if key.table == table and key.name == name:
            return key
    raise KeyError(f"[{table}] {name}")


def _default_text(key: Key) -> str:
    if key.required:
        return "required"
    value = key.default
    if key.kind == "limits3":
        return f"`{list(value[0])}` each"
    if isinstance(value, tuple):
        return f"`{list(value)}`"
    return f"`{value!r}`" if value != "" else "`\"\"`"


def _bounds_text(key: Key) -> str:
    if key.bounds is None:
        return ""
    lo, hi = key.bounds
    if lo <= 0 <= hi:                    # 0 allowed: other numbers from ``smallest`` on
        return f"{lo:g} … {hi:g}, 0 or ≥ {key.smallest:g} in magnitude"
    return f"{lo:g} … {hi:g}"


def schema_markdown() -> str:
    """The robot-file reference table (Markdown), as the README shows it."""
    rows = ["| table | key | type | unit | range | default | meaning |",
            "|---|---|---|---|---|---|---|"]
    kinds = {"number": "number", "vector": "list of {n} numbers", "limits": "[lo, hi]",
             "limits3": "3 × [lo, hi]", "mode": "1 or -1", "identifier": "string",
             "prefix": "string", "text": "string"}
    for key in SCHEMA:
        table = "`[[serial.link]]` ×5" if key.table == "serial.link" else f"`[{key.table}]`"
        rows.append(f"| {table} | `{key.name}` | {kinds[key.kind].format(n=key.length)} | "
                    f"{key.unit} | {_bounds_text(key)} | {_default_text(key)} | {key.meaning} |")
    return "\n".join(rows) + "\n"

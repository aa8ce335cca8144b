"""A design sweep over robot files: ``hybrid8 sweep SPEC.toml -o RESULTS.parquet`` and its
library function :func:`sweep` (docs/sweep.md).

A sweep spec (TOML, every key checked, unknown keys refused with one line naming them) takes a
base robot file, the keys to vary and the objectives to compute::

    [sweep]
    robot = "mine.toml"            # optional; default the embedded paper robot
    samples = 40                   # optional: a seeded Latin hypercube over the ranges
    seed = 0                       # optional, with samples
    [[vary]]
    key = "serial.L1"              # a robot-file key by its dotted path, list entries by index
    range = [0.28, 0.34]           # with count = n on a grid; or values = [...]
    count = 3
    [objectives]
    workspace = true               # platform_m3, arm_m3, hybrid_m3, singular_fraction
    resolution = 0.05              # m, the workspace lattice (default 0.05)
    energy = "scenario.toml"       # hybrid_J, serial_J, saving_percent (energy study totals)

Without ``samples`` the sweep is the full grid of every ``[[vary]]``. Each geometry is the base
robot file with the varied keys set, written out as TOML (``robot_toml`` column) and evaluated on
a Dask worker through the library API (``hybrid8.workspace``, ``hybrid8.energy``), its NumPy
modules from ``Model``'s disk cache (derived once per robot file, never twice). The base robot
itself is evaluated too (``base`` = true), as the reference of the Pareto plot.

RESULTS is a Parquet dataset: a folder holding one file per geometry, written (atomically) as
soon as that geometry is done, so that a killed run loses only the geometries in flight;
``resume=True`` skips every geometry whose row has status "ok". ``_hybrid8_sweep.json`` in the
folder records what the rows depend on (base robot, varied keys, objectives) and a resumed
sweep must match it. Read it with :func:`read_results` (or ``pyarrow.parquet.read_table``).
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SweepError", "SweepSpec", "Vary", "SweepResult", "OBJECTIVES", "load_spec",
           "geometries", "robot_text", "evaluate_geometry", "sweep", "read_results",
           "pareto_front", "objective_columns", "MARKER", "MAX_GEOMETRIES"]

MARKER = "_hybrid8_sweep.json"
"""The file in RESULTS that records what its rows depend on (Parquet readers skip names that
start with "_" or ".")."""
MAX_GEOMETRIES = 100_000
"""The most geometries one sweep may have (grid product or samples)."""
SPEC_KEYS = {"sweep": {"robot", "samples", "seed"},
             "vary": {"key", "values", "range", "count"},
             "objectives": {"workspace", "resolution", "singular_threshold", "energy"}}


class SweepError(ValueError):
    """A sweep that cannot run (a bad spec, results folder, worker count or scheduler); one line
    naming the file and key or the argument."""


# --- objectives -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Objective:
    """One objective: its result columns (name -> +1 larger is better, -1 smaller is better),
    ``evaluate(settings, robot, robot_file) -> {column: float}`` run on a worker (robot: the
    validated Robot, robot_file: its file there) and the generated modules it needs
    (``("kinematics",)`` is derived in a quarter of the time of both)."""
    name: str
    columns: dict
    evaluate: object
    needs: tuple = ("kinematics", "dynamics")


def _workspace(settings, robot, robot_file) -> dict:
    from .api import workspace
    result = workspace(robot, settings["resolution_m"], settings["singular_threshold"])
    return {name: float(getattr(result, name)) for name in OBJECTIVES["workspace"].columns}


def _energy(settings, robot, robot_file) -> dict:
    from .api import energy
    result = energy(settings["energy"], robot=robot_file, sensitivity=False)
    return {"hybrid_J": float(result.total["hybrid_J"]),
            "serial_J": float(result.total["serial_J"]),
            "saving_percent": float(result.saving)}


#: name -> Objective; a new one needs its columns and an evaluate function (docs/sweep.md)
OBJECTIVES = {
    "workspace": Objective("workspace", {"platform_m3": 1, "arm_m3": 1, "hybrid_m3": 1,
                                         "singular_fraction": -1}, _workspace, ("kinematics",)),
    "energy": Objective("energy", {"hybrid_J": -1, "serial_J": -1, "saving_percent": 1}, _energy),
}


# --- the spec ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Vary:
    """One varied key: its dotted path and its values (a tuple; a grid's from ``values`` or
    ``count`` points of ``range``), or only ``range`` (lo, hi) under a Latin hypercube."""
    key: str
    values: tuple | None
    range: tuple | None


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep spec. base_text: the base robot file's text (robot_file None: the
    embedded robot); vary: the varied keys; samples, seed: the Latin hypercube (samples None:
    the grid); objectives: the chosen names of :data:`OBJECTIVES`; resolution_m (m),
    singular_threshold (1): the workspace's; energy: the scenario file (absolute) or None;
    file: the spec file itself."""
    source: str
    robot_file: Path | None
    base_text: str
    vary: tuple
    samples: int | None
    seed: int
    objectives: tuple
    resolution_m: float
    singular_threshold: float
    energy: Path | None
    file: Path | None = None

    @property
    def keys(self) -> tuple:
        return tuple(v.key for v in self.vary)

    def settings(self) -> dict:
        """What a worker needs besides the robot text (plain, picklable)."""
        return {"objectives": self.objectives, "resolution_m": self.resolution_m,
                "singular_threshold": self.singular_threshold,
                "energy": None if self.energy is None else str(self.energy)}

    def fingerprint(self) -> dict:
        """What every row depends on besides its own keys' values (recorded in RESULTS)."""
        scenario = None
        if self.energy is not None:
            scenario = hashlib.sha256(self.energy.read_bytes()).hexdigest()
        return {"base_robot_sha256": hashlib.sha256(self.base_text.encode()).hexdigest(),
                "keys": list(self.keys), "objectives": list(self.objectives),
                "resolution_m": self.resolution_m if "workspace" in self.objectives else None,
                "singular_threshold": (self.singular_threshold if "workspace" in self.objectives
                                       else None),
                "energy_scenario_sha256": scenario}


def _fail(source, where, key, message) -> SweepError:
    return SweepError(f"sweep spec {source}: [{where}] {key}: {message}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _key_target(source, where, base: dict, key):
    """Check a dotted robot-file key against the schema and the base file; returns (container,
    index) of the value it names."""
    from ..robot_schema import SCHEMA
    if not isinstance(key, str) or not key:
        raise _fail(source, where, "key", f"must be a dotted robot-file key such as "
                    f"\"serial.L1\", got {key!r}")
    parts = key.split(".")
    if parts[0] == "serial" and len(parts) > 1 and parts[1] == "link":
        if len(parts) < 4 or not parts[2].isdigit() or int(parts[2]) > 4:
            raise _fail(source, where, "key", f"{key!r}: a link key is serial.link.I.NAME with "
                        "I = 0..4 (link 1 is 0)")
        table, name, container = "serial.link", parts[3], base["serial"]["link"][int(parts[2])]
        rest = parts[4:]
    elif len(parts) >= 2 and parts[0] in ("robot", "parallel", "serial", "codegen"):
        table, name, container, rest = parts[0], parts[1], base.setdefault(parts[0], {}), parts[2:]
    else:
        raise _fail(source, where, "key", f"{key!r} is not a robot-file key (TABLE.KEY, e.g. "
                    "serial.L1, parallel.phi_limits.0.1, serial.link.2.mass)")
    schema = {k.name: k for k in SCHEMA if k.table == table}
    if name not in schema:
        raise _fail(source, where, "key", f"{key!r}: [{table}] has no key {name!r} (its keys: "
                    f"{', '.join(schema)})")
    if schema[name].kind in ("identifier", "prefix", "text"):
        raise _fail(source, where, "key", f"{key!r} is text, not a geometry; vary numbers")
    index = name
    for depth, part in enumerate(rest):
        if index not in container and not isinstance(container, list):
            raise _fail(source, where, "key", f"{key!r}: the base robot file has no {name}")
        container = container[index]
        if not isinstance(container, list) or not part.isdigit() or int(part) >= len(container):
            where_in = ".".join(parts[:len(parts) - len(rest) + depth])
            raise _fail(source, where, "key", f"{key!r}: {where_in} has no entry {part!r}")
        index = int(part)
    value = container.get(index) if isinstance(container, dict) else container[index]
    if isinstance(value, list):
        raise _fail(source, where, "key", f"{key!r} is a list; vary its entries by index "
                    f"({key}.0, ...)")
    return container, index


def _vary(source, where, raw, base, lhs) -> Vary:
    if not isinstance(raw, dict):
        raise SweepError(f"sweep spec {source}: [{where}]: must be a table [[vary]]")
    unknown = sorted(set(raw) - SPEC_KEYS["vary"])
    if unknown:
        raise _fail(source, where, unknown[0], "unknown key (allowed: key, values, range, count)")
    if "key" not in raw:
        raise _fail(source, where, "key", "missing: the robot-file key to vary")
    key = raw["key"]
    _key_target(source, where, copy.deepcopy(base), key)
    if ("values" in raw) == ("range" in raw):
        raise _fail(source, where, "values", "give either values = [...] or range = [lo, hi]")
    if "values" in raw:
        if lhs:
            raise _fail(source, where, "values", "a Latin hypercube ([sweep] samples) samples "
                        "ranges; give range = [lo, hi]")
        if "count" in raw:
            raise _fail(source, where, "count", "only with range")
        values = raw["values"]
        if not isinstance(values, list) or not values or not all(_is_number(v) for v in values):
            raise _fail(source, where, "values", f"must be a non-empty list of numbers, got {values!r}")
        if not all(math.isfinite(v) for v in values):
            raise _fail(source, where, "values", "must be finite numbers")
        if len(set(values)) != len(values):
            raise _fail(source, where, "values", "holds a value twice")
        return Vary(key, tuple(values), None)
    span = raw["range"]
    if (not isinstance(span, list) or len(span) != 2 or not all(_is_number(v) for v in span)
            or not all(math.isfinite(v) for v in span) or not span[0] < span[1]):
        raise _fail(source, where, "range", f"must be [lo, hi], finite numbers with lo < hi, got {span!r}")
    span = (float(span[0]), float(span[1]))
    if lhs:
        if "count" in raw:
            raise _fail(source, where, "count", "not with [sweep] samples (the Latin hypercube "
                        "draws samples points)")
        return Vary(key, None, span)
    count = raw.get("count")
    if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_GEOMETRIES:
        raise _fail(source, where, "count", f"must be an integer in [1, {MAX_GEOMETRIES}] with "
                    f"range, got {count!r}")
    return Vary(key, tuple(float(v) for v in np.linspace(span[0], span[1], count)), span)


def load_spec(path) -> SweepSpec:
    """Read and check a sweep spec TOML file; SweepError (one line naming the key) otherwise.
    Relative paths in it are relative to the spec file's folder."""
    from ..robot import RobotFileError, default_robot_text, load_robot
    from .workspace import (DEFAULT_RESOLUTION_M, DEFAULT_SINGULAR_THRESHOLD, WorkspaceError,
                            check_resolution, check_threshold)
    path = Path(path)
    if str(path) in ("", "."):
        raise SweepError("sweep spec: the path is empty")
    source = path.name
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except OSError as error:
        raise SweepError(f"sweep spec {path}: cannot read it ({error.strerror or error})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise SweepError(f"sweep spec {path}: not valid TOML ({' '.join(str(error).split())})") from None
    for name in raw:
        if name not in SPEC_KEYS:
            raise SweepError(f"sweep spec {source}: [{name}]: unknown table (allowed: sweep, "
                             "vary, objectives)")
    head = raw.get("sweep", {})
    if not isinstance(head, dict):
        raise SweepError(f"sweep spec {source}: [sweep]: must be a table")
    for name in head:
        if name not in SPEC_KEYS["sweep"]:
            raise _fail(source, "sweep", name, "unknown key (allowed: robot, samples, seed)")
    robot_file = None
    if head.get("robot", "") != "":
        if not isinstance(head["robot"], str):
            raise _fail(source, "sweep", "robot", f"must be a path (text), got {head['robot']!r}")
        robot_file = (path.parent / head["robot"]).resolve()
        try:
            load_robot(robot_file)
            base_text = robot_file.read_bytes().decode("utf-8-sig")
        except (RobotFileError, OSError, UnicodeDecodeError) as error:
            raise _fail(source, "sweep", "robot", " ".join(str(error).split())) from None
    else:
        base_text = default_robot_text()
    samples = head.get("samples")
    if samples is not None and (not isinstance(samples, int) or isinstance(samples, bool)
                                or not 1 <= samples <= MAX_GEOMETRIES):
        raise _fail(source, "sweep", "samples", f"must be an integer in [1, {MAX_GEOMETRIES}], "
                    f"got {samples!r}")
    seed = head.get("seed", 0)
    if "seed" in head and samples is None:
        raise _fail(source, "sweep", "seed", "only with samples (the Latin hypercube)")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _fail(source, "sweep", "seed", f"must be a non-negative integer, got {seed!r}")

    base = tomllib.loads(base_text)
    vary_raw = raw.get("vary")
    if not isinstance(vary_raw, list) or not vary_raw:
        raise SweepError(f"sweep spec {source}: [[vary]]: missing: at least one key to vary")
    vary = tuple(_vary(source, f"vary #{i}", item, base, samples is not None)
                 for i, item in enumerate(vary_raw, 1))
    keys = [v.key for v in vary]
    for i, key in enumerate(keys):
        if key in keys[:i]:
            raise _fail(source, f"vary #{i + 1}", "key", f"{key!r} is varied twice")
    size = samples if samples is not None else math.prod(len(v.values) for v in vary)
    if size > MAX_GEOMETRIES:
        raise SweepError(f"sweep spec {source}: [[vary]]: the grid has {size} geometries, more "
                         f"than {MAX_GEOMETRIES}; use fewer values or [sweep] samples")

    chosen = raw.get("objectives")
    if not isinstance(chosen, dict):
        raise SweepError(f"sweep spec {source}: [objectives]: missing: workspace = true and/or "
                         "energy = \"scenario.toml\"")
    for name in chosen:
        if name not in SPEC_KEYS["objectives"]:
            raise _fail(source, "objectives", name, "unknown key (allowed: workspace, resolution, "
                        "singular_threshold, energy)")
    if not isinstance(chosen.get("workspace", False), bool):
        raise _fail(source, "objectives", "workspace", f"must be true or false, got "
                    f"{chosen['workspace']!r}")
    objectives = []
    if chosen.get("workspace", False):
        objectives.append("workspace")
    elif "resolution" in chosen or "singular_threshold" in chosen:
        name = "resolution" if "resolution" in chosen else "singular_threshold"
        raise _fail(source, "objectives", name, "only with workspace = true")
    try:
        resolution = check_resolution(chosen.get("resolution", DEFAULT_RESOLUTION_M))
        threshold = check_threshold(chosen.get("singular_threshold", DEFAULT_SINGULAR_THRESHOLD))
    except WorkspaceError as error:
        option, _, message = str(error).partition(": ")
        name = "resolution" if option == "--resolution" else "singular_threshold"
        raise _fail(source, "objectives", name, message) from None
    if isinstance(chosen.get("resolution"), bool) or isinstance(chosen.get("singular_threshold"), bool):
        raise _fail(source, "objectives", "resolution", "must be a number")
    energy = None
    if "energy" in chosen:
        from .energy_scenario import ScenarioError, load_scenario
        if not isinstance(chosen["energy"], str) or not chosen["energy"]:
            raise _fail(source, "objectives", "energy", f"must be a scenario file path, got "
                        f"{chosen['energy']!r}")
        energy = (path.parent / chosen["energy"]).resolve()
        try:
            load_scenario(energy)
        except ScenarioError as error:
            raise _fail(source, "objectives", "energy", " ".join(str(error).split())) from None
        objectives.append("energy")
    if not objectives:
        raise SweepError(f"sweep spec {source}: [objectives]: none chosen (workspace = true "
                         "and/or energy = \"scenario.toml\")")
    return SweepSpec(source=source, robot_file=robot_file, base_text=base_text, vary=vary,
                     samples=samples, seed=seed, objectives=tuple(objectives),
                     resolution_m=resolution, singular_threshold=threshold, energy=energy,
                     file=path.resolve())


# --- geometries -------------------------------------------------------------------------------

def geometries(spec: SweepSpec) -> list:
    """The sweep's geometries: a list of {key: value}. The grid in row-major order of the
    ``[[vary]]`` tables, or ``samples`` points of a Latin hypercube over the ranges (seeded:
    each range cut into ``samples`` equal strata, one point uniformly in each, the strata
    permuted independently per key; SciPy's qmc is not a dependency, and this is 3 lines)."""
    if spec.samples is None:
        return [dict(zip(spec.keys, combo)) for combo in
                itertools.product(*(v.values for v in spec.vary))]
    n, rng = spec.samples, np.random.default_rng(spec.seed)
    unit = (np.stack([rng.permutation(n) for _ in spec.vary], axis=1)
            + rng.random((n, len(spec.vary)))) / n            # (n, keys) in [0, 1)
    lo, hi = np.array([v.range for v in spec.vary]).T
    points = lo + unit * (hi - lo)
    return [dict(zip(spec.keys, (float(x) for x in row))) for row in points]


def robot_text(spec: SweepSpec, geometry: dict) -> str:
    """The robot file (TOML text) of one geometry: the base file's values with the varied
    keys set (comments are not kept; the text is deterministic, so its SHA-256 names it)."""
    import tomli_w
    data = tomllib.loads(spec.base_text)
    for key, value in geometry.items():
        container, index = _key_target(spec.source, "vary", data, key)
        container[index] = value
    return tomli_w.dumps(data)


def _base_values(spec: SweepSpec) -> dict:
    data = tomllib.loads(spec.base_text)
    out = {}
    for key in spec.keys:
        container, index = _key_target(spec.source, "vary", data, key)
        out[key] = container.get(index) if isinstance(container, dict) else container[index]
    return out


# --- one geometry, on a worker ----------------------------------------------------------------

def objective_columns(objectives) -> dict:
    """column -> sense (+1 larger is better, -1 smaller) of the chosen objectives, in order."""
    return {c: s for name in objectives for c, s in OBJECTIVES[name].columns.items()}


def evaluate_geometry(text: str, settings: dict) -> dict:
    """Evaluate one robot file (``text``) on the chosen objectives: a dict of the objective
    columns (None when refused), ``status`` ("ok" or the one-line reason), ``seconds`` and
    ``model_origin`` (where its NumPy modules came from: "built" when derived here, "disk
    cache", "embedded"). Runs on a Dask worker; never raises for a bad geometry. The modules
    are loaded (or derived, once, into ``Model``'s disk cache) before any objective, only the
    kinds the objectives need, so that no objective derives them again."""
    from ..robot import load_robot
    from .model import KINDS, numpy_modules
    start = time.perf_counter()
    row = dict.fromkeys(objective_columns(settings["objectives"]))
    row["model_origin"] = None
    needs = {kind for name in settings["objectives"] for kind in OBJECTIVES[name].needs}
    try:
        robot = load_robot(text=text)
        row["model_origin"] = numpy_modules(robot, note=lambda message: None,
                                            kinds=tuple(k for k in KINDS if k in needs))[1]
        with tempfile.TemporaryDirectory(prefix="hybrid8-sweep-") as folder:
            robot_file = Path(folder) / "robot.toml"
            robot_file.write_text(text, encoding="utf-8")
            for name in settings["objectives"]:
                row.update(OBJECTIVES[name].evaluate(settings, robot, robot_file))
        row["status"] = "ok"
    except ValueError as error:                       # every refusal of hybrid8 is one
        row.update(dict.fromkeys(objective_columns(settings["objectives"])))
        row["status"] = " ".join(str(error).replace("robot file <text>: ", "").split())
    except Exception as error:                        # noqa: BLE001 - one geometry, not the sweep
        row.update(dict.fromkeys(objective_columns(settings["objectives"])))
        row["status"] = f"internal error ({type(error).__name__}: {' '.join(str(error).split())})"
    row["seconds"] = time.perf_counter() - start
    return row


# --- the results dataset ----------------------------------------------------------------------

def _schema(spec: SweepSpec):
    import pyarrow as pa
    columns, base = [], _base_values(spec)
    for v in spec.vary:
        integer = (v.values is not None and all(isinstance(x, int) for x in v.values)
                   and isinstance(base[v.key], (int, type(None))))
        columns.append(pa.field(v.key, pa.int64() if integer else pa.float64()))
    columns += [pa.field(c, pa.float64()) for c in objective_columns(spec.objectives)]
    columns += [pa.field("base", pa.bool_()), pa.field("sha256", pa.string()),
                pa.field("status", pa.string()), pa.field("seconds", pa.float64()),
                pa.field("model_origin", pa.string()), pa.field("robot_toml", pa.string())]
    return pa.schema(columns, metadata={"hybrid8_sweep": json.dumps(spec.fingerprint())})


def _write_row(folder: Path, schema, row: dict) -> Path:
    """One row as ``part-<sha256 prefix>.parquet`` (a temporary, then renamed)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.Table.from_pylist([row], schema=schema)
    target = folder / f"part-{row['sha256'][:24]}.parquet"
    descriptor, temporary = tempfile.mkstemp(prefix=".part-", suffix=".tmp", dir=folder)
    os.close(descriptor)
    try:
        pq.write_table(table, temporary)
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return target


def read_results(path):
    """RESULTS as a ``pyarrow.Table``, sorted by the varied keys (base row first)."""
    import pyarrow.parquet as pq
    folder = Path(path)
    try:
        table = pq.read_table(folder)
    except (OSError, ValueError) as error:
        raise SweepError(f"results {folder}: cannot read it ({' '.join(str(error).split())})") from None
    keys = [name for name in table.column_names if "." in name]
    return table.sort_by([("base", "descending")] + [(k, "ascending") for k in keys])


def _inside(path: Path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
        return True
    except ValueError:
        return False


def _prepare(folder: Path, spec: SweepSpec, resume: bool) -> set:
    """Check and create RESULTS; returns the SHA-256 of the rows already there with status ok."""
    text = os.fspath(folder)
    if text == "" or "\0" in text:
        raise SweepError("results: the path is empty or holds a NUL character")
    inputs = {"sweep spec": spec.file, "base robot": spec.robot_file, "energy scenario": spec.energy}
    for label, source in inputs.items():
        if source is not None and _inside(Path(source), folder):
            raise SweepError(f"results {folder}: the {label} file {source} lies inside it; choose "
                             "another folder")
    fingerprint = spec.fingerprint()
    if folder.exists() or folder.is_symlink():
        if not folder.is_dir():
            raise SweepError(f"results {folder}: not a folder (the results are a Parquet dataset, "
                             "one file per geometry); give a new folder name")
        marker = folder / MARKER
        rows = any(folder.glob("part-*.parquet"))
        if not marker.is_file():
            if any(folder.iterdir()):
                raise SweepError(f"results {folder}: holds files that hybrid8 sweep did not write; "
                                 "give a new or empty folder")
        elif not rows:                                # a run that wrote no row: started anew
            marker.unlink()
        elif not resume:
            raise SweepError(f"results {folder}: holds an earlier sweep's results; continue it "
                             "with --resume, or give another folder")
        else:
            try:
                recorded = json.loads(marker.read_text(encoding="utf-8"))
            except (OSError, ValueError) as error:
                raise SweepError(f"results {folder}: {MARKER} is unreadable ({error})") from None
            for name, value in fingerprint.items():
                if recorded.get(name) != value:
                    raise SweepError(f"results {folder}: --resume: its rows were computed with "
                                     f"another {name} ({recorded.get(name)!r}, this spec: "
                                     f"{value!r}); give another folder")
    else:
        parent = folder.parent if str(folder.parent) else Path(".")
        if not parent.is_dir():
            raise SweepError(f"results {folder}: the folder {parent} does not exist")
        folder.mkdir()
    for stale in folder.glob(".part-*.tmp"):          # a write interrupted by a kill
        stale.unlink(missing_ok=True)
    if not (folder / MARKER).is_file():
        temporary = folder / f".{MARKER}.tmp"
        temporary.write_text(json.dumps(fingerprint, indent=1) + "\n", encoding="utf-8")
        os.replace(temporary, folder / MARKER)
    if not any(folder.glob("part-*.parquet")):
        return set()
    done = read_results(folder)
    return {sha for sha, status in zip(done.column("sha256").to_pylist(),
                                       done.column("status").to_pylist()) if status == "ok"}


# --- the sweep --------------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepResult:
    """What one run of a sweep did: results (the RESULTS folder), geometries (rows of the
    sweep, the base robot included), computed (evaluated in this run), skipped (already ok in
    RESULTS), ok and refused (of those computed), seconds (wall clock of the evaluation),
    workers (Dask workers used; 0 when nothing was computed), scheduler ("local" or its
    address), per_minute (geometries computed per minute of wall clock, or None)."""
    results: str
    geometries: int
    computed: int
    skipped: int
    ok: int
    refused: int
    seconds: float
    workers: int
    scheduler: str
    per_minute: float | None = None
    statuses: dict = field(default_factory=dict, repr=False)

    def as_json(self) -> dict:
        return {k: getattr(self, k) for k in ("results", "geometries", "computed", "skipped",
                                              "ok", "refused", "seconds", "workers", "scheduler",
                                              "per_minute", "statuses")}


def check_workers(workers) -> int:
    """The local cluster's worker count (default: all cores) or SweepError naming --workers."""
    if workers is None:
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 1024:
        raise SweepError(f"--workers: must be an integer in [1, 1024], got {workers!r}")
    return workers


def _client(workers, scheduler):
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("sweep needs dask.distributed and pyarrow: pip install "
                         "'hybrid8[sweep]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, ValueError, TimeoutError) as error:
            raise SweepError(f"--scheduler {scheduler}: cannot connect "
                             f"({' '.join(str(error).split()) or type(error).__name__})") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def sweep(spec, results, *, workers: int | None = None, scheduler: str | None = None,
          resume: bool = False, progress=None, on_row=None) -> SweepResult:
    """Run the sweep ``spec`` (a spec file path or a :class:`SweepSpec`) into the Parquet
    dataset folder ``results``: on a local Dask cluster of ``workers`` processes (default all
    cores; one thread each) or on the ``dask.distributed`` scheduler at ``scheduler``
    ("tcp://host:port"; its workers need hybrid8 and the spec's scenario files at the same
    paths). ``resume``: continue RESULTS, skipping its rows with status ok. ``progress``: None
    or callable(message, transient=False); ``on_row``: None or callable(row dict), both called
    in this process after each row is written. Raises SweepError (one line)."""
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    say = progress or (lambda message, transient=False: None)
    folder = Path(results)
    if workers is not None and scheduler is not None:
        raise SweepError("--workers and --scheduler exclude each other (a scheduler's workers "
                         "are its own)")
    chosen = check_workers(workers) if scheduler is None else None
    try:
        import pyarrow  # noqa: F401
        import tomli_w  # noqa: F401
    except ImportError:
        raise SweepError("sweep needs dask.distributed, pyarrow and tomli-w: pip install "
                         "'hybrid8[sweep]'") from None
    base_values = _base_values(spec)
    rows = {}
    for geometry, is_base in [(base_values, True)] + [(g, False) for g in geometries(spec)]:
        text = spec.base_text if is_base else robot_text(spec, geometry)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        rows.setdefault(sha, dict(geometry, base=is_base, sha256=sha, robot_toml=text))
    done = _prepare(folder, spec, resume)
    todo = [row for sha, row in rows.items() if sha not in done]
    where = scheduler or "local"
    if not todo:
        say(f"sweep: all {len(rows)} geometries are already in {folder}; nothing to compute")
        return SweepResult(str(folder), len(rows), 0, len(rows), 0, 0, 0.0, 0, where)
    schema = _schema(spec)
    settings = spec.settings()
    client, cluster = _client(chosen, scheduler)
    statuses: dict = {}
    start = time.perf_counter()
    try:
        from distributed import as_completed
        count = len(client.scheduler_info(n_workers=-1)["workers"]) if scheduler else chosen
        say(f"sweep: {len(todo)} geometries to compute ({len(rows) - len(todo)} already in "
            f"{folder}) on {count} workers ({where})")
        futures = {client.submit(evaluate_geometry, row["robot_toml"], settings, pure=False):
                   row for row in todo}
        for finished, future in enumerate(as_completed(futures), 1):
            row = dict(futures[future])
            try:
                row.update(future.result())
            except Exception as error:                # noqa: BLE001 - the task, not the sweep
                row.update(dict.fromkeys(objective_columns(spec.objectives)), seconds=None,
                           model_origin=None, status=f"not evaluated ({type(error).__name__}: "
                           f"{' '.join(str(error).split())})")
            _write_row(folder, schema, row)
            statuses[row["status"]] = statuses.get(row["status"], 0) + 1
            if on_row is not None:
                on_row(row)
            say(f"sweep: {finished}/{len(todo)} done, {finished - statuses.get('ok', 0)} refused",
                transient=True)
    except BaseException:                             # an interrupt: the shutdown says nothing
        import logging
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    seconds = time.perf_counter() - start
    ok = statuses.get("ok", 0)
    return SweepResult(str(folder), len(rows), len(todo), len(rows) - len(todo), ok,
                       len(todo) - ok, seconds, count, where,
                       60.0 * len(todo) / seconds if seconds > 0 else None, statuses)


# --- the Pareto front -------------------------------------------------------------------------

def pareto_front(table, x: str, y: str) -> list:
    """Row indices of ``table`` (a pyarrow Table of RESULTS) on the Pareto front of columns
    x and y (each in its objective's sense: :data:`OBJECTIVES`), among rows with status ok,
    ordered by x. A row is on the front when no other row is at least as good in both and
    better in one."""
    senses = objective_columns(OBJECTIVES)
    for name in (x, y):
        if name not in table.column_names or name not in senses:
            raise SweepError(f"--pareto: {name!r} is not an objective column of these results "
                             f"(they have: {', '.join(c for c in table.column_names if c in senses)})")
    status = table.column("status").to_pylist()
    a = np.array([np.nan if v is None else v for v in table.column(x).to_pylist()], dtype=float)
    b = np.array([np.nan if v is None else v for v in table.column(y).to_pylist()], dtype=float)
    good = [i for i in range(len(status)) if status[i] == "ok" and np.isfinite(a[i])
            and np.isfinite(b[i])]
    sa, sb = senses[x] * a, senses[y] * b                 # larger is better for both
    order = sorted(good, key=lambda i: (-sa[i], -sb[i]))
    front, best = [], -math.inf
    for i in order:
        if sb[i] > best:
            front.append(i)
            best = sb[i]
    return sorted(front, key=lambda i: a[i])

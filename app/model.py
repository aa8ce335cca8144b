"""One robot file, one :class:`Model`: the validated robot with its generated kinematics and
dynamics modules and its joint limits (``hybrid8.model``).

The NumPy modules of a robot file other than the embedded one are derived once and cached on
disk, so that a second process gets them without SymPy: the cache entry is keyed by the robot
file's text (its SHA-256), the C prefix, the assembly-mode label and a fingerprint of the
generator (every derivation and generator source and the Python templates). An entry is built
in a temporary folder beside its final name and renamed into place when complete (a concurrent
or interrupted build never leaves a half-written entry); its ``manifest.json`` records the
SHA-256 of each module, checked before the module is executed, so a damaged entry is rebuilt
(one line on stderr) instead of being run. The cache folder is that of the compiled path
(``$HYBRID8_CACHE``, else ``$XDG_CACHE_HOME/hybrid8``, else ``~/.cache/hybrid8``), under
``numpy/``. A task that needs only the kinematics (the workspace map) derives those alone,
in about a quarter of the time, into ``numpy/kinematics/``; a later request for both modules
derives only the dynamics beside them (the kinematics source is the same text either way).

``hybrid8 generate --robot mine.toml`` stores the NumPy modules it writes in the same cache,
and ``model("mine.toml", generated="generated_mine")`` loads a generated folder directly (its
banners must name the same robot file).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import os
import re
import shutil
import sys
import tempfile
import types
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Model", "ModelError", "model", "numpy_modules", "store_numpy", "numpy_cache_folder",
           "generator_fingerprint", "BACKENDS"]

BACKENDS = ("numpy", "compiled")
KINDS = ("kinematics", "dynamics")
_BANNER = re.compile(r"robot file (\S+) \(sha256 ([0-9a-f]{16})\)")


class ModelError(ValueError):
    """A model that cannot be loaded (bad backend, a generated folder of another robot); the
    message is one line naming the argument."""


@dataclass(frozen=True)
class Model:
    """A robot and its generated code.

    robot: :class:`hybrid8.robot.Robot` (validated, frozen); kinematics, dynamics: modules with
    the functions of ``hybrid8.generated.kinematics`` / ``.dynamics`` (NumPy, or the compiled
    batch path); backend: "numpy" or "compiled"; origin: where the modules came from
    ("embedded", "disk cache", "built", "generated folder", "compiled"); file: the robot
    file's path, or None for the embedded robot."""
    robot: object
    kinematics: types.ModuleType
    dynamics: types.ModuleType
    backend: str
    origin: str
    file: Path | None = None

    @property
    def name(self) -> str:
        """The robot's name (``[robot] name`` of its file)."""
        return self.robot.name

    @property
    def sha256(self) -> str:
        """SHA-256 (64 hex digits) of the robot file's text."""
        return self.robot.sha256

    @property
    def limits_deg(self) -> np.ndarray:
        """(8, 2) joint limits of q = (phi1..3, theta1..5), degrees."""
        return np.array(self.robot.joint_limits_deg, dtype=float)

    @property
    def limits_rad(self) -> np.ndarray:
        """(8, 2) joint limits of q, radians."""
        return np.radians(self.limits_deg)


# --- the fingerprint and the cache folder -----------------------------------------------------

@lru_cache(maxsize=1)
def generator_fingerprint() -> str:
    """SHA-256 over every source that turns a robot file into NumPy: the derivations' and the
    generator's .py files and the Python templates (found without importing SymPy)."""
    import hybrid8
    derive = Path(hybrid8.__file__).resolve().parent
    generator = Path(list(importlib.util.find_spec("hybrid8.generator").submodule_search_locations)[0])
    templates = Path(str(resources.files("hybrid8.templates"))) / "python"
    digest = hashlib.sha256()
    for root, pattern in ((derive, "*.py"), (derive, "*.toml"), (generator, "*.py"),
                          (templates, "*.jinja")):
        for path in sorted(root.glob(pattern)):
            digest.update(f"{root.name}/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def numpy_cache_folder() -> Path:
    """The folder of the NumPy cache entries (``numpy/`` of the compiled path's cache folder)."""
    from .compiled import cache_folder
    return cache_folder() / "numpy"


def _entry(robot, kinds: tuple = KINDS) -> Path:
    """The entry folder of ``robot``: ``numpy/NAME-KEY`` (both modules), or
    ``numpy/kinematics/NAME-KEY`` for an entry of the kinematics alone."""
    key = hashlib.sha256("\0".join([robot.sha256, robot.prefix, str(robot.parallel.mode),
                                    generator_fingerprint()]).encode()).hexdigest()[:24]
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", robot.name)[:40] or "robot"
    folder = numpy_cache_folder() if tuple(kinds) == KINDS else numpy_cache_folder() / "kinematics"
    return folder / f"{name}-{key}"


def _is_embedded(robot) -> bool:
    from ..robot import load_robot
    default = load_robot()
    return robot.sha256 == default.sha256 and robot.parallel.mode == default.parallel.mode


# --- loading and storing modules ---------------------------------------------------------------

def _module(kind: str, path: Path, source: bytes) -> types.ModuleType:
    module = types.ModuleType(f"hybrid8.generated_for.{kind}")
    module.__file__ = str(path)
    exec(compile(source, str(path), "exec"), module.__dict__)
    return module


def _read_entry(folder: Path, kinds: tuple = KINDS):
    """The modules (``kinds``) of a complete, intact entry, or None (missing) or a reason
    (damaged)."""
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return None
    try:
        recorded = json.loads(manifest.read_text(encoding="utf-8"))["sha256"]
        sources = {kind: (folder / f"{kind}.py").read_bytes() for kind in kinds}
        for kind in kinds:
            if hashlib.sha256(sources[kind]).hexdigest() != recorded[kind]:
                return f"{kind}.py does not match its recorded SHA-256"
    except (OSError, ValueError, KeyError, TypeError) as error:
        return f"unreadable ({type(error).__name__})"
    return {kind: _module(kind, folder / f"{kind}.py", sources[kind]) for kind in kinds}


def store_numpy(robot, sources: dict) -> Path:
    """Store the NumPy module sources (``{"kinematics": text, "dynamics": text}``) of ``robot``
    in the cache, atomically (temporary folder, then rename); ``{"kinematics": text}`` alone
    makes a kinematics-only entry. Returns the entry's folder; an entry already there is left
    as it is."""
    kinds = tuple(kind for kind in KINDS if kind in sources)
    folder = _entry(robot, kinds)
    if isinstance(_read_entry(folder, kinds), dict):
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    temporary = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        digests = {}
        for kind in kinds:
            data = sources[kind].encode("utf-8") if isinstance(sources[kind], str) else sources[kind]
            (temporary / f"{kind}.py").write_bytes(data)
            digests[kind] = hashlib.sha256(data).hexdigest()
        (temporary / "manifest.json").write_text(json.dumps(
            {"robot": robot.name, "robot_sha256": robot.sha256, "mode": robot.parallel.mode,
             "generator": generator_fingerprint(), "sha256": digests}, indent=1) + "\n",
            encoding="utf-8")
        if folder.exists():                       # a damaged entry: replaced as a whole
            shutil.rmtree(folder, ignore_errors=True)
        try:
            os.rename(temporary, folder)
        except OSError:
            if not isinstance(_read_entry(folder, kinds), dict):   # not another process's entry
                raise
    finally:
        shutil.rmtree(temporary, ignore_errors=True)
    return folder


def _derive_sources(robot, kinds: tuple = KINDS, kinematics: str | None = None) -> dict:
    """The NumPy module sources (``kinds``) of ``robot``; ``kinematics``: its kinematics source
    already derived (a kinematics-only entry), so that only the dynamics are derived."""
    from ..generator.render import render_tree
    programs = {}
    if kinematics is None:
        from ..kinematics import kinematics_programs
        programs["kinematics"] = kinematics_programs(robot)
    if "dynamics" in kinds:
        from ..dynamics import dynamics_programs
        programs["dynamics"] = dynamics_programs(robot)
    tree = render_tree(robot, programs)
    sources = {kind: tree.files[f"python/{kind}.py"] for kind in programs}
    if kinematics is not None:
        sources["kinematics"] = kinematics
    return sources


def _kinematics_only_source(robot) -> str | None:
    """The kinematics source of ``robot``'s intact kinematics-only entry, or None."""
    folder = _entry(robot, ("kinematics",))
    try:
        recorded = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))["sha256"]
        source = (folder / "kinematics.py").read_bytes()
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if hashlib.sha256(source).hexdigest() != recorded.get("kinematics"):
        return None
    return source.decode("utf-8")


_memory: dict[tuple, tuple[dict, str]] = {}


def numpy_modules(robot, note=None, kinds: tuple = KINDS) -> tuple[dict, str]:
    """``({"kinematics": module, "dynamics": module}, origin)`` of ``robot``: the committed
    modules for the embedded robot, else the disk cache, else derived (seconds), stored and
    loaded. ``note``: called with one line when deriving or repairing (default: stderr).
    ``kinds=("kinematics",)``: the kinematics alone suffice (a complete entry if there is one,
    else a kinematics-only entry; deriving the kinematics alone takes about a quarter of the
    time of both)."""
    kinds = tuple(kinds)
    key = (robot.sha256, robot.prefix, robot.parallel.mode)
    if key in _memory and all(kind in _memory[key][0] for kind in kinds):
        return _memory[key]
    complete = None
    if kinds != KINDS and not _is_embedded(robot):     # a complete entry serves the kinematics
        try:
            complete = _read_entry(_entry(robot))
        except Exception:                           # a cached module that does not execute
            complete = None
    if isinstance(complete, dict):
        result = (complete, "disk cache")
    elif _is_embedded(robot):
        result = ({kind: importlib.import_module(f"hybrid8.generated.{kind}") for kind in KINDS},
                  "embedded")
    else:
        say = note or (lambda message: print(message, file=sys.stderr, flush=True))
        folder = _entry(robot, kinds)
        found = None
        try:
            found = _read_entry(folder, kinds)
        except Exception as error:                 # a cached module that does not execute
            found = f"does not load ({type(error).__name__})"
        if isinstance(found, dict):
            result = (found, "disk cache")
        else:
            if isinstance(found, str):
                say(f"hybrid8: the cached NumPy modules in {folder} are damaged ({found}); "
                    "rebuilding them")
            what = "code" if kinds == KINDS else "kinematics"
            say(f"hybrid8: deriving the {what} of robot '{robot.name}' ({robot.source}) once, "
                "a few seconds; cached for later runs")
            sources = _derive_sources(robot, kinds, None if kinds != KINDS
                                      else _kinematics_only_source(robot))
            try:
                folder = store_numpy(robot, sources)
                loaded = _read_entry(folder, kinds)
            except OSError as error:
                say(f"hybrid8: cannot write the cache {folder} ({error.strerror or error}); "
                    "using the derived modules in memory")
                loaded = None
            if not isinstance(loaded, dict):
                loaded = {kind: _module(kind, Path(f"<derived {kind}>"), sources[kind].encode())
                          for kind in kinds}
            result = (loaded, "built")
    _memory[key] = result
    return result


def _generated_modules(robot, folder) -> dict:
    folder = Path(folder)
    python = folder / "python" if (folder / "python").is_dir() else folder
    modules = {}
    for kind in KINDS:
        path = python / f"{kind}.py"
        try:
            source = path.read_bytes()
        except OSError as error:
            raise ModelError(f"generated={folder}: cannot read {path} ({error.strerror or error})") from None
        found = _BANNER.search(source[:400].decode("utf-8", "replace"))
        if found is None or found.group(2) != robot.sha256[:16]:
            theirs = f"robot file {found.group(1)} (sha256 {found.group(2)})" if found else "no robot banner"
            raise ModelError(f"generated={folder}: {path.name} was generated from {theirs}, not "
                             f"from {robot.source} (sha256 {robot.sha256[:16]})")
        modules[kind] = _module(kind, path, source)
    return modules


def model(robot_file=None, backend: str = "numpy", *, generated=None) -> Model:
    """The :class:`Model` of ``robot_file`` (a path; None: the embedded paper robot).

    backend: "numpy" (the generated NumPy; cached on disk for robot files) or "compiled" (the
    generated C built into a shared library, :func:`hybrid8.compiled.load`). generated: a folder
    written by ``hybrid8 generate --robot robot_file`` to take the NumPy modules from.
    Raises :class:`hybrid8.robot.RobotFileError` for a bad robot file, :class:`ModelError`
    for a bad backend or a generated folder of another robot, and
    :class:`hybrid8.compiled.CompilerError` when the compiled path cannot be built."""
    from ..robot import load_robot
    if backend not in BACKENDS:
        raise ModelError(f"backend: {backend!r} is not one of {', '.join(BACKENDS)}")
    robot = load_robot(robot_file) if robot_file is not None else load_robot()
    file = Path(robot_file) if robot_file is not None else None
    if backend == "compiled":
        if generated is not None:
            raise ModelError("generated: only with backend='numpy'")
        from .compiled import load
        built = load(robot_file)
        return Model(robot=robot, kinematics=built.kinematics, dynamics=built.dynamics,
                     backend="compiled", origin="compiled", file=file)
    if generated is not None:
        modules, origin = _generated_modules(robot, generated), "generated folder"
    else:
        modules, origin = numpy_modules(robot)
    return Model(robot=robot, kinematics=modules["kinematics"], dynamics=modules["dynamics"],
                 backend="numpy", origin=origin, file=file)


def model_of(robot) -> Model:
    """The NumPy :class:`Model` of an already loaded :class:`hybrid8.robot.Robot`."""
    modules, origin = numpy_modules(robot)
    return Model(robot=robot, kinematics=modules["kinematics"], dynamics=modules["dynamics"],
                 backend="numpy", origin=origin)


def kinematics_of(robot) -> types.ModuleType:
    """The generated NumPy kinematics of ``robot`` (through the disk cache; derived alone
    when no entry of the robot exists, a quarter of the time of both modules)."""
    return numpy_modules(robot, kinds=("kinematics",))[0]["kinematics"]


def dynamics_of(robot) -> types.ModuleType:
    """The generated NumPy dynamics of ``robot`` (through the disk cache)."""
    return numpy_modules(robot)[0]["dynamics"]

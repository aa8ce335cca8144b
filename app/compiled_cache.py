"""The on-disk cache of :mod:`hybrid8.app.compiled`: compiler and flags, cache keys, the
build into a temporary folder renamed into place, and the check of an entry before it is
loaded.

Each entry records, in ``build.json``, the size and SHA-256 of every file it holds (the shared
library, its sources, ``signatures.json``, for a robot file its NumPy modules); :func:`problem`
compares them before anything is opened, so a truncated, deleted or edited file is found
before ``dlopen`` (which would fault on a truncated library) and the entry is rebuilt
(:func:`ensure`, one line on stderr) instead of failing. Builds of one entry are serialised by
an advisory lock on ``.NAME.lock`` beside it (POSIX ``flock``; none elsewhere).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from functools import lru_cache
from importlib import resources
from pathlib import Path

from ..generator.groups import numpy_groups as _numpy_groups

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["ABI_VERSION", "LIBRARY", "MANIFEST", "CompilerError", "cache_folder", "compiler",
           "problem", "ensure"]

#: Must equal hybrid8.generator.batch.ABI_VERSION (checked against the library at load).
ABI_VERSION = 3
#: The optimisation flags unless $HYBRID8_CFLAGS says otherwise: the library is built on the
#: machine that runs it (the cache key includes the CPU), so it may use all of its vector unit;
#: -O3 alone where the compiler refuses these. No SLP vectorisation: GCC 12 forms fused
#: multiply-add/subtract pairs (vfmaddsub) there in spite of -ffp-contract=off, which changed
#: parallel_fk in the last bits against the scalar C; without it the results are bitwise those
#: of the scalar functions, at the same speed (measured: FK 12.3 vs 12.3 M/s, RNEA 8.7 vs 8.7).
DEFAULT_FLAGS = ("-O3", "-march=native", "-fno-tree-slp-vectorize")
PORTABLE_FLAGS = ("-O3",)
#: Flags that fix the meaning of the code: C99, no FMA contraction, a position-independent
#: shared library exporting only the batch entry points.
FIXED_FLAGS = ("-std=c99", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden",
               "-Werror=implicit-function-declaration")
LIBRARY = "libhybrid8_batch.so"
#: The compiled modules: the program groups with a NumPy module (hybrid8.generator.groups).
MODULES = _numpy_groups()
#: The record of an entry's files (name -> [size, sha256]), written last by the build.
MANIFEST = "build.json"


#: What :func:`problem` says of an entry that does not exist.
ABSENT = "absent"


class CompilerError(RuntimeError):
    """No C compiler, or the build failed; the message is one line (the compiler's full
    output, where there is one, is in ``build-error.log`` of the cache folder)."""


class Damaged(Exception):
    """A cache entry that cannot be used as it is (the message says why, in a few words):
    raised by the opener given to :func:`ensure`, which then rebuilds the entry once."""


# --------------------------------------------------------------------------- configuration

def cache_folder() -> Path:
    """``$HYBRID8_CACHE``, else ``$XDG_CACHE_HOME/hybrid8``, else ``~/.cache/hybrid8``."""
    if os.environ.get("HYBRID8_CACHE"):
        return Path(os.environ["HYBRID8_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hybrid8"


def compiler() -> tuple[str, str]:
    """(path, identity) of the C compiler: ``$CC`` (may carry flags), else the first of cc,
    gcc, clang on PATH; identity is the first line of ``--version``. Raises CompilerError
    when there is none."""
    return _compiler(os.environ.get("CC", ""))


@lru_cache(maxsize=None)
def _compiler(cc: str) -> tuple[str, str]:
    fallback = ("hybrid8.compiled: no C compiler found ({looked}); install one (gcc or clang) "
                "or set CC, or use the pure NumPy modules hybrid8.generated.kinematics and "
                "hybrid8.generated.dynamics (the same functions, results equal to round-off)")
    command = shlex.split(cc) if cc else None
    if command:
        path = shutil.which(command[0])
        if path is None:
            raise CompilerError(fallback.format(looked=f"CC={cc!r} is not on PATH"))
    else:
        path = next((p for p in map(shutil.which, ("cc", "gcc", "clang")) if p), None)
        if path is None:
            raise CompilerError(fallback.format(looked="cc, gcc, clang are not on PATH; CC is unset"))
        command = [path]
    try:
        done = subprocess.run(command + ["--version"], capture_output=True, text=True, timeout=60)
        identity = (done.stdout.strip().splitlines() or [""])[0]
    except (OSError, subprocess.SubprocessError) as error:
        raise CompilerError(f"hybrid8.compiled: the C compiler {command[0]} does not run "
                            f"({error}); set CC to a working one") from None
    return shlex.join(command), identity


def _flags() -> list[str]:
    extra = os.environ.get("HYBRID8_CFLAGS")
    if extra is not None:
        chosen = shlex.split(extra)
    else:
        chosen = list(DEFAULT_FLAGS if _accepts_native(*compiler()) else PORTABLE_FLAGS)
    return chosen + list(FIXED_FLAGS)


@lru_cache(maxsize=None)
def _accepts_native(cc: str, identity: str) -> bool:
    """Whether the compiler accepts DEFAULT_FLAGS (compiling a one-line file)."""
    try:
        done = subprocess.run(shlex.split(cc) + list(DEFAULT_FLAGS) + ["-x", "c", "-c", "-o",
                                                                       os.devnull, "-"],
                              input="int h8_probe;\n", capture_output=True, text=True, timeout=60)
        return done.returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


@lru_cache(maxsize=None)
def _cpu() -> str:
    """The CPU the library is built for (-march=native): model and feature flags."""
    import platform
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as stream:
            lines = [line for line in stream if line.startswith(("model name", "flags", "Features",
                                                                 "CPU part"))]
        return "".join(sorted(set(lines)))
    except OSError:
        return f"{platform.machine()} {platform.processor()}"


def _say(message: str) -> None:
    print(f"hybrid8.compiled: {message}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- cache keys

def _batch_generator_text() -> bytes:
    """The batch generator and its template: part of every cache key (the Python side checks
    the library's calling convention, ABI_VERSION, when it opens it)."""
    import importlib.util
    # The generator package's folder without importing it (its __init__ imports SymPy).
    folders = importlib.util.find_spec("hybrid8.generator").submodule_search_locations
    parts = [(Path(list(folders)[0]) / "batch.py").read_bytes(),
             resources.files("hybrid8.templates").joinpath("c/robot_batch.c.jinja").read_bytes()]
    return b"\0".join(parts)


def _derivation_text() -> bytes:
    """Every source that turns a robot file into C and NumPy: the package's .py files and the
    templates (a robot file's cache key; the committed C stands for them otherwise)."""
    import hybrid8
    roots = [Path(hybrid8.__file__).parent, Path(str(resources.files("hybrid8.templates")))]
    digest = hashlib.sha256()
    for root in roots:
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".jinja", ".toml") and "__pycache__" not in path.parts:
                digest.update(path.relative_to(root).as_posix().encode() + b"\0")
                digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest().encode()


def _key(*parts: bytes) -> str:
    cc, identity = compiler()
    digest = hashlib.sha256()
    for part in (*parts, _batch_generator_text(), cc.encode(), identity.encode(),
                 " ".join(_flags()).encode(), _cpu().encode(), str(ABI_VERSION).encode()):
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()[:20]


# --------------------------------------------------------------------------- building

def build(folder: Path, files: dict[str, str], source: str) -> None:
    """Write ``files`` into a temporary folder beside ``folder``, compile ``source`` there into
    the library, record every file's size and SHA-256 in ``build.json`` (written last), and
    rename the folder to ``folder`` (a concurrent build that got there first wins; ours is then
    discarded)."""
    cc, _ = compiler()
    root = folder.parent
    try:
        root.mkdir(parents=True, exist_ok=True)
        temporary = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part", dir=root))
    except OSError as error:
        raise CompilerError(f"hybrid8.compiled: cannot create the cache folder {root} "
                            f"({error.strerror}); set HYBRID8_CACHE to a writable folder") from None
    try:
        for name, text in files.items():
            (temporary / name).write_text(text, encoding="utf-8")
        command = shlex.split(cc) + _flags() + ["-I", str(temporary), "-o",
                                                  str(temporary / LIBRARY), str(temporary / source),
                                                  "-lm"]
        start = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError) as error:
            raise CompilerError(f"hybrid8.compiled: {shlex.join(command[:1])} failed to run "
                                f"({error})") from None
        if done.returncode != 0:
            log = root / "build-error.log"
            output = (done.stderr or done.stdout).strip()
            try:
                log.write_text(shlex.join(command) + "\n" + output + "\n", encoding="utf-8")
            except OSError:
                pass
            first = next((line for line in output.splitlines() if "error" in line),
                         output.splitlines()[0] if output else "no output")
            raise CompilerError(f"hybrid8.compiled: compiling the batch library failed "
                                f"(exit {done.returncode}): {first.strip()} (full output: {log})")
        _say(f"compiled in {time.perf_counter() - start:.1f} s")
        record = {name: [(temporary / name).stat().st_size, _sha256(temporary / name)]
                  for name in sorted([*files, LIBRARY])}
        (temporary / MANIFEST).write_text(json.dumps({"files": record}, indent=1) + "\n",
                                          encoding="utf-8")
        try:
            os.rename(temporary, folder)
        except OSError:
            if not (folder / LIBRARY).is_file():
                raise
    except OSError as error:
        raise CompilerError(f"hybrid8.compiled: cannot write the build in {root} "
                            f"({error.strerror}); set HYBRID8_CACHE to a writable folder") from None
    finally:
        if temporary.exists():
            shutil.rmtree(temporary, ignore_errors=True)



# --------------------------------------------------------------------------- checking

def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def problem(folder: Path) -> str | None:
    """None where every file recorded in the entry's ``build.json`` is there with its recorded
    size and SHA-256 (the library and ``signatures.json`` among them); else what is wrong, in a
    few words (:data:`ABSENT` where the entry does not exist)."""
    if not os.path.lexists(folder):
        return ABSENT
    if not folder.is_dir():
        return "it is not a folder"
    try:
        record = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"{MANIFEST} is missing"
    except (OSError, ValueError) as error:
        return f"{MANIFEST} is unreadable ({type(error).__name__})"
    files = record.get("files") if isinstance(record, dict) else None
    if (not isinstance(files, dict) or LIBRARY not in files or "signatures.json" not in files
            or not all(isinstance(entry, list) and len(entry) == 2 and type(entry[0]) is int
                       and isinstance(entry[1], str) and name == Path(name).name
                       and not name.startswith(".") for name, entry in files.items())):
        return f"{MANIFEST} is malformed"
    for name, (size, sha256) in sorted(files.items()):
        path = folder / name
        try:
            actual = path.stat().st_size if path.is_file() else None
            if actual is None:
                return f"{name} is missing"
            if actual != size:
                return f"{name} has {actual} bytes, {size} when built"
            if _sha256(path) != sha256:
                return f"{name} differs from the build (SHA-256)"
        except OSError as error:
            return f"{name} is unreadable ({error.strerror})"
    return None


def discard(folder: Path) -> None:
    """Remove a damaged entry: renamed aside first (so that no reader meets it half
    removed), then deleted."""
    aside = folder.parent / f".{folder.name}.{os.getpid()}.{time.monotonic_ns()}.old"
    try:
        os.rename(folder, aside)
    except FileNotFoundError:
        return
    except OSError as error:
        raise CompilerError(f"hybrid8.compiled: cannot remove the damaged cache entry {folder} "
                            f"({error.strerror}); delete it by hand") from None
    if aside.is_dir() and not aside.is_symlink():
        shutil.rmtree(aside, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            aside.unlink()


@contextlib.contextmanager
def _locked(folder: Path):
    """An exclusive advisory lock on ``.NAME.lock`` beside the entry while it is checked,
    built and opened (none where the folder cannot hold the lock file or flock is missing:
    the build's rename into place still keeps concurrent builds apart)."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        handle = open(folder.parent / f".{folder.name}.lock", "a+b")
    except OSError:
        yield
        return
    with handle:
        if fcntl is not None:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        yield


def ensure(folder: Path, build_entry, open_entry):
    """``open_entry(folder)`` of a verified entry: built first by ``build_entry(folder)`` where
    it is absent; where it is damaged (:func:`problem`, or ``open_entry`` raises
    :class:`Damaged`) rebuilt once, with one line on stderr. A rebuilt entry that is still
    unusable raises :class:`CompilerError`."""
    with _locked(folder):
        for attempt in (1, 2):
            reason = problem(folder)
            if reason is None:
                try:
                    return open_entry(folder)
                except Damaged as error:
                    reason = str(error)
            if reason != ABSENT:
                if attempt == 2:
                    raise CompilerError(f"hybrid8.compiled: the cache entry {folder} is unusable "
                                        f"after a rebuild ({reason})")
                _say(f"the cache entry {folder} is damaged ({reason}); rebuilding it")
                discard(folder)
            build_entry(folder)
    raise CompilerError(f"hybrid8.compiled: the cache entry {folder} vanished after its build")

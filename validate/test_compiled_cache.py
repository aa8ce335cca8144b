"""The compiled path's on-disk cache checks what it loads, and the library its precision.

- :func:`hybrid8.app.compiled_cache.ensure` on a small library built by the cache's own
  ``build``: an intact entry is opened without a build; a truncated, deleted or edited file, a
  missing or malformed ``build.json``, an entry that is a file, or an opener reporting
  :class:`Damaged` is rebuilt once with one line on stderr; an entry still unusable after its
  rebuild is one CompilerError line, never a crash;
- the real compiled path in a fresh process (a copy of the tests' cached entry of the
  embedded robot): a truncated library (which ``dlopen`` would fault on: SIGBUS) and a
  malformed ``signatures.json`` whose record was updated to match (so that it is found only
  after loading) are rebuilt, and the results equal the generated NumPy;
- a library built with ``-DH8_FLOAT`` reports 4-byte reals and is refused in one line; the
  default one reports 8.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pytest

try:  # works with or without validate/__init__.py
    from validate import cbuild
except ImportError:  # pragma: no cover
    import cbuild

from hybrid8.app import compiled_cache
from hybrid8.app.compiled_cache import LIBRARY, MANIFEST, CompilerError, Damaged

if cbuild.missing(cbuild.default_cc()):
    pytest.skip(f"no C compiler ({cbuild.default_cc()!r} not on PATH)", allow_module_level=True)

SOURCE = """
__attribute__((visibility("default"))) int answer(void);
__attribute__((visibility("default"))) int answer(void) { return 42; }
"""


class Entry:
    """A cache entry of a one-function library, counting its builds and opens."""

    def __init__(self, folder: Path):
        self.folder, self.builds, self.opens, self.damage_on_open = folder, 0, 0, 0

    def build(self, folder: Path) -> None:
        self.builds += 1
        compiled_cache.build(folder, {"answer.c": SOURCE, "signatures.json": "{}\n"}, "answer.c")

    def open(self, folder: Path) -> int:
        self.opens += 1
        if self.damage_on_open:
            self.damage_on_open -= 1
            raise Damaged("the opener refuses it")
        # each open loads a copy under a new name: the loader would reuse a library of the
        # same path that this process opened before its rebuild
        copy = Path(tempfile.mkdtemp(dir=folder.parent)) / f"copy{self.builds}.so"
        shutil.copyfile(folder / LIBRARY, copy)
        return ctypes.CDLL(str(copy)).answer()

    def ensure(self) -> int:
        return compiled_cache.ensure(self.folder, self.build, self.open)


@pytest.fixture
def entry(tmp_path, monkeypatch):
    monkeypatch.setenv("HYBRID8_CFLAGS", "-O0")
    built = Entry(tmp_path / "cache" / "answer-entry")
    assert built.ensure() == 42 and built.builds == 1
    return built


def _lines(captured) -> list[str]:
    return [line for line in captured.err.splitlines() if "damaged" in line or "unusable" in line]


def test_intact_entry_is_not_rebuilt(entry, capsys):
    capsys.readouterr()
    assert entry.ensure() == 42 and entry.builds == 1
    assert capsys.readouterr().err == ""
    record = json.loads((entry.folder / MANIFEST).read_text())["files"]
    assert set(record) == {"answer.c", "signatures.json", LIBRARY}
    library = entry.folder / LIBRARY
    assert record[LIBRARY] == [library.stat().st_size, hashlib.sha256(library.read_bytes()).hexdigest()]


def _truncate(folder):
    with open(folder / LIBRARY, "r+b") as stream:
        stream.truncate(1000)


def _same_size_edit(folder):
    path = folder / "signatures.json"
    path.write_text("[]\n")          # as long as "{}\n"


DAMAGES = {
    "truncated library": (_truncate, "has 1000 bytes"),
    "deleted library": (lambda f: (f / LIBRARY).unlink(), f"{LIBRARY} is missing"),
    "library replaced by a folder": (lambda f: ((f / LIBRARY).unlink(), (f / LIBRARY).mkdir()),
                                     f"{LIBRARY} is missing"),
    "edited metadata, same size": (_same_size_edit, "signatures.json differs"),
    "deleted signatures": (lambda f: (f / "signatures.json").unlink(), "signatures.json is missing"),
    "deleted record": (lambda f: (f / MANIFEST).unlink(), f"{MANIFEST} is missing"),
    "record not JSON": (lambda f: (f / MANIFEST).write_bytes(b"\xff\x00{"), "unreadable"),
    "record a list": (lambda f: (f / MANIFEST).write_text("[]"), "malformed"),
    "record without files": (lambda f: (f / MANIFEST).write_text('{"files": 3}'), "malformed"),
    "record entry malformed": (lambda f: (f / MANIFEST).write_text(
        json.dumps({"files": {LIBRARY: "x", "signatures.json": [1, "y"]}})), "malformed"),
    "record naming a path": (lambda f: (f / MANIFEST).write_text(
        json.dumps({"files": {LIBRARY: [1, "y"], "signatures.json": [1, "y"],
                              "../x": [1, "y"]}})), "malformed"),
    "entry is a file": (lambda f: (shutil.rmtree(f), f.write_text("x")), "not a folder"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_damaged_entry_is_rebuilt(entry, damage, capsys):
    """Each damage is found before anything is loaded, reported in one line naming the entry
    and what is wrong, and rebuilt; the next use opens the rebuilt entry without a build."""
    spoil, reason = DAMAGES[damage]
    spoil(entry.folder)
    capsys.readouterr()
    assert entry.ensure() == 42
    assert entry.builds == 2
    lines = _lines(capsys.readouterr())
    assert len(lines) == 1 and str(entry.folder) in lines[0] and reason in lines[0], lines
    assert compiled_cache.problem(entry.folder) is None
    assert entry.ensure() == 42 and entry.builds == 2
    leftovers = [p.name for p in entry.folder.parent.iterdir()
                 if p.name.endswith((".old", ".part"))]
    assert not leftovers


def test_opener_refusal_is_rebuilt_once(entry, capsys):
    entry.damage_on_open = 1
    capsys.readouterr()
    assert entry.ensure() == 42 and entry.builds == 2
    lines = _lines(capsys.readouterr())
    assert len(lines) == 1 and "the opener refuses it" in lines[0]
    entry.damage_on_open = 2           # still refused after the rebuild: one error, no loop
    with pytest.raises(CompilerError) as raised:
        entry.ensure()
    assert entry.builds == 3
    message = str(raised.value)
    assert len(message.splitlines()) == 1 and "unusable after a rebuild" in message


def test_absent_entry_is_built_without_a_damage_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HYBRID8_CFLAGS", "-O0")
    fresh = Entry(tmp_path / "cache" / "fresh")
    assert fresh.ensure() == 42 and fresh.builds == 1
    assert _lines(capsys.readouterr()) == []


# --------------------------------------------------------------------------- the real path

def _tests_cache() -> Path:
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"hybrid8-test-compiled-{uid}"


def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=300, env={**os.environ, **env})


@pytest.fixture(scope="module")
def embedded_entry() -> Path:
    """The tests' cached entry of the embedded robot (built here if absent)."""
    cache = _tests_cache()
    cache.mkdir(exist_ok=True)
    done = _run("from hybrid8 import compiled; print(compiled.load().folder)",
                HYBRID8_CACHE=str(cache))
    assert done.returncode == 0, done.stderr
    return Path(done.stdout.strip())


CHECK = """
    import numpy as np
    from hybrid8 import compiled
    from hybrid8.generated import kinematics
    theta = np.random.default_rng(5).uniform(-1, 1, (50, 5))
    assert np.allclose(compiled.kinematics.serial_fk(theta), kinematics.serial_fk(theta),
                       rtol=1e-12, atol=1e-12)
    print(compiled.kinematics.library.h8_batch_real_size())
"""


def _copy(entry: Path, tmp_path: Path) -> Path:
    cache = tmp_path / "cache"
    shutil.copytree(entry, cache / entry.name)
    return cache


def _rebuild_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "damaged" in line]


def test_truncated_library_is_rebuilt(embedded_entry, tmp_path):
    cache = _copy(embedded_entry, tmp_path)
    _truncate(cache / embedded_entry.name)
    done = _run(CHECK, HYBRID8_CACHE=str(cache))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "8"
    lines = _rebuild_lines(done.stderr)
    assert len(lines) == 1 and "has 1000 bytes" in lines[0], done.stderr
    assert compiled_cache.problem(cache / embedded_entry.name) is None


def test_malformed_signatures_are_rebuilt(embedded_entry, tmp_path):
    """signatures.json without its functions, its record updated to match: found only when
    opened (after the library is loaded), rebuilt, one line."""
    cache = _copy(embedded_entry, tmp_path)
    folder = cache / embedded_entry.name
    signatures = json.loads((folder / "signatures.json").read_text())
    del signatures["functions"]
    (folder / "signatures.json").write_text(json.dumps(signatures))
    record = json.loads((folder / MANIFEST).read_text())
    data = (folder / "signatures.json").read_bytes()
    record["files"]["signatures.json"] = [len(data), hashlib.sha256(data).hexdigest()]
    (folder / MANIFEST).write_text(json.dumps(record))
    assert compiled_cache.problem(folder) is None
    done = _run(CHECK, HYBRID8_CACHE=str(cache))
    assert done.returncode == 0, done.stderr
    lines = _rebuild_lines(done.stderr)
    assert len(lines) == 1 and "signatures.json" in lines[0], done.stderr
    assert "functions" in json.loads((folder / "signatures.json").read_text())


def test_float_library_is_refused(tmp_path):
    """HYBRID8_CFLAGS=-DH8_FLOAT builds a library of 4-byte reals: refused in one line (status
    2 from the prebuild command), no values computed."""
    done = subprocess.run([sys.executable, "-m", "hybrid8.app.compiled"], capture_output=True,
                          text=True, timeout=300,
                          env={**os.environ, "HYBRID8_CACHE": str(tmp_path / "cache"),
                               "HYBRID8_CFLAGS": "-O1 -DH8_FLOAT"})
    assert done.returncode == 2 and done.stdout == "", done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert "computes in float" in last and "-DH8_FLOAT" in last and "HYBRID8_CFLAGS" in last
    assert "Traceback" not in done.stderr


def test_concurrent_first_uses_build_once(tmp_path):
    """Two processes using an empty cache at once: the lock makes the second wait for the
    first build and open it (one compile), both get correct results."""
    env = {**os.environ, "HYBRID8_CACHE": str(tmp_path / "cache")}
    runs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(CHECK)], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for _ in range(2)]
    results = [run.communicate(timeout=300) + (run.returncode,) for run in runs]
    assert all(code == 0 for _, _, code in results), results
    assert all(out.strip() == "8" for out, _, _ in results)
    compiles = sum(err.count("compiled in") for _, err, _ in results)
    assert compiles == 1, [err for _, err, _ in results]
    entries = [p for p in (tmp_path / "cache").iterdir() if not p.name.startswith(".")]
    assert len(entries) == 1 and compiled_cache.problem(entries[0]) is None

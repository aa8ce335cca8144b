"""``generate`` writes its folder as a whole, under a lock, and ends cleanly on an interrupt.

- :func:`hybrid8.generator.files.replace_folder` with a failure injected at every rename,
  at every file written and at the hard links of the kept files: the folder is exactly as
  before (same files, same bytes), nothing is left beside it; a process killed between its two
  renames is undone by :func:`recover_folder`; unchanged files keep their inode and mtime;
- the lock: a second writer waits for the first (or, asked not to wait, refuses in one line);
  two real ``generate`` runs of two robots into one folder at once: one writes, the other
  refuses in one line, and the folder holds one robot's files only;
- interrupts: ``hybrid8 generate`` in its own process group gets SIGINT (to the group) or
  SIGTERM (to the group or to the parent alone) at several moments of its derivation (two
  worker processes): exit within 2 s with 130 / 143, one line, no traceback, no process of
  the group left, the folder exactly its old tree.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hybrid8.generator import files as files_module
from hybrid8.generator.files import OutputError, folder_lock, recover_folder, replace_folder
from hybrid8.robot import default_robot_text

ROOT = Path(__file__).resolve().parents[1]
OLD = {f"c/f{k}.c": f"old {k}\n" for k in range(8)} | {"python/m.py": "old\n"}
NEW = {f"c/f{k}.c": f"new {k}\n" for k in range(8)} | {"python/m.py": "old\n"}


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and "__pycache__" not in p.parts}


def siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith(f".{folder.name}."))


@pytest.fixture
def out(tmp_path) -> Path:
    folder = tmp_path / "out"
    replace_folder(folder, OLD)
    (folder / "c" / "mine.txt").write_text("a file of the user's\n")
    assert snapshot(folder) == {k: v.encode() for k, v in OLD.items()} | {
        "c/mine.txt": b"a file of the user's\n"}
    return folder


def test_replace_keeps_other_files_and_unchanged_inodes(out):
    before = os.stat(out / "python" / "m.py")
    changed = replace_folder(out, NEW, remove=("c/f7.c",))
    assert changed == [f"c/f{k}.c" for k in range(8)]
    expected = {k: v.encode() for k, v in NEW.items()} | {"c/mine.txt": b"a file of the user's\n"}
    assert snapshot(out) == expected
    after = os.stat(out / "python" / "m.py")
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert replace_folder(out, NEW) == []              # nothing changed: nothing replaced
    assert siblings(out) == []


def _failing(function, fail_at: int):
    calls = [0]

    def wrapper(*args, **kwargs):
        calls[0] += 1
        if calls[0] == fail_at:
            raise OSError(28, "No space left on device", str(args[0]))
        return function(*args, **kwargs)
    return wrapper, calls


@pytest.mark.parametrize("target,fail_at", [("rename", 1), ("rename", 2), ("copy2", 1),
                                            ("copy2", 2), ("open", 1), ("open", 4), ("open", 8),
                                            ("fsync", 3), ("mkdir", 2)])
def test_injected_failure_leaves_the_old_folder(out, monkeypatch, target, fail_at):
    before = snapshot(out)
    if target == "open":
        import builtins
        wrapper, calls = _failing(builtins.open, fail_at)
        monkeypatch.setattr(files_module, "open", wrapper, raising=False)
    elif target == "copy2":              # the file system refuses hard links, then a copy fails
        def no_link(*args):
            raise OSError(1, "Operation not permitted")
        monkeypatch.setattr(files_module.os, "link", no_link)
        wrapper, calls = _failing(shutil.copy2, fail_at)
        monkeypatch.setattr(files_module.shutil, "copy2", wrapper)
    elif target == "mkdir":
        wrapper, calls = _failing(Path.mkdir, fail_at)
        monkeypatch.setattr(Path, "mkdir", wrapper)
    else:
        wrapper, calls = _failing(getattr(os, target), fail_at)
        monkeypatch.setattr(files_module.os, target, wrapper)
    with pytest.raises(OutputError) as raised:
        replace_folder(out, NEW)
    monkeypatch.undo()
    assert calls[0] >= fail_at
    assert len(str(raised.value).splitlines()) == 1 and "disk full" in str(raised.value)
    assert snapshot(out) == before
    assert siblings(out) == []


def test_killed_between_the_renames_is_recovered(out):
    before = snapshot(out)
    aside = out.parent / f".{out.name}.old-x1"
    os.rename(out, aside)                                    # killed here
    (out.parent / f".{out.name}.new-x2").mkdir()             # and its half-built new folder
    recover_folder(out)
    assert snapshot(out) == before and siblings(out) == []
    recover_folder(out)                                      # nothing to do
    assert snapshot(out) == before


def test_symlinked_folder_on_a_tree_path_is_refused(out, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.rmtree(out / "python")
    (out / "python").symlink_to(elsewhere)
    with pytest.raises(OutputError, match="is a symlink"):
        replace_folder(out, NEW | {"python/m.py": "new\n"})
    assert not any(elsewhere.iterdir())


HOLD = """
import sys, time
from hybrid8.generator.files import folder_lock
with folder_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(float(sys.argv[2]))
"""


def test_lock_waits_or_refuses(out):
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out), "1.5"], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError) as raised:
            with folder_lock(out, wait=False):
                pass
        assert "another process is replacing it" in str(raised.value)
        assert len(str(raised.value).splitlines()) == 1
        start = time.monotonic()
        with folder_lock(out):
            waited = time.monotonic() - start
        assert waited > 0.5
    finally:
        holder.wait(timeout=30)


def _generate(*args, env=None, **popen):
    """A ``hybrid8 generate`` that derives (no tree cache: its runs race and are interrupted)."""
    from conftest import fresh_environment
    return subprocess.Popen([sys.executable, "-m", "hybrid8", "generate", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=fresh_environment(**(env or {})), **popen)


def test_two_robots_at_once_into_one_folder(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text(default_robot_text().replace("L1 = 0.310", "L1 = 0.330"), encoding="utf-8")
    out = tmp_path / "both"
    runs = [_generate("--out", str(out), "--quiet", env={"HYBRID8_JOBS": "1"}),
            _generate("--robot", str(mine), "--out", str(out), "--quiet", env={"HYBRID8_JOBS": "1"})]
    results = [(run.wait(timeout=600), run.stderr.read()) for run in runs]
    for run in runs:
        run.stdout.close()
        run.stderr.close()
    assert sorted(code for code, _ in results) == [0, 2], results
    refusal = next(err for code, err in results if code == 2)
    assert len(refusal.strip().splitlines()) == 1 and "--force" in refusal
    banners = {line for text in snapshot(out).values() for line in text.decode().splitlines()
               if "robot file" in line and "sha256" in line}
    assert len({("mine.toml" in line) for line in banners}) == 1, banners
    assert siblings(out) == []


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("signal_name,to_group,delay", [
    ("SIGINT", True, 0.2), ("SIGINT", True, 2.0), ("SIGINT", True, 5.0), ("SIGINT", True, 8.0),
    ("SIGTERM", True, 1.0), ("SIGTERM", False, 3.0), ("SIGTERM", False, 6.0)])
def test_interrupt_ends_within_2_s(tmp_path, signal_name, to_group, delay):
    """Sent ``delay`` seconds after the command printed its first line (its imports done):
    the derivation runs in two worker processes then (about 10 s in all)."""
    out = tmp_path / "out"
    old = {p.relative_to(ROOT / "generated").as_posix(): p.read_text(encoding="utf-8")
           for p in sorted((ROOT / "generated").rglob("*"))
           if p.is_file() and "__pycache__" not in p.parts}
    old["c/h8_robot.c"] += "/* an older version */\n"
    replace_folder(out, old)
    before = snapshot(out)
    run = _generate("--out", str(out), env={"HYBRID8_JOBS": "2"}, start_new_session=True)
    try:
        first = run.stderr.readline()
        assert first.startswith("hybrid8 generate: robot"), first
        time.sleep(delay)
        assert run.poll() is None, "generate finished before the signal"
        sent = time.monotonic()
        number = getattr(signal, signal_name)
        (os.killpg if to_group else os.kill)(run.pid, number)
        code = run.wait(timeout=30)
        elapsed = time.monotonic() - sent
        rest = run.stderr.read()
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait()
        run.stdout.close()
        run.stderr.close()
    assert code == 128 + number, rest
    assert elapsed < 2.0, elapsed
    lines = rest.strip().splitlines()
    what = "interrupted" if number == signal.SIGINT else "terminated"
    assert lines[-1] == f"hybrid8: {what}; nothing was written", rest
    assert "Traceback" not in rest and "internal error" not in rest
    time.sleep(0.1)
    assert not _group_alive(run.pid), "a process of generate is left behind"
    assert snapshot(out) == before and siblings(out) == []


@pytest.mark.parametrize("out", [".", "..", "/"])
def test_the_current_folder_or_a_root_is_refused_before_the_work(tmp_path, out):
    """A folder holding the current one (it would be renamed away under the shell) or a
    file-system root: one line, status 2, in well under the derivation's seconds."""
    here = tmp_path / "work" / "sub"
    here.mkdir(parents=True)
    (here / "mine.txt").write_text("mine\n")
    start = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "hybrid8", "generate", "--out", out], cwd=here,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert "cannot be replaced as a whole" in done.stderr
    assert time.monotonic() - start < 5
    assert sorted(p.name for p in here.iterdir()) == ["mine.txt"]
    with pytest.raises(OutputError, match="holds the current folder"):
        os.chdir(here)
        try:
            replace_folder(here.parent, NEW)
        finally:
            os.chdir(ROOT)

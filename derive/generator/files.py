"""Writing files so that nothing is half-written and nothing outside the target is touched.

Every output goes to a temporary file in the destination's folder and is renamed over the
destination only when complete (``os.replace`` is atomic on POSIX), so an interrupt, a full disk
or a permission error leaves either the old file or the new one, never a truncated one. A
symlink at a destination is replaced by a regular file, never followed. Failures raise
:class:`OutputError` with one line naming the path and the reason.

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> write_files(folder, {"a/b.txt": "hello\\n"})
['a/b.txt']
>>> (folder / "a" / "b.txt").read_text()
'hello\\n'
"""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["OutputError", "describe", "atomic_write", "write_files", "check_destination",
           "replace_folder", "check_replaceable", "folder_lock", "recover_folder"]


class OutputError(Exception):
    """An output that cannot be written; the message names the path and the reason."""


def describe(error: OSError) -> str:
    """A short reason for an OSError: 'disk full', 'read-only file system', ..."""
    names = {errno.ENOSPC: "disk full", errno.EROFS: "read-only file system",
             errno.EACCES: "permission denied", errno.EPERM: "permission denied",
             errno.ENOTDIR: "not a directory", errno.EISDIR: "is a directory",
             errno.ENOENT: "no such file or directory", errno.EDQUOT: "disk quota exceeded"}
    return names.get(error.errno, error.strerror or str(error))


def check_destination(path: str | os.PathLike, what: str = "output") -> Path:
    """The destination as a Path; empty paths and existing directories are refused."""
    if str(path) == "":
        raise OutputError(f"{what}: the path is empty")
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        raise OutputError(f"{path}: is a directory")
    return path


def atomic_write(path: str | os.PathLike, data: str | bytes, what: str = "output") -> None:
    """Write ``data`` to ``path`` through a temporary file renamed over it when complete."""
    path = check_destination(path, what)
    folder = path.parent if str(path.parent) else Path(".")
    payload = data.encode("utf-8") if isinstance(data, str) else data
    temporary = None
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(payload)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
        temporary = None
    except OSError as error:
        raise OutputError(f"{path}: cannot write it ({describe(error)})") from None
    finally:
        if temporary is not None:
            try:
                os.unlink(temporary)
            except OSError:
                pass


def _inside(root: Path, path: Path) -> bool:
    """True when ``path``'s folder, symlinks resolved, lies inside ``root`` (resolved)."""
    try:
        path.parent.resolve().relative_to(root.resolve())
        return True
    except ValueError:
        return False


def write_files(root: str | os.PathLike, files: dict[str, str], remove: tuple[str, ...] = ()) -> list[str]:
    """Write ``files`` (relative path -> text) under ``root``, all or nothing: every file is
    first written to a temporary file beside its destination, then all are renamed into place.
    ``remove``: relative paths to delete after the renames (stale generated files).
    Returns the relative paths whose content changed. Folders that are symlinks leading out of
    ``root`` are refused."""
    if str(root) == "":
        raise OutputError("output folder: the path is empty")
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise OutputError(f"{root}: not a directory")
    pending: list[tuple[Path, Path, str]] = []
    changed = []
    try:
        root.mkdir(parents=True, exist_ok=True)
        for relative, text in sorted(files.items()):
            destination = root / relative
            destination.parent.mkdir(parents=True, exist_ok=True)
            if not _inside(root, destination):
                raise OutputError(f"{destination}: its folder is a symlink leading out of {root}; "
                                  "not following it")
            if destination.is_dir() and not destination.is_symlink():
                raise OutputError(f"{destination}: is a directory")
            if (destination.is_file() and not destination.is_symlink()
                    and destination.read_bytes() == text.encode("utf-8")):
                continue
            descriptor, temporary = tempfile.mkstemp(prefix=f".{destination.name}.", suffix=".part",
                                                     dir=destination.parent)
            pending.append((Path(temporary), destination, relative))
            with os.fdopen(descriptor, "wb") as stream:
                stream.write(text.encode("utf-8"))
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(temporary, 0o644)
        for temporary, destination, relative in pending:
            os.replace(temporary, destination)
            changed.append(relative)
        pending = []
        for relative in remove:
            (root / relative).unlink(missing_ok=True)
    except OSError as error:
        where = error.filename or root
        raise OutputError(f"{where}: cannot write it ({describe(error)})") from None
    finally:
        for temporary, _, _ in pending:
            try:
                temporary.unlink()
            except OSError:
                pass
    return changed


# --------------------------------------------------------------------------- whole folders

def _siblings(root: Path, kind: str) -> list[Path]:
    """The temporary folders of an earlier replacement of ``root`` (``kind``: "new" or "old")."""
    if not root.parent.is_dir():
        return []
    return sorted(root.parent.glob(f".{root.name}.{kind}-*"))


def recover_folder(root: str | os.PathLike) -> None:
    """Undo what a replacement killed midway (SIGKILL, power loss) left beside ``root``: a
    ``root`` renamed aside but not replaced is renamed back; leftover temporary folders go."""
    root = Path(root)
    old = _siblings(root, "old")
    if old and not os.path.lexists(root):
        os.rename(old[-1], root)
        old = old[:-1]
    for leftover in [*old, *_siblings(root, "new")]:
        shutil.rmtree(leftover, ignore_errors=True)


@contextlib.contextmanager
def folder_lock(root: str | os.PathLike, wait: bool = True):
    """An exclusive advisory lock for replacing ``root``: ``flock`` on its parent folder (a
    lock file inside ``root`` would be swapped away with it; none is left beside it). With
    ``wait`` false a lock held by another process raises :class:`OutputError`. No lock where
    flock is missing (not POSIX)."""
    root = Path(root)
    parent = root.parent if str(root.parent) else Path(".")
    if fcntl is None:
        yield
        return
    try:
        parent.mkdir(parents=True, exist_ok=True)
        descriptor = os.open(parent, os.O_RDONLY)
    except OSError as error:
        raise OutputError(f"{parent}: cannot lock it ({describe(error)})") from None
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            raise OutputError(f"{root}: another process is replacing it; try again when it "
                              "has finished") from None
        yield
    finally:
        os.close(descriptor)


def _mirror(old: Path, new: Path, skip: set[str]) -> None:
    """Recreate ``old`` under the empty folder ``new`` without the relative paths in ``skip``:
    files as hard links (copies where the file system refuses links), symlinks as symlinks."""
    for folder, folders, names in os.walk(old):
        relative = Path(folder).relative_to(old)
        for name in folders:
            source = Path(folder) / name
            if source.is_symlink():
                os.symlink(os.readlink(source), new / relative / name)
            else:
                (new / relative / name).mkdir()
                shutil.copymode(source, new / relative / name)
        folders[:] = [name for name in folders if not (Path(folder) / name).is_symlink()]
        for name in names:
            if (relative / name).as_posix() in skip:
                continue
            source, target = Path(folder) / name, new / relative / name
            if source.is_symlink():
                os.symlink(os.readlink(source), target)
                continue
            try:
                os.link(source, target)
            except OSError:
                shutil.copy2(source, target)


def _check_paths(root: Path, files: dict[str, str]) -> None:
    """Refuse a tree path whose folder in ``root`` is a symlink or a file, or which is a
    folder there (the replacement would follow or drop them)."""
    for relative in sorted(files):
        path = root
        for part in Path(relative).parts[:-1]:
            path = path / part
            if path.is_symlink():
                raise OutputError(f"{path}: is a symlink; not following it (replace it by a "
                                  "folder)")
            if os.path.lexists(path) and not path.is_dir():
                raise OutputError(f"{path}: not a directory")
        destination = root / relative
        if destination.is_dir() and not destination.is_symlink():
            raise OutputError(f"{destination}: is a directory")


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back (delivered on exit) while two renames must both happen."""
    held = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def check_replaceable(root: str | os.PathLike) -> None:
    """Refuse (:class:`OutputError`) a folder that cannot be replaced as a whole: the current
    folder or one holding it (it would be renamed away under the process and its shell), or
    a file-system root."""
    resolved = Path(os.path.realpath(root))
    if resolved == resolved.parent:
        raise OutputError(f"{root}: a file-system root cannot be replaced as a whole; give a "
                          "folder of its own")
    here = Path(os.path.realpath(os.getcwd()))
    if here == resolved or resolved in here.parents:
        raise OutputError(f"{root}: holds the current folder, which cannot be replaced as a "
                          "whole; give a folder of its own (e.g. --out generated)")


def replace_folder(root: str | os.PathLike, files: dict[str, str],
                   remove: tuple[str, ...] = ()) -> list[str]:
    """Replace the folder ``root`` as a whole by one holding ``files`` (relative path -> text):
    the new folder is built beside it (``.NAME.new-*``: the old folder's other contents as hard
    links, minus ``remove``, plus ``files``), then swapped in by two renames (the old folder
    to ``.NAME.old-*``, the new one to ``root``), the old one deleted. An error or interrupt
    at any point leaves the old folder as it was; a process killed between the two renames
    leaves the old one beside ``root``, put back by :func:`recover_folder`. Call under
    :func:`folder_lock`. Returns the relative paths whose content changed (nothing is
    replaced when none did and nothing is to be removed)."""
    if str(root) == "":
        raise OutputError("output folder: the path is empty")
    check_replaceable(root)
    root = Path(os.path.realpath(root)) if Path(root).is_symlink() else Path(root)
    if os.path.lexists(root) and not root.is_dir():
        raise OutputError(f"{root}: not a directory")
    exists = root.is_dir()
    if exists:
        _check_paths(root, files)
    changed = [relative for relative, text in sorted(files.items())
               if not (exists and (root / relative).is_file() and not (root / relative).is_symlink()
                       and (root / relative).read_bytes() == text.encode("utf-8"))]
    remove = tuple(r for r in remove if exists and os.path.lexists(root / r))
    if exists and not changed and not remove:
        return []
    parent = root.parent if str(root.parent) else Path(".")
    new = aside = None
    swapped = False
    try:
        parent.mkdir(parents=True, exist_ok=True)
        new = Path(tempfile.mkdtemp(prefix=f".{root.name}.new-", dir=parent))
        if exists:
            shutil.copymode(root, new)
            _mirror(root, new, set(changed) | set(remove))
        else:
            os.chmod(new, 0o777 & ~_umask())
        for relative in changed:
            destination = new / relative
            destination.parent.mkdir(parents=True, exist_ok=True)
            with open(destination, "wb") as stream:
                stream.write(files[relative].encode("utf-8"))
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(destination, 0o644)
        with _signals_held():
            if exists:
                aside = Path(tempfile.mkdtemp(prefix=f".{root.name}.old-", dir=parent))
                os.rename(root, aside)
            try:
                os.rename(new, root)
            except OSError:
                if aside is not None:
                    os.rename(aside, root)
                    aside = None
                raise
            new, swapped = None, True
    except OSError as error:
        where = error.filename or root
        raise OutputError(f"{where}: cannot write it ({describe(error)})") from None
    finally:
        if new is not None:
            shutil.rmtree(new, ignore_errors=True)
        # kept only where it holds the old folder and could not be put back (recover_folder)
        if aside is not None and (swapped or not any(aside.iterdir())):
            shutil.rmtree(aside, ignore_errors=True)
    return changed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

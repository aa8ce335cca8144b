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

import errno
import os
import tempfile
from pathlib import Path

__all__ = ["OutputError", "describe", "atomic_write", "write_files", "check_destination"]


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

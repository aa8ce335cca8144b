"""The one output layer of every command: each output path is checked before any work, and
all outputs of a run are written all or nothing.

A command declares its inputs and outputs first (:class:`Outputs`). Refused at once, with one
line naming the option: an empty path, a NUL in it, an existing folder (for a file), a device,
FIFO or socket (never replaced by a regular file), a folder that does not exist or cannot be
written, a path equal to one of the run's inputs (seam, scenario, robot file, comparator,
trajectory: the files that the run reads) or to another output of the same run. After the
work, each file is written to a temporary file in its destination's folder; only when every
output is complete are they renamed into place, one after another, so a refusal or an
interrupt never leaves one output replaced and another not. ``--save DIR`` is written as a
sibling folder and swapped in as a whole: the previous run's folder (recognised by its
:data:`SAVE_MARKER` file) goes away entirely, stale files included; a folder that hybrid8 did
not write is refused unless it is empty.

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> out = Outputs("demo", inputs={"input": folder / "in.csv"})
>>> (folder / "in.csv").write_text("t\\n")
2
>>> out.file("-o", folder / "in.csv")
Traceback (most recent call last):
...
hybrid8.app.output.OutputRefused: demo: -o ...in.csv is the input file itself; choose another output
>>> out.file("-o", folder / "out.csv")
>>> out.put("-o", "t\\n1\\n")
>>> out.commit()
>>> (folder / "out.csv").read_text()
't\\n1\\n'
"""
from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path

__all__ = ["OutputRefused", "Outputs", "SAVE_MARKER", "check_file_path", "describe"]

#: the file that marks a folder written by ``--save`` (it may be replaced as a whole)
SAVE_MARKER = ".hybrid8-save"


#: the commands whose outputs were committed in this process (an interrupt after that is
#: reported as such, not as "nothing was written")
COMMITTED: list = []


def _block_signals():
    import signal
    try:
        return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    except (AttributeError, ValueError, OSError):
        return None


def _unblock_signals(previous) -> None:
    import signal
    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class OutputRefused(ValueError):
    """An output that cannot or must not be written; one line naming the option and path."""


def describe(error: OSError) -> str:
    """A short reason for an OSError ('disk full', 'permission denied', ...)."""
    from ..generator.files import describe as short
    return short(error)


def _same(a: Path, b: Path) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b):
            return True
        return os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


def _inside(path: Path, folder: Path) -> bool:
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
        return True
    except (OSError, ValueError):
        return False


def _read_only(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except OSError:
        return False


def check_file_path(option: str, path, command: str = "hybrid8") -> Path:
    """The output file ``path`` of ``option`` as a Path, or OutputRefused: empty, NUL, a
    folder, a device, FIFO or socket, a missing or unwritable folder."""
    text = os.fspath(path)
    if text == "":
        raise OutputRefused(f"{command}: {option}: the path is empty")
    if "\0" in text:
        raise OutputRefused(f"{command}: {option}: the path contains a NUL character")
    path = Path(text)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as error:
        raise OutputRefused(f"{command}: {option} {path}: {describe(error)}") from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise OutputRefused(f"{command}: {option} {path}: is a directory")
        if not stat.S_ISREG(info.st_mode):
            raise OutputRefused(f"{command}: {option} {path}: not a regular file (a device, FIFO "
                                "or socket is not replaced; give a file path)")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputRefused(f"{command}: {option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):     # no probe file: the folder stays untouched
        reason = "read-only file system" if _read_only(folder) else "permission denied"
        raise OutputRefused(f"{command}: {option} {path}: cannot write in {folder} ({reason})")
    if len(path.name.encode()) > 200:
        raise OutputRefused(f"{command}: {option} {path.name[:40]}...: the file name is too long")
    return path


class Outputs:
    """The inputs and outputs of one run of ``command``. ``inputs``: label -> path of every
    file the run reads (None entries are skipped). Register outputs with :meth:`file` and
    :meth:`folder` before the work (each is checked at once), give their contents with
    :meth:`put` / :meth:`put_folder` (or stream into :meth:`stream`), then :meth:`commit`;
    :meth:`discard` (or leaving a ``with`` block by an exception) removes every temporary."""

    def __init__(self, command: str, inputs: dict | None = None):
        self.command = command
        self.inputs = {label: Path(p) for label, p in (inputs or {}).items()
                       if p is not None and os.fspath(p) not in ("", "-")}
        self.files: dict[str, Path] = {}
        self.folders: dict[str, Path] = {}
        self.data: dict[str, bytes] = {}
        self.trees: dict[str, dict] = {}
        self.streams: dict[str, tuple] = {}
        self.temporaries: list[Path] = []

    # -- declaring
    def _refuse(self, text: str):
        raise OutputRefused(f"{self.command}: {text}")

    def _against_others(self, option: str, path: Path, folder: bool):
        for label, source in self.inputs.items():
            if _same(path, source):
                self._refuse(f"{option} {path} is the {label} file itself; choose another output")
            if folder and _inside(source, path):
                self._refuse(f"{option} {path}: the {label} file {source} lies inside it "
                             "(the folder is replaced as a whole); choose another folder")
        for other, known in self.files.items():
            if _same(path, known):
                self._refuse(f"{option} and {other} name the same file {path}")
            if folder and _inside(known, path):
                self._refuse(f"{other} {known} lies inside {option} {path} (replaced as a whole)")
        for other, known in self.folders.items():
            if _same(path, known) or _inside(path, known):
                self._refuse(f"{option} {path} lies inside {other} {known} (replaced as a whole)")

    def file(self, option: str, path) -> None:
        """Declare the output file of ``option`` (None: not requested)."""
        if path is None:
            return
        try:
            target = check_file_path(option, path, self.command)
        except OutputRefused:
            raise
        self._against_others(option, target, folder=False)
        self.files[option] = target

    def folder(self, option: str, path) -> None:
        """Declare the output folder of ``option`` (None: not requested): it must be new, empty
        or a folder this option wrote before."""
        if path is None:
            return
        text = os.fspath(path)
        if text == "":
            self._refuse(f"{option}: the path is empty")
        if "\0" in text:
            self._refuse(f"{option}: the path contains a NUL character")
        target = Path(text)
        self._against_others(option, target, folder=True)
        if target.exists() or target.is_symlink():
            if target.is_symlink() or not target.is_dir():
                self._refuse(f"{option} {target}: not a directory (give a new or empty folder, or "
                             "the folder of an earlier run)")
            if any(target.iterdir()) and not (target / SAVE_MARKER).is_file():
                self._refuse(f"{option} {target}: the folder holds files that hybrid8 did not "
                             "write; give a new or empty folder (it is replaced as a whole)")
        parent = target.parent if str(target.parent) else Path(".")
        if not parent.is_dir():
            self._refuse(f"{option} {target}: the folder {parent} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            self._refuse(f"{option} {target}: cannot write in {parent} (permission denied)")
        self.folders[option] = target

    # -- contents
    def requested(self, option: str) -> bool:
        return option in self.files or option in self.folders

    def path(self, option: str) -> Path | None:
        return self.files.get(option) or self.folders.get(option)

    def put(self, option: str, data) -> None:
        """The whole content (text or bytes) of a declared file."""
        self.data[option] = data.encode("utf-8") if isinstance(data, str) else bytes(data)

    def put_folder(self, option: str, files: dict) -> None:
        """The files (relative path -> text) of a declared folder."""
        self.trees[option] = dict(files)

    def stream(self, option: str):
        """A binary file object to stream a declared file's content into (a temporary file
        beside the destination, renamed by :meth:`commit`)."""
        target = self.files[option]
        folder = target.parent if str(target.parent) else Path(".")
        try:
            descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part",
                                                     dir=folder)
        except OSError as error:
            self._refuse(f"{option} {target}: cannot write it ({describe(error)})")
        self.temporaries.append(Path(temporary))
        handle = os.fdopen(descriptor, "w+b")
        self.streams[option] = (handle, Path(temporary))
        return handle

    # -- writing
    def _write_temporary(self, option: str, target: Path, data: bytes) -> Path:
        folder = target.parent if str(target.parent) else Path(".")
        descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=folder)
        self.temporaries.append(Path(temporary))
        with os.fdopen(descriptor, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, 0o644)
        return Path(temporary)

    def _write_tree(self, option: str, target: Path, files: dict) -> Path:
        parent = target.parent if str(target.parent) else Path(".")
        temporary = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=parent))
        self.temporaries.append(temporary)
        for relative, text in sorted(files.items()):
            destination = temporary / relative
            if not _inside(destination, temporary):
                self._refuse(f"{option}: {relative} would lie outside the folder")
            destination.parent.mkdir(parents=True, exist_ok=True)
            destination.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
        (temporary / SAVE_MARKER).write_text(f"written by hybrid8 {self.command} {option}; "
                                             "replaced as a whole by the next run\n",
                                             encoding="utf-8")
        os.chmod(temporary, 0o755)
        return temporary

    def commit(self) -> None:
        """Write every output: all temporaries first, then the renames. OutputRefused names
        the output that could not be written (nothing renamed when a temporary failed)."""
        ready = []
        current = None
        try:
            for option, target in self.files.items():
                current = (option, target)
                if option in self.streams:
                    handle, temporary = self.streams.pop(option)
                    handle.flush()
                    os.fsync(handle.fileno())
                    handle.close()
                    os.chmod(temporary, 0o644)
                elif option in self.data:
                    temporary = self._write_temporary(option, target, self.data[option])
                else:
                    continue
                ready.append((temporary, target, False))
            for option, target in self.folders.items():
                current = (option, target)
                if option in self.trees:
                    ready.append((self._write_tree(option, target, self.trees[option]), target, True))
        except OSError as error:
            option, target = current
            self.discard()
            self._refuse(f"{option} {target}: cannot write it ({describe(error)})")
        blocked = _block_signals()          # the renames run as one step: no interrupt between them
        try:
            self._rename(ready)
            COMMITTED.append(self.command)
        finally:
            _unblock_signals(blocked)

    def _rename(self, ready) -> None:
        for temporary, target, is_folder in ready:
            try:
                if is_folder and target.exists():
                    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old",
                                                dir=target.parent if str(target.parent) else Path(".")))
                    os.rename(target, old / "previous")
                    os.rename(temporary, target)
                    shutil.rmtree(old, ignore_errors=True)
                else:
                    os.replace(temporary, target)
            except OSError as error:
                self.discard()
                self._refuse(f"{target}: cannot write it ({describe(error)})")
            self.temporaries.remove(temporary)
        self.temporaries = []

    def discard(self) -> None:
        """Remove every temporary file and folder of this run."""
        for handle, _ in self.streams.values():
            try:
                handle.close()
            except OSError:
                pass
        self.streams = {}
        for temporary in self.temporaries:
            try:
                if temporary.is_dir():
                    shutil.rmtree(temporary, ignore_errors=True)
                else:
                    temporary.unlink()
            except OSError:
                pass
        self.temporaries = []

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback):
        self.discard()
        return False

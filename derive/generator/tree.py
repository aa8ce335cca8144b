"""The generated tree of a robot: derive every program group, print, render; write it or
check it against a folder (``hybrid8 generate``, ``--check``).

>>> from hybrid8.robot import load_robot
>>> tree = generate_tree(load_robot())
>>> sorted(tree.files)[:3]
['c/CMakeLists.txt', 'c/h8_robot.c', 'c/h8_robot.h']
"""
from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import re
import signal
import threading
import time
from pathlib import Path

from ..robot import Robot, RobotFileError
from .emit import FoldedConstantError
from .files import OutputError, folder_lock, recover_folder, replace_folder
from .groups import GROUPS, derive_group, derive_order, group
from .render import GeneratedTree, print_program, render_printed, render_tree

__all__ = ["generate_tree", "write_tree", "check_tree", "generated_origin", "GeneratedTree",
           "OutputError"]


def _derive_and_print(kind: str, robot: Robot) -> tuple[str, list[dict], float, float, float]:
    """Derive the programs of group ``kind`` and print them (CSE, C and NumPy texts): the unit
    of work of :func:`generate_tree`, run in a worker process. Returns (kind, printed
    functions, derivation seconds, CSE and printing seconds, CPU seconds of both)."""
    start, cpu = time.perf_counter(), time.process_time()
    programs = derive_group(kind, robot)
    derived = time.perf_counter()
    printed = [print_program(program, robot.prefix) for program in programs]
    return (kind, printed, derived - start, time.perf_counter() - derived,
            time.process_time() - cpu)


def _refuse_constant(robot: Robot, kind: str, error: FoldedConstantError) -> RobotFileError:
    return RobotFileError(f"robot file {robot.source}: {group(kind).keys_of(error.function)}: {error} "
                          "(a product or near-cancellation of small values: make the "
                          "smallest of them 0 or larger)")


def generate_tree(robot: Robot, progress=None, jobs: int | None = None) -> GeneratedTree:
    """Derive every program of ``robot`` and render the generated tree (relative paths).

    The three groups (kinematics, dynamics, runtime-geometry kinematics) are derived and
    printed independently, in ``jobs`` worker processes (default: 2, or 1 where the machine
    has one core or cannot fork); each worker's result depends only on the robot, so the tree
    is the same for any ``jobs``. ``progress``: called with one line per finished stage.
    Raises :class:`hybrid8.robot.RobotFileError` (one line naming the keys) where a folded
    constant would lie outside float's normal range."""
    say = progress or (lambda message: None)
    start = time.perf_counter()
    if jobs is None:
        jobs = int(os.environ.get("HYBRID8_JOBS") or min(2, os.cpu_count() or 1))
    if jobs > 1 and ("fork" not in multiprocessing.get_all_start_methods()
                     or threading.active_count() > 1):
        jobs = 1             # no fork without fork, nor from a process running other threads
    order = derive_order()                                  # the longest first
    say(f"deriving and printing {', '.join(order)}"
        + (f" in {jobs} processes" if jobs > 1 else ""))
    results = {}

    def done(kind, printed, derive_seconds, print_seconds, cpu_seconds):
        results[kind] = (printed, derive_seconds, print_seconds)
        say(f"  {kind}: {len(printed)} functions, derived in {derive_seconds:.1f} s, CSE and "
            f"printing {print_seconds:.1f} s ({cpu_seconds:.1f} s CPU)")

    if jobs > 1:
        workers = _in_workers(order, robot, jobs)
        try:
            for kind, outcome in workers:
                if isinstance(outcome, FoldedConstantError):
                    raise _refuse_constant(robot, kind, outcome) from None
                done(*outcome)
        finally:
            workers.close()
    else:
        for kind in order:
            try:
                done(*_derive_and_print(kind, robot))
            except FoldedConstantError as error:
                raise _refuse_constant(robot, kind, error) from None
    printed = {g.name: results[g.name][0] for g in GROUPS}
    tree = render_printed(robot, printed)
    tree.seconds["derive"] = sum(r[1] for r in results.values())
    tree.seconds["cse"] = sum(r[2] for r in results.values())
    tree.seconds["wall"] = time.perf_counter() - start
    return tree


def _worker(kind: str, robot: Robot, connection) -> None:
    """A forked worker: send (kind, result or FoldedConstantError) and exit. An interrupt
    or termination ends it at once, silently (the parent reports it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        outcome = _derive_and_print(kind, robot)
    except FoldedConstantError as error:
        outcome = error
    except BaseException as error:                    # a bug: the parent raises it
        outcome = RuntimeError(f"{kind}: {type(error).__name__}: {error}")
    try:
        connection.send((kind, outcome))
        connection.close()
    except OSError:                                   # the parent is gone: nobody to tell
        pass


def _in_workers(order: list[str], robot: Robot, jobs: int):
    """Yield (kind, result of :func:`_derive_and_print` or its FoldedConstantError) for each
    group, derived in at most ``jobs`` forked processes at once. Whatever ends the caller
    (an exception, KeyboardInterrupt, a closed generator) kills and reaps the workers still
    running, so none is left behind and none outlives the command."""
    context = multiprocessing.get_context("fork")
    waiting, running = list(order), {}
    try:
        while waiting or running:
            while waiting and len(running) < jobs:
                kind = waiting.pop(0)
                receiver, sender = context.Pipe(duplex=False)
                process = context.Process(target=_worker, args=(kind, robot, sender), daemon=True)
                process.start()
                sender.close()
                running[receiver] = process
            for receiver in multiprocessing.connection.wait(list(running)):
                process = running.pop(receiver)
                try:
                    kind, outcome = receiver.recv()
                except EOFError:
                    process.join()
                    # killed by the signal that is interrupting this process too (Ctrl-C
                    # reaches the whole process group): let this process's own handler of
                    # that signal report it (KeyboardInterrupt, the caller's SIGTERM
                    # handler), not a bug
                    if process.exitcode in (-signal.SIGINT, -signal.SIGTERM):
                        signal.raise_signal(-process.exitcode)
                        time.sleep(0.5)            # the handler raises meanwhile
                    raise RuntimeError(f"a worker process of generate ended with status "
                                       f"{process.exitcode}") from None
                finally:
                    receiver.close()
                process.join()
                if isinstance(outcome, RuntimeError):
                    raise outcome
                yield kind, outcome
    finally:
        for receiver, process in running.items():
            if process.is_alive():
                process.kill()
            process.join()
            receiver.close()


#: The banner line that records the robot file a generated file came from.
_ORIGIN = re.compile(r"robot file (\S+) \(sha256 ([0-9a-f]{16})\)")


def generated_origin(path: Path) -> tuple[str, str] | None:
    """(robot file, sha256 prefix) named by the banner of a file hybrid8 generated, else None."""
    try:
        with open(path, "rb") as stream:
            head = stream.read(1024).decode("utf-8", "replace")
    except OSError:
        return None
    if "Generated by hybrid8" not in head:
        return None
    match = _ORIGIN.search(head)
    return (match.group(1), match.group(2)) if match else None


def _existing_files(out: Path) -> list[str]:
    if not out.is_dir():
        return []
    return sorted(path.relative_to(out).as_posix() for path in out.rglob("*")
                  if (path.is_file() or path.is_symlink()) and "__pycache__" not in path.parts
                  and not path.name.endswith(".part"))


def write_tree(tree: GeneratedTree, out: Path, robot: Robot, force: bool = False) -> list[str]:
    """Write the tree under ``out``, all files or none; return the relative paths that changed.

    Refuses (:class:`OutputError`, naming ``--force``) to replace code generated from another
    robot file (another file name in the banners: an edited version of the same file, whose
    hash has changed, is regenerated in place), or a file hybrid8 did not generate. Generated files of this robot that the tree
    no longer has (another prefix, say) are removed.

    The folder is replaced as a whole (:func:`hybrid8.generator.files.replace_folder`: never a
    mix of old and new files), under a lock (:func:`~hybrid8.generator.files.folder_lock`): a
    second run into the same folder waits for the first, then checks what it wrote."""
    out = Path(out)
    with folder_lock(out):
        try:
            recover_folder(out)
        except OSError as error:
            raise OutputError(f"{out}: cannot restore it from an interrupted run ({error})") from None
        return _write_locked(tree, out, robot, force)


def _write_locked(tree: GeneratedTree, out: Path, robot: Robot, force: bool) -> list[str]:
    stale = []
    for relative in _existing_files(out):
        origin = generated_origin(out / relative)
        if origin is None:
            if relative in tree.files and not force:
                raise OutputError(f"{out / relative}: not generated by hybrid8; refusing to "
                                  "overwrite it (use --force to replace it)")
            continue
        if origin[0] != robot.source and not force:
            raise OutputError(f"{out}: holds code generated from robot file {origin[0]} "
                              f"(sha256 {origin[1]}), not from {robot.source} (sha256 "
                              f"{robot.sha256[:16]}); choose another --out, or use --force to "
                              "replace it")
        if relative not in tree.files:
            stale.append(relative)
    return replace_folder(out, tree.files, remove=tuple(stale))


def check_tree(tree: GeneratedTree, out: Path) -> list[str]:
    """Relative paths under ``out`` that differ from ``tree`` (missing, changed, or extra files
    in the generated folders)."""
    problems = []
    for relative, text in sorted(tree.files.items()):
        path = out / relative
        if not path.exists():
            problems.append(f"{relative}: missing")
        elif path.read_text(encoding="utf-8") != text:
            problems.append(f"{relative}: differs from what the derivations give")
    if out.exists():
        for path in sorted(out.rglob("*")):
            relative = path.relative_to(out).as_posix()
            if path.is_file() and "__pycache__" not in relative and relative not in tree.files:
                origin = generated_origin(path)
                problems.append(f"{relative}: not produced by the generator" + (
                    " (a stale generated file: `hybrid8 generate` removes it)" if origin else
                    " (not a hybrid8 file: move it out of the generated folder)"))
    return problems

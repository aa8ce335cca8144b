"""The ``hybrid8`` command line: the parser (one module per command, registered in
:data:`COMMAND_MODULES`), the collected standard output and the exit statuses. Errors are one
line on stderr and a non-zero exit, never a traceback.

Adding a command: write ``app/cmd_NAME.py`` with ``add_parsers(subparsers, with_robot)`` (it
registers the subcommand and sets ``run``, a function of the parsed arguments returning the
exit status), put the work in a task function of :mod:`hybrid8.app.api` (no printing, a frozen
dataclass result), declare its outputs with :class:`hybrid8.app.output.Outputs`, and add the
module's name to :data:`COMMAND_MODULES` (docs/api.md).
"""
from __future__ import annotations

import argparse
import importlib
import io
import os
import signal
import sys

from .. import __version__
from ..robot import RobotFileError
from .common import _REAL_STDOUT, ROBOT_HELP, Parser, Terminated, UsageError

__all__ = ["main", "build_parser", "COMMAND_MODULES"]

#: the modules of the commands, in the order of ``hybrid8 --help``
COMMAND_MODULES = ("cmd_basic", "cmd_id", "cmd_workspace", "cmd_plan", "cmd_energy",
                   "cmd_identify", "cmd_export", "cmd_show", "cmd_sweep")


def known_errors() -> tuple:
    """The exception classes that are one-line refusals (exit status 2) in every command."""
    from .energy_scenario import ScenarioError
    from .export import ExportError
    from .identification import IdentificationError
    from .model import ModelError
    from .output import OutputRefused
    from .plan import PlanError
    from .plotting import PlotError
    from .sweep import SweepError
    from .trajectory_csv import TrajectoryError
    from .workspace import WorkspaceError
    return (UsageError, RobotFileError, OutputRefused, PlotError, ModelError, PlanError,
            WorkspaceError, ScenarioError, TrajectoryError, IdentificationError, ExportError,
            SweepError)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hybrid8", description="Symbolic derivation and code generation for "
                    "the 8-DOF hybrid manipulator (3-DOF parallel + 5-DOF serial).")
    parser.add_argument("--version", action="version", version=f"hybrid8 {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)

    def with_robot(p):
        p.add_argument("--robot", metavar="FILE", help=ROBOT_HELP)
        return p

    for name in COMMAND_MODULES:
        importlib.import_module(f"{__package__}.{name}").add_parsers(sub, with_robot)
    return parser


def _write_stdout(stream, text: str) -> str | None:
    """Write ``text`` to ``stream`` at once; None, or the reason it could not be written."""
    from .output import describe
    try:
        binary = getattr(stream, "buffer", None)
        if binary is None:
            stream.write(text)
            stream.flush()
            return None
        stream.flush()                 # in pieces: a reader that leaves early is always noticed
        data = text.encode(getattr(stream, "encoding", None) or "utf-8", "replace")
        for start in range(0, len(data), 1 << 16):
            binary.write(data[start:start + (1 << 16)])
            binary.flush()
        return None
    except BrokenPipeError:
        return "the reader closed the pipe"
    except OSError as error:
        return describe(error)


def _silence_stdout():
    """After a failed write: point file descriptor 1 at /dev/null so that the interpreter's
    final flush does not print a second error."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        pass


def _run(parser, argv) -> int:
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    for name, value in sorted(vars(args).items()):     # no path or value may hold a NUL
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and "\0" in v for v in values):
            option = name if name in ("seam", "scenario", "trajectory") else "--" + name.replace("_", "-")
            raise UsageError(f"{args.command}: {option}: the value contains a NUL character")
    return args.run(args)


def _terminate(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 ``generate --check`` found a
    difference, 2 an error reported in one line on stderr, 130 interrupted, 143 terminated).
    Whatever a command prints on standard output is collected and written once at the end, so
    an error leaves nothing half-printed; a failing write (a full disk, a closed pipe) is an
    error too."""
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:                                # not the main thread
        pass
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv) -> int:
    from .output import COMMITTED
    COMMITTED.clear()
    real = sys.stdout
    buffer = io.StringIO()
    _REAL_STDOUT.append(real)
    sys.stdout = buffer
    code = 2
    command = "hybrid8"
    try:
        try:
            parser = build_parser()
            if argv is None:
                argv = sys.argv[1:]
            command = next((a for a in argv if not a.startswith("-")), "hybrid8")
            code = _run(parser, argv)
        finally:
            sys.stdout = real
            _REAL_STDOUT.pop()
    except (KeyboardInterrupt, Terminated) as stop:
        from .output import COMMITTED
        what = "interrupted" if isinstance(stop, KeyboardInterrupt) else "terminated"
        done = ("after its output files were written (complete)" if COMMITTED
                else "nothing was written")
        print(f"hybrid8: {what}; {done}", file=sys.stderr)
        return 130 if isinstance(stop, KeyboardInterrupt) else 143
    except SystemExit as exit_:                      # --help, --version
        text = buffer.getvalue()
        problem = _write_stdout(real, text) if text else None
        if problem:
            print(f"hybrid8: cannot write to standard output ({problem})", file=sys.stderr)
            _silence_stdout()
            return 2
        return exit_.code if isinstance(exit_.code, int) else 0
    except Exception as error:
        if isinstance(error, known_errors()):
            text = " ".join(str(error).split("\n"))
            if isinstance(error, UsageError) or text.startswith(("hybrid8", f"{command}:")):
                print(text, file=sys.stderr)
            elif type(error).__name__ == "RobotFileError":
                print(f"hybrid8: {text}", file=sys.stderr)
            else:
                print(f"{command}: {text}", file=sys.stderr)
            return 2
        if isinstance(error, MemoryError):
            print(f"hybrid8 {command}: out of memory; use a coarser or smaller request",
                  file=sys.stderr)
            return 2
        if isinstance(error, OSError):               # a file-system error no command named
            from .output import describe
            where = f"{error.filename}: " if error.filename else ""
            print(f"hybrid8: {where}{describe(error)}", file=sys.stderr)
            return 2
        if os.environ.get("HYBRID8_DEBUG"):
            raise
        print(f"hybrid8: internal error ({type(error).__name__}: {error}); please report it "
              "(HYBRID8_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 3
    text = buffer.getvalue()
    if text:
        problem = _write_stdout(real, text)
        if problem:
            print(f"hybrid8: cannot write to standard output ({problem})", file=sys.stderr)
            _silence_stdout()
            return 2
    return code


if __name__ == "__main__":
    sys.exit(main())

"""``hybrid8 id``: a trajectory CSV streamed through the inverse dynamics, torques CSV out.

``hybrid8 id TRAJECTORY.csv [-o TORQUES.csv] [--plot FIG.png] [--mode 1|-1] [--quiet]
[--robot FILE]`` reads joint positions sampled in time, computes the actuator torques with the
generated NumPy dynamics of the robot (``id`` of ``generated/python/dynamics.py``, or of the
robot file given), and writes torques, actuator powers and the energy bookkeeping as CSV
(standard output without ``-o``). This is the computation behind the paper's Figs. 4-11
(torques along a trajectory) and Table III (consumed energy), for the robot file's masses. The input's robot record (``# hybrid8-robot:`` line) must name the
robot the command runs on; the output starts with the robot's own record.

Outputs are complete or absent (:mod:`hybrid8.app.output`): ``-o`` and ``--plot`` are checked
before any work and written to temporary files in their folders, renamed over the destinations
only when every row succeeded and the plot was rendered; standard output receives the CSV only
then (spooled to a temporary file meanwhile). An error or an interrupt leaves no partial file.

Standard error: notes about how the input was read (ignored columns, differentiated rates,
joint-limit warnings) always; a progress bar ``\\r[#####.....] 45%`` when stderr is a terminal
or the trajectory has more than 2000 rows; a closing summary (rows, time span, peak |torque|
per joint, consumed energy of the parallel robot and of the arm). ``--quiet`` silences the bar
and the summary, not the notes.

``--plot FIG.png``: a PNG (matplotlib, Agg backend) with four panels on a shared time axis:
parallel torques Q1..Q3, arm torques tau1..tau5, powers (per part and total), and cumulative
energy (E_total and E_consumed).
"""
from __future__ import annotations

import errno
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from .common import check_record, real_stdout, record_line, robot_of
from .output import Outputs, describe
from .plotting import render_id, require_matplotlib
from .trajectory import _Engine
from .trajectory_csv import (JOINTS, OUTPUT_COLUMNS, TORQUE_COLUMNS, TrajectoryError, _guard_read,
                             _open_trajectory, _Reader, format_rows_bytes)

__all__ = ["command_id", "add_parsers", "PROGRESS_MIN_ROWS"]

PROGRESS_MIN_ROWS = 2000


class _Progress:
    """``\\r[#####.....] 45%`` on a stream; silent when disabled."""

    def __init__(self, stream, enabled: bool, width: int = 30):
        self.stream, self.enabled, self.width, self.shown = stream, enabled, width, -1

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        percent = int(100 * fraction)
        if percent == self.shown:
            return
        self.shown = percent
        filled = int(round(self.width * fraction))
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}%")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


class _Limits:
    """Counts rows outside the joint limits; warns once, at the first."""

    def __init__(self, robot, note):
        self.robot, self.note = robot, note
        self.limits = np.radians(np.array(robot.joint_limits_deg))
        self.count = 0
        self.warned = False

    def __call__(self, q, lines):
        outside = (q < self.limits[:, 0] - 1e-12) | (q > self.limits[:, 1] + 1e-12)
        if not outside.any():
            return
        rows = np.flatnonzero(outside.any(axis=1))
        self.count += rows.size
        if self.warned:
            return
        self.warned = True
        k = rows[0]
        j = int(np.flatnonzero(outside[k])[0])
        lo, hi = self.robot.joint_limits_deg[j]
        text = (f"warning: rows outside the joint limits of robot '{self.robot.name}' "
                f"(first: line {lines[k]}, {JOINTS[j]} = {math.degrees(q[k, j]):.6g} deg, "
                f"limits [{lo:g}, {hi:g}] deg); torques are computed anyway")
        if np.abs(q).max() > 2.0 * math.pi + 1e-9:
            text += "; angles are read in radians: are these degrees?"
        self.note(text)


def _keep_freed_memory() -> None:
    """Ask glibc's malloc to reuse freed blocks of up to 32 MB instead of returning them to the
    system: the stream allocates the same few-MB buffers block after block, and without this
    each one costs fresh page faults (measured: 886 000 minor faults and 1.7 s of system time
    per 1e6 rows, against 30 000 and 0.4 s). The command's process only; a no-op elsewhere."""
    try:
        import ctypes
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
    mallopt(M_MMAP_THRESHOLD, 32 << 20)
    mallopt(M_TRIM_THRESHOLD, 64 << 20)


def command_id(robot, args, stdout=None) -> int:
    """``hybrid8 id``: stream ``args.trajectory`` through the dynamics; write the torque CSV to
    ``args.output`` (or ``stdout``), the PNG to ``args.plot`` when given, all or nothing; notes,
    progress and the summary on stderr. Returns 0; raises :class:`TrajectoryError` for bad
    input, :class:`hybrid8.app.output.OutputRefused` for outputs that cannot be written."""
    err = sys.stderr
    stdout = stdout if stdout is not None else sys.stdout
    quiet = bool(getattr(args, "quiet", False))
    output = getattr(args, "output", None)
    plot = getattr(args, "plot", None)
    mode = getattr(args, "mode", None)
    outputs = Outputs("id", inputs={"trajectory": args.trajectory,
                                    "robot": getattr(args, "robot", None)})
    outputs.file("-o", output)
    outputs.file("--plot", plot)
    if plot is not None:
        require_matplotlib("--plot")

    held = []          # notes wait until the first block went through: an error comes alone

    def note(message):
        if held is not None:
            held.append(message)
        else:
            print(message, file=err)

    def release():
        nonlocal held
        if held:
            err.write("".join(m + "\n" for m in held))
        held = None

    stream, name, size, close = _open_trajectory(args.trajectory)
    _keep_freed_memory()
    sink = None
    try:
        reader = _Reader(stream, name, size)
        _guard_read(name, reader, reader.header)
        if not getattr(args, "other_robot", False):
            check_record(reader.record, robot, name,
                         given=getattr(args, "robot", None) is not None)
        if reader.ignored:
            note(f"note: {name}: ignoring column(s) {', '.join(reader.ignored)} "
                 "(not used by hybrid8 id)")
        if not reader.has_dq and not reader.has_ddq:
            note(f"note: {name} has no rate columns: velocities differentiated from the positions "
                 "(numpy.gradient, edge_order=2), accelerations by 4-point second differences; "
                 "both second-order accurate in the time step")
        elif not reader.has_dq:
            note(f"note: {name} has accelerations but no velocities: velocities differentiated "
                 "from the positions (numpy.gradient, edge_order=2, second-order accurate)")
        elif not reader.has_ddq:
            note(f"note: {name} has velocities but no accelerations: accelerations differentiated "
                 "from the velocities (numpy.gradient, edge_order=2, second-order accurate)")
        sink = outputs.stream("-o") if output else tempfile.SpooledTemporaryFile(
            max_size=32 << 20, mode="w+b")
        engine = _Engine(robot, mode=mode, has_dq=reader.has_dq, has_ddq=reader.has_ddq,
                         source=name, note=note)
        limits = _Limits(robot, lambda message: print(message, file=err))   # not held
        bar = _Progress(err, False)
        tty = hasattr(err, "isatty") and err.isatty()
        kept = [] if plot else None
        summary = {"rows": 0, "t0": None, "t1": None, "peak": np.zeros(8)}

        def consume(out):
            if out is None:
                return
            table = np.column_stack([out["t"], out["tau"], out["power"], out["P_total"],
                                     out["E_total"], out["E_consumed"]])
            if not np.isfinite(table).all():
                r, c = np.argwhere(~np.isfinite(table))[0]
                line = int(out["lines"][r])
                raise TrajectoryError(f"{name}, line {line}: {OUTPUT_COLUMNS[c]} is not finite "
                                      "(the rates overflow: time steps too small or angles "
                                      "too large?)")
            sink.write(format_rows_bytes(table))
            summary["rows"] += len(out["t"])
            summary["t0"] = out["t"][0] if summary["t0"] is None else summary["t0"]
            summary["t1"] = out["t"][-1]
            summary["peak"] = np.maximum(summary["peak"], np.abs(out["tau"]).max(axis=0))
            if kept is not None:
                kept.append({"t": out["t"], "tau": out["tau"],
                             "power_parallel": out["power"][:, :3].sum(axis=1),
                             "power_arm": out["power"][:, 3:].sum(axis=1),
                             "P_total": out["P_total"], "E_total": out["E_total"],
                             "E_consumed": out["E_consumed"],
                             "consumed_parallel": out["E_consumed_joint"][:, :3].sum(axis=1),
                             "consumed_arm": out["E_consumed_joint"][:, 3:].sum(axis=1)})

        try:
            sink.write(record_line(robot).encode("utf-8"))
            sink.write((",".join(OUTPUT_COLUMNS) + "\n").encode("ascii"))
            blocks = reader.blocks()
            while True:
                block = _guard_read(name, reader, lambda: next(blocks, None))
                if block is None:
                    break
                t, q, dq, ddq, lines = block
                limits(q, lines)
                consume(engine.feed(t, q, dq, ddq, lines))
                if held is not None and engine.emitted:
                    release()
                if not quiet and not bar.enabled and (tty or reader.rows > PROGRESS_MIN_ROWS):
                    bar.enabled = True
                fraction = reader.fraction
                bar(0.99 * fraction if fraction is not None else 0.0)
            consume(engine.finish())
            release()
            bar(1.0)
        except OSError as error:            # writing the spool or the temporary file
            where = f"-o {output}" if output else "standard output (its temporary spool)"
            raise TrajectoryError(f"{where}: cannot write it ({_describe(error)})") from None
        finally:
            bar.close()
        if plot:
            data = {key: np.concatenate([part[key] for part in kept]) for key in kept[0]}
            outputs.put("--plot", render_id(data, title=f"hybrid8 id: {Path(name).name}, "
                                                         f"robot '{robot.name}'"))
        try:
            outputs.commit()              # everything computed and rendered: write, then rename
        except OSError as error:
            raise TrajectoryError(f"cannot write the output ({_describe(error)})") from None
        if not output:
            sink.seek(0)
            try:
                binary = getattr(stdout, "buffer", None)
                if binary is not None:
                    stdout.flush()
                    shutil.copyfileobj(sink, binary, 1 << 20)
                    binary.flush()
                else:
                    for piece in iter(lambda: sink.read(1 << 20), b""):
                        stdout.write(piece.decode("utf-8"))
                stdout.flush()
            except BrokenPipeError:
                raise TrajectoryError("cannot write to standard output (the reader closed the "
                                      "pipe)") from None
            except OSError as error:
                raise TrajectoryError(f"cannot write to standard output ({describe(error)})") from None
    finally:
        if close:
            stream.close()
        if sink is not None and not output:
            try:
                sink.close()
            except OSError:
                pass
        outputs.discard()

    if not quiet:
        n = summary["rows"]
        t0, t1 = summary["t0"], summary["t1"]
        consumed = engine.E_joint
        print(f"hybrid8 id: {n} rows, t = {t0:.6g} .. {t1:.6g} s ({t1 - t0:.6g} s), "
              f"robot '{robot.name}'" + (f", wrote {output}" if output else "")
              + (f" and {plot}" if plot else ""), file=err)
        if limits.count:
            print(f"  {limits.count} row(s) outside the joint limits", file=err)
        print("  peak |torque| (N m): " + "  ".join(f"{c} {v:.4g}" for c, v in
                                                   zip(TORQUE_COLUMNS, summary["peak"])), file=err)
        print(f"  consumed energy (J; positive actuator power only, absorbed energy not recovered): "
              f"parallel {consumed[:3].sum():.6g}, arm {consumed[3:].sum():.6g}, "
              f"total {consumed.sum():.6g}; net E_total {engine.E_total:.6g}", file=err)
    return 0


def _describe(error: OSError) -> str:
    return "file too large" if error.errno == errno.EFBIG else describe(error)


def cmd_id(args) -> int:
    return command_id(robot_of(args), args, stdout=real_stdout())


def add_parsers(sub, with_robot) -> None:
    """Register ``hybrid8 id``."""
    d = with_robot(sub.add_parser("id", help="inverse dynamics along a trajectory (CSV in, CSV out)"))
    d.add_argument("trajectory", metavar="TRAJECTORY.csv",
                   help="columns t (s), phi1..phi3, theta1..theta5 (rad); optional dphi*, dtheta* "
                        "(rad/s), ddphi*, ddtheta* (rad/s^2); - reads standard input")
    d.add_argument("-o", "--output", metavar="TORQUES.csv",
                   help="output CSV: t (s), torques (N m), powers (W), energies (J) (default: "
                        "standard output)")
    d.add_argument("--plot", metavar="FIG.png", help="write a PNG plot of torques (N m), powers (W) "
                   "and energies (J)")
    d.add_argument("--mode", type=int, choices=(1, -1), default=None,
                   help="assembly mode at the first row (1: larger platform height, -1: smaller; "
                        "no unit; default: the robot file's); then followed by continuity")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument("--other-robot", action="store_true",
                   help="accept a trajectory whose robot record names another robot (e.g. to "
                        "simulate a unit whose masses differ from the file it was made with)")
    d.set_defaults(run=cmd_id)

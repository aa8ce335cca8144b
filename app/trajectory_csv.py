"""Trajectory CSV files: reading ``hybrid8 id``'s input (streamed block by block, every value
checked) and writing joint trajectories and ``id``'s output.

Input CSV
    * The first row that is not blank and not a comment is the header; lines whose first
      non-blank character is ``#`` are comments, blank lines are skipped. UTF-8 (a BOM is
      accepted); ``-`` reads standard input.
    * Required columns: ``t`` (s), ``phi1 phi2 phi3`` (parallel actuators) and
      ``theta1 .. theta5`` (arm joints), angles in **radians**, names exact (case-sensitive).
    * Optional rate columns: ``dphi1..3`` and ``dtheta1..5`` (rad/s), ``ddphi1..3`` and
      ``ddtheta1..5`` (rad/s^2). Each set (the 8 velocities, the 8 accelerations) is all or
      nothing: a partial set is an error that lists the missing names, because mixing given and
      differentiated rates across joints is almost always a misspelt column. A missing set is
      differentiated from the next lower one that is there: velocities from the positions;
      accelerations from the given velocities when they are there (one differentiation),
      otherwise from the positions. One line on stderr says what was differentiated and how.
    * Other columns are ignored (they need not be numeric), with a note on stderr naming them.
    * Errors name the file, the line number (1-based, comments and blank lines counted) and the
      column: missing columns (all listed), a duplicated column, a row with a different number of
      fields than the header, a non-numeric or non-finite value, time not strictly increasing
      (both lines named), no data rows, fewer than 5 rows when something must be
      differentiated, and the trajectory checks below. The command then exits with status 2
      and writes nothing (no ``-o`` file, no plot, nothing on standard output).
    * A warning (not an error) when rows lie outside the joint limits of the robot file; it says
      so when the values look like degrees.


Output CSV: the header row, then one row per input row, every value written as the shortest
decimal text that reads back to the same double (``orjson``'s float formatting when it is
installed, else Python's ``repr``: the same digits, the exponent may be spelt differently)
    * ``t`` (s, as read); ``Q1 Q2 Q3``, the parallel actuator torques (the paper's Q4..Q6), and
      ``tau1 .. tau5``, the arm joint torques, N m;
    * ``P_Q1 .. P_Q3, P_tau1 .. P_tau5``: actuator powers, torque x joint rate, W (positive when
      the actuator delivers work to the robot); ``P_total``, their sum, W;
    * ``E_total``: cumulative trapezoidal integral of ``P_total`` from the first sample, J,
      signed: without external forces it equals the change of the robot's kinetic plus
      potential energy (checked by the tests to integration accuracy);
    * ``E_consumed``: cumulative trapezoidal integral of ``sum_i max(P_i, 0)``, J: the energy the
      actuators deliver, the measure the paper's Table III compares. Energy that an actuator
      absorbs (negative power, braking) is counted as lost, not regenerated, and no joint's
      surplus pays for another's demand; friction and motor losses are not modelled.

"""
from __future__ import annotations

import csv
import io
import itertools
import os
import re
import sys
from dataclasses import dataclass, field

import numpy as np

from .record import parse_record, record_line

try:  # the fast shortest-round-trip float formatter (optional)
    import orjson as _orjson
except ImportError:  # pragma: no cover - depends on the environment
    _orjson = None

__all__ = ["TrajectoryError", "Trajectory", "read_csv", "write_csv", "format_rows",
           "format_rows_bytes", "JOINTS", "INPUT_COLUMNS", "VELOCITY_COLUMNS",
           "ACCELERATION_COLUMNS", "TORQUE_COLUMNS", "POWER_COLUMNS", "OUTPUT_COLUMNS",
           "MIN_ROWS_TO_DIFFERENTIATE", "CHUNK_ROWS", "joints_csv_text"]

PARALLEL_JOINTS = ("phi1", "phi2", "phi3")
ARM_JOINTS = ("theta1", "theta2", "theta3", "theta4", "theta5")
JOINTS = PARALLEL_JOINTS + ARM_JOINTS
INPUT_COLUMNS = ("t",) + JOINTS
VELOCITY_COLUMNS = tuple("d" + j for j in JOINTS)
ACCELERATION_COLUMNS = tuple("dd" + j for j in JOINTS)
TORQUE_COLUMNS = ("Q1", "Q2", "Q3", "tau1", "tau2", "tau3", "tau4", "tau5")
POWER_COLUMNS = tuple("P_" + c for c in TORQUE_COLUMNS)
OUTPUT_COLUMNS = ("t",) + TORQUE_COLUMNS + POWER_COLUMNS + ("P_total", "E_total", "E_consumed")

MIN_ROWS_TO_DIFFERENTIATE = 5
#: rows per block of the stream (the generated NumPy is fastest on blocks that fit the cache)
CHUNK_ROWS = 8192


class TrajectoryError(ValueError):
    """A trajectory that cannot be processed; the message names the line (or sample) and the
    reason. The command line prints it as one line and exits with status 2."""


@dataclass
class Trajectory:
    """A trajectory read from a CSV file: times (n,) s, positions q (n, 8) rad, the rates dq and
    ddq (n, 8) or None when not in the file, the file line of each row (n,), the ignored
    columns, and the file's display name."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray | None
    ddq: np.ndarray | None
    lines: np.ndarray
    source: str
    ignored: list[str] = field(default_factory=list)
    record: dict | None = None       #: the robot record of the file (name, file, sha256) or None


def _time_order_error(t, at, previous) -> str | None:
    """The message for the first sample of ``t`` (n,) whose time is not greater than the one
    before it, or None: ``at(k)`` names sample k, ``previous(k)`` the sample before it."""
    steps = np.diff(t)
    if not (steps <= 0).any():
        return None
    k = int(np.argmax(steps <= 0)) + 1
    return (f"{at(k)}: t = {float(t[k])!r} s is not greater than t = {float(t[k - 1])!r} s on "
            f"{previous(k - 1)} (time must increase strictly)")



# --- CSV text ---------------------------------------------------------------------------------

def format_rows(table) -> str:
    """CSV text of the finite (m, k) float array ``table``, one line per row, each value the
    shortest decimal text that reads back to the same double."""
    return format_rows_bytes(table).decode("ascii")


def format_rows_bytes(table) -> bytes:
    """:func:`format_rows` as ASCII bytes (the fast path of the command)."""
    table = np.ascontiguousarray(table, dtype=np.float64)
    if table.shape[0] == 0:
        return b""
    if _orjson is not None:
        # b"[[a,b],[c,d]]": the comma after each row's "]" becomes a newline, brackets go
        text = np.frombuffer(_orjson.dumps(table, option=_orjson.OPT_SERIALIZE_NUMPY),
                             dtype=np.uint8).copy()
        closes = np.flatnonzero(text == 93)                 # "]": row ends, then the outer one
        text[closes[:-2] + 1] = 10
        return text.tobytes().translate(None, b"[]") + b"\n"
    return (repr(table.tolist())[2:-2].replace("], [", "\n").replace(", ", ",") + "\n").encode("ascii")


def _write_rows(stream, columns, table, progress=None) -> None:
    stream.write(",".join(columns) + "\n")
    block = CHUNK_ROWS
    for start in range(0, len(table), block):
        stream.write(format_rows(table[start:start + block]))
        if progress is not None:
            progress(min(len(table), start + block) / len(table))


def write_csv(path, t, q, dq=None, ddq=None, *, comment: str | None = None, robot=None) -> None:
    """Write a trajectory CSV that ``hybrid8 id`` reads: columns t, phi1..3, theta1..5 and,
    when given, the velocity and acceleration columns (rad, rad/s, rad/s^2; full precision);
    ``comment`` (lines of text) goes first as ``#`` lines. Written atomically (a temporary file
    renamed when complete); TrajectoryError names the path when it cannot be written."""
    from ..generator.files import OutputError, atomic_write
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    parts, columns = [t, np.asarray(q, dtype=float)], list(INPUT_COLUMNS)
    if dq is not None:
        parts.append(np.asarray(dq, dtype=float))
        columns += VELOCITY_COLUMNS
    if ddq is not None:
        parts.append(np.asarray(ddq, dtype=float))
        columns += ACCELERATION_COLUMNS
    table = np.hstack(parts)
    stream = io.StringIO()
    if robot is not None:
        stream.write(record_line(robot))
    if comment:
        stream.write("".join(f"# {line}".rstrip() + "\n" for line in comment.splitlines()))
    _write_rows(stream, columns, table)
    try:
        atomic_write(path, stream.getvalue(), "trajectory file")
    except OutputError as error:
        raise TrajectoryError(str(error)) from None


def joints_csv_text(t, q, dq, ddq, comment: str | None = None, robot=None) -> str:
    """The CSV text ``hybrid8 id`` reads: the robot record line (when ``robot`` is given), the
    ``comment`` lines, then t, q, dq, ddq at full precision (``repr``)."""
    columns = INPUT_COLUMNS + VELOCITY_COLUMNS + ACCELERATION_COLUMNS
    table = np.column_stack([t, q, dq, ddq])
    head = record_line(robot) if robot is not None else ""
    head += "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    line = ",".join(["%r"] * len(columns)) + "\n"
    return head + ",".join(columns) + "\n" + "".join(line % tuple(r) for r in table.tolist())


# --- CSV in -------------------------------------------------------------------------------------

_BLANK_LINE = re.compile(r"\n[ \t\r\f\v]*\n")


class _Reader:
    """Reads a trajectory CSV block by block: ``header()`` parses up to the header row, then
    ``blocks()`` yields (t, q, dq, ddq, lines) of up to CHUNK_ROWS rows, every value checked.
    ``fraction`` is the share of the file read so far (None for standard input)."""

    def __init__(self, stream, name: str, size: int | None = None):
        self.stream, self.name, self.size = stream, name, size
        self.line_number = 0
        self.consumed = 0
        self.last_t = None
        self.last_t_line = None
        self.rows = 0
        self.record = None           # the robot record line before the header, if any

    @property
    def fraction(self):
        if not self.size:
            return None
        return min(1.0, self.consumed / self.size)

    def _lines(self, count):
        lines = list(itertools.islice(self.stream, count))
        self.consumed += sum(map(len, lines))
        return lines

    def header(self):
        name = self.name
        while True:
            lines = self._lines(1)
            if not lines:
                raise TrajectoryError(f"{name}: no header row (expected the columns "
                                      f"{', '.join(INPUT_COLUMNS)})")
            self.line_number += 1
            text = lines[0]
            if self.line_number == 1:
                text = text.lstrip("\ufeff")
            if not text.strip() or text.lstrip().startswith("#"):
                record = parse_record(text)
                if record is not None and self.record is None:
                    self.record = record
                continue
            row = next(csv.reader([text]))
            if not any(cell.strip() for cell in row):
                continue
            break
        header = [cell.strip().lstrip("\ufeff") for cell in row]
        header_line = self.line_number
        where = {}
        for k, column in enumerate(header):
            if column in where:
                raise TrajectoryError(f"{name}, line {header_line}: column {column!r} appears twice "
                                      f"(columns {where[column] + 1} and {k + 1})")
            where.setdefault(column, k)
        missing = [c for c in INPUT_COLUMNS if c not in where]
        if missing:
            lower = {c.lower(): c for c in header}
            hints = [f"{lower[c.lower()]!r} for {c!r}" for c in missing if c.lower() in lower]
            hint = f"; names are case-sensitive (found {', '.join(hints)})" if hints else ""
            raise TrajectoryError(f"{name}, line {header_line}: missing column(s) {', '.join(missing)} "
                                  f"(the header has {', '.join(header) or 'nothing'}){hint}")
        sets = {}
        for label, columns in (("velocity", VELOCITY_COLUMNS), ("acceleration", ACCELERATION_COLUMNS)):
            present = [c for c in columns if c in where]
            if present and len(present) < len(columns):
                absent = [c for c in columns if c not in where]
                raise TrajectoryError(
                    f"{name}, line {header_line}: incomplete set of {label} columns: "
                    f"{', '.join(present)} given, {', '.join(absent)} missing (give all "
                    f"{len(columns)} or none; missing sets are differentiated)")
            sets[label] = bool(present)
        self.has_dq, self.has_ddq = sets["velocity"], sets["acceleration"]
        self.used = list(INPUT_COLUMNS) + (list(VELOCITY_COLUMNS) if self.has_dq else []) + (
            list(ACCELERATION_COLUMNS) if self.has_ddq else [])
        self.ignored = [c for c in header if c not in self.used]
        self.index = [where[c] for c in self.used]
        self.width = len(header)
        self.header_line = header_line

    def blocks(self):
        while True:
            raw = self._lines(CHUNK_ROWS)
            if not raw:
                break
            first = self.line_number + 1
            self.line_number += len(raw)
            joined = "".join(raw)
            if ("#" not in joined and not _BLANK_LINE.search(joined) and raw[0].strip()
                    and raw[-1].strip()):
                kept, numbers = raw, np.arange(first, first + len(raw))
            else:
                kept, numbers = [], []
                for offset, text in enumerate(raw):
                    stripped = text.strip()
                    if not stripped or stripped[0] == "#":
                        continue
                    kept.append(text)
                    numbers.append(first + offset)
            if not len(kept):
                continue
            values = self._parse_fast(kept, joined if kept is raw else None)
            if values is None:
                values, numbers = self._parse_slow(kept, numbers)
                if values is None:
                    continue
            numbers = np.asarray(numbers)
            self._check_values(values, numbers)
            self.rows += len(numbers)
            q = values[:, 1:9]
            rest = values[:, 9:]
            dq = ddq = None
            if self.has_dq:
                dq, rest = rest[:, :8], rest[:, 8:]
            if self.has_ddq:
                ddq = rest[:, :8]
            yield values[:, 0], q, dq, ddq, numbers
        if self.rows == 0:
            raise TrajectoryError(f"{self.name}: no data rows after the header (line {self.header_line})")

    def _parse_fast(self, kept, joined=None):
        """The block by numpy's C parser, or None when any line needs the careful parser
        (quotes, a different field count, a value numpy does not read)."""
        commas = self.width - 1
        if joined is not None:
            if '"' in joined or joined.count(",") != commas * len(kept):
                return None
        elif any(text.count(",") != commas or '"' in text for text in kept):
            return None
        try:
            with np.errstate(all="ignore"):
                values = np.loadtxt(kept, delimiter=",", dtype=np.float64, usecols=self.index,
                                    ndmin=2, comments=None, encoding=None)
        except (ValueError, TypeError):
            return None
        if values.shape != (len(kept), len(self.index)):
            return None
        return values

    def _parse_slow(self, kept, numbers):
        """The csv module and float() per cell: exact error messages (line and column)."""
        rows, lines = [], []
        for text, number in zip(kept, numbers):
            row = next(csv.reader([text]))
            if not row or not any(cell.strip() for cell in row):
                continue
            if len(row) != self.width:
                raise TrajectoryError(f"{self.name}, line {number}: {len(row)} field(s), but the "
                                      f"header (line {self.header_line}) has {self.width} column(s)")
            cells = []
            for k in self.index:
                cell = row[k]
                try:
                    x = float(cell)
                except ValueError:
                    raise TrajectoryError(f"{self.name}, line {number}, column {self.used[len(cells)]}: "
                                          f"{cell.strip()!r} is not a number") from None
                cells.append(x)
            rows.append(cells)
            lines.append(number)
        if not rows:
            return None, None
        return np.array(rows, dtype=np.float64), lines

    def _check_values(self, values, numbers):
        finite = np.isfinite(values)
        if not finite.all():
            r, k = np.argwhere(~finite)[0]
            raise TrajectoryError(f"{self.name}, line {numbers[r]}, column {self.used[k]}: "
                                  f"{values[r, k]!r} is not a finite number")
        t = values[:, 0]
        if self.last_t is not None:
            t = np.concatenate([[self.last_t], t])
            lines = np.concatenate([[self.last_t_line], numbers])
        else:
            lines = numbers
        error = _time_order_error(t, lambda k: f"{self.name}, line {lines[k]}, column t",
                                  lambda k: f"line {lines[k]}")
        if error:
            raise TrajectoryError(error)
        self.last_t, self.last_t_line = float(values[-1, 0]), int(numbers[-1])


def _open_trajectory(path, stdin=None):
    """(text stream, display name, size in characters or None, needs closing)."""
    name = "<stdin>" if str(path) == "-" else str(path)
    if str(path) == "-":
        return (stdin if stdin is not None else sys.stdin), name, None, False
    if str(path) == "":
        raise TrajectoryError("the trajectory path is empty")
    try:
        if os.path.isdir(path):
            raise TrajectoryError(f"cannot read {name}: is a directory")
        stream = open(path, newline="", encoding="utf-8-sig")
        size = os.fstat(stream.fileno()).st_size
    except OSError as error:
        raise TrajectoryError(f"cannot read {name}: {error.strerror or error}") from None
    return stream, name, size, True


def _guard_read(name, reader, action):
    try:
        return action()
    except OSError as error:
        raise TrajectoryError(f"cannot read {name}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise TrajectoryError(f"{name}: not UTF-8 text (after line {reader.line_number}: "
                              f"{error.reason})") from None
    except csv.Error as error:
        raise TrajectoryError(f"{name}: not a readable CSV file ({error})") from None


def read_csv(path, *, stdin=None) -> Trajectory:
    """Read a whole trajectory CSV (format: the module docstring); ``-`` is standard input.
    Raises :class:`TrajectoryError` naming the file, line and column of the first problem."""
    stream, name, size, close = _open_trajectory(path, stdin)
    try:
        reader = _Reader(stream, name, size)
        _guard_read(name, reader, reader.header)
        blocks = _guard_read(name, reader, lambda: list(reader.blocks()))
    finally:
        if close:
            stream.close()
    t, q, dq, ddq, lines = (np.concatenate([b[i] for b in blocks]) if blocks[0][i] is not None
                            else None for i in range(5))
    if (dq is None or ddq is None) and len(t) < MIN_ROWS_TO_DIFFERENTIATE:
        raise TrajectoryError(f"{name}, line {lines[-1]}: only {len(t)} data row(s); at least "
                              f"{MIN_ROWS_TO_DIFFERENTIATE} are needed to differentiate the rates "
                              "(or give the dphi*/dtheta* and ddphi*/ddtheta* columns)")
    return Trajectory(t=t, q=q, dq=dq, ddq=ddq, lines=lines, source=name, ignored=reader.ignored,
                      record=reader.record)

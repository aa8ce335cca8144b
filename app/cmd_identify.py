"""``hybrid8 excite`` and ``hybrid8 identify``: the adapters of
:func:`hybrid8.app.identification.excite` and :func:`~hybrid8.app.identification.identify`
(the method: docs/dynamics.md).

``hybrid8 excite -o TRAJ.csv [--duration S] [--harmonics N] [--rate HZ] [--seed N]
[--candidates N] [--leg-span DEG] [--json] [--robot FILE]`` writes an excitation trajectory
(positions, rates and accelerations; ready for ``hybrid8 id`` and for a real robot).

``hybrid8 identify DATA.csv [--torques TORQUES.csv] [--json] [--save-robot OUT.toml]
[--name NAME] [--robot FILE]``: DATA.csv has the columns ``hybrid8 id`` reads and the measured
torques ``Q1..Q3, tau1..tau5`` (N m), or the torques come from ``--torques`` (the output of
``hybrid8 id``: its rows the trajectory's, in order, the same times).
"""
from __future__ import annotations

import csv
import json
import math

import numpy as np

from .common import check_record, robot_of
from .differentiate import acceleration, velocity
from .identification import (IdentificationError, excite, identify, robot_file_text,
                             standard_from_base)
from .output import Outputs
from .trajectory_csv import TORQUE_COLUMNS, joints_csv_text, read_csv

__all__ = ["add_parsers", "IdentificationDataError"]

MAX_EXCITATION_SAMPLES = 2_000_000


class IdentificationDataError(IdentificationError):
    """Identification data that cannot be used; one line naming the file, line and column."""


def _torques(path, trajectory, option: str) -> np.ndarray:
    """(n, 8) measured torques of the rows of ``trajectory`` read from ``path`` (columns
    TORQUE_COLUMNS, by name; comment lines skipped; the times must be the trajectory's)."""
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            rows = [(number, row) for number, row in enumerate(csv.reader(stream), start=1)
                    if row and not row[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise IdentificationDataError(f"{option} {path}: cannot be read ({error})") from None
    if not rows:
        raise IdentificationDataError(f"{option} {path}: no header row")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    duplicated = sorted({h for h in header if header.count(h) > 1})
    if duplicated:
        raise IdentificationDataError(f"{path}, line {header_line}: duplicated column(s) "
                                      f"{', '.join(duplicated)}")
    missing = [c for c in ("t",) + TORQUE_COLUMNS if c not in header]
    if missing:
        raise IdentificationDataError(f"{path}, line {header_line}: missing column(s) "
                                      f"{', '.join(missing)} (measured torques, N m)")
    index = [header.index(c) for c in ("t",) + TORQUE_COLUMNS]
    data = rows[1:]
    if len(data) != len(trajectory.t):
        raise IdentificationDataError(f"{path}: {len(data)} data rows, the trajectory has "
                                      f"{len(trajectory.t)}")
    out = np.empty((len(data), 9))
    for k, (number, row) in enumerate(data):
        if len(row) != len(header):
            raise IdentificationDataError(f"{path}, line {number}: {len(row)} fields, the header "
                                          f"has {len(header)}")
        for j, column in enumerate(index):
            try:
                value = float(row[column])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise IdentificationDataError(f"{path}, line {number}, column "
                                              f"{header[column]}: not a finite number: "
                                              f"{row[column][:40]!r}")
            out[k, j] = value
    if not np.allclose(out[:, 0], trajectory.t, rtol=0, atol=1e-9 * (1 + np.abs(trajectory.t))):
        k = int(np.flatnonzero(~np.isclose(out[:, 0], trajectory.t, rtol=0, atol=1e-9))[0])
        raise IdentificationDataError(f"{path}, line {data[k][0]}: t = {out[k, 0]:.9g} s, the "
                                      f"trajectory's row has t = {trajectory.t[k]:.9g} s")
    return out[:, 1:]


def cmd_identify(args) -> int:
    outputs = Outputs("identify", inputs={"data": args.data, "robot": args.robot,
                                          "torques": args.torques})
    outputs.file("--save-robot", args.save_robot)
    robot = robot_of(args)
    trajectory = read_csv(args.data)
    given = args.robot is not None
    check_record(trajectory.record, robot, args.data, given)
    tau = _torques(args.torques or args.data, trajectory, "--torques" if args.torques else "DATA")
    dq = trajectory.dq if trajectory.dq is not None else velocity(trajectory.t, trajectory.q)
    ddq = trajectory.ddq if trajectory.ddq is not None else acceleration(trajectory.t, trajectory.q)
    result = identify(robot, trajectory.q, dq, ddq, tau)
    if args.save_robot is not None:
        standard = standard_from_base(robot, result.estimate)
        outputs.put("--save-robot", robot_file_text(
            robot, standard, args.name, f"identified from {trajectory.source} by hybrid8"))
        with outputs:
            outputs.commit()
    if args.json:
        document = {"robot": {"name": robot.name, "file": robot.source, "sha256": robot.sha256},
                    **result.as_dict()}
        print(json.dumps(document, indent=2))
        return 0
    print(f"identification of robot '{robot.name}' from {result.samples} samples: condition "
          f"number {result.condition_number:.1f} (columns scaled)")
    print(f"  {'parameter':10s} {'estimate':>13s} {'std':>11s} {'robot file':>13s}")
    for name, value, std, prior in zip(result.names, result.estimate, result.std, result.prior):
        print(f"  {name:10s} {value:13.6g} {std:11.3g} {prior:13.6g}")
    print("  residual RMS per actuator, N m: " + ", ".join(
        f"{c} {r:.3g}" for c, r in zip(TORQUE_COLUMNS, result.residual_rms)))
    return 0


def cmd_excite(args) -> int:
    outputs = Outputs("excite", inputs={"robot": args.robot})
    outputs.file("-o", args.output)
    for option, value in (("--duration", args.duration), ("--rate", args.rate)):
        if not (math.isfinite(value) and value > 0):
            raise IdentificationDataError(f"excite: {option} must be a positive number, got "
                                          f"{value:g}")
    samples = args.duration * args.rate
    if samples > MAX_EXCITATION_SAMPLES:
        raise IdentificationDataError(
            f"excite: --duration x --rate = {samples:.3g} samples; at most "
            f"{MAX_EXCITATION_SAMPLES:.0e} (lower --rate, Hz, or --duration, s)")
    if not 1 <= args.harmonics <= 20 or not 1 <= args.candidates <= 1000:
        raise IdentificationDataError("excite: --harmonics must lie in 1..20 and --candidates "
                                      "in 1..1000")
    robot = robot_of(args)
    result = excite(robot, args.duration, harmonics=args.harmonics, rate=args.rate,
                    candidates=args.candidates, seed=args.seed, leg_span_deg=args.leg_span)
    comment = (f"hybrid8 excite: {args.duration:g} s at {args.rate:g} Hz, {args.harmonics} "
               f"harmonics, period {result.period:g} s, seed {args.seed}; condition number "
               f"{result.condition_number:.1f}; rad, rad/s, rad/s^2")
    outputs.put("-o", joints_csv_text(result.t, result.q, result.dq, result.ddq,
                                      comment=comment, robot=robot))
    with outputs:
        outputs.commit()
    if args.json:
        print(json.dumps({"robot": {"name": robot.name, "file": robot.source,
                                    "sha256": robot.sha256}, "output": str(args.output),
                          "samples": len(result.t), "period_s": result.period,
                          "condition_number": result.condition_number,
                          "max_rate_rad_s": float(np.abs(result.dq).max()),
                          "max_acceleration_rad_s2": float(np.abs(result.ddq).max())}, indent=2))
        return 0
    print(f"excite: wrote {args.output}: {len(result.t)} samples over {args.duration:g} s, "
          f"condition number {result.condition_number:.1f}")
    return 0


def add_parsers(sub, with_robot) -> None:
    """Register ``hybrid8 excite`` and ``hybrid8 identify``."""
    e = with_robot(sub.add_parser("excite", help="an excitation trajectory for identification"))
    e.add_argument("-o", "--output", required=True, metavar="TRAJ.csv",
                   help="output CSV: t (s), positions (rad), rates (rad/s), accelerations "
                        "(rad/s^2); read by hybrid8 id")
    e.add_argument("--duration", type=float, default=20.0, metavar="S",
                   help="length, s (default 20)")
    e.add_argument("--rate", type=float, default=50.0, metavar="HZ",
                   help="samples per second, Hz (default 50)")
    e.add_argument("--harmonics", type=int, default=4, metavar="N",
                   help="harmonics of the Fourier series per joint (no unit; default 4)")
    e.add_argument("--candidates", type=int, default=30, metavar="N",
                   help="random series tried, the best condition number kept (no unit; "
                        "default 30)")
    e.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the candidates (no unit; default 0)")
    e.add_argument("--leg-span", type=float, default=12.0, metavar="DEG",
                   help="the legs' travel about their well-conditioned centre, deg (default 12)")
    e.add_argument("--json", action="store_true", help="print a summary as JSON")
    e.set_defaults(run=cmd_excite)
    i = with_robot(sub.add_parser("identify", help="base parameters from measured torques"))
    i.add_argument("data", metavar="DATA.csv",
                   help="the columns hybrid8 id reads (t s, angles rad, optional rates) and "
                        "the measured torques Q1..Q3, tau1..tau5 (N m)")
    i.add_argument("--torques", metavar="TORQUES.csv",
                   help="the measured torques in another file (e.g. hybrid8 id's output: "
                        "columns t s, Q1..Q3, tau1..tau5 N m), row for row")
    i.add_argument("--json", action="store_true",
                   help="print the estimates as JSON (SI units, each parameter's std)")
    i.add_argument("--save-robot", metavar="OUT.toml",
                   help="write a robot file with the estimated base parameters (the least "
                        "change of the robot file's masses, centres of mass and inertias)")
    i.add_argument("--name", default="identified", metavar="NAME",
                   help="the saved robot's name (no unit; default identified)")
    i.set_defaults(run=cmd_identify)

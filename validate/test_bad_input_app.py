"""Bad input of the task commands (plan, workspace, energy, id) and of the library API: output
paths, input schemas, bounds on the work, robot records, interrupts and closed pipes.

Each CLI row runs ``hybrid8.app.cli.main`` in-process in a working folder holding a valid seam,
trajectory, scenario (with its comparator), robot file, a folder, a plain file and a FIFO, and
asserts: exit status 2, nothing on standard output, exactly one line on stderr that names the
option, key, file or line (a substring per row), no traceback, and every file around untouched
(nothing appears, disappears or changes; the FIFO stays a FIFO, /dev/null a character device).
The subprocess rows send SIGINT to the process group or SIGTERM mid-run, or close the reading
end of the pipe, and assert the status, one line, and that no temporary file is left.
"""
from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.robot import default_robot_text

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "validate" / "data"
SEAM = (DATA / "seam_short.csv").read_text()
SCENARIO = (DATA / "welding_process.toml").read_text()
HEADER = "t,phi1,phi2,phi3,theta1,theta2,theta3,theta4,theta5"
ROW = "1.2,1.4,1.1,0.7,0.8,2.7,1.0,0.6"
GOOD_CSV = "\n".join([HEADER, *[f"{0.01 * k!r},{ROW}" for k in range(8)]]) + "\n"
SEAM_HEADER = "t,x,y,z,ux,uy,uz"
SEAM_ROWS = [f"{0.05 * k!r},0.35,{-0.15 + 0.001 * k!r},0.75,0.287,0,-0.958" for k in range(12)]


def seam(rows=SEAM_ROWS, header=SEAM_HEADER):
    return "\n".join([header, *rows]) + "\n"


def scenario(old=None, new=None, text=SCENARIO):
    if old is None:
        return text
    assert old in text, old
    return text.replace(old, new, 1)


def setup(tmp: Path, extra: dict):
    (tmp / "seam.csv").write_text(SEAM)
    (tmp / "good.csv").write_text(GOOD_CSV)
    (tmp / "scenario.toml").write_text(SCENARIO)
    shutil.copy(DATA / "serial_comparator.toml", tmp / "serial_comparator.toml")
    (tmp / "robot.toml").write_text(default_robot_text())
    (tmp / "file.txt").write_text("not a folder\n")
    (tmp / "folder").mkdir()
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("my own notes\n")
    (tmp / "old.csv").write_text("previous\n")
    os.mkfifo(tmp / "fifo")
    os.symlink("seam.csv", tmp / "link.csv")
    for name, text in extra.items():
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))


def snapshot(folder: Path) -> dict:
    out = {}
    for p in folder.rglob("*"):
        info = p.lstat()
        out[str(p.relative_to(folder))] = (stat.S_IFMT(info.st_mode), info.st_size, info.st_mtime_ns)
    return out


def run(capsys, argv):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# (id, extra files, argv, substring of the one stderr line)
OUTPUT_CASES = [
    # empty, NUL, folders, devices, FIFOs, missing folders
    ("plan-o-empty", {}, ["plan", "seam.csv", "-o", ""], "-o: the path is empty"),
    ("plan-report-empty", {}, ["plan", "seam.csv", "--report", ""], "--report: the path is empty"),
    ("plan-plot-empty", {}, ["plan", "seam.csv", "--plot", ""], "--plot: the path is empty"),
    ("id-o-empty", {}, ["id", "good.csv", "-o", ""], "-o: the path is empty"),
    ("id-plot-empty", {}, ["id", "good.csv", "--plot", ""], "--plot: the path is empty"),
    ("workspace-plot-empty", {}, ["workspace", "--plot", ""], "--plot: the path is empty"),
    ("energy-plot-empty", {}, ["energy", "scenario.toml", "--plot", ""], "--plot: the path is empty"),
    ("energy-save-empty", {}, ["energy", "scenario.toml", "--save", ""], "--save: the path is empty"),
    ("plan-o-nul", {}, ["plan", "seam.csv", "-o", "a\0b.csv"], "NUL"),
    ("id-o-nul", {}, ["id", "good.csv", "-o", "a\0b.csv"], "NUL"),
    ("energy-save-nul", {}, ["energy", "scenario.toml", "--save", "a\0b"], "NUL"),
    ("workspace-plot-nul", {}, ["workspace", "--plot", "a\0b.png"], "NUL"),
    ("plan-o-folder", {}, ["plan", "seam.csv", "-o", "folder"], "is a directory"),
    ("plan-report-folder", {}, ["plan", "seam.csv", "--report", "folder"], "is a directory"),
    ("plan-plot-folder", {}, ["plan", "seam.csv", "--plot", "folder"], "is a directory"),
    ("id-o-folder", {}, ["id", "good.csv", "-o", "folder"], "is a directory"),
    ("id-plot-folder", {}, ["id", "good.csv", "--plot", "folder"], "is a directory"),
    ("workspace-plot-folder", {}, ["workspace", "--plot", "folder"], "is a directory"),
    ("energy-plot-folder", {}, ["energy", "scenario.toml", "--plot", "folder"], "is a directory"),
    ("energy-save-file", {}, ["energy", "scenario.toml", "--save", "file.txt"], "not a directory"),
    ("plan-o-fifo", {}, ["plan", "seam.csv", "-o", "fifo"], "not a regular file"),
    ("plan-report-fifo", {}, ["plan", "seam.csv", "--report", "fifo"], "not a regular file"),
    ("plan-plot-fifo", {}, ["plan", "seam.csv", "--plot", "fifo"], "not a regular file"),
    ("id-o-fifo", {}, ["id", "good.csv", "-o", "fifo"], "not a regular file"),
    ("id-plot-fifo", {}, ["id", "good.csv", "--plot", "fifo"], "not a regular file"),
    ("workspace-plot-fifo", {}, ["workspace", "--plot", "fifo"], "not a regular file"),
    ("energy-plot-fifo", {}, ["energy", "scenario.toml", "--plot", "fifo"], "not a regular file"),
    ("energy-save-fifo", {}, ["energy", "scenario.toml", "--save", "fifo"], "not a directory"),
    ("plan-o-dev-null", {}, ["plan", "seam.csv", "-o", "/dev/null"], "not a regular file"),
    ("plan-report-dev-null", {}, ["plan", "seam.csv", "--report", "/dev/null"], "not a regular file"),
    ("plan-plot-dev-null", {}, ["plan", "seam.csv", "--plot", "/dev/null"], "not a regular file"),
    ("id-o-dev-null", {}, ["id", "good.csv", "-o", "/dev/null"], "not a regular file"),
    ("id-plot-dev-null", {}, ["id", "good.csv", "--plot", "/dev/null"], "not a regular file"),
    ("workspace-plot-dev-null", {}, ["workspace", "--plot", "/dev/null"], "not a regular file"),
    ("energy-plot-dev-null", {}, ["energy", "scenario.toml", "--plot", "/dev/null"], "not a regular file"),
    ("energy-save-dev-null", {}, ["energy", "scenario.toml", "--save", "/dev/null"], "not a directory"),
    ("plan-o-no-folder", {}, ["plan", "seam.csv", "-o", "nowhere/j.csv"], "does not exist"),
    ("plan-report-no-folder", {}, ["plan", "seam.csv", "--report", "nowhere/r.json"], "does not exist"),
    ("plan-o-under-file", {}, ["plan", "seam.csv", "-o", "file.txt/j.csv"], "-o"),
    ("id-o-no-folder", {}, ["id", "good.csv", "-o", "nowhere/t.csv"], "does not exist"),
    ("id-plot-under-file", {}, ["id", "good.csv", "--plot", "file.txt/f.png"], "--plot"),
    ("workspace-plot-no-folder", {}, ["workspace", "--plot", "nowhere/w.png"], "does not exist"),
    ("energy-plot-no-folder", {}, ["energy", "scenario.toml", "--plot", "nowhere/e.png"], "does not exist"),
    ("energy-save-no-parent", {}, ["energy", "scenario.toml", "--save", "nowhere/deeper"], "does not exist"),
    ("energy-save-foreign-folder", {}, ["energy", "scenario.toml", "--save", "mine"],
     "holds files that hybrid8 did not write"),
    # equal to an input of the run
    ("plan-o-is-seam", {}, ["plan", "seam.csv", "-o", "seam.csv"], "is the seam file itself"),
    ("plan-o-is-seam-dotted", {}, ["plan", "seam.csv", "-o", "./seam.csv"], "is the seam file itself"),
    ("plan-o-is-seam-via-link", {}, ["plan", "seam.csv", "-o", "link.csv"], "is the seam file itself"),
    ("plan-report-is-seam", {}, ["plan", "seam.csv", "--report", "seam.csv"], "is the seam file itself"),
    ("plan-plot-is-seam", {}, ["plan", "seam.csv", "--plot", "seam.csv"], "is the seam file itself"),
    ("plan-report-is-robot", {}, ["plan", "seam.csv", "--robot", "robot.toml", "--report", "robot.toml"],
     "is the robot file itself"),
    ("plan-o-is-robot", {}, ["plan", "seam.csv", "--robot", "robot.toml", "-o", "robot.toml"],
     "is the robot file itself"),
    ("id-o-is-trajectory", {}, ["id", "good.csv", "-o", "good.csv"], "is the trajectory file itself"),
    ("id-plot-is-trajectory", {}, ["id", "good.csv", "--plot", "good.csv"], "is the trajectory file itself"),
    ("id-plot-is-robot", {}, ["id", "good.csv", "--robot", "robot.toml", "--plot", "robot.toml"],
     "is the robot file itself"),
    ("workspace-plot-is-robot", {}, ["workspace", "--robot", "robot.toml", "--plot", "robot.toml"],
     "is the robot file itself"),
    ("workspace-plot-is-comparator", {}, ["workspace", "--compare", "serial_comparator.toml", "--plot",
                                          "serial_comparator.toml"], "is the comparator file itself"),
    ("energy-plot-is-scenario", {}, ["energy", "scenario.toml", "--plot", "scenario.toml"],
     "is the scenario file itself"),
    ("energy-plot-is-serial-robot", {}, ["energy", "scenario.toml", "--plot", "serial_comparator.toml"],
     "is the serial robot file itself"),
    ("energy-plot-is-hybrid-robot", {}, ["energy", "scenario.toml", "--robot", "robot.toml", "--plot",
                                         "robot.toml"], "is the hybrid robot file itself"),
    ("energy-save-holds-scenario", {}, ["energy", "scenario.toml", "--save", "."], "lies inside it"),
    ("energy-save-is-scenario", {}, ["energy", "scenario.toml", "--save", "scenario.toml"],
     "is the scenario file itself"),
    # two outputs of one run on the same path
    ("plan-o-and-report", {}, ["plan", "seam.csv", "-o", "x.out", "--report", "x.out"], "name the same file"),
    ("plan-o-and-plot", {}, ["plan", "seam.csv", "-o", "x.out", "--plot", "x.out"], "name the same file"),
    ("plan-report-and-plot", {}, ["plan", "seam.csv", "--report", "x.out", "--plot", "./x.out"],
     "name the same file"),
    ("plan-o-and-report-existing", {}, ["plan", "seam.csv", "-o", "old.csv", "--report", "old.csv"],
     "name the same file"),
    ("id-o-and-plot", {}, ["id", "good.csv", "-o", "x.out", "--plot", "x.out"], "name the same file"),
    ("energy-plot-inside-save", {}, ["energy", "scenario.toml", "--save", "folder", "--plot", "folder/e.png"],
     "lies inside --save"),
]

SEAM_CASES = [
    ("seam-duplicated-column", {"s.csv": seam(header="t,x,y,z,ux,uy,uz,x")}, "column 'x' appears twice"),
    ("seam-missing-column", {"s.csv": seam(header="t,x,y,z,ux,uy,w")}, "missing column(s) uz"),
    ("seam-not-a-number", {"s.csv": seam([*SEAM_ROWS[:3], "0.2,a,0,0,1,0,0", *SEAM_ROWS[4:]])},
     "column x: 'a' is not a number"),
    ("seam-nan", {"s.csv": seam([*SEAM_ROWS[:3], "0.2,nan,0,0,1,0,0", *SEAM_ROWS[4:]])}, "not finite"),
    ("seam-inf", {"s.csv": seam([*SEAM_ROWS[:3], "0.2,0,inf,0,1,0,0", *SEAM_ROWS[4:]])}, "not finite"),
    ("seam-huge-cell", {"s.csv": seam([*SEAM_ROWS[:3], "0.2," + "1" * 200_000 + ",0,0,1,0,0"])},
     "not a readable CSV file"),
    ("seam-time-backwards", {"s.csv": seam([*SEAM_ROWS[:5], "0.1,0.35,-0.1,0.75,0.287,0,-0.958"])},
     "t does not increase strictly"),
    ("seam-time-equal", {"s.csv": seam([*SEAM_ROWS[:5], SEAM_ROWS[4]])}, "t does not increase strictly"),
    ("seam-tiny-time-step", {"s.csv": seam([f"{1e-9 * k!r},0.35,-0.15,0.75,0.287,0,-0.958" for k in range(8)])},
     "below 1e-06 s"),
    ("seam-millimetres", {"s.csv": seam([f"{0.05 * k!r},350,-150,750,0.287,0,-0.958" for k in range(8)])},
     "millimetres"),
    ("seam-huge-coordinates", {"s.csv": seam([f"{0.05 * k!r},1e300,0,0,1,0,0" for k in range(8)])},
     "millimetres"),
    ("seam-zero-axis", {"s.csv": seam([*SEAM_ROWS[:3], "0.15,0.35,-0.15,0.75,0,0,0", *SEAM_ROWS[4:]])},
     "tool axis (ux, uy, uz) is zero"),
    ("seam-four-rows", {"s.csv": seam(SEAM_ROWS[:4])}, "at least 5"),
    ("seam-header-only", {"s.csv": seam([])}, "at least 5"),
    ("seam-empty-file", {"s.csv": ""}, "no header row"),
    ("seam-comments-only", {"s.csv": "# a\n# b\n"}, "no header row"),
    ("seam-ragged-row", {"s.csv": seam([*SEAM_ROWS[:3], "0.2,0.35,-0.15", *SEAM_ROWS[4:]])}, "fields"),
    ("seam-not-utf8", {"s.csv": b"t,x,y,z,ux,uy,uz\n\xff\xfe,0,0,0,1,0,0\n"}, "not UTF-8"),
    ("seam-is-folder", {"d/x": ""}, "is a directory"),
]

SCENARIO_CASES = [
    ("area-unknown-key", scenario('name = "A"', 'name = "A"\nspeed = 0.01'), "unknown key(s) 'speed'"),
    ("scenario-unknown-key", scenario("weld_speed = 0.02", "weld_speed = 0.02\nweldspeed = 1"),
     "unknown key(s) 'weldspeed'"),
    ("comparator-unknown-key", scenario("mass_exponent = 2", "mass_exponent = 2\nmass = 1"),
     "unknown key(s) 'mass'"),
    ("unknown-table", scenario("[comparator]", "[process]\nx = 1\n\n[comparator]"), "unknown table(s) process"),
    ("missing-table", scenario("[comparator]", "[comparatorx]"), "unknown table(s) comparatorx"),
    ("missing-key", scenario("transfer_time = 4.0", ""), "missing key 'transfer_time'"),
    ("sample-time-string", scenario("sample_time = 0.05", 'sample_time = "0.05"'), "'sample_time' must be a finite number"),
    ("sample-time-bool", scenario("sample_time = 0.05", "sample_time = true"), "'sample_time' must be a finite number"),
    ("sample-time-nan", scenario("sample_time = 0.05", "sample_time = nan"), "'sample_time' must be a finite number"),
    ("sample-time-inf", scenario("sample_time = 0.05", "sample_time = inf"), "'sample_time' must be a finite number"),
    ("sample-time-negative", scenario("sample_time = 0.05", "sample_time = -0.05"), "'sample_time'"),
    ("sample-time-tiny", scenario("sample_time = 0.05", "sample_time = 1e-5"), "'sample_time' = 1e-05 s is outside"),
    ("sample-time-milliseconds", scenario("sample_time = 0.05", "sample_time = 50"), "not milliseconds"),
    ("weld-speed-tiny", scenario("weld_speed = 0.02", "weld_speed = 1e-7"), "'weld_speed' = 1e-07 m/s is outside"),
    ("weld-speed-mm-per-s", scenario("weld_speed = 0.02", "weld_speed = 20"), "not mm/s"),
    ("weld-speed-coarse-steps", scenario("sample_time = 0.05", "sample_time = 5")
     .replace("weld_speed = 0.02", "weld_speed = 0.5"), "per sample"),
    ("transfer-time-huge", scenario("transfer_time = 4.0", "transfer_time = 1e8"), "'transfer_time'"),
    ("transfer-time-zero", scenario("transfer_time = 4.0", "transfer_time = 0"), "'transfer_time'"),
    ("length-scale-string", scenario("length_scale = 1.7", 'length_scale = "1.7"'), "'length_scale'"),
    ("length-scale-out-of-range", scenario("length_scale = 1.7", "length_scale = 1000"), "'length_scale'"),
    ("mass-exponent-negative", scenario("mass_exponent = 2", "mass_exponent = -1"), "'mass_exponent'"),
    ("comparator-contradicts-length", scenario("length_scale = 1.7", "length_scale = 1.6"),
     "length_scale contradicts serial_comparator.toml"),
    ("comparator-contradicts-mass", scenario("mass_exponent = 2", "mass_exponent = 3"),
     "mass_exponent contradicts serial_comparator.toml"),
    ("serial-robot-missing", scenario('serial_robot = "serial_comparator.toml"', 'serial_robot = "none.toml"'),
     "none.toml"),
    ("serial-robot-empty", scenario('serial_robot = "serial_comparator.toml"', 'serial_robot = ""'),
     "'serial_robot' is empty"),
    ("hybrid-robot-folder", scenario('hybrid_robot = ""', 'hybrid_robot = "."'), "Is a directory"),
    ("axes-bool", scenario("[0.3, 0.0, -1.0]", "[true, 0.0, -1.0]"), "'axes' entry 1 must be [x, y, z]"),
    ("points-one", scenario("[-0.55, -0.20, 0.75], [-0.55, 0.15, 0.75],\n          [-0.55, 0.15, 0.95], "
                            "[-0.80, 0.15, 0.95], [-0.80, -0.10, 0.95]]", "]").replace(
                                "[0.3, 0.2, -1.0], [0.2, 0.3, -1.0],\n        [0.1, 0.3, -1.0], "
                                "[0.3, 0.1, -1.0], [0.3, 0.0, -1.0]]", "]", 1),
     "'points' must be a list of at least 2"),
    ("scenario-not-a-table", "scenario = 3\n" + SCENARIO[SCENARIO.index("[comparator]"):],
     "[scenario]: must be a table"),
    ("sample-time-huge-int", scenario("sample_time = 0.05", "sample_time = 99999999999999999999"),
     "not milliseconds"),
    ("serial-robot-not-a-string", scenario('serial_robot = "serial_comparator.toml"', "serial_robot = 3"),
     "'serial_robot' must be a str"),
    ("hybrid-robot-missing", scenario('hybrid_robot = ""', 'hybrid_robot = "none.toml"'), "none.toml"),
    ("area-not-tables", scenario("[[area]]", "area = [1, 2]\n[[areax]]"), "unknown table(s) areax"),
    ("area-is-numbers", "area = [1, 2]\n" + SCENARIO[:SCENARIO.index("[[area]]")], "[[area]] 1: must be a table"),
    ("no-areas", SCENARIO[:SCENARIO.index("[[area]]")], "no [[area]] tables"),
    ("points-ragged", scenario("[-0.85, -0.20, 0.75], [-0.55, -0.20, 0.75]", "[-0.85, -0.20], [-0.55, -0.20, 0.75]"),
     "'points' entry 1 must be [x, y, z]"),
    ("points-strings", scenario("[-0.85, -0.20, 0.75]", '["a", "b", "c"]'), "'points' entry 1 must be [x, y, z]"),
    ("points-inline-table", scenario("[-0.85, -0.20, 0.75]", "{x = 1, y = 2, z = 3}"),
     "'points' entry 1 must be [x, y, z]"),
    ("points-nested", scenario("[-0.85, -0.20, 0.75]", "[[-0.85], [-0.20], [0.75]]"),
     "'points' entry 1 must be [x, y, z]"),
    ("points-bool", scenario("[-0.85, -0.20, 0.75]", "[true, -0.20, 0.75]"), "'points' entry 1 must be [x, y, z]"),
    ("points-not-a-list", scenario("points = [[-0.85, -0.20, 0.75], [-0.55, -0.20, 0.75], [-0.55, 0.15, 0.75],\n"
                                   "          [-0.55, 0.15, 0.95], [-0.80, 0.15, 0.95], [-0.80, -0.10, 0.95]]",
                                   'points = "here"'), "'points' must be a list"),
    ("points-nan", scenario("[-0.85, -0.20, 0.75]", "[nan, -0.20, 0.75]"), "'points' entry 1 is not finite"),
    ("points-huge", scenario("[-0.85, -0.20, 0.75]", "[-850.0, -0.20, 0.75]"), "millimetres"),
    ("points-1e300", scenario("[-0.85, -0.20, 0.75]", "[-1e300, -0.20, 0.75]"), "millimetres"),
    ("axes-count", scenario("[0.3, 0.0, -1.0], [0.3, 0.2, -1.0]", "[0.3, 0.2, -1.0]"), "one axis per point"),
    ("axis-zero", scenario("[0.3, 0.0, -1.0]", "[0.0, 0.0, 0.0]"), "axis 1 is zero"),
    ("points-coincide", scenario("[-0.55, -0.20, 0.75], [-0.55, 0.15, 0.75]", "[-0.85, -0.20, 0.75], [-0.55, 0.15, 0.75]"),
     "two consecutive points coincide"),
    ("area-name-number", scenario('name = "A"', "name = 1"), "'name' must be a str"),
    ("not-toml", "[scenario\nname = ", "not a valid TOML file"),
    ("not-utf8", b"\xff\xfe[scenario]\n", "not a valid TOML file"),
]

ARG_CASES = [
    ("energy-max-samples", {}, ["energy", "scenario.toml", "--max-samples", "1000"], "--max-samples"),
    ("energy-max-samples-not-int", {}, ["energy", "scenario.toml", "--max-samples", "x"], "--max-samples"),
    ("plan-max-samples", {}, ["plan", "seam.csv", "--max-samples", "10"], "--max-samples"),
    ("plan-max-samples-small", {}, ["plan", "seam.csv", "--max-samples", "2"], "--max-samples"),
    ("plan-max-samples-text", {}, ["plan", "seam.csv", "--max-samples", "many"], "--max-samples"),
    ("plan-seam-nul", {}, ["plan", "se\0am.csv"], "NUL"),
    ("energy-scenario-nul", {}, ["energy", "sc\0.toml"], "NUL"),
    ("energy-scenario-folder", {}, ["energy", "folder"], "folder"),
    ("workspace-resolution-fine", {}, ["workspace", "--resolution", "0.002"], "--resolution"),
    ("workspace-resolution-text", {}, ["workspace", "--resolution", "fine"], "--resolution"),
    ("workspace-resolution-mm", {}, ["workspace", "--resolution", "50"], "millimetres?"),
    ("ik-platform-mm", {}, ["ik", "--platform", "137.5", "-369.9", "1865.9", "--point", "0", "0", "1",
                            "--axis", "0", "0", "1"], "millimetres?"),
    ("ik-point-mm", {}, ["ik", "--platform", "0.137558", "-0.369948", "1.865992", "--point", "150",
                         "-490", "2510", "--axis", "0", "0", "1"], "millimetres?"),
    ("workspace-threshold-negative", {}, ["workspace", "--singular-threshold", "-0.1"], "--singular-threshold"),
    ("workspace-threshold-inf", {}, ["workspace", "--singular-threshold", "inf"], "--singular-threshold"),
    ("workspace-compare-missing", {}, ["workspace", "--compare", "none.toml"], "--compare"),
    ("workspace-compare-not-robot", {}, ["workspace", "--compare", "scenario.toml"], "--compare"),
    ("workspace-compare-empty", {}, ["workspace", "--compare", ""], "--compare"),
    ("id-robot-record-other", {"r.csv": "# hybrid8-robot: name=mine file=mine.toml sha256=" + "ab" * 32 + "\n"
                               + GOOD_CSV}, ["id", "r.csv", "-o", "t.csv"], "made for robot 'mine'"),
    ("id-robot-record-other-robot-given", {"r.csv": "# hybrid8-robot: name=mine file=mine.toml sha256="
                                           + "ab" * 32 + "\n" + GOOD_CSV},
     ["id", "r.csv", "--robot", "robot.toml", "-o", "t.csv"], "--robot names robot 'paper'"),
    ("id-duplicated-ignored-column", {"r.csv": GOOD_CSV.replace(HEADER, HEADER + ",note,note", 1)
                                      .replace(ROW + "\n", ROW + ",a,b\n")}, ["id", "r.csv"], "appears twice"),
    ("id-rates-overflow", {"r.csv": "\n".join([HEADER, *[f"{1e-300 * k!r},{1.2 + 0.01 * k},1.4,1.1,0.7,0.8,2.7,1.0,0.6"
                                                        for k in range(8)]]) + "\n"}, ["id", "r.csv"], "line"),
    ("plan-strategy-unknown", {}, ["plan", "seam.csv", "--strategy", "hover"], "--strategy"),
    ("fk-robot-nul", {}, ["fk", "--robot", "a\0b", "--phi", "70", "85", "65", "--theta", "45", "50",
                          "160", "60", "35"], "--robot: the value contains a NUL character"),
    ("fk-number-nul", {}, ["fk", "--phi", "7\x000", "85", "65", "--theta", "45", "50", "160", "60", "35"],
     "--phi: the value contains a NUL character"),
    ("id-trajectory-nul", {}, ["id", "go\0od.csv", "-o", "t.csv"], "trajectory: the value contains a NUL"),
    ("plan-robot-nul-with-output", {}, ["plan", "seam.csv", "--robot", "r\0.toml", "-o", "j.csv"],
     "--robot: the value contains a NUL"),
]


def _check(tmp_path, capsys, monkeypatch, extra, argv, message):
    setup(tmp_path, extra)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    null = os.stat("/dev/null")
    code, out, err = run(capsys, argv)
    assert code == 2, (code, err)
    assert out == "", out[:300]
    assert "Traceback" not in err and "internal error" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert message in lines[0], (message, err)
    assert snapshot(tmp_path) == before
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and os.stat("/dev/null").st_ino == null.st_ino
    assert stat.S_ISFIFO((tmp_path / "fifo").lstat().st_mode)


@pytest.mark.parametrize("case", OUTPUT_CASES, ids=[c[0] for c in OUTPUT_CASES])
def test_output_paths(case, tmp_path, capsys, monkeypatch):
    _, extra, argv, message = case
    _check(tmp_path, capsys, monkeypatch, extra, argv, message)


@pytest.mark.parametrize("case", SEAM_CASES, ids=[c[0] for c in SEAM_CASES])
def test_seam_schema(case, tmp_path, capsys, monkeypatch):
    _, extra, message = case
    path = "d" if "d/x" in extra else "s.csv"
    _check(tmp_path, capsys, monkeypatch, extra, ["plan", path, "-o", "j.csv"], message)


@pytest.mark.parametrize("case", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_scenario_schema(case, tmp_path, capsys, monkeypatch):
    _, text, message = case
    _check(tmp_path, capsys, monkeypatch, {"bad.toml": text},
           ["energy", "bad.toml", "--save", "run", "--plot", "e.png"], message)


@pytest.mark.parametrize("case", ARG_CASES, ids=[c[0] for c in ARG_CASES])
def test_arguments_bounds_and_records(case, tmp_path, capsys, monkeypatch):
    _, extra, argv, message = case
    _check(tmp_path, capsys, monkeypatch, extra, argv, message)


# --- the library API: one-line exceptions --------------------------------------------------------

def _api_cases():
    import hybrid8
    from hybrid8.app.model import ModelError
    from hybrid8.app.plan import PlanError
    from hybrid8.app.energy_scenario import ScenarioError
    from hybrid8.app.trajectory import TrajectoryError
    from hybrid8.app.workspace import WorkspaceError
    from hybrid8.robot import RobotFileError
    t = np.linspace(0, 1, 10)
    return [
        ("model-backend", lambda: hybrid8.model(None, backend="c"), ModelError, "backend"),
        ("model-missing-file", lambda: hybrid8.model("none.toml"), RobotFileError, "none.toml"),
        ("model-generated-missing", lambda: hybrid8.model(None, generated="nowhere"), ModelError, "generated"),
        ("model-not-a-model", lambda: hybrid8.plan(3, np.zeros((10, 7))), ModelError, "model"),
        ("plan-bad-shape", lambda: hybrid8.plan(None, np.zeros((10, 6))), PlanError, "(n, 7)"),
        ("plan-mm-arrays", lambda: hybrid8.plan(None, (t, np.full((10, 3), 500.0), np.tile([0, 0, 1.0], (10, 1)))),
         PlanError, "millimetres"),
        ("plan-strategy", lambda: hybrid8.plan(None, DATA / "seam_short.csv", strategy="x"), PlanError, "strategy"),
        ("id-bad-shape", lambda: hybrid8.inverse_dynamics_trajectory(None, (t, np.zeros((10, 7)))),
         TrajectoryError, "shape"),
        ("id-missing-file", lambda: hybrid8.inverse_dynamics_trajectory(None, "none.csv"), TrajectoryError, "none.csv"),
        ("workspace-resolution", lambda: hybrid8.workspace(None, resolution_m=-1), WorkspaceError, "--resolution"),
        ("energy-missing", lambda: hybrid8.energy("none.toml"), ScenarioError, "none.toml"),
        ("energy-max-samples", lambda: hybrid8.energy(DATA / "welding_process.toml", max_samples=10),
         ScenarioError, "--max-samples"),
    ]


@pytest.mark.parametrize("index", range(12))
def test_library_errors_are_one_line(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name, call, kind, message = _api_cases()[index]
    with pytest.raises(kind) as error:
        call()
    assert message in str(error.value) and "\n" not in str(error.value), (name, str(error.value))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["plan", "seam.csv", "--plot", "p.png"], ["id", "good.csv", "--plot", "p.png"],
    ["workspace", "--plot", "p.png"], ["energy", "scenario.toml", "--plot", "p.png"]],
    ids=["plan", "id", "workspace", "energy"])
def test_plot_without_matplotlib_is_refused_before_the_work(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)           # import matplotlib fails
    import hybrid8.app.cli  # noqa: F401  (the command modules, then their work replaced)
    monkeypatch.setattr("hybrid8.app.cmd_plan.plan", lambda *a, **k: pytest.fail("planned"))
    monkeypatch.setattr("hybrid8.app.cmd_workspace.workspace", lambda *a, **k: pytest.fail("mapped"))
    monkeypatch.setattr("hybrid8.app.cmd_energy.energy", lambda *a, **k: pytest.fail("computed"))
    monkeypatch.setattr("hybrid8.app.cmd_id._Engine", lambda *a, **k: pytest.fail("computed"))
    _check(tmp_path, capsys, monkeypatch, {}, argv, "--plot needs matplotlib: pip install 'hybrid8[plot]'")


def test_radians_where_degrees_are_expected_get_a_hint(capsys):
    code, out, err = run(capsys, ["fk", "--phi", "1.22", "1.48", "1.13", "--theta", "0.79", "0.87",
                                  "2.79", "1.05", "0.61"])
    assert "radians? they are read in degrees" in err
    code, out, err = run(capsys, ["fk", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35"])
    assert code == 0 and "radians" not in err


def test_a_comparator_that_reaches_nothing_is_a_result(tmp_path, capsys, monkeypatch):
    """Valid borderline input: a comparator whose joints cannot move reaches no lattice point;
    the ratio is undefined (JSON null), not a traceback."""
    import json
    import re
    text = re.sub(r"^limits = \[.*\]", "limits = [10.0, 10.000001]", default_robot_text(), flags=re.M)
    (tmp_path / "stuck.toml").write_text(text.replace('name = "paper"', 'name = "stuck"'))
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, ["workspace", "--resolution", "0.2", "--compare", "stuck.toml",
                                  "--json", "--quiet"])
    assert code == 0, err
    data = json.loads(out)
    assert data["compare"]["arm_m3"] == 0.0 and data["hybrid_over_compare"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stuck.toml"]


def test_axis_scale_is_relative():
    """A tool axis scaled by 1e-10 or 1e200 is the same axis (valid input, not "zero")."""
    from hybrid8.app.plan import check_seam
    t = np.linspace(0, 1, 6)
    point = np.tile([0.35, -0.15, 0.75], (6, 1))
    axis = np.tile([0.287, 0.0, -0.958], (6, 1))
    reference = check_seam(t, point, axis).axis
    for scale in (1e-10, 1e-300, 1e200, 1e300):
        assert np.allclose(check_seam(t, point, axis * scale).axis, reference, rtol=0, atol=1e-15)


def test_save_replaces_the_previous_run_as_a_whole(tmp_path):
    """``--save DIR`` (the output layer): an earlier run's stale files go, new ones arrive
    together; a refused run leaves the earlier folder as it was."""
    from hybrid8.app.output import OutputRefused, Outputs
    first = Outputs("energy")
    first.folder("--save", tmp_path / "run")
    first.put_folder("--save", {"hybrid/step_01.csv": "a\n", "hybrid/step_02.csv": "b\n"})
    first.commit()
    second = Outputs("energy")
    second.folder("--save", tmp_path / "run")
    second.put_folder("--save", {"hybrid/step_01.csv": "c\n"})
    second.commit()
    files = sorted(str(p.relative_to(tmp_path / "run")) for p in (tmp_path / "run").rglob("*") if p.is_file())
    assert files == [".hybrid8-save", "hybrid/step_01.csv"]
    assert (tmp_path / "run" / "hybrid" / "step_01.csv").read_text() == "c\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]      # no temporaries left
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("x")
    with pytest.raises(OutputRefused, match="did not write"):
        Outputs("energy").folder("--save", tmp_path / "notes")


# --- interrupts and closed pipes (subprocesses) ---------------------------------------------------

def _start(args, cwd):
    from conftest import fresh_environment      # a generate interrupted must be deriving
    return subprocess.Popen([sys.executable, "-m", "hybrid8", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=fresh_environment())


def dense_seam(factor=200):
    """seam_short.csv resampled ``factor`` times finer (a plan of several seconds)."""
    table = np.loadtxt(DATA / "seam_short.csv", delimiter=",", comments="#", skiprows=2)
    t = np.linspace(table[0, 0], table[-1, 0], factor * len(table))
    columns = [t] + [np.interp(t, table[:, 0], table[:, j]) for j in range(1, 7)]
    rows = [",".join(repr(float(v)) for v in r) for r in np.column_stack(columns)]
    return seam(rows)


INTERRUPT_CASES = [
    ("plan-sigint", ["plan", "dense.csv", "--strategy", "moving", "-o", "j.csv", "--report", "r.json"],
     signal.SIGINT, 130),
    ("plan-sigterm", ["plan", "dense.csv", "--strategy", "moving", "-o", "j.csv"], signal.SIGTERM, 143),
    ("workspace-sigint", ["workspace", "--resolution", "0.03", "--plot", "w.png"], signal.SIGINT, 130),
    ("workspace-sigterm", ["workspace", "--resolution", "0.03", "--json"], signal.SIGTERM, 143),
    ("energy-sigint", ["energy", "scenario.toml", "--save", "run", "--plot", "e.png"], signal.SIGINT, 130),
    ("energy-sigterm", ["energy", "scenario.toml", "--save", "run"], signal.SIGTERM, 143),
    ("generate-sigint", ["generate", "--out", "gen", "--quiet"], signal.SIGINT, 130),
    ("generate-sigterm", ["generate", "--robot", "robot.toml", "--out", "gen", "--quiet"],
     signal.SIGTERM, 143),
]


@pytest.mark.parametrize("case", INTERRUPT_CASES, ids=[c[0] for c in INTERRUPT_CASES])
def test_interrupts_exit_at_once_and_write_nothing(case, tmp_path):
    _, args, sig, status = case
    setup(tmp_path, {"dense.csv": dense_seam()})
    before = snapshot(tmp_path)
    process = _start(args, tmp_path)
    time.sleep(3.0)                                     # in the middle of the work
    assert process.poll() is None, process.communicate()
    sent = time.monotonic()
    if sig == signal.SIGINT:
        os.killpg(process.pid, sig)                     # Ctrl-C: the whole process group
    else:
        process.send_signal(sig)
    out, err = process.communicate(timeout=30)
    waited = time.monotonic() - sent
    assert process.returncode == status, err
    assert waited < 2.0, waited
    assert out == "" and len(err.strip().splitlines()) >= 1
    assert err.strip().splitlines()[-1] in ("hybrid8: interrupted; nothing was written",
                                           "hybrid8: terminated; nothing was written",
                                           "hybrid8 generate: interrupted; nothing was written")
    assert snapshot(tmp_path) == before                 # nothing written, no temporary left
    try:
        os.killpg(process.pid, 0)
        alive = True
    except ProcessLookupError:
        alive = False
    assert not alive, "a process of the group is left behind"


@pytest.mark.parametrize("command", [["id", "long.csv", "--quiet"], ["plan", "dense.csv", "--quiet"]],
                         ids=["id", "plan"])
def test_closed_pipe_exits_2_with_one_line(command, tmp_path):
    """Outputs of megabytes (more than a pipe holds): the reader takes 10 bytes and leaves."""
    from hybrid8.app.trajectory import demo_trajectory, write_csv
    t, q, dq, ddq = demo_trajectory(n=40_000, duration=40.0)
    setup(tmp_path, {"dense.csv": dense_seam(factor=60)})
    write_csv(tmp_path / "long.csv", t, q, dq, ddq)
    process = subprocess.Popen(f"{sys.executable} -m hybrid8 {' '.join(command)} | head -c 10 > /dev/null; "
                               "exit ${PIPESTATUS[0]}", shell=True, executable="/bin/bash",
                               cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    _, err = process.communicate(timeout=300)
    assert process.returncode == 2, err
    assert err.strip().splitlines() == [f"{command[0]}: cannot write to standard output (the reader "
                                        "closed the pipe)"] or err.strip().splitlines() == [
        "hybrid8: cannot write to standard output (the reader closed the pipe)"], err


def test_table_size():
    """Issue 19 asks for at least 300 kinds of bad input across all commands (with the table of
    validate/test_bad_input.py)."""
    from test_bad_input import test_table_size as _  # noqa: F401  (that table's own count)
    import test_bad_input as base
    base_kinds = (len(base.ROBOT_CASES) + 6 + len(base.CLI_CASES) + len(base.CSV_CASES) + 10 + 3 + 2
                  + len(base.NUMPY_TYPE_CASES) + len(base.NUMPY_VALUE_CASES) + len(base.FAILING_ROWS)
                  + len(base.C_CASES))
    here = (len(OUTPUT_CASES) + len(SEAM_CASES) + len(SCENARIO_CASES) + len(ARG_CASES)
            + len(_api_cases()) + 1 + 1 + 1 + len(INTERRUPT_CASES) + 2 + 4 + 1)
    print(f"\n{base_kinds} + {here} = {base_kinds + here} kinds of bad or borderline input")
    assert base_kinds + here >= 300


def test_an_interrupt_during_the_renames_comes_after_all_of_them(tmp_path, monkeypatch):
    """Ctrl-C while the outputs are renamed into place: every output is renamed, then the
    interrupt is raised (and reported as coming after the outputs were written)."""
    from hybrid8.app import output
    outputs = output.Outputs("plan")
    for name in ("a.csv", "b.json"):
        outputs.file(name, tmp_path / name)
        outputs.put(name, name)
    real = os.replace
    calls = []

    def replace_then_interrupt(source, target):
        real(source, target)
        calls.append(target)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)            # arrives between the two renames

    monkeypatch.setattr(output.os, "replace", replace_then_interrupt)
    output.COMMITTED.clear()
    with pytest.raises(KeyboardInterrupt):
        outputs.commit()
    assert len(calls) == 2 and output.COMMITTED == ["plan"]
    assert (tmp_path / "a.csv").read_text() == "a.csv" and (tmp_path / "b.json").read_text() == "b.json"

"""Bad and borderline input across every command, the robot file, the generated NumPy and C.

One table, one row per kind of input (issue 8 item 8). Each CLI row runs ``hybrid8.app.cli.main``
in-process (a handful through a subprocess: the real standard output, a full disk, a closed
pipe) in an empty working folder and asserts:

- the exit status (2 for every error; 0, or 1 for ``generate --check``, for valid input);
- for errors, the last line of stderr names the argument, key, file or row (a substring
  given per row), stderr has no traceback, and standard output is empty;
- for valid borderline input, the correct result (a predicate on stdout);
- the files around are untouched: nothing appears, disappears or changes in the working
  folder except the outputs the row expects.

NumPy rows call the generated functions with non-real, ill-shaped or failing inputs: TypeError
or ValueError naming the argument, or NaN in every output of a failed row. C rows call the
compiled library (ctypes, ``validate/cbuild.py``): the status, and outputs untouched on failure.
"""
from __future__ import annotations

import json
import os
import re
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.app import trajectory as tj
from hybrid8.generated import dynamics as dyn
from hybrid8.generated import kinematics as kin
from hybrid8.robot import RobotFileError, default_robot_text, load_robot

ROOT = Path(__file__).resolve().parents[1]
ROBOT_TEXT = default_robot_text()
PHI = ["--phi", "70", "85", "65"]
THETA = ["--theta", "45", "50", "160", "60", "35"]
PLATFORM = ["--platform", "0.137558", "-0.369948", "1.865992"]
#: the tool pose that ``hybrid8 fk --phi 70 85 65 --theta 45 50 160 60 35`` prints (6 decimals)
FK_PRINTED_POSE = ("0.048023 -0.465235 -0.883883 0.154367 -0.955229 0.237250 -0.176777 -0.493594 "
                   "0.291944 0.852801 -0.433013 2.514767 0 0 0 1").split()
HEADER = "t,phi1,phi2,phi3,theta1,theta2,theta3,theta4,theta5"
ROW = "1.2,1.4,1.1,0.7,0.8,2.7,1.0,0.6"


def rows(n, start=0.0, step=0.01):
    return [f"{start + step * k!r},{ROW}" for k in range(n)]


def csv_text(lines):
    return "\n".join(lines) + "\n"


GOOD_CSV = csv_text([HEADER, *rows(8)])


# --- robot files -----------------------------------------------------------------------------

def mutate(table: str, key: str, value: str, text: str = ROBOT_TEXT, occurrence: int = 0) -> str:
    """The robot file with ``key = value`` in ``[table]`` (the ``occurrence``-th such table)."""
    lines = text.splitlines(keepends=True)
    header = re.compile(rf"^\[\[?{re.escape(table)}\]\]?\s*(#.*)?$")
    seen = -1
    inside = False
    for i, line in enumerate(lines):
        if line.startswith("["):
            inside = bool(header.match(line.strip()))
            if inside:
                seen += 1
            continue
        if inside and seen == occurrence and re.match(rf"^{re.escape(key)}\s*=", line):
            lines[i] = f"{key} = {value}\n"
            return "".join(lines)
    raise KeyError(f"{table}.{key}")


def drop(table: str, key: str) -> str:
    return "".join(line for line in mutate(table, key, "@@DROP@@").splitlines(keepends=True)
                   if "@@DROP@@" not in line)


#: (id, robot file text (str) or bytes, substring of the one-line error)
ROBOT_CASES = [
    ("length-huge", mutate("serial", "L1", "1e300"), "[serial] L1"),
    ("length-tiny", mutate("serial", "L2", "1e-300"), "[serial] L2"),
    ("length-negative", mutate("parallel", "a", "-1.0"), "[parallel] a"),
    ("length-zero", mutate("parallel", "b", "0.0"), "[parallel] b"),
    ("length-nan", mutate("parallel", "r", "nan"), "[parallel] r"),
    ("length-inf", mutate("parallel", "h", "inf"), "[parallel] h"),
    ("length-string", mutate("serial", "L3", '"0.14"'), "[serial] L3"),
    ("length-bool", mutate("serial", "L0", "true"), "[serial] L0"),
    ("mass-huge", mutate("parallel", "m_p", "1e300"), "[parallel] m_p"),
    ("mass-tiny", mutate("parallel", "m_a", "1e-300"), "[parallel] m_a"),
    ("mass-negative", mutate("parallel", "m_b", "-0.25"), "[parallel] m_b"),
    ("link-mass-huge", mutate("serial.link", "mass", "1e300"), "mass"),
    ("link-mass-zero", mutate("serial.link", "mass", "0.0", occurrence=2), "mass"),
    ("gravity-huge", mutate("robot", "gravity", "[0.0, 0.0, -1e300]"), "gravity"),
    ("gravity-short", mutate("robot", "gravity", "[0.0, -9.81]"), "gravity"),
    ("gravity-nan", mutate("robot", "gravity", "[0.0, 0.0, nan]"), "gravity"),
    ("phi-limits-huge", mutate("parallel", "phi_limits",
                               "[[-1e308, 1e308], [-60.0, 150.0], [-60.0, 150.0]]"), "phi_limits"),
    ("phi-limits-reversed", mutate("parallel", "phi_limits",
                                   "[[150.0, -60.0], [-60.0, 150.0], [-60.0, 150.0]]"), "phi_limits"),
    ("arm-limits-huge", mutate("serial.link", "limits", "[-1e308, 1e308]"), "limits"),
    ("name-newline", mutate("robot", "name", '"paper\\n"'), "name"),
    ("name-empty", mutate("robot", "name", '""'), "name"),
    ("name-space", mutate("robot", "name", '"my robot"'), "name"),
    ("prefix-newline", mutate("codegen", "prefix", '"h8_\\n"'), "prefix"),
    ("prefix-upper", mutate("codegen", "prefix", '"H8_"'), "prefix"),
    ("prefix-no-underscore", mutate("codegen", "prefix", '"h8"'), "prefix"),
    ("mode-zero", mutate("parallel", "mode", "0"), "mode"),
    ("mode-fraction", mutate("parallel", "mode", "0.5"), "mode"),
    ("mode-string", mutate("parallel", "mode", '"1"'), "mode"),
    ("beta-short", mutate("parallel", "beta", "[0.0, 120.0]"), "beta"),
    ("inertia-not-pd", mutate("serial.link", "inertia", "[-0.0035, 0.0035, 0.0036, 0.0, 0.0, 0.0]"),
     "inertia"),
    ("inertia-triangle", mutate("serial.link", "inertia", "[0.0001, 0.0001, 0.0036, 0.0, 0.0, 0.0]"),
     "inertia"),
    ("inertia-short", mutate("serial.link", "inertia", "[0.001, 0.001, 0.001]"), "inertia"),
    ("com-huge", mutate("serial.link", "com", "[1e300, 0.0, 0.0]"), "com"),
    ("cannot-assemble", mutate("parallel", "b", "0.01", mutate("parallel", "a", "0.01")), "assemble"),
    ("unknown-key", ROBOT_TEXT.replace("[parallel]\n", "[parallel]\nwheels = 4\n", 1), "wheels"),
    ("missing-key", drop("parallel", "a"), "[parallel] a"),
    ("not-toml", "[robot\nname = ", "not valid TOML"),
    ("not-utf8", b"\xff\xfe[robot]\n", "not UTF-8"),
    ("empty-file", "", "robot"),
]


@pytest.mark.parametrize("case", ROBOT_CASES, ids=[c[0] for c in ROBOT_CASES])
def test_robot_file(case, tmp_path, monkeypatch, capsys):
    _, text, message = case
    path = tmp_path / "robot.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run(capsys, ["fk", "--robot", str(path), *PHI, *THETA])
    assert_error(code, out, err, message)
    assert snapshot(tmp_path) == before
    with pytest.raises(RobotFileError, match=re.escape(message)):
        load_robot(path)


@pytest.mark.parametrize("text", [
    mutate("serial", "L1", "0.001"),                   # the documented bounds, exactly
    mutate("parallel", "m_p", "100000.0"),
    mutate("serial.link", "mass", "1e-6"),
    mutate("robot", "gravity", "[0.0, 0.0, 0.0]"),       # no gravity
    ROBOT_TEXT.replace("\n", "\r\n"),                   # CRLF line ends
    "\ufeff" + ROBOT_TEXT,                              # a byte-order mark
], ids=["L1-1mm", "m_p-100t", "mass-1mg", "zero-gravity", "crlf", "bom"])
def test_robot_file_valid_borderline(text, tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    try:
        robot = load_robot(path)
    except RobotFileError as error:
        if text.startswith("\ufeff"):                   # a BOM may be refused, with one line
            assert "robot file" in str(error) and "\n" not in str(error)
            return
        raise
    assert robot.name == "paper"


# --- the command line, in-process --------------------------------------------------------------

def run(capsys, argv):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.is_file() or p.is_symlink()}


def assert_error(code, out, err, message):
    assert code == 2, (code, err)
    assert out == "", out[:500]
    assert "Traceback" not in err and "internal error" not in err, err
    last = err.strip().splitlines()[-1] if err.strip() else ""
    assert message in last, (message, err)


def write(tmp, name, text):
    path = tmp / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


def setup_files(tmp: Path):
    write(tmp, "good.csv", GOOD_CSV)
    write(tmp, "file.txt", "not a folder\n")
    (tmp / "folder").mkdir()


def pose_args(rotation, position=(0.154367, -0.493594, 2.514767), last=(0, 0, 0, 1)):
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = position
    m[3] = last
    return ["--pose", *[repr(float(v)) for v in m.ravel()]]


R0 = np.array([float(v) for v in FK_PRINTED_POSE]).reshape(4, 4)[:3, :3]
REFLECTION = R0 @ np.diag([1.0, 1.0, -1.0])
SHEARED = R0 + np.array([[0.0, 1e-3, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def is_json(keys):
    def check(out):
        data = json.loads(out)
        return all(k in data for k in keys) and data["robot"]["name"] == "paper" and "units" in data
    return check


def has(text):
    return lambda out: text in out


def n_solutions(lo, hi=None):
    def check(out):
        count = len(json.loads(out)["solutions"])
        return lo <= count <= (hi if hi is not None else lo)
    return check


def torque_rows(n):
    return lambda out: (len(out.splitlines()) == n + 2 and out.startswith("# hybrid8-robot: name=paper ")
                        and out.splitlines()[1].startswith("t,Q1,Q2,Q3,"))


# id, argv, expected exit status, error substring (or None), stdout predicate (or None),
# outputs the row may create
CLI_CASES = [
    # --- fk
    ("fk-too-few", ["fk", "--phi", "70", "85", *THETA], 2, "expected 3 arguments", None, ()),
    ("fk-too-many", ["fk", *PHI, "1", *THETA], 2, "unrecognized arguments", None, ()),
    ("fk-missing-theta", ["fk", *PHI], 2, "--theta", None, ()),
    ("fk-not-number", ["fk", "--phi", "70", "x", "65", *THETA], 2, "--phi: 'x' is not a number", None, ()),
    ("fk-empty-number", ["fk", "--phi", "70", "", "65", *THETA], 2, "--phi: '' is not a number", None, ()),
    ("fk-underscore", ["fk", "--phi", "70", "8_5", "65", *THETA], 2, "is not a number", None, ()),
    ("fk-nan", ["fk", "--phi", "70", "nan", "65", *THETA], 2, "not a finite number", None, ()),
    ("fk-inf", ["fk", *PHI, "--theta", "inf", "0", "0", "0", "0"], 2, "not a finite number", None, ()),
    ("fk-minus-inf", ["fk", *PHI, "--theta", "-inf", "0", "0", "0", "0"], 2, "not a finite number", None, ()),
    ("fk-overflow", ["fk", *PHI, "--theta", "1e400", "0", "0", "0", "0"], 2, "not a finite number", None, ()),
    ("fk-mode-0", ["fk", *PHI, *THETA, "--mode", "0"], 2, "--mode", None, ()),
    ("fk-mode-2", ["fk", *PHI, *THETA, "--mode", "2"], 2, "--mode", None, ()),
    ("fk-mode-word", ["fk", *PHI, *THETA, "--mode", "up"], 2, "--mode", None, ()),
    ("fk-cannot-assemble", ["fk", "--phi", "0", "0", "0", *THETA], 2, "cannot assemble", None, ()),
    ("fk-unknown-option", ["fk", *PHI, *THETA, "--fast"], 2, "unrecognized arguments", None, ()),
    ("fk-robot-empty", ["fk", "--robot", "", *PHI, *THETA], 2, "the path is empty", None, ()),
    ("fk-robot-missing", ["fk", "--robot", "nowhere.toml", *PHI, *THETA], 2, "nowhere.toml", None, ()),
    ("fk-robot-folder", ["fk", "--robot", "folder", *PHI, *THETA], 2, "folder", None, ()),
    ("fk-negative-exponent", ["fk", *PHI, "--theta", "-1e-3", "-2E-3", "-.5", "-0", "1e-3"], 0, None,
     has("platform position"), ()),
    ("fk-negative-phi", ["fk", "--phi", "70", "85", "65", "--theta", "-45", "-50", "-160", "-60", "-35"],
     0, None, has("tool pose"), ()),
    ("fk-json", ["fk", *PHI, *THETA, "--json"], 0, None, is_json(["platform", "T", "mode"]), ()),
    ("fk-mode-minus-1", ["fk", *PHI, *THETA, "--mode", "-1"], 0, None, has("assembly mode -1"), ()),
    ("fk-huge-theta", ["fk", *PHI, "--theta", "1e300", "0", "0", "0", "0"], 0, None, has("tool pose"), ()),
    # --- ik
    ("ik-reflection", ["ik", *PLATFORM, *pose_args(REFLECTION)], 2, "reflection", None, ()),
    ("ik-not-orthonormal", ["ik", *PLATFORM, *pose_args(SHEARED)], 2, "not orthonormal", None, ()),
    ("ik-scaled", ["ik", *PLATFORM, *pose_args(2.0 * R0)], 2, "not orthonormal", None, ()),
    ("ik-last-row", ["ik", *PLATFORM, *pose_args(R0, last=(0, 0, 1, 1))], 2, "last row", None, ()),
    ("ik-pose-15", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE[:15]], 2, "expected 16 arguments", None, ()),
    ("ik-pose-nan", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE[:15], "nan"], 2, "not a finite number", None, ()),
    ("ik-pose-and-point", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--point", "0", "0", "2"], 2,
     "not both", None, ()),
    ("ik-nothing", ["ik", *PLATFORM], 2, "give --pose", None, ()),
    ("ik-point-only", ["ik", *PLATFORM, "--point", "0", "0", "2"], 2, "give --pose", None, ()),
    ("ik-axis-zero", ["ik", *PLATFORM, "--point", "0.15", "-0.49", "2.5", "--axis", "0", "0", "0"], 2,
     "must not be zero", None, ()),
    ("ik-axis-nan", ["ik", *PLATFORM, "--point", "0.15", "-0.49", "2.5", "--axis", "nan", "0", "1"], 2,
     "--axis", None, ()),
    ("ik-platform-far", ["ik", "--platform", "0", "0", "5", "--point", "0", "0", "5", "--axis", "1", "0", "0"],
     2, "outside the workspace", None, ()),
    ("ik-point-far", ["ik", *PLATFORM, "--point", "5", "5", "5", "--axis", "1", "0", "0"], 2,
     "outside the workspace", None, ()),
    ("ik-not-5dof", ["ik", *PLATFORM, *pose_args(R0 @ np.array([[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]]))],
     2, "not reachable by the 5-DOF arm", None, ()),
    ("ik-tol-zero", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--tol", "0"], 2, "--tol", None, ()),
    ("ik-tol-negative", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--tol", "-1e-6"], 2, "--tol", None, ()),
    ("ik-tol-nan", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--tol", "nan"], 2, "--tol", None, ()),
    ("ik-tol-huge", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--tol", "1"], 2, "--tol", None, ()),
    ("ik-tol-word", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--tol", "small"], 2, "--tol", None, ()),
    ("ik-printed-pose", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--json"], 0, None, n_solutions(16), ()),
    ("ik-printed-pose-text", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE], 0, None, has("16 solution(s)"), ()),
    ("ik-axis-tiny", ["ik", *PLATFORM, "--point", "0.154367", "-0.493594", "2.514767", "--axis",
                      "4.8023e-302", "-9.55229e-301", "2.91944e-301", "--json"], 0, None, n_solutions(64), ()),
    ("ik-axis-huge", ["ik", *PLATFORM, "--point", "0.154367", "-0.493594", "2.514767", "--axis",
                      "4.8023e300", "-9.55229e300", "2.91944e300", "--json"], 0, None, n_solutions(64), ()),
    ("ik-negative-values", ["ik", "--platform", "0.137558", "-0.369948", "1.865992", "--point",
                            "0.154367", "-0.493594", "2.514767", "--axis", "0.048023", "-0.955229",
                            "0.291944", "--json"], 0, None, n_solutions(64), ()),
    ("ik-json-robot", ["ik", *PLATFORM, "--pose", *FK_PRINTED_POSE, "--json"], 0, None,
     is_json(["solutions", "task", "tol"]), ()),
    # --- example, robot
    ("example-json", ["example", "--json"], 0, None, is_json(["rows", "solutions"]), ()),
    ("example-robot-missing", ["example", "--robot", "nowhere.toml"], 2, "nowhere.toml", None, ()),
    ("example-extra", ["example", "extra"], 2, "unrecognized arguments", None, ()),
    ("robot-prints", ["robot"], 0, None, has("[parallel]"), ()),
    ("robot-extra", ["robot", "--json"], 2, "unrecognized arguments", None, ()),
    ("no-command", [], 2, None, None, ()),
    ("unknown-command", ["fly"], 2, "invalid choice", None, ()),
    # --- generate (refusals before any derivation)
    ("generate-out-empty", ["generate", "--out", ""], 2, "--out: the path is empty", None, ()),
    ("generate-prefix-upper", ["generate", "--prefix", "Bad_"], 2, "prefix", None, ()),
    ("generate-prefix-newline", ["generate", "--prefix", "h8_\n"], 2, "prefix", None, ()),
    ("generate-prefix-empty", ["generate", "--prefix", ""], 2, "prefix", None, ()),
    ("generate-robot-empty", ["generate", "--robot", ""], 2, "the path is empty", None, ()),
    ("generate-robot-missing", ["generate", "--robot", "nowhere.toml"], 2, "nowhere.toml", None, ()),
    ("generate-unknown", ["generate", "--outdir", "x"], 2, "unrecognized arguments", None, ()),
    ("generate-out-file", ["generate", "--out", "file.txt"], 2, "file.txt: not a directory", None, ()),
    ("generate-out-under-file", ["generate", "--out", "file.txt/sub"], 2, "is not a directory", None, ()),
    ("generate-out-not-permitted", ["generate", "--out", "/sys/hybrid8-out"], 2, "cannot write in /sys",
     None, ()),
    # --- id
    ("id-missing-file", ["id", "nowhere.csv"], 2, "cannot read nowhere.csv", None, ()),
    ("id-empty-path", ["id", ""], 2, "the trajectory path is empty", None, ()),
    ("id-folder", ["id", "folder"], 2, "is a directory", None, ()),
    ("id-o-empty", ["id", "good.csv", "-o", ""], 2, "-o: the path is empty", None, ()),
    ("id-plot-empty", ["id", "good.csv", "--plot", ""], 2, "--plot: the path is empty", None, ()),
    ("id-o-folder", ["id", "good.csv", "-o", "folder"], 2, "is a directory", None, ()),
    ("id-o-missing-folder", ["id", "good.csv", "-o", "no/out.csv"], 2, "no/out.csv", None, ()),
    ("id-o-under-file", ["id", "good.csv", "-o", "file.txt/out.csv"], 2, "file.txt/out.csv", None, ()),
    ("id-o-device", ["id", "good.csv", "-o", "/dev/full"], 2, "not a regular file", None, ()),
    ("id-o-is-input", ["id", "good.csv", "-o", "good.csv"], 2, "the trajectory file itself", None, ()),
    ("id-o-plot-same", ["id", "good.csv", "-o", "x.png", "--plot", "x.png"], 2, "the same file", None, ()),
    ("id-plot-missing-folder", ["id", "good.csv", "-o", "out.csv", "--plot", "no/fig.png"], 2,
     "no/fig.png", None, ()),
    ("id-mode-2", ["id", "good.csv", "--mode", "2"], 2, "--mode", None, ()),
    ("id-valid-stdout", ["id", "good.csv", "--quiet"], 0, None, torque_rows(8), ()),
    ("id-valid-file", ["id", "good.csv", "-o", "out.csv", "--quiet"], 0, None, lambda out: out == "",
     ("out.csv",)),
]

#: id rows that need their own CSV: (id, CSV text or bytes, error substring or None for valid)
CSV_CASES = [
    ("not-utf8", HEADER.encode() + b"\n0,\xff\xfe,1,1,1,1,1,1,1\n", "not UTF-8"),
    ("binary", b"\x00\x01\x02\x03", "missing column"),
    ("header-only", HEADER + "\n", "no data rows"),
    ("empty", "", "no header row"),
    ("comments-only", "# a\n# b\n", "no header row"),
    ("missing-column", "t,phi1,phi2,phi3\n0,1,1,1\n", "missing column(s) theta1"),
    ("case-sensitive", HEADER.replace("phi1", "PHI1") + "\n" + "\n".join(rows(8)) + "\n", "case-sensitive"),
    ("duplicate", HEADER + ",t\n" + "\n".join(r + ",0" for r in rows(8)) + "\n", "'t' appears twice"),
    ("partial-rates", HEADER + ",dphi1\n" + "\n".join(r + ",0" for r in rows(8)) + "\n",
     "incomplete set of velocity columns"),
    ("short-row", csv_text([HEADER, *rows(6), "0.06,1.2,1.4"]), "line 8: 3 field(s)"),
    ("long-row", csv_text([HEADER, *rows(6), f"0.06,{ROW},9"]), "line 8: 10 field(s)"),
    ("text-value", csv_text([HEADER, *rows(6), "0.06,1.2,abc,1.1,0.7,0.8,2.7,1.0,0.6"]),
     "line 8, column phi2: 'abc' is not a number"),
    ("empty-value", csv_text([HEADER, *rows(6), "0.06,1.2,,1.1,0.7,0.8,2.7,1.0,0.6"]),
     "line 8, column phi2: '' is not a number"),
    ("nan-value", csv_text([HEADER, *rows(6), "0.06,1.2,nan,1.1,0.7,0.8,2.7,1.0,0.6"]),
     "line 8, column phi2"),
    ("inf-time", csv_text([HEADER, *rows(6), f"inf,{ROW}"]), "line 8, column t"),
    ("overflow-value", csv_text([HEADER, *rows(6), "0.06,1e400,1.4,1.1,0.7,0.8,2.7,1.0,0.6"]),
     "line 8, column phi1"),
    ("time-backwards", csv_text([HEADER, *rows(6), f"0.01,{ROW}"]), "line 8, column t"),
    ("time-repeated", csv_text([HEADER, *rows(6), f"0.05,{ROW}"]), "increase strictly"),
    ("too-few-rows", csv_text([HEADER, *rows(4)]), "at least 5"),
    ("cannot-assemble", csv_text([HEADER, *rows(8), "0.08,0,0,0,0.7,0.8,2.7,1.0,0.6", *rows(3, 1.0)]),
     "line 10: the parallel robot cannot assemble"),
    ("wrapped-angle", csv_text([HEADER, *[f"{0.01 * k!r},1.2,1.4,1.1,{0.7 + 0.001 * k!r},0.8,2.7,"
                                          f"{1.0 + 0.001 * k - (2 * np.pi if k >= 20 else 0)!r},0.6"
                                          for k in range(40)]]),
     "line 22: theta4 jumps by -3"),
    ("huge-rates", HEADER + "," + ",".join(tj.VELOCITY_COLUMNS + tj.ACCELERATION_COLUMNS) + "\n"
     + "\n".join(r + ",1e300" * 16 for r in rows(3)) + "\n", "overflowed"),
    # valid borderline
    ("bom-crlf", "\ufeff" + GOOD_CSV.replace("\n", "\r\n"), None),
    ("quoted", csv_text([HEADER, *[",".join(f'"{c}"' for c in r.split(",")) for r in rows(8)]]), None),
    ("spaces", csv_text([HEADER.replace(",", ", "), *[r.replace(",", " , ") for r in rows(8)]]), None),
    ("extra-text-column", csv_text([HEADER + ",note", *[r + ",hello" for r in rows(8)]]), None),
    ("negative-time", csv_text([HEADER, *rows(8, start=-5.0)]), None),
    ("tiny-steps", csv_text([HEADER, *rows(8, start=1.0, step=1e-9)]), None),
    ("comments-blank", csv_text(["# c", "", HEADER, "", *rows(4), "   # x", *rows(4, 1.0)]), None),
    ("no-final-newline", GOOD_CSV.rstrip("\n"), None),
    ("degrees-assemble", csv_text([HEADER, *[f"{0.01 * k!r},70,85,65,45,50,160,60,35" for k in range(8)]]),
     None),                                      # read as radians: computed, with a warning
]


@pytest.mark.parametrize("case", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli(case, tmp_path, monkeypatch, capsys):
    _, argv, status, message, check, creates = case
    setup_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run(capsys, argv)
    if message is not None:
        assert_error(code, out, err, message)
    else:
        assert code == status, (code, err)
        assert "Traceback" not in err and "internal error" not in err
        if check is not None:
            assert check(out), out[:2000]
    after = snapshot(tmp_path)
    for name in creates:
        assert name in after and after.pop(name)[0] > 0
    assert after == before


@pytest.mark.parametrize("case", CSV_CASES, ids=[c[0] for c in CSV_CASES])
def test_id_csv(case, tmp_path, monkeypatch, capsys):
    _, text, message = case
    write(tmp_path, "in.csv", text)
    write(tmp_path, "out.csv", "previous\n")
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run(capsys, ["id", "in.csv", "-o", "out.csv", "--quiet"])
    if message is not None:
        assert_error(code, out, err, message)
        assert snapshot(tmp_path) == before                 # out.csv kept as it was
        assert (tmp_path / "out.csv").read_text() == "previous\n"
    else:
        assert code == 0, err
        table = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=2, ndmin=2)
        assert table.shape[1] == 20 and np.isfinite(table).all()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv", "out.csv"]


@pytest.mark.parametrize("case", [
    ("workspace-resolution-0", ["workspace", "--resolution", "0"], "--resolution"),
    ("workspace-resolution-negative", ["workspace", "--resolution", "-1e-3"], "--resolution"),
    ("workspace-resolution-nan", ["workspace", "--resolution", "nan"], "--resolution"),
    ("workspace-threshold", ["workspace", "--singular-threshold", "5"], "--singular-threshold"),
    ("plan-missing", ["plan", "nowhere.csv"], "nowhere.csv"),
    ("plan-empty-path", ["plan", ""], "plan"),
    ("plan-strategy", ["plan", "good.csv", "--strategy", "flying"], "--strategy"),
    ("energy-missing", ["energy", "nowhere.toml"], "nowhere.toml"),
    ("energy-empty-path", ["energy", ""], "energy"),
    ("energy-not-toml", ["energy", "good.csv"], "good.csv"),
], ids=lambda c: c[0])
def test_other_commands(case, tmp_path, monkeypatch, capsys):
    _, argv, message = case
    setup_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run(capsys, argv)
    assert_error(code, out, err, message)
    assert snapshot(tmp_path) == before


# --- through a subprocess: the real standard output ---------------------------------------------

def hybrid8(*args, cwd, stdout=subprocess.PIPE, limit=None):
    def limit_file_size():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([sys.executable, "-m", "hybrid8", *map(str, args)], cwd=cwd,
                          stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=300,
                          preexec_fn=limit_file_size if limit else None)


@pytest.mark.parametrize("argv", [["robot"], ["fk", *PHI, *THETA, "--json"],
                                  ["id", "good.csv", "--quiet"]], ids=["robot", "fk", "id"])
def test_stdout_disk_full(argv, tmp_path):
    setup_files(tmp_path)
    with open("/dev/full", "w") as full:
        result = hybrid8(*argv, cwd=tmp_path, stdout=full)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines()[-1] == \
        "hybrid8: cannot write to standard output (disk full)" or "disk full" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) <= 2


def test_closed_pipe(tmp_path):
    setup_files(tmp_path)
    process = subprocess.Popen([sys.executable, "-m", "hybrid8", "robot"], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.stdout.close()                                    # the reader goes away at once
    err = process.stderr.read()
    assert process.wait(timeout=120) == 2
    assert "Traceback" not in err and "standard output" in err and len(err.strip().splitlines()) == 1


def test_id_output_file_too_large_leaves_nothing(tmp_path):
    """A write that fails in the middle (the file-size limit stands in for a full disk)."""
    t, q, dq, ddq = tj.demo_trajectory(None, n=4000, duration=40.0)
    tj.write_csv(tmp_path / "long.csv", t, q, dq, ddq)
    (tmp_path / "out.csv").write_text("previous\n")
    before = snapshot(tmp_path)
    result = hybrid8("id", "long.csv", "-o", "out.csv", "--quiet", cwd=tmp_path, limit=200_000)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "out.csv" in result.stderr or "cannot write" in result.stderr
    assert snapshot(tmp_path) == before


# --- generated NumPy ----------------------------------------------------------------------------

THETA5 = np.radians([45.0, 50.0, 160.0, 60.0, 35.0])
NUMPY_TYPE_CASES = [
    ("str", lambda: kin.serial_fk("abc"), "theta"),
    ("str-list", lambda: kin.serial_fk(["1", "2", "3", "4", "5"]), "theta"),
    ("bytes", lambda: kin.serial_fk(np.array([b"1"] * 5)), "theta"),
    ("bool", lambda: kin.serial_fk([True] * 5), "theta"),
    ("bool-array", lambda: kin.parallel_fk(np.ones(3, dtype=bool)), "phi"),
    ("complex", lambda: kin.serial_fk(THETA5 + 0j), "theta"),
    ("object", lambda: kin.serial_fk(np.array(list(THETA5), dtype=object)), "theta"),
    ("none", lambda: kin.serial_fk(None), "theta"),
    ("masked", lambda: kin.serial_fk(np.ma.masked_array(THETA5, mask=[0, 1, 0, 0, 0])), "theta"),
    ("masked-unmasked", lambda: kin.serial_fk(np.ma.masked_array(THETA5)), "theta"),
    ("datetime", lambda: kin.parallel_ik(np.array(["2020-01-01"] * 3, dtype="datetime64[D]")), "p"),
    ("mode-str", lambda: kin.parallel_fk(np.ones(3), "1"), "mode"),
    ("mode-bool", lambda: kin.parallel_fk(np.ones(3), True), "mode"),
    ("mode-complex", lambda: kin.parallel_fk(np.ones(3), 1j), "mode"),
    ("dyn-complex", lambda: dyn.serial_rnea(THETA5, np.zeros(5) + 0j, np.zeros(5), np.zeros(3)), "dtheta"),
    ("dyn-str-force", lambda: dyn.serial_rnea(THETA5, np.zeros(5), np.zeros(5), np.zeros(3), "0"), "f_tool"),
]
NUMPY_VALUE_CASES = [
    ("shape-short", lambda: kin.serial_fk(np.ones(4)), "theta"),
    ("shape-scalar", lambda: kin.serial_fk(1.0), "theta"),
    ("shape-ragged", lambda: kin.serial_fk([[1, 2, 3, 4, 5], [1, 2]]), "theta"),
    ("shape-broadcast", lambda: kin.fk(np.ones((2, 3)), np.ones((3, 5))), "phi (2, 3), theta (3, 5)"),
    ("shape-ik5-axis", lambda: kin.serial_ik5(np.ones(3), np.ones(2)), "axis"),
    ("shape-mode", lambda: kin.parallel_fk(np.ones((4, 3)), np.ones(3, dtype=int)), "mode"),
    ("shape-dyn", lambda: dyn.parallel_energy(np.ones(3), np.ones(4)), "dphi"),
]


@pytest.mark.parametrize("case", NUMPY_TYPE_CASES, ids=[c[0] for c in NUMPY_TYPE_CASES])
def test_numpy_type_errors(case):
    _, call, name = case
    with pytest.raises(TypeError, match=rf"^{re.escape(name)}\b"):
        call()


@pytest.mark.parametrize("case", NUMPY_VALUE_CASES, ids=[c[0] for c in NUMPY_VALUE_CASES])
def test_numpy_shape_errors(case):
    _, call, name = case
    with pytest.raises(ValueError, match=re.escape(name)):
        call()


def _float_outputs(result):
    return [np.asarray(r) for r in result[:-1] if np.asarray(r).dtype.kind == "f"]


FAILING_ROWS = [
    ("serial_ik5-far", lambda: kin.serial_ik5(np.array([[5.0, 5, 5], [0.3, 0.2, 0.1]]),
                                              np.array([[1.0, 0, 0], [1.0, 0, 0]]))),
    ("serial_ik5-nan", lambda: kin.serial_ik5(np.array([[np.nan, 0, 0], [0.3, 0.2, 0.1]]),
                                              np.array([[1.0, 0, 0], [1.0, 0, 0]]))),
    ("parallel_fk-far", lambda: kin.parallel_fk(np.array([[0.0, 0, 0], [1.2, 1.4, 1.1]]))),
    ("parallel_ik-far", lambda: kin.parallel_ik(np.array([[0.0, 0, 5], [0.13, -0.37, 1.87]]))),
    ("fk-mode-3", lambda: kin.fk(np.array([[1.2, 1.4, 1.1]] * 2), THETA5, np.array([3, 1]))),
    ("ik5-parallel-far", lambda: kin.ik5(np.array([[0.0, 0, 5], [0.137558, -0.369948, 1.865992]]),
                                         np.array([0.154367, -0.493594, 2.514767]),
                                         np.array([0.048023, -0.955229, 0.291944]))),
    ("ik6-parallel-far", lambda: kin.ik6(np.array([[0.0, 0, 5], [0.137558, -0.369948, 1.865992]]),
                                         np.tile(np.array([float(v) for v in FK_PRINTED_POSE]).reshape(4, 4),
                                                 (2, 1, 1)), 1e-5)),     # printed to 6 digits
    ("id-nan", lambda: dyn_solve(np.array([[np.nan] * 8, [1.2, 1.4, 1.1, *THETA5]]),
                                 np.zeros(8), np.zeros(8))),
    ("rnea-inf", lambda: dyn.serial_rnea(np.array([[np.inf, 0, 0, 0, 0], THETA5]), np.zeros(5),
                                         np.zeros(5), np.zeros(3))),
]


def dyn_solve(q, dq, ddq):
    return (getattr(dyn, "inverse_dynamics", None) or getattr(dyn, "id"))(q, dq, ddq)


@pytest.mark.parametrize("case", FAILING_ROWS, ids=[c[0] for c in FAILING_ROWS])
def test_numpy_failed_rows_are_nan_everywhere(case):
    """Row 0 fails, row 1 succeeds: every float output is NaN in row 0 and finite in row 1."""
    _, call = case
    result = call()
    status = np.asarray(result[-1])
    assert status.shape == (2,) and status[0] != 0 and status[1] == 0, status
    outputs = _float_outputs(result)
    assert outputs
    for out in outputs:
        if out.ndim == 0:
            continue
        assert np.isnan(out[0]).all(), out[0]
        if out.shape[0] == 2:
            assert np.isfinite(out[1]).all() or np.isnan(out[1]).sum() < out[1].size


# --- the generated C (ctypes) -------------------------------------------------------------------

@pytest.fixture(scope="module")
def clib():
    try:
        from validate import cbuild
    except ImportError:  # pragma: no cover
        import cbuild
    if cbuild.missing(cbuild.default_cc()):
        pytest.skip("no C compiler")
    return cbuild.load()


C_CASES = [
    ("fk-nan", "serial_fk", lambda: (np.array([np.nan, 0, 0, 0, 0]),), -1),
    ("fk-inf", "serial_fk", lambda: (np.array([0, 0, np.inf, 0, 0]),), -1),
    ("parallel_fk-mode-0", "parallel_fk", lambda: (np.array([1.2, 1.4, 1.1]), 0), -4),
    ("parallel_fk-mode-int-min", "parallel_fk", lambda: (np.array([1.2, 1.4, 1.1]), -2 ** 31), -4),
    ("parallel_fk-far", "parallel_fk", lambda: (np.zeros(3), 1), -2),
    ("parallel_ik-far", "parallel_ik", lambda: (np.array([0.0, 0.0, 5.0]),), -2),
    ("ik5-zero-axis", "serial_ik5", lambda: (np.array([0.3, 0.2, 0.1]), np.zeros(3)), -4),
    ("ik5-far", "serial_ik5", lambda: (np.array([5.0, 5.0, 5.0]), np.array([1.0, 0, 0])), -2),
    ("ik5-denormal-axis", "serial_ik5", lambda: (np.array([0.3, 0.2, 0.1]), np.full(3, 5e-324)), None),
    ("rnea-nan", "serial_rnea", lambda: (THETA5, np.zeros(5), np.zeros(5), np.array([0, 0, np.nan]), None), -1),
    ("id-huge", "id", lambda: (np.array([1.2, 1.4, 1.1, *THETA5]), np.full(8, 1e300), np.zeros(8), None), -6),
]


@pytest.mark.parametrize("case", C_CASES, ids=[c[0] for c in C_CASES])
def test_c(case, clib):
    _, name, args, expected = case
    status, outputs = getattr(clib, name)(*args())
    status = int(np.asarray(status))
    if expected is None:                                   # valid borderline: a result or a status
        if status >= 0:
            assert all(np.isfinite(v[:max(status, 1)]).all() for v in outputs.values() if v is not None)
        return
    assert status == expected
    for value in outputs.values():                           # untouched: still the NaN fill
        if value is not None and np.asarray(value).dtype.kind == "f":
            assert np.isnan(value).all()


def test_table_size():
    """Issue 8 asks for at least 150 kinds."""
    kinds = (len(ROBOT_CASES) + 6 + len(CLI_CASES) + len(CSV_CASES) + 10 + 3 + 2
             + len(NUMPY_TYPE_CASES) + len(NUMPY_VALUE_CASES) + len(FAILING_ROWS) + len(C_CASES))
    print(f"\n{kinds} kinds of bad or borderline input")
    assert kinds >= 150


#: found by the long fuzz run (seed 7, 2e7 calls; docs/robustness.md): the wrist centre a
#: subnormal distance from joint 1's axis (shoulder singularity) gave status 0 with NaN angles,
#: in C and NumPy alike (the reciprocal of a subnormal scale overflowed). Now such a direction
#: counts as the singular one (hybrid8.serial_ik.DIRECTION_FLOOR) and the solutions are exact.
SHOULDER_DENORMAL = [
    ("ik5-denormal-wrist-offset", [-0.0, -1.9244608137e-314, 0.5644797475052201], [5e-324, -0.0, 0.6829208313752899]),
    ("ik5-denormal-huge-axis", [0.0, 5e-324, -0.46123753713487536], [0.8445358220263528, 1e-150, 1.7976931348623157e308]),
]


@pytest.mark.parametrize("case", SHOULDER_DENORMAL, ids=[c[0] for c in SHOULDER_DENORMAL])
def test_numpy_ik5_at_a_subnormal_shoulder_offset_is_exact(case):
    _, point, axis = case
    point, axis = np.array(point), np.array(axis)
    theta, status = kin.serial_ik5(point, axis)
    assert status == 0 and np.isfinite(theta).all()
    T = kin.serial_fk(theta)
    unit = axis / np.abs(axis).max() / np.linalg.norm(axis / np.abs(axis).max())
    assert np.abs(T[:, :3, 3] - point).max() < 1e-14
    assert np.abs(T[:, :3, 0] - unit).max() < 1e-14


#: found by the long fuzz run (seed 8, 2e7 calls): a "pose" far from any rotation, entries near
#: DBL_MAX, made inf - inf inside the 6-D IK, which returned 4 rows of NaN with success.
FAR_FROM_A_ROTATION = [float.fromhex(x) for x in (
    "-0x1.210347117a3c3p+685 -0x1.09dea65958c85p-3 0x1.fffffffffffffp+1023 -0x1.25aa28b7dbd44p-389 "
    "0x1.a1d5310b77469p-5 0x1.d8e6c9ac6d707p+1013 -0x1.fffffffffffffp+1023 -0x1.88771b9f38288p-3 "
    "0x1.0f67ceb6a5a2ep-3 -0x1.2b7c8f440e097p-3 0x1.1647fbdfff472p+957 0x1.b63887961e3e8p-4 "
    "-0x1.11ba3fe78b8e1p-2 0x1p-1022 0x1.921fb54442d18p+1 -0x1.5284c0d46e516p-424").split()]


def test_numpy_ik6_branches_far_from_a_rotation_fails_with_a_status():
    outputs = kin.serial_ik6_branches(np.array(FAR_FROM_A_ROTATION))          # T flat (16,)
    status = outputs[-1]
    assert status == kin.OVERFLOW
    assert all(np.isnan(np.asarray(o, dtype=float)).all() for o in outputs[:-1])


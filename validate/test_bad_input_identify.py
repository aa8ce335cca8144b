"""Bad input of ``hybrid8 excite`` and ``hybrid8 identify`` (app/cmd_identify.py), in the style
of validate/test_bad_input_app.py: each row exits 2 with one line on stderr naming the option,
file, line or column, nothing on standard output, and every file around untouched."""
from __future__ import annotations

import numpy as np
import pytest

from test_bad_input_app import _check

T = np.arange(40) * 0.05
PHI = np.radians([70.0, 85.0, 65.0])
ROWS = [[t, *(PHI[k] + 0.02 * np.sin(t + k) for k in range(3)),
         *(0.3 * np.sin(0.7 * t + k) + 0.5 for k in range(5))] for t in T]
JOINTS = "t,phi1,phi2,phi3,theta1,theta2,theta3,theta4,theta5"
TORQUES = "Q1,Q2,Q3,tau1,tau2,tau3,tau4,tau5"


def data(rows=ROWS, torques=True, header=None, cell=None):
    """A trajectory CSV with measured torques (made-up values: the rows exercise the reader)."""
    head = header or (JOINTS + ("," + TORQUES if torques else ""))
    lines = [head]
    for k, row in enumerate(rows):
        values = [repr(float(v)) for v in row] + ([repr(0.1 * k + j) for j in range(8)]
                                                  if torques else [])
        if cell is not None and k == cell[0]:
            values[cell[1]] = cell[2]
        lines.append(",".join(values))
    return "\n".join(lines) + "\n"


def torques(rows=40, shift=0.0):
    lines = ["t," + TORQUES] + [",".join([repr(float(T[k] + shift))] + [repr(0.1 * k)] * 8)
                                for k in range(rows)]
    return "\n".join(lines) + "\n"


CASES = [
    # excite: outputs and bounds
    ("excite-no-o", {}, ["excite"], "-o"),
    ("excite-o-empty", {}, ["excite", "-o", ""], "-o: the path is empty"),
    ("excite-o-folder", {}, ["excite", "-o", "folder"], "is a directory"),
    ("excite-o-fifo", {}, ["excite", "-o", "fifo"], "not a regular file"),
    ("excite-o-dev-null", {}, ["excite", "-o", "/dev/null"], "not a regular file"),
    ("excite-o-is-robot", {}, ["excite", "-o", "robot.toml", "--robot", "robot.toml"],
     "robot file itself"),
    ("excite-duration-zero", {}, ["excite", "-o", "x.csv", "--duration", "0"], "--duration"),
    ("excite-duration-nan", {}, ["excite", "-o", "x.csv", "--duration", "nan"], "--duration"),
    ("excite-duration-text", {}, ["excite", "-o", "x.csv", "--duration", "ten"], "--duration"),
    ("excite-rate-negative", {}, ["excite", "-o", "x.csv", "--rate", "-5"], "--rate"),
    ("excite-too-many-samples", {}, ["excite", "-o", "x.csv", "--rate", "1e9"], "at most"),
    ("excite-harmonics-zero", {}, ["excite", "-o", "x.csv", "--harmonics", "0"], "--harmonics"),
    ("excite-candidates-huge", {}, ["excite", "-o", "x.csv", "--candidates", "100000"],
     "--candidates"),
    # identify: the data
    ("identify-missing-file", {}, ["identify", "nothing.csv"], "nothing.csv"),
    ("identify-no-torque-columns", {"d.csv": data(torques=False)}, ["identify", "d.csv"],
     "missing column(s) Q1"),
    ("identify-torque-text", {"d.csv": data(cell=(3, 10, "abc"))}, ["identify", "d.csv"],
     "line 5, column Q2"),
    ("identify-torque-nan", {"d.csv": data(cell=(7, 15, "nan"))}, ["identify", "d.csv"],
     "column tau4"),
    ("identify-duplicated-torque", {"d.csv": data(header=JOINTS + ",Q1,Q1,Q3,tau1,tau2,tau3,"
                                                               "tau4,tau5")},
     ["identify", "d.csv"], "appears twice"),
    ("identify-too-few-samples", {"d.csv": data(rows=ROWS[:6])}, ["identify", "d.csv"],
     "at least"),
    ("identify-torques-rows", {"d.csv": data(torques=False), "t.csv": torques(rows=30)},
     ["identify", "d.csv", "--torques", "t.csv"], "30 data rows"),
    ("identify-torques-times", {"d.csv": data(torques=False), "t.csv": torques(shift=0.01)},
     ["identify", "d.csv", "--torques", "t.csv"], "t = "),
    ("identify-torques-missing-file", {"d.csv": data(torques=False)},
     ["identify", "d.csv", "--torques", "none.csv"], "none.csv"),
    # identify: outputs
    ("identify-save-empty", {"d.csv": data()}, ["identify", "d.csv", "--save-robot", ""],
     "--save-robot: the path is empty"),
    ("identify-save-folder", {"d.csv": data()}, ["identify", "d.csv", "--save-robot", "folder"],
     "is a directory"),
    ("identify-save-is-data", {"d.csv": data()}, ["identify", "d.csv", "--save-robot", "d.csv"],
     "itself"),
    ("identify-save-is-robot", {"d.csv": data()},
     ["identify", "d.csv", "--robot", "robot.toml", "--save-robot", "robot.toml"], "itself"),
    ("identify-save-fifo", {"d.csv": data()}, ["identify", "d.csv", "--save-robot", "fifo"],
     "not a regular file"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_identify_and_excite_refuse_in_one_line(case, tmp_path, capsys, monkeypatch):
    _, extra, argv, message = case
    _check(tmp_path, capsys, monkeypatch, extra, argv, message)

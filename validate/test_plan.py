"""``hybrid8 plan``: seams turned into joint trajectories, checked by an independent path.

The seams: ``validate/data/seam_short.csv`` (a 0.28 m weld that one platform position reaches)
and ``validate/data/seam_long.csv`` (a 1.74 m seam that no single position reaches; ``parked``
must refuse it and point to ``moving``). Every output is checked here without the planner's
numbers: the platform position from the actuator angles by Newton on the loop closures written
in the test (``Legs`` of test_parallel_dynamics), the tool pose by Pinocchio (reference model
built from the robot file), limits from the robot file, continuity, the rates against
differences of the positions and of the seam, and ``hybrid8 id`` must accept the file.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.app.trajectory import read_csv

DATA = Path(__file__).parent / "data"


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def read_seam_numpy(path):
    table = np.loadtxt(path, delimiter=",", comments="#", skiprows=2)
    return table[:, 0], table[:, 1:4], table[:, 4:7] / np.linalg.norm(table[:, 4:7], axis=1)[:, None]


def check_plan(robot, reference, joints_csv, seam_csv, report):
    from test_parallel_dynamics import Legs
    traj = read_csv(joints_csv)
    t, x, u = read_seam_numpy(seam_csv)
    assert traj.dq is not None and traj.ddq is not None
    assert np.array_equal(traj.t, t), "one output row per seam sample, same t"
    legs = Legs(robot)
    guess = np.array(report["platform_m"] if isinstance(report["platform_m"], list)
                     else report["platform_m"]["start"])
    p = np.empty((len(t), 3))
    for k in range(len(t)):                         # track the assembly by continuity
        p[k] = legs.polish(traj.q[k, :3], guess, iterations=8)
        guess = p[k] if k == 0 else 2 * p[k] - p[k - 1]
    assert np.abs(legs.closure(traj.q[:, :3], p)).max() < 1e-12
    point_err = axis_err = 0.0
    for k in range(len(t)):
        T = reference.tool_pose(p[k], traj.q[k, 3:])
        point_err = max(point_err, np.abs(T[:3, 3] - x[k]).max())
        axis_err = max(axis_err, np.abs(T[:3, 0] - u[k]).max())
    assert point_err <= 1e-9 and axis_err <= 1e-9, (point_err, axis_err)
    lim = np.radians(np.array(robot.joint_limits_deg))
    assert ((traj.q >= lim[:, 0] - 1e-12) & (traj.q <= lim[:, 1] + 1e-12)).all()
    step = np.abs(np.diff(traj.q, axis=0)).max()
    assert step < 0.05, f"largest joint step between samples {step} rad"
    # rates: against central differences of the positions (both second order in h)
    h = np.diff(t).max()
    fd = np.gradient(traj.q, t, axis=0, edge_order=2)
    scale = np.abs(traj.dq).max() + 1e-12
    assert np.abs(fd - traj.dq).max() <= 2e-3 * scale, np.abs(fd - traj.dq).max() / scale
    fdd = np.gradient(traj.dq, t, axis=0, edge_order=2)
    assert np.abs(fdd - traj.ddq).max() <= 1e-12 + 1e-9 * np.abs(traj.ddq).max()
    # the tool point moves with the seam: d/dt of the Pinocchio tool point = seam rate
    tool = np.array([reference.tool_pose(p[k], traj.q[k, 3:])[:3, 3] for k in range(len(t))])
    assert np.allclose(np.gradient(tool, t, axis=0), np.gradient(x, t, axis=0), atol=1e-9 / h)
    return traj, p


def test_short_seam_parked(robot, reference, tmp_path, capsys):
    out, rep = tmp_path / "joints.csv", tmp_path / "report.json"
    code, _, err = run(capsys, "plan", DATA / "seam_short.csv", "-o", out, "--report", rep,
                       "--plot", tmp_path / "plan.png")
    assert code == 0, err
    report = json.loads(rep.read_text())
    assert report["strategy"] == "parked"
    traj, p = check_plan(robot, reference, out, DATA / "seam_short.csv", report)
    assert np.abs(p - p[0]).max() < 1e-12, "parked: the platform does not move"
    assert np.abs(traj.dq[:, :3]).max() == 0.0
    assert report["min_singularity_measures"]["parallel_direct"] >= 0.02
    assert min(report["joint_limit_margin_deg"].values()) > 0
    assert (tmp_path / "plan.png").stat().st_size > 1000
    code, _, err = run(capsys, "id", out, "-o", tmp_path / "torques.csv", "--quiet")
    assert code == 0, err


def test_long_seam_parked_refused_moving_done(robot, reference, tmp_path, capsys):
    out = tmp_path / "joints.csv"
    code, _, err = run(capsys, "plan", DATA / "seam_long.csv", "-o", out)
    assert code == 2
    lines = [l for l in err.strip().splitlines() if not l.startswith("hybrid8 plan:")]
    assert len(lines) == 1 and "--strategy moving" in lines[0] and "Traceback" not in err
    assert not out.exists(), "nothing written on refusal"
    rep = tmp_path / "report.json"
    code, _, err = run(capsys, "plan", DATA / "seam_long.csv", "-o", out, "--strategy",
                       "moving", "--report", rep)
    assert code == 0, err
    report = json.loads(rep.read_text())
    traj, p = check_plan(robot, reference, out, DATA / "seam_long.csv", report)
    assert np.ptp(p[:, 0]) > 1.0, "the platform carries the arm along the seam"
    code, _, err = run(capsys, "id", out, "-o", tmp_path / "torques.csv", "--quiet")
    assert code == 0, err
    check_roll(reference, traj, p, report)
    # strategy optimal: the same checks, and at most 75 % of moving's consumed energy
    opt, opt_rep = tmp_path / "optimal.csv", tmp_path / "optimal.json"
    code, _, err = run(capsys, "plan", DATA / "seam_long.csv", "-o", opt, "--strategy",
                       "optimal", "--report", opt_rep)
    assert code == 0, err
    report = json.loads(opt_rep.read_text())
    traj, p = check_plan(robot, reference, opt, DATA / "seam_long.csv", report)
    check_roll(reference, traj, p, report)
    code, _, err = run(capsys, "id", opt, "-o", tmp_path / "optimal_torques.csv", "--quiet")
    assert code == 0, err
    e_moving = consumed_from_id(tmp_path / "torques.csv")
    e_optimal = consumed_from_id(tmp_path / "optimal_torques.csv")
    assert e_optimal <= 0.75 * e_moving, (e_optimal, e_moving)
    readme = " ".join((Path(__file__).parents[1] / "README.md").read_text().split())
    assert (f"{e_optimal:.1f} J on the long seam, {100 * e_optimal / e_moving:.0f} % of "
            f"`moving`'s {e_moving:.1f} J") in readme, "the README's numbers are the test's"
    assert np.isclose(report["objective"]["E_mechanical_J"], e_optimal, rtol=1e-9)
    terms = report["objective"]
    assert np.isclose(terms["J"], terms["E_drive_J"] + 10.0 * terms["torch_roll_travel_rad"])
    assert all(terms["J"] <= c["J"] for c in terms["candidates"])


def consumed_from_id(path):
    """The last E_consumed of a ``hybrid8 id`` output (J)."""
    rows = [line for line in Path(path).read_text().splitlines() if not line.startswith("#")]
    header = rows[0].split(",")
    return float(rows[-1].split(",")[header.index("E_consumed")])


def check_roll(reference, traj, p, report):
    """The torch roll travel of the report against Pinocchio's tool frames: the rotation about
    the tool axis between samples, atan2(y' . z, y' . y)."""
    frames = np.array([reference.tool_pose(p[k], traj.q[k, 3:])[:3, :3] for k in range(len(p))])
    y, z = frames[:, :, 1], frames[:, :, 2]
    roll = np.arctan2(np.sum(y[1:] * z[:-1], 1), np.sum(y[1:] * y[:-1], 1))
    assert np.isclose(report["torch_roll_deg"]["travel"], np.degrees(np.abs(roll).sum()), rtol=1e-9, atol=1e-9)
    assert np.isclose(report["torch_roll_deg"]["net"], np.degrees(roll.sum()), rtol=1e-9, atol=1e-9)


def test_unreachable_and_bad_seams(tmp_path, capsys):
    t, x, u = read_seam_numpy(DATA / "seam_short.csv")
    far = tmp_path / "far.csv"
    x2 = x.copy()
    x2[150:, 2] += np.linspace(0, 4.0, len(x) - 150)      # climbs out of every workspace
    np.savetxt(far, np.column_stack([t, x2, u]), delimiter=",", header="t,x,y,z,ux,uy,uz",
               comments="")
    code, _, err = run(capsys, "plan", far, "--strategy", "moving", "-o", tmp_path / "o.csv")
    assert code == 2 and "sample" in err and "Traceback" not in err
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,ux,uy\n0,0,0,0,0,0\n")
    code, _, err = run(capsys, "plan", bad)
    assert code == 2 and "uz" in err and len(err.strip().splitlines()) == 1

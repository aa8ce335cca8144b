"""``hybrid8 id``: inverse dynamics along a trajectory CSV (derive/trajectory.py).

Checked here: the exact output columns; torques equal the generated ``dyn.inverse_dynamics`` row by row;
differentiated rates agree with the exact ones to the finite-difference error (velocity error
<= h^2/3 max|q'''|, acceleration error <= h^2 max|q''''| (theory 11/12 h^2 at the ends),
torques converging as h^2); power balance: E_total equals the change of the whole robot's
kinetic + potential energy to the trapezoidal-rule accuracy; every malformed CSV gives exit 2
and names the line, without a traceback; --plot writes a PNG; a 20000-row run shows the
progress bar unless --quiet.
"""
from __future__ import annotations

import csv
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.app import trajectory as tj
from hybrid8.generator.runtime import numpy_module
from hybrid8.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]


def hybrid8(*args, raw=False):
    """Run the command as users do; ``raw`` keeps stderr's carriage returns (text mode would
    turn the progress bar's ``\r`` into newlines)."""
    result = subprocess.run([sys.executable, "-m", "hybrid8", *args], cwd=ROOT,
                            capture_output=True, text=not raw, timeout=300)
    if raw:
        result.stdout, result.stderr = result.stdout.decode(), result.stderr.decode()
    return result


def read_table(path):
    with open(path, newline="") as stream:
        rows = [r for r in csv.reader(stream) if r and not r[0].startswith("#")]
    return rows[0], np.array(rows[1:], dtype=float)


def first(result):
    """The energy array whether an energy function returns it alone or with a status."""
    return result[0] if isinstance(result, tuple) else result


@pytest.fixture(scope="module")
def dyn(robot):
    return numpy_module(robot, "dynamics")


@pytest.fixture(scope="module")
def demo(robot):
    return tj.demo_trajectory(robot, n=401, duration=4.0)


@pytest.fixture(scope="module")
def files(tmp_path_factory, demo):
    folder = tmp_path_factory.mktemp("trajectory")
    t, q, dq, ddq = demo
    paths = {"positions": folder / "positions.csv", "rates": folder / "rates.csv",
             "velocities": folder / "velocities.csv"}
    tj.write_csv(paths["positions"], t, q)
    tj.write_csv(paths["rates"], t, q, dq, ddq)
    tj.write_csv(paths["velocities"], t, q, dq)
    return folder, paths


def run_in_process(capsys, *args):
    code = cli.main(["id", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --- the demo trajectory ------------------------------------------------------------------

def test_demo_trajectory_inside_limits_and_assembles(robot, dyn, demo):
    t, q, dq, ddq = demo
    lo, hi = np.radians(np.array(robot.joint_limits_deg)).T
    assert ((q >= lo) & (q <= hi)).all()
    assert (dyn.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])[3] == 0).all()
    # the rates are the exact derivatives of the positions
    assert np.allclose(tj.velocity(t, q), dq, atol=1e-3) and np.allclose(tj.velocity(t, dq), ddq, atol=1e-2)
    assert np.allclose(np.degrees(q).mean(axis=0), tj.DEMO_CENTRE_DEG, atol=max(tj.DEMO_AMPLITUDE_DEG))


# --- output: columns, torques, powers, energies ---------------------------------------------

def test_subprocess_output_columns_and_torques_row_by_row(files, dyn, demo):
    folder, paths = files
    out = folder / "torques.csv"
    result = hybrid8("id", str(paths["rates"]), "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    header, table = read_table(out)
    assert tuple(header) == tj.OUTPUT_COLUMNS == (
        "t", "Q1", "Q2", "Q3", "tau1", "tau2", "tau3", "tau4", "tau5",
        "P_Q1", "P_Q2", "P_Q3", "P_tau1", "P_tau2", "P_tau3", "P_tau4", "P_tau5",
        "P_total", "E_total", "E_consumed")
    t, q, dq, ddq = demo
    assert table.shape == (t.size, 20)
    assert np.array_equal(table[:, 0], t)              # written at full precision, read back exactly
    tau, status = dyn.inverse_dynamics(q, dq, ddq)
    assert (status == 0).all()
    np.testing.assert_allclose(table[:, 1:9], tau, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(table[:, 9:17], tau * dq, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(table[:, 17], (tau * dq).sum(axis=1), rtol=1e-12, atol=1e-12)
    power = table[:, 17]
    e_total = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    np.testing.assert_allclose(table[:, 18], e_total, rtol=1e-12, atol=1e-12)
    positive = np.maximum(table[:, 9:17], 0.0).sum(axis=1)
    e_consumed = np.concatenate([[0.0], np.cumsum(0.5 * (positive[1:] + positive[:-1]) * np.diff(t))])
    np.testing.assert_allclose(table[:, 19], e_consumed, rtol=1e-12, atol=1e-12)
    assert (np.diff(table[:, 19]) >= 0).all() and table[-1, 19] >= abs(table[-1, 18])
    # summary on stderr
    assert "401 rows" in result.stderr and "peak |torque|" in result.stderr
    assert "consumed energy" in result.stderr and "differentiated" not in result.stderr


def test_in_process_stdout_and_differentiation_note(files, capsys):
    folder, paths = files
    code, out, err = run_in_process(capsys, paths["positions"], "--quiet")
    assert code == 0, err
    assert out.splitlines()[0] == ("# hybrid8-robot: name=paper file=<default> sha256="
                                   + load_robot().sha256)
    lines = out.splitlines()[1:]
    assert lines[0] == ",".join(tj.OUTPUT_COLUMNS) and len(lines) == 402
    assert "differentiated" in err and "numpy.gradient" in err
    assert "peak" not in err                              # --quiet: no summary, no bar
    code, out, err = run_in_process(capsys, paths["velocities"], "--quiet")
    assert code == 0 and "accelerations differentiated from the velocities" in err


def test_library_matches_command(robot, files, demo, capsys):
    folder, paths = files
    out = folder / "lib.csv"
    assert run_in_process(capsys, paths["rates"], "-o", out, "--quiet")[0] == 0
    t, q, dq, ddq = demo
    result = tj.inverse_dynamics_along(robot, t, q, dq, ddq)
    assert result["differentiated"] == ()
    _, table = read_table(out)
    assert np.array_equal(table, tj.output_table(result))


# --- differentiated rates -------------------------------------------------------------------

def _sinusoids(t):
    centre, amplitude = np.radians(tj.DEMO_CENTRE_DEG), np.radians(tj.DEMO_AMPLITUDE_DEG)
    omega, phase = 2 * np.pi * np.array(tj.DEMO_FREQUENCY_HZ), np.array(tj.DEMO_PHASE_RAD)
    angle = omega * t[:, None] + phase
    return (centre + amplitude * np.sin(angle), amplitude * omega * np.cos(angle),
            -amplitude * omega ** 2 * np.sin(angle), amplitude * omega ** 3, amplitude * omega ** 4)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_finite_differences_second_order_everywhere(jitter):
    """Per joint, with h the mean step: |dq error| <= h^2/3 max|q'''| and |ddq error| <=
    h^2 max|q''''|, at every sample including the ends, on uniform and on jittered grids (each
    time moved by up to 30 % of a step); halving h divides the errors by about 4."""
    rng = np.random.default_rng(7)
    errors = []
    for n in (201, 401, 801):
        t = np.linspace(0.0, 4.0, n)
        h = t[1] - t[0]
        t[1:-1] += rng.uniform(-jitter, jitter, n - 2) * h
        q, dq, ddq, d3, d4 = _sinusoids(t)
        ev = np.abs(tj.velocity(t, q) - dq)
        ea = np.abs(tj.acceleration(t, q) - ddq)
        bound_v = (1 / 3 if jitter == 0 else 0.5) * h ** 2 * d3
        assert (ev <= bound_v).all(), (ev / (h ** 2 * d3)).max()
        assert (ea <= 1.0 * h ** 2 * d4 * (1 if jitter == 0 else 1.3)).all(), (ea / (h ** 2 * d4)).max()
        errors.append((ev.max(), ea.max()))
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.0 < coarse[0] / fine[0] < 5.5 and 3.0 < coarse[1] / fine[1] < 5.5


def test_given_and_differentiated_rates_agree(robot, dyn):
    """Torques from differentiated rates differ from those from the exact rates by the
    finite-difference error: below 5e-3 N m at 401 samples over 4 s (peak torques ~70 N m),
    shrinking as h^2; the same holds for the powers and the energies."""
    differences = []
    for n in (401, 801):
        t, q, dq, ddq = tj.demo_trajectory(robot, n=n, duration=4.0)
        exact = tj.inverse_dynamics_along(robot, t, q, dq, ddq)
        fd = tj.inverse_dynamics_along(robot, t, q)
        assert fd["differentiated"] == ("dq", "ddq")
        h = t[1] - t[0]
        _, _, _, d3, d4 = _sinusoids(t)
        assert (np.abs(fd["dq"] - dq) <= h ** 2 / 3 * d3 * 1.01).all()
        assert (np.abs(fd["ddq"] - ddq) <= h ** 2 * d4).all()
        differences.append([np.abs(fd[k] - exact[k]).max() for k in ("tau", "P_total", "E_total", "E_consumed")])
        # velocities given, accelerations differentiated once (numpy.gradient): also second order
        half = tj.inverse_dynamics_along(robot, t, q, dq)
        assert half["differentiated"] == ("ddq",)
        assert np.abs(half["tau"] - exact["tau"]).max() < differences[-1][0]
    coarse, fine = np.array(differences)
    assert coarse[0] < 5e-3 and coarse[1] < 5e-3 and coarse[2] < 1e-3 and coarse[3] < 1e-2
    assert (3.5 < coarse / fine).all() and (coarse / fine < 4.6).all()


# --- power balance --------------------------------------------------------------------------

def _robot_energy(dyn, q, dq):
    p, dp, _, status = dyn.platform_motion(q[:, :3], dq[:, :3], np.zeros_like(q[:, :3]))
    assert (status == 0).all()
    parallel = first(dyn.parallel_energy(q[:, :3], dq[:, :3]))
    serial = first(dyn.serial_energy(q[:, 3:], dq[:, 3:], p, dp))
    return parallel.sum(axis=1) + serial.sum(axis=1)


def test_power_balance_through_the_command(files, dyn, demo):
    """E_total (the CLI's trapezoidal integral of the actuator power) equals the change of the
    kinetic + potential energy of the parallel robot and the arm, to the trapezoidal error
    bound T h^2/12 max|P''| (measured: 2e-4 J for a 5 J swing at 401 samples)."""
    folder, paths = files
    out = folder / "balance.csv"
    result = hybrid8("id", str(paths["rates"]), "-o", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    _, table = read_table(out)
    t, q, dq, _ = demo
    energy = _robot_energy(dyn, q, dq)
    residual = np.abs(table[:, 18] - (energy - energy[0])).max()
    h = t[1] - t[0]
    p2 = np.gradient(np.gradient(table[:, 17], t), t)
    bound = (t[-1] - t[0]) * h ** 2 / 12 * np.abs(p2).max()
    assert np.ptp(energy) > 1.0                            # the test is not vacuous
    assert residual < bound, (residual, bound)
    assert residual < 1e-3


def test_power_balance_converges(robot, dyn):
    residuals = []
    for n in (201, 401):
        t, q, dq, ddq = tj.demo_trajectory(robot, n=n)
        result = tj.inverse_dynamics_along(robot, t, q, dq, ddq)
        energy = _robot_energy(dyn, q, dq)
        residuals.append(np.abs(result["E_total"] - (energy - energy[0])).max())
    assert 3.5 < residuals[0] / residuals[1] < 4.5


# --- bad input ------------------------------------------------------------------------------

HEADER = "t,phi1,phi2,phi3,theta1,theta2,theta3,theta4,theta5"
ROW = "1.2,1.4,1.1,0.7,0.8,2.7,1.0,0.6"          # phi ~ (69, 80, 63) deg, assembles


def rows(n, start=0.0):
    return [f"{start + 0.01 * k!r},{ROW}" for k in range(n)]


BAD = {
    "missing columns": ("t,phi1,phi2,theta1\n0,1,2,3\n", "line 1", "missing column(s) phi3, theta2"),
    "missing after comments": ("# a comment\n\nt,phi1,phi2,phi3,theta1\n0,1,1,1,1\n", "line 3", "theta5"),
    "non-numeric": ("\n".join(["# c", HEADER, *rows(3), "0.03,1.2,1.4,1.1,0.7,0.8,abc,1.0,0.6"]) + "\n",
                    "line 6, column theta3", "'abc' is not a number"),
    "non-finite": ("\n".join([HEADER, *rows(6), "0.06,1.2,nan,1.1,0.7,0.8,2.7,1.0,0.6"]) + "\n",
                   "line 8, column phi2", "not a finite number"),
    "time not increasing": ("\n".join([HEADER, *rows(4), f"0.02,{ROW}", *rows(2, 1.0)]) + "\n",
                            "line 6, column t", "not greater than t = 0.03 s on line 5"),
    "time repeated": ("\n".join([HEADER, *rows(5), f"0.04,{ROW}"]) + "\n", "line 7", "increase strictly"),
    "too few rows": ("\n".join([HEADER, *rows(4)]) + "\n", "line 5", "at least 5"),
    "field count": ("\n".join([HEADER, *rows(5), "0.05,1.2,1.4"]) + "\n", "line 7", "3 field(s)"),
    "partial velocity set": (HEADER + ",dphi1,dphi2\n" + "\n".join(r + ",0,0" for r in rows(6)) + "\n",
                             "line 1", "dphi3, dtheta1"),
    "partial acceleration set": (HEADER + ",ddtheta5\n" + "\n".join(r + ",0" for r in rows(6)) + "\n",
                                 "line 1", "incomplete set of acceleration columns"),
    "duplicate column": (HEADER + ",phi2\n" + "\n".join(r + ",0" for r in rows(6)) + "\n",
                         "line 1", "'phi2' appears twice"),
    "no data rows": (HEADER + "\n# nothing\n", "line 1", "no data rows"),
    "empty file": ("# only a comment\n", "", "no header row"),
    "cannot assemble": ("\n".join([HEADER, *rows(8), "0.08,0.0,0.0,0.0,0.7,0.8,2.7,1.0,0.6", *rows(3, 1.0)]) + "\n",
                        "line 10", "the parallel robot cannot assemble at phi = (0, 0, 0) deg"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_csv_exit_2_names_the_line(case, tmp_path, capsys):
    text, where, what = BAD[case]
    path = tmp_path / "bad.csv"
    path.write_text(text)
    out = tmp_path / "out.csv"
    code, stdout, err = run_in_process(capsys, path, "-o", out)
    assert code == 2, err
    message = err.strip().splitlines()[-1]
    assert message.startswith("id: ") and str(path) in message
    assert where in message and what in message, message
    assert "Traceback" not in err and not out.exists()


def test_bad_csv_subprocess_no_traceback(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(BAD["non-numeric"][0])
    result = hybrid8("id", str(path))
    assert result.returncode == 2 and result.stdout == ""
    assert "line 6, column theta3: 'abc' is not a number" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    missing = hybrid8("id", str(tmp_path / "nowhere.csv"))
    assert missing.returncode == 2 and "cannot read" in missing.stderr and "Traceback" not in missing.stderr


def test_comments_blank_lines_and_extra_columns(tmp_path, capsys, robot, dyn):
    lines = ["# hybrid8 trajectory", "", HEADER + ",label,force", *[r + ",x,1" for r in rows(3)],
             "   # indented comment", "", *[r + ",y,2" for r in rows(3, 0.03)]]
    path = tmp_path / "notes.csv"
    path.write_text("\n".join(lines) + "\n")
    trajectory = tj.read_csv(path)
    assert trajectory.lines.tolist() == [4, 5, 6, 9, 10, 11] and trajectory.ignored == ["label", "force"]
    code, out, err = run_in_process(capsys, path)
    assert code == 0, err
    assert "ignoring column(s) label, force" in err
    table = np.array([r.split(",") for r in out.splitlines()[2:]], dtype=float)
    assert table.shape == (6, 20)
    # a constant pose: zero rates, so the torques are the static ones
    q = np.array([float(v) for v in ROW.split(",")])
    tau, _ = dyn.inverse_dynamics(q, np.zeros(8), np.zeros(8))
    np.testing.assert_allclose(table[:, 1:9], np.broadcast_to(tau, (6, 8)), atol=1e-9)
    assert np.abs(table[:, 9:]).max() < 1e-9


def test_degrees_warning(tmp_path, capsys):
    t, q, _, _ = tj.demo_trajectory(None, n=50)
    path = tmp_path / "degrees.csv"
    tj.write_csv(path, t, np.degrees(q))
    code, _, err = run_in_process(capsys, path, "-o", tmp_path / "o.csv")
    assert "outside the joint limits" in err and "are these degrees?" in err


# --- plot and progress ----------------------------------------------------------------------

def test_plot_writes_png(files, capsys):
    folder, paths = files
    png = folder / "fig.png"
    code, _, err = run_in_process(capsys, paths["rates"], "-o", folder / "p.csv", "--plot", png, "--quiet")
    assert code == 0, err
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert width >= 800 and height >= 800 and len(data) > 20_000


def test_progress_bar_on_long_trajectory(tmp_path, robot):
    t, q, _, _ = tj.demo_trajectory(robot, n=20000, duration=40.0)
    path = tmp_path / "long.csv"
    tj.write_csv(path, t, q)
    shown = hybrid8("id", str(path), "-o", str(tmp_path / "long_out.csv"), raw=True)
    assert shown.returncode == 0, shown.stderr
    assert "\r[" in shown.stderr and "] 100%" in shown.stderr and "#" * 30 in shown.stderr
    assert "20000 rows" in shown.stderr
    quiet = hybrid8("id", str(path), "-o", str(tmp_path / "long_out.csv"), "--quiet", raw=True)
    assert quiet.returncode == 0 and "\r[" not in quiet.stderr and "%" not in quiet.stderr
    header, table = read_table(tmp_path / "long_out.csv")
    assert table.shape == (20000, 20)


# --- the example file, standard input, the library's errors ----------------------------------

def test_example_file_is_the_demo_and_runs(robot, capsys, tmp_path):
    """validate/data/demo_trajectory.csv (quoted in the README) is demo_trajectory(n=81)."""
    path = ROOT / "validate" / "data" / "demo_trajectory.csv"
    trajectory = tj.read_csv(path)
    t, q, _, _ = tj.demo_trajectory(robot, n=81, duration=4.0)
    assert np.array_equal(trajectory.t, t) and np.array_equal(trajectory.q, q)
    assert trajectory.dq is None and trajectory.lines[0] == 5
    code, _, err = run_in_process(capsys, path, "-o", tmp_path / "example.csv")
    assert code == 0 and "81 rows" in err


def test_standard_input(monkeypatch, capsys):
    import io
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join([HEADER, *rows(5)]) + "\n"))
    code, out, _ = run_in_process(capsys, "-", "--quiet")
    assert code == 0 and len(out.splitlines()) == 7
    monkeypatch.setattr(sys, "stdin", io.StringIO("\n".join([HEADER, *rows(2)]) + "\n"))
    code, _, err = run_in_process(capsys, "-")
    assert code == 2 and "<stdin>, line 3" in err


def test_library_errors_name_the_sample(robot, demo):
    t, q, dq, ddq = demo
    bad = q.copy()
    bad[7, :3] = 0.0                                   # phi = 0: the legs cannot reach
    with pytest.raises(tj.TrajectoryError, match=r"^sample 7: the parallel robot cannot assemble"):
        tj.inverse_dynamics_along(robot, t, bad, dq, ddq)
    with pytest.raises(tj.TrajectoryError, match=r"sample 3: t = .* not greater"):
        tj.inverse_dynamics_along(robot, np.r_[t[:3], t[2], t[4:]], q, dq, ddq)
    with pytest.raises(tj.TrajectoryError, match=r"shape \(401, 8\)"):
        tj.inverse_dynamics_along(robot, t, q[:, :5])
    with pytest.raises(tj.TrajectoryError, match="at least 5"):
        tj.inverse_dynamics_along(robot, t[:4], q[:4])


# --- branch tracking, singularities, jumps (issue 8 item 2) --------------------------------

#: an actuator sweep along which the FK label "+1 = larger Z_p" swaps (at row 54 of 401): the
#: untracked platform moves 1.68 m between two samples there
SWAP_FROM_DEG, SWAP_TO_DEG = (138.9, 116.84, 96.24), (110.76, 112.23, -6.71)
ARM_DEG = (45.0, 50.0, 160.0, 60.0, 35.0)


def sweep(phi_a, phi_b, n=401, duration=4.0):
    s = np.linspace(0.0, 1.0, n)[:, None]
    phi = np.radians(phi_a) + s * (np.radians(phi_b) - np.radians(phi_a))
    return np.linspace(0.0, duration, n), np.hstack([phi, np.tile(np.radians(ARM_DEG), (n, 1))])


def nearest_branch(kin, phi, mode0):
    """The tracked label by the other rule the issue names: at each row the FK solution nearest
    to the previous row's platform position (an independent formulation of continuity)."""
    plus, s1 = kin.parallel_fk(phi, 1)
    minus, s2 = kin.parallel_fk(phi, -1)
    assert (s1 == 0).all() and (s2 == 0).all()
    labels, p = [mode0], (plus if mode0 == 1 else minus)[0]
    for k in range(1, len(phi)):
        pick = 1 if np.linalg.norm(plus[k] - p) <= np.linalg.norm(minus[k] - p) else -1
        labels.append(pick)
        p = plus[k] if pick == 1 else minus[k]
    return np.array(labels), np.where(np.array(labels)[:, None] == 1, plus, minus)


def test_branch_tracked_through_the_label_swap(robot, kin):
    t, q = sweep(SWAP_FROM_DEG, SWAP_TO_DEG)
    plus, _ = kin.parallel_fk(q[:, :3], 1)
    assert np.linalg.norm(np.diff(plus, axis=0), axis=1).max() > 1.0      # the untracked label jumps
    result = tj.inverse_dynamics_along(robot, t, q)
    labels, platform = nearest_branch(kin, q[:, :3], robot.parallel.mode)
    assert np.array_equal(result["mode"], labels)
    assert set(labels.tolist()) == {1, -1}                                  # the label did swap
    assert np.linalg.norm(np.diff(platform, axis=0), axis=1).max() < 0.05   # 401 samples, ~1 m path
    # at every row the torques are those of the dynamics of the tracked label
    flipped = numpy_module(tj._flipped(robot), "dynamics")
    own = numpy_module(robot, "dynamics")
    for label, dyn in ((1, own), (-1, flipped)):
        rows = result["mode"] == label
        solve = tj._solver(dyn)
        tau, status = solve(result["q"][rows], result["dq"][rows], result["ddq"][rows])
        assert (status == 0).all()
        assert np.array_equal(tau, result["tau"][rows])
    # continuity of the torques: the largest step between samples shrinks with the step (no jump)
    steps = []
    for n in (401, 1601):
        t, q = sweep(SWAP_FROM_DEG, SWAP_TO_DEG, n=n)
        steps.append(np.abs(np.diff(tj.inverse_dynamics_along(robot, t, q)["tau"], axis=0)).max())
    assert steps[1] < steps[0] / 3.0


def test_mode_option_starts_on_the_other_branch(robot, kin, tmp_path, capsys):
    t, q, dq, ddq = tj.demo_trajectory(robot, n=81)
    result = tj.inverse_dynamics_along(robot, t, q, dq, ddq, mode=-1)
    assert (result["mode"] == -1).all()
    tau, status = tj._solver(numpy_module(tj._flipped(robot), "dynamics"))(q, dq, ddq)
    assert (status == 0).all() and np.array_equal(tau, result["tau"])
    path = tmp_path / "demo.csv"
    tj.write_csv(path, t, q, dq, ddq)
    code, out, err = run_in_process(capsys, path, "--mode", "-1", "--quiet")
    assert code == 0, err
    assert np.array_equal(np.array([r.split(",") for r in out.splitlines()[2:]], dtype=float)[:, 1:9], tau)


def _fold(kin, phi0, direction):
    """The direct singularity (the two assembly modes meet, the workspace boundary) on the ray
    phi0 + s direction, by bisection between reachable and unreachable."""
    lo, hi = 0.0, 1.0
    assert kin.parallel_fk(phi0 + hi * direction, 1)[1] != 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if kin.parallel_fk(phi0 + mid * direction, 1)[1] == 0 else (lo, mid)
    return phi0 + lo * direction


def test_through_a_direct_singularity_is_refused(robot, kin):
    phi0 = np.radians([70.0, 85.0, 65.0])
    direction = np.radians([-91.0, -67.6, -39.3])
    fold = _fold(kin, phi0, direction)
    _, m, st = kin.parallel_jacobian(fold, 1)
    assert st != 0 or abs(m[0]) < 1e-3                       # it is a direct singularity
    arm = np.tile(np.radians(ARM_DEG), (1, 1))
    for n in (200, 201):                                       # straddling it, and a sample on it
        s = np.linspace(-1.0, 1.0, n)[:, None]
        phi = fold + (phi0 - fold) * np.abs(s)                 # to the singularity and back
        q = np.hstack([phi, np.repeat(arm, n, axis=0)])
        t = np.linspace(0.0, 2.0, n)
        with pytest.raises(tj.TrajectoryError, match=r"^sample (99|100|101): .*direct singularity"):
            tj.inverse_dynamics_along(robot, t, q)
    # leaving the workspace through it: refused at the first row outside
    s = np.linspace(0.0, 1.2, 121)[:, None]
    q = np.hstack([phi0 + s * (fold - phi0), np.repeat(arm, 121, axis=0)])
    with pytest.raises(tj.TrajectoryError, match=r"direct singularity|leaves the workspace"):
        tj.inverse_dynamics_along(robot, np.linspace(0.0, 1.2, 121), q)
    # a smooth near miss, resolved by the sampling, is computed
    s = np.linspace(-1.0, 1.0, 400)[:, None]
    phi = fold + (phi0 - fold) * np.sqrt(s ** 2 + 0.3 ** 2)
    q = np.hstack([phi, np.repeat(arm, 400, axis=0)])
    result = tj.inverse_dynamics_along(robot, np.linspace(0.0, 2.0, 400), q)
    assert np.isfinite(result["tau"]).all() and len(set(result["mode"].tolist())) == 1


def test_joint_jumps_are_refused_with_both_lines(robot, tmp_path, capsys):
    t, q, _, _ = tj.demo_trajectory(robot, n=81)
    wrapped = q.copy()
    wrapped[40:, 6] -= 2 * np.pi                                # theta4 wrapped at row 40
    path = tmp_path / "wrapped.csv"
    tj.write_csv(path, t, wrapped)
    out = tmp_path / "out.csv"
    code, stdout, err = run_in_process(capsys, path, "-o", out)
    assert code == 2 and stdout == "" and not out.exists()
    message = err.strip().splitlines()[-1]
    assert "line 42: theta4 jumps by -3" in message and "from line 41" in message
    assert "unwrap" in message and "Traceback" not in err
    spike = q.copy()
    spike[30, 0] += 0.2                                          # a single bad sample of phi1
    with pytest.raises(tj.TrajectoryError, match=r"^sample 30: phi1 jumps by 11.1394 deg from sample 29 and by -11.8051 deg to sample 31"):
        tj.inverse_dynamics_along(robot, t, spike)


@pytest.mark.parametrize("chunk", [1, 5, 64, 10_000])
def test_blocks_do_not_change_the_result(robot, chunk):
    """Streaming in blocks (overlapping by the stencils' reach, integrals and the branch carried)
    gives bit-identical results, also through the label swap."""
    t, q = sweep(SWAP_FROM_DEG, SWAP_TO_DEG, n=301)
    whole = tj.inverse_dynamics_along(robot, t, q, chunk=10 ** 6)
    part = tj.inverse_dynamics_along(robot, t, q, chunk=chunk)
    for key in ("dq", "ddq", "tau", "power", "E_total", "E_consumed", "E_consumed_joint", "mode"):
        assert np.array_equal(whole[key], part[key]), key


# --- outputs complete or absent (issue 8 item 3) ---------------------------------------------

def test_failures_leave_no_file_and_keep_the_old_one(files, tmp_path, capsys, monkeypatch):
    folder, paths = files
    out = tmp_path / "keep.csv"
    out.write_text("old\n")
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([HEADER, *rows(20), "0.2,1.2,1.4,1.1,0.7,0.8,x,1.0,0.6"]) + "\n")
    code, _, err = run_in_process(capsys, bad, "-o", out)
    assert code == 2 and out.read_text() == "old\n"
    # a failing --plot (its folder does not exist): -o not written either
    code, _, err = run_in_process(capsys, paths["rates"], "-o", out, "--plot", tmp_path / "no" / "f.png")
    assert code == 2 and "f.png" in err and out.read_text() == "old\n"
    # empty paths, a directory, the same file twice
    for args, message in ((["-o", ""], "-o: the path is empty"), (["--plot", ""], "--plot: the path is empty"),
                          (["-o", tmp_path], "is a directory"),
                          (["-o", out, "--plot", out], "name the same file")):
        code, _, err = run_in_process(capsys, paths["rates"], *args)
        assert code == 2 and message in err, err
    # an interrupt in the middle: nothing written, no temporary left
    calls = {"n": 0}
    real = tj._Engine.feed

    def interrupted(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(tj._Engine, "feed", interrupted)
    monkeypatch.setattr("hybrid8.app.trajectory_csv.CHUNK_ROWS", 50)    # the reader's blocks
    code, stdout, err = run_in_process(capsys, paths["rates"], "-o", out)
    assert code == 130 and stdout == "" and out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "keep.csv"]


def test_stdout_written_once_after_success(files, capsys):
    folder, paths = files
    bad = folder / "late_error.csv"
    t, q, dq, ddq = tj.demo_trajectory(None, n=30000, duration=300.0)
    q[-1, :3] = 0.0                                              # the last row cannot assemble
    tj.write_csv(bad, t, q, dq, ddq)
    code, out, err = run_in_process(capsys, bad, "--quiet")
    assert code == 2 and out == "" and "line 30001" in err

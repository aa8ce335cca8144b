"""``hybrid8 energy`` on the shipped scenario, every number recomputed from the ``--save``
output by an independent path: the platform from the actuator angles by Newton on loop
closures written in the test (``Legs``), the arm's torques by Pinocchio's RNEA on the moving
platform (``reference_pinocchio``, built from the saved robot file), the parallel torques by
the Newton-Euler model of the lumped bodies (``Legs.newton_euler``) loaded by the arm's force
on the platform as Pinocchio gives it, and the consumed energy integrated here (trapezoid of
sum_i max(P_i, 0)). Also: the comparator is the hybrid scaled by the stated rule (checked key
by key), the serial platform never moves, ``hybrid8 id`` accepts the saved files, and the
trajectories are continuous at the step boundaries.
"""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.app.trajectory import read_csv
from hybrid8.robot import load_robot

DATA = Path(__file__).parent / "data"
SCENARIO = DATA / "welding_process.toml"


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("energy")
    import subprocess
    import sys
    done = subprocess.run([sys.executable, "-m", "hybrid8", "energy", str(SCENARIO), "--json",
                           "--save", str(folder), "--plot",
                           str(folder.parent / f"{folder.name}.png")], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return folder, json.loads(done.stdout)


def consumed_independently(robot_file: Path, csv: Path, platform_guess, robot_dict=None):
    """Consumed energy (J) of one saved step without hybrid8's dynamics, and the joint powers
    (n, 8) W and times (n,). ``robot_dict`` replaces the file's contents for Pinocchio."""
    import reference_pinocchio
    from test_parallel_dynamics import Legs
    robot = load_robot(robot_file)
    ref = reference_pinocchio.build(robot_dict or tomllib.loads(robot_file.read_text()))
    legs = Legs(robot)
    tr = read_csv(csv)
    n = len(tr.t)
    tau = np.empty((n, 8))
    guess = np.asarray(platform_guess, dtype=float)
    for k in range(n):
        phi, dphi, ddphi = tr.q[k, :3], tr.dq[k, :3], tr.ddq[k, :3]
        p = legs.polish(phi, guess, iterations=8)
        assert np.abs(legs.closure(phi, p)).max() < 1e-12
        guess = p
        dp, ddp = legs.motion(phi, dphi, ddphi, p)
        tau_arm, f_base = ref.rnea(p, dp, ddp, tr.q[k, 3:], tr.dq[k, 3:], tr.ddq[k, 3:])
        # f_base: the force the arm exerts on the platform (Pinocchio's prismatic efforts, sign
        # flipped); it loads the parallel robot's platform
        Q, _ = legs.newton_euler(phi, dphi, ddphi, f_base[:3], p)
        tau[k] = np.concatenate([Q, tau_arm])
    power = tau * tr.dq
    positive = np.maximum(power, 0.0)
    return float(np.sum(0.5 * (positive[1:] + positive[:-1]) * np.diff(tr.t)[:, None])), power, tr.t


def trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def test_table_and_json(saved):
    folder, data = saved
    assert len(data["steps"]) == 12
    assert [s["name"] for s in data["steps"]][:6] == ["1-2", "2-3", "3-4", "4-5", "5-6", "6-7"]
    assert data["steps"][-1]["name"] == "12-1"
    total_h = sum(s["hybrid_J"] for s in data["steps"])
    total_s = sum(s["serial_J"] for s in data["steps"])
    assert np.isclose(data["total"]["hybrid_J"], total_h) and np.isclose(data["total"]["serial_J"], total_s)
    assert np.isclose(data["saving"], 100 * (1 - total_h / total_s))
    assert (folder.parent / f"{folder.name}.png").stat().st_size > 1000
    # the README's verdict on this process: the hybrid uses more, a saving only with regeneration
    assert data["saving"] < 0
    regen = next(r for r in data["sensitivity"] if r["assumption"].startswith("regenerative"))
    assert regen["saving"] > 0


def test_comparator_is_the_stated_scaling():
    hybrid, serial = load_robot(), load_robot(DATA / "serial_comparator.toml")
    sc = tomllib.loads(SCENARIO.read_text())["comparator"]
    s, k = sc["length_scale"], sc["mass_exponent"]
    assert np.isclose(serial.serial.L1, s * hybrid.serial.L1) and np.isclose(serial.serial.L2, s * hybrid.serial.L2)
    assert serial.serial.L3 == hybrid.serial.L3 and serial.serial.L0 == hybrid.serial.L0
    for i, (a, b) in enumerate(zip(hybrid.serial.links, serial.serial.links)):
        f = (s ** k, s, s ** (k + 2)) if i < 4 else (1.0, 1.0, 1.0)
        assert np.isclose(b.mass, f[0] * a.mass)
        assert np.allclose(b.com, f[1] * np.array(a.com))
        assert np.allclose(b.inertia, f[2] * np.array(a.inertia))
        assert b.limits == a.limits
    assert serial.parallel == hybrid.parallel


@pytest.mark.parametrize("kind", ["serial", "hybrid"])
def test_energies_recomputed_from_saved_files(saved, kind):
    folder, data = saved
    robot_file = folder / kind / "robot.toml"
    steps = sorted((folder / kind).glob("step_*.csv"))
    assert len(steps) == 12
    platforms = data["hybrid_platforms"] if kind == "hybrid" else [data["serial_platform"]] * 2
    worst = 0.0
    regen = 0.0
    previous = None
    for i, csv in enumerate(steps):
        tr = read_csv(csv)
        if previous is not None:
            assert np.abs(tr.q[0] - previous).max() < 1e-9, f"{csv.name} starts where the last ended"
        previous = tr.q[-1]
        if kind == "serial":
            assert np.abs(tr.dq[:, :3]).max() == 0.0, "the serial robot's platform never moves"
        guess = platforms[0] if i <= 5 else platforms[1]     # steps 1-6 start in area A
        energy, power, t = consumed_independently(robot_file, csv, guess)
        regen += trapezoid(np.maximum(power.sum(axis=1), 0.0), t)
        expected = data["steps"][i][f"{kind}_J"]
        worst = max(worst, abs(energy - expected) / max(1.0, abs(expected)))
    assert worst < 1e-9, worst
    # the sensitivity row with regenerative braking (shared bus: max of the summed power)
    row = next(r for r in data["sensitivity"] if r["assumption"].startswith("regenerative"))
    assert abs(row[f"{kind}_J"] - regen) < 1e-9 * max(1.0, regen), (row, regen)


@pytest.mark.parametrize("k", [1.0, 3.0])
def test_mass_rule_rows_recomputed(saved, k):
    """The comparator with masses x s^k instead of s^k0: Pinocchio on a robot dict scaled in
    the test (links 1-4: mass and inertia x s^(k - k0), the com already scaled by s)."""
    folder, data = saved
    sc = tomllib.loads(SCENARIO.read_text())["comparator"]
    s, k0 = sc["length_scale"], sc["mass_exponent"]
    robot_file = folder / "serial" / "robot.toml"
    robot_dict = tomllib.loads(robot_file.read_text())
    for link in robot_dict["serial"]["link"][:4]:
        link["mass"] *= s ** (k - k0)
        link["inertia"] = [v * s ** (k - k0) for v in link["inertia"]]
    total = sum(consumed_independently(robot_file, csv, data["serial_platform"], robot_dict)[0]
                for csv in sorted((folder / "serial").glob("step_*.csv")))
    row = next(r for r in data["sensitivity"] if r["assumption"].startswith(f"comparator masses x s^{k:g}"))
    assert abs(row["serial_J"] - total) < 1e-9 * total, (row, total)
    assert row["hybrid_J"] == data["total"]["hybrid_J"]


def test_saved_files_are_hybrid8_id_input(saved, capsys):
    folder, _ = saved
    code = cli.main(["id", str(folder / "hybrid" / "step_06.csv"), "-o",
                     str(folder / "t.csv"), "--quiet", "--robot", str(folder / "hybrid" / "robot.toml")])
    assert code == 0, capsys.readouterr().err


def test_saved_files_record_their_robot(saved, capsys):
    """Each saved step names its robot; ``id`` refuses the serial robot's steps without the
    serial robot file, in one line naming both robots, and accepts them with it."""
    folder, data = saved
    serial = load_robot(folder / "serial" / "robot.toml")
    step = folder / "serial" / "step_01.csv"
    assert step.read_text().splitlines()[0] == (
        f"# hybrid8-robot: name=serial_comparator file=serial_comparator.toml sha256={serial.sha256}")
    assert data["robots"]["serial"]["sha256"] == serial.sha256
    assert data["robots"]["hybrid"]["sha256"] == load_robot().sha256
    out = folder.parent / f"{folder.name}-t.csv"
    code = cli.main(["id", str(step), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists() and len(err.splitlines()) == 1
    assert "'serial_comparator'" in err and "'paper'" in err and "--robot" in err
    code = cli.main(["id", str(step), "-o", str(out), "--quiet", "--robot",
                     str(folder / "serial" / "robot.toml")])
    assert code == 0, capsys.readouterr().err
    assert (folder / ".hybrid8-save").is_file()


def test_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.read_text().replace("weld_speed = 0.02", "weld_speed = -1"))
    code = cli.main(["energy", str(bad)])
    err = capsys.readouterr().err
    assert code == 2 and "weld_speed" in err and len(err.strip().splitlines()) == 1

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


PAPER_STEPS = ["1-2", "2-3", "3-4", "4-5", "5-6", "6-7", "7-8", "8-9", "9-10", "10-11", "11-12"]


def torques_independently(robot_file: Path, csv: Path, platform_guess, robot_dict=None,
                          payloads=()):
    """Joint torques (n, 8) N m of one saved step without hybrid8's dynamics, the trajectory,
    and the torques with each platform payload of ``payloads`` (kg) added to m_p (a list of
    (n, 8)). ``robot_dict`` replaces the file's contents for Pinocchio."""
    import reference_pinocchio
    from test_parallel_dynamics import Legs
    robot = load_robot(robot_file)
    ref = reference_pinocchio.build(robot_dict or tomllib.loads(robot_file.read_text()))
    legs = Legs(robot)
    loaded = []
    for m in payloads:
        extra = Legs(robot)
        extra.m_p = legs.m_p + m
        loaded.append(extra)
    tr = read_csv(csv)
    n = len(tr.t)
    tau = np.empty((n, 8))
    tau_loaded = [np.empty((n, 8)) for _ in payloads]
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
        for extra, out in zip(loaded, tau_loaded):
            out[k] = np.concatenate([extra.newton_euler(phi, dphi, ddphi, f_base[:3], p)[0], tau_arm])
    return tau, tr, tau_loaded


def consumed_independently(robot_file: Path, csv: Path, platform_guess, robot_dict=None):
    """Consumed energy (J) of one saved step without hybrid8's dynamics, and the joint powers
    (n, 8) W and times (n,)."""
    tau, tr, _ = torques_independently(robot_file, csv, platform_guess, robot_dict)
    power = tau * tr.dq
    positive = np.maximum(power, 0.0)
    return float(np.sum(0.5 * (positive[1:] + positive[:-1]) * np.diff(tr.t)[:, None])), power, tr.t


def trapezoid(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def motor_power(tau, dq, drive, off):
    """The issue's electrical power per joint, written here: omega_m = G omega, tau_m = tau/G +
    b omega_m + c sign(omega_m), P = tau_m omega_m + R (tau_m / k_t)^2; 0 on ``off`` axes."""
    out = np.zeros_like(tau)
    for j in range(8):
        if off[j]:
            continue
        G, kt, R = drive["gear_ratio"][j], drive["torque_constant"][j], drive["resistance"][j]
        b, c = drive["viscous_friction"][j], drive["coulomb_friction"][j]
        w = G * dq[:, j]
        tm = tau[:, j] / G + b * w + c * np.sign(w)
        out[:, j] = tm * w + R * (tm / kt) ** 2
    return out


def electrical_energies(tau, tr, drive, kind, brake):
    """(no regeneration, shared bus) J of one step: the brake holds an axis still over the
    whole step; the serial comparator's phi are its bolted base (no drive)."""
    still = np.all(np.abs(tr.dq) <= 1e-12, axis=0)
    off = (still & brake) | (np.arange(8) < 3 if kind == "serial" else np.zeros(8, bool))
    P = motor_power(tau, tr.dq, drive, off)
    eta = drive["regeneration_efficiency"]
    drawn = np.where(P > 0, P, 0.0).sum(axis=1)
    back = np.where(P < 0, -P, 0.0).sum(axis=1)
    return (trapezoid(drawn, tr.t), trapezoid(np.maximum(drawn - eta * back, 0.0), tr.t), off, still)


@pytest.fixture(scope="module")
def recomputed(saved):
    """kind -> list per step of (torques, trajectory, torques with the payloads) (computed once)."""
    folder, data = saved
    loads = [r for r in data["sensitivity"] if r["assumption"].startswith("wire feeder")]
    payloads = [float(r["assumption"].split()[2]) for r in loads]
    assert payloads == [10.0, 20.0]
    out = {}
    for kind in ("hybrid", "serial"):
        platforms = data["hybrid_platforms"] if kind == "hybrid" else [data["serial_platform"]] * 2
        out[kind] = [torques_independently(folder / kind / "robot.toml", csv,
                                           platforms[0] if i <= 5 else platforms[1],
                                           payloads=payloads if kind == "hybrid" else ())
                     for i, csv in enumerate(sorted((folder / kind).glob("step_*.csv")))]
    return out, payloads


def test_table_and_json(saved):
    folder, data = saved
    assert [s["name"] for s in data["steps"]] == PAPER_STEPS
    assert [s["kind"] for s in data["steps"]].count("transfer") == 1 and data["steps"][5]["kind"] == "transfer"
    assert "like with like" in data["like_with_like"] and "NOT" not in data["like_with_like"]
    for key in ("hybrid_J", "serial_J", "hybrid_electrical_J", "serial_electrical_J", "hybrid_bus_J",
                "serial_bus_J"):
        assert np.isclose(data["total"][key], sum(s[key] for s in data["steps"])), key
    assert np.isclose(data["saving"], 100 * (1 - data["total"]["hybrid_J"] / data["total"]["serial_J"]))
    assert np.isclose(data["saving_electrical"], 100 * (1 - data["total"]["hybrid_electrical_J"]
                                                         / data["total"]["serial_electrical_J"]))
    assert (folder.parent / f"{folder.name}.png").stat().st_size > 1000
    # the README's verdict on the paper's 11 steps: a mechanical saving, not the paper's 46 %
    assert 0 < data["saving"] < 45.8
    assert data["drives"]["formula"]["power"].startswith("P_e = tau_m*omega_m + R*(tau_m/k_t)^2")
    # the README states the verdict word for word (the notebook prints the same function)
    from hybrid8.app.energy import energy_verdict
    readme = " ".join((Path(__file__).parents[1] / "README.md").read_text().split())
    assert " ".join(energy_verdict(data).split()) in readme
    # parking: the chosen combination is the least drive energy of those tried
    for kind in ("hybrid", "serial"):
        tried = data["parking"][kind]
        assert len(tried) >= 2
        assert np.isclose(min(t["drive_J"] for t in tried), data["total"][f"{kind}_electrical_J"], rtol=1e-12)
    chosen = min(data["parking"]["hybrid"], key=lambda t: t["drive_J"])
    assert np.allclose(chosen["platforms"], data["hybrid_platforms"])
    # the comparator's plan runs within 5 deg of a joint limit: flagged
    c = data["comparator"]
    assert c["near_limits"] == (c["min_joint_limit_margin_deg"] < c["limit_margin_deg"] == 5.0)


@pytest.mark.parametrize("kind", ["serial", "hybrid"])
def test_energies_recomputed_from_saved_files(saved, recomputed, kind):
    """Mechanical, electrical (no regeneration, shared bus, brakes off) per step, from the
    saved trajectories, Pinocchio's torques and the drive formula written in this test."""
    folder, data = saved
    drives = json.loads((folder / "drives.json").read_text())
    drive = drives[kind]
    assert drives["driven"][kind] == [kind == "hybrid"] * 3 + [True] * 5
    steps = sorted((folder / kind).glob("step_*.csv"))
    assert len(steps) == 11
    worst = {"mech": 0.0, "elec": 0.0, "bus": 0.0}
    regen = bus = no_brakes = 0.0
    previous = None
    for i, (tau, tr, _) in enumerate(recomputed[0][kind]):
        if previous is not None:
            assert np.abs(tr.q[0] - previous).max() < 1e-9, f"step {i + 1} starts where the last ended"
        previous = tr.q[-1]
        if kind == "serial":
            assert np.abs(tr.dq[:, :3]).max() == 0.0, "the serial robot's platform never moves"
        power = tau * tr.dq
        mech = trapezoid(np.maximum(power, 0.0).sum(axis=1), tr.t)
        regen += trapezoid(np.maximum(power.sum(axis=1), 0.0), tr.t)
        elec, on_bus, off, still = electrical_energies(tau, tr, drive, kind, drive["brake"])
        assert drives["steps"][i][f"{kind}_braked"] == [a for a, s in zip(drives["axes"], still) if s]
        bus += on_bus
        no_brakes += electrical_energies(tau, tr, drive, kind, False)[0]
        row = data["steps"][i]
        for key, got, want in (("mech", mech, row[f"{kind}_J"]),
                               ("elec", elec, row[f"{kind}_electrical_J"]),
                               ("bus", on_bus, row[f"{kind}_bus_J"])):
            worst[key] = max(worst[key], abs(got - want) / max(1.0, abs(want)))
    assert max(worst.values()) < 1e-9, worst
    rows = {r["assumption"].split(" (")[0]: r for r in data["sensitivity"]}
    row = rows["regenerative braking on"]
    assert abs(row[f"{kind}_J"] - regen) < 1e-9 * max(1.0, regen), (row, regen)
    assert abs(row[f"{kind}_electrical_J"] - bus) < 1e-9 * max(1.0, bus), (row, bus)
    row = rows["holding brakes off"]
    assert abs(row[f"{kind}_electrical_J"] - no_brakes) < 1e-9 * no_brakes, (row, no_brakes)


def test_sized_drives_row_recomputed(saved, recomputed):
    """The serial arm's drives sized for its torques: gear ratios x peak |tau| serial / hybrid
    per arm joint (peaks of the test's torques), the serial's electrical energy with them."""
    folder, data = saved
    per_step = recomputed[0]
    peak = {kind: np.max([np.abs(tau).max(0) for tau, _, _ in per_step[kind]], axis=0)
            for kind in per_step}
    drive = dict(json.loads((folder / "drives.json").read_text())["serial"])
    ratio = [g * (1.0 if j < 3 else peak["serial"][j] / peak["hybrid"][j])
             for j, g in enumerate(drive["gear_ratio"])]
    assert np.allclose(data["drives"]["serial_sized_gear_ratio"], ratio, rtol=1e-9)
    drive["gear_ratio"] = ratio
    elec = sum(electrical_energies(tau, tr, drive, "serial", drive["brake"])[0]
               for tau, tr, _ in per_step["serial"])
    row = next(r for r in data["sensitivity"] if r["assumption"].startswith("serial arm drives sized"))
    assert abs(row["serial_electrical_J"] - elec) < 1e-9 * elec, (row, elec)


def test_payload_rows_recomputed(saved, recomputed):
    """The wire-feeder rows: the hybrid's torques with m_p + m in the test's Newton-Euler model
    (each payload computed, not interpolated), mechanical and electrical."""
    folder, data = saved
    drive = json.loads((folder / "drives.json").read_text())["hybrid"]
    per_step, payloads = recomputed
    for j, m in enumerate(payloads):
        mech = elec = 0.0
        for tau, tr, loaded in per_step["hybrid"]:
            mech += trapezoid(np.maximum(loaded[j] * tr.dq, 0.0).sum(axis=1), tr.t)
            elec += electrical_energies(loaded[j], tr, drive, "hybrid", drive["brake"])[0]
        row = next(r for r in data["sensitivity"] if r["assumption"].startswith(f"wire feeder {m:g} kg"))
        assert abs(row["hybrid_J"] - mech) < 1e-9 * mech, (row, mech)
        assert abs(row["hybrid_electrical_J"] - elec) < 1e-9 * elec, (row, elec)
        assert row["serial_J"] == data["total"]["serial_J"]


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


def scaled_serial(folder, factor, comparator="serial"):
    """The saved comparator's dict (``comparator``: its folder under ``folder``) with links
    1-4's mass and inertia x factor (com unchanged)."""
    robot_dict = tomllib.loads((folder / comparator / "robot.toml").read_text())
    for link in robot_dict["serial"]["link"][:4]:
        link["mass"] *= factor
        link["inertia"] = [v * factor for v in link["inertia"]]
    return robot_dict


@pytest.mark.parametrize("k", [1.0, 3.0])
def test_mass_rule_rows_recomputed(saved, k):
    """The comparator with masses x s^k instead of s^k0: Pinocchio on a robot dict scaled in
    the test (links 1-4: mass and inertia x s^(k - k0), the com already scaled by s),
    mechanical and electrical."""
    folder, data = saved
    sc = tomllib.loads(SCENARIO.read_text())["comparator"]
    s, k0 = sc["length_scale"], sc["mass_exponent"]
    robot_dict = scaled_serial(folder, s ** (k - k0))
    drive = json.loads((folder / "drives.json").read_text())["serial"]
    mech = elec = 0.0
    for csv in sorted((folder / "serial").glob("step_*.csv")):
        tau, tr, _ = torques_independently(folder / "serial" / "robot.toml", csv,
                                           data["serial_platform"], robot_dict)
        mech += trapezoid(np.maximum(tau * tr.dq, 0.0).sum(axis=1), tr.t)
        elec += electrical_energies(tau, tr, drive, "serial", drive["brake"])[0]
    row = next(r for r in data["sensitivity"] if r["assumption"].startswith(f"comparator masses x s^{k:g}"))
    assert abs(row["serial_J"] - mech) < 1e-9 * mech, (row, mech)
    assert abs(row["serial_electrical_J"] - elec) < 1e-9 * elec, (row, elec)
    assert row["hybrid_J"] == data["total"]["hybrid_J"]


def test_paper_comparator_reproduces_the_paper_weld_ratio(saved):
    """The comparator 'the paper's serial robot must have been': its links 1-4 x the reported
    mass factor, the welds' energy by Pinocchio, hybrid welds / serial welds = 0.055; each
    weld's ratio and the link masses as reported."""
    folder, data = saved
    found = data["paper_comparator"]
    assert found["found"] and found["ratio"] == 0.055
    robot_dict = scaled_serial(folder, found["mass_factor"])
    welds = [i for i, s in enumerate(data["steps"]) if s["kind"] == "weld"]
    csvs = sorted((folder / "serial").glob("step_*.csv"))
    serial_welds = [consumed_independently(folder / "serial" / "robot.toml", csvs[i],
                                           data["serial_platform"], robot_dict)[0] for i in welds]
    serial = sum(serial_welds)
    hybrid = sum(data["steps"][i]["hybrid_J"] for i in welds)
    assert abs(hybrid / serial - 0.055) < 1e-9, hybrid / serial
    np.testing.assert_allclose(found["weld_ratios"],
                               [data["steps"][i]["hybrid_J"] / e for i, e in zip(welds, serial_welds)],
                               rtol=1e-9)
    assert abs(found["serial_weld_J"] - serial) < 1e-9 * serial
    assert found["hybrid_weld_J"] == hybrid
    np.testing.assert_allclose(found["link_masses_kg"],
                               [link["mass"] for link in robot_dict["serial"]["link"]], rtol=1e-12)
    sc = tomllib.loads(SCENARIO.read_text())["comparator"]
    k = sc["mass_exponent"] + np.log(found["mass_factor"]) / np.log(sc["length_scale"])
    assert np.isclose(found["mass_exponent"], k)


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


@pytest.mark.parametrize("old, new, named", [
    ("resistance = [0.6, 0.6, 0.6, 1.2", "resistance = [-0.6, 0.6, 0.6, 1.2", "'resistance'"),
    ("gear_ratio = [100, 100, 100, 100, 100, 100, 50, 50]\ntorque", "gear_ratio = [100, 50]\ntorque",
     "'gear_ratio'"),
    ("torque_constant = [0.25,", "torque_constant = [0,", "'torque_constant'"),
    ("coulomb_friction = [0.02,", "coulomb_fiction = [0.02,", "'coulomb_fiction'"),
    ("brake = true", "brake = 1", "'brake'"),
    ("regeneration_efficiency = 0.7", "regeneration_efficiency = 1.5", "'regeneration_efficiency'"),
    ("closed_cycle = false", "closed_cycle = \"no\"", "'closed_cycle'"),
    ("[drive.serial]", "[drive.serail]", "'serail'"),
])
def test_bad_drive_keys(tmp_path, capsys, old, new, named):
    """Every drive and cycle key is validated, one line naming it."""
    text = SCENARIO.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    code = cli.main(["energy", str(bad), "--no-sensitivity"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and named in err and len(err.splitlines()) == 1, err


def test_drive_defaults_documented_and_applied(tmp_path):
    """Without a [drive] table the documented defaults apply; the shipped file states them."""
    from hybrid8.app.drives import DEFAULTS
    from hybrid8.app.energy_scenario import load_scenario
    text = SCENARIO.read_text()
    shipped = load_scenario(SCENARIO)
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[drive]")] + text[text.index("[[area]]"):])
    for kind in ("hybrid", "serial"):
        d = load_scenario(bare).drives[kind]
        assert d == shipped.drives[kind]
        for key in ("gear_ratio", "torque_constant", "resistance", "viscous_friction",
                    "coulomb_friction", "brake", "regeneration_efficiency"):
            assert getattr(d, key) == DEFAULTS[key], key


def test_closed_cycle_is_the_second_scenario():
    """welding_cycle.toml: the same process plus the return transfer 12-1 (12 steps), its
    headline saying it is not Table III's step count."""
    from hybrid8.app.energy import plan_robot
    from hybrid8.app.energy_scenario import load_scenario
    cycle = load_scenario(DATA / "welding_cycle.toml")
    process = load_scenario(SCENARIO)
    assert cycle.closed_cycle and not process.closed_cycle
    assert [a[0] for a in cycle.areas] == [a[0] for a in process.areas]
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(cycle.areas, process.areas))
    steps = plan_robot(load_robot(), cycle, "hybrid")[0]
    assert [s["name"] for s in steps] == PAPER_STEPS + ["12-1"]
    assert np.abs(steps[-1]["q"][-1] - steps[0]["q"][0]).max() < 1e-9, "12-1 ends at point 1"


def test_length_scale_grid_row_recomputed(saved):
    """The grid's comparator with arm lengths x 2 (its own plan, saved in serial_s2/): the
    stated scaling of the hybrid, a fixed base, and its k = 2 row by Pinocchio and the drive
    formula written here (k = 1 and 3: the test below)."""
    folder, data = saved
    grid = data["comparator_grid"]
    assert [g["length_scale"] for g in grid] == [2.0]
    robot_file = folder / "serial_s2" / "robot.toml"
    serial, hybrid = load_robot(robot_file), load_robot()
    assert np.isclose(serial.serial.L1, 2.0 * hybrid.serial.L1) and np.isclose(serial.serial.L2, 2.0 * hybrid.serial.L2)
    assert np.isclose(serial.serial.links[1].mass, 4.0 * hybrid.serial.links[1].mass)
    drive = json.loads((folder / "drives.json").read_text())["serial"]
    csvs = sorted((folder / "serial_s2").glob("step_*.csv"))
    assert len(csvs) == 11
    mech = elec = 0.0
    for csv in csvs:
        tau, tr, _ = torques_independently(robot_file, csv, grid[0]["platform"])
        assert np.abs(tr.dq[:, :3]).max() == 0.0
        mech += trapezoid(np.maximum(tau * tr.dq, 0.0).sum(axis=1), tr.t)
        elec += electrical_energies(tau, tr, drive, "serial", drive["brake"])[0]
    row = next(r for r in data["sensitivity"]
               if r["assumption"].startswith("comparator arm lengths x 2, masses x s^2"))
    assert abs(row["serial_J"] - mech) < 1e-9 * mech, (row, mech)
    assert abs(row["serial_electrical_J"] - elec) < 1e-9 * elec, (row, elec)
    assert row["hybrid_J"] == data["total"]["hybrid_J"]


@pytest.mark.parametrize("k", [1.0, 3.0])
def test_length_scale_grid_other_mass_rules_recomputed(saved, k):
    """The grid's s = 2 comparator with masses x s^k (inertias x s^(k+2)) instead of k = 2: on
    its saved plan, Pinocchio on its robot file with links 1-4's mass and inertia x 2^(k - 2)
    (scaled in the test), mechanical and electrical."""
    folder, data = saved
    grid = data["comparator_grid"]
    robot_file = folder / "serial_s2" / "robot.toml"
    robot_dict = scaled_serial(folder, 2.0 ** (k - 2.0), "serial_s2")
    drive = json.loads((folder / "drives.json").read_text())["serial"]
    mech = elec = 0.0
    for csv in sorted((folder / "serial_s2").glob("step_*.csv")):
        tau, tr, _ = torques_independently(robot_file, csv, grid[0]["platform"], robot_dict)
        mech += trapezoid(np.maximum(tau * tr.dq, 0.0).sum(axis=1), tr.t)
        elec += electrical_energies(tau, tr, drive, "serial", drive["brake"])[0]
    row = next(r for r in data["sensitivity"]
               if r["assumption"].startswith(f"comparator arm lengths x 2, masses x s^{k:g}"))
    assert abs(row["serial_J"] - mech) < 1e-9 * mech, (row, mech)
    assert abs(row["serial_electrical_J"] - elec) < 1e-9 * elec, (row, elec)
    assert row["hybrid_J"] == data["total"]["hybrid_J"]

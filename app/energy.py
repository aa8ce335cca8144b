"""``hybrid8 energy``: the paper's energy claim (§VI, Table III: about 46 % less actuating energy
than a traditional serial robot) put to the test on a documented welding process.

``hybrid8 energy SCENARIO.toml [--json] [--save DIR] [--plot FIG.png] [--no-sensitivity]``

The scenario (see ``validate/data/welding_process.toml`` and docs/tasks.md) names the two
robots and the process: work areas, each a chain of weld seams through numbered points (the
tool point, m, and the torch axis at each point, ground frame), a weld speed and a transfer
time. The steps are the paper's: the welds of area 1 (points 1-2, 2-3, ...), a transfer to
area 2, its welds, ..., and a return transfer to point 1 (a closed cycle).

* Weld from point i to i+1: a straight seam, rest to rest (quintic in arc length, mean speed
  ``weld_speed``), the torch axis interpolated; the rates are analytic. The **hybrid** parks its
  platform once per area (``hybrid8 plan`` strategy ``parked`` over the whole area) and the arm
  welds alone; the **serial** comparator parks its platform once for the whole process (its
  fixed base, chosen by the same objective over every seam) and welds with its larger arm.
* Transfer: both robots move rest to rest, quintic in joint space, in ``transfer_time``, from
  their configuration at the last point of one area to their configuration at the first point
  of the next (the serial robot's phi stay fixed: its platform never moves).
* Energy: ``hybrid8 id``'s consumed actuating energy, the integral of sum_i max(P_i, 0) dt
  (:func:`hybrid8.app.trajectory.inverse_dynamics_along`), per step and robot.

Sensitivity (each row changes one assumption): the comparator's mass exponent k (masses of its
structural links x s^k, inertias x s^(k+2), s its length scale; the shipped file uses the
scenario's k), regenerative braking (a shared DC bus: integral of max(sum_i P_i, 0) dt, so one
joint's braking pays for another's demand, no storage), and the process speed (weld speed x f,
transfer time / f, same paths and platform positions).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .energy_scenario import Scenario, ScenarioError, comparator_text, load_scenario
from .plan import PlanError, Seam, plan_parked
from .trajectory_csv import joints_csv_text

__all__ = ["ScenarioError", "Scenario", "load_scenario", "comparator_text", "area_seam",
           "transfer", "plan_robot", "run_scenario", "sensitivity", "result_json",
           "energy_table", "save_files", "robot_texts", "with_hybrid_robot"]


def with_hybrid_robot(scenario, robot_file):
    """The scenario with its hybrid robot replaced by ``robot_file`` (``energy --robot``)."""
    import dataclasses
    return dataclasses.replace(scenario, hybrid_robot=Path(robot_file))

# --- trajectories -----------------------------------------------------------------------------

def _quintic(n_steps):
    tau = np.linspace(0.0, 1.0, n_steps + 1)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    ds = 30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4
    dds = 60 * tau - 180 * tau ** 2 + 120 * tau ** 3
    return tau, s, ds, dds


def area_seam(name, points, axes, speed, dt, t0=0.0):
    """The welds of one area as one :class:`Seam` with analytic rates, and the sample index
    where each weld starts and ends ((k,) + 1 boundaries). Each weld is rest to rest: arc length
    quintic in time, duration length / speed, an integer number of samples close to dt."""
    ts, xs, dxs, ddxs, us, dus, bounds = [], [], [], [], [], [], [0]
    t = t0
    for i in range(len(points) - 1):
        a, b, ua, ub = points[i], points[i + 1], axes[i], axes[i + 1]
        length = float(np.linalg.norm(b - a))
        T = length / speed
        n = max(4, int(math.ceil(T / dt)))
        tau, s, ds, dds = _quintic(n)
        ds, dds = ds / T, dds / T ** 2
        v = (1 - s)[:, None] * ua + s[:, None] * ub
        dv = ds[:, None] * (ub - ua)
        nv = np.linalg.norm(v, axis=1, keepdims=True)
        if (nv < 1e-6).any():
            raise ScenarioError(f"{name}: the torch axis passes through zero between points "
                                f"{i + 1} and {i + 2} (opposite axes)")
        u = v / nv
        du = (dv - u * np.sum(u * dv, axis=1, keepdims=True)) / nv
        first = 0 if i == 0 else 1
        ts.append(t + tau[first:] * T)
        xs.append((a + s[:, None] * (b - a))[first:])
        dxs.append((ds[:, None] * (b - a))[first:])
        ddxs.append((dds[:, None] * (b - a))[first:])
        us.append(u[first:])
        dus.append(du[first:])
        bounds.append(bounds[-1] + n)
        t += T
    cat = np.concatenate
    return Seam(t=cat(ts), point=cat(xs), axis=cat(us), dpoint=cat(dxs), ddpoint=cat(ddxs),
                daxis=cat(dus), name=name), bounds


def transfer(q0, q1, duration, dt, t0=0.0):
    """Rest-to-rest quintic in joint space from q0 to q1 (8,): t, q, dq, ddq."""
    n = max(4, int(math.ceil(duration / dt)))
    tau, s, ds, dds = _quintic(n)
    dq = np.asarray(q1) - np.asarray(q0)
    return (t0 + tau * duration, q0 + s[:, None] * dq, (ds / duration)[:, None] * dq,
            (dds / duration ** 2)[:, None] * dq)


def _modules(robot):
    from .model import kinematics_of, dynamics_of
    return kinematics_of(robot), dynamics_of(robot)


def _steps_of(robot, areas_plans, kind, scenario, speed_factor):
    """Split the per-area plans into weld steps and add transfers; list of step dicts."""
    steps, point = [], 1
    total_points = sum(len(a[1]) for a in scenario.areas)
    for a_i, (plan_, bounds) in enumerate(areas_plans):
        for w in range(len(bounds) - 1):
            sl = slice(bounds[w], bounds[w + 1] + 1)
            steps.append({"name": f"{point}-{point + 1}", "kind": "weld",
                          "t": plan_.t[sl] - plan_.t[sl][0], "q": plan_.q[sl], "dq": plan_.dq[sl],
                          "ddq": plan_.ddq[sl], "platform": plan_.platform[0].tolist()})
            point += 1
        nxt = areas_plans[(a_i + 1) % len(areas_plans)][0]
        target = 1 if a_i + 1 == len(areas_plans) else point + 1
        t, q, dq, ddq = transfer(plan_.q[-1], nxt.q[0], scenario.transfer_time / speed_factor,
                                 scenario.sample_time)
        if kind == "serial":
            q[:, :3], dq[:, :3], ddq[:, :3] = plan_.q[-1, :3], 0.0, 0.0
        else:
            _straight_platform(robot, t, q, dq, ddq, plan_.platform[-1], nxt.platform[0])
        steps.append({"name": f"{point}-{target}", "kind": "transfer", "t": t, "q": q, "dq": dq,
                      "ddq": ddq})
        point += 1
    assert point - 1 == total_points
    return steps


def _straight_platform(robot, t, q, dq, ddq, p0, p1):
    """Hybrid transfer: the platform on the straight line p0 -> p1 (rest to rest, the same
    quintic as the arm's joints), phi from the parallel IK on the leg combination of the start
    (which must be the end's too), dphi = J^-1 dp, ddphi by second-order differentiation of
    dphi. Overwrites q, dq, ddq[:, :3] in place; leaves them (joint-space phi) if the leg
    combinations at the two ends differ."""
    from .differentiate import velocity
    from .model import kinematics_of
    kin = kinematics_of(robot)
    tau = (t - t[0]) / (t[-1] - t[0])
    duration = t[-1] - t[0]
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    ds = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / duration
    p = p0 + s[:, None] * (p1 - p0)
    dp = ds[:, None] * (p1 - p0)
    phi, status = kin.parallel_ik(p)                                   # (n, 8, 3)
    start = int(np.nanargmin(np.abs(_wrap(phi[0] - q[0, :3])).max(-1)))
    path = phi[:, start]
    if (status != 0).any() or np.abs(_wrap(path[-1] - q[-1, :3])).max() > 1e-9:
        return
    J, _, _ = kin.parallel_jacobian(path, robot.parallel.mode)
    dphi = np.linalg.solve(J, dp[..., None])[..., 0]
    q[:, :3] = q[0, :3] + _wrap(path - q[0, :3])
    dq[:, :3] = dphi
    ddq[:, :3] = velocity(t, dphi)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _check_transfer(robot, kin, step):
    _, m, st = kin.parallel_jacobian(step["q"][:, :3], robot.parallel.mode)
    lim = np.radians(np.array(robot.joint_limits_deg))
    bad = (st != 0) | (np.abs(np.nan_to_num(m)) < 0.02).any(-1)
    if bad.any():
        raise ScenarioError(f"transfer {step['name']}: the parallel robot is singular or cannot "
                            f"assemble at sample {int(np.argmax(bad))}")
    if ((step["q"] < lim[:, 0] - 1e-12) | (step["q"] > lim[:, 1] + 1e-12)).any():
        raise ScenarioError(f"transfer {step['name']}: a joint leaves its limits")


def plan_robot(robot, scenario, kind, speed_factor=1.0, platforms=None):
    """The steps of one robot ("hybrid": one parked plan per area; "serial": one platform for
    all areas). ``platforms`` (list of (3,)) reuses positions found before."""
    kin, dyn = _modules(robot)
    seams = [area_seam(f"area {name}", pts, axes, scenario.weld_speed * speed_factor,
                       scenario.sample_time) for name, pts, axes in scenario.areas]
    try:
        if kind == "hybrid":
            plans = [plan_parked(robot, kin, dyn, [seam],
                                 platform=None if platforms is None else platforms[i])[0]
                     for i, (seam, _) in enumerate(seams)]
        else:
            plans = plan_parked(robot, kin, dyn, [s for s, _ in seams],
                                platform=None if platforms is None else platforms[0])
    except PlanError as error:
        raise ScenarioError(f"{kind} robot '{robot.name}': {error}") from None
    steps = _steps_of(robot, [(p, b) for p, (_, b) in zip(plans, seams)], kind, scenario, speed_factor)
    for step in steps:
        if step["kind"] == "transfer":
            _check_transfer(robot, kin, step)
    return steps, [p.platform[0] for p in plans], [p.report for p in plans]


def _energies(robot, steps, dynamics_robot=None):
    from .trajectory import inverse_dynamics_along
    out = []
    for step in steps:
        r = inverse_dynamics_along(dynamics_robot or robot, step["t"], step["q"], step["dq"], step["ddq"])
        pos = np.maximum(r["P_total"], 0.0)
        regen = float(np.sum(0.5 * (pos[1:] + pos[:-1]) * np.diff(r["t"])))
        out.append({"consumed": float(r["E_consumed"][-1]), "regen": regen, "result": r})
    return out


def run_scenario(scenario, *, progress=None) -> dict:
    """Plan both robots, compute each step's consumed energy. Returns a dict with the robots,
    steps (dicts with the trajectories and energies), platforms and reports."""
    from ..robot import load_robot
    say = progress or (lambda m: None)
    hybrid = load_robot(scenario.hybrid_robot) if scenario.hybrid_robot else load_robot()
    serial = load_robot(scenario.serial_robot)
    say(f"planning the hybrid robot '{hybrid.name}' (one parked platform per area)")
    h_steps, h_platforms, h_reports = plan_robot(hybrid, scenario, "hybrid")
    say(f"deriving and planning the serial comparator '{serial.name}' (one fixed base)")
    s_steps, s_platforms, s_reports = plan_robot(serial, scenario, "serial")
    say("inverse dynamics of every step")
    h_e, s_e = _energies(hybrid, h_steps), _energies(serial, s_steps)
    return {"hybrid": hybrid, "serial": serial, "hybrid_steps": h_steps, "serial_steps": s_steps,
            "hybrid_energy": h_e, "serial_energy": s_e, "hybrid_platforms": h_platforms,
            "serial_platforms": s_platforms, "hybrid_reports": h_reports, "serial_reports": s_reports}


def _totals(h, s, key="consumed"):
    th, ts = sum(e[key] for e in h), sum(e[key] for e in s)
    return th, ts, 100.0 * (1.0 - th / ts) if ts > 0 else float("nan")


def sensitivity(scenario, run, *, progress=None) -> list[dict]:
    """Rows: assumption, hybrid_J, serial_J, saving (%), one assumption changed per row."""
    from ..robot import load_robot
    say = progress or (lambda m: None)
    rows = []
    th, ts, sv = _totals(run["hybrid_energy"], run["serial_energy"])
    rows.append({"assumption": f"baseline (k = {scenario.mass_exponent:g}, no regeneration, "
                 "speed x1)", "hybrid_J": th, "serial_J": ts, "saving": sv})
    for k in (1.0, 2.0, 3.0):
        if k == scenario.mass_exponent:
            continue
        say(f"sensitivity: comparator masses x s^{k:g} (deriving its dynamics)")
        base = run["hybrid"] if scenario.hybrid_robot is None else load_robot(scenario.hybrid_robot)
        variant = load_robot(text=comparator_text(base, scenario.length_scale, k,
                                                  name=f"serial_k{int(k)}"))
        e = _energies(variant, run["serial_steps"])
        th, ts, sv = _totals(run["hybrid_energy"], e)
        rows.append({"assumption": f"comparator masses x s^{k:g} (inertia x s^{k + 2:g})",
                     "hybrid_J": th, "serial_J": ts, "saving": sv})
    th, ts, sv = _totals(run["hybrid_energy"], run["serial_energy"], "regen")
    rows.append({"assumption": "regenerative braking on (shared DC bus: max(sum P_i, 0))",
                 "hybrid_J": th, "serial_J": ts, "saving": sv})
    for f in (0.5, 2.0):
        say(f"sensitivity: process speed x{f:g}")
        h, _, _ = plan_robot(run["hybrid"], scenario, "hybrid", f, run["hybrid_platforms"])
        s, _, _ = plan_robot(run["serial"], scenario, "serial", f, run["serial_platforms"])
        th, ts, sv = _totals(_energies(run["hybrid"], h), _energies(run["serial"], s))
        rows.append({"assumption": f"process speed x{f:g} (weld speed x{f:g}, transfer time "
                     f"x{1 / f:g})", "hybrid_J": th, "serial_J": ts, "saving": sv})
    return rows


# --- output -----------------------------------------------------------------------------------

def result_json(scenario, run, rows=None) -> dict:
    steps = [{"name": h["name"], "kind": h["kind"], "duration_s": float(h["t"][-1] - h["t"][0]),
              "hybrid_J": eh["consumed"], "serial_J": es["consumed"]}
             for h, eh, es in zip(run["hybrid_steps"], run["hybrid_energy"], run["serial_energy"])]
    th, ts, sv = _totals(run["hybrid_energy"], run["serial_energy"])
    out = {"units": {"hybrid_J": "J", "serial_J": "J", "saving": "% of serial_J",
                     "duration_s": "s", "platform": "m"},
           "scenario": scenario.name, "measure": "consumed actuating energy, integral of "
           "sum_i max(P_i, 0) dt (hybrid8 id's E_consumed)",
           "steps": steps, "total": {"hybrid_J": th, "serial_J": ts}, "saving": sv,
           "hybrid_platforms": [list(map(float, p)) for p in run["hybrid_platforms"]],
           "serial_platform": list(map(float, run["serial_platforms"][0])),
           "robots": {kind: {"name": run[kind].name, "file": run[kind].source,
                             "sha256": run[kind].sha256} for kind in ("hybrid", "serial")},
           "comparator": {"length_scale": scenario.length_scale,
                          "mass_exponent": scenario.mass_exponent}}
    if rows is not None:
        out["sensitivity"] = rows
    return out


def energy_table(data: dict) -> str:
    """Table III's layout: one row per step, the totals and the saving."""
    lines = [f"Consumed actuating energy (J), scenario '{data['scenario']}'",
             f"{'step':>7} {'kind':>9} {'time (s)':>9} {'hybrid':>10} {'serial':>10}"]
    for s in data["steps"]:
        lines.append(f"{s['name']:>7} {s['kind']:>9} {s['duration_s']:9.2f} {s['hybrid_J']:10.4f} "
                     f"{s['serial_J']:10.4f}")
    t = data["total"]
    lines.append(f"{'TOTAL':>7} {'':>9} {'':>9} {t['hybrid_J']:10.4f} {t['serial_J']:10.4f}")
    lines.append(f"saving: {data['saving']:.1f} % (the paper's Table III: 45.8 %)")
    if "sensitivity" in data:
        lines += ["", "Sensitivity of the saving (one assumption changed per row):",
                  f"{'hybrid (J)':>11} {'serial (J)':>11} {'saving':>8}  assumption"]
        for r in data["sensitivity"]:
            lines.append(f"{r['hybrid_J']:11.3f} {r['serial_J']:11.3f} {r['saving']:7.1f}%  {r['assumption']}")
    return "\n".join(lines)


def robot_texts(scenario) -> dict:
    """The texts of the scenario's two robot files (``hybrid``, ``serial``; the embedded robot's
    for no hybrid file)."""
    from ..robot import default_robot_text
    hybrid = (scenario.hybrid_robot.read_text(encoding="utf-8") if scenario.hybrid_robot
              else default_robot_text())
    return {"hybrid": hybrid, "serial": scenario.serial_robot.read_text(encoding="utf-8")}


def save_files(run, texts: dict) -> dict:
    """The files of ``--save``: each robot's file (``texts``: kind -> robot-file text) and each
    step's joint trajectory with all rates (``hybrid8 id`` input, the robot recorded)."""
    files = {}
    for kind in ("hybrid", "serial"):
        files[f"{kind}/robot.toml"] = texts[kind]
        for i, step in enumerate(run[f"{kind}_steps"], 1):
            files[f"{kind}/step_{i:02d}.csv"] = joints_csv_text(
                step["t"], step["q"], step["dq"], step["ddq"], robot=run[kind],
                comment=f"hybrid8 energy: {kind} robot '{run[kind].name}', step {step['name']} "
                        f"({step['kind']}); rad, rad/s, rad/s^2")
    return files

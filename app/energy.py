"""``hybrid8 energy``: the paper's energy claim (§VI, Table III: about 46 % less actuating energy
than a traditional serial robot) put to the test on a documented welding process.

``hybrid8 energy SCENARIO.toml [--json] [--save DIR] [--plot FIG.png] [--no-sensitivity]``

The scenario (see ``validate/data/welding_process.toml`` and docs/tasks.md, docs/energy.md)
names the two robots, the process and the drives: work areas, each a chain of weld seams
through numbered points (the tool point, m, and the torch axis at each point, ground frame), a
weld speed and a transfer time. The steps are the paper's Table III: the welds of area 1
(points 1-2, 2-3, ...), a transfer to area 2, its welds, ...; with ``closed_cycle`` also a
return transfer to point 1.

* Weld from point i to i+1: a straight seam, rest to rest (quintic in arc length, mean speed
  ``weld_speed``), the torch axis interpolated; the rates are analytic. The **hybrid** parks its
  platform once per area and the arm welds alone; the **serial** comparator parks its platform
  once for the whole process (its fixed base) and welds with its larger arm. The parked
  positions: ``hybrid8 plan``'s ``parked`` objective gives the best :data:`PARKED_CANDIDATES`,
  each planned in full, and the combination with the least drive-model energy over all steps
  wins (:func:`plan_robot`).
* Transfer: both robots move rest to rest, quintic in joint space, in ``transfer_time``, from
  their configuration at the last point of one area to their configuration at the first point
  of the next (the serial robot's phi stay fixed: its platform never moves; the hybrid's
  platform on the straight line, raised by the lift of :data:`TRANSFER_LIFTS_M` with the least
  drive energy).
* Energy: ``hybrid8 id``'s consumed actuating energy, the integral of sum_i max(P_i, 0) dt
  (:func:`hybrid8.app.trajectory.inverse_dynamics_along`), per step and robot, and the drive
  model's electrical energy (:mod:`hybrid8.app.drives`), without and with bus regeneration.

Sensitivity (each row changes one assumption): the comparator's mass exponent k (masses of its
structural links x s^k, inertias x s^(k+2), s its length scale) and a second length scale
(:data:`GRID_LENGTH_SCALES`, its own plan), a wire feeder on the hybrid's platform, the serial
arm's drives sized for its torques, brakes off, regenerative braking (a shared DC bus: one
joint's braking pays for another's demand, no storage) and the process speed (weld speed x f,
transfer time / f, same platform positions). Also the comparator that reproduces the paper's
weld ratio 0.055 (:func:`paper_comparator`).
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
           "energy_table", "energy_verdict", "paper_comparator", "sized_gear_ratios", "save_files",
           "robot_texts", "with_hybrid_robot"]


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


#: the platform lifts (m) tried in a hybrid transfer when a drive model scores them
TRANSFER_LIFTS_M = (-0.1, 0.0, 0.1, 0.2, 0.3, 0.4)


def _transfer_of(robot, scenario, kind, plan_, nxt, speed_factor, drives):
    """The transfer step from the end of ``plan_`` to the start of ``nxt`` (t, q, dq, ddq,
    lift_m; unnamed). The hybrid's platform path is the straight line raised by the lift of
    :data:`TRANSFER_LIFTS_M` with the least drive-model energy among those whose check passes
    (with ``drives``; else the straight line). The last one tried is returned when none passes,
    for the caller's check to name its failure."""
    from .model import kinematics_of
    lifts = TRANSFER_LIFTS_M if (drives is not None and kind == "hybrid") else (0.0,)
    best, step = None, None
    for lift in lifts:
        t, q, dq, ddq = transfer(plan_.q[-1], nxt.q[0], scenario.transfer_time / speed_factor,
                                 scenario.sample_time)
        if kind == "serial":
            q[:, :3], dq[:, :3], ddq[:, :3] = plan_.q[-1, :3], 0.0, 0.0
        else:
            _straight_platform(robot, t, q, dq, ddq, plan_.platform[-1], nxt.platform[0], lift)
        step = {"name": "transfer", "kind": "transfer", "t": t, "q": q, "dq": dq, "ddq": ddq,
                "lift_m": lift}
        if len(lifts) == 1:
            return step
        try:
            _check_transfer(robot, kinematics_of(robot), step)
        except ScenarioError:
            continue
        energy = _energies(robot, [step], kind=kind, drives=drives)[0]["electrical"]
        if best is None or energy < best[0]:
            best = (energy, step)
    return best[1] if best is not None else step


def _steps_of(robot, areas_plans, kind, scenario, speed_factor, drives=None):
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
        if a_i + 1 == len(areas_plans) and not scenario.closed_cycle:
            break                                   # Table III ends at the last weld
        nxt = areas_plans[(a_i + 1) % len(areas_plans)][0]
        target = 1 if a_i + 1 == len(areas_plans) else point + 1
        step = _transfer_of(robot, scenario, kind, plan_, nxt, speed_factor, drives)
        step["name"] = f"{point}-{target}"
        steps.append(step)
        point += 1
    assert point - 1 + (not scenario.closed_cycle) == total_points
    return steps


def _straight_platform(robot, t, q, dq, ddq, p0, p1, lift=0.0):
    """Hybrid transfer: the platform on the straight line p0 -> p1 raised by ``lift`` (m) in
    the middle, p(s) = p0 + s (p1 - p0) + 4 s (1 - s) lift z (rest to rest, s the same quintic
    as the arm's joints), phi from the parallel IK on the leg combination of the start (which
    must be the end's too), dphi = J^-1 dp, ddphi by second-order differentiation of dphi.
    Overwrites q, dq, ddq[:, :3] in place; leaves them (joint-space phi) if the leg
    combinations at the two ends differ."""
    from .differentiate import velocity
    from .model import kinematics_of
    kin = kinematics_of(robot)
    tau = (t - t[0]) / (t[-1] - t[0])
    duration = t[-1] - t[0]
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    ds = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / duration
    up = np.array([0.0, 0.0, float(lift)])
    p = p0 + s[:, None] * (p1 - p0) + (4 * s * (1 - s))[:, None] * up
    dp = ds[:, None] * ((p1 - p0) + (4 * (1 - 2 * s))[:, None] * up)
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


#: parked positions per area (hybrid) or for the whole process (serial) that ``plan_robot``
#: plans in full and scores by the drive model's energy
PARKED_CANDIDATES = 3


def plan_robot(robot, scenario, kind, speed_factor=1.0, platforms=None, drives=None):
    """The steps of one robot ("hybrid": one parked plan per area; "serial": one platform for
    all areas), their platforms and plan reports. ``platforms`` (list of (3,)) reuses positions
    found before. Otherwise, with ``drives`` (:class:`hybrid8.app.drives.Drives`), the best
    :data:`PARKED_CANDIDATES` positions of ``parked``'s objective per area are planned and the
    combination with the least drive-model energy over all steps (welds and transfers, the
    legs' torques counted) wins; without, ``parked``'s objective alone decides. The fourth
    value: the candidates' records (platforms, J), or None."""
    import itertools
    kin, dyn = _modules(robot)
    seams = [area_seam(f"area {name}", pts, axes, scenario.weld_speed * speed_factor,
                       scenario.sample_time) for name, pts, axes in scenario.areas]
    keep = PARKED_CANDIDATES if (platforms is None and drives is not None) else 1
    try:
        if kind == "hybrid":
            options = []
            for i, (seam, _) in enumerate(seams):
                got = plan_parked(robot, kin, dyn, [seam], keep=keep,
                                  platform=None if platforms is None else platforms[i])
                options.append([g[0] for g in got] if keep > 1 else [got[0]])
            combos = [list(c) for c in itertools.product(*options)]
        else:
            got = plan_parked(robot, kin, dyn, [s for s, _ in seams], keep=keep,
                              platform=None if platforms is None else platforms[0])
            combos = got if keep > 1 else [got]
    except PlanError as error:
        raise ScenarioError(f"{kind} robot '{robot.name}': {error}") from None
    best, records, failure, known = None, [], None, {}
    for plans in combos:
        steps = _steps_of(robot, [(p, b) for p, (_, b) in zip(plans, seams)], kind, scenario,
                          speed_factor, drives)
        try:
            for step in steps:
                if step["kind"] == "transfer":
                    _check_transfer(robot, kin, step)
        except ScenarioError as error:
            failure = failure or error
            continue
        if len(combos) == 1:
            best = (0.0, steps, plans)
            break
        J = 0.0
        for step in steps:            # a weld's energy depends on its area's plan only
            area = _area_of(step["name"], scenario)
            key = (step["name"], id(plans[min(area, len(plans) - 1)])) if step["kind"] == "weld" \
                else (step["name"],) + tuple(id(p) for p in plans)
            if key not in known:
                known[key] = _energies(robot, [step], kind=kind, drives=drives)[0]["electrical"]
            J += known[key]
        used = plans if kind == "hybrid" else plans[:1]          # the serial: one base
        records.append({"platforms": [[float(v) for v in p.platform[0]] for p in used],
                        "objective_S": [p.report["objective"]["S"] for p in used],
                        "drive_J": J})
        if best is None or J < best[0]:
            best = (J, steps, plans)
    if best is None:
        raise failure
    _, steps, plans = best
    return (steps, [p.platform[0] for p in plans], [p.report for p in plans],
            records if len(combos) > 1 else None)


def _area_of(step_name, scenario) -> int:
    """The index of the area whose welds include step ``step_name`` ("i-j", points from 1)."""
    first = int(step_name.split("-")[0])
    count = 0
    for a, (_, pts, _) in enumerate(scenario.areas):
        count += len(pts)
        if first < count:
            return a
    return len(scenario.areas) - 1


#: the serial comparator's phi are its bolted base, not drives (its platform never moves)
DRIVEN = {"hybrid": (True,) * 8, "serial": (False,) * 3 + (True,) * 5}


def _electrical(kind, drives, r, tau=None):
    """The drive model's energies (J) of one step: ``electrical`` (no regeneration) and
    ``bus`` (shared bus, eta), the braked axes (8,) bool; ``tau`` (n, 8) replaces r["tau"]."""
    from .drives import braked_axes, bus_consumed, consumed, electrical_power
    braked = braked_axes(r["dq"], drives)
    power = electrical_power(r["tau"] if tau is None else tau, r["dq"], drives, braked, DRIVEN[kind])
    return {"electrical": consumed(r["t"], power),
            "bus": bus_consumed(r["t"], power, drives.regeneration_efficiency),
            "braked": braked}


def _energies(robot, steps, dynamics_robot=None, kind=None, drives=None):
    """Per step: ``consumed`` (mechanical, J), ``regen`` (mechanical, shared bus), ``result``
    (hybrid8 id's arrays) and, with ``drives``, the drive model's ``electrical``, ``bus`` (J)
    and ``braked`` (8,) bool."""
    from .trajectory import inverse_dynamics_along
    out = []
    for step in steps:
        r = inverse_dynamics_along(dynamics_robot or robot, step["t"], step["q"], step["dq"], step["ddq"])
        pos = np.maximum(r["P_total"], 0.0)
        regen = float(np.sum(0.5 * (pos[1:] + pos[:-1]) * np.diff(r["t"])))
        e = {"consumed": float(r["E_consumed"][-1]), "regen": regen, "result": r}
        if drives is not None:
            e.update(_electrical(kind, drives, r))
        out.append(e)
    return out


def run_scenario(scenario, *, progress=None) -> dict:
    """Plan both robots, compute each step's consumed energy. Returns a dict with the robots,
    steps (dicts with the trajectories and energies), platforms and reports."""
    from ..robot import load_robot
    say = progress or (lambda m: None)
    hybrid = load_robot(scenario.hybrid_robot) if scenario.hybrid_robot else load_robot()
    serial = load_robot(scenario.serial_robot)
    say(f"planning the hybrid robot '{hybrid.name}' (one parked platform per area)")
    drives = scenario.drives or _default_drives()
    h_steps, h_platforms, h_reports, h_parking = plan_robot(hybrid, scenario, "hybrid",
                                                            drives=drives["hybrid"])
    say(f"deriving and planning the serial comparator '{serial.name}' (one fixed base)")
    s_steps, s_platforms, s_reports, s_parking = plan_robot(serial, scenario, "serial",
                                                            drives=drives["serial"])
    say("inverse dynamics of every step")
    h_e = _energies(hybrid, h_steps, kind="hybrid", drives=drives["hybrid"])
    s_e = _energies(serial, s_steps, kind="serial", drives=drives["serial"])
    return {"hybrid": hybrid, "serial": serial, "hybrid_steps": h_steps, "serial_steps": s_steps,
            "hybrid_energy": h_e, "serial_energy": s_e, "hybrid_platforms": h_platforms,
            "serial_platforms": s_platforms, "hybrid_reports": h_reports, "serial_reports": s_reports,
            "parking": {"hybrid": h_parking, "serial": s_parking}}


def _default_drives():
    from .drives import DEFAULTS, drives_from_table
    return {kind: drives_from_table(None, DEFAULTS, kind) for kind in ("hybrid", "serial")}


def _welds(energies, steps, key="consumed"):
    return sum(e[key] for e, st in zip(energies, steps) if st["kind"] == "weld")


def _totals(h, s, key="consumed"):
    th, ts = sum(e[key] for e in h), sum(e[key] for e in s)
    return th, ts, 100.0 * (1.0 - th / ts) if ts > 0 else float("nan")


#: a comparator whose plan comes closer than this to a joint limit is flagged (deg)
LIMIT_MARGIN_DEG = 5.0
#: the paper's Table III: hybrid / serial energy of each weld (the ratio is 0.054-0.056)
PAPER_WELD_RATIO = 0.055
#: the wire feeder on the hybrid's platform in the payload rows (kg); the largest is derived,
#: the others follow from it exactly (the torques are linear in the platform mass)
PAYLOADS_KG = (10.0, 20.0)


def _row(assumption, h, s, key_m="consumed", key_e="electrical"):
    th, ts, sv = _totals(h, s, key_m)
    eh, es, ev = _totals(h, s, key_e)
    return {"assumption": assumption, "hybrid_J": th, "serial_J": ts, "saving": sv,
            "hybrid_electrical_J": eh, "serial_electrical_J": es, "saving_electrical": ev}


def _with_tau(kind, energies, drives, tau_of):
    """Energies of the same steps with torques ``tau_of(i, result)`` (n, 8) (mechanical and
    electrical; the trajectories unchanged)."""
    out = []
    for i, e in enumerate(energies):
        r = e["result"]
        tau = tau_of(i, r)
        power = tau * r["dq"]
        t = r["t"]
        pos = np.maximum(power, 0.0)
        mech = float(np.sum(0.5 * (pos[1:] + pos[:-1]).sum(axis=1) * np.diff(t)))
        tot = np.maximum(power.sum(axis=1), 0.0)
        regen = float(np.sum(0.5 * (tot[1:] + tot[:-1]) * np.diff(t)))
        out.append(dict(_electrical(kind, drives, r, tau), consumed=mech, regen=regen,
                        result=dict(r, tau=tau)))
    return out


#: the comparator length scales of the sensitivity grid (each x the mass exponents 1, 2, 3)
GRID_LENGTH_SCALES = (2.0,)


def _length_scale_rows(scenario, run, base, s_alt, drives, say) -> list[dict]:
    """Rows of a comparator with arm lengths x ``s_alt`` and masses x s_alt^k, k = 1, 2, 3: its
    own plan (one fixed base), the scenario's k derived and k = 3 (or 1) derived, the third by
    linearity of the torques in the mass factor. Appends the run to ``run["grid"]``."""
    from ..robot import load_robot
    k0 = scenario.mass_exponent
    say(f"sensitivity: a comparator with arm lengths x {s_alt:g} (deriving, planning)")
    text = comparator_text(base, s_alt, k0, name=f"serial_s{s_alt:g}")
    alt = load_robot(text=text)
    try:
        steps, platforms, reports, _ = plan_robot(alt, scenario, "serial", drives=drives["serial"])
    except ScenarioError as error:
        return [{"assumption": f"comparator arm lengths x {s_alt:g}: not plannable ({error})",
                 **{key: float("nan") for key in ("hybrid_J", "serial_J", "saving",
                                                    "hybrid_electrical_J", "serial_electrical_J",
                                                    "saving_electrical")}}]
    e0 = _energies(alt, steps, kind="serial", drives=drives["serial"])
    k1 = 3.0 if k0 != 3.0 else 1.0
    other = load_robot(text=comparator_text(base, s_alt, k1, name=f"serial_s{s_alt:g}_k{k1:g}"))
    e1 = _energies(other, steps, kind="serial", drives=drives["serial"])
    c1 = s_alt ** (k1 - k0)
    margin = min(min(r["joint_limit_margin_deg"].values()) for r in reports)
    run["grid"].append({"length_scale": s_alt, "robot": alt, "text": text, "steps": steps,
                        "platform": [float(v) for v in platforms[0]],
                        "min_joint_limit_margin_deg": margin,
                        "near_limits": bool(margin < LIMIT_MARGIN_DEG)})
    rows = []
    for k in (1.0, 2.0, 3.0):
        c = s_alt ** (k - k0)
        e = e0 if k == k0 else e1 if k == k1 else _with_tau(
            "serial", e0, drives["serial"],
            lambda i, r: r["tau"] + (c - 1.0) / (c1 - 1.0) * (e1[i]["result"]["tau"] - r["tau"]))
        flag = f"; FLAG: {margin:.1f} deg from a joint limit" if margin < LIMIT_MARGIN_DEG else ""
        rows.append(_row(f"comparator arm lengths x {s_alt:g}, masses x s^{k:g} (its own "
                         f"plan{flag})", run["hybrid_energy"], e))
    return rows


def sized_gear_ratios(H, S, drives) -> tuple:
    """(8,) the serial comparator's gear ratios with each arm joint's scaled by its peak |tau|
    over the process / the hybrid's (the same motor torque at the peak; phi unchanged)."""
    peak = {kind: np.max([np.abs(e["result"]["tau"]).max(0) for e in E], axis=0)
            for kind, E in (("hybrid", H), ("serial", S))}
    scale = np.where(np.arange(8) < 3, 1.0, peak["serial"] / np.maximum(peak["hybrid"], 1e-300))
    return tuple(float(v) for v in np.asarray(drives["serial"].gear_ratio) * scale)


def sensitivity(scenario, run, *, progress=None) -> list[dict]:
    """Rows: assumption, hybrid_J, serial_J, saving (%, mechanical), hybrid_electrical_J,
    serial_electrical_J, saving_electrical (%, the drive model), one assumption changed per
    row. Also fills ``run["paper_comparator"]`` (:func:`paper_comparator`) and
    ``run["mass_variants"]`` (mass factor c -> serial energies)."""
    from ..robot import load_robot
    say = progress or (lambda m: None)
    drives = scenario.drives or _default_drives()
    H, S = run["hybrid_energy"], run["serial_energy"]
    rows = [_row(f"baseline (k = {scenario.mass_exponent:g}, no regeneration, speed x1, drives "
                 f"with brakes {'on' if drives['hybrid'].brake else 'off'})", H, S)]
    base = run["hybrid"] if scenario.hybrid_robot is None else load_robot(scenario.hybrid_robot)
    variants = {1.0: S}
    for k in (1.0, 2.0, 3.0):
        if k == scenario.mass_exponent:
            continue
        say(f"sensitivity: comparator masses x s^{k:g} (deriving its dynamics)")
        variant = load_robot(text=comparator_text(base, scenario.length_scale, k,
                                                  name=f"serial_k{int(k)}"))
        e = _energies(variant, run["serial_steps"], kind="serial", drives=drives["serial"])
        variants[scenario.length_scale ** (k - scenario.mass_exponent)] = e
        rows.append(_row(f"comparator masses x s^{k:g} (inertia x s^{k + 2:g})", H, e))
    run["mass_variants"] = variants
    run["grid"] = []
    for s_alt in GRID_LENGTH_SCALES:
        if s_alt == scenario.length_scale:
            continue
        rows += _length_scale_rows(scenario, run, base, s_alt, drives, say)
    big = max(PAYLOADS_KG)
    say(f"sensitivity: a {big:g} kg wire feeder on the hybrid's platform (deriving its dynamics)")
    loaded = load_robot(text=comparator_text(base, 1.0, 0.0, name=f"hybrid_feeder_{big:g}kg",
                                             platform_payload_kg=big))
    h_big = _energies(loaded, run["hybrid_steps"], kind="hybrid", drives=drives["hybrid"])
    for m in PAYLOADS_KG:
        e = h_big if m == big else _with_tau(
            "hybrid", H, drives["hybrid"],
            lambda i, r: r["tau"] + (m / big) * (h_big[i]["result"]["tau"] - r["tau"]))
        rows.append(_row(f"wire feeder {m:g} kg on the hybrid's platform", e, S))
    ratio = sized_gear_ratios(H, S, drives)
    rows.append(_row("serial arm drives sized for its torques (gear ratio of each arm joint x "
                     "its peak |tau| / the hybrid's)", H,
                     _with_tau("serial", S, drives["serial"].replace(gear_ratio=ratio),
                               lambda i, r: r["tau"])))
    run["sized_gear_ratio"] = ratio
    no_brakes = {kind: d.replace(brake=False) for kind, d in drives.items()}
    rows.append(_row("holding brakes off (still axes hold with current)",
                     _with_tau("hybrid", H, no_brakes["hybrid"], lambda i, r: r["tau"]),
                     _with_tau("serial", S, no_brakes["serial"], lambda i, r: r["tau"])))
    eta = drives["hybrid"].regeneration_efficiency
    rows.append(_row(f"regenerative braking on (shared DC bus: max(sum P_i, 0); drives: "
                     f"max(sum P+ - {eta:g} sum P-, 0))", H, S, "regen", "bus"))
    for f in (0.5, 2.0):
        say(f"sensitivity: process speed x{f:g}")
        h = plan_robot(run["hybrid"], scenario, "hybrid", f, run["hybrid_platforms"],
                       drives["hybrid"])[0]
        s = plan_robot(run["serial"], scenario, "serial", f, run["serial_platforms"],
                       drives["serial"])[0]
        rows.append(_row(f"process speed x{f:g} (weld speed x{f:g}, transfer time x{1 / f:g})",
                         _energies(run["hybrid"], h, kind="hybrid", drives=drives["hybrid"]),
                         _energies(run["serial"], s, kind="serial", drives=drives["serial"])))
    run["paper_comparator"] = paper_comparator(scenario, run)
    return rows


def paper_comparator(scenario, run, ratio=PAPER_WELD_RATIO) -> dict:
    """The comparator that reproduces the paper's hybrid / serial weld energy ratio: the
    structural masses and inertias of links 1-4 of the scenario's comparator x c, c found by
    bisection (the joint torques are linear in c, so two derived variants give every c; the
    third checks it). Returns c, the equivalent mass exponent k, the link masses (kg), the
    serial weld energy (J), the per-weld ratios and the linearity residual (N m)."""
    variants = run["mass_variants"]
    steps = run["serial_steps"]
    c_a, c_b = sorted(variants)[0], sorted(variants)[-1]
    ea, eb = variants[c_a], variants[c_b]

    def tau(i, c):
        return ea[i]["result"]["tau"] + (c - c_a) / (c_b - c_a) * (eb[i]["result"]["tau"]
                                                                 - ea[i]["result"]["tau"])

    residual = max(float(np.abs(tau(i, c) - e[i]["result"]["tau"]).max())
                   for c, e in variants.items() for i in range(len(steps)))

    def weld(i, c):
        r = ea[i]["result"]
        pos = np.maximum(tau(i, c) * r["dq"], 0.0).sum(axis=1)
        return float(np.sum(0.5 * (pos[1:] + pos[:-1]) * np.diff(r["t"])))

    welds = [i for i, st in enumerate(steps) if st["kind"] == "weld"]
    hybrid = _welds(run["hybrid_energy"], run["hybrid_steps"])
    target = hybrid / ratio

    def total(c):
        return sum(weld(i, c) for i in welds)

    lo, hi = 1e-3, 1e3
    if not total(lo) < target < total(hi):
        return {"found": False, "ratio": ratio}
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if total(mid) < target else (lo, mid)
        if hi / lo - 1 < 1e-13:
            break
    c = math.sqrt(lo * hi)
    h_steps = [e["consumed"] for e, st in zip(run["hybrid_energy"], run["hybrid_steps"])
               if st["kind"] == "weld"]
    masses = [link.mass * (c if i < 4 else 1.0) for i, link in enumerate(run["serial"].serial.links)]
    return {"found": True, "ratio": ratio, "mass_factor": c,
            "mass_exponent": scenario.mass_exponent + math.log(c) / math.log(scenario.length_scale),
            "length_scale": scenario.length_scale, "link_masses_kg": masses,
            "serial_weld_J": total(c), "hybrid_weld_J": hybrid,
            "weld_ratios": [h / weld(i, c) for h, i in zip(h_steps, welds)],
            "linearity_residual_Nm": residual}


# --- output -----------------------------------------------------------------------------------

AXES = ("phi1", "phi2", "phi3", "theta1", "theta2", "theta3", "theta4", "theta5")


def _like_with_like(scenario, n_steps, n_transfers) -> str:
    if not scenario.closed_cycle:
        return (f"{n_steps} steps, {n_transfers} transfer(s), as the paper's Table III (11 steps "
                "1-2 .. 11-12, one transfer 6-7): like with like")
    return (f"{n_steps} steps, {n_transfers} transfers (a closed cycle with the return "
            "transfer): NOT like with like with the paper's 11-step Table III")


def result_json(scenario, run, rows=None) -> dict:
    from .drives import FORMULA, STILL_RAD_S
    H, S = run["hybrid_energy"], run["serial_energy"]
    steps = []
    for h, eh, es in zip(run["hybrid_steps"], H, S):
        steps.append({"name": h["name"], "kind": h["kind"], "duration_s": float(h["t"][-1] - h["t"][0]),
                      "hybrid_J": eh["consumed"], "serial_J": es["consumed"],
                      "hybrid_electrical_J": eh["electrical"], "serial_electrical_J": es["electrical"],
                      "hybrid_bus_J": eh["bus"], "serial_bus_J": es["bus"],
                      "hybrid_braked": [a for a, b in zip(AXES, eh["braked"]) if b],
                      "serial_braked": [a for a, b in zip(AXES, es["braked"]) if b],
                      **({"platform_lift_m": h["lift_m"]} if h["kind"] == "transfer" else {})})
    th, ts, sv = _totals(H, S)
    eh, es, ev = _totals(H, S, "electrical")
    bh, bs, bv = _totals(H, S, "bus")
    wh, ws = _welds(H, run["hybrid_steps"]), _welds(S, run["serial_steps"])
    n_transfers = sum(st["kind"] == "transfer" for st in run["hybrid_steps"])
    drives = scenario.drives or _default_drives()
    margins = [min(r["joint_limit_margin_deg"].values()) for r in run["serial_reports"]]
    out = {"units": {"hybrid_J": "J", "serial_J": "J", "saving": "% of serial_J",
                     "duration_s": "s", "platform": "m", "gear_ratio": "", "torque_constant":
                     "N m/A", "resistance": "ohm", "viscous_friction": "N m s/rad (motor side)",
                     "coulomb_friction": "N m (motor side)"},
           "scenario": scenario.name, "measure": "consumed actuating energy, integral of "
           "sum_i max(P_i, 0) dt (hybrid8 id's E_consumed)",
           "like_with_like": _like_with_like(scenario, len(steps), n_transfers),
           "steps": steps, "total": {"hybrid_J": th, "serial_J": ts, "hybrid_electrical_J": eh,
                                     "serial_electrical_J": es, "hybrid_bus_J": bh,
                                     "serial_bus_J": bs},
           "saving": sv, "saving_electrical": ev, "saving_bus": bv,
           "welds": {"hybrid_J": wh, "serial_J": ws, "ratio": wh / ws if ws > 0 else float("nan")},
           "drives": {"formula": dict(FORMULA), "still_rad_s": STILL_RAD_S, "axes": list(AXES),
                      "driven": {kind: list(DRIVEN[kind]) for kind in DRIVEN},
                      **{kind: drives[kind].as_json() for kind in ("hybrid", "serial")}},
           "parking": {"rule": f"the best {PARKED_CANDIDATES} parked positions of plan's "
                               "objective per area (hybrid) or for the process (serial), planned "
                               "in full; the combination with the least drive-model energy over "
                               "all steps (legs' torques counted) wins",
                       **{kind: run.get("parking", {}).get(kind) for kind in ("hybrid", "serial")}},
           "hybrid_platforms": [list(map(float, p)) for p in run["hybrid_platforms"]],
           "serial_platform": list(map(float, run["serial_platforms"][0])),
           "robots": {kind: {"name": run[kind].name, "file": run[kind].source,
                             "sha256": run[kind].sha256} for kind in ("hybrid", "serial")},
           "comparator": {"length_scale": scenario.length_scale,
                          "mass_exponent": scenario.mass_exponent,
                          "min_joint_limit_margin_deg": min(margins),
                          "limit_margin_deg": LIMIT_MARGIN_DEG,
                          "near_limits": bool(min(margins) < LIMIT_MARGIN_DEG)}}
    if rows is not None:
        out["sensitivity"] = rows
        out["paper_comparator"] = run.get("paper_comparator")
        out["drives"]["serial_sized_gear_ratio"] = list(run["sized_gear_ratio"])
        out["comparator_grid"] = [{key: g[key] for key in ("length_scale", "platform",
                                                            "min_joint_limit_margin_deg",
                                                            "near_limits")}
                                  for g in run.get("grid", [])]
    return out


def energy_table(data: dict) -> str:
    """Table III's layout: one row per step (mechanical and the drive model), the totals and
    the savings."""
    lines = [f"Consumed energy (J), scenario '{data['scenario']}': {data['like_with_like']}",
             f"{'':>17} {'mechanical':>21} {'drives (electrical)':>21}",
             f"{'step':>7} {'kind':>9} {'hybrid':>10} {'serial':>10} {'hybrid':>10} {'serial':>10}"]
    for s in data["steps"]:
        lines.append(f"{s['name']:>7} {s['kind']:>9} {s['hybrid_J']:10.4f} {s['serial_J']:10.4f} "
                     f"{s['hybrid_electrical_J']:10.2f} {s['serial_electrical_J']:10.2f}")
    t = data["total"]
    lines.append(f"{'TOTAL':>7} {'':>9} {t['hybrid_J']:10.4f} {t['serial_J']:10.4f} "
                 f"{t['hybrid_electrical_J']:10.2f} {t['serial_electrical_J']:10.2f}")
    lines.append(f"saving: mechanical {data['saving']:.1f} % (the paper's Table III: 45.8 %), "
                 f"drives {data['saving_electrical']:.1f} %, drives on a shared bus "
                 f"{data['saving_bus']:.1f} %")
    c = data["comparator"]
    if c["near_limits"]:
        lines.append(f"FLAG: the comparator's plan comes within {c['min_joint_limit_margin_deg']:.2f} "
                     f"deg of a joint limit (margin {c['limit_margin_deg']:g} deg)")
    if "sensitivity" in data:
        lines += ["", "Sensitivity of the saving (one assumption changed per row; mechanical, "
                  "then drives):",
                  f"{'hybrid':>9} {'serial':>9} {'saving':>7} {'hybrid':>9} {'serial':>9} "
                  f"{'saving':>7}  assumption"]
        for r in data["sensitivity"]:
            lines.append(f"{r['hybrid_J']:9.1f} {r['serial_J']:9.1f} {r['saving']:6.1f}% "
                         f"{r['hybrid_electrical_J']:9.1f} {r['serial_electrical_J']:9.1f} "
                         f"{r['saving_electrical']:6.1f}%  {r['assumption']}")
        p = data.get("paper_comparator")
        if p and p.get("found"):
            lines.append(f"what the paper's serial robot must have been (weld ratio {p['ratio']:g}): "
                         f"links 1-4 x {p['mass_factor']:.3g} in mass (k = {p['mass_exponent']:.2f}"
                         f" at s = {p['length_scale']:g}), "
                         + ", ".join(f"{m:.1f}" for m in p["link_masses_kg"]) + " kg")
    return "\n".join(lines)


def energy_verdict(data: dict) -> str:
    """The verdict on the paper's 46 % claim from ``hybrid8 energy --json`` data with the
    sensitivity rows: one paragraph that the README and the notebook state word for word."""
    mech = [r["saving"] for r in data["sensitivity"]]
    elec = [r["saving_electrical"] for r in data["sensitivity"]]
    holds = data["saving"] >= 45.8 and min(mech) > 0
    w, p = data["welds"], data["paper_comparator"]
    text = (f"Energy saving: {'holds' if holds else 'not reproduced as 46 %'}. Over the paper's "
            f"{len(data['steps'])} steps the hybrid consumes {data['total']['hybrid_J']:.1f} J, "
            f"the comparator {data['total']['serial_J']:.1f} J: {data['saving']:.1f} % less "
            f"(mechanical); {min(mech):.1f} % to {max(mech):.1f} % across the sensitivity rows, "
            f"{min(elec):.1f} % to {max(elec):.1f} % with the drive model. The welds' ratio is "
            f"{w['ratio']:.3f}")
    if p and p.get("found"):
        text += (f" (the paper's 0.055 needs links 1-4 {p['mass_factor']:.2f} times heavier)")
    return text + "."


def robot_texts(scenario) -> dict:
    """The texts of the scenario's two robot files (``hybrid``, ``serial``; the embedded robot's
    for no hybrid file)."""
    from ..robot import default_robot_text
    hybrid = (scenario.hybrid_robot.read_text(encoding="utf-8") if scenario.hybrid_robot
              else default_robot_text())
    return {"hybrid": hybrid, "serial": scenario.serial_robot.read_text(encoding="utf-8")}


def save_files(run, texts: dict, data: dict | None = None) -> dict:
    """The files of ``--save``: each robot's file (``texts``: kind -> robot-file text), each
    step's joint trajectory with all rates (``hybrid8 id`` input, the robot recorded) and, with
    ``data`` (the JSON), ``drives.json``: the drive parameters, the formula, the driven and
    braked axes per step (what recomputes the electrical energy from the torques)."""
    import json
    files = {}
    if data is not None:
        record = dict(data["drives"], steps=[{key: s[key] for key in (
            "name", "hybrid_braked", "serial_braked")} for s in data["steps"]])
        files["drives.json"] = json.dumps(record, indent=2) + "\n"
    for g in run.get("grid", []):
        folder = f"serial_s{g['length_scale']:g}"
        files[f"{folder}/robot.toml"] = g["text"]
        for i, step in enumerate(g["steps"], 1):
            files[f"{folder}/step_{i:02d}.csv"] = joints_csv_text(
                step["t"], step["q"], step["dq"], step["ddq"], robot=g["robot"],
                comment=f"hybrid8 energy: comparator '{g['robot'].name}', step {step['name']} "
                        f"({step['kind']}); rad, rad/s, rad/s^2")
    for kind in ("hybrid", "serial"):
        files[f"{kind}/robot.toml"] = texts[kind]
        for i, step in enumerate(run[f"{kind}_steps"], 1):
            files[f"{kind}/step_{i:02d}.csv"] = joints_csv_text(
                step["t"], step["q"], step["dq"], step["ddq"], robot=run[kind],
                comment=f"hybrid8 energy: {kind} robot '{run[kind].name}', step {step['name']} "
                        f"({step['kind']}); rad, rad/s, rad/s^2")
    return files

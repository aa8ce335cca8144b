"""The exported robot in MuJoCo and Pinocchio (hybrid8 export, docs/export.md).

MuJoCo builds its own equations of motion from the MJCF's bodies and its loop-closure
constraints, Pinocchio from the URDF's: both are independent of hybrid8's derivations (the
Newton-Euler arm, the lumped Lagrange model of the parallel robot). The checks:
- at hybrid8's states, MuJoCo's tool site and Pinocchio's tool frame are hybrid8's FK and the
  loops close to round-off; Pinocchio's RNEA of the arm is hybrid8's ``serial_rnea``;
- the closed chain's inverse dynamics: MuJoCo's unconstrained inverse dynamics of the tree,
  reduced to the actuators by the loop closures' Jacobian (the ideal constraint forces), equals
  ``inverse_dynamics`` along a planned seam played ten times faster and along random
  trajectories; its ideal constrained forward dynamics equals ``forward_dynamics``;
- a planned seam simulated in MuJoCo (soft loop constraints) driven by hybrid8's feed-forward
  torques plus a weak PD tracks the tool point far better than the PD alone;
- the committed exports of the embedded robot are what ``hybrid8 export`` writes; the command
  line's refusals; ``hybrid8 show``'s pictures and their geometry.
Robots: the paper's and the skewed one of test_rnea.py (products of inertia, centres of mass off
every axis, tilted gravity), which checks the files' inertia and gravity conventions.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import hybrid8
from hybrid8.app import export as ex
from hybrid8.app.cli import main
from hybrid8.robot import load_robot
from test_coupled_dynamics import whole_trajectories
from test_rnea import CUSTOM_ROBOT

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

ROOT = Path(__file__).resolve().parent.parent
SEAM = ROOT / "validate" / "data" / "seam_short.csv"
COMMITTED = {"mjcf": ROOT / "docs" / "examples" / "paper.xml",
             "urdf": ROOT / "docs" / "examples" / "paper.urdf"}


@pytest.fixture(scope="module")
def model():
    return hybrid8.model()


@pytest.fixture(scope="module")
def skewed():
    """A robot with products of inertia, centres of mass off every axis, tilted gravity: a
    Model holding only the generated functions these tests call, rendered in memory from the
    derivations (15 s; the whole code through the disk cache would cost 30-60 s more)."""
    from hybrid8.app.model import Model
    from hybrid8.dynamics import dynamics_programs
    from hybrid8.generator import runtime
    from hybrid8.kinematics import kinematics_programs
    robot = load_robot(text=CUSTOM_ROBOT)
    kinematics = runtime.numpy_module(robot, "kinematics", programs=[
        p for p in kinematics_programs(robot) if p.name in ("parallel_fk", "fk")])
    dynamics = runtime.numpy_module(robot, "dynamics", programs=[
        p for p in dynamics_programs(robot)
        if p.name in ("serial_rnea", "platform_motion", "inverse_dynamics", "mass_matrix",
                      "forward_dynamics")])
    return Model(robot=robot, kinematics=kinematics, dynamics=dynamics, backend="numpy",
                 origin="rendered in memory")


@pytest.fixture(scope="module", params=["paper", "skewed"])
def any_model(request, model, skewed):
    return model if request.param == "paper" else skewed


def _mujoco(model):
    m = mujoco.MjModel.from_xml_string(hybrid8.export_robot(model, "mjcf").text)
    return m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def moving(model):
    """The short seam planned with the moving platform: (t, q, dq, ddq)."""
    r = hybrid8.plan(model, SEAM, strategy="moving")
    return r.t, r.q, r.dq, r.ddq


def _states(model, count=12, seed=3):
    """Random states within the joint limits where the robot assembles (both modes)."""
    rng = np.random.default_rng(seed)
    lim = np.radians(model.limits_deg)
    out = []
    while len(out) < count:
        q = rng.uniform(lim[:, 0], lim[:, 1])
        mode = 1 if len(out) % 2 == 0 else -1
        _, status = model.kinematics.parallel_fk(q[:3], mode)
        if int(status) == 0:
            out.append((q, mode))
    return out


def _loop_residual(m, d) -> float:
    return max(float(np.linalg.norm(d.site(f"rod{i}_end").xpos - d.site(f"platform_joint{i}").xpos))
               for i in (1, 2, 3))


def test_mjcf_structure(any_model):
    model = any_model
    m, _ = _mujoco(model)
    robot = model.robot
    assert m.nu == 8 and m.neq == 3 and m.nq == m.nv == 17
    assert [m.actuator(k).name for k in range(m.nu)] == list(ex.ACTUATED)
    for k, name in enumerate(ex.ACTUATED):
        assert m.actuator(k).trnid[0] == m.joint(name).id
        assert np.allclose(np.degrees(m.joint(name).range), model.limits_deg[k], rtol=0, atol=1e-12)
    passive = [m.joint(k).name for k in range(m.njnt) if m.joint(k).name not in ex.ACTUATED]
    assert len(passive) == 9 and not any(m.joint(name).limited for name in passive)
    assert all(m.eq(k).type == mujoco.mjtEq.mjEQ_CONNECT for k in range(3))
    total = robot.parallel.m_p + 3 * (robot.parallel.m_a + 2 * robot.parallel.m_b) \
        + sum(link.mass for link in robot.serial.links)
    assert math.isclose(float(m.body_mass.sum()), total, rel_tol=1e-14)
    assert np.allclose(m.opt.gravity, robot.gravity)


def test_mujoco_fk_and_loop_closure(any_model):
    """At hybrid8's states (random, both assembly modes, and the keyframe), MuJoCo's tool site
    is hybrid8's tool pose and the loops close to round-off."""
    model = any_model
    m, d = _mujoco(model)
    worst_pose = worst_loop = 0.0
    for q, mode in _states(model):
        state = hybrid8.mujoco_qpos(model, q[:3], q[3:], mode)
        d.qpos[:] = state.qpos
        mujoco.mj_kinematics(m, d)
        p, T, status = model.kinematics.fk(q[:3], q[3:], mode)
        assert int(status) == 0
        worst_pose = max(worst_pose, np.abs(d.site("tool").xpos - T[:3, 3]).max(),
                         np.abs(d.site("tool").xmat.reshape(3, 3) - T[:3, :3]).max())
        worst_loop = max(worst_loop, _loop_residual(m, d))
        assert np.abs(d.body("platform").xpos - p).max() < 1e-14
    print(f"\n{model.robot.name}: MuJoCo tool site vs fk {worst_pose:.1e}, loop closure {worst_loop:.1e} m")
    assert worst_pose < 1e-13 and worst_loop < 1e-13, (worst_pose, worst_loop)
    if model.robot.name == "paper":
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        mujoco.mj_forward(m, d)
        assert _loop_residual(m, d) < 1e-13
        assert d.nefc == 9 and np.abs(d.efc_pos[:d.nefc]).max() < 1e-13   # MuJoCo's residual
    else:                       # the paper's example lies outside the skewed robot's limits
        assert m.nkey == 0


def test_mujoco_qpos_refuses_bad_states(model):
    with pytest.raises(ex.ExportError, match="does not assemble"):
        hybrid8.mujoco_qpos(model, np.radians([0, 0, 180.]), np.zeros(5))
    with pytest.raises(ex.ExportError, match="theta: expected 5 finite"):
        hybrid8.mujoco_qpos(model, np.zeros(3), [0.0, 0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ex.ExportError, match="phi: expected 3"):
        hybrid8.mujoco_qpos(model, np.zeros(2), np.zeros(5))
    with pytest.raises(ex.ExportError, match="mode"):
        hybrid8.mujoco_qpos(model, np.radians([70, 85, 65.]), np.zeros(5), mode=0)
    with pytest.raises(ex.ExportError, match="format"):
        hybrid8.export_robot(model, "sdf")


def _pinocchio(model, tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(hybrid8.export_robot(model, "urdf").text)
    pm = pin.buildModelFromUrdf(str(path))
    pm.gravity.linear = np.array(model.robot.gravity)  # URDF has no gravity: stated in its comment
    return pm, pm.createData()


def test_pinocchio_urdf_fk_and_rnea(any_model, tmp_path):
    """Pinocchio's model of the URDF: the tool frame is hybrid8's FK, the open loops' ends meet
    at hybrid8's states, and RNEA's arm torques are hybrid8's serial_rnea on the accelerating
    platform (the leg joints are other branches of the tree)."""
    model = any_model
    pm, pd = _pinocchio(model, tmp_path)
    assert pm.nq == pm.nv == 17
    names = list(pm.names)[1:]
    rng = np.random.default_rng(5)
    worst_fk = worst_loop = worst_tau = 0.0
    for q, mode in _states(model, count=8, seed=11):
        state = hybrid8.mujoco_qpos(model, q[:3], q[3:], mode)
        assert names == list(state.names)
        pin.framesForwardKinematics(pm, pd, state.qpos)
        _, T, _ = model.kinematics.fk(q[:3], q[3:], mode)
        tool = pd.oMf[pm.getFrameId("tool")]
        worst_fk = max(worst_fk, np.abs(tool.translation - T[:3, 3]).max(),
                       np.abs(tool.rotation - T[:3, :3]).max())
        for i in (1, 2, 3):
            gap = pd.oMf[pm.getFrameId(f"rod{i}_end")].translation \
                - pd.oMf[pm.getFrameId(f"platform_joint{i}")].translation
            worst_loop = max(worst_loop, np.abs(gap).max())
        v, a = rng.normal(size=17), rng.normal(size=17)
        tau = pin.rnea(pm, pd, state.qpos, v, a)
        arm = [names.index(f"theta{k}") for k in range(1, 6)]
        slides = [names.index(f"platform_{x}") for x in "xyz"]
        ref, f_base, status = model.dynamics.serial_rnea(q[3:], v[arm], a[arm], a[slides])
        assert int(status) == 0
        worst_tau = max(worst_tau, np.abs(tau[arm] - ref).max() / max(1.0, np.abs(ref).max()))
    print(f"\n{model.robot.name}: Pinocchio tool frame vs fk {worst_fk:.1e}, open loops' ends "
          f"{worst_loop:.1e} m, arm rnea vs serial_rnea {worst_tau:.1e} relative")
    assert worst_fk < 1e-13 and worst_loop < 1e-13 and worst_tau < 1e-12, (worst_fk, worst_loop, worst_tau)
    text = hybrid8.export_robot(model, "urdf").text
    for i in (1, 2, 3):                                 # the loops are stated, not dropped
        assert f"leg{i}_loop: rod{i} ({model.robot.parallel.b!r} 0 0) = platform (" in text


def _constraint_jacobians(m, d):
    """(9, nv) the loop closures' Jacobian (rod end minus platform joint) and its time derivative."""
    J, Jdot = np.zeros((9, m.nv)), np.zeros((9, m.nv))
    for i in range(3):
        for sign, name in ((1.0, f"rod{i + 1}_end"), (-1.0, f"platform_joint{i + 1}")):
            site = m.site(name).id
            jac, jacdot = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jac, None, site)
            mujoco.mj_jacDot(m, d, jacdot, None, d.site_xpos[site], m.site_bodyid[site])
            J[3 * i:3 * i + 3] += sign * jac
            Jdot[3 * i:3 * i + 3] += sign * jacdot
    return J, Jdot


def mujoco_inverse_dynamics(model, m, d, q, dq, ddq):
    """(n, 8) actuator torques and (n, 3) platform velocities by MuJoCo for hybrid8's states
    q, dq, ddq (n, 8): M a + c of the 17-joint tree (``mj_inverse`` with the constraints off),
    the passive rates and accelerations from the loops' Jacobian (J v = 0, J a + Jdot v = 0),
    then M a + c = S^T tau + J^T lambda solved for the 8 actuator torques and the 9 ideal
    constraint forces."""
    act = [m.joint(name).dofadr[0] for name in ex.ACTUATED]
    passive = [k for k in range(m.nv) if k not in act]
    slides = [m.joint(f"platform_{x}").dofadr[0] for x in "xyz"]
    select = np.zeros((8, m.nv))
    select[range(8), act] = 1.0
    off = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    tau, dp = np.zeros((len(q), 8)), np.zeros((len(q), 3))
    for k in range(len(q)):
        d.qpos[:] = hybrid8.mujoco_qpos(model, q[k, :3], q[k, 3:]).qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        J, _ = _constraint_jacobians(m, d)
        v = np.zeros(m.nv)
        v[act] = dq[k]
        v[passive] = -np.linalg.solve(J[:, passive], J[:, act] @ dq[k])
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        J, Jdot = _constraint_jacobians(m, d)
        a = np.zeros(m.nv)
        a[act] = ddq[k]
        a[passive] = -np.linalg.solve(J[:, passive], J[:, act] @ ddq[k] + Jdot @ v)
        d.qacc[:] = a
        m.opt.disableflags |= off
        try:
            mujoco.mj_inverse(m, d)
        finally:
            m.opt.disableflags &= ~off
        tau[k] = np.linalg.solve(np.hstack([select.T, J.T]), d.qfrc_inverse)[:8]
        dp[k] = v[slides]
    return tau, dp


#: the agreement of MuJoCo's and hybrid8's closed-chain torques, relative to the largest
#: torque: the difference comes from the rods' axial moments (AXIAL_FRACTION of their
#: transverse moment, absent from the lumped model) and scales with them: 1.6e-10 at 1e-6,
#: 1.6e-13 at 1e-9 (measured on the paper robot's fast seam)
ID_TOL = 1e-9


def _compare_inverse_dynamics(model, tau_ref, q, dq, ddq, label):
    """MuJoCo's torques for the states (q, dq, ddq) against hybrid8's ``tau_ref``."""
    m, d = _mujoco(model)
    _, dp_ref, _, status = model.dynamics.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])
    tau, dp = mujoco_inverse_dynamics(model, m, d, q, dq, ddq)
    worst, peak = np.abs(tau - tau_ref).max(), np.abs(tau_ref).max()
    print(f"\n{label}: max |MuJoCo - hybrid8| = {worst:.3e} N m (peak torque {peak:.1f} N m, "
          f"{len(q)} states); platform velocity {np.abs(dp - dp_ref).max():.1e} m/s")
    assert worst < ID_TOL * peak and np.abs(dp - dp_ref).max() < 1e-12 * max(1.0, np.abs(dp_ref).max())


def test_closed_chain_inverse_dynamics(model, moving):
    """MuJoCo's inverse dynamics of the constrained model, reduced to the actuators, against
    hybrid8's ``inverse_dynamics`` along the moving-platform seam played 10x faster (peak
    accelerations x100). MuJoCo's soft-constraint solver does not enter (the ideal constraint
    forces replace it): the agreement is limited by round-off and the rods' axial moments
    (:data:`ID_TOL`)."""
    t, q, dq, ddq = moving
    scale = 0.1
    index = slice(0, len(q), 5)
    t, q, dq, ddq = t[index] * scale, q[index], dq[index] / scale, ddq[index] / scale**2
    tau = hybrid8.inverse_dynamics_trajectory(model, (t, q, dq, ddq)).tau     # `hybrid8 id`'s
    _compare_inverse_dynamics(model, tau, q, dq, ddq, "closed-chain inverse dynamics, fast seam")


def test_closed_chain_inverse_dynamics_skewed(skewed):
    """The same on random trajectories of all eight joints (rates up to 1.7 rad/s, accelerations
    up to 5.6 rad/s^2) of the skewed robot: products of inertia, centres of mass off every axis,
    tilted gravity."""
    rng = np.random.default_rng(17)
    times = np.linspace(0.0, 1.0, 12)
    states = [at(times) for at in whole_trajectories(skewed.robot, skewed.dynamics, rng, 3, times)]
    for number, (q, dq, ddq) in enumerate(states):
        tau, status = skewed.dynamics.inverse_dynamics(q, dq, ddq)   # the function `id` runs
        assert (status == 0).all()
        _compare_inverse_dynamics(skewed, tau, q, dq, ddq,
                                  f"closed-chain inverse dynamics, skewed robot, trajectory {number}")


def test_closed_chain_forward_dynamics(any_model):
    """MuJoCo's ideal constrained forward dynamics against hybrid8's ``forward_dynamics``
    (the CRBA mass matrix reduced through the derived parallel Jacobian, a Cholesky solve): for
    random torques at random states, M a + J^T lambda = S^T tau - c with J a = -Jdot v (M
    column by column from ``mj_inverse``; the passive rates from J v = 0); the actuated
    accelerations compared, relative to their size. The rods' axial moments again limit the
    agreement (it scales with AXIAL_FRACTION)."""
    model = any_model
    m, d = _mujoco(model)
    act = [m.joint(name).dofadr[0] for name in ex.ACTUATED]
    passive = [k for k in range(m.nv) if k not in act]
    off = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    rng = np.random.default_rng(23)
    worst = 0.0
    states = [q for q, mode in _states(model, count=8, seed=29) if mode == model.robot.parallel.mode]
    for q in states:                     # the generated dynamics follow the file's assembly mode
        dq = rng.uniform(-1.0, 1.0, 8)
        tau = rng.uniform(-30.0, 30.0, 8)
        ddq_ref, status = model.dynamics.forward_dynamics(q, dq, tau)
        assert int(status) == 0
        d.qpos[:] = hybrid8.mujoco_qpos(model, q[:3], q[3:]).qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        J, _ = _constraint_jacobians(m, d)
        v = np.zeros(m.nv)
        v[act] = dq
        v[passive] = -np.linalg.solve(J[:, passive], J[:, act] @ dq)
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        J, Jdot = _constraint_jacobians(m, d)
        m.opt.disableflags |= off
        try:
            columns = []
            for k in range(m.nv + 1):               # c (a = 0), then c + M e_k
                d.qacc[:] = 0.0
                if k:
                    d.qacc[k - 1] = 1.0
                mujoco.mj_inverse(m, d)
                columns.append(d.qfrc_inverse.copy())
        finally:
            m.opt.disableflags &= ~off
        c = columns[0]
        M = np.array(columns[1:]).T - c[:, None]
        force = np.zeros(m.nv)
        force[act] = tau
        kkt = np.block([[M, J.T], [J, np.zeros((9, 9))]])
        a = np.linalg.solve(kkt, np.concatenate([force - c, -Jdot @ v]))[:m.nv]
        worst = max(worst, np.abs(a[act] - ddq_ref).max() / max(1.0, np.abs(ddq_ref).max()))
    print(f"\n{model.robot.name}: closed-chain forward dynamics, MuJoCo vs hybrid8 {worst:.1e} "
          f"relative ({len(states)} states)")
    assert len(states) == 4 and worst < 2e-8        # 2.5e-9 measured; 2.5e-12 at AXIAL_FRACTION 1e-9


#: the tracking experiment: seam played at this fraction of its planned duration
TRACK_SCALE = 0.15
#: the PD's bandwidth, rad/s (gains from the mass matrix's diagonal at the start: weak)
TRACK_OMEGA = 10.0


def test_tracking_feedforward_vs_pd(model, moving):
    """A planned weld seam simulated in MuJoCo (soft loop constraints, its implicit-fast
    integrator, 1 ms): hybrid8's feed-forward torques plus a weak PD (per joint k_p = M_jj w^2,
    k_d = 2 M_jj w, w = 10 rad/s) against the PD alone; the tool point's error from the plan."""
    t, q, dq, ddq = moving
    m = mujoco.MjModel.from_xml_string(hybrid8.export_robot(model, "mjcf").text)
    d = mujoco.MjData(m)
    t, dq, ddq = t * TRACK_SCALE, dq / TRACK_SCALE, ddq / TRACK_SCALE**2
    dt = m.opt.timestep
    steps = int(round(t[-1] / dt))
    ts = np.arange(steps + 1) * dt
    plan = [np.stack([np.interp(ts, t, x[:, j]) for j in range(8)], axis=1) for x in (q, dq, ddq)]
    feed, status = model.dynamics.inverse_dynamics(*plan)
    assert (status == 0).all()
    _, T_plan, _ = model.kinematics.fk(plan[0][:, :3], plan[0][:, 3:], model.robot.parallel.mode)
    inertia = np.diag(model.dynamics.mass_matrix(q[0])[0])
    kp, kd = inertia * TRACK_OMEGA**2, 2.0 * inertia * TRACK_OMEGA
    qadr = [m.joint(name).qposadr[0] for name in ex.ACTUATED]
    vadr = [m.joint(name).dofadr[0] for name in ex.ACTUATED]
    tool = m.site("tool").id

    def run(with_feed: bool):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = hybrid8.mujoco_qpos(model, q[0, :3], q[0, 3:]).qpos
        mujoco.mj_forward(m, d)
        error = loop = 0.0
        for k in range(steps):
            d.ctrl[:] = (kp * (plan[0][k] - d.qpos[qadr]) + kd * (plan[1][k] - d.qvel[vadr])
                         + (feed[k] if with_feed else 0.0))
            mujoco.mj_step(m, d)
            error = max(error, float(np.linalg.norm(d.site_xpos[tool] - T_plan[k + 1][:3, 3])))
            loop = max(loop, _loop_residual(m, d))
        return error, loop

    with_feed, loop = run(True)
    pd_alone, _ = run(False)
    print(f"\nMuJoCo tracking of the short seam in {t[-1]:.2f} s: max tool-point error "
          f"{with_feed * 1e3:.3f} mm with feed-forward + PD, {pd_alone * 1e3:.1f} mm PD alone "
          f"(ratio {with_feed / pd_alone:.2e}); max loop opening {loop * 1e6:.1f} um")
    # docs/export.md and README.md state these numbers (0.25 mm, 264 mm, 29 um)
    assert with_feed < 0.3e-3 and pd_alone > 0.2 and with_feed < 0.002 * pd_alone
    assert loop < 40e-6


def test_exports_committed_and_deterministic(model, tmp_path, capsys):
    """docs/examples/paper.{xml,urdf} are what `hybrid8 export` writes for the embedded robot
    (regenerate them with `hybrid8 export --mjcf docs/examples/paper.xml --urdf
    docs/examples/paper.urdf`)."""
    xml, urdf = tmp_path / "r.xml", tmp_path / "r.urdf"
    assert main(["export", "--mjcf", str(xml), "--urdf", str(urdf)]) == 0
    # the keyframe's passive angles come out of the NumPy kinematics (arctan2, sqrt: their last
    # bits follow NumPy's SIMD kernels, which differ between CPU kinds): equal to 1e-12 rad;
    # every other byte equal
    home = re.compile(r'<key name="home" qpos="([^"]*)"/>')
    ours, committed = xml.read_text(), COMMITTED["mjcf"].read_text()
    assert home.sub("", ours) == home.sub("", committed)
    np.testing.assert_allclose(np.array(home.search(ours)[1].split(), float),
                               np.array(home.search(committed)[1].split(), float), rtol=0, atol=1e-12)
    assert urdf.read_bytes() == COMMITTED["urdf"].read_bytes()
    assert hybrid8.export_robot(None, "mjcf").text == xml.read_text()


def test_export_cli_refusals(tmp_path, capsys):
    robot = tmp_path / "robot.toml"
    robot.write_text(hybrid8.robot.default_robot_text())
    assert main(["export"]) == 2
    assert "give --mjcf" in capsys.readouterr().err
    assert main(["export", "--robot", str(robot), "--mjcf", str(robot)]) == 2
    assert "is the robot file itself" in capsys.readouterr().err
    assert main(["export", "--mjcf", str(tmp_path / "a.xml"), "--urdf", str(tmp_path / "a.xml")]) == 2
    assert "name the same file" in capsys.readouterr().err


def test_picture_geometry_is_hybrid8s(any_model):
    """The segments `hybrid8 show` draws with matplotlib are placed by the tree's own frames
    (hybrid8.app.show.tree_frames): their tool site is hybrid8's FK and the loops close."""
    from hybrid8.app.show import tree_frames
    model = any_model
    bodies = ex.robot_tree(model.robot)
    sites = {name: body.name for body in bodies for name, _ in body.sites}
    offsets = {name: np.array(pos) for body in bodies for name, pos in body.sites}
    worst = 0.0
    for q, mode in _states(model, count=6, seed=41):
        frames = tree_frames(bodies, hybrid8.mujoco_qpos(model, q[:3], q[3:], mode).qpos)

        def at(site):
            R, o = frames[sites[site]]
            return o + R @ offsets[site]
        _, T, _ = model.kinematics.fk(q[:3], q[3:], mode)
        R5, _ = frames["link5"]
        worst = max(worst, np.abs(at("tool") - T[:3, 3]).max(), np.abs(R5 - T[:3, :3]).max(),
                    *(np.abs(at(f"rod{i}_end") - at(f"platform_joint{i}")).max() for i in (1, 2, 3)))
    assert worst < 1e-13, worst


def test_show_pictures(tmp_path, capsys):
    """`hybrid8 show` draws a pose and frames along a planned trajectory (PNG files)."""
    pytest.importorskip("matplotlib")
    png = tmp_path / "pose.png"
    assert main(["show", "--phi", "70", "85", "65", "--theta", "45", "50", "160", "60", "35",
                 "--renderer", "matplotlib", "-o", str(png)]) == 0
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    trajectory = tmp_path / "joints.csv"
    assert main(["plan", str(SEAM), "-o", str(trajectory)]) == 0
    frames = tmp_path / "frames.png"
    assert main(["show", "--trajectory", str(trajectory), "--frames", "3", "--renderer",
                 "matplotlib", "-o", str(frames)]) == 0
    assert frames.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["show", "--trajectory", str(trajectory), "--frames", "1", "-o", str(frames)]) == 2
    assert "--frames" in capsys.readouterr().err
    assert main(["show", "--phi", "0", "0", "180", "--theta", "0", "0", "0", "0", "0",
                 "-o", str(png)]) == 2
    assert "does not assemble" in capsys.readouterr().err
    assert main(["show", "--phi", "70", "85", "65", "-o", str(png)]) == 2
    assert "--theta" in capsys.readouterr().err


def test_show_with_mujoco_renderer(tmp_path):
    """MuJoCo's off-screen renderer where OpenGL works headless (EGL or OSMesa; a process of
    its own: MuJoCo picks its OpenGL platform when first imported), else skipped."""
    import subprocess
    import sys
    png = tmp_path / "pose.png"
    result = subprocess.run([sys.executable, "-m", "hybrid8", "show", "--phi", "70", "85", "65",
                             "--theta", "45", "50", "160", "60", "35", "--renderer", "mujoco",
                             "-o", str(png)], capture_output=True, text=True, timeout=120,
                            cwd=tmp_path)              # MuJoCo may write MUJOCO_LOG.TXT here
    if result.returncode == 2 and "cannot render" in result.stderr:
        pytest.skip(result.stderr.strip())
    assert result.returncode == 0 and "(mujoco)" in result.stderr, result.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

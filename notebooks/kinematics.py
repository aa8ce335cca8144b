# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Kinematics of the 8-DOF hybrid manipulator
#
# This notebook walks through the kinematics of the robot in Mohammadipanah & Zohoor, *Design
# and Analysis of a Novel 8-DOF Hybrid Manipulator* (§II–IV, Tables I–II): a Tsai 3-DOF
# translational parallel robot carrying a 5R arm. It derives nothing itself. Every equation
# shown comes from the project's derivations (`hybrid8.serial`, `hybrid8.serial_ik`,
# `hybrid8.parallel`, `hybrid8.trig`), and every number comes from the generated NumPy module
# (`generated/python/kinematics.py`), the same code that users import. The notebook shows
# the equations, proves the identities the derivation relies on, compares them with the
# paper's equations, and checks the paper's numerical example.
#
# Conventions (`docs/conventions.md`): modified (Craig) DH, radians in code, degrees only in tables
# (marked *deg*), metres. The tool axis is the tool frame's **x** axis.

# %%
import re
import time
from io import BytesIO

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Image, Markdown, Math, display

from hybrid8.dh import modified_dh, translation
from hybrid8.app.example import rebuild_example
from hybrid8.generator.runtime import numpy_module
from hybrid8.kinematics import arm_of, kinematics_programs, parallel_of
from hybrid8.parallel import ParallelRobot
from hybrid8.program import Let, Normalize, Require, Sqrt, evaluate
from hybrid8.robot import load_robot
from hybrid8.serial import SerialArm
from hybrid8.serial_ik import derive_ik5, serial_ik5_program
from hybrid8.trig import solve_cos_sin, trig_linear_coefficients

START = time.perf_counter()
robot = load_robot()                 # the paper's robot (embedded default robot file)
kin = numpy_module(robot)            # its generated NumPy kinematics
np.set_printoptions(precision=6, suppress=True)
CHECKS = {}                          # every claim this notebook proves, asserted at the end

# %% [markdown]
# A few display helpers. They only change how symbols are *printed*. The names the
# derivation gives its intermediate symbols (`cos_theta2_s0e1`, `wrist_0`, …) are shown as
# $\cos\theta_2^{[s0e1]}$, $W_x$, … (the bracket is the branch tag). In the matrices, $c_i, s_i$
# stand for $\cos\theta_i, \sin\theta_i$ and $c_{23}$ for $\cos(\theta_2+\theta_3)$.

# %%
AXES = "xyz"


def _pretty(name: str) -> str:
    """LaTeX for one of the derivation's symbol names (display only)."""
    rules = [
        (r"^(cos|sin)_(theta|phi)(\d)(?:_(.+))?$",
         lambda m: rf"\{m[1]}\{m[2]}_{{{m[3]}}}" + (rf"^{{[{m[4]}]}}" if m[4] else "")),
        (r"^wrist_(\d)$", lambda m: f"W_{AXES[int(m[1])]}"),
        (r"^wrist_sq$", lambda m: r"|W|^2"),
        (r"^unit_axis_(\d)$", lambda m: rf"\hat u_{AXES[int(m[1])]}"),
        (r"^axis_norm$", lambda m: r"|u|"),
        (r"^axis3_(\d)_(.+)$", lambda m: rf"v_{AXES[int(m[1])]}^{{[{m[2]}]}}"),
        (r"^root_(theta|phi)(\d)(?:_(.+))?$",
         lambda m: rf"D_{{\{m[1]}_{m[2]}}}" + (rf"^{{[{m[3]}]}}" if m[3] else "")),
        (r"^det_theta2_(.+)$", lambda m: rf"\Delta_{{\theta_2}}^{{[{m[1]}]}}"),
        (r"^inv_r2_(\w+?)(\d)$", lambda m: rf"R^{{-2}}_{{\{m[1]}_{m[2]}}}"),
        (r"^r2_(\w+?)(\d)$", lambda m: rf"R^{{2}}_{{\{m[1]}_{m[2]}}}"),
        (r"^(cos|sin)_x_(\d)$", lambda m: rf"\{m[1]} x^{{[{m[2]}]}}"),
        (r"^root_x$", lambda m: "D"),
        (r"^edge([23])_([xyz])$", lambda m: f"e_{{{m[1]},{m[2]}}}"),
        (r"^normal_fk_([xyz])$", lambda m: f"d_{m[1]}"),
        (r"^normal_sq$", lambda m: "|d|^2"),
        (r"^inv_normal_sq$", lambda m: "|d|^{-2}"),
        (r"^edge([23])_weight$", lambda m: f"w_{m[1]}"),
        (r"^towards_edge([23])_([xyz])$", lambda m: f"n_{{{m[1]},{m[2]}}}"),
        (r"^circumcentre_([xyz])$", lambda m: f"v_{{c,{m[1]}}}"),
        (r"^circumradius_sq$", lambda m: "|v_c|^2"),
        (r"^root_fk$", lambda m: r"D_{\mathrm{fk}}"),
        (r"^line_t$", lambda m: "t"),
        (r"^platform_([xyz])$", lambda m: f"{m[1].upper()}_p"),
        (r"^mode$", lambda m: r"\mathrm{mode}"),
        (r"^r2_x$", lambda m: "R^2"),
        (r"^inv_r2_x$", lambda m: "R^{-2}"),
    ]
    for pattern, make in rules:
        m = re.match(pattern, name)
        if m:
            return make(m)
    return sp.latex(sp.Symbol(name))


def L(expr) -> str:
    """LaTeX of an expression with the derivation's symbols pretty-printed."""
    expr = sp.sympify(expr)
    names = {s: _pretty(s.name) for s in expr.free_symbols if isinstance(s, sp.Symbol)}
    return sp.latex(expr, symbol_names=names).replace(r"\operatorname{atan}_{2}", r"\operatorname{atan2}")


def show_angles(index_and_joint):
    """Display the angle expressions that derive_ik5 returned for (branch, joint) pairs, with
    its shortcuts angle_plus_pi(x) = x + pi and pi_minus_angle(x) = pi - x (wrapped to
    (-pi, pi]) written out."""
    def written_out(e):
        return e.replace(
            lambda f: getattr(f.func, "__name__", "") in ("angle_plus_pi", "pi_minus_angle"),
            lambda f: (sp.Add(f.args[0], sp.pi, evaluate=False) if f.func.__name__ == "angle_plus_pi"
                       else sp.Add(sp.pi, -f.args[0], evaluate=False)))
    for branch, joint in index_and_joint:
        display(Math(rf"\theta_{joint + 1}\ \text{{(branch {branch})}} = "
                     + L(written_out(sp.sympify(ik_thetas[branch][joint])))))


def short(expr, theta):
    """cos/sin of the joint angles (and of theta2 + theta3) as c_i, s_i: display only."""
    t1, t2, t3, t4, t5 = theta
    subs = {sp.cos(t2 + t3): sp.Symbol("c_{23}"), sp.sin(t2 + t3): sp.Symbol("s_{23}")}
    for i, t in enumerate(theta, start=1):
        subs[sp.cos(t)] = sp.Symbol(f"c_{i}")
        subs[sp.sin(t)] = sp.Symbol(f"s_{i}")
    return sp.sympify(expr).xreplace(subs)


def show(lhs: str, rhs, note: str = ""):
    display(Math(f"{lhs} = {L(rhs) if not isinstance(rhs, str) else rhs}"
                 + (rf"\qquad\text{{{note}}}" if note else "")))


def step_latex(step) -> str:
    if isinstance(step, Let):
        return f"{L(step.symbol)} = {L(step.expr)}"
    if isinstance(step, Sqrt):
        return rf"{L(step.symbol)} = \sqrt{{{L(step.arg)}}}"
    if isinstance(step, Normalize):
        x, y = L(step.x), L(step.y)
        return (rf"\left({L(step.cos)},\ {L(step.sin)}\right) = "
                rf"\frac{{\left({x},\ {y}\right)}}{{\left|\left({x},\ {y}\right)\right|}}")
    if isinstance(step, Require):
        return rf"{L(step.expr)} \neq 0"
    return str(step)


def step_names(step):
    if isinstance(step, Normalize):
        return [step.cos.name, step.sin.name]
    if isinstance(step, (Let, Sqrt)):
        return [step.symbol.name]
    return []


def show_steps(steps, pattern: str):
    """Display the derivation's steps whose defined symbol's name matches ``pattern``."""
    for step in steps:
        if any(re.fullmatch(pattern, n) for n in step_names(step)):
            display(Math(step_latex(step)))


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    display(Markdown("\n".join(lines)))


def deg(values, digits=4):
    return ", ".join(f"{v:.{digits}f}" for v in np.degrees(np.atleast_1d(values)))


# %% [markdown]
# ## 1. The serial arm: DH table and link transforms
#
# `SerialArm()` keeps the lengths $L_1, L_2, L_3$ as symbols. Its DH table is the paper's
# Table I; row 6 is the fixed tool frame.

# %%
arm = SerialArm()
md_table(["i", r"$\alpha_{i-1}$", r"$a_{i-1}$", r"$d_i$", r"$\theta_i$"],
         [[i, f"${sp.latex(al)}$", f"${sp.latex(a)}$", f"${sp.latex(d)}$", f"${sp.latex(t)}$"]
          for i, (al, a, d, t) in enumerate(arm.dh_table, start=1)])

# %% [markdown]
# `modified_dh(alpha, a, d, theta)` $= \mathrm{Rot}_x(\alpha_{i-1})\,\mathrm{Trans}_x(a_{i-1})\,
# \mathrm{Rot}_z(\theta_i)\,\mathrm{Trans}_z(d_i)$, which gives the six link transforms
# ${}^{i-1}T_i$:

# %%
for i, T in enumerate(arm.link_transforms, start=1):
    assert T == modified_dh(*arm.dh_table[i - 1])
    show(rf"{{}}^{{{i - 1}}}T_{{{i}}}", short(T, arm.theta))

# %% [markdown]
# The tool point is the wrist centre $W$ (origin of frames 4 and 5) moved by the tool offset
# along the tool axis $\hat x_6$ (first column of ${}^0R_6$):
# $P = W(\theta_1,\theta_2,\theta_3) + L_3\,\hat x_6$. The paper's eq. 5 has the same structure:
# it writes $\tilde P = P - L_3\,(r_{11}, r_{21}, r_{31})$. Below are $W$ and $\hat x_6$ as
# `SerialArm.frames` gives them, and a SymPy proof that the tool position equals
# $W + L_3 \hat x_6$ identically.

# %%
T06 = arm.tool_pose
W_sym = arm.frames[4][:3, 3]
x6 = T06[:3, 0]
show("W", short(W_sym.applyfunc(sp.trigsimp), arm.theta))
show(r"\hat x_6", short(x6.applyfunc(sp.trigsimp), arm.theta))
show(r"\text{tool offset}", arm.tool_offset, "(read off the pure translation T56)")
CHECKS["tool point = W + L3 x6"] = (
    sp.expand(T06[:3, 3] - (W_sym + arm.tool_offset * x6)) == sp.zeros(3, 1))
print("P - (W + L3 x6) expands to zero:", CHECKS["tool point = W + L3 x6"])

# %% [markdown]
# **Paper eq. 3.** The platform only translates, so the tool pose in the ground frame is
# ${}^{\tilde 0}T_6 = \mathrm{Trans}(X_p, Y_p, Z_p + L_0)\;{}^0T_6$. Its rotation is the
# arm's and its position is $P + (X_p, Y_p, Z_p + L_0)$, which is the structure of eq. 3.
# Eq. 3 prints $r_{12}$ in row 2, column 1, where $r_{21}$ belongs. Eq. 4 prints $r_{21}$
# there, and the two elements differ in general, as the numbers at the paper's example show:

# %%
Xp, Yp, Zp, L0 = sp.symbols("X_p Y_p Z_p L_0", real=True)
T_ground = translation(Xp, Yp, Zp + L0) * T06
CHECKS["eq. 3: rotation unchanged"] = T_ground[:3, :3] == T06[:3, :3]
CHECKS["eq. 3: position = P + p + L0 z"] = sp.expand(
    T_ground[:3, 3] - T06[:3, 3] - sp.Matrix([Xp, Yp, Zp + L0])) == sp.zeros(3, 1)
print("rotation unchanged:", CHECKS["eq. 3: rotation unchanged"],
      "| position = P + (X_p, Y_p, Z_p + L0):", CHECKS["eq. 3: position = P + p + L0 z"])

DIRECT_PHI = np.radians([70.0, 85.0, 65.0])               # the paper's §IV direct data
DIRECT_THETA = np.radians([45.0, 50.0, 160.0, 60.0, 35.0])
p_ex, T_ex, status = kin.fk(DIRECT_PHI, DIRECT_THETA, robot.parallel.mode)
assert status == 0
print(f"at the example: r21 = {T_ex[1, 0]:+.6f}, r12 = {T_ex[0, 1]:+.6f} -> eq. 3's r12 in "
      "row 2 would be wrong")
print("example: platform p =", p_ex, " m\ntool pose in the ground frame:\n", T_ex)

# %% [markdown]
# The symbolic chain and the generated code agree at the example: ${}^{\tilde 0}T_6$ is
# evaluated with SymPy's `lambdify` on the symbolic product above, and compared with the
# output of the generated `fk`.

# %%
geometry = {arm.L1: robot.serial.L1, arm.L2: robot.serial.L2, arm.L3: robot.serial.L3,
            L0: robot.serial.L0}
T_sym_num = sp.lambdify([arm.theta, (Xp, Yp, Zp)], T_ground.xreplace(geometry), "numpy")
diff = np.abs(np.array(T_sym_num(DIRECT_THETA, p_ex), dtype=float) - T_ex).max()
CHECKS["SymPy chain = generated fk at the example"] = diff < 1e-12
print(f"max |T_sympy - T_generated| = {diff:.1e}")

# %% [markdown]
# The geometric Jacobian (`SerialArm.jacobian`, 6×5: linear velocity of the tool point on
# rows 1–3, angular velocity on rows 4–6) has column $i$ equal to
# $(\hat z_i \times (P - o_i),\ \hat z_i)$. Joint 1 turns about the base z axis, so its column is
# $(-P_y, P_x, 0, 0, 0, 1)$:

# %%
Px_, Py_ = T06[0, 3], T06[1, 3]
CHECKS["Jacobian column 1 = (-P_y, P_x, 0, 0, 0, 1)"] = (
    arm.jacobian[:, 0] - sp.Matrix([-Py_, Px_, 0, 0, 0, 1])).applyfunc(sp.expand) == sp.zeros(6, 1)
display(Math(r"J_{:,1} = \left(-P_y,\ P_x,\ 0,\ 0,\ 0,\ 1\right)^T \quad\text{"
             + ("holds" if CHECKS["Jacobian column 1 = (-P_y, P_x, 0, 0, 0, 1)"] else "FAILS")
             + r" identically}"))
# The generated serial_jacobian against central differences of the generated serial_fk.
rng = np.random.default_rng(8)
theta_r = rng.uniform(-2.0, 2.0, 5)
J = kin.serial_jacobian(theta_r)
eps = 1e-6
fd = np.zeros((6, 5))
for j in range(5):
    d = np.zeros(5)
    d[j] = eps
    Tp, Tm = kin.serial_fk(theta_r + d), kin.serial_fk(theta_r - d)
    fd[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
    W_skew = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ kin.serial_fk(theta_r)[:3, :3].T
    fd[3:, j] = [W_skew[2, 1], W_skew[0, 2], W_skew[1, 0]]
CHECKS["serial Jacobian = finite differences"] = np.abs(J - fd).max() < 1e-7
print(f"max |J - finite differences| = {np.abs(J - fd).max():.1e}")

# %% [markdown]
# ## 2. Inverse kinematics of the arm, step by step
#
# The task of a 5-DOF arm with a symmetric tool (a welding torch) is 5-D: a tool point $P$ and
# a unit tool axis $u$ (the tool frame's x axis), both in the arm's base frame.
# `derive_ik5(arm, point, axis, steps)` appends the steps of the closed-form solution to
# `steps`, with every equation obtained from the symbolic chain above. We call it on symbols
# and display what it produces.

# %%
P = sp.Matrix(sp.symbols("P_x P_y P_z", real=True))
U = sp.Matrix(sp.symbols("u_x u_y u_z", real=True))
ik_steps = []
ik_thetas, _ = derive_ik5(arm, list(P), list(U), ik_steps)
print(f"{len(ik_steps)} steps for 8 branches; branch index = shoulder + 2 elbow + 4 wrist")

# %% [markdown]
# **Step 1: the wrist centre.** $T_{56}$ is a pure translation along $x_5$, so
# $W = P - L_3\,\hat u$ (the paper's eq. 5, $\tilde P$):

# %%
show_steps(ik_steps, r"unit_axis_\d|wrist_\d")

# %% [markdown]
# **Step 2: $\theta_1$.** Seen from frame 1, the wrist centre has no $y$ component
# (`SerialArm.wrist_in_frame1`, a function of $\theta_2, \theta_3$ only):

# %%
show(r"{}^{1}W", short(arm.wrist_in_frame1, arm.theta))
W = sp.Matrix(sp.symbols("W_x W_y W_z", real=True))
frame1_y = (arm.link_transforms[0][:3, :3].T * W)[1]
display(Math(rf"\left(\mathrm{{Rot}}_z(\theta_1)^T W\right)_y = {L(frame1_y)} = 0"))

# %% [markdown]
# This is the paper's eq. 8, $-S_1\tilde P_x + C_1\tilde P_y = 0$. It is an equation
# $A\cos\theta_1 + B\sin\theta_1 = C$ with $C = 0$: $(\cos\theta_1, \sin\theta_1)$ is the
# direction of $(W_x, W_y)$ or its opposite. Branch 0 puts the wrist in front of the shoulder;
# branch 1 is $\theta_1 + \pi$ (eqs. 9–10). `direction` divides $(W_x, W_y)$ by
# $(|W_x| + |W_y|)/2$ before squaring, so the direction is exact however close the wrist centre
# comes to joint 1's axis; exactly on it ($W_x = W_y = 0$) the singular rule gives
# $\theta_1 = 0$ (branch 0) and $\pi$ (branch 1), and every solution is still exact:

# %%
show_steps(ik_steps, r"theta1_(scale|inv_scale|xs|ys|norm)|(cos|sin)_theta1")
show_angles([(0, 0), (1, 0)])

# %% [markdown]
# **Step 3: $\theta_3$.** $|W|^2$ depends only on $\theta_3$. SymPy proves
# $|W|^2 = L_1^2 + L_2^2 + 2L_1L_2\sin\theta_3$ from `wrist_in_frame1`:

# %%
t3 = arm.theta[2]
reach = sp.trigsimp(sp.expand(sum(e**2 for e in arm.wrist_in_frame1)))
claim = arm.L1**2 + arm.L2**2 + 2 * arm.L1 * arm.L2 * sp.sin(t3)
show(r"|W|^2", reach)
CHECKS["|W|^2 = L1^2 + L2^2 + 2 L1 L2 sin(theta3)"] = sp.simplify(reach - claim) == 0
print("|W|^2 - (L1^2 + L2^2 + 2 L1 L2 sin theta3) simplifies to 0:",
      CHECKS["|W|^2 = L1^2 + L2^2 + 2 L1 L2 sin(theta3)"])

# %% [markdown]
# Here $B = 2L_1L_2$ and $A = 0$, so the derivation takes the plain-sine form. The two elbow
# branches differ in the sign of $\cos\theta_3$ (elbow 0: $\cos\theta_3 \ge 0$, in branch 0;
# elbow 1 in branch 2). This is the paper's eq. 13, $S_3 = K$, with eqs. 14–15:

# %%
show_steps(ik_steps, r"root_theta3|(cos|sin)_theta3_\d")
show_angles([(0, 2), (2, 2)])

# %% [markdown]
# **Step 4: $\theta_2$.** With $\theta_1, \theta_3$ known, the $x$ and $z$ rows of
# $\mathrm{Rot}_z(\theta_1)^T W = {}^1W(\theta_2, \theta_3)$ are linear in
# $(\cos\theta_2, \sin\theta_2)$. These are the paper's eqs. 11–12:

# %%
c2, s2 = sp.symbols("c_2 s_2")
rows = [sp.expand(short(arm.wrist_in_frame1[k], arm.theta)) for k in (0, 2)]
M = sp.Matrix([[r.coeff(c2), r.coeff(s2)] for r in rows])
display(Math(rf"{L(M)} \begin{{pmatrix}} c_2 \\ s_2 \end{{pmatrix}} = "
             r"\begin{pmatrix} c_1 W_x + s_1 W_y \\ W_z \end{pmatrix}"))
detM = sp.expand(M.det())
c3s, s3s = sp.Symbol("c_3"), sp.Symbol("s_3")
CHECKS["det of the theta2 system = |W|^2"] = sp.expand(
    detM.subs(c3s**2, 1 - s3s**2) - short(claim, arm.theta)) == 0
display(Math(rf"\det = {L(detM)} = L_1^2 + L_2^2 + 2 L_1 L_2 s_3 = |W|^2"))

# %% [markdown]
# The determinant is $|W|^2$, which is already known, so Cramer's rule costs nothing extra.
# It vanishes only when the wrist centre sits on the shoulder. The paper instead solves for
# $\theta_2 + \theta_3$ from ${}^0T_3^{-1}$ (eqs. 16–21) and subtracts $\theta_3$. The content is
# the same, with one $\theta_2$ per shoulder and elbow branch. For the example's branch
# (shoulder 0, elbow 1):

# %%
show_steps(ik_steps, r"det_theta2_s0e1|(cos|sin)_theta2_s0e1")
show_angles([(2, 1)])

# %% [markdown]
# **Step 5: $\theta_4, \theta_5$.** The tool axis expressed in frame 3, $v = R_{03}^T\,\hat u$,
# must be the first column of $R_{35}$:

# %%
R35 = (arm.link_transforms[3] * arm.link_transforms[4])[:3, :3]
show(r"R_{35}", short(R35, arm.theta))
show(r"R_{35}\,\hat e_x", short(R35[:, 0], arm.theta))

# %% [markdown]
# Its $y$ row gives $\sin\theta_5 = -v_y$; the $x$ and $z$ rows are
# $\cos\theta_5\,(\cos\theta_4, \sin\theta_4) = (v_x, v_z)$. So wrist branch 0
# ($\cos\theta_5 \ge 0$) has $\cos\theta_5 = |(v_x, v_z)|$ and
# $\theta_4 = \mathrm{atan2}(v_z, v_x)$; the other wrist branch flips $\cos\theta_5$, hence
# $\theta_4 + \pi$ and $\pi - \theta_5$. Taking $\cos\theta_5$ from $|(v_x, v_z)|$ rather
# than $\sqrt{1 - v_y^2}$ keeps the reconstructed axis exact next to the wrist singularity
# ($\cos\theta_5 \to 0$, where $\sqrt{1 - v_y^2}$ has an error of $\sqrt{\epsilon}$). When
# $(v_x, v_z) = 0$ exactly, $\theta_4$ is free: 0 in wrist branch 0, $\pi$ in branch 1. Again for
# shoulder 0, elbow 1 (branches 2 and 6):

# %%
show_steps(ik_steps, r"axis3_\d_s0e1|cos_theta5_s0e1")
show_angles([(2, 3), (2, 4), (6, 3), (6, 4)])

# %% [markdown]
# Each of the 4 arm positions (shoulder × elbow) has 2 wrist solutions, so the 5-D task has
# **8 solutions**, exact at and near every singularity (validate/test_ik_singular.py sweeps
# targets towards each one, 1e-12 rad away and exactly at it: errors below 1e-14). Where joint
# 1's axis passes through the wrist centre, or the tool axis lies along joint 4's axis
# ($\cos\theta_5 = 0$), the free angle is 0 in branch 0 of its pair and $\pi$ in branch 1; at
# the stretched or folded elbow the two elbow branches coincide.
#
# **Comparison with the paper (eqs. 8–29).** Steps 1–4 match eqs. 5–21 in content. For
# $\theta_4, \theta_5$ the paper also uses the tool's **z** axis: eqs. 22–23 take $\theta_4$
# from $r_{13}, r_{23}, r_{33}$ and eqs. 27–28 take $\theta_5$ from the x axis. That is a 6-D
# task with one candidate per arm position, 4 in all. A 5-DOF arm reaches a full pose only
# when the pose fits the arm. The third column of $R_{35}$ is $(s_4, 0, -c_4)$, so the tool's z
# axis is always perpendicular to frame 3's $y$ axis:

# %%
show(r"R_{35}\,\hat e_z", short(R35[:, 2], arm.theta))
CHECKS["tool z axis is perpendicular to y3"] = (R35[:, 2].T * sp.Matrix([0, 1, 0]))[0] == 0

# %% [markdown]
# So a pose taken from one arm position is reachable, generically, only from that position and
# from its *shoulder-flip twin*. The twin has $\theta_1 + \pi$ and the other elbow branch,
# shares the same elbow point and forearm line, and so has the same $\pm y_3$. The other two
# arm positions miss the pose's z axis. Below, on the paper's example: all 8 branches of
# `serial_ik5` for the example's tool point and axis, each checked by FK, and the angle
# between each branch's tool z axis and the target's.

# %%
T_arm = kin.serial_fk(DIRECT_THETA)                      # the example's pose in the arm frame
theta8, status = kin.serial_ik5(T_arm[:3, 3], T_arm[:3, 0])
assert status == 0
T8 = kin.serial_fk(theta8)
point_err = np.linalg.norm(T8[:, :3, 3] - T_arm[:3, 3], axis=-1)
axis_err = np.linalg.norm(T8[:, :3, 0] - T_arm[:3, 0], axis=-1)
z_err = np.degrees(np.arctan2(np.linalg.norm(np.cross(T8[:, :3, 2], T_arm[:3, 2]), axis=-1),
                              T8[:, :3, 2] @ T_arm[:3, 2]))
rows = []
for b in range(8):
    rows.append([b, f"{b & 1} / {(b >> 1) & 1} / {b >> 2}", deg(theta8[b], 3),
                 f"{point_err[b]:.1e}", f"{axis_err[b]:.1e}", f"{z_err[b]:.4f}"])
md_table(["branch", "shoulder / elbow / wrist", "θ1..θ5 (deg)", "point error (m)",
          "axis error", "z-axis error (deg)"], rows)
theta6, valid6, branch6, distance6, status6 = kin.serial_ik6(T_arm)
print("serial_ik6: candidates (one per arm position) from branches", branch6,
      "\n            reach the full pose:", valid6, " distance to a reachable pose:", distance6)
CHECKS["example: 5-D task, 8 exact branches"] = max(point_err.max(), axis_err.max()) < 1e-12
CHECKS["example: only 2 of the 4 arm positions reach the 6-D pose"] = int(valid6.sum()) == 2
# The twins share the elbow point (origin of frame 3) and the forearm line (+-y3, base axes).
frame3 = sp.lambdify([arm.theta], arm_of(robot).frames[3][:3, 1:], "numpy")   # [y3 | z3 | o3]
(y3_a, _, elbow_a), (y3_b, _, elbow_b) = [np.array(frame3(theta8[b]), dtype=float).T
                                          for b in (1, 2)]
print(f"branches 1 and 2: elbow points {np.linalg.norm(elbow_a - elbow_b):.1e} m apart, "
      f"|y3 x y3'| = {np.linalg.norm(np.cross(y3_a, y3_b)):.1e}")
CHECKS["example: the shoulder-flip twins share elbow and forearm line"] = (
    np.linalg.norm(elbow_a - elbow_b) < 1e-12 and np.linalg.norm(np.cross(y3_a, y3_b)) < 1e-12)

# %% [markdown]
# Both wrist branches of an arm position place the tool point and axis exactly. Only two arm
# positions, the direct data (branch 2) and its shoulder-flip twin (branch 1), also match the
# z axis. The other two miss it by about 51°, so the paper's claim of four exact solutions of
# the serial IK does not hold (see §4).
#
# **The 6-D task** (`serial_ik6`, from the generated `serial_ik6_branches`) uses the whole
# rotation, as the paper's eqs. 22–28 do: per arm position, $R_{35} = R_{03}^T R$ gives
# $\theta_4 = \mathrm{atan2}(r_{13}, -r_{33})$ from its z column and
# $\theta_5 = \mathrm{atan2}(-r_{21}, -r_{22})$ from its y row, so the 6-D task has no wrist
# singularity. Next to the stretched or folded elbow the tool point alone gives $\theta_3$ only
# to $\sqrt{\epsilon}$ (an orientation error of about 1e-8), and on joint 1's axis it gives no
# $\theta_1$ at all; the pose's orientation fixes both ($z \cdot y_3 = 0$ is linear in
# $(\cos\theta_{23}, \sin\theta_{23})$, $z \cdot z_4 = 0$ in $(\cos\theta_1, \sin\theta_1)$).
# The derivation adds the two estimates as direction vectors weighted by their conditioning
# ($|\cos\theta_3|$ against $|\sin\theta_4|$; the wrist centre's distance from the axis
# against the orientation equation's discriminant), so the better one wins without a switch. A
# row counts as a solution when its *deviation* (the tool z axis's component along joint 4's
# axis plus the wrist-centre mismatch over $L_1$) is at most the tolerance. At the stretched
# elbow of the example's arm:

# %%
stretched = np.array(DIRECT_THETA, dtype=float)
stretched[2] = np.pi / 2                                    # theta3 = 90 deg: elbow stretched
T_stretched = kin.serial_fk(stretched)
theta_s, valid_s, branch_s, _, status_s = kin.serial_ik6(T_stretched)
errors = np.abs(kin.serial_fk(theta_s[valid_s]) - T_stretched).max(axis=(-1, -2))
print(f"stretched elbow: {int(valid_s.sum())} rows reach the pose (the elbow branches coincide), "
      f"largest FK error {errors.max():.1e}")
CHECKS["6-D task exact at the stretched elbow"] = bool(valid_s.any()) and errors.max() < 1e-14

# %% [markdown]
# The derivation is also a straight-line program (`serial_ik5_program`). `hybrid8.program.evaluate`
# runs it with plain floats, and it agrees with the generated NumPy:

# %%
program = serial_ik5_program(arm_of(robot))
out = evaluate(program, point=T_arm[:3, 3], axis=T_arm[:3, 0])
gap = np.abs(np.array(out["theta"]).reshape(8, 5) - theta8).max()
CHECKS["evaluate(serial_ik5_program) = generated serial_ik5"] = gap < 1e-12
print(f"{program.name}: {len(program.steps)} steps; max |evaluate - generated| = {gap:.1e} rad")

# %% [markdown]
# `kinematics_programs(robot)` hands the generator every kinematic program, with the robot's
# geometry folded in as exact rationals. Each one becomes a C function and a NumPy function
# of the same name.

# %%
md_table(["program", "inputs", "outputs", "steps", "solutions"],
         [[f"`{pr.name}`",
           ", ".join([f"{a.name}{list(a.shape)}" for a in pr.inputs] + pr.int_inputs),
           ", ".join(f"{a.name}{list(a.shape)}" for a in pr.outputs),
           len(pr.steps), pr.solutions or ""]
          for pr in kinematics_programs(robot)])

# %% [markdown]
# ## 3. The parallel robot
#
# Leg $i$ at angle $\beta_i$: elbow $B_i = r u_i + a(\cos\phi_i\,u_i + \sin\phi_i\,\hat z)$,
# platform joint $C_i = p + h u_i$. The constraint of each leg (eq. 37) is
# $\Gamma_i = |C_i - B_i|^2 - b^2 = 0$. `ParallelRobot()` keeps $a, b, r, h, \beta_i$ symbolic.
# SymPy proves that its constraints equal eq. 37 as printed:

# %%
par = ParallelRobot()
show(r"\Gamma_1", par.constraints[0])
CHECKS["constraints = eq. 37 as printed"] = all(
    sp.expand(par.constraints[i] - par.paper_constraint(i)) == 0 for i in range(3))
print("constraints[i] - paper_constraint(i) expands to 0 for i = 1, 2, 3:",
      CHECKS["constraints = eq. 37 as printed"])

# %% [markdown]
# **Inverse kinematics** ($p$ given). $\cos^2\phi_i$ and $\sin^2\phi_i$ enter $\Gamma_i$ only as
# $a^2(\cos^2\phi_i + \sin^2\phi_i) = a^2$, so each leg's constraint is
# $A\cos\phi + B\sin\phi = C$. Below are the coefficients of leg 1, and the first steps
# `ParallelRobot.ik_steps` generates. $R^2 = A^2 + B^2$ is the value of the first step:

# %%
c, s = sp.symbols("c s", real=True)
gamma = sp.expand(par.constraints[0].xreplace({sp.cos(par.phi[0]): c, sp.sin(par.phi[0]): s}))
gamma = sp.expand(gamma.subs(c**2, 1 - s**2))
gamma = sum(sp.trigsimp(k) * c**m[0] * s**m[1] for m, k in sp.Poly(gamma, c, s).terms())
A, B, C = trig_linear_coefficients(-gamma, c, s)
u1 = par.radial(0)
offset = par.p + (par.h - par.r) * u1
C_claim = (offset.T * offset)[0] + par.a**2 - par.b**2
CHECKS["parallel IK: C = |p + (h - r) u|^2 + a^2 - b^2"] = sp.simplify(C - C_claim) == 0
A_shown = sp.Mul(2, par.a, sp.expand(A / (2 * par.a)), evaluate=False)
display(Math(rf"A = {L(A_shown)},\qquad B = {L(B)},\qquad "
             rf"C = \left|p + (h - r)\,u_1\right|^2 + a^2 - b^2 = {L(C)}"))
pik_steps = []
legs = par.ik_steps(list(par.p), pik_steps)
r2_step = next(st for st in pik_steps if isinstance(st, Let) and st.symbol.name == "r2_phi1")
CHECKS["parallel IK: R^2 = A^2 + B^2"] = sp.expand(r2_step.expr - (A**2 + B**2)) == 0
show_steps(pik_steps[:3], r"r2_phi1|root_phi1")

# %% [markdown]
# `solve_cos_sin` solves $A\cos x + B\sin x = C$. Write $(A, B) = R(\cos g, \sin g)$; then
# $x = g \mp \arccos(C/R)$. Branch 0 is $g - d$ (for a leg: the elbow below the line
# $A_iC_i$), branch 1 is $g + d$. With generic $A, B, C$ it produces these steps. SymPy then
# proves that both branches satisfy the equation and $\cos^2 + \sin^2 = 1$, given
# $D^2 = R^2 - C^2$:

# %%
Ag, Bg, Cg = sp.symbols("A B C", real=True)
generic = []
branches = solve_cos_sin(Ag, Bg, Cg, "x", generic)
for st in generic:
    display(Math(step_latex(st)))
values = {st.symbol: st.expr for st in generic if isinstance(st, Let)}
D, R2 = sp.Symbol("root_x", real=True), sp.Symbol("r2_x", real=True)
ok = True
for cb, sb in branches:
    cx = values[cb].xreplace({sp.Symbol("inv_r2_x", real=True): 1 / R2})
    sx = values[sb].xreplace({sp.Symbol("inv_r2_x", real=True): 1 / R2})
    for e in (Ag * cx + Bg * sx - Cg, cx**2 + sx**2 - 1):
        e = sp.expand(sp.expand(e).xreplace({R2: Ag**2 + Bg**2}).subs(D**2, Ag**2 + Bg**2 - Cg**2))
        ok &= sp.simplify(e) == 0
CHECKS["solve_cos_sin: both branches solve A cos + B sin = C"] = ok
print("both branches satisfy A cos x + B sin x = C and cos^2 + sin^2 = 1:", ok)

# %% [markdown]
# Two branches per leg give $2^3 = 8$ combinations; bit $i$ of the index is leg $i$'s branch.
# At the example's platform:

# %%
phi8, status = kin.parallel_ik(p_ex)
assert status == 0
rows = []
for k in range(8):
    closure = min(np.linalg.norm(kin.parallel_fk(phi8[k], m)[0] - p_ex) for m in (1, -1))
    rows.append([k, f"{k & 1}{(k >> 1) & 1}{k >> 2}", deg(phi8[k]), f"{closure:.1e}"])
md_table(["combination", "leg branches (1,2,3)", "φ1, φ2, φ3 (deg)",
          "FK error (m, nearer mode)"], rows)

# %% [markdown]
# Combination 0 gives back the direct data, 70°, 85°, 65°. Table II's other leg triple,
# (106.7820°, 126.4843°, 103.8992°), is not combination 7 (107.0801°, 123.8033°, 105.1004°) or
# any other combination. §4 looks at what it does to the platform.
#
# **Forward kinematics** ($\phi$ given): three spheres of radius $b$ about $S_i = B_i - h u_i$.
# The differences $\Gamma_1 - \Gamma_2$ and $\Gamma_1 - \Gamma_3$ lose the $|p|^2$ term and are
# linear in $p$: two planes, $2 e_k \cdot v = |e_k|^2$ with $v = p - S_1$ and
# $e_k = S_k - S_1$. They meet in a line, written without a pivot: direction
# $d = e_2 \times e_3$, through the circumcentre
# $v_c = (|e_2|^2\, e_3 \times d + |e_3|^2\, d \times e_2) / (2 |d|^2)$ of the three centres.
# On it $\Gamma_1 = |v_c|^2 + t^2 |d|^2 - b^2$, so $t = \pm\sqrt{(b^2 - |v_c|^2)/|d|^2}$: the
# two roots are the two assembly modes, and mode +1 is the larger $Z_p$ (the sign of
# $\mathrm{mode}\, d_z$). (An elimination of $X_p, Y_p$ as functions of $Z_p$ would divide by
# $d_z$, small where the line is nearly horizontal, however well-conditioned the mechanism.)

# %%
pythag = {sp.cos(f)**2: 1 - sp.sin(f)**2 for f in par.phi}
for k in (1, 2):
    difference = sp.expand(sp.expand(par.constraints[0] - par.constraints[k]).subs(pythag))
    degree = sp.Poly(difference, *par.p).total_degree()
    CHECKS[f"Gamma_1 - Gamma_{k + 1} linear in p"] = degree == 1
    print(f"Gamma_1 - Gamma_{k + 1}: degree {degree} in (X_p, Y_p, Z_p)")
folded = parallel_of(robot)                  # the paper's geometry, folded in exactly
fk_steps = []
folded.fk_steps(list(folded.phi), sp.Symbol("mode", real=True), fk_steps)
print(f"parallel FK: {len(fk_steps)} steps. The line of the two planes, its direction d, the "
      "circumcentre v_c, and the point at t along it:")
show_steps(fk_steps, r"normal_fk_[xyz]|circumcentre_[xyz]|root_fk|line_t|platform_[xyz]")
if any(n.startswith("closure_") for st in fk_steps for n in step_names(st)):
    print("(the derivation then refines (X_p, Y_p, Z_p) with one Newton step on Gamma(p) = 0)")

# %% [markdown]
# Both assembly modes at the example's $\phi$. The constraints are evaluated with `lambdify`
# on the symbolic $\Gamma_i$, independently of the generated FK:

# %%
gamma_num = sp.lambdify([folded.phi, list(folded.p)], folded.constraints, "numpy")
for mode in (1, -1):
    p_mode, status = kin.parallel_fk(DIRECT_PHI, mode)
    residual = np.abs(gamma_num(DIRECT_PHI, p_mode)).max()
    CHECKS[f"FK mode {mode:+d} closes the constraints"] = status == 0 and residual < 1e-12
    print(f"mode {mode:+d}: p = {p_mode} m, max |Gamma_i| = {residual:.1e}")

# %% [markdown]
# **Velocity Jacobian.** Differentiating $\Gamma(\phi, p) = 0$ gives
# $\frac{\partial\Gamma}{\partial p}\,\dot p + \frac{\partial\Gamma}{\partial\phi}\,\dot\phi = 0$,
# so $\frac{dp}{d\phi} = -\left(\frac{\partial\Gamma}{\partial p}\right)^{-1}
# \frac{\partial\Gamma}{\partial\phi}$. Here $\frac{\partial\Gamma}{\partial\phi}$ is diagonal.
# Its entries are the brackets of the paper's eqs. 50–52, and SymPy checks the match.
# $\det\frac{\partial\Gamma}{\partial p} = 0$ is a direct singularity (the two modes meet).
# $\frac{\partial\Gamma_i}{\partial\phi_i} = 0$ is an inverse singularity (an input link in line
# with its rods).

# %%
show(r"\frac{\partial \Gamma_1}{\partial p}", par.jacobian_p[0, :])
X, Y, Z = par.p
paper_bracket = [2 * par.a * ((X * sp.cos(par.beta[i]) + Y * sp.sin(par.beta[i]) + par.h - par.r)
                              * sp.sin(par.phi[i]) - Z * sp.cos(par.phi[i])) for i in range(3)]
show(r"\frac{\partial \Gamma_1}{\partial \phi_1}", par.jacobian_phi[0, 0])
show(r"\phantom{\frac{\partial \Gamma_1}{\partial \phi_1}}", paper_bracket[0],
     "(the bracket of eq. 50)")
CHECKS["dGamma/dphi = eqs. 50-52 brackets"] = all(
    sp.expand(par.jacobian_phi[i, i] - paper_bracket[i]) == 0 for i in range(3))
print("dGamma_i/dphi_i equals the bracket of eqs. 50-52 for i = 1, 2, 3:",
      CHECKS["dGamma/dphi = eqs. 50-52 brackets"])
Jp, measures, status = kin.parallel_jacobian(DIRECT_PHI, 1)
fd = np.zeros((3, 3))
for j in range(3):
    d = np.zeros(3)
    d[j] = 1e-6
    plus, minus = kin.parallel_fk(DIRECT_PHI + d, 1)[0], kin.parallel_fk(DIRECT_PHI - d, 1)[0]
    fd[:, j] = (plus - minus) / 2e-6
CHECKS["parallel Jacobian = finite differences"] = np.abs(Jp - fd).max() < 1e-7
print("dp/dphi at the example (m/rad):\n", Jp, f"\nmax |J - finite differences| = "
      f"{np.abs(Jp - fd).max():.1e}; singularity measures (direct, inverse) = {measures}")

# %% [markdown]
# ## 4. The paper's numerical example (Table II), rebuilt
#
# `rebuild_example` takes the direct data, computes the pose with the generated `fk`, solves
# the IK with the toolkit, and checks every printed row of Table II by forward kinematics
# against that pose. Residual = max(tool position error in m, orientation error in rad); a row
# counts as reproduced within 1e-5, the effect of printing 4 decimals.

# %%
example = rebuild_example(robot, kin)
md_table(["row", "φ11, φ12, φ13 (deg)", "θ1..θ5 (deg)", "status", "residual",
          "platform error (m)"],
         [[i, ", ".join(f"{v:g}" for v in row["paper"][:3]),
           ", ".join(f"{v:g}" for v in row["paper"][3:]),
           row["status"], f"{row['residual']:.2e}", f"{row['platform_error']:.2e}"]
          for i, row in enumerate(example["rows"], start=1)])
display(Markdown("**Likely cause, per row:**\n\n" + "\n".join(
    f"{i}. {row['cause']}" for i, row in enumerate(example["rows"], start=1))))

# %%
solutions = example["solutions"]
worst = max(sol["residual"] for sol in solutions)
print(f"the toolkit's own solutions of the example: {len(solutions)} "
      f"(8 leg combinations x {len({sol['branch']['arm'] for sol in solutions})} arm branches that "
      f"reach the pose), worst FK residual {worst:.1e}")
for sol in solutions[:2]:
    print(f"  legs {sol['branch']['legs']}, arm branch {sol['branch']['arm']}: phi = "
          + ", ".join(f"{v:.4f}" for v in sol["phi"]) + " deg, theta = "
          + ", ".join(f"{v:.4f}" for v in sol["theta"]) + " deg")

# %% [markdown]
# Only row 2, the direct data, is reproduced. Rows 1 and 3 use arm positions that cannot reach
# the pose (§2), and their printed $\theta_2$ is not even that position's solution. Row 4 has
# the right arm position (the shoulder-flip twin, branch 1) with wrong
# $\theta_2, \theta_4, \theta_5$. The leg triple of rows 5–8 solves no leg's constraint at the
# example's platform position. With those angles the platform lands about 77 mm away, so even
# row 6, which carries the direct arm angles, misses. The toolkit finds 16 exact solutions:
# 8 leg combinations times the 2 arm positions that reach the pose.

# %% [markdown]
# ## 5. Workspace and singularities of the parallel robot; IK round-trip accuracy
#
# The first two panels show the platform positions that leg combination 0 (the example's)
# reaches within the robot file's actuator limits, in two slices through the example's
# platform: vertical at $Y_p = Y_p^{ex}$ and horizontal at $Z_p = Z_p^{ex}$. The colour is
# the direct singularity measure $\det(\partial\Gamma/\partial p)/(2b)^3$ of the generated
# `parallel_jacobian`. It is zero where the two assembly modes meet, and the black line
# marks that zero. Every point shown is one that FK mode +1 maps back to itself. The third
# panel shows the FK∘IK round trip over random configurations within the joint limits: the
# arm with 8 branches each, the parallel robot with 8 leg combinations each.

# %%
def workspace(points):
    """Direct singularity measure where leg combination 0 reaches ``points`` (..., 3), else NaN."""
    phi_all, st_ik = kin.parallel_ik(points)
    phi0 = phi_all[..., 0, :]
    limits = np.radians(np.array(robot.parallel.phi_limits))
    back, _ = kin.parallel_fk(phi0, 1)
    inside = ((st_ik == 0) & np.all((phi0 >= limits[:, 0]) & (phi0 <= limits[:, 1]), axis=-1)
              & (np.linalg.norm(back - points, axis=-1) < 1e-9))
    _, measures, _ = kin.parallel_jacobian(phi0, 1)
    return np.ma.masked_invalid(np.where(inside, measures[..., 0], np.nan))


u_grid = np.linspace(-1.4, 1.4, 201)
z_grid = np.linspace(-0.4, 2.3, 201)
VX, VZ = np.meshgrid(u_grid, z_grid)
vertical = workspace(np.stack([VX, np.full_like(VX, p_ex[1]), VZ], axis=-1))
HX, HY = np.meshgrid(u_grid, u_grid)
horizontal = workspace(np.stack([HX, HY, np.full_like(HX, p_ex[2])], axis=-1))

# Random round trips (joint limits of the robot file).
rng = np.random.default_rng(2024)
N = 4000
q_lim = np.radians(np.array(robot.joint_limits_deg))
q = rng.uniform(q_lim[:, 0], q_lim[:, 1], size=(N, 8))
T_rand = kin.serial_fk(q[:, 3:])
th_rand, st_s = kin.serial_ik5(T_rand[:, :3, 3], T_rand[:, :3, 0])
T_back = kin.serial_fk(th_rand)
serial_err = np.maximum(np.linalg.norm(T_back[..., :3, 3] - T_rand[:, None, :3, 3], axis=-1),
                        np.linalg.norm(T_back[..., :3, 0] - T_rand[:, None, :3, 0], axis=-1))
p_rand, st_p = kin.parallel_fk(q[:, :3], 1)
p_ok = p_rand[st_p == 0]
phi_rand, st_pi = kin.parallel_ik(p_ok)
parallel_err = np.minimum(*[np.linalg.norm(kin.parallel_fk(phi_rand, m)[0] - p_ok[:, None], axis=-1)
                            for m in (1, -1)])

fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
panels = [(axes[0], VX, VZ, vertical, "$X_p$ (m)", "$Z_p$ (m)", (p_ex[0], p_ex[2]),
           f"vertical slice $Y_p$ = {p_ex[1]:.3f} m"),
          (axes[1], HX, HY, horizontal, "$X_p$ (m)", "$Y_p$ (m)", (p_ex[0], p_ex[1]),
           f"horizontal slice $Z_p$ = {p_ex[2]:.3f} m")]
for ax, GA, GB, values, xlabel, ylabel, star, title in panels:
    image = ax.pcolormesh(GA, GB, values, cmap="RdBu", vmin=-1, vmax=1, shading="auto")
    if values.min() < 0 < values.max():
        ax.contour(GA, GB, values, levels=[0.0], colors="k", linewidths=1.2)
    ax.plot(*star, "k*", ms=12, label="the paper's example")
    ax.set(aspect="equal", xlabel=xlabel, ylabel=ylabel, title=title + " (legs' branch 0, mode +1)")
    ax.title.set_fontsize(9)
    ax.legend(loc="lower left", fontsize=8)
axes[0].axhline(p_ex[2], color="0.5", lw=0.8, ls="--")
axes[1].axhline(p_ex[1], color="0.5", lw=0.8, ls="--")
for beta in np.radians(robot.parallel.beta):
    axes[1].plot([0, 1.3 * np.cos(beta)], [0, 1.3 * np.sin(beta)], color="0.6", lw=0.8, ls=":")
fig.colorbar(image, ax=axes[:2], shrink=0.85,
             label=r"direct singularity measure $\det(\partial\Gamma/\partial p)/(2b)^3$")
bins = np.linspace(-17, -8, 37)
axes[2].hist(np.log10(np.maximum(serial_err.ravel(), 1e-17)), bins=bins, alpha=0.7,
             label=f"arm: {serial_err.size} IK branches (point, axis)")
axes[2].hist(np.log10(np.maximum(parallel_err.ravel(), 1e-17)), bins=bins, alpha=0.7,
             label=f"parallel: {parallel_err.size} IK combinations")
axes[2].axvline(-9, color="k", ls="--", lw=1, label="assertion threshold 1e-9")
axes[2].set(xlabel="log10 of the FK∘IK error (m; exact zeros at -17)", ylabel="count",
            title=f"round trip over {N} random configurations")
axes[2].legend(fontsize=8)
buffer = BytesIO()
fig.savefig(buffer, format="png", dpi=80)
plt.close(fig)
display(Image(data=buffer.getvalue()))
print(f"worst round trip: arm {serial_err.max():.1e} m, parallel {parallel_err.max():.1e} m; "
      f"direct measure in the slices: {min(vertical.min(), horizontal.min()):+.2f} .. "
      f"{max(vertical.max(), horizontal.max()):+.2f}")

# %% [markdown]
# ## 6. Assertions
#
# The notebook fails here if any claim above stops holding: the symbolic identities, the IK
# round trips (every solution of every random target reproduces its target to 1e-9), and
# row 2 of Table II.

# %%
CHECKS["random arm targets: every IK branch reproduces point and axis to 1e-9"] = (
    bool(np.all(st_s == 0)) and serial_err.max() < 1e-9)
CHECKS["random platform targets: every IK combination reproduces p to 1e-9"] = (
    bool(np.all(st_pi == 0)) and parallel_err.max() < 1e-9)
th6, valid, _, _, st6 = kin.serial_ik6(T_rand)
pose_err = np.abs(kin.serial_fk(th6) - T_rand[:, None]).max(axis=(-1, -2))
CHECKS["random 6-D poses: exactly 2 of 4 candidates valid, each exact to 1e-9"] = (
    bool(np.all(valid.sum(axis=-1) == 2)) and pose_err[valid].max() < 1e-9)
CHECKS["Table II row 2 reproduced"] = example["rows"][1]["status"] == "reproduced"
CHECKS["the toolkit's 16 example solutions are exact"] = len(solutions) == 16 and worst < 1e-9
for name, passed in CHECKS.items():
    print(("ok    " if passed else "FAIL  ") + name)
failed = [name for name, passed in CHECKS.items() if not passed]
assert not failed, failed
print(f"\nall {len(CHECKS)} checks pass; notebook run time {time.perf_counter() - START:.1f} s")

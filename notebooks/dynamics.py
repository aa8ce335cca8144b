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
# # Dynamics of the 8-DOF hybrid manipulator
#
# This notebook walks through the inverse dynamics of the robot in Mohammadipanah & Zohoor,
# *Design and Analysis of a Novel 8-DOF Hybrid Manipulator* (§V, eqs. 30–52). The 5R arm is
# treated by iterative Newton–Euler on its translating base (eqs. 30–34). The Tsai parallel
# robot is treated by Lagrange's equations with multipliers on a lumped model (eqs. 35–52).
# The two parts are coupled through the platform. The notebook derives nothing itself. Every
# equation shown comes from the project's derivations (`hybrid8.rnea`, `hybrid8.lagrange`,
# `hybrid8.dynamics`, `hybrid8.parallel`), and every number comes from the generated NumPy module
# (`generated/python/dynamics.py`), the same code that users import. The notebook shows the
# equations, compares them with the paper's printed equations (SymPy proves which printed forms
# are wrong), and checks the numbers along a demonstration trajectory. The checks are a power
# balance and an independent Pinocchio model of the arm.
#
# Conventions (`docs/conventions.md`): modified (Craig) DH, radians in code, degrees only in tables
# (marked *deg*), SI units. Actuated joints $q = (\phi_1, \phi_2, \phi_3, \theta_1..\theta_5)$,
# torques $\tau = (Q_1, Q_2, Q_3, \tau_1..\tau_5)$. The masses and inertias are the documented
# assumptions of the default robot file, because the paper gives none.

# %%
import re
import sys
import time
import tomllib
from io import BytesIO
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Image, Markdown, Math, display

import hybrid8
from hybrid8.dynamics import dynamics_programs
from hybrid8.generator.emit import count_operations, lower
from hybrid8.generator.runtime import numpy_module
from hybrid8.kinematics import exact
from hybrid8.lagrange import LumpedModel, lumped_model
from hybrid8.parallel import ParallelRobot
from hybrid8.program import Array, CosSin, Let, Output, Program, evaluate
from hybrid8.rnea import ArmDynamics, rnea_steps
from hybrid8.robot import default_robot_text, load_robot
from hybrid8.serial import SerialArm

START = time.perf_counter()
robot = load_robot()                      # the paper's robot (embedded default robot file)
dyn = numpy_module(robot, "dynamics")     # its generated NumPy dynamics
kin = numpy_module(robot)                 # and kinematics
np.set_printoptions(precision=6, suppress=True)
CHECKS = {}                               # every claim this notebook proves, asserted at the end

# %% [markdown]
# A few display helpers. They only change how symbols are *printed*. The derivation's step
# symbols (`dv2_x`, `w2_y`, `cos_theta2`, …) are shown as $\dot v_{2,x}$, $\omega_{2,y}$,
# $c_2$, …. Inputs `theta_0..4` are shown as $\theta_1..\theta_5$ and `base_acc_0..2` as
# $\ddot p_x, \ddot p_y, \ddot p_z$ (the platform acceleration). `c1_x` is the centre of mass
# ${}^1P_{C_1}$ and `I1_xy` is the inertia entry $I_{1,xy}$.

# %%
AXES = "xyz"
VECTOR_NAMES = {"dv": r"\dot v_{%s}", "dvc": r"\dot v_{C_%s}", "w": r"\omega_{%s}",
                "dw": r"\dot\omega_{%s}", "F": r"F_{%s}", "N": r"N_{%s}", "f": r"f_{%s}",
                "n": r"n_{%s}"}


def _pretty(name: str) -> str:
    """LaTeX for one of the derivation's symbol names (display only)."""
    rules = [
        (r"^(cos|sin)_theta(\d)$", lambda m: f"{m[1][0]}_{{{m[2]}}}"),
        (r"^(dvc|dv|dw|w|F|N|f|n)(\d)_([xyz])$",
         lambda m: (VECTOR_NAMES[m[1]] % m[2])[:-1] + f",{m[3]}}}"),
        (r"^(d{0,2})theta_(\d)$",
         lambda m: {"": r"\theta", "d": r"\dot\theta", "dd": r"\ddot\theta"}[m[1]]
         + f"_{{{int(m[2]) + 1}}}"),
        (r"^base_acc_(\d)$", lambda m: rf"\ddot p_{AXES[int(m[1])]}"),
        (r"^c(\d)_([xyz])$", lambda m: f"P_{{C_{m[1]},{m[2]}}}"),
        (r"^I(\d)_(\w\w)$", lambda m: f"I_{{{m[1]},{m[2]}}}"),
        (r"^(d{1,2})phi(\d)$",
         lambda m: {"d": r"\dot\phi", "dd": r"\ddot\phi"}[m[1]] + f"_{{{m[2]}}}"),
        (r"^(d{1,2})([XYZ])_p$",
         lambda m: {"d": r"\dot ", "dd": r"\ddot "}[m[1]] + f"{m[2]}_p"),
        (r"^Q(\d)$", lambda m: f"Q_{{{m[1]}}}"),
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
    return sp.latex(expr, symbol_names=names)


def show(lhs: str, rhs, note: str = ""):
    display(Math(f"{lhs} = {L(rhs) if not isinstance(rhs, str) else rhs}"
                 + (rf"\qquad\text{{{note}}}" if note else "")))


def show_steps(steps, pattern: str):
    """Display the Let steps whose symbol's name matches ``pattern``, in derivation order."""
    for step in steps:
        if isinstance(step, Let) and re.fullmatch(pattern, step.symbol.name):
            display(Math(f"{L(step.symbol)} = {L(step.expr)}"))


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    display(Markdown("\n".join(lines)))


def show_figure(fig, dpi=80):
    buffer = BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    display(Image(data=buffer.getvalue()))


def zero(expr, angles=()) -> bool:
    """True if ``expr`` expands to 0 once sin^2 + cos^2 = 1 is used for ``angles``."""
    expr = sp.expand(expr)
    pythagoras = {sp.sin(x)**2: 1 - sp.cos(x)**2 for x in angles}
    return sp.expand(expr.subs(pythagoras)) == 0


# %% [markdown]
# ## 1. The arm: Newton–Euler on a translating base (eqs. 30–34)
#
# `rnea_steps(model, theta, dtheta, ddtheta, base_acc, f_tool, steps)` appends the recursion
# to a list of `Let` steps, one per vector component (components that are a single symbol or
# zero are passed through without a step). Each step is one rotation
# (entries $c_i, s_i$) times a vector of earlier symbols, so every expression stays small. The
# generator's CSE then works over the whole program. `ArmDynamics(robot)` supplies the robot
# file's masses, centres of mass and inertias as exact numbers. Here we hand `rnea_steps` a
# model whose link parameters are **symbols** ($m_i$, ${}^iP_{C_i}$, a full symmetric
# ${}^{C_i}I_i$, a general gravity vector $g$), so that the equations show their structure. The
# lengths $L_1, L_2, L_3$ are the symbols of `SerialArm()`.
#
# **Outward recursion**, $i = 0..4$, with $R = {}^iR_{i+1}$ and $P = {}^iP_{i+1}$:
# $\omega_{i+1} = R^T\omega_i + \dot\theta_{i+1}\hat z$,
# $\dot\omega_{i+1} = R^T\dot\omega_i + R^T\omega_i \times \dot\theta_{i+1}\hat z
# + \ddot\theta_{i+1}\hat z$,
# $\dot v_{i+1} = R^T(\dot\omega_i\times P + \omega_i\times(\omega_i\times P) + \dot v_i)$,
# $\dot v_{C} = \dot\omega\times P_C + \omega\times(\omega\times P_C) + \dot v$,
# $F = m\,\dot v_C$ (eq. 30), $N = I_C\dot\omega + \omega\times I_C\omega$ (eq. 31).
#
# **The platform enters here, and only here.** It translates without turning, so the arm's base
# frame 0 has $\omega_0 = \dot\omega_0 = 0$. Its linear acceleration is the platform's
# $\ddot p$, and gravity is folded in as an upward acceleration of the base (Craig §6.5):
# $\dot v_0 = \ddot p - g$.

# %%
theta_in, dtheta_in, ddtheta_in = (Array(n, (5,)) for n in ("theta", "dtheta", "ddtheta"))
base_acc_in = Array("base_acc", (3,))
arm_sym = SerialArm()
m_sym = sp.symbols("m1:6", positive=True)
com_sym = [sp.Matrix(sp.symbols(f"c{i}_x c{i}_y c{i}_z", real=True)) for i in range(1, 6)]


def inertia_symbols(i):
    xx, yy, zz, xy, xz, yz = sp.symbols(f"I{i}_xx I{i}_yy I{i}_zz I{i}_xy I{i}_xz I{i}_yz",
                                        real=True)
    return sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


g_sym = sp.Matrix(sp.symbols("g_x g_y g_z", real=True))
symbolic_arm = SimpleNamespace(arm=arm_sym, masses=m_sym, coms=com_sym,
                               inertias=[inertia_symbols(i) for i in range(1, 6)],
                               gravity=g_sym)       # the attributes rnea_steps reads
rn_steps = []
# rnea_steps writes a Let step per non-trivial component and passes single symbols and zeros
# through; with ``record`` it also hands back every vector it built, under the derivation's
# names (dv0, w1, dw1, dv1, dvc1, F1, N1, ..., f1, n1).
built_vectors = {}
tau_sym, f_base_sym = rnea_steps(symbolic_arm, theta_in.symbols(), dtheta_in.symbols(),
                                 ddtheta_in.symbols(), base_acc_in.symbols(), None, rn_steps,
                                 prefix="", record=built_vectors)
lets = [st for st in rn_steps if isinstance(st, Let)]
trig_steps = [st for st in rn_steps if isinstance(st, CosSin)]   # cos/sin of the joint angles
values = {st.symbol: st.expr for st in lets if not st.symbol.name.startswith(("cos", "sin"))}


def built(name) -> sp.Matrix:
    """The vector ``name`` as the derivation built it: each component's step expression, or the
    symbol / zero it passed through without a step."""
    return built_vectors[name].applyfunc(lambda c: values.get(c, c))


def flat(expr):
    """Back-substitute the steps into ``expr`` down to the inputs, keeping c_i, s_i (only for
    small expressions)."""
    expr = sp.sympify(expr)
    while expr.free_symbols & values.keys():
        expr = expr.xreplace(values)
    return sp.expand(expr)


def show_vectors(names):
    for name in names:
        kind, link = re.match(r"([a-zA-Z]+)(\d)", name).groups()
        show(VECTOR_NAMES[kind] % link, built(name))


print(f"{len(lets)} Let steps, after {len(trig_steps)} CosSin step for the cos and sin of the "
      f"{len(trig_steps[0].angles)} joint angles")
show_vectors(["dv0"])

# %% [markdown]
# **Link 1.** Joint 1 turns about the base z axis. Components that are a single symbol or zero
# are passed through without a step, so $\omega_1 = (0, 0, \dot\theta_1)$ and
# $\dot\omega_1 = (0, 0, \ddot\theta_1)$ cost nothing:

# %%
show_vectors(["w1", "dw1", "dv1", "dvc1", "F1", "N1"])
z_axis = sp.Matrix([0, 0, 1])
th, dth, ddth = theta_in.symbols(), dtheta_in.symbols(), ddtheta_in.symbols()
I1 = symbolic_arm.inertias[0]
w1, dw1 = built("w1"), built("dw1")
CHECKS["link 1: w1 = (0, 0, dtheta1), dw1 = (0, 0, ddtheta1)"] = (
    w1 == dth[0] * z_axis and dw1 == ddth[0] * z_axis)
CHECKS["link 1: N1 = I1 dw1 + w1 x I1 w1 (eq. 31)"] = (
    sp.expand(built("N1") - (I1 * dw1 + w1.cross(I1 * w1))) == sp.zeros(3, 1))
print("w1, dw1 along z:", CHECKS["link 1: w1 = (0, 0, dtheta1), dw1 = (0, 0, ddtheta1)"],
      "| N1 = I1 dw1 + w1 x I1 w1:", CHECKS["link 1: N1 = I1 dw1 + w1 x I1 w1 (eq. 31)"])

# %% [markdown]
# **Link 2.** Frames 1 and 2 share their origin (${}^1P_2 = 0$), so $\dot v_2$ is the base's
# $\ddot p - g$ rotated into frame 2. Back-substituting the steps gives
# $\dot v_2 = ({}^0R_2)^T(\ddot p - g)$, with ${}^0R_2$ from `SerialArm.frames`. SymPy
# checks this identity:

# %%
show_vectors(["w2", "dw2", "dv2"])
dv2 = built_vectors["dv2"].applyfunc(flat)
trig = {f(t): sp.Symbol(f"{f.__name__}_theta{i + 1}", real=True)
        for i, t in enumerate(arm_sym.theta) for f in (sp.cos, sp.sin)}
R02 = arm_sym.frames[2][:3, :3].xreplace(trig)
CHECKS["dv2 = R02^T (base_acc - g)"] = sp.expand(
    dv2 - R02.T * (sp.Matrix(base_acc_in.symbols()) - g_sym)) == sp.zeros(3, 1)
show(r"\dot v_2", dv2.applyfunc(sp.factor), "(back-substituted)")
print("dv2 - R02^T (base_acc - g) expands to zero:", CHECKS["dv2 = R02^T (base_acc - g)"])

# %% [markdown]
# **Link 3.** From here on, the link lengths bring the joint rates in: ${}^2P_3 = (L_1, 0, 0)$
# adds $\dot\omega_2\times P + \omega_2\times(\omega_2\times P)$:

# %%
show_vectors(["w3", "dw3", "dv3"])

# %% [markdown]
# **Only the platform's acceleration, and gravity, matter.** The base acceleration and
# gravity appear in the three $\dot v_0$ steps and in no other step. The recursion has no
# input for the platform's position or velocity: a uniform translation changes no force.
# So the torques depend on $\ddot p$ and $g$ only through $\ddot p - g$. (§V says that the
# base's "position, velocity and acceleration" enter. On a translating base only the
# acceleration does.) Section 4 confirms this with Pinocchio, which does take the platform's
# position and velocity as inputs.

# %%
base_symbols = set(base_acc_in.symbols()) | set(g_sym)
where = sorted(st.symbol.name for st in lets if st.expr.free_symbols & base_symbols)
CHECKS["base acceleration and gravity enter only dv0"] = where == ["dv0_x", "dv0_y", "dv0_z"]
print("steps that read the base acceleration or gravity:", where)

# %% [markdown]
# **Inward recursion**, $i = 5..1$, with $R = {}^iR_{i+1}$ and $P = {}^iP_{i+1}$:
# $f_i = R f_{i+1} + F_i$ (eq. 32), $n_i = N_i + R n_{i+1} + P_{C_i}\times F_i + P\times R
# f_{i+1}$ (eq. 33), $\tau_i = n_i\cdot\hat z_i$ (eq. 34). It starts at the tool frame with the
# wrench the tool exerts on the environment (zero here, as in the paper). As the derivation
# builds them, for the wrist and for the first link:

# %%
show_vectors(["n5", "f4", "n4", "f1", "n1"])
show(r"\tau", sp.Matrix(tau_sym), "(eq. 34: the z components)")
show(r"f_{\mathrm{base}}", sp.Matrix(f_base_sym).T,
     "(force, moment the arm exerts on the platform, base axes)")

# %% [markdown]
# The derivation docstring lists the typography of eqs. 30–34 as printed. Eq. 32 writes the
# rotation as ${}^{i+1}R$ where Craig's ${}^{i}_{i+1}R$ (frame $i+1$ into frame $i$) is meant,
# and eq. 33 writes ${}^iN$ for ${}^iN_i$. The content is that of the recursion above.
#
# **The same derivation, numbers folded in.** Substituting the robot file's lengths, masses,
# centres of mass, inertias and gravity into these symbolic steps gives a program that
# `evaluate` runs step by step. It must agree with the generated `serial_rnea`, which was
# derived from `ArmDynamics(robot)`:

# %%
folded_arm = ArmDynamics(robot)
numbers = {arm_sym.L1: exact(robot.serial.L1), arm_sym.L2: exact(robot.serial.L2),
           arm_sym.L3: exact(robot.serial.L3)}
numbers.update(zip(g_sym, folded_arm.gravity))
for i in range(5):
    numbers[m_sym[i]] = folded_arm.masses[i]
    numbers.update(zip(com_sym[i], folded_arm.coms[i]))
    numbers.update(zip(symbolic_arm.inertias[i], folded_arm.inertias[i]))
check_program = Program("serial_rnea_symbolic", "", [theta_in, dtheta_in, ddtheta_in, base_acc_in],
                        [Array("tau", (5,)), Array("f_base", (6,))])
check_program.steps = trig_steps + [Let(st.symbol, st.expr.xreplace(numbers)) for st in lets]
check_program.steps += [Output("tau", k, e.xreplace(numbers)) for k, e in enumerate(tau_sym)]
check_program.steps += [Output("f_base", k, sp.sympify(e).xreplace(numbers))
                        for k, e in enumerate(f_base_sym)]
rng = np.random.default_rng(30)
state = dict(theta=rng.uniform(-2, 2, 5), dtheta=rng.uniform(-2, 2, 5),
             ddtheta=rng.uniform(-5, 5, 5), base_acc=rng.uniform(-3, 3, 3))
out = evaluate(check_program, **state)
tau_gen, f_base_gen, _ = dyn.serial_rnea(*state.values())
gap = max(np.abs(np.array(out["tau"]) - tau_gen).max(),
          np.abs(np.array(out["f_base"]) - f_base_gen).max())
CHECKS["symbolic-parameter recursion, folded = generated serial_rnea"] = gap < 1e-12
print(f"max |evaluate(symbolic steps, robot numbers) - generated serial_rnea| = {gap:.1e}")

# %% [markdown]
# **Where the platform's acceleration comes from.** The actuators drive $\phi$, and the
# platform follows from the loop closures $\Gamma_i(\phi, p) = 0$. Differentiating them once
# and twice gives `motion_steps` (used by `platform_motion`, `parallel_id` and
# `inverse_dynamics`):
#
# $$\frac{\partial\Gamma}{\partial p}\dot p = -\frac{\partial\Gamma}{\partial\phi}\dot\phi,
# \qquad \frac{\partial\Gamma}{\partial p}\ddot p = -\Big(\frac{\partial\Gamma}{\partial\phi}
# \ddot\phi + c\Big),\qquad c_i = \dot x^T\frac{\partial^2\Gamma_i}{\partial x^2}\dot x,\
# x = (\phi, p).$$
#
# The velocity products $c_i$ come from `LumpedModel.velocity_products`. With
# $d_i = C_i - B_i$ and $e_i = (\cos\phi_i\,u_i + \sin\phi_i\,\hat z)$ (the input link's
# direction), SymPy shows that $c_i = 2|\dot d_i|^2 + 2a\dot\phi_i^2\, d_i\cdot e_i$:

# %%
model = LumpedModel(ParallelRobot())          # symbolic: a, b, r, h, beta_i, m_p, m_a, m_b, g
par = model.par
d1 = par.platform_joint(0) - par.elbow(0)
e1 = sp.cos(par.phi[0]) * par.radial(0) + sp.sin(par.phi[0]) * z_axis
d1_dot = d1.applyfunc(model.rate)
c1_claim = 2 * (d1_dot.T * d1_dot)[0] + 2 * par.a * model.dq[0]**2 * (d1.T * e1)[0]
CHECKS["c_i = 2|d'|^2 + 2 a dphi^2 d.e"] = zero(model.velocity_products[0] - c1_claim,
                                                 [par.beta[0], par.phi[0]])
show(r"\dot d_1", d1_dot)
print("velocity_products[0] - (2|d1'|^2 + 2 a dphi1^2 d1.e1) = 0:",
      CHECKS["c_i = 2|d'|^2 + 2 a dphi^2 d.e"])

# %% [markdown]
# ## 2. The parallel robot: Lagrange with multipliers (eqs. 35–52)
#
# `LumpedModel` derives the lumped model's energies rather than typing them in. The platform is
# a point mass $m_p$ at $p$ (it only translates). Each input link is a uniform rod of mass
# $m_a$; its kinetic energy is integrated along the rod and its centre of mass sits at
# mid-length. Each of the two parallelogram rods of a leg (mass $m_b$ each) is split half to each
# end, so $m_b$ sits at the elbow $B_i$ and $m_b$ at the platform joint $C_i = p + h u_i$.
# Gravity is $(0, 0, -g)$. For leg 1 (the other legs have the same form):

# %%
parts = model.parts
g = sp.Symbol("g", positive=True)
dX, dY, dZ = model.dq[3:]
speed2 = dX**2 + dY**2 + dZ**2
show("K_p", parts["K_p"])
show("K_{a1}", parts["K_a"][0], "(integrated over the rod)")
show("K_{b1}", sp.collect(sp.expand(parts["K_b"][0]), model.m_b, sp.factor))
show("U_p", parts["U_p"])
show("U_{a1}", parts["U_a"][0])
show("U_{b1}", sp.factor(parts["U_b"][0]))


def collected(expr):
    return sp.collect(sp.expand(expr), [dx**2 for dx in model.dq]
                      + [model.par.p[2]] + [sp.sin(f) for f in par.phi], sp.factor)


show("K", collected(model.kinetic))
show("U", collected(model.potential))
show(r"\mathcal{L} = K - U", collected(model.lagrangian))

# %% [markdown]
# With the platform held to translation, the mass matrix is constant in these coordinates. So
# $\mathcal L$ has no products of rates with configuration, and the velocity terms of the
# dynamics enter only through the platform's acceleration $\ddot p$ (§1).
#
# **Constraints** (eq. 37), $\Gamma_i = |C_i - B_i|^2 - b^2$, from `ParallelRobot.constraints`;
# they equal eq. 37 as printed:

# %%
show(r"\Gamma_1", par.constraints[0])
CHECKS["Gamma_i = eq. 37 as printed"] = all(
    zero(par.constraints[i] - par.paper_constraint(i)) for i in range(3))
print("constraints[i] - paper_constraint(i) = 0 for i = 1, 2, 3:",
      CHECKS["Gamma_i = eq. 37 as printed"])

# %% [markdown]
# **The six equations** (35), $\frac{d}{dt}\frac{\partial\mathcal L}{\partial\dot q_j} -
# \frac{\partial\mathcal L}{\partial q_j} = Q_j + \sum_i\lambda_i\frac{\partial\Gamma_i}
# {\partial q_j}$, with $q = (\phi_1, \phi_2, \phi_3, X_p, Y_p, Z_p)$ (eq. 36). The left sides
# are `LumpedModel.lhs` (d/dt by the chain rule) and the gradients are `LumpedModel.grad_gamma`.
# On the $\phi$ rows, $Q_j$ is the unknown actuator torque. On the platform rows it is the given
# external force $F_P$ on the platform. $\partial\Gamma/\partial\phi$ is diagonal, shown in its
# simplified form from `ParallelRobot.jacobian_phi`:

# %%
lam = sp.symbols("lambda1:4", real=True)
Q_sym = sp.symbols("Q1:4", real=True)
F_sym = sp.symbols("F_PX F_PY F_PZ", real=True)
forces = list(Q_sym) + list(F_sym)
angles = list(par.beta) + list(par.phi)
CHECKS["dGamma/dphi: jacobian_phi = grad_gamma (diagonal)"] = all(
    zero(model.grad_gamma[i, j] - (par.jacobian_phi[i, i] if i == j else 0), angles)
    for i in range(3) for j in range(3))


def constraint_term(i, j):
    """lambda_i dGamma_i/dq_j, written as 2 a lambda_i (...) or 2 lambda_i (...) (display form;
    the gradient is jacobian_phi on the phi rows and grad_gamma on the platform rows)."""
    if j < 3:
        if j != i:
            return sp.S.Zero
        bracket = sp.collect(sp.expand(par.jacobian_phi[i, i] / (2 * par.a)),
                             [sp.sin(par.phi[i]), sp.cos(par.phi[i])])
        return 2 * par.a * lam[i] * bracket
    return 2 * lam[i] * sp.expand(model.grad_gamma[i, j] / 2)


derived_rows = []           # (lhs - rhs) of each derived equation
for j in range(6):
    lhs = sp.collect(model.lhs[j], model.ddq + [g], sp.factor)
    rhs = forces[j] + sum(constraint_term(i, j) for i in range(3))
    derived_rows.append(model.lhs[j] - rhs)
    display(Math(f"{L(lhs)} = {L(rhs)}"))

# %% [markdown]
# The platform rows are linear in $\lambda$, $(\partial\Gamma/\partial p)^T\lambda = E_p - F_P$
# (with $E$ the left-hand sides). `parallel_id_steps` solves them with the adjugate, and the
# actuator rows then give $Q_i = E_{\phi_i} - \lambda_i\,\partial\Gamma_i/\partial\phi_i$.
#
# ### Side by side with the paper's printed equations
#
# The paper's equations are typed in below as printed, in the same symbols (the paper's
# $\phi_{11}, \phi_{12}, \phi_{13}$ are $\phi_1, \phi_2, \phi_3$ here). First the energies
# (eqs. 39–45) and the Lagrangian (eq. 46):

# %%
m_p, m_a, m_b, a, h, r = model.m_p, model.m_a, model.m_b, par.a, par.h, par.r
X, Y, Z = par.p
dphi, ddphi = model.dq[:3], model.ddq[:3]
half = sp.Rational(1, 2)
printed = {
    "39": half * m_p * speed2,
    "40": [half * (m_a * a**2 / 3) * dphi[i]**2 for i in range(3)],
    "41": [half * m_p * speed2 + half * m_b * a**2 * dphi[i]**2 for i in range(3)],
    "43": m_p * g * Z,
    "44": [half * m_a * g * a * sp.sin(par.phi[i]) for i in range(3)],
    "45": [m_b * g * (Z + a * sp.sin(par.phi[i])) for i in range(3)],
    "46": (half * (m_p + 3 * m_b) * speed2
           + half * (m_a * a**2 / 3 + m_b * a**2) * sum(dphi)      # sic: rates not squared
           - (m_p + 3 * m_b) * g * Z
           - (m_a / 2 + m_b) * g * a * sum(sp.sin(f) for f in par.phi)),
}
energy_rows = [("39", "K_p", parts["K_p"], printed["39"]),
               ("40", "K_{a1}", parts["K_a"][0], printed["40"][0]),
               ("41", "K_{b1}", parts["K_b"][0], printed["41"][0]),
               ("43", "U_p", parts["U_p"], printed["43"]),
               ("44", "U_{a1}", parts["U_a"][0], printed["44"][0]),
               ("45", "U_{b1}", parts["U_b"][0], printed["45"][0]),
               ("46", r"\mathcal L", model.lagrangian, printed["46"])]
agree = {}
rows = []
for eq, name, ours, theirs in energy_rows:
    agree[eq] = zero(ours - theirs, angles)
    rows.append([eq, f"${name}$", f"${L(theirs)}$", "yes" if agree[eq] else "**no**"])
md_table(["eq.", "quantity", "as printed", "= derived?"], rows)
CHECKS["eqs. 39, 40, 43, 44, 45 as printed = derived"] = all(
    agree[e] for e in ("39", "40", "43", "44", "45"))

# %% [markdown]
# **Erratum in eq. 41.** The printed $K_{bi}$ has $m_p$ where $m_b$ belongs: the halves of the
# rods at $C_i$ move with the platform. With $m_p$ the sum (38) would count the platform four
# times, $(m_p + 3m_p)$, and not $(m_p + 3m_b)$ as eqs. 46–49 print. SymPy shows the
# difference, that $m_p \to m_b$ repairs it, and which platform equation the printed form
# would give:

# %%
diff41 = sp.factor(printed["41"][0] - parts["K_b"][0])
fixed41 = [printed["41"][i].subs(m_p, m_b) for i in range(3)]
show(r"K_{b1}^{\text{printed}} - K_{b1}", diff41)
CHECKS["eq. 41 as printed differs from the derived K_bi"] = not agree["41"]
CHECKS["eq. 41 with m_p -> m_b = derived K_bi"] = all(
    zero(fixed41[i] - parts["K_b"][i], angles) for i in range(3))
L41 = parts["K_p"] + sum(parts["K_a"]) + sum(printed["41"]) - model.potential
L41_fixed = parts["K_p"] + sum(parts["K_a"]) + sum(fixed41) - model.potential


def euler_lagrange(lagrangian, j):
    return sp.expand(model.rate(sp.diff(lagrangian, model.dq[j])) - sp.diff(lagrangian, model.q[j]))


show(r"\text{X row from the printed eq. 41:}\quad \frac{d}{dt}\frac{\partial\mathcal L}"
     r"{\partial\dot X_p} - \frac{\partial\mathcal L}{\partial X_p}",
     sp.factor(euler_lagrange(L41, 3)), "(eq. 47 prints (m_p + 3 m_b))")
CHECKS["eq. 41 corrected: L = derived"] = zero(L41_fixed - model.lagrangian, angles)
CHECKS["eq. 41 printed: L != derived"] = not zero(L41 - model.lagrangian, angles)
print("L with printed eq. 41 = derived L:", not CHECKS["eq. 41 printed: L != derived"],
      "| with m_b:", CHECKS["eq. 41 corrected: L = derived"])

# %% [markdown]
# **Erratum in eq. 46.** The printed Lagrangian has the actuator rates unsquared,
# $(\dot\phi_{11} + \dot\phi_{12} + \dot\phi_{13})$. Eqs. 40 and 41 have the squares. A term
# linear in the rates has a constant $\partial\mathcal L/\partial\dot\phi$, so it adds no
# inertia: the $\phi$ rows of eq. 35 would lose $(\frac13 m_a a^2 + m_b a^2)\ddot\phi$, which
# eqs. 50–52 do print. SymPy shows the difference from the derived Lagrangian, the
# Euler–Lagrange $\phi_1$ row that the printed form gives, and that the squared form is the
# derived Lagrangian exactly:

# %%
L46 = printed["46"]
L46_fixed = L46.subs({dx: dx**2 for dx in dphi})
show(r"\mathcal L^{\text{printed (46)}} - \mathcal L",
     sp.factor(sp.expand(L46 - model.lagrangian)))
show(r"\text{the }\phi_1\text{ row from the printed eq. 46}", sp.factor(euler_lagrange(L46, 0)),
     "(eq. 50 has the inertia term as well)")
CHECKS["eq. 46 as printed differs from the derived L"] = not agree["46"]
CHECKS["eq. 46 with squared rates = derived L"] = zero(L46_fixed - model.lagrangian, angles)
show(r"\mathcal L^{\text{(46), rates squared}} - \mathcal L",
     sp.expand(L46_fixed - model.lagrangian))

# %% [markdown]
# Two more slips of §V, in the text rather than the formulas. The derivation docstring lists
# them too:
# - **Q indexing.** Eq. 36 numbers $q_1..q_3 = \phi$ and $q_4..q_6 = (X_p, Y_p, Z_p)$. With
#   eq. 35 indexed by eq. 36, the actuator torques are $Q_1..Q_3$ and the platform force is
#   $Q_4..Q_6$. The text and eqs. 47–52 swap these: they call the torques $Q_4..Q_6$ and the
#   force $Q_1..Q_3 = (F_{PX}, F_{PY}, F_{PZ})$. Here the torques are $Q_1..Q_3$ and the force
#   is $F_P$, by name.
# - **The $U_{ai}$ label.** The text after eq. 42 calls $U_{ai}$ "the potential energy of the
#   two connecting rods". Eq. 44 is the input link's energy (its centre of mass is at
#   mid-length), and $U_{bi}$ (eq. 45) is the rods'. "Gravity points in the z direction" must
#   read $-z$, because $U_p = +m_p g Z_p$.
#
# **Eqs. 47–52 as printed** (with the paper's $Q_4..Q_6$ for the actuator torques), against the
# derived equations above. SymPy proves each printed equation equal to the derived one. So
# eqs. 47–52 are right: they follow from the *corrected* eqs. 41 and 46, not from the
# printed ones.

# %%
Qp = sp.symbols("Q4:7", real=True)
cb, sb = [sp.cos(x) for x in par.beta], [sp.sin(x) for x in par.beta]
cp, s_phi = [sp.cos(x) for x in par.phi], [sp.sin(x) for x in par.phi]
ddX, ddY, ddZ = model.ddq[3:]
printed_eqs = {}
for i in range(3):                                      # eqs. 50-52: the phi rows
    printed_eqs[50 + i] = (i, sp.Eq(
        (m_a * a**2 / 3 + m_b * a**2) * ddphi[i] + (m_a / 2 + m_b) * g * a * cp[i],
        Qp[i] + 2 * a * lam[i] * ((X * cb[i] + Y * sb[i] + h - r) * s_phi[i] - Z * cp[i]),
        evaluate=False))
printed_eqs[47] = (3, sp.Eq((m_p + 3 * m_b) * ddX, F_sym[0] + 2 * sp.Add(*[
    lam[i] * (X + h * cb[i] - r * cb[i] - a * cb[i] * cp[i]) for i in range(3)]), evaluate=False))
printed_eqs[48] = (4, sp.Eq((m_p + 3 * m_b) * ddY, F_sym[1] + 2 * sp.Add(*[
    lam[i] * (Y + h * sb[i] - r * sb[i] - a * sb[i] * cp[i]) for i in range(3)]), evaluate=False))
printed_eqs[49] = (5, sp.Eq((m_p + 3 * m_b) * ddZ + (m_p + 3 * m_b) * g, F_sym[2] + 2 * sp.Add(*[
    lam[i] * (Z - a * s_phi[i]) for i in range(3)]), evaluate=False))
rename = dict(zip(Qp, Q_sym))                           # the paper's Q4..6 are our Q1..3
rows = []
for eq in sorted(printed_eqs):
    j, equation = printed_eqs[eq]
    same = zero((equation.lhs - equation.rhs).xreplace(rename) - derived_rows[j], angles)
    CHECKS[f"eq. {eq} as printed = derived row {model.q[j]}"] = same
    display(Math(rf"\text{{({eq})}}\quad {L(equation.lhs)} = {L(equation.rhs)}"
                 + (r"\qquad\checkmark" if same else r"\qquad\text{DIFFERS}")))
print("eqs. 47-52 as printed = the derived equations:",
      all(CHECKS[k] for k in CHECKS if k.startswith("eq. 4") or k.startswith("eq. 5")))

# %% [markdown]
# ## 3. Coupling: the arm's base force is the platform's external force
#
# `inverse_dynamics_program` (`derive/dynamics.py`) composes the two parts into one program.
# `motion_steps` gives the platform's $p, \dot p, \ddot p$ from the actuator motion. Then
# `rnea_steps` runs with `base_acc` $= \ddot p$, and `parallel_id_steps` runs with the
# external platform force
#
# $$F_P = f_{\mathrm{base}}[0{:}3],$$
#
# the force the arm exerts on the platform at its base. The arm's moment $f_{\mathrm{base}}
# [3{:}6]$ does no work on a platform that cannot turn. The parallelograms carry it (ideal
# joints), and in this model it changes no actuator torque. This is the paper's "forces caused
# by weight and movement of serial mechanism".
#
# Three checks at the paper's example configuration ($\phi = (70°, 85°, 65°)$,
# $\theta = (45°, 50°, 160°, 60°, 35°)$). (a) At rest, $F_P$ is the arm's weight,
# $(\sum_i m_i)\,g$. (b) The platform force reaches the actuators as $-J^T F_P$ (virtual work;
# $J = dp/d\phi$ from the generated kinematics), which is independent of the Lagrange solution.
# (c) In a moving state, `inverse_dynamics` is `serial_rnea` followed by `parallel_id` with
# that force.

# %%
PHI0 = np.radians([70.0, 85.0, 65.0])                     # the paper's example (§IV)
THETA0 = np.radians([45.0, 50.0, 160.0, 60.0, 35.0])
zeros3, zeros5 = np.zeros(3), np.zeros(5)
tau_rest, f_rest, _ = dyn.serial_rnea(THETA0, zeros5, zeros5, zeros3)
arm_mass = sum(link.mass for link in robot.serial.links)
CHECKS["(a) at rest F_P = arm weight"] = np.allclose(f_rest[:3], arm_mass * np.array(robot.gravity),
                                                     rtol=1e-13, atol=1e-12)
print(f"(a) at rest: F_P = {f_rest[:3]} N = (sum m_i = {arm_mass:g} kg) x g;"
      f" moment on the platform {f_rest[3:]} N m")
Q_arm, lam_arm, st1 = dyn.parallel_id(PHI0, zeros3, zeros3, f_rest[:3])
Q_bare, lam_bare, st2 = dyn.parallel_id(PHI0, zeros3, zeros3, zeros3)
J_ex, _, st3 = kin.parallel_jacobian(PHI0, robot.parallel.mode)
gap_vw = np.abs((Q_arm - Q_bare) - (-J_ex.T @ f_rest[:3])).max()
CHECKS["(b) Q(F_P) - Q(0) = -J^T F_P"] = st1 == st2 == st3 == 0 and gap_vw < 1e-10
print(f"(b) Q with the arm {Q_arm} N m, without {Q_bare} N m; "
      f"|(Q_arm - Q_bare) + J^T F_P| = {gap_vw:.1e}")
q_mid = np.concatenate([PHI0, THETA0])
dq_mid = rng.uniform(-0.5, 0.5, 8)
ddq_mid = rng.uniform(-1.0, 1.0, 8)
tau_id, st4 = dyn.inverse_dynamics(q_mid, dq_mid, ddq_mid)
_, _, ddp_mid, st5 = dyn.platform_motion(q_mid[:3], dq_mid[:3], ddq_mid[:3])
tau_arm_mid, f_base_mid, st7 = dyn.serial_rnea(q_mid[3:], dq_mid[3:], ddq_mid[3:], ddp_mid)
Q_mid, _, st6 = dyn.parallel_id(q_mid[:3], dq_mid[:3], ddq_mid[:3], f_base_mid[:3])
gap_c = np.abs(tau_id - np.concatenate([Q_mid, tau_arm_mid])).max()
CHECKS["(c) inverse_dynamics = serial_rnea then parallel_id(F_P = f_base[:3])"] = (
    st4 == st5 == st6 == st7 == 0 and gap_c < 1e-10)
print(f"(c) max |inverse_dynamics - composition| = {gap_c:.1e}")

# %% [markdown]
# ## 4. Numbers along a demonstration trajectory
#
# All eight joints follow smooth sinusoids around the paper's example configuration,
# $q_j(t) = q_{0,j} + A_j\sin(2\pi f_j t)$, with analytic velocities and accelerations, over
# 4 s. (The notebook builds this small trajectory itself and depends on no trajectory
# module.) The platform must assemble all along
# (`platform_motion` status 0) and stay away from both kinds of singularity of the parallel
# robot. The arm must stay inside the robot file's joint limits.

# %%
Q0 = np.concatenate([PHI0, THETA0])
AMPLITUDE = np.radians([8.0, 6.0, 7.0, 30.0, 20.0, 8.0, 40.0, 30.0])
FREQUENCY = np.array([0.5, 0.4, 0.6, 0.5, 0.35, 0.45, 0.6, 0.7])     # Hz
OMEGA = 2 * np.pi * FREQUENCY


def demo_state(t):
    """(len(t), 8) q, dq, ddq of the demonstration trajectory at times t (s)."""
    arg = OMEGA * np.asarray(t, dtype=float)[:, None]
    return (Q0 + AMPLITUDE * np.sin(arg), AMPLITUDE * OMEGA * np.cos(arg),
            -AMPLITUDE * OMEGA**2 * np.sin(arg))


times = np.linspace(0.0, 4.0, 401)
q, dq, ddq = demo_state(times)
p, dp, ddp, motion_status = dyn.platform_motion(q[:, :3], dq[:, :3], ddq[:, :3])
_, measures, _ = kin.parallel_jacobian(q[:, :3], robot.parallel.mode)
limits = np.radians(np.array(robot.joint_limits_deg))
CHECKS["trajectory assembles (platform_motion status 0)"] = bool(np.all(motion_status == 0))
CHECKS["trajectory inside the joint limits"] = bool(
    np.all((q >= limits[:, 0]) & (q <= limits[:, 1])))
CHECKS["trajectory away from singularities (|measures| > 0.05)"] = bool(
    np.abs(measures).min() > 0.05)
print(f"platform travel: {np.ptp(p, axis=0)} m, peak |ddp| = "
      f"{np.linalg.norm(ddp, axis=1).max():.2f} m/s^2; smallest |singularity measure| "
      f"(direct, inverse) = {np.abs(measures).min(axis=0)}")

# %% [markdown]
# **The eight actuator torques** from the generated `inverse_dynamics` (the paper's Figs. 4–8 for
# $\tau_1..\tau_5$ and Figs. 9–11 for the parallel actuators, which the paper calls $Q_4..Q_6$).
# The paper's trajectory and masses are not published, so the curves cannot be compared with
# its figures. Dashed lines show what the coupling adds. For the arm it is the same motion on a
# fixed base ($\ddot p = 0$). For the parallel actuators it is the same motion without the
# arm's force on the platform ($F_P = 0$).

# %%
t0 = time.perf_counter()
tau, id_status = dyn.inverse_dynamics(q, dq, ddq)
id_time = time.perf_counter() - t0
tau_fixed_base, _, _ = dyn.serial_rnea(q[:, 3:], dq[:, 3:], ddq[:, 3:], np.zeros(3))
Q_no_arm, _, _ = dyn.parallel_id(q[:, :3], dq[:, :3], ddq[:, :3], np.zeros(3))
CHECKS["inverse_dynamics status 0 along the trajectory"] = bool(np.all(id_status == 0))
labels = ([f"$Q_{i + 1}$ (paper $Q_{i + 4}$, Fig. {i + 9})" for i in range(3)]
          + [rf"$\tau_{i + 1}$ (Fig. {i + 4})" for i in range(5)])
reference_curves = list(Q_no_arm.T) + list(tau_fixed_base.T)
fig, axes = plt.subplots(2, 4, figsize=(15, 6.2), sharex=True, constrained_layout=True)
for k, ax in enumerate(axes.ravel()):
    ax.plot(times, tau[:, k], lw=1.6, label="hybrid robot (inverse_dynamics)")
    ax.plot(times, reference_curves[k], "--", lw=1.0, color="0.4",
            label="without the arm's force" if k < 3 else "arm on a fixed base")
    ax.set_title(labels[k], fontsize=10)
    ax.grid(alpha=0.3)
    if k % 4 == 0:
        ax.set_ylabel("torque (N m)")
    if k >= 4:
        ax.set_xlabel("t (s)")
    if k in (0, 3):
        ax.legend(fontsize=7, loc="best")
show_figure(fig)
md_table(["actuator"] + [f"$Q_{i + 1}$" for i in range(3)] + [f"$\\tau_{i + 1}$" for i in range(5)],
         [["peak, hybrid (N m)"] + [f"{v:.3f}" for v in np.abs(tau).max(axis=0)],
          ["peak, uncoupled (N m)"]
          + [f"{v:.3f}" for v in np.abs(np.stack(reference_curves, 1)).max(axis=0)]])

# %% [markdown]
# **Eq. 35 holds along the trajectory.** The six left-hand sides of the *folded* model
# (`lumped_model(robot)`), evaluated with `lambdify` at the generated platform motion, equal
# $Q_j + \sum_i\lambda_i\,\partial\Gamma_i/\partial q_j$. Here $Q_j$ and $\lambda$ come from
# the generated `parallel_id`, and $F_P$ is the arm's force.

# %%
folded = lumped_model(robot)
lhs_numeric = sp.lambdify([folded.q, folded.dq, folded.ddq], folded.lhs, "numpy")
grad_numeric = sp.lambdify([folded.q], folded.grad_gamma, "numpy")
tau_arm, f_base, rnea_status = dyn.serial_rnea(q[:, 3:], dq[:, 3:], ddq[:, 3:], ddp)
Q_par, lam_par, _ = dyn.parallel_id(q[:, :3], dq[:, :3], ddq[:, :3], f_base[:, :3])
worst35 = 0.0
for k in range(0, len(times), 10):
    x = np.concatenate([q[k, :3], p[k]])
    E = np.array(lhs_numeric(x, np.concatenate([dq[k, :3], dp[k]]),
                             np.concatenate([ddq[k, :3], ddp[k]])), dtype=float)
    constraint_forces = np.array(grad_numeric(x), dtype=float).T @ lam_par[k]
    rhs = np.concatenate([Q_par[k], f_base[k, :3]]) + constraint_forces
    worst35 = max(worst35, np.abs(E - rhs).max() / np.abs(E).max())
CHECKS["eq. 35 residual along the trajectory < 1e-10"] = worst35 < 1e-10
print(f"max |E_j - Q_j - sum lambda_i dGamma_i/dq_j| / max |E_j| = {worst35:.1e} (41 samples)")

# %% [markdown]
# **Power balance.** With no tool wrench, the actuators' power equals the rate of change of
# the whole robot's energy: $\sum_j\tau_j\dot q_j = \frac{d}{dt}(K + U)$. The energy is that of
# the lumped parallel model (`parallel_energy`) plus that of the arm on the moving platform
# (`serial_energy` with the platform's $p, \dot p$; its potential is in the ground frame). The
# derivative is an 8th-order central difference of the energy along the analytic trajectory,
# step 1 ms, so it does not use the dynamics at all.

# %%
D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def total_energy(t):
    qe, dqe, _ = demo_state(t)
    pe, dpe, _, st = dyn.platform_motion(qe[:, :3], dqe[:, :3], np.zeros((len(t), 3)))
    parallel, st2 = dyn.parallel_energy(qe[:, :3], dqe[:, :3])
    arm, st3 = dyn.serial_energy(qe[:, 3:], dqe[:, 3:], pe, dpe)
    assert np.all(st == 0) and np.all(st2 == 0) and np.all(st3 == 0)
    return parallel.sum(-1) + arm.sum(-1)


step = 1e-3
energy_rate = sum(w * total_energy(times + k * step) for k, w in zip(range(-4, 5), D1)) / step
power = np.sum(tau * dq, axis=-1)
residual = power - energy_rate
power_residual = np.abs(residual).max() / np.abs(power).max()
CHECKS["power balance residual / max power < 1e-8"] = power_residual < 1e-8
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 3.8), constrained_layout=True)
ax1.plot(times, power, lw=1.6, label=r"$\sum_j \tau_j \dot q_j$")
ax1.plot(times, energy_rate, "--", lw=1.2, label=r"$\frac{d}{dt}(K + U)$ (finite differences)")
ax1.set(xlabel="t (s)", ylabel="power (W)", title="actuator power and energy rate")
ax1.legend(fontsize=8)
ax1.grid(alpha=0.3)
ax2.plot(times, residual, lw=1.0, color="C3")
ax2.set(xlabel="t (s)", ylabel="residual (W)",
        title=f"residual; max / max power = {power_residual:.1e}")
ax2.grid(alpha=0.3)
show_figure(fig)
print(f"peak power {np.abs(power).max():.2f} W; max |residual| = {np.abs(residual).max():.1e} W")

# %% [markdown]
# **Pinocchio's RNEA for the arm.** `validate/reference_pinocchio.py` builds an independent
# Pinocchio model from the same robot file: the arm on three massless prismatic joints for the
# platform translation. It imports nothing from the project. Along the trajectory, it gets the
# generated platform motion $(p, \dot p, \ddot p)$ and the arm's joint motion, and it must give
# the same joint torques and the same wrench on the platform. A second run moves the platform
# elsewhere and gives it another velocity, with the same acceleration. Pinocchio's torques do
# not change, which confirms §1: only $\ddot p$ (and gravity) matter.

# %%
VALIDATE = Path(hybrid8.__file__).resolve().parents[1] / "validate"
if str(VALIDATE) not in sys.path:
    sys.path.insert(0, str(VALIDATE))
from reference_pinocchio import build  # noqa: E402

reference = build(tomllib.loads(default_robot_text()))
shift_p, shift_v = np.array([0.4, -0.3, 0.2]), np.array([1.5, 0.7, -0.9])
err_tau = err_f = err_id = err_shift = 0.0
for k in range(len(times)):
    ref_tau, ref_f = reference.rnea(p[k], dp[k], ddp[k], q[k, 3:], dq[k, 3:], ddq[k, 3:])
    scale_tau, scale_f = max(1.0, np.abs(ref_tau).max()), max(1.0, np.abs(ref_f).max())
    err_tau = max(err_tau, np.abs(tau_arm[k] - ref_tau).max() / scale_tau)
    err_id = max(err_id, np.abs(tau[k, 3:] - ref_tau).max() / scale_tau)
    err_f = max(err_f, np.abs(f_base[k] - ref_f).max() / scale_f)
    moved_tau, _ = reference.rnea(p[k] + shift_p, dp[k] + shift_v, ddp[k], q[k, 3:], dq[k, 3:],
                                  ddq[k, 3:])
    err_shift = max(err_shift, np.abs(moved_tau - ref_tau).max() / scale_tau)
CHECKS["Pinocchio: serial_rnea tau, relative < 1e-9"] = err_tau < 1e-9
CHECKS["Pinocchio: arm part of inverse_dynamics, relative < 1e-9"] = err_id < 1e-9
CHECKS["Pinocchio: f_base (wrench on the platform), relative < 1e-9"] = err_f < 1e-9
CHECKS["Pinocchio: platform position and velocity change no torque"] = err_shift < 1e-12
md_table(["compared with Pinocchio (401 states)", "max relative difference"],
         [["`serial_rnea` τ (base_acc = platform ddp)", f"{err_tau:.1e}"],
          ["`inverse_dynamics` τ1..τ5", f"{err_id:.1e}"],
          ["`serial_rnea` f_base (force, moment on the platform)", f"{err_f:.1e}"],
          ["Pinocchio itself: p, dp shifted, same ddp", f"{err_shift:.1e}"]])

# %% [markdown]
# The programs can also be run step by step with `hybrid8.program.evaluate` (plain floats, the
# command line's SymPy path), with no generated code involved. At one state of the trajectory
# the result must equal the generated NumPy:

# %%
programs = dynamics_programs(robot)
id_prog = next(pr for pr in programs if pr.name == "inverse_dynamics")
k = 137
out = evaluate(id_prog, q=q[k], dq=dq[k], ddq=ddq[k], f_tool=np.zeros(6))
gap_eval = np.abs(np.array(out["tau"]) - tau[k]).max()
CHECKS["evaluate(inverse_dynamics program) = generated inverse_dynamics"] = gap_eval < 1e-10
print(f"t = {times[k]:.2f} s: tau = {np.array(out['tau'])} N m; max |evaluate - generated| = "
      f"{gap_eval:.1e}")

# %% [markdown]
# ## 5. Operation counts of the generated dynamics
#
# `dynamics_programs(robot)` hands the generator six programs. `lower` applies common-subexpression
# elimination over each one, and `count_operations` counts what the C and NumPy print: real
# multiplications, additions, divisions and function calls (sin/cos, sqrt). The counts are given
# before and after CSE. Each generated docstring quotes its after-CSE count, and the table checks
# it. The last column is the measured NumPy time per state, from a batch of 401 states (the
# trajectory).

# %%
programs = [pr for pr in programs if pr.name in ("serial_rnea", "serial_energy", "platform_motion",
                                                 "parallel_id", "parallel_energy", "inverse_dynamics")]
generated_costs = {}
for pr in programs:
    doc = getattr(dyn, pr.name).__doc__
    m = re.search(r"Cost per evaluation: (\d+) mul, (\d+) add, (\d+) div, (\d+) calls", doc)
    generated_costs[pr.name] = tuple(int(x) for x in m.groups())
numpy_args = {"serial_rnea": (q[:, 3:], dq[:, 3:], ddq[:, 3:], ddp),
              "serial_energy": (q[:, 3:], dq[:, 3:], p, dp),
              "platform_motion": (q[:, :3], dq[:, :3], ddq[:, :3]),
              "parallel_id": (q[:, :3], dq[:, :3], ddq[:, :3], f_base[:, :3]),
              "parallel_energy": (q[:, :3], dq[:, :3]),
              "inverse_dynamics": (q, dq, ddq)}
rows = []
costs_match = True
for pr in programs:
    before = count_operations(lower(pr, cse=False))
    after = count_operations(lower(pr))
    counts = (after["mul"], after["add"], after["div"], after["call"])
    costs_match &= counts == generated_costs[pr.name]
    function = getattr(dyn, pr.name)
    t0 = time.perf_counter()
    for _ in range(5):
        function(*numpy_args[pr.name])
    per_state = (time.perf_counter() - t0) / 5 / len(times)
    rows.append([f"`{pr.name}`", len(pr.steps),
                 f"{before['mul']} / {before['add']} / {before['div']} / {before['call']}",
                 f"{after['mul']} / {after['add']} / {after['div']} / {after['call']}",
                 "yes" if counts == generated_costs[pr.name] else "**no**",
                 f"{per_state * 1e6:.2f}"])
md_table(["program", "steps", "before CSE: mul / add / div / call",
          "after CSE: mul / add / div / call", "= docstring", "NumPy µs / state"], rows)
CHECKS["operation counts = the generated docstrings"] = costs_match
mul = {name: cost[0] for name, cost in generated_costs.items()}
chain = mul["platform_motion"] + mul["serial_rnea"] + mul["parallel_id"]
print(f"inverse_dynamics: {mul['inverse_dynamics']} mul. The chain a caller would otherwise run "
      f"(platform_motion for ddp, "
      f"serial_rnea, parallel_id, which recomputes the motion): {chain} mul; serial_rnea + "
      f"parallel_id alone: {mul['serial_rnea'] + mul['parallel_id']} mul")

# %% [markdown]
# The whole-robot `inverse_dynamics` computes the platform motion once and hands its $\ddot p$ to the arm and
# its Jacobians to the Lagrange rows. So it costs about as much as `serial_rnea` and
# `parallel_id` together, and much less than the chain of separate calls.
#
# ## 6. The mass matrix and the base parameters
#
# The robot's kinetic energy is a quadratic form in the actuator rates. The lumped parallel
# model's is constant in $(\dot\phi, \dot p)$ (its blocks $K_{\phi\phi}, K_{\phi p}, K_{pp}$); the
# arm's, in $(\dot p, \dot\theta)$, comes from the composite-rigid-body algorithm
# (`hybrid8.crba`: the blocks $m I$, $M_{p\theta}$, $M$). With $\dot p = J \dot\phi$, $J$ the
# derived parallel Jacobian,
#
# $$M_8 = \begin{pmatrix} K_{\phi\phi} + K_{\phi p} J + J^T K_{\phi p}^T + J^T (K_{pp} + m I) J & J^T M_{p\theta} \\
# M_{p\theta}^T J & M \end{pmatrix}.$$
#
# This is a derivation from the energies, independent of the Newton–Euler + Lagrange equations
# of `inverse_dynamics`: along the trajectory, `inverse_dynamics` $= M_8 \ddot q + h$ with $h$ =
# `nle` and $\tfrac12 \dot q^T M_8 \dot q$ = the kinetic energy.

# %%
from hybrid8.base_parameters import base_parameters
from hybrid8.hybrid_control import kinetic_blocks

K_aa, K_ap, K_pp = kinetic_blocks(robot)
display(Math(r"K_{\phi\phi} = " + sp.latex(K_aa) + r",\quad K_{\phi p} = " + sp.latex(K_ap)
             + r",\quad K_{pp} = " + sp.latex(K_pp)))
M8, m8_status = dyn.mass_matrix(q)
h8, h8_status = dyn.nle(q, dq)
gap_m = np.abs(np.einsum("nij,nj->ni", M8, ddq) + h8 - tau).max() / np.abs(tau).max()
kinetic = dyn.parallel_energy(q[:, :3], dq[:, :3])[0][:, 0] + dyn.serial_energy(q[:, 3:], dq[:, 3:], p, dp)[0][:, 0]
gap_k = np.abs(0.5 * np.einsum("ni,nij,nj->n", dq, M8, dq) - kinetic).max() / np.abs(kinetic).max()
CHECKS["inverse_dynamics = M ddq + h along the trajectory (energies vs equations of motion)"] = gap_m < 1e-10
CHECKS["1/2 dq^T M dq = kinetic energy"] = gap_k < 1e-12
CHECKS["M symmetric positive definite"] = bool(np.allclose(M8, np.swapaxes(M8, 1, 2), rtol=0, atol=0)
                                              and np.linalg.eigvalsh(M8).min() > 0)
print(f"max |M ddq + h - inverse_dynamics| / max |tau| = {gap_m:.1e}; kinetic energy {gap_k:.1e}; "
      f"smallest eigenvalue of M {np.linalg.eigvalsh(M8).min():.3g} kg m^2")

# %% [markdown]
# The torques are linear in the 53 standard inertial parameters (per arm link: mass, first moment,
# inertia about the frame origin; the parallel robot's $m_p, m_a, m_b$). `hybrid8.base_parameters`
# finds the combinations the torques determine (the base parameters) and their exact grouping:

# %%
bp = base_parameters(robot, True)
print(f"{len(bp.standard)} standard parameters, {bp.count} base parameters:")
for formula in bp.formulas:
    if "R_" in formula.split(" =")[0]:
        print("  " + formula)
Y, y_status = dyn.regressor(q, dq, ddq)
beta = np.array([float(v) for v in bp.values])
gap_y = np.abs(Y @ beta - tau).max() / np.abs(tau).max()
CHECKS["regressor x base parameters = inverse_dynamics"] = gap_y < 1e-12
L1 = exact(robot.serial.L1)
zz1 = bp.grouping[bp.names.index("ZZR_1")]
CHECKS["ZZR_1 = ZZ_1 + YY_2 + YY_3 + L1^2 (m_3 + m_4 + m_5), exactly"] = all(
    zz1[bp.standard.index(name)] == value for name, value in
    [("ZZ_1", 1), ("YY_2", 1), ("YY_3", 1), ("m_3", L1**2), ("m_4", L1**2), ("m_5", L1**2)]) \
    and sum(1 for x in zz1 if x != 0) == 6
mp_row = bp.grouping[bp.names.index("mR_p")]
CHECKS["the platform mass absorbs the arm's masses"] = all(
    mp_row[bp.standard.index(f"m_{i}")] == 1 for i in range(1, 6))
stacked = Y.reshape(-1, bp.count)
singular = np.linalg.svd(stacked / np.linalg.norm(stacked, axis=0), compute_uv=False)
print(f"max |Y beta - tau| / max |tau| = {gap_y:.1e}; the trajectory's stacked regressor: condition "
      f"number {singular[0] / singular[-1]:.3g} (columns scaled)")

# %% [markdown]
# ## 7. Assertions
#
# The notebook fails here if any claim above stops holding. Among them: the symbolic identities
# of the recursion, the derived energies against eqs. 39–45, the printed eqs. 41 and 46
# differing from the derived ones while their corrected forms (and eqs. 47–52 as printed)
# equal them, the coupling, eq. 35 along the trajectory, the power balance, and the agreement
# with Pinocchio to 1e-9 relative.

# %%
for name, passed in CHECKS.items():
    print(("ok    " if passed else "FAIL  ") + name)
failed = [name for name, passed in CHECKS.items() if not passed]
assert not failed, failed
assert err_tau < 1e-9 and err_id < 1e-9 and err_f < 1e-9, (err_tau, err_id, err_f)
assert power_residual < 1e-8, power_residual
assert zero(L46_fixed - model.lagrangian, angles) and not zero(L46 - model.lagrangian, angles)
print(f"\nall {len(CHECKS)} checks pass; notebook run time {time.perf_counter() - START:.1f} s")

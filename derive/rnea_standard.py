"""The arm's Newton-Euler recursion written in the standard inertial parameters (mass m, first
moment h = m c, rotational inertia J about the frame origin; :mod:`hybrid8.regressor`), for
inertial data given at run time (:mod:`hybrid8.identification`).

The outward pass is :func:`hybrid8.rnea.outward_steps`. Each link's wrench about its frame
origin, in link axes, is linear in (m, h, J):

    F = m dv + dw x h + w x (w x h),      N = J dw + w x (J w) + h x dv,

and the inward pass is the one of :mod:`hybrid8.rnea` with the moments about the frame origins:
f_i = R f_{i+1} + F_i, n_i = N_i + R n_{i+1} + P x R f_{i+1}, tau_i = n_i . z. With the robot
file's data it equals serial_rnea (validate/test_identification.py).
"""
from __future__ import annotations

import sympy as sp

from .builder import Builder
from .rnea import ArmDynamics, _link_frames, outward_steps
from .serial import JOINTS

__all__ = ["rnea_standard_steps"]


def rnea_standard_steps(model: ArmDynamics, theta, dtheta, ddtheta, base_acc, steps,
                        prefix: str = "rs_", trig=None):
    """Append the steps; return ((5,) tau, (3,) the force the arm exerts on the platform, base
    axes). ``model``: masses, firsts and origin_inertias (e.g.
    :meth:`ArmDynamics.from_standard`); no tool wrench."""
    emit = Builder.of(steps).with_prefix(prefix)
    cos, sin = emit.cos_sin("theta", theta) if trig is None else trig
    frames = _link_frames(model.arm, cos, sin)
    forces, moments = [], []
    for i, (w, dw, dv) in enumerate(outward_steps(model, frames, dtheta, ddtheta, base_acc,
                                                  emit)):
        m, h, J = model.masses[i], model.firsts[i], model.origin_inertias[i]
        forces.append(emit.vector(f"F{i + 1}", m * dv + dw.cross(h) + w.cross(w.cross(h))))
        moments.append(emit.vector(f"N{i + 1}", J * dw + w.cross(J * w) + h.cross(dv)))
    f, n = sp.zeros(3, 1), sp.zeros(3, 1)
    tau = [None] * JOINTS
    for i in reversed(range(JOINTS)):
        R, P = frames[i + 1]
        rf = R * f
        f_new = emit.vector(f"f{i + 1}", rf + forces[i])
        n = emit.vector(f"n{i + 1}", moments[i] + R * n + P.cross(rf))
        f = f_new
        tau[i] = n[2]
    R, _ = frames[0]
    return tau, [sp.expand(x) for x in -(R * f)]

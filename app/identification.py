"""Identification of the base parameters from measured torques, and excitation trajectories
that make it well conditioned: the library behind ``hybrid8 excite`` and ``hybrid8 identify``.

The whole robot's inverse dynamics is linear in its base parameters beta
(:mod:`hybrid8.base_parameters`): tau = Y(q, dq, ddq) beta, the regressor Y depending on the
geometry and gravity only. Stacking the samples of a trajectory gives an overdetermined linear
system solved by weighted least squares (Gautier & Khalil 1990; Swevers et al. 1997 for the
excitation):

1. ordinary least squares; the residuals give each actuator's noise deviation sigma_j
   (its n rows counted against its share, P / 8, of the unknowns);
2. every row divided by its sigma_j, least squares again, the sigma_j re-estimated from the
   new residuals (WEIGHTING_ROUNDS times): beta, and its covariance
   s^2 (W Y)^+ (W Y)^+T with s^2 the weighted residual's variance per degree of freedom; the
   standard deviations are its diagonal's square roots.

An excitation trajectory is a finite Fourier series per joint around a well-conditioned
centre, q_j(t) = q0_j + sum_l (a_jl sin(l w t) + b_jl (cos(l w t) - 1)), w = 2 pi / period,
scaled into the joint limits, the rate and acceleration bounds, and (for the legs) a box of
actuator angles where the platform assembles away from its direct singularity; among seeded
random candidates the one with the smallest condition number of the stacked, column-scaled
regressor is kept. Rates and accelerations are analytic (written to the CSV).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base_parameters import base_parameters
from ..regressor import PARALLEL_PARAMETERS
from ..robot import Robot

__all__ = ["IdentificationError", "Excitation", "Identification", "excite", "identify",
           "standard_from_base",
           "unphysical_links", "robot_file_text"]

#: bounds of an excitation: rates (rad/s) and accelerations (rad/s^2) per joint
MAX_RATE = 1.5
MAX_ACCELERATION = 6.0
#: smallest direct-singularity measure of the parallel robot along an excitation
#: (|det dGamma/dp| / (2 b)^3, dimensionless)
SINGULARITY_MARGIN = 0.05
#: reweightings of the least squares: the first residuals, of the unweighted fit, are dominated
#: by the large-torque actuators' rows and overstate the others' noise
WEIGHTING_ROUNDS = 3


class IdentificationError(ValueError):
    """Data or options that identification cannot use; one line saying why."""


@dataclass(frozen=True)
class Excitation:
    """An excitation trajectory: t (n,) s; q, dq, ddq (n, 8) rad, rad/s, rad/s^2 (phi1..3,
    theta1..5); condition_number of the stacked regressor (columns scaled to unit norm);
    period (s) and harmonics of the Fourier series; seed of the candidate search."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    condition_number: float
    period: float
    harmonics: int
    seed: int


@dataclass(frozen=True)
class Identification:
    """Estimated base parameters: names (P,), estimate (P,), std (P,) their standard
    deviations, prior (P,) the robot file's values; condition_number of the stacked weighted
    regressor (columns scaled to unit norm); residual_rms (8,) N m per actuator (Q1..Q3,
    tau1..tau5); noise_std (8,) the noise deviation estimated per actuator; samples used."""
    names: tuple
    estimate: np.ndarray
    std: np.ndarray
    prior: np.ndarray
    condition_number: float
    residual_rms: np.ndarray
    noise_std: np.ndarray
    samples: int

    def as_dict(self) -> dict:
        """The JSON form: one entry per parameter, and the fit's figures."""
        return {"parameters": [{"name": n, "estimate": float(e), "std": float(s),
                                "prior": float(p)}
                               for n, e, s, p in zip(self.names, self.estimate, self.std,
                                                     self.prior)],
                "condition_number": self.condition_number,
                "residual_rms_N_m": dict(zip(_ACTUATORS, map(float, self.residual_rms))),
                "noise_std_N_m": dict(zip(_ACTUATORS, map(float, self.noise_std))),
                "samples": self.samples}


_ACTUATORS = ("Q1", "Q2", "Q3", "tau1", "tau2", "tau3", "tau4", "tau5")


def _dynamics(robot: Robot):
    from ..generator.runtime import numpy_module
    return numpy_module(robot, "dynamics")


def _condition(Y: np.ndarray) -> float:
    """Condition number of the stacked regressor (rows, P) with unit-norm columns."""
    norms = np.linalg.norm(Y, axis=0)
    if not np.all(norms > 0):
        return math.inf
    singular = np.linalg.svd(Y / norms, compute_uv=False)
    return float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf


def _leg_centre(robot: Robot, dyn, rng) -> tuple[np.ndarray, float]:
    """The actuator angles (3,) rad, within the limits, with the largest direct-singularity
    margin among seeded samples, and that margin."""
    from ..generator.runtime import numpy_module
    kin = numpy_module(robot, "kinematics")
    limits = np.radians(np.array(robot.parallel.phi_limits))
    samples = rng.uniform(limits[:, 0], limits[:, 1], size=(4000, 3))
    _, measures, status = kin.parallel_jacobian(samples, robot.parallel.mode)
    margin = np.where(status == 0, np.abs(measures[:, 0]), -1.0)
    best = int(np.argmax(margin))
    if margin[best] <= SINGULARITY_MARGIN:
        raise IdentificationError("the parallel robot has no actuator angles within its limits far "
                         "enough from its direct singularity for an excitation")
    return samples[best], float(margin[best])


def _series(coefficients, omega, t):
    """q, dq, ddq (n, 8) of q_j = sum_l a_jl sin(l w t) + b_jl (cos(l w t) - 1)."""
    a, b = coefficients                                   # (8, L) each
    l = np.arange(1, a.shape[1] + 1)
    arg = omega * l[None, :] * t[:, None]                 # (n, L)
    s, c = np.sin(arg), np.cos(arg)
    q = s @ a.T + (c - 1) @ b.T
    dq = (c * (omega * l)) @ a.T - (s * (omega * l)) @ b.T
    ddq = -(s * (omega * l) ** 2) @ a.T - (c * (omega * l) ** 2) @ b.T
    return q, dq, ddq


def excite(robot: Robot, duration: float = 20.0, *, harmonics: int = 4, rate: float = 50.0,
           candidates: int = 30, seed: int = 0, leg_span_deg: float = 12.0) -> Excitation:
    """An excitation trajectory of ``duration`` s sampled at ``rate`` Hz (module docstring):
    inside the joint limits (a 5 % margin), |dq| <= MAX_RATE, |ddq| <= MAX_ACCELERATION, the
    legs within +-``leg_span_deg`` of a well-conditioned centre; the best of ``candidates``
    seeded random series by the regressor's condition number."""
    if not (duration > 0 and rate > 0 and harmonics >= 1 and candidates >= 1):
        raise IdentificationError("duration, rate, harmonics and candidates must be positive")
    dyn = _dynamics(robot)
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    period = duration / max(1, round(duration / 10.0))       # whole periods of about 10 s
    omega = 2 * math.pi / period
    limits = np.radians(np.array(robot.joint_limits_deg))
    centre, _ = _leg_centre(robot, dyn, rng)
    span = np.radians(leg_span_deg)
    lo = np.concatenate([np.maximum(limits[:3, 0], centre - span), limits[3:, 0]])
    hi = np.concatenate([np.minimum(limits[:3, 1], centre + span), limits[3:, 1]])
    margin = 0.05 * (hi - lo)
    lo, hi = lo + margin, hi - margin
    q0 = np.concatenate([centre, (limits[3:, 0] + limits[3:, 1]) / 2])
    q0 = np.clip(q0, lo, hi)
    check = t[:: max(1, len(t) // 300)]
    best = None
    for _ in range(candidates):
        coefficients = rng.standard_normal((2, 8, harmonics)) / np.arange(1, harmonics + 1)
        q, dq, ddq = _series(coefficients, omega, t)
        # scale each joint into its box around q0 and the rate and acceleration bounds
        up = np.where(q.max(0) > 0, (hi - q0) / np.maximum(q.max(0), 1e-300), np.inf)
        down = np.where(q.min(0) < 0, (q0 - lo) / np.maximum(-q.min(0), 1e-300), np.inf)
        scale = np.minimum.reduce([up, down, MAX_RATE / np.abs(dq).max(0),
                                   MAX_ACCELERATION / np.abs(ddq).max(0)])
        coefficients = coefficients * scale[None, :, None]
        q, dq, ddq = _series(coefficients, omega, check)
        q = q + q0
        Y, status = dyn.regressor(q, dq, ddq)
        if np.any(status != 0):
            continue
        condition = _condition(Y.reshape(-1, Y.shape[-1]))
        if best is None or condition < best[0]:
            best = (condition, coefficients)
    if best is None:
        raise IdentificationError("no excitation candidate keeps the platform assembled; lower "
                         "leg_span_deg")
    q, dq, ddq = _series(best[1], omega, t)
    q = q + q0
    Y, status = dyn.regressor(q, dq, ddq)
    if np.any(status != 0):
        raise IdentificationError("the excitation leaves the parallel robot's workspace between the "
                         "checked samples; lower leg_span_deg")
    return Excitation(t, q, dq, ddq, _condition(Y.reshape(-1, Y.shape[-1])), period,
                      harmonics, seed)


def identify(robot: Robot, q, dq, ddq, tau) -> Identification:
    """Weighted least-squares estimate of the whole robot's base parameters from (n, 8) joint
    positions, rates, accelerations (rad, rad/s, rad/s^2) and measured actuator torques
    (N m), the regressor of ``robot``'s geometry and gravity (module docstring)."""
    q, dq, ddq, tau = (np.asarray(x, dtype=float) for x in (q, dq, ddq, tau))
    n = len(q)
    bp = base_parameters(robot, True)
    if n * 8 < 2 * bp.count:
        raise IdentificationError(f"{n} samples give {8 * n} equations for {bp.count} base parameters: "
                         f"give at least {math.ceil(bp.count / 4)} samples")
    Y, status = _dynamics(robot).regressor(q, dq, ddq)
    bad = np.flatnonzero(status != 0)
    if bad.size:
        raise IdentificationError(f"sample {int(bad[0]) + 1}: the regressor fails there (status "
                         f"{int(status[bad[0]])}: the platform cannot assemble or is singular)")
    A = Y.reshape(-1, bp.count)
    b = tau.reshape(-1)
    estimate = np.linalg.lstsq(A, b, rcond=None)[0]
    dof = max(n - bp.count / 8, 1.0)
    for _ in range(WEIGHTING_ROUNDS):
        residual = (b - A @ estimate).reshape(n, 8)
        noise = np.sqrt((residual ** 2).sum(0) / dof)
        noise = np.where(noise > 0, noise, max(noise.max(), 1e-300))
        weights = np.tile(1.0 / noise, n)
        Aw, bw = A * weights[:, None], b * weights
        estimate, *_ = np.linalg.lstsq(Aw, bw, rcond=None)
    residual = (b - A @ estimate).reshape(n, 8)
    noise = np.sqrt((residual ** 2).sum(0) / dof)
    rw = bw - Aw @ estimate
    variance = float(rw @ rw) / max(len(bw) - bp.count, 1)
    pinv = np.linalg.pinv(Aw)
    std = np.sqrt(variance * np.einsum("ij,ij->i", pinv, pinv))
    residual = (b - A @ estimate).reshape(n, 8)
    return Identification(bp.names, estimate, std,
                          np.array([float(v) for v in bp.values]), _condition(Aw),
                          np.sqrt((residual ** 2).mean(0)), noise, n)


def _pseudo_inertia(m, h, J):
    """The 4x4 pseudo-inertia [[tr(J)/2 E - J, h], [h^T, m]] (Wensing, Kim & Slotine 2017):
    positive definite exactly where (m, h, J) is a physical rigid body."""
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(J) * np.eye(3) - J
    out[:3, 3] = out[3, :3] = h
    out[3, 3] = m
    return out


def unphysical_links(standard) -> list[str]:
    """The robot-file tables whose inertial data in (53,) ``standard`` is not a physical rigid
    body (a pseudo-inertia that is not positive definite; a parallel mass not positive)."""
    bad = []
    for i in range(5):
        m, mx, my, mz, xx, xy, yy, xz, yz, zz = standard[10 * i:10 * i + 10]
        J = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        if np.linalg.eigvalsh(_pseudo_inertia(m, [mx, my, mz], J)).min() <= 0:
            bad.append(f"[serial.link #{i + 1}]")
    bad += [f"[parallel] {key}" for key, m in zip(PARALLEL_PARAMETERS, standard[50:]) if m <= 0]
    return bad


def standard_from_base(robot: Robot, beta) -> np.ndarray:
    """(53,) standard parameters whose base parameters are ``beta`` (P,), near the robot
    file's: the weighted minimum-norm change of G pi = beta, each change in proportion to the
    parameter's size (the file's value plus 1 % of its kind's scale: mass M, first moment M L,
    inertia M L^2, M the robot's moving mass, L the arm's reach). The result need not be
    physical (:func:`unphysical_links`): the nearest physical parameters are a semidefinite
    program this module does not solve."""
    from ..regressor import standard_parameter_values
    bp = base_parameters(robot, True)
    G = np.array([[float(x) for x in row] for row in bp.grouping])       # (P, 53)
    prior = np.array([float(v) for v in standard_parameter_values(robot, True)])
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    total = sum(link.mass for link in s.links) + robot.parallel.m_p
    kinds = [name.rsplit("_", 1)[0] for name in bp.standard]
    size = np.array([total if k == "m" or name in PARALLEL_PARAMETERS else
                     total * reach if k in ("mx", "my", "mz") else total * reach ** 2
                     for k, name in zip(kinds, bp.standard)])
    W2 = (np.abs(prior) + 1e-2 * size) ** 2
    change = G @ prior - np.asarray(beta, dtype=float)
    return prior - W2 * (G.T @ np.linalg.solve((G * W2) @ G.T, change))


def robot_file_text(robot: Robot, standard, name: str, description: str) -> str:
    """A robot file with ``robot``'s geometry and the inertial data of the (53,) standard
    parameters ``standard`` (masses, centres of mass, inertias about them). Raises ValueError
    naming the link where a mass is not positive (the parameters are not physical)."""
    standard = np.asarray(standard, dtype=float)
    bad = unphysical_links(standard)
    if bad:
        raise IdentificationError(f"{', '.join(bad)}: the inertial data is not a physical "
                                  "rigid body (the least change of the robot file that has "
                                  "these base parameters); the robot file is not written")
    p, s = robot.parallel, robot.serial

    def numbers(values):
        return "[" + ", ".join(repr(float(v)) for v in values) + "]"

    lines = ["# hybrid8 robot file written by `hybrid8 identify --save-robot`: the geometry of",
             f"# {robot.source}, inertial data from identified base parameters.", "",
             "[robot]", f'name = "{name}"', f"gravity = {numbers(robot.gravity)}",
             f"description = {description!r}".replace("'", '"'), "", "[parallel]"]
    lines += [f"{key} = {getattr(p, key)!r}" for key in ("a", "b", "r", "h")]
    lines += [f"beta = {numbers(p.beta)}", f"mode = {p.mode}",
              "phi_limits = [" + ", ".join(numbers(x) for x in p.phi_limits) + "]"]
    for k, key in enumerate(PARALLEL_PARAMETERS):
        value = standard[50 + k]
        if not value > 0:
            raise IdentificationError(f"[parallel] {key}: the identified value {value:.6g} kg is not "
                             "positive")
        lines.append(f"{key} = {float(value)!r}")
    lines += ["", "[serial]"] + [f"{key} = {getattr(s, key)!r}" for key in ("L0", "L1", "L2", "L3")]
    for i, link in enumerate(s.links):
        m, mx, my, mz, xx, xy, yy, xz, yz, zz = standard[10 * i:10 * i + 10]
        if not m > 0:
            raise IdentificationError(f"[serial.link #{i + 1}] mass: the identified value {m:.6g} kg "
                             "is not positive")
        c = np.array([mx, my, mz]) / m
        J = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        I = J - m * ((c @ c) * np.eye(3) - np.outer(c, c))
        lines += ["", "[[serial.link]]", f"mass = {float(m)!r}", f"com = {numbers(c)}",
                  f"inertia = {numbers([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}",
                  f"limits = {numbers(link.limits)}"]
    lines += ["", "[codegen]", f'prefix = "{robot.prefix}"', ""]
    return "\n".join(lines)

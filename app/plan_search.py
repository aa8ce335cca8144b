"""The candidate search behind ``hybrid8 plan`` (:mod:`hybrid8.app.plan`): platform positions
(``parked``) or platform offsets (``moving``) evaluated in batches with the generated NumPy
kinematics and dynamics, the arm's 8 IK branches tracked by continuity, and the objective
(feasibility, then the margin score S, then the static arm torque; see the plan module).

Arrays: C candidates, m samples of a seam, 8 leg combinations or arm branches.
"""
from __future__ import annotations

import numpy as np

__all__ = ["JUMP_RAD", "SEARCH_JUMP_RAD", "SINGULAR_THRESHOLD", "LIMIT_SCALE_DEG",
           "MEASURE_SCALE", "S_TIE", "GRID_M", "SEARCH_SAMPLES", "SCREEN_SAMPLES", "SCREEN_KEEP",
           "REACH_FRACTION", "LEG_REASONS", "ARM_REASONS", "evaluate", "search", "ranked",
           "grid", "subsample", "wrap"]

JUMP_RAD = 0.2               #: largest joint change between consecutive samples, rad
SEARCH_JUMP_RAD = 0.6        #: the same on the coarse sub-sampled seam used by the search
SINGULAR_THRESHOLD = 0.02    #: |singularity measure| below this refuses the sample
LIMIT_SCALE_DEG = 20.0
MEASURE_SCALE = 0.2
S_TIE = 0.05
GRID_M = 0.1
SEARCH_SAMPLES = 150         #: samples per seam in the search (then every sample is checked)
SCREEN_SAMPLES = 16          #: samples per seam when screening many candidates
SCREEN_KEEP = 150            #: candidates kept after screening
REACH_FRACTION = 0.995       #: of L1 + L2: the prefilter of candidate positions


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _score(margin_deg, measures):
    return np.minimum(np.minimum(margin_deg / LIMIT_SCALE_DEG, 1.0),
                      np.minimum(np.abs(measures) / MEASURE_SCALE, 1.0).min(axis=-1))


def _legs(robot, kin, P):
    """Leg-branch combinations along platform paths P (C, m, 3). Returns phi (C, m, 8, 3),
    feasible (C, 8), score (C, 8), first failing sample and reason (C, 8)."""
    C, m = P.shape[:2]
    mode = robot.parallel.mode
    phi, status = kin.parallel_ik(P)
    lim = np.radians(np.array(robot.parallel.phi_limits))
    pf, st_fk = kin.parallel_fk(np.nan_to_num(phi), mode)
    _, measures, st_j = kin.parallel_jacobian(np.nan_to_num(phi), mode)
    ok_ik = (status == 0)[..., None] & np.isfinite(phi).all(-1)
    mode_ok = (st_fk == 0) & (np.abs(pf - P[:, :, None]).max(-1) < 1e-7)
    margin = np.degrees(np.minimum(phi - lim[:, 0], lim[:, 1] - phi)).min(-1)
    bad = np.stack([~ok_ik, ~mode_ok, margin < 0,
                    (st_j != 0) | (np.abs(np.nan_to_num(measures)) < SINGULAR_THRESHOLD).any(-1)])
    bad_any = bad.any(0)                                             # (C, m, 8)
    first = np.where(bad_any.any(1), bad_any.argmax(1), m)           # (C, 8)
    reason = np.take_along_axis(bad.argmax(0), np.minimum(first, m - 1)[:, None], 1)[:, 0]
    score = _score(np.nan_to_num(margin, nan=-1.0).min(1), np.abs(np.nan_to_num(measures)).min(1))
    return phi, first == m, np.where(first == m, score, -1.0), first, reason


LEG_REASONS = ("the platform position is outside the parallel robot's workspace",
               "no leg combination in the robot file's assembly mode",
               "an actuator angle phi is outside its limits",
               "the parallel robot is singular (|measure| < %g)" % SINGULAR_THRESHOLD)
ARM_REASONS = ("the tool target is unreachable by the arm",
               "the arm's IK branch jumps (no IK solution near the previous sample's)",
               "an arm joint angle is outside its limits",
               "the arm is singular (|measure| < %g)" % SINGULAR_THRESHOLD)


def _arm(robot, kin, rel, axis, jump):
    """Track the 8 arm branches along rel (C, m, 3) (tool point in the arm-base frame) and
    axis (m, 3). Returns theta (C, 8, m, 5), first failing sample (C, 8), reason (C, 8),
    limit margin (C, 8) deg, measures (C, 8, 2)."""
    C, m = rel.shape[:2]
    sols, status = kin.serial_ik5(rel, np.broadcast_to(axis, rel.shape))   # (C, m, 8, 5)
    theta = np.empty((C, 8, m, 5))
    cur = np.nan_to_num(sols[:, 0].copy(), nan=0.0)
    theta[:, :, 0] = cur
    first = np.full((C, 8), m)
    reason = np.zeros((C, 8), dtype=int)
    unreach = status != 0
    fr = np.where(unreach.any(1), unreach.argmax(1), m)
    first[:] = fr[:, None]
    for i in range(1, m):
        d = wrap(sols[:, i, None, :, :] - cur[:, :, None, :])           # (C, 8 tracks, 8 sols, 5)
        dist = np.nan_to_num(np.abs(d).max(-1), nan=np.inf)
        j = dist.argmin(-1)
        step = np.take_along_axis(d, j[..., None, None], 2)[:, :, 0]
        jumped = (np.take_along_axis(dist, j[..., None], 2)[..., 0] > jump) & (first > i)
        first[jumped], reason[jumped] = i, 1
        cur = cur + np.nan_to_num(step)
        theta[:, :, i] = cur
    lim = np.radians(np.array([link.limits for link in robot.serial.links]))
    # shift each joint's whole path by -2pi, 0 or 2pi to fit its limits best
    shifts = np.array([-2 * np.pi, 0.0, 2 * np.pi])
    lo = theta.min(2)[..., None] + shifts            # (C, 8, 5, 3)
    hi = theta.max(2)[..., None] + shifts
    fit = np.minimum(lo - lim[:, 0, None], lim[:, 1, None] - hi)
    theta = theta + shifts[fit.argmax(-1)][:, :, None, :]
    inside = (theta >= lim[:, 0] - 1e-12) & (theta <= lim[:, 1] + 1e-12)
    out = ~inside.all(-1)
    fo = np.where(out.any(2), out.argmax(2), m)
    upd = fo < first
    first[upd], reason[upd] = fo[upd], 2
    measures = kin.serial_singularity(theta)                           # (C, 8, m, 2)
    sing = (np.abs(measures) < SINGULAR_THRESHOLD).any(-1)
    fs = np.where(sing.any(2), sing.argmax(2), m)
    upd = fs < first
    first[upd], reason[upd] = fs[upd], 3
    margin = np.degrees(np.minimum(theta - lim[:, 0], lim[:, 1] - theta)).min(axis=(2, 3))
    return theta, first, reason, margin, np.abs(measures).min(2)


def _static_torque_rms(robot, dyn, theta):
    """RMS over samples and joints of the gravity torques of the arm, theta (..., m, 5)."""
    tau, _, _ = dyn.serial_rnea(theta, np.zeros(5), np.zeros(5), np.zeros(3))
    return np.sqrt(np.mean(tau ** 2, axis=(-2, -1)))


def subsample(n, samples=SEARCH_SAMPLES):
    """Indices of about ``samples`` samples spread evenly over n, both ends included."""
    return np.unique(np.linspace(0, n - 1, min(n, samples)).round().astype(int))


def evaluate(robot, kin, dyn, seams, platform_of, candidates, jump, full=False,
              samples=SEARCH_SAMPLES):
    """Evaluate candidates (C, 3) over seams; platform_of(seam, idx, candidates) gives the
    platform paths (C, m, 3) at the sample indices idx. Returns feasible (C,), S (C,; -1 where
    infeasible), tau_rms (C,) N m, the leg combination (C,), the arm start branch per seam
    (C, n_seams), the failure of each infeasible candidate ((seam index, sample, reason) or
    None) and the tracks per seam (idx, P, phi, theta)."""
    C = len(candidates)
    S = np.full(C, np.inf)
    sq = np.zeros(C)
    count = 0
    branches = np.zeros((C, len(seams)), dtype=int)
    feasible = np.ones(C, dtype=bool)
    failure = [None] * C            # (seam index, sample, reason)
    tracks = []
    leg_choice = np.zeros(C, dtype=int)
    for s_i, seam in enumerate(seams):
        idx = np.arange(len(seam.t)) if full else subsample(len(seam.t), samples)
        P = platform_of(seam, idx, candidates)                      # (C, m, 3)
        if P.shape[1] > 1 and np.array_equal(P, np.broadcast_to(P[:, :1], P.shape)):
            phi, leg_ok, leg_score, leg_first, leg_reason = _legs(robot, kin, P[:, :1])
            phi = np.broadcast_to(phi, (C, P.shape[1]) + phi.shape[2:])   # parked: one position
        else:
            phi, leg_ok, leg_score, leg_first, leg_reason = _legs(robot, kin, P)
        rel = seam.point[idx] - P - np.array([0.0, 0.0, robot.serial.L0])
        theta, first, reason, margin, measures = _arm(robot, kin, rel, seam.axis[idx], jump)
        arm_ok = first == len(idx)
        arm_score = np.where(arm_ok, _score(margin, measures), -1.0)
        tau = np.full((C, 8), np.inf)
        if arm_ok.any():
            c8 = np.argwhere(arm_ok)
            tau[arm_ok] = _static_torque_rms(robot, dyn, theta[c8[:, 0], c8[:, 1]])
        best_arm = np.where(arm_score >= arm_score.max(1, keepdims=True) - S_TIE, tau, np.inf).argmin(1)
        branches[:, s_i] = best_arm
        if s_i == 0:                 # one leg combination for all seams (parked: one position)
            leg_choice = np.where(leg_ok.any(1), leg_score.argmax(1), leg_first.argmax(1))
        lc = leg_choice
        legs_fine = leg_ok[np.arange(C), lc]
        arm_fine = arm_ok.any(1)
        S = np.minimum(S, np.minimum(leg_score[np.arange(C), lc], arm_score.max(1)))
        sq += tau[np.arange(C), best_arm] ** 2 * len(idx)
        count += len(idx)
        for c in np.flatnonzero(feasible & ~(legs_fine & arm_fine)):
            if not legs_fine[c]:
                k = int(leg_first[c, lc[c]])
                text = LEG_REASONS[int(leg_reason[c, lc[c]])]
            else:
                best = int(first[c].argmax())
                k, text = int(first[c, best]), ARM_REASONS[int(reason[c, best])]
            failure[c] = (s_i, int(idx[min(k, len(idx) - 1)]), text)
        feasible &= legs_fine & arm_fine
        tracks.append((idx, P, phi, theta))
    tau_rms = np.sqrt(sq / max(count, 1))
    return feasible, np.where(feasible, S, -1.0), tau_rms, leg_choice, branches, failure, tracks


def _choose(feasible, S, tau):
    if not feasible.any():
        return None
    near = feasible & (S >= S[feasible].max() - S_TIE)
    return int(np.where(near, tau, np.inf).argmin())


def grid(lo, hi, step):
    axes = [np.arange(a, b + 1e-12, step) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def search(robot, kin, dyn, seams, platform_of, candidates, step):
    """Screening of many candidates on :data:`SCREEN_SAMPLES` samples (no jump check), the
    best :data:`SCREEN_KEEP` evaluated on :data:`SEARCH_SAMPLES`, then a local refinement
    around the best. Returns the candidates, their results and the chosen index (or None)."""
    if len(candidates) > SCREEN_KEEP:
        res = evaluate(robot, kin, dyn, seams, platform_of, candidates, np.inf,
                        samples=SCREEN_SAMPLES)
        if not res[0].any():
            return candidates, res, None
        candidates = candidates[ranked(res)[:SCREEN_KEEP]]
    res = evaluate(robot, kin, dyn, seams, platform_of, candidates, SEARCH_JUMP_RAD)
    best = _choose(res[0], res[1], res[2])
    if best is None:
        return candidates, res, None
    fine = candidates[best] + grid([-step / 2] * 3, [step / 2] * 3, step / 4)
    res2 = evaluate(robot, kin, dyn, seams, platform_of, fine, SEARCH_JUMP_RAD)
    allc = np.concatenate([candidates, fine])
    merged = tuple(np.concatenate([a, b]) if isinstance(a, np.ndarray) else a + b
                   for a, b in zip(res[:6], res2[:6]))
    return allc, merged, _choose(merged[0], merged[1], merged[2])


def ranked(res):
    feasible, S, tau = res[0], res[1], res[2]
    best = S[feasible].max()
    key = np.where(feasible, np.where(S >= best - S_TIE, tau, 1e6 - S), np.inf)
    return [int(i) for i in np.argsort(key) if feasible[i]]

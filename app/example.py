"""The paper's numerical example (§IV, Table II) rebuilt and checked row by row.

The direct data (paper §IV): phi = (70, 85, 65) deg, theta = (45, 50, 160, 60, 35) deg, with the
paper's lengths. The toolkit computes the tool pose from them (assembly mode +1), then every
inverse-kinematic solution for that pose and platform position, and verifies each printed row
of Table II by forward kinematics against the pose. Nothing here assumes the paper is right.
"""
from __future__ import annotations

import numpy as np

from ..robot import Robot

__all__ = ["DIRECT_PHI", "DIRECT_THETA", "PAPER_TABLE_II", "rebuild_example", "REPRODUCED_TOL"]

DIRECT_PHI = (70.0, 85.0, 65.0)
DIRECT_THETA = (45.0, 50.0, 160.0, 60.0, 35.0)

#: Table II as printed (degrees): phi11, phi12, phi13, theta1..theta5.
PAPER_TABLE_II = (
    (70.0000, 85.0000, 65.0000, 45.0000, 101.6560, 20.0000, 51.9678, 334.1937),
    (70.0000, 85.0000, 65.0000, 45.0000, 50.00000, 160.0000, 60.0000, 35.0000),
    (70.0000, 85.0000, 65.0000, 225.0000, 52.0475, 160.0000, 157.6007, 256.4691),
    (70.0000, 85.0000, 65.0000, 225.0000, 463.7035, 20.0000, 174.8721, 292.9193),
    (106.7820, 126.4843, 103.8992, 45.0000, 101.6560, 20.0000, 51.9678, 334.1937),
    (106.7820, 126.4843, 103.8992, 45.0000, 50.00000, 160.0000, 60.0000, 35.0000),
    (106.7820, 126.4843, 103.8992, 225.0000, 52.0475, 160.0000, 157.6007, 256.4691),
    (106.7820, 126.4843, 103.8992, 225.0000, 463.7035, 20.0000, 174.8721, 292.9193),
)

#: A printed row counts as reproduced when its FK error is within what rounding the angles to
#: 4 decimals can cause (5e-5 deg on levers of up to ~2 m: about 2e-6), with margin.
REPRODUCED_TOL = 1e-5


def _wrap_deg(angle):
    return (np.asarray(angle) + 180.0) % 360.0 - 180.0


def _pose_error(T, target):
    """(position error m, orientation error rad) between two 4x4 poses."""
    position = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    # |R1 - R2|_F = 2 sqrt(2) sin(angle / 2): accurate for small angles, unlike acos(trace).
    chord = np.linalg.norm(T[:3, :3] - target[:3, :3]) / (2.0 * np.sqrt(2.0))
    angle = float(2.0 * np.arcsin(min(chord, 1.0)))
    return position, angle


def rebuild_example(robot: Robot, kin) -> dict:
    """The example rebuilt with the kinematics module ``kin`` (generated NumPy of ``robot``).

    Returns a dict: ``direct`` (phi, theta in deg), ``platform`` (3,), ``T`` (4, 4), the
    toolkit's ``solutions`` (list of dicts phi, theta deg, branch, residual) and ``rows``: per
    printed row ``paper`` (8,), ``status``, ``residual`` (max of tool position error in m and
    orientation error in rad), ``platform_error`` (m), ``cause`` (text)."""
    phi = np.radians(DIRECT_PHI)
    theta = np.radians(DIRECT_THETA)
    platform, pose, status = kin.fk(phi, theta, robot.parallel.mode)
    if status != 0:
        raise ValueError(f"the example's direct data do not assemble (status {int(status)})")
    phis, status_p = kin.parallel_ik(platform)
    local = pose.copy()
    local[:3, 3] -= platform + np.array([0.0, 0.0, robot.serial.L0])
    thetas5, status_s = kin.serial_ik5(local[:3, 3], local[:3, 0])
    theta6, valid6, branch6, distance6, _ = kin.serial_ik6(local)
    serial_frames = kin.serial_fk(thetas5)
    z_branch = serial_frames[:, :3, 2]
    z_error = np.degrees(np.arctan2(np.linalg.norm(np.cross(z_branch, local[:3, 2]), axis=-1),
                                    z_branch @ local[:3, 2]))

    solutions = []
    for leg_combo in range(8):
        for k in range(4):
            if not valid6[k]:
                continue
            _, T, _ = kin.fk(phis[leg_combo], theta6[k], robot.parallel.mode)
            pos, ang = _pose_error(T, pose)
            solutions.append({"phi": np.degrees(phis[leg_combo]).tolist(),
                              "theta": np.degrees(theta6[k]).tolist(),
                              "branch": {"legs": leg_combo, "arm": int(branch6[k])},
                              "residual": max(pos, ang)})

    rows = []
    for printed in PAPER_TABLE_II:
        q = np.radians(printed)
        p_row, T_row, st = kin.fk(q[:3], q[3:], robot.parallel.mode)
        platform_error = float(np.linalg.norm(p_row - platform)) if st == 0 else float("nan")
        pos, ang = _pose_error(T_row, pose) if st == 0 else (float("nan"), float("nan"))
        residual = max(pos, ang)
        reproduced = bool(residual <= REPRODUCED_TOL)
        causes = []
        # Parallel part: which leg branches, or how far off.
        leg_diff = np.abs(_wrap_deg(np.degrees(phis) - np.asarray(printed[:3])))
        best_combo = int(np.argmin(leg_diff.max(axis=1)))
        if leg_diff[best_combo].max() < 1e-3:
            causes.append(f"phi = leg branches {best_combo} of the toolkit's parallel IK")
        else:
            causes.append(f"printed phi put the platform {platform_error * 1000:.1f} mm from the "
                          f"example's; the toolkit's nearest leg combination ({best_combo}: "
                          f"{', '.join(f'{v:.4f}' for v in np.degrees(phis[best_combo]))} deg) "
                          f"differs by up to {leg_diff[best_combo].max():.4f} deg")
        arm_diff = np.abs(_wrap_deg(np.degrees(thetas5) - np.asarray(printed[3:])))
        best_arm = int(np.argmin(arm_diff.max(axis=1)))
        if arm_diff[best_arm].max() < 1e-3:
            if z_error[best_arm] < 1e-6:
                causes.append(f"theta = arm branch {best_arm}, which reaches the pose exactly")
            else:
                causes.append(f"theta = arm branch {best_arm}, whose tool z axis is "
                              f"{z_error[best_arm]:.3f} deg off")
        else:
            shoulder_elbow = [b for b in range(8)
                              if arm_diff[b, 0] < 1e-3 and arm_diff[b, 2] < 1e-3]
            if shoulder_elbow:
                b = shoulder_elbow[0]
                note = ("this shoulder/elbow branch cannot reach the pose: the best wrist leaves "
                        f"the tool z axis {min(z_error[b], z_error[b ^ 4]):.2f} deg off, yet the "
                        "printed row is not that branch either: theta2 "
                        f"{printed[4]:.4f} vs {np.degrees(thetas5[b, 1]):.4f} deg")
                if z_error[b] < 1e-6 or z_error[b ^ 4] < 1e-6:
                    note = (f"theta1 and theta3 match arm branch {b}, which reaches the pose, "
                            f"but the printed theta2/theta4/theta5 differ by up to "
                            f"{arm_diff[b, [1, 3, 4]].max():.4f} deg")
                causes.append(note)
            else:
                causes.append(f"theta matches no arm branch (nearest {best_arm}, up to "
                              f"{arm_diff[best_arm].max():.4f} deg off)")
        causes.append(f"tool point {pos * 1000:.3f} mm and orientation {np.degrees(ang):.4f} deg "
                      "from the pose")
        rows.append({"paper": list(printed), "status": "reproduced" if reproduced else "not reproduced",
                     "residual": residual, "platform_error": platform_error,
                     "cause": "; ".join(causes)})
    return {"direct": {"phi": list(DIRECT_PHI), "theta": list(DIRECT_THETA)},
            "platform": platform.tolist(), "T": pose.tolist(), "solutions": solutions,
            "rows": rows, "serial_status": int(status_s), "parallel_status": int(status_p),
            "pose_distance": float(distance6)}

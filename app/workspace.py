"""The workspace of the hybrid robot: ``hybrid8 workspace`` and its library functions.

``hybrid8 workspace [--robot FILE] [--resolution M] [--singular-threshold S] [--json]
[--plot FIG.png] [--compare FILE] [--floor Z] [--quiet]`` maps three sets on cubic lattices of
spacing ``h = resolution_m`` (m) and reports their volumes (m^3), in total and per working mode
(:func:`working_sets`):

``platform_m3``
    platform positions p (ground frame) where every leg has at least one inverse-kinematics
    angle (of its two branches) within its ``phi_limits``. Membership is decided exactly at
    each lattice point by the generated ``parallel_ik`` (all 8 leg-branch combinations, angles
    wrapped by 2 pi into the limits). Lattice: the points k h (k integer) inside the three balls
    |p - (r - h_p) u_i| <= a + b that must contain every assembly (triangle inequality).
``arm_m3``
    tool points x in the arm's base frame that the arm reaches with its joints within their
    limits and *some* tool axis. Per lattice point, ``serial_ik5(x, u)`` (all 8 branches) is
    tried over a fixed set of tool axes u (a Fibonacci sphere of ``ARM_AXES`` directions) until
    an admissible solution is found; lattice points left unreachable next to reachable ones are
    tried again with ``ARM_REFINE_AXES`` more axes. A point reachable only through axes between
    those tried is missed: the refinement's gain is reported as ``arm_axis_gain_m3`` and added to
    the arm's error estimate (the next refinement would gain less). Lattice: |x| <= L1 + L2 + L3.
``hybrid_m3``
    tool points of the whole robot (ground frame): the Minkowski sum
    {p + L0 z + x : p in the platform set, x in the arm set}, formed exactly on the lattices
    (an FFT convolution of the two voxel indicator arrays; a sum lattice point is in the set when
    at least one pair adds up to it). Every lattice point counted is reachable (its platform
    point and arm point are), but points whose valid platform positions all lie between lattice
    points are missed: the lattice sum converges from below, to first order in h (about 2 % low
    at 0.05 m for the paper robot). ``hybrid_extrapolated_m3`` = 2 V(h) - V(2 h) (Richardson,
    first order; V(2 h) the mean of the 8 sub-lattice values) corrects most of that.
    ``hybrid_nonsingular_m3`` is the lattice sum with the platform set restricted to its
    non-singular part.
``singular_fraction``
    the fraction of the platform volume where the direct-singularity measure (the first of the
    generated ``parallel_jacobian``'s ``measures``: det(dGamma/dp) / (2 b)^3, the triple product
    of the three unit rod directions, 0 at a direct singularity, +-1 for mutually orthogonal
    rods) is below ``singular_threshold`` in magnitude for *every* admissible leg-branch
    combination: there the platform cannot be put at p with its rods away from coplanarity,
    whatever branches the legs take. The measure of combination k at p is evaluated at the
    assembly mode whose forward kinematics give back p (the generated ``parallel_fk``, compared
    to 1e-6 m); where neither mode does (the FK refuses next to a direct singularity), the
    measure counts as 0. ``by_leg_branches`` gives, per combination, its admissible volume and
    its own singular fraction. ``arm_singular_fraction``: the fraction of the arm volume where no
    admissible arm solution found has both generated ``serial_singularity`` measures (position,
    wrist) at least ``singular_threshold`` in magnitude.

Volumes are lattice-point counts times h^3 (the midpoint rule on voxels). Error estimate
(``error_estimate_m3``): the lattice of spacing h is the union of 8 sub-lattices of spacing 2 h;
each gives its own volume at 2 h, and their mean is the volume at h. The largest deviation of
those 8 from the value at h bounds the error at h when the error does not grow as the spacing
halves; for the arm the axis-refinement gain is added. ``validate/test_workspace.py`` shows the
convergence at three resolutions and compares with an independent Monte-Carlo sampling.

Library: :func:`workspace` (a :class:`WorkspaceResult`, a JSON-ready dict that also carries the
voxel grids as ``.grids``), :func:`plot_workspace` (a PNG of slices, the singular sets marked).
Errors: :class:`WorkspaceError`, one line naming the argument.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["workspace", "plot_workspace", "WorkspaceError", "WorkspaceResult", "VoxelSet",
           "DEFAULT_RESOLUTION_M", "DEFAULT_SINGULAR_THRESHOLD", "ARM_AXES", "ARM_REFINE_AXES",
           "MAX_LATTICE_POINTS", "check_resolution", "check_threshold", "check_floor",
           "check_lattice_size", "working_sets", "workspace_verdicts"]

DEFAULT_RESOLUTION_M = 0.05
"""m, default lattice spacing: about 6 s for the paper robot on one core."""
DEFAULT_SINGULAR_THRESHOLD = 0.1
"""Dimensionless: |measure| below it counts as singular. For the direct measure (triple product
of the unit rod directions) 0.1 means, e.g., one rod about 6 degrees out of the plane of two rods
that are 90 degrees apart."""
ARM_AXES = 256
"""Tool axes tried per arm lattice point (Fibonacci sphere)."""
ARM_REFINE_AXES = 1024
"""More axes for unreachable arm lattice points next to reachable ones (a rotated Fibonacci set)."""
MAX_LATTICE_POINTS = 18_000_000
"""The largest platform lattice box and hybrid (FFT) lattice accepted, points: memory stays
below about 1 GB (0.025 m is the finest resolution for the paper robot)."""
RESOLUTION_RANGE_M = (1e-3, 0.5)
CHUNK = 65_536
FK_MATCH_M = 1e-6

_OFFSETS = [(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)]


class WorkspaceError(ValueError):
    """A workspace request that cannot be served; the message names the argument."""


@dataclass
class VoxelSet:
    """A set on the lattice ``offset + h * (start + index)``.

    h: spacing, m; start: (3,) int lattice index of ``mask[0, 0, 0]``; offset: (3,) m;
    mask: (nx, ny, nz) bool, the set; singular: same shape bool or None, the marked subset.
    """
    h: float
    start: np.ndarray
    offset: np.ndarray
    mask: np.ndarray
    singular: np.ndarray | None = None

    def axes(self) -> list[np.ndarray]:
        """The lattice coordinates along x, y, z (m), three 1-D arrays."""
        return [self.offset[d] + self.h * (self.start[d] + np.arange(self.mask.shape[d]))
                for d in range(3)]

    def volume(self) -> float:
        """m^3."""
        return float(self.mask.sum()) * self.h**3


class WorkspaceResult(dict):
    """The JSON-ready result of :func:`workspace` (keys documented there); ``.grids`` holds the
    :class:`VoxelSet` s ``platform``, ``arm``, ``hybrid`` (and ``compare_arm``) for plotting."""
    grids: dict


# --- helpers ----------------------------------------------------------------------------------

def _kinematics(robot):
    from .model import kinematics_of
    return kinematics_of(robot)


def _admissible(angle, limits_rad):
    """bool array: angle (rad) + 2 pi k lies in [lo, hi] for some integer k. ``limits_rad``
    (..., 2) broadcasts against angle's trailing axis. NaN gives False."""
    lo, hi = limits_rad[..., 0], limits_rad[..., 1]
    with np.errstate(invalid="ignore"):
        k = np.ceil((lo - angle) / (2.0 * np.pi) - 1e-12)
        return angle + 2.0 * np.pi * k <= hi + 1e-12


def fibonacci_axes(n: int, rotated: bool = False) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (golden-angle spiral); ``rotated``
    turns the set by a fixed irrational rotation so that it shares no direction with the plain one."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    rho = np.sqrt(1.0 - z * z)
    angle = np.pi * (1.0 + 5.0**0.5) * i
    u = np.stack([rho * np.cos(angle), rho * np.sin(angle), z], axis=-1)
    if rotated:
        a, b = 0.7548776662466927, 0.5698402909980532       # fixed, irrational, no symmetry
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        rot = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]]) @ \
            np.array([[1.0, 0.0, 0.0], [0.0, cb, -sb], [0.0, sb, cb]])
        u = u @ rot.T
    return u


def _lattice(lo, hi, h):
    """Integer index range [start, stop] along each axis with k h in [lo, hi]: (3,), (3,)."""
    start = np.ceil(np.asarray(lo) / h - 1e-9).astype(int)
    stop = np.floor(np.asarray(hi) / h + 1e-9).astype(int)
    return start, stop


def _points(start, shape, h, flat):
    idx = np.stack(np.unravel_index(flat, shape), axis=-1)
    return h * (idx + start)


def _neighbours(mask):
    """bool: lattice points with at least one of their 6 face neighbours in ``mask``."""
    out = np.zeros_like(mask)
    for d in range(3):
        lead = [slice(None)] * 3
        tail = [slice(None)] * 3
        lead[d], tail[d] = slice(1, None), slice(None, -1)
        out[tuple(lead)] |= mask[tuple(tail)]
        out[tuple(tail)] |= mask[tuple(lead)]
    return out


def check_resolution(resolution_m) -> float:
    """The resolution as a float in RESOLUTION_RANGE_M, or WorkspaceError."""
    try:
        h = float(resolution_m)
    except (TypeError, ValueError):
        raise WorkspaceError(f"--resolution: {resolution_m!r} is not a number") from None
    lo, hi = RESOLUTION_RANGE_M
    if not math.isfinite(h) or not lo <= h <= hi:
        hint = " (a length in metres: millimetres?)" if math.isfinite(h) and h >= 1.0 else ""
        raise WorkspaceError(f"--resolution: must be a length in [{lo:g}, {hi:g}] m, got "
                             f"{resolution_m!r}{hint}")
    return h


def check_threshold(threshold) -> float:
    try:
        s = float(threshold)
    except (TypeError, ValueError):
        raise WorkspaceError(f"--singular-threshold: {threshold!r} is not a number") from None
    if not math.isfinite(s) or not 0.0 <= s < 1.0:
        raise WorkspaceError(f"--singular-threshold: must lie in [0, 1), got {threshold!r}")
    return s


def check_floor(floor_z):
    """None, or the floor z (m) as a float; WorkspaceError naming --floor otherwise."""
    if floor_z is None:
        return None
    try:
        value = float(floor_z)
    except (TypeError, ValueError):
        raise WorkspaceError(f"--floor: {floor_z!r} is not a number (metres)") from None
    if isinstance(floor_z, bool) or not math.isfinite(value) or abs(value) > 100.0:
        raise WorkspaceError(f"--floor: {floor_z!r} must be a finite height within 100 m")
    return value


def check_lattice_size(robot, h: float) -> None:
    """WorkspaceError when the platform or hybrid lattice at spacing h (m) exceeds
    MAX_LATTICE_POINTS."""
    lo, hi, _, _ = _platform_box(robot)
    start, stop = _lattice(lo, hi, h)
    platform = stop - start + 1
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    a_start, a_stop = _lattice([-reach] * 3, [reach] * 3, h)
    hybrid = [_fft_size(int(n)) for n in platform + (a_stop - a_start + 1) - 1]
    for what, shape in (("platform", platform), ("hybrid", hybrid)):
        total = float(np.prod(np.asarray(shape, dtype=float)))
        if total > MAX_LATTICE_POINTS:
            raise WorkspaceError(f"--resolution: {h:g} m needs a {what} lattice of {total:.2e} "
                                 f"points for robot '{robot.name}' (limit {MAX_LATTICE_POINTS:.1e}); "
                                 "use a coarser resolution")


# --- the platform -----------------------------------------------------------------------------

def _platform_box(robot):
    """(3,), (3,) m: a box holding every platform position at which all legs can assemble."""
    par = robot.parallel
    reach = par.a + par.b
    beta = np.radians(np.array(par.beta))
    centres = (par.r - par.h) * np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)
    return (centres - reach).max(axis=0), (centres + reach).min(axis=0), centres, reach


def platform_set(robot, kin, h, threshold, progress=lambda message: None):
    """The platform set on the lattice k h: a VoxelSet (``singular`` = the singular subset) and
    per-combination arrays (8,) admissible counts and singular counts."""
    lo, hi, centres, reach = _platform_box(robot)
    start, stop = _lattice(lo, hi, h)
    shape = tuple(int(n) for n in stop - start + 1)
    total = int(np.prod(shape))
    limits = np.radians(np.array(robot.parallel.phi_limits))          # (3, 2)
    mask = np.zeros(total, bool)
    singular = np.zeros(total, bool)
    combo_admissible = np.zeros(8, np.int64)
    combo_singular = np.zeros(8, np.int64)
    # per combination: the signed direct measure (NaN where the combination is not admissible)
    # and the assembly-mode label of the robot file's FK (+1, -1; 0 where neither gives p back)
    signed_measure = np.full((8, total), np.nan, np.float32)
    mode_label = np.zeros((8, total), np.int8)
    for first in range(0, total, CHUNK):
        flat = np.arange(first, min(first + CHUNK, total))
        p = _points(start, shape, h, flat)
        inside = np.all(np.linalg.norm(p[:, None, :] - centres[None], axis=-1) <= reach + 1e-12, axis=1)
        flat, p = flat[inside], p[inside]
        if not len(p):
            continue
        phi, status = kin.parallel_ik(p)                                # (n, 8, 3)
        ok = _admissible(phi, limits[None, None]) & (status == 0)[:, None, None]
        inside = ok.any(axis=1).all(axis=1)      # each leg: one of its branches within limits
        flat, p, phi, ok = flat[inside], p[inside], phi[inside], ok[inside]
        mask[flat] = True
        combos = ok.all(axis=2)                                         # (n, 8)
        best = np.zeros(len(p))
        for k in range(8):
            rows = np.flatnonzero(combos[:, k])
            if not len(rows):
                continue
            signed, mode = _direct_measure_and_mode(kin, phi[rows, k], p[rows])
            measure = np.abs(signed)
            signed_measure[k, flat[rows]] = signed
            mode_label[k, flat[rows]] = mode
            best[rows] = np.maximum(best[rows], measure)
            combo_admissible[k] += len(rows)
            combo_singular[k] += int((measure < threshold).sum())
        singular[flat[best < threshold]] = True
        progress((first + CHUNK) / total)
    grid = VoxelSet(h, start, np.zeros(3), mask.reshape(shape), singular.reshape(shape))
    sets = {"measure": signed_measure.reshape((8,) + shape), "mode": mode_label.reshape((8,) + shape),
            "threshold": threshold}
    return grid, combo_admissible, combo_singular, sets


def _direct_measure(kin, phi, p):
    """(n,) |direct singularity measure| of the assembly at phi (n, 3) rad that has the
    platform at p (n, 3) m; 0 where neither assembly mode's FK gives back p."""
    return np.abs(_direct_measure_and_mode(kin, phi, p)[0])


def _direct_measure_and_mode(kin, phi, p):
    """(n,) signed direct singularity measure of the assembly at phi (n, 3) rad that has the
    platform at p (n, 3) m, and (n,) its assembly mode (+1, -1; 0 and measure 0 where neither
    mode's FK gives back p)."""
    measure = np.zeros(len(p))
    mode_of = np.zeros(len(p), int)
    found = np.zeros(len(p), bool)
    for mode in (1, -1):
        rows = np.flatnonzero(~found)
        if not len(rows):
            break
        p_fk, status = kin.parallel_fk(phi[rows], mode)
        match = (status == 0) & (np.abs(p_fk - p[rows]).max(axis=-1) <= FK_MATCH_M)
        rows = rows[match]
        if len(rows):
            _, measures, status = kin.parallel_jacobian(phi[rows], mode)
            value = measures[:, 0]
            measure[rows] = np.where((status == 0) & np.isfinite(value), value, 0.0)
            mode_of[rows] = mode
            found[rows] = True
    return measure, mode_of


# --- the arm ----------------------------------------------------------------------------------

def arm_set(robot, kin, h, threshold, progress=lambda message: None):
    """The arm set in its base frame on the lattice k h: a VoxelSet (``singular``: points with
    no well-conditioned admissible solution found) and the axis-refinement gain (m^3)."""
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    start, stop = _lattice([-reach] * 3, [reach] * 3, h)
    shape = tuple(int(n) for n in stop - start + 1)
    points = _points(start, shape, h, np.arange(int(np.prod(shape))))
    candidates = np.flatnonzero(np.linalg.norm(points, axis=1) <= reach + 1e-12)
    limits = np.radians(np.array([link.limits for link in s.links]))   # (5, 2)
    reachable = np.zeros(len(points), bool)
    conditioned = np.zeros(len(points), bool)

    def search(indices, axes, until_conditioned, share):
        batch = 16
        for j in range(0, len(axes), batch):
            todo = indices[~(conditioned[indices] if until_conditioned else reachable[indices])]
            if not len(todo):
                break
            u = axes[j:j + batch]
            for first in range(0, len(todo), CHUNK // len(u)):
                part = todo[first:first + CHUNK // len(u)]
                x = np.repeat(points[part], len(u), axis=0)
                theta, status = kin.serial_ik5(x, np.tile(u, (len(part), 1)))   # (m, 8, 5)
                ok = _admissible(theta, limits[None, None]).all(axis=-1) & (status == 0)[:, None]
                good = np.zeros_like(ok)
                if ok.any():
                    measures = kin.serial_singularity(theta[ok])                # (k, 2)
                    good[ok] = (np.abs(measures) >= threshold).all(axis=-1)
                reachable[part] |= ok.any(axis=1).reshape(len(part), len(u)).any(axis=1)
                conditioned[part] |= good.any(axis=1).reshape(len(part), len(u)).any(axis=1)
            progress(share[0] + (share[1] - share[0]) * min(1.0, (j + batch) / len(axes)))

    search(candidates, fibonacci_axes(ARM_AXES), True, (0.0, 0.8))
    before = int(reachable.sum())
    grid_reachable = reachable.reshape(shape)
    edge = np.flatnonzero((_neighbours(grid_reachable) & ~grid_reachable).ravel())
    edge = edge[np.linalg.norm(points[edge], axis=1) <= reach + 1e-12]
    search(edge, fibonacci_axes(ARM_REFINE_AXES, rotated=True), False, (0.8, 1.0))
    gain = (int(reachable.sum()) - before) * h**3
    grid = VoxelSet(h, start, np.zeros(3), reachable.reshape(shape),
                    (reachable & ~conditioned).reshape(shape))
    return grid, gain


# --- the whole robot --------------------------------------------------------------------------

def minkowski(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """bool (na + nb - 1 per axis): the lattice Minkowski sum of two bool voxel arrays (index
    i + j is set when a[i] and b[j] are), by an FFT convolution of the indicators."""
    shape = [na + nb - 1 for na, nb in zip(a.shape, b.shape)]
    fast = [int(_fft_size(n)) for n in shape]
    axes = (0, 1, 2)
    fa = np.fft.rfftn(a.astype(np.float64), fast, axes=axes)
    fb = np.fft.rfftn(b.astype(np.float64), fast, axes=axes)
    counts = np.fft.irfftn(fa * fb, fast, axes=axes)[tuple(slice(0, n) for n in shape)]
    return counts > 0.5


def _fft_size(n: int) -> int:
    """The smallest 2^i 3^j 5^k >= n."""
    best = 1 << (n - 1).bit_length()
    p2 = 1
    while p2 < 2 * n:
        p3 = p2
        while p3 < 2 * n:
            p5 = p3
            while p5 < 2 * n:
                if n <= p5 < best:
                    best = p5
                p5 *= 5
            p3 *= 3
        p2 *= 2
    return best


def hybrid_set(robot, platform: VoxelSet, arm: VoxelSet, platform_mask=None) -> VoxelSet:
    """Tool points of the whole robot, ground frame: platform (+ L0 z) + arm, on the sum lattice."""
    mask = minkowski(platform.mask if platform_mask is None else platform_mask, arm.mask)
    return VoxelSet(platform.h, platform.start + arm.start, np.array([0.0, 0.0, robot.serial.L0]), mask)


def _sublattice_volumes(mask: np.ndarray, h: float) -> np.ndarray:
    """(8,) m^3: the volume from each of the 8 sub-lattices of spacing 2 h."""
    return np.array([mask[i::2, j::2, k::2].sum() * (2.0 * h)**3 for i, j, k in _OFFSETS])


def _hybrid_sublattice_volumes(platform: np.ndarray, arm: np.ndarray, h: float) -> np.ndarray:
    """(8,) m^3: the hybrid volume at spacing 2 h from each sub-lattice of the platform set with
    the even sub-lattice of the arm set."""
    arm2 = arm[::2, ::2, ::2]
    return np.array([minkowski(platform[i::2, j::2, k::2], arm2).sum() * (2.0 * h)**3
                     for i, j, k in _OFFSETS])


def _estimate(value: float, coarse: np.ndarray) -> float:
    return float(np.abs(coarse - value).max())


# --- the public function ----------------------------------------------------------------------

def _arm_part(robot, kin, h, threshold, say):
    t0 = time.perf_counter()
    arm, gain = arm_set(robot, kin, h, threshold, progress=_bar(say, f"arm '{robot.name}'"))
    volume = arm.volume()
    error = _estimate(volume, _sublattice_volumes(arm.mask, h)) + gain
    fraction = float(arm.singular.sum() / max(arm.mask.sum(), 1))
    fractions = np.array([arm.singular[i::2, j::2, k::2].sum() / max(arm.mask[i::2, j::2, k::2].sum(), 1)
                          for i, j, k in _OFFSETS])
    fraction_error = _estimate(fraction, fractions)
    say(f"workspace: arm of '{robot.name}': {volume:.4f} m^3 ({time.perf_counter() - t0:.1f} s)")
    return arm, volume, error, gain, fraction, fraction_error


def _bar(say, what):
    shown = {"tenth": -1}

    def progress(fraction):
        tenth = min(10, int(10 * fraction))
        if tenth > shown["tenth"]:
            shown["tenth"] = tenth
            say(f"workspace: {what} {10 * tenth:3d}%", transient=True)
    return progress


def _above(grid: VoxelSet, floor_z):
    """bool mask (grid's shape): lattice points with z >= floor_z (all when floor_z is None)."""
    if floor_z is None:
        return np.ones(grid.mask.shape, bool)
    return np.broadcast_to(grid.axes()[2] >= floor_z - 1e-12, grid.mask.shape)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """mask grown by one lattice step along +-x, +-y, +-z (6 neighbours)."""
    out = mask.copy()
    for d in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        out[tuple(lo)] |= mask[tuple(hi)]
        out[tuple(hi)] |= mask[tuple(lo)]
    return out


def _interior_near(member: np.ndarray, near: np.ndarray) -> int:
    """The near-singular points of a set (``near`` within ``member``) that no chain of
    near-singular neighbours joins to the set's boundary (a point of the set next to a point
    outside it): a near-singular pocket inside the set."""
    near = near & member
    reached = near & _dilate(~member)
    while True:
        grown = _dilate(reached) & near
        if np.array_equal(grown, reached):
            break
        reached = grown
    return int((near & ~reached).sum())


def working_sets(robot, platform: VoxelSet, arm: VoxelSet, sets, floor_z=None) -> list[dict]:
    """Per working mode with any point: a leg-branch combination on one side of the direct-
    singular surface (the sign of the direct measure, which a branch tracked by continuity
    keeps until it passes the surface). Each entry: legs, sign, platform_m3, hybrid_m3 (the
    Minkowski sum with the arm set, tool above ``floor_z``), singular_fraction (|measure| <
    threshold), interior_singular_points (near-singular points not joined to the mode's
    boundary through near-singular neighbours: 0 means the near-singular set is a band along
    the boundary, none inside) and mode_plus_share (the share of its points that the robot
    file's FK labels mode +1; strictly between 0 and 1: that label is not one working mode)."""
    h = platform.h
    threshold = sets["threshold"]
    out = []
    above = _above(platform, floor_z)
    for k in range(8):
        m = sets["measure"][k]
        admissible = np.isfinite(m) & above & platform.mask
        near = admissible & (np.abs(np.nan_to_num(m)) < threshold)
        for sign in (+1, -1):
            member = admissible & ((m > 0) if sign > 0 else (m <= 0))
            n = int(member.sum())
            if n == 0:
                continue
            hybrid = hybrid_set(robot, platform, arm, member)
            tool = hybrid.mask & _above(hybrid, floor_z)
            out.append({"legs": [(k >> i) & 1 for i in range(3)], "sign": sign,
                        "platform_m3": n * h**3, "hybrid_m3": float(tool.sum()) * h**3,
                        "singular_fraction": float((near & member).sum() / n),
                        "interior_singular_points": _interior_near(member, near),
                        "mode_plus_share": float((sets["mode"][k][member] == 1).sum() / n)})
    return out


def workspace(robot, resolution_m: float = DEFAULT_RESOLUTION_M,
              singular_threshold: float = DEFAULT_SINGULAR_THRESHOLD, compare=None,
              progress=None, floor_z=None, working=True) -> WorkspaceResult:
    """Volumes of the platform, arm and hybrid workspaces of ``robot`` (a
    :class:`hybrid8.robot.Robot`) on lattices of spacing ``resolution_m`` (m), and the singular
    fraction for ``singular_threshold`` (dimensionless, in [0, 1)). ``compare``: a second Robot
    (a fixed-base serial comparator) whose arm workspace is mapped too. ``progress``: None or a
    callable taking one message string (and ``transient=True`` for progress steps).

    Returns a :class:`WorkspaceResult` (a dict; ``json.dumps`` works) with keys
    ``robot``, ``units``, ``resolution_m``, ``singular_threshold``, ``platform_m3``, ``arm_m3``,
    ``hybrid_m3``, ``hybrid_nonsingular_m3``, ``hybrid_extrapolated_m3``, ``singular_fraction``,
    ``arm_singular_fraction``,
    ``by_leg_branches`` (8 entries: ``legs`` (3 bits), ``admissible_m3``, ``singular_fraction``),
    ``error_estimate_m3`` (``platform``, ``arm``, ``hybrid``, ``hybrid_nonsingular``),
    ``singular_fraction_error`` and ``arm_singular_fraction_error`` (same estimator),
    ``arm_axis_gain_m3``, ``coarse_m3`` (the 8
    sub-lattice volumes at 2 h per set), ``lattice`` (points per set), ``method`` (text per
    quantity) and, with ``compare``, ``compare`` (``robot``, ``arm_m3``, ``arm_singular_fraction``,
    ``error_estimate_m3``) and ``hybrid_over_compare`` (hybrid_m3 / the comparator's arm_m3).
    With ``working``: ``by_working_set`` (:func:`working_sets`: per leg-branch combination and
    side of the direct-singular surface, a working mode) and ``unresolved_points`` (per combination, admissible points that neither
    mode's FK gives back). ``floor_z`` (m or None): drop platform positions and hybrid tool
    points below z = floor_z (``floor_z_m``; every volume and fraction then counts only what
    is above). Raises WorkspaceError for a bad resolution, threshold or floor."""
    h = check_resolution(resolution_m)
    threshold = check_threshold(singular_threshold)
    floor_z = check_floor(floor_z)
    check_lattice_size(robot, h)
    if compare is not None:
        check_lattice_size(compare, h)

    def say(message, transient=False):
        if progress is not None:
            try:
                progress(message, transient=transient)
            except TypeError:
                if not transient:
                    progress(message)

    kin = _kinematics(robot)
    t0 = time.perf_counter()
    platform, combo_admissible, combo_singular, sets = platform_set(
        robot, kin, h, threshold, progress=_bar(say, "platform"))
    if floor_z is not None:
        keep = _above(platform, floor_z)
        platform.mask &= keep
        platform.singular &= keep
    platform_volume = platform.volume()
    n_platform = int(platform.mask.sum())
    singular_fraction = float(platform.singular.sum() / max(n_platform, 1))
    say(f"workspace: platform {platform_volume:.4f} m^3, singular fraction {singular_fraction:.4f} "
        f"({time.perf_counter() - t0:.1f} s)")
    arm, arm_volume, arm_error, gain, arm_singular_fraction, arm_fraction_error = _arm_part(
        robot, kin, h, threshold, say)

    t0 = time.perf_counter()
    hybrid = hybrid_set(robot, platform, arm)
    regular = platform.mask & ~platform.singular
    hybrid_regular = hybrid_set(robot, platform, arm, regular)
    if floor_z is not None:
        hybrid.mask &= _above(hybrid, floor_z)
        hybrid_regular.mask &= _above(hybrid_regular, floor_z)
    hybrid.singular = hybrid.mask & ~hybrid_regular.mask
    hybrid_volume = hybrid.volume()
    hybrid_regular_volume = hybrid_regular.volume()
    coarse = {"platform": _sublattice_volumes(platform.mask, h),
              "arm": _sublattice_volumes(arm.mask, h),
              "hybrid": _hybrid_sublattice_volumes(platform.mask, arm.mask, h),
              "hybrid_nonsingular": _hybrid_sublattice_volumes(regular, arm.mask, h)}
    say(f"workspace: hybrid {hybrid_volume:.4f} m^3 ({time.perf_counter() - t0:.1f} s)")
    fractions = np.array([platform.singular[i::2, j::2, k::2].sum()
                          / max(platform.mask[i::2, j::2, k::2].sum(), 1) for i, j, k in _OFFSETS])

    result = WorkspaceResult()
    result.update({
        "robot": {"name": robot.name, "file": robot.source, "sha256": robot.sha256[:16]},
        "units": {"volumes": "m^3", "resolution_m": "m", "singular_threshold": "1 (|measure|)",
                  "fractions": "1 (of the platform or arm volume)"},
        "resolution_m": h,
        "singular_threshold": threshold,
        "platform_m3": platform_volume,
        "arm_m3": arm_volume,
        "hybrid_m3": hybrid_volume,
        "hybrid_nonsingular_m3": hybrid_regular_volume,
        "hybrid_extrapolated_m3": 2.0 * hybrid_volume - float(coarse["hybrid"].mean()),
        "singular_fraction": singular_fraction,
        "arm_singular_fraction": arm_singular_fraction,
        "by_leg_branches": [
            {"legs": [(k >> i) & 1 for i in range(3)],
             "admissible_m3": float(combo_admissible[k] * h**3),
             "singular_fraction": float(combo_singular[k] / max(combo_admissible[k], 1))}
            for k in range(8)],
        "error_estimate_m3": {
            "platform": _estimate(platform_volume, coarse["platform"]),
            "arm": arm_error,
            "hybrid": _estimate(hybrid_volume, coarse["hybrid"]),
            "hybrid_nonsingular": _estimate(hybrid_regular_volume, coarse["hybrid_nonsingular"])},
        "singular_fraction_error": _estimate(singular_fraction, fractions),
        "arm_singular_fraction_error": arm_fraction_error,
        "arm_axis_gain_m3": gain,
        "coarse_m3": {key: value.tolist() for key, value in coarse.items()},
        "lattice": {"platform": n_platform, "arm": int(arm.mask.sum()),
                    "hybrid": int(hybrid.mask.sum())},
        "method": {
            "platform": "lattice k*h inside the three assembly balls; a point is in when every leg "
                        "has an IK angle (generated parallel_ik, both branches) within phi_limits",
            "arm": f"lattice k*h in the ball of radius L1+L2+L3; a point is in when "
                   f"serial_ik5 gives an admissible branch for one of {ARM_AXES} Fibonacci tool "
                   f"axes, edge points retried with {ARM_REFINE_AXES} more",
            "hybrid": "exact lattice Minkowski sum (FFT convolution) of the platform set, moved "
                      "by L0 along z, and the arm set",
            "volume": "lattice points x h^3",
            "error_estimate": "largest deviation of the 8 sub-lattice (spacing 2h) volumes from "
                              "the volume at h; arm: plus the axis-refinement gain",
            "singular": "a platform point is singular when every admissible leg-branch "
                        "combination has |det(dGamma/dp)/(2b)^3| < singular_threshold (at the "
                        "assembly mode whose FK gives the point back); an arm point when no "
                        "admissible solution found has both |serial_singularity| measures >= it"},
    })
    result["floor_z_m"] = floor_z
    if working:
        t0 = time.perf_counter()
        result["by_working_set"] = working_sets(robot, platform, arm, sets, floor_z)
        result["unresolved_points"] = [int(((sets["mode"][k] == 0) & np.isfinite(sets["measure"][k])).sum())
                                       for k in range(8)]
        say(f"workspace: {len(result['by_working_set'])} working sets "
            f"({time.perf_counter() - t0:.1f} s)")
    grids = {"platform": platform, "arm": arm, "hybrid": hybrid}
    if compare is not None:
        kin_c = _kinematics(compare)
        arm_c, volume_c, error_c, gain_c, fraction_c, fraction_error_c = _arm_part(
            compare, kin_c, h, threshold, say)
        result["compare"] = {"robot": {"name": compare.name, "file": compare.source,
                                       "sha256": compare.sha256[:16]}, "arm_m3": volume_c,
                             "arm_singular_fraction": fraction_c,
                             "arm_singular_fraction_error": fraction_error_c,
                             "error_estimate_m3": error_c, "arm_axis_gain_m3": gain_c,
                             "method": "the comparator's arm set in its base frame, as arm; its "
                                       "platform does not move, so this is its whole workspace"}
        result["hybrid_over_compare"] = hybrid_volume / volume_c if volume_c > 0 else None
        grids["compare_arm"] = arm_c
    result.grids = grids
    return result


def workspace_verdicts(result, above=None) -> dict:
    """The verdicts on the paper's workspace claims from a :func:`workspace` result (with its
    working modes) and optionally the same robot's result with ``floor_z = 0`` (``above``):
    ``wide`` and ``singularity_free``, one sentence each, which the README and the energy
    notebook state word for word."""
    modes = result["by_working_set"]
    largest = max(modes, key=lambda w: w["hybrid_m3"])
    wide = (f"Wide workspace: the tool reaches {result['hybrid_m3']:.1f} m^3 (all 8 leg "
            f"combinations, both modes), {largest['hybrid_m3']:.1f} m^3 in the largest working mode")
    if above is not None:
        wide += f", {above['hybrid_m3']:.1f} m^3 above the base plane"
    inside = sum(w["interior_singular_points"] for w in modes)
    free = (f"Singularity-free: not as a whole ({100 * result['singular_fraction']:.1f} % of the "
            f"platform positions near-singular); in each of the {len(modes)} working modes the "
            "near-singular points lie in a band along its boundary, "
            + ("none inside." if inside == 0 else f"but {inside} inside."))
    return {"wide": wide + ".", "singularity_free": free}


def plot_workspace(robot, result, path, compare=None) -> None:
    """Write the PNG of :func:`hybrid8.app.plotting.render_workspace` to ``path`` (atomically);
    ``result`` as :func:`workspace` returned it (or its JSON: then the grids are recomputed)."""
    from .output import Outputs
    from .plotting import render_workspace
    grids = getattr(result, "grids", None)
    if grids is None or (compare is not None and "compare_arm" not in grids):
        grids = workspace(robot, result["resolution_m"], result["singular_threshold"],
                          compare=compare).grids
    name = compare.name if compare is not None else (result["compare"]["robot"]["name"]
                                                     if "compare_arm" in grids else None)
    outputs = Outputs("workspace")
    outputs.file("--plot", path)
    outputs.put("--plot", render_workspace(robot.name, result, grids, name))
    with outputs:
        outputs.commit()

"""``hybrid8 workspace`` (app/workspace.py) against an independent Monte-Carlo sampling.

The oracles here are written from the geometry, not from the code under test:
    * platform: each leg's IK in its own plane, (rho - a cos phi)^2 + t^2 + (z - a sin phi)^2 = b^2,
      solved as rho cos phi + z sin phi = K, angles wrapped into phi_limits; the direct-singularity
      measure as the determinant of the three unit rod directions (C_i - B_i) / b at the sampled p
      (no forward kinematics, no assembly mode);
    * arm: a modified-DH forward kinematics written here (checked against the generated one) and
      a geometric IK (shoulder, elbow by the law of cosines, wrist from the tool axis in frame 3)
      tried over random tool axes;
    * hybrid: a tool point x is in when x - L0 z - a lies in the platform set for one of many
      arm tool points a produced by this file's FK at random joint angles within the limits.

Each volume is compared twice: the plain Monte-Carlo volume (box volume x hit fraction, 3 sigma),
and, sharper, the difference between the oracle and the code's voxel set at the same random
points (the code's set as a control variate: E[Z] is exactly the code's volume / box volume, so
the difference has the variance of the disagreements only). Both must be within the code's
stated error estimate plus the oracle's own bias estimate plus 3 sigma. Convergence is shown at
three resolutions; CLI JSON, PNG and one-line errors are checked.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybrid8.app import cli
from hybrid8.app.workspace import plot_workspace, workspace
from hybrid8.robot import default_robot_text

ROOT = Path(__file__).resolve().parents[1]
RESOLUTIONS = (0.1, 0.075, 0.05)


# --- independent oracles ----------------------------------------------------------------------

def within(angle, lo, hi):
    """angle + 2 pi k in [lo, hi] for some integer k (radians); NaN -> False."""
    with np.errstate(invalid="ignore"):
        shifted = lo + np.mod(angle - lo, 2.0 * np.pi)
        return shifted <= hi + 1e-12


def reach_angle(K, R):
    """arccos(K / R), NaN where |K / R| > 1; a leg exactly at full stretch or fold (|K / R| = 1
    up to round-off, a lattice point can sit there exactly) counts as reaching."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = K / R
        return np.where(np.abs(ratio) <= 1.0 + 1e-9, np.arccos(np.clip(ratio, -1.0, 1.0)), np.nan)


def leg_solutions(robot, p):
    """(n, 3, 2) actuator angles (NaN where the leg cannot reach) and (n, 3, 2, 3) unit rod
    directions, for platform positions p (n, 3); leg i, solution j."""
    par = robot.parallel
    n = len(p)
    phi = np.full((n, 3, 2), np.nan)
    rods = np.full((n, 3, 2, 3), np.nan)
    for i, beta in enumerate(np.radians(par.beta)):
        u = np.array([math.cos(beta), math.sin(beta), 0.0])
        v = np.array([-math.sin(beta), math.cos(beta), 0.0])
        d = p + (par.h - par.r) * u               # from the base joint A_i to the platform joint C_i
        rho, t, z = d @ u, d @ v, d[:, 2]
        K = (rho**2 + t**2 + z**2 + par.a**2 - par.b**2) / (2.0 * par.a)
        R = np.hypot(rho, z)
        spread = reach_angle(K, R)
        for j, sign in enumerate((-1.0, 1.0)):
            angle = np.arctan2(z, rho) + sign * spread
            phi[:, i, j] = angle
            elbow = par.a * (np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * np.array([0, 0, 1.0]))
            rods[:, i, j] = (d - elbow) / par.b
    return phi, rods


def platform_member(robot, p):
    """bool (n,): every leg reaches p (n, 3) with an angle within its limits (the lean test)."""
    par = robot.parallel
    limits = np.radians(np.array(par.phi_limits))
    inside = np.ones(len(p), bool)
    for i, beta in enumerate(np.radians(par.beta)):
        c, s = math.cos(beta), math.sin(beta)
        dx = p[:, 0] + (par.h - par.r) * c
        dy = p[:, 1] + (par.h - par.r) * s
        z = p[:, 2]
        rho = dx * c + dy * s
        K = (dx * dx + dy * dy + z * z + par.a**2 - par.b**2) / (2.0 * par.a)
        spread = reach_angle(K, np.hypot(rho, z))
        centre = np.arctan2(z, rho)
        inside &= (within(centre - spread, *limits[i]) | within(centre + spread, *limits[i]))
    return inside


def platform_oracle(robot, p, threshold):
    """bool (n,) in the platform set; bool (n,) singular (every admissible combination's
    |det(unit rods)| below threshold); (n,) the largest admissible |det|."""
    phi, rods = leg_solutions(robot, p)
    limits = np.radians(np.array(robot.parallel.phi_limits))
    ok = within(phi, limits[None, :, 0, None], limits[None, :, 1, None])        # (n, 3, 2)
    inside = ok.any(axis=2).all(axis=1)
    best = np.zeros(len(p))
    for combo in range(8):
        j = [(combo >> i) & 1 for i in range(3)]
        admissible = ok[:, 0, j[0]] & ok[:, 1, j[1]] & ok[:, 2, j[2]]
        matrix = np.stack([rods[:, i, j[i]] for i in range(3)], axis=1)
        det = np.abs(np.linalg.det(np.nan_to_num(matrix)))
        best = np.where(admissible, np.maximum(best, det), best)
    return inside, inside & (best < threshold), best


def rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1),
                     np.stack([zero, s, c], -1)], -2)


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1),
                     np.stack([zero, zero, one], -1)], -2)


def dh_table(robot):
    s = robot.serial
    return [(0.0, 0.0, 0.0), (math.pi / 2, 0.0, 0.0), (0.0, s.L1, 0.0), (math.pi / 2, 0.0, s.L2),
            (math.pi / 2, 0.0, 0.0)]


def arm_fk(robot, theta):
    """Tool point (n, 3) and tool axis (n, 3) in the arm's base frame, modified DH
    T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i), tool a = L3 along x5."""
    n = len(theta)
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    o = np.zeros((n, 3))
    for i, (alpha, a, d) in enumerate(dh_table(robot)):
        o = o + R[:, :, 0] * a
        R = R @ rot_x(np.full(n, alpha)) @ rot_z(theta[:, i])
        o = o + R[:, :, 2] * d
    return o + robot.serial.L3 * R[:, :, 0], R[:, :, 0]


def arm_oracle(robot, x, axes):
    """bool (n,): the arm reaches x (n, 3) with one of ``axes`` (m, 3) within its limits."""
    s = robot.serial
    limits = np.radians(np.array([link.limits for link in s.links]))
    found = np.zeros(len(x), bool)
    possible = np.linalg.norm(x, axis=1) <= s.L1 + s.L2 + s.L3      # triangle inequality
    for first in range(0, len(axes), 25):
        todo = np.flatnonzero(~found & possible)
        if not len(todo):
            break
        u = axes[first:first + 25]
        X = x[todo][:, None, :]
        W = X - s.L3 * u[None]                                        # wrist centre (k, m, 3)
        base = np.arctan2(W[..., 1], W[..., 0])
        radial = np.hypot(W[..., 0], W[..., 1])
        hit = np.zeros(W.shape[:2], bool)
        for shoulder in (0, 1):
            theta1 = base + shoulder * np.pi
            rho = radial * (1 - 2 * shoulder)
            z = W[..., 2]
            S = (rho**2 + z**2 - s.L1**2 - s.L2**2) / (2 * s.L1 * s.L2)
            with np.errstate(invalid="ignore"):
                first3 = np.arcsin(S)
            for theta3 in (first3, np.pi - first3):
                theta2 = np.arctan2(z, rho) - np.arctan2(-s.L2 * np.cos(theta3), s.L1 + s.L2 * np.sin(theta3))
                # v = R03^T u with R03 = Rz(theta1) Rx(90 deg) Rz(theta2 + theta3)
                c1, s1 = np.cos(theta1), np.sin(theta1)
                w0 = c1 * u[None, :, 0] + s1 * u[None, :, 1]
                w1 = -s1 * u[None, :, 0] + c1 * u[None, :, 1]
                w2 = np.broadcast_to(u[None, :, 2], w0.shape)
                c23, s23 = np.cos(theta2 + theta3), np.sin(theta2 + theta3)
                v = np.stack([c23 * w0 + s23 * w2, -s23 * w0 + c23 * w2, -w1], axis=-1)
                arm = (within(theta1, *limits[0]) & within(theta2, *limits[1])
                       & within(theta3, *limits[2]))
                with np.errstate(invalid="ignore"):
                    first5 = np.arcsin(np.clip(-v[..., 1], -1.0, 1.0))
                for theta5 in (first5, np.pi - first5):
                    sign = np.where(np.cos(theta5) >= 0, 1.0, -1.0)
                    theta4 = np.arctan2(sign * v[..., 2], sign * v[..., 0])
                    hit |= arm & within(theta4, *limits[3]) & within(theta5, *limits[4])
        found[todo] = hit.any(axis=1)
    return found


def random_axes(rng, m):
    u = rng.normal(size=(m, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def code_membership(grid, x):
    """bool (n,): the code's voxel set at the lattice point nearest to each x (n, 3)."""
    index = np.rint((x - grid.offset) / grid.h).astype(int) - grid.start
    inside = np.all((index >= 0) & (index < np.array(grid.mask.shape)), axis=1)
    out = np.zeros(len(x), bool)
    i = index[inside]
    out[inside] = grid.mask[i[:, 0], i[:, 1], i[:, 2]]
    return out


def code_singular(grid, x):
    index = np.rint((x - grid.offset) / grid.h).astype(int) - grid.start
    inside = np.all((index >= 0) & (index < np.array(grid.mask.shape)), axis=1)
    out = np.zeros(len(x), bool)
    i = index[inside]
    out[inside] = grid.singular[i[:, 0], i[:, 1], i[:, 2]]
    return out


def compare(box_volume, oracle, code, code_volume, allowed, bias=0.0):
    """Plain MC volume and control-variate difference (oracle - code); both within ``allowed``
    (the code's error estimate) + ``bias`` (the oracle's own, from below) + 3 sigma. With a
    bias, the oracle is a sound lower bound (every point it finds has a witness), so the
    difference must also be within ``allowed`` + 3 sigma without the bias: the code may not be
    lower than its stated error allows."""
    n = len(oracle)
    mc = box_volume * oracle.mean()
    sigma_mc = box_volume * oracle.std() / math.sqrt(n)
    diff = oracle.astype(float) - code.astype(float)
    d = box_volume * diff.mean()
    sigma_d = box_volume * diff.std() / math.sqrt(n)
    print(f"MC {mc:.4f} +- {sigma_mc:.4f} m^3, code {code_volume:.4f} (error estimate "
          f"{allowed:.4f}, oracle bias {bias:.4f}), "
          f"oracle - code at the same points {d:+.4f} +- {sigma_d:.4f}")
    assert abs(mc - code_volume) <= allowed + bias + 3 * sigma_mc, (mc, sigma_mc, code_volume, allowed)
    assert abs(d) <= allowed + bias + 3 * sigma_d, (d, sigma_d, allowed, bias)
    assert d <= allowed + 3 * sigma_d, (d, sigma_d, allowed)
    return mc, sigma_mc, d, sigma_d


# --- fixtures ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def results(robot):
    return {h: workspace(robot, h) for h in RESOLUTIONS}


@pytest.fixture(scope="module")
def result(results):
    return results[0.05]


def platform_box(robot):
    par = robot.parallel
    beta = np.radians(par.beta)
    centres = (par.r - par.h) * np.stack([np.cos(beta), np.sin(beta), np.zeros(3)], axis=-1)
    return (centres - (par.a + par.b)).max(axis=0), (centres + (par.a + par.b)).min(axis=0)


# --- the oracles themselves -------------------------------------------------------------------

def test_oracles_model_the_robot(robot, kin):
    """This file's arm FK equals the generated one (validated against Pinocchio elsewhere); the
    arm oracle finds FK points with their own axis; the leg oracle reproduces the generated
    parallel FK's platform positions' actuator angles."""
    rng = np.random.default_rng(1)
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    theta = rng.uniform(lo, hi, size=(500, 5))
    point, axis = arm_fk(robot, theta)
    T = kin.serial_fk(theta)
    assert np.abs(point - T[:, :3, 3]).max() < 1e-12
    assert np.abs(axis - T[:, :3, 0]).max() < 1e-12
    for k in range(len(point)):
        assert arm_oracle(robot, point[k:k + 1], axis[k:k + 1])[0], theta[k]
    phi_lo, phi_hi = np.radians(np.array(robot.parallel.phi_limits)).T
    phi = rng.uniform(phi_lo, phi_hi, size=(500, 3))
    p, status = kin.parallel_fk(phi, robot.parallel.mode)
    ok = status == 0
    solutions, _ = leg_solutions(robot, p[ok])
    gap = np.abs(np.angle(np.exp(1j * (solutions - phi[ok][:, :, None])))).min(axis=2)
    assert ok.sum() > 300 and gap.max() < 1e-7
    inside, _, _ = platform_oracle(robot, p[ok], 0.1)
    assert inside.all()


# --- volumes ----------------------------------------------------------------------------------

def test_platform_volume_and_singular_fraction(robot, result):
    rng = np.random.default_rng(2)
    lo, hi = platform_box(robot)
    box = float(np.prod(hi - lo))
    x = rng.uniform(lo, hi, size=(120_000, 3))
    inside, singular, _ = platform_oracle(robot, x, result["singular_threshold"])
    grid = result.grids["platform"]
    compare(box, inside, code_membership(grid, x), result["platform_m3"],
            result["error_estimate_m3"]["platform"])
    # singular fraction: over the oracle's platform points, the oracle's own singular test
    # against the stated fraction; and the code's singular voxels at the same points
    fraction = singular[inside].mean()
    sigma = math.sqrt(fraction * (1 - fraction) / inside.sum())
    print(f"singular fraction MC {fraction:.4f} +- {sigma:.4f}, code {result['singular_fraction']:.4f}")
    assert abs(fraction - result["singular_fraction"]) <= result["singular_fraction_error"] + 3 * sigma
    both = inside & code_membership(grid, x)
    disagree = (singular[both] != code_singular(grid, x)[both]).mean()
    assert disagree < 0.03, disagree          # only where the measure crosses the threshold
    assert 0.0 < result["singular_fraction"] < 0.5


def test_platform_lattice_exact(robot, result):
    """At the code's own lattice points the oracle gives the same membership, and the same
    singular flag except within 1e-9 of the threshold."""
    grid = result.grids["platform"]
    coords = np.stack(np.meshgrid(*grid.axes(), indexing="ij"), axis=-1).reshape(-1, 3)
    member = platform_member(robot, coords)
    assert np.array_equal(member, grid.mask.ravel())
    points = coords[member]
    _, singular, best = platform_oracle(robot, points, result["singular_threshold"])
    code = grid.singular.ravel()[member]
    differ = (singular != code) & (np.abs(best - result["singular_threshold"]) > 1e-9)
    assert not differ.any(), points[differ][:5]


def test_arm_volume(robot, result):
    rng = np.random.default_rng(3)
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    radius = reach + result["resolution_m"]     # holds every voxel of lattice points within reach
    x = rng.uniform(-radius, radius, size=(20_000, 3))
    x = x[np.linalg.norm(x, axis=1) <= radius][:5_000]
    ball = 4.0 / 3.0 * math.pi * radius**3
    oracle = arm_oracle(robot, x, random_axes(rng, 300))
    more = arm_oracle(robot, x[~oracle], random_axes(rng, 1200))
    bias = ball * more.sum() / len(x)              # what 4x more axes add: the oracle's bias
    oracle[np.flatnonzero(~oracle)[more]] = True
    compare(ball, oracle, code_membership(result.grids["arm"], x), result["arm_m3"],
            result["error_estimate_m3"]["arm"], bias)


def random_witnesses(robot, rng, k):
    """(k, 3) arm tool points at joint angles within the limits (each is in the arm set), biased
    to the arm set's boundary, which is what decides the hybrid set's boundary: each joint is
    at one of its limits with probability 1/4, theta3 and theta5 near 90 deg (full stretch) with
    probability 1/2, else uniform."""
    lo, hi = np.radians(np.array([link.limits for link in robot.serial.links])).T
    theta = rng.uniform(lo, hi, size=(k, 5))
    at_limit = rng.random((k, 5)) < 0.25
    theta = np.where(at_limit, np.where(rng.random((k, 5)) < 0.5, lo, hi), theta)
    for j in (2, 4):
        stretch = rng.random(k) < 0.5
        theta[stretch, j] = np.clip(rng.normal(math.pi / 2, 0.05, stretch.sum()), lo[j], hi[j])
    return arm_fk(robot, theta)[0]


def test_hybrid_volume(robot, result):
    rng = np.random.default_rng(4)
    s = robot.serial
    reach = s.L1 + s.L2 + s.L3
    base = np.array([0.0, 0.0, s.L0])
    plo, phi_ = platform_box(robot)
    p = rng.uniform(plo, phi_, size=(200_000, 3))
    p = p[platform_member(robot, p)]                    # about 20000 points of the platform set
    lo, hi = p.min(axis=0) - 0.1 + base - reach, p.max(axis=0) + 0.1 + base + reach
    grid = result.grids["hybrid"]
    points = grid.offset + grid.h * (grid.start + np.argwhere(grid.mask))
    half = grid.h / 2                                   # the box holds every voxel of the code
    assert np.all(points.min(axis=0) - half >= lo) and np.all(points.max(axis=0) + half <= hi)
    box = float(np.prod(hi - lo))
    x = rng.uniform(lo, hi, size=(2500, 3))
    # sound exclusion: a tool point needs a platform point within the arm's reach (L1+L2+L3)
    # of x - L0 z; the platform sample's covering radius is far below the 0.15 m margin
    near = np.array([np.sqrt(((p[::2] - y) ** 2).sum(axis=1)).min() for y in x - base]) <= reach + 0.15
    witnesses = random_witnesses(robot, rng, 4000)

    def oracle(found, witnesses):
        """Add to ``found`` the x with x - L0 z - a in the platform set for an a of witnesses."""
        found = found.copy()
        for first in range(0, len(witnesses), 250):
            todo = np.flatnonzero(~found & near)
            if not len(todo):
                break
            candidates = (x[todo][:, None, :] - base - witnesses[None, first:first + 250]).reshape(-1, 3)
            found[todo] = platform_member(robot, candidates).reshape(len(todo), -1).any(axis=1)
        return found

    coarse = oracle(np.zeros(len(x), bool), witnesses[:1000])
    fine = oracle(coarse, witnesses[1000:])
    bias = box * (fine.sum() - coarse.sum()) / len(x)   # 4x the witnesses: the oracle's bias
    code = code_membership(grid, x)
    compare(box, fine, code, result["hybrid_m3"], result["error_estimate_m3"]["hybrid"], bias)
    # every disagreement is at the code's boundary: within two lattice steps of both states
    padded = np.pad(grid.mask, 2)
    lattice = np.rint((x - grid.offset) / grid.h).astype(int) - grid.start + 2
    for k in np.flatnonzero(fine != code):
        i = lattice[k]
        window = padded[i[0] - 2:i[0] + 3, i[1] - 2:i[1] + 3, i[2] - 2:i[2] + 3]
        assert window.any() and not window.all(), x[k]


def test_convergence(results):
    """The error estimates shrink with the spacing, and every pair of resolutions agrees within
    the sum of their error estimates; the hybrid lattice sum grows towards its extrapolation."""
    keys = {"platform_m3": "platform", "arm_m3": "arm", "hybrid_m3": "hybrid",
            "hybrid_nonsingular_m3": "hybrid_nonsingular"}
    for key, error in keys.items():
        values = [results[h][key] for h in RESOLUTIONS]
        errors = [results[h]["error_estimate_m3"][error] for h in RESOLUTIONS]
        assert errors[-1] < errors[0], (key, errors)
        for i in range(3):
            for j in range(i + 1, 3):
                assert abs(values[i] - values[j]) <= errors[i] + errors[j], (key, values, errors)
    # the lattice sum is low by a first-order boundary layer (plus the platform and arm sets'
    # own lattice noise, which dominates at the coarse end): finest above coarsest, and the
    # first-order extrapolation above the lattice value
    hybrid = [results[h]["hybrid_m3"] for h in RESOLUTIONS]
    assert hybrid[0] < hybrid[2] < results[0.05]["hybrid_extrapolated_m3"]
    fractions = [results[h]["singular_fraction"] for h in RESOLUTIONS]
    errors = [results[h]["singular_fraction_error"] for h in RESOLUTIONS]
    assert abs(fractions[0] - fractions[2]) <= errors[0] + errors[2]


def test_result_is_json_and_consistent(result):
    data = json.loads(json.dumps(result))
    for key in ("platform_m3", "arm_m3", "hybrid_m3", "singular_fraction", "singular_threshold",
                "resolution_m", "method", "error_estimate_m3"):
        assert key in data
    assert data["hybrid_nonsingular_m3"] <= data["hybrid_m3"]
    by = data["by_leg_branches"]
    assert len(by) == 8 and max(b["admissible_m3"] for b in by) <= data["platform_m3"] + 1e-12


# --- command line -----------------------------------------------------------------------------

def test_cli_json_plot_compare(tmp_path):
    """The comparator is the embedded robot's file itself (a different robot file would be
    derived in memory, about 10 s): its arm volume must then equal the robot's own."""
    (tmp_path / "serial.toml").write_text(default_robot_text())
    figure = tmp_path / "ws.png"
    run = subprocess.run([sys.executable, "-m", "hybrid8", "workspace", "--resolution", "0.2",
                          "--json", "--plot", str(figure), "--compare", str(tmp_path / "serial.toml")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert data["resolution_m"] == 0.2 and data["compare"]["robot"]["name"] == "paper"
    assert data["robot"] == {"name": "paper", "file": "<default>", "sha256": data["robot"]["sha256"]}
    assert data["compare"]["arm_m3"] == data["arm_m3"]
    assert data["hybrid_over_compare"] == pytest.approx(data["hybrid_m3"] / data["compare"]["arm_m3"])
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 20_000
    assert "Traceback" not in run.stderr


def test_plot_from_json(robot, result, tmp_path):
    figure = tmp_path / "again.png"
    plot_workspace(robot, json.loads(json.dumps(result | {"resolution_m": 0.5})), figure)
    assert figure.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, needle", [
    (["--resolution", "0"], "--resolution"),
    (["--resolution", "-0.1"], "--resolution"),
    (["--resolution", "abc"], "--resolution"),
    (["--resolution", "nan"], "--resolution"),
    (["--resolution", "0.002"], "--resolution"),
    (["--singular-threshold", "1.5"], "--singular-threshold"),
    (["--compare", "/nonexistent/serial.toml"], "--compare"),
    (["--compare", "BAD"], "--compare"),
    (["--plot", "/nonexistent/folder/ws.png"], "--plot"),
    (["--plot", "DIR"], "--plot"),
])
def test_bad_options(argv, needle, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(default_robot_text().replace("L1 = 0.310", "L1 = -1.0"))
    argv = [str(bad) if a == "BAD" else str(tmp_path) if a == "DIR" else a for a in argv]
    code = cli.main(["workspace", "--resolution", "0.5", *argv] if argv[0] != "--resolution"
                    else ["workspace", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err, err


# --- working modes and the floor ------------------------------------------------------------

def oracle_working_modes(robot, points, threshold):
    """Per oracle leg combination and sign of det(unit rods), over lattice points (n, 3): the
    members (n,) bool, near-singular (n,) bool and 'mode +1' (n,) bool: p is the higher of the
    mirror pair of assemblies (the reflection of p through the plane of the three sphere centres
    C_i - b rod_i), written here from the geometry (no forward kinematics)."""
    phi, rods = leg_solutions(robot, points)
    limits = np.radians(np.array(robot.parallel.phi_limits))
    ok = within(phi, limits[None, :, 0, None], limits[None, :, 1, None])
    b = robot.parallel.b
    out = {}
    for combo in range(8):
        j = [(combo >> i) & 1 for i in range(3)]
        admissible = ok[:, 0, j[0]] & ok[:, 1, j[1]] & ok[:, 2, j[2]]
        unit = np.stack([rods[:, i, j[i]] for i in range(3)], axis=1)            # (n, 3, 3)
        det = np.linalg.det(np.nan_to_num(unit))
        centres = points[:, None, :] - b * np.nan_to_num(unit)
        normal = np.cross(centres[:, 1] - centres[:, 0], centres[:, 2] - centres[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        mirror_z = points[:, 2] - 2 * np.sum((points - centres[:, 0]) * normal, 1) * normal[:, 2]
        for sign in (1, -1):
            member = admissible & ((det > 0) if sign > 0 else (det <= 0))
            out[(combo, sign)] = (member, member & (np.abs(det) < threshold),
                                  member & (points[:, 2] > mirror_z))
    return out


def test_working_modes_against_the_geometry(robot, results):
    """Per working mode (leg combination, side of the direct-singular surface): the lattice
    point count, the near-singular count and the count the robot file's FK labels mode +1 equal
    the geometric oracle's (as multisets: the combination numbering may differ); the near-
    singular points of each mode all join its boundary (a breadth-first search written here);
    each mode's hybrid volume lies within the union's."""
    from collections import deque
    result = results[0.1]
    h = result["resolution_m"]
    grid = result.grids["platform"]
    axes = grid.axes()
    coords = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    modes = oracle_working_modes(robot, coords, result["singular_threshold"])
    oracle = sorted((int(m.sum()), int(nr.sum()), int(up.sum())) for m, nr, up in modes.values() if m.any())
    code = sorted((round(w["platform_m3"] / h**3), round(w["singular_fraction"] * w["platform_m3"] / h**3),
                   round(w["mode_plus_share"] * w["platform_m3"] / h**3)) for w in result["by_working_set"])
    assert code == oracle
    shape = grid.mask.shape
    for member, near, _ in modes.values():
        member, near = member.reshape(shape), near.reshape(shape)
        seen = np.zeros(shape, bool)
        queue = deque()
        for idx in zip(*np.nonzero(near)):
            for d in range(3):
                for step in (-1, 1):
                    nb = list(idx)
                    nb[d] += step
                    if not (0 <= nb[d] < shape[d]) or not member[tuple(nb)]:
                        if not seen[idx]:
                            seen[idx] = True
                            queue.append(idx)
        while queue:
            idx = queue.popleft()
            for d in range(3):
                for step in (-1, 1):
                    nb = list(idx)
                    nb[d] += step
                    nb = tuple(nb)
                    if 0 <= nb[d] < shape[d] and near[nb] and not seen[nb]:
                        seen[nb] = True
                        queue.append(nb)
        inside = int((near & ~seen).sum())
        assert inside == 0, inside
    assert all(w["interior_singular_points"] == 0 for w in result["by_working_set"])
    assert max(w["hybrid_m3"] for w in result["by_working_set"]) <= result["hybrid_m3"] + 1e-12
    # the robot file's mode label (larger platform z) is not one working mode
    assert any(0.05 < w["mode_plus_share"] < 0.95 for w in result["by_working_set"])


@pytest.fixture(scope="module")
def floored(robot):
    return workspace(robot, 0.1, floor_z=0.0)


def test_floor_drops_what_is_below(robot, results, floored):
    """--floor 0: the platform set is the full set's points with z >= 0 (and the oracle's);
    every hybrid tool point counted is at z >= 0 and in the full hybrid set."""
    full = results[0.1]
    assert floored["floor_z_m"] == 0.0
    g, f = full.grids["platform"], floored.grids["platform"]
    z = g.axes()[2][None, None, :]
    assert np.array_equal(f.mask, g.mask & (z >= 0))
    coords = np.stack(np.meshgrid(*f.axes(), indexing="ij"), axis=-1).reshape(-1, 3)
    assert np.array_equal(f.mask.ravel(), platform_member(robot, coords) & (coords[:, 2] >= 0))
    hf, hg = floored.grids["hybrid"], full.grids["hybrid"]
    assert np.array_equal(hf.start, hg.start) and hf.mask.shape == hg.mask.shape
    assert not (hf.mask & ~hg.mask).any()
    assert (hf.axes()[2][np.nonzero(hf.mask.any(axis=(0, 1)))[0]] >= -1e-12).all()
    assert floored["hybrid_m3"] < full["hybrid_m3"]
    assert sum(w["platform_m3"] for w in floored["by_working_set"]) <= 8 * floored["platform_m3"]
    code = cli.main(["workspace", "--resolution", "0.5", "--floor", "abc"])
    assert code == 2


def test_readme_states_the_workspace_verdicts(results, floored):
    """The README's workspace verdicts are workspace_verdicts' sentences word for word (the
    energy notebook prints the same function's)."""
    from hybrid8.app.workspace import workspace_verdicts
    readme = " ".join((ROOT / "README.md").read_text().split())
    for sentence in workspace_verdicts(results[0.1], floored).values():
        assert " ".join(sentence.split()) in readme, sentence

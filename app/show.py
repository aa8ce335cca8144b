"""A picture of the robot in one configuration, or a few frames along a trajectory
(``hybrid8 show``): the legs, the platform, the arm and the tool axis, drawn from the exported
tree (:func:`hybrid8.app.export.robot_tree`) placed at hybrid8's state
(:func:`hybrid8.app.export.mujoco_qpos`). MuJoCo's off-screen renderer draws the exported
MJCF where OpenGL works headless (EGL or OSMesa); matplotlib draws the same segments
everywhere else (or on request). Returns PNG bytes; prints nothing.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .export import ExportError, _as_model, mjcf_text, mujoco_qpos, robot_tree
from .plotting import PlotError, _png, require_matplotlib

__all__ = ["RENDERERS", "tree_frames", "render_robot", "TOOL_AXIS_M", "MAX_FRAMES"]

RENDERERS = ("auto", "mujoco", "matplotlib")
#: the drawn length of the tool axis, m
TOOL_AXIS_M = 0.15
#: the most configurations one picture draws
MAX_FRAMES = 12


def _rotation(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` about the unit vector ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * skew + (1.0 - math.cos(angle)) * skew @ skew


def tree_frames(bodies, qpos) -> dict:
    """Each body's frame in the world, name -> (R (3, 3), origin (3,)), for the joint values
    ``qpos`` (in the tree's joint order): the tree's own placements (parent frame, fixed
    offset and rotation, then each joint: a rotation about or a translation along its axis)."""
    frames, k = {}, 0
    for body in bodies:
        R, o = frames[body.parent] if body.parent is not None else (np.eye(3), np.zeros(3))
        axis = {"x": (1.0, 0.0, 0.0), "z": (0.0, 0.0, 1.0)}[body.rotation[0]]
        o = o + R @ np.asarray(body.pos, dtype=float)
        R = R @ _rotation(axis, body.rotation[1])
        for joint in body.joints:
            if joint.kind == "hinge":
                R = R @ _rotation(joint.axis, qpos[k])
            else:
                o = o + R @ (np.asarray(joint.axis, dtype=float) * qpos[k])
            k += 1
        frames[body.name] = (R, o)
    return frames


def _segments(bodies, frames):
    """World segments [(start (3,), end (3,), radius, body name)] and the tool (point, axis)."""
    out, tool = [], None
    for body in bodies:
        R, o = frames[body.name]
        for start, end, radius in body.segments:
            out.append((o + R @ np.asarray(start), o + R @ np.asarray(end), radius, body.name))
        for name, pos in body.sites:
            if name == "tool":
                tool = (o + R @ np.asarray(pos), R[:, 0])
    return out, tool


def _colour(name: str) -> str:
    if name.startswith("input_link"):
        return "#1f77b4"
    if name.startswith("rod"):
        return "#7f7f7f"
    if name in ("platform", "base"):
        return "#2ca02c"
    return "#d62728"


def _matplotlib(robot, bodies, states, title: str) -> bytes:
    plt = require_matplotlib("show")
    fig = plt.figure(figsize=(7.0, 6.5))
    ax = fig.add_subplot(projection="3d")
    points, path = [], []
    for n, state in enumerate(states):
        alpha = 1.0 if n == len(states) - 1 else 0.25 + 0.5 * n / max(1, len(states) - 1)
        segments, tool = _segments(bodies, tree_frames(bodies, state.qpos))
        for a, b, radius, name in segments:
            ax.plot(*zip(a, b), color=_colour(name), lw=max(1.0, 120 * radius), alpha=alpha,
                    solid_capstyle="round")
            points += [a, b]
        point, axis = tool
        tip = point + TOOL_AXIS_M * axis
        ax.plot(*zip(point, tip), color="#ff7f0e", lw=2.5, alpha=alpha)
        ax.scatter(*tip, color="#ff7f0e", s=12, alpha=alpha)
        path.append(point)
        points.append(tip)
    if len(path) > 1:
        ax.plot(*np.array(path).T, color="k", lw=1.0, ls="--", label="tool point")
    pts = np.array(points)
    centre, half = (pts.max(0) + pts.min(0)) / 2, (pts.max(0) - pts.min(0)).max() / 2 + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(0.0, centre[2] - half) if pts[:, 2].min() >= 0 else centre[2] - half,
                max(0.0, centre[2] - half) + 2 * half if pts[:, 2].min() >= 0 else centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=20, azim=-60)
    ax.set_title(title, fontsize=9)
    from matplotlib.lines import Line2D
    ax.legend(handles=[Line2D([], [], color=_colour(n), lw=3, label=label) for n, label in
                       (("input_link", "input links"), ("rod", "parallelogram rods"),
                        ("platform", "base, platform"), ("link", "arm"))]
              + [Line2D([], [], color="#ff7f0e", lw=3, label="tool axis")],
              loc="upper left", fontsize=8, frameon=False)
    return _png(fig, plt)


def _mujoco(robot, states, title: str, width=640, height=480) -> bytes:
    """MuJoCo's off-screen rendering of the exported MJCF at the last of ``states`` (640 x 480,
    MuJoCo's default off-screen buffer). Raises PlotError where OpenGL is unavailable."""
    import warnings
    os.environ.setdefault("MUJOCO_GL", "egl")        # read when mujoco is first imported
    try:
        with warnings.catch_warnings():              # GLFW's complaints without a display
            warnings.simplefilter("ignore")
            import mujoco
            m = mujoco.MjModel.from_xml_string(mjcf_text(robot))
            d = mujoco.MjData(m)
            renderer = mujoco.Renderer(m, height, width)
    except Exception as error:                       # no mujoco, no EGL/OSMesa context, ...
        raise PlotError(f"show: MuJoCo cannot render here ({type(error).__name__}: "
                        f"{str(error).splitlines()[0] if str(error) else ''})") from None
    try:
        d.qpos[:] = states[-1].qpos
        mujoco.mj_forward(m, d)
        camera = mujoco.MjvCamera()
        points = d.xpos[1:]
        camera.lookat[:] = (points.max(0) + points.min(0)) / 2
        camera.distance = 1.4 * float(np.ptp(points, axis=0).max()) + 0.5
        camera.azimuth, camera.elevation = 120.0, -15.0
        renderer.update_scene(d, camera=camera)
        image = renderer.render()
    finally:
        renderer.close()
    plt = require_matplotlib("show")
    fig = plt.figure(figsize=(width / 100, height / 100))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(image)
    ax.set_axis_off()
    ax.text(8, 20, title, fontsize=9, color="k")
    return _png(fig, plt)


def render_robot(model, q, mode=None, renderer: str = "auto", title: str | None = None) -> tuple[bytes, str]:
    """A PNG of ``model`` at the configurations ``q`` ((8,) or (n, 8) rad: phi1..3, theta1..5;
    at most :data:`MAX_FRAMES`, drawn lighter to darker in time), assembly ``mode`` (default
    the robot file's). ``renderer``: "mujoco", "matplotlib" or "auto" (MuJoCo where it renders
    headless, else matplotlib). Returns (PNG bytes, the renderer used). Raises ExportError for a
    state that does not assemble, PlotError when the renderer cannot draw."""
    if renderer not in RENDERERS:
        raise PlotError(f"show: --renderer {renderer!r} is not one of {', '.join(RENDERERS)}")
    m = _as_model(model)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[1] != 8 or not 1 <= len(q) <= MAX_FRAMES:
        raise PlotError(f"show: expected 1 to {MAX_FRAMES} configurations of 8 joints, got shape {q.shape}")
    states = [mujoco_qpos(m, row[:3], row[3:], mode) for row in q]
    deg = np.degrees(q[-1])
    text = title or (f"robot '{m.robot.name}', mode {states[-1].mode:+d}: phi = "
                     + ", ".join(f"{v:.1f}" for v in deg[:3]) + " deg; theta = "
                     + ", ".join(f"{v:.1f}" for v in deg[3:]) + " deg")
    if renderer in ("auto", "mujoco"):
        try:
            return _mujoco(m.robot, states, text), "mujoco"
        except PlotError:
            if renderer == "mujoco":
                raise
    return _matplotlib(m.robot, robot_tree(m.robot), states, text), "matplotlib"

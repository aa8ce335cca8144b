"""Every figure hybrid8 draws, in one place: PNG bytes rendered completely in memory (the
commands write them through :mod:`hybrid8.app.output`). One colour per joint across every
figure (:data:`JOINT_COLOURS`: phi1..3, theta1..5, and the same colour for that joint's
torque Q_i / tau_i). matplotlib is optional (the ``[plot]`` extra); :func:`require_matplotlib`
refuses before any work when it is missing.
"""
from __future__ import annotations

import io

import numpy as np

__all__ = ["PlotError", "JOINT_COLOURS", "JOINT_LABELS", "TORQUE_LABELS", "require_matplotlib",
           "render_id", "render_plan", "render_workspace", "render_energy", "render_pareto"]

#: one colour per joint q = (phi1..3, theta1..5), used for its angle, rate and torque everywhere
JOINT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#17becf")
JOINT_LABELS = ("phi1", "phi2", "phi3", "theta1", "theta2", "theta3", "theta4", "theta5")
TORQUE_LABELS = ("$Q_1$", "$Q_2$", "$Q_3$", r"$\tau_1$", r"$\tau_2$", r"$\tau_3$", r"$\tau_4$",
                 r"$\tau_5$")
_PART_COLOURS = {"parallel": "#4c72b0", "arm": "#dd8452", "total": "k", "serial": "#8172b3"}


class PlotError(ValueError):
    """A figure that cannot be drawn (matplotlib missing); one line naming the option."""


def require_matplotlib(option: str = "--plot"):
    """matplotlib.pyplot on the Agg backend, or PlotError naming ``option`` and the extra."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotError(f"{option} needs matplotlib: pip install 'hybrid8[plot]' (or matplotlib)") from None
    return plt


def _png(fig, plt, dpi=100) -> bytes:
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return buffer.getvalue()


def _legend(ax):
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def render_id(result: dict, title: str | None = None) -> bytes:
    """Torques, powers and energies along a trajectory (four panels): ``result`` has t (n,),
    tau (n, 8) N m, P_total, E_total, E_consumed (n,) and either power and E_consumed_joint
    (n, 8) or their per-part sums power_parallel, power_arm, consumed_parallel, consumed_arm."""
    plt = require_matplotlib()
    t, tau = result["t"], result["tau"]
    if "power" in result:
        power_parallel = result["power"][:, :3].sum(axis=1)
        power_arm = result["power"][:, 3:].sum(axis=1)
        consumed_parallel = result["E_consumed_joint"][:, :3].sum(axis=1)
        consumed_arm = result["E_consumed_joint"][:, 3:].sum(axis=1)
    else:
        power_parallel, power_arm = result["power_parallel"], result["power_arm"]
        consumed_parallel, consumed_arm = result["consumed_parallel"], result["consumed_arm"]
    fig, axes = plt.subplots(4, 1, figsize=(10, 12), sharex=True, constrained_layout=True)
    for j in range(8):
        axes[0 if j < 3 else 1].plot(t, tau[:, j], color=JOINT_COLOURS[j], label=TORQUE_LABELS[j])
    axes[0].set_ylabel("parallel actuator\ntorque (N m)")
    axes[1].set_ylabel("arm joint\ntorque (N m)")
    axes[2].plot(t, power_parallel, color=_PART_COLOURS["parallel"],
                 label="parallel, $\\Sigma\\, Q_i\\,\\dot\\phi_i$")
    axes[2].plot(t, power_arm, color=_PART_COLOURS["arm"],
                 label="arm, $\\Sigma\\, \\tau_i\\,\\dot\\theta_i$")
    axes[2].plot(t, result["P_total"], color="k", lw=1.2, label="total, $P_{total}$")
    axes[2].axhline(0.0, color="0.6", lw=0.6)
    axes[2].set_ylabel("actuator power (W)")
    axes[3].plot(t, result["E_total"], color="k", lw=1.2, label="$E_{total}$ (net, signed)")
    axes[3].plot(t, result["E_consumed"], color="0.4", lw=1.2, label="$E_{consumed}$ (total)")
    axes[3].plot(t, consumed_parallel, color=_PART_COLOURS["parallel"], ls="--",
                 label="consumed, parallel")
    axes[3].plot(t, consumed_arm, color=_PART_COLOURS["arm"], ls="--", label="consumed, arm")
    axes[3].axhline(0.0, color="0.6", lw=0.6)
    axes[3].set_ylabel("cumulative energy (J)")
    axes[3].set_xlabel("time t (s)")
    for ax in axes:
        _legend(ax)
    axes[-1].set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    if title:
        fig.suptitle(title)
    return _png(fig, plt, dpi=110)


def render_plan(t, q, dq, platform, title: str = "") -> bytes:
    """Joint angles (deg), joint rates (deg/s) and the platform path (m) of a plan: t (n,),
    q, dq (n, 8) rad, rad/s, platform (n, 3) m."""
    plt = require_matplotlib()
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True, constrained_layout=True)
    for j in range(8):
        axes[0].plot(t, np.degrees(q[:, j]), color=JOINT_COLOURS[j], label=JOINT_LABELS[j])
        axes[1].plot(t, np.degrees(dq[:, j]), color=JOINT_COLOURS[j], label=JOINT_LABELS[j])
    for j, c in enumerate("xyz"):
        axes[2].plot(t, platform[:, j], color=("0.1", "0.45", "0.7")[j], label=f"platform {c}")
    axes[0].set_ylabel("joint angle (deg)")
    axes[1].set_ylabel("joint rate (deg/s)")
    axes[2].set_ylabel("platform (m)")
    axes[2].set_xlabel("t (s)")
    for ax in axes:
        _legend(ax)
    fig.suptitle(title)
    return _png(fig, plt)


def _slice(grid, axis: int, value: float):
    """The lattice plane of a voxel set nearest to ``value`` along ``axis``: (its coordinate,
    mask (2-D), singular (2-D or None), the two remaining axes' coordinates)."""
    coords = grid.axes()
    k = int(np.clip(np.rint((value - coords[axis][0]) / grid.h), 0, grid.mask.shape[axis] - 1))
    take = lambda a: None if a is None else np.take(a, k, axis=axis)  # noqa: E731
    rest = [coords[d] for d in range(3) if d != axis]
    return float(coords[axis][k]), take(grid.mask), take(grid.singular), rest


def _centroid(grid) -> np.ndarray:
    idx = np.argwhere(grid.mask)
    if not len(idx):
        return np.zeros(3)
    return grid.offset + grid.h * (grid.start + idx.mean(axis=0))


def render_workspace(robot_name: str, result, grids: dict, compare_name: str | None = None) -> bytes:
    """Workspace slices: for the platform, arm and hybrid sets (and ``compare_arm`` when in
    ``grids``) a vertical slice (x-z at y = 0) and a horizontal one (x-y through the set's
    centroid; for the platform the height with the most singular points), singular subsets in
    red. ``result``: the workspace result (its volumes are printed in the title)."""
    plt = require_matplotlib()
    from matplotlib.colors import ListedColormap
    rows = [("platform", "platform positions", "direct singular"),
            ("arm", "arm tool points (arm base frame)", "no well-conditioned solution"),
            ("hybrid", "hybrid tool points (ground frame)", "only via singular platform")]
    if "compare_arm" in grids:
        rows.append(("compare_arm", f"comparator '{compare_name}' tool points",
                     "no well-conditioned solution"))
    colours = ListedColormap(["white", "#9ecae1", "#de2d26"])
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 4.6 * len(rows)), constrained_layout=True)
    axes = np.atleast_2d(axes)
    for row, (key, title, marked) in enumerate(rows):
        grid = grids[key]
        centre = _centroid(grid)
        if key == "platform" and grid.singular is not None and grid.singular.any():
            counts = grid.singular.sum(axis=(0, 1))
            centre[2] = grid.axes()[2][int(np.argmax(counts))]
        for col, (axis, value, labels) in enumerate(((1, 0.0, ("x (m)", "z (m)")),
                                                      (2, centre[2], ("x (m)", "y (m)")))):
            at, mask, singular, (u, v) = _slice(grid, axis, value)
            image = mask.astype(int)
            if singular is not None:
                image[singular & mask] = 2
            ax = axes[row, col]
            ax.pcolormesh(u, v, image.T, cmap=colours, vmin=0, vmax=2, shading="nearest")
            ax.set_aspect("equal")
            ax.set_xlabel(labels[0])
            ax.set_ylabel(labels[1])
            plane = "y" if axis == 1 else "z"
            ax.set_title(f"{title}\n{plane} = {at:.3f} m; blue: reachable, red: {marked}", fontsize=9)
            ax.grid(True, lw=0.3, alpha=0.5)
    volumes = (f"platform {result['platform_m3']:.3f} m$^3$, arm {result['arm_m3']:.3f} m$^3$, "
               f"hybrid {result['hybrid_m3']:.3f} m$^3$; singular fraction "
               f"{result['singular_fraction']:.3f} (|measure| < {result['singular_threshold']:g})")
    fig.suptitle(f"hybrid8 workspace, robot '{robot_name}', lattice {result['resolution_m']:g} m\n"
                 f"{volumes}", fontsize=10)
    return _png(fig, plt)


def render_energy(data) -> bytes:
    """Energy per step, hybrid beside serial (bars), and the totals (``data``: the energy
    result or its JSON)."""
    plt = require_matplotlib()
    steps = data["steps"]
    names = [s["name"] for s in steps]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    ax.bar(x - 0.2, [s["hybrid_J"] for s in steps], 0.4, color=_PART_COLOURS["parallel"],
           label="hybrid (8-DOF)")
    ax.bar(x + 0.2, [s["serial_J"] for s in steps], 0.4, color=_PART_COLOURS["serial"],
           label="serial comparator")
    ax.set_xticks(x, names)
    ax.set_xlabel("step (points)")
    ax.set_ylabel("consumed actuating energy (J)")
    t = data["total"]
    ax.set_title(f"{data['scenario']}: total hybrid {t['hybrid_J']:.1f} J, serial "
                 f"{t['serial_J']:.1f} J, saving {data['saving']:.1f} % (paper: 45.8 %)")
    ax.legend()
    ax.grid(True, axis="y", lw=0.4)
    return _png(fig, plt)


def render_pareto(table, front: list, keys: list, axes: tuple) -> bytes:
    """The Pareto front of a sweep: every geometry with status ok as a point of the two
    objective columns ``axes`` (x, y) of ``table`` (a pyarrow Table of the results), the
    front's ``front`` (row indices, by x) joined and numbered, the base robot marked, and a
    table of the front's geometries (the varied ``keys`` and both objectives; at most 20 rows)."""
    plt = require_matplotlib()
    x, y = axes
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()], dtype=bool)
    a = np.array([np.nan if v is None else v for v in table.column(x).to_pylist()], dtype=float)
    b = np.array([np.nan if v is None else v for v in table.column(y).to_pylist()], dtype=float)
    base = np.array(table.column("base").to_pylist(), dtype=bool)
    shown = front[:20]
    fig, (ax, below) = plt.subplots(2, 1, figsize=(9, 6.5 + 0.25 * len(shown)), constrained_layout=True,
                                    gridspec_kw={"height_ratios": [3, 0.3 + 0.15 * (len(shown) + 1)]})
    ax.scatter(a[ok & ~base], b[ok & ~base], s=14, color="0.6", label=f"geometries ({int(ok.sum())} ok)")
    ax.plot(a[front], b[front], "-o", color=_PART_COLOURS["arm"], ms=5, lw=1.2, label="Pareto front")
    for number, i in enumerate(shown, 1):
        ax.annotate(str(number), (a[i], b[i]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    if (ok & base).any():
        ax.scatter(a[ok & base], b[ok & base], marker="*", s=160, color=_PART_COLOURS["parallel"],
                   zorder=3, label="base robot")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"hybrid8 sweep: {len(a)} geometries, {len(front)} on the front of {x} and {y}")
    _legend(ax)
    below.axis("off")
    if shown:
        cells = [[str(n)] + [f"{table.column(k)[i].as_py():.6g}" if table.column(k)[i].as_py()
                             is not None else "-" for k in list(keys) + [x, y]]
                 for n, i in enumerate(shown, 1)]
        grid = below.table(cellText=cells, colLabels=["#"] + list(keys) + [x, y], loc="upper center")
        grid.auto_set_font_size(False)
        grid.set_fontsize(8)
    return _png(fig, plt)

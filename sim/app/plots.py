"""Figures of a run (matplotlib, Agg): velocity, acceleration, angular displacement, IK
convergence and the 3-D paths, in the spirit of the paper's figures. Units as in metrics.json
(rad, rad/s, rad/s^2, m), written on every axis."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planners.geometry import Obstacle  # noqa: E402

COLOURS = {"shortest": "black", "avoiding": "tab:blue"}
# Figures summarise rather than draw every item past these (200 waypoints drew 200 IK panels,
# 88 s, and 1,000 bars): one bar group per step up to MAX_BAR_STEPS, one IK panel per waypoint
# up to MAX_IK_PANELS.
MAX_BAR_STEPS = 40
MAX_IK_PANELS = 8

_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_of_ten(y: float, _pos=None) -> str:
    """A log axis's decade label, ``10`` with its exponent in Unicode superscripts, as plain
    text: matplotlib's own labels are mathtext, whose parser was half of the IK figure's time
    (py-spy: 55 % of it in pyparsing), and look the same."""
    if not np.isfinite(y) or y <= 0:
        return ""
    e = float(np.log10(y))
    k = int(round(e))
    return "10" + str(k).translate(_SUPERSCRIPT) if abs(e - k) < 1e-9 else ""


def _decade_labels(*axes) -> None:
    """Plain-text decade labels (:func:`_power_of_ten`) on the y axes of log plots."""
    from matplotlib.ticker import FuncFormatter

    for ax in axes:
        ax.yaxis.set_major_formatter(FuncFormatter(_power_of_ten))


def _margins(fig, left: float, right: float, top: float, bottom: float, **space) -> None:
    """Fixed margins [inch] around the axes grid (``space``: hspace / wspace as fractions).
    The figures' layouts are known in advance, so this replaces tight_layout, which measured
    every tick label once more before saving: 60 % of a figure's time."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h,
                        **space)  # fmt: skip


THIN_POINTS = 4000  # the most points a curve is drawn with (a 220 s path has 220,000)


def _thin(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` (N,) drawn with at most :data:`THIN_POINTS` points: per bucket of samples
    its lowest and highest (in time order), so every peak and spike a full-resolution line
    shows is still drawn, at a pixel's width."""
    n = len(t)
    if n <= THIN_POINTS:
        return t, y
    per = int(np.ceil(n / (THIN_POINTS // 2)))
    m = n // per * per
    blocks = y[:m].reshape(-1, per)
    lo, hi = blocks.argmin(axis=1), blocks.argmax(axis=1)
    base = np.arange(len(blocks)) * per
    idx = np.sort(np.concatenate([base + np.minimum(lo, hi), base + np.maximum(lo, hi),
                                  np.arange(m, n)]))  # fmt: skip
    return t[idx], y[idx]


def _per_joint(
    out: Path, sims, plans, attr_plan: str, attr_sim: str, ylabel: str, title: str, limits
) -> None:
    """Planned (dashed) and tracked (solid) curves per joint for both paths, with the joint's
    limit as red lines. The y-axis is set by the planned curves and the limit (+25 %), not by
    contact spikes: tracked values beyond it are drawn at the edge as triangles, and the span
    where a path touched something (its first to last contact) is shaded in that path's
    colour."""
    n = sims["shortest"].qpos.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.7 * n + 1.5), sharex=True)
    axes = np.atleast_1d(axes)
    for j, ax in enumerate(axes):
        top = max(float(limits[j]), *(np.abs(getattr(plans[m].trajectory, attr_plan)[:, j]).max()
                                      for m in ("shortest", "avoiding")))  # fmt: skip
        top *= 1.25
        for name in ("shortest", "avoiding"):
            traj, sim = plans[name].trajectory, sims[name]
            z = 3 if name == "avoiding" else 2  # the avoiding path drawn over the shortest
            ax.plot(*_thin(traj.t, getattr(traj, attr_plan)[:, j]), "--", color=COLOURS[name],
                    lw=1.2, label=f"{name} planned", zorder=z)  # fmt: skip
            y = getattr(sim, attr_sim)[:, j]
            # After a path's first contact its tracked curve is knocked about (the shortest
            # path's, by the obstacles it hits): drawn faint, so the other stays readable.
            first = sim.contacts.time.min() if sim.contacts.time.size else np.inf
            before = sim.t < first
            ax.plot(*_thin(sim.t[before], np.clip(y[before], -top, top)), "-",
                    color=COLOURS[name], lw=0.8, alpha=0.6, label=f"{name} tracked", zorder=z)  # fmt: skip
            if (~before).any():
                ax.plot(*_thin(sim.t[~before], np.clip(y[~before], -top, top)), "-",
                        color=COLOURS[name], lw=0.3, alpha=0.07, zorder=1)  # fmt: skip
            over = (np.abs(y) > top) & before
            if over.any():
                ax.scatter(sim.t[over], np.sign(y[over]) * top * 0.97, marker="^", s=8,
                           color=COLOURS[name], label=f"{name} clipped" if j == 0 else None)  # fmt: skip
            touched = sim.contacts.time
            if touched.size:
                ax.axvspan(touched.min(), touched.max(), color=COLOURS[name], alpha=0.08,
                           label=f"{name} in contact (tracked drawn faint)" if j == 0 else None)  # fmt: skip
        for sign in (-1, 1):
            ax.axhline(sign * limits[j], color="red", lw=0.7, ls=":",
                       label="limit" if (j == 0 and sign == 1) else None)  # fmt: skip
        ax.set_ylim(-top, top)
        ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
        ax.grid(alpha=0.3)
    # The legend above the axes, outside the data.
    axes[0].legend(ncol=4, fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.02), frameon=False)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    _margins(fig, left=1.0, right=0.15, top=0.95, bottom=0.5, hspace=0.12)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def velocity_plot(out: Path, sims, plans, scenario_name: str, limits) -> None:
    """Joint velocities; ``limits`` (n,) [rad/s] the arm's maximum velocities."""
    _per_joint(out, sims, plans, "qd", "qvel", "[rad/s]", f"{scenario_name}: joint velocity",
               limits)  # fmt: skip


def acceleration_plot(out: Path, sims, plans, scenario_name: str, limits) -> None:
    """Joint accelerations; ``limits`` (n,) [rad/s^2] the arm's maximum accelerations."""
    _per_joint(out, sims, plans, "qdd", "qdd", "[rad/s²]",
               f"{scenario_name}: joint acceleration", limits)  # fmt: skip


def angular_displacement_plot(out: Path, plans, n_via: list[int], scenario_name: str) -> None:
    """Bars of theta_current - theta_previous per joint, for every step between path nodes
    (waypoints, and for the obstacle path its via points)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5))
    for ax, name in zip(axes, ("shortest", "avoiding"), strict=True):
        nodes = plans[name].trajectory.nodes
        disp = np.diff(nodes, axis=0)  # [rad], as metrics.json
        labels, k = [], 1
        vias = n_via if name == "avoiding" else [0] * len(n_via)
        for seg, v in enumerate(vias):
            names = [str(seg + 1)] + [f"v{seg + 1}.{i + 1}" for i in range(v)] + [str(seg + 2)]
            labels += [f"{a}→{b}" for a, b in zip(names[:-1], names[1:], strict=True)]
            k += 1
        n = disp.shape[1]
        width = 0.8 / n
        x = np.arange(len(disp))
        cmap = plt.get_cmap("viridis")
        for j in range(n):
            colour = cmap(j / max(n - 1, 1))
            if len(disp) <= MAX_BAR_STEPS:
                ax.bar(x + (j - (n - 1) / 2) * width, disp[:, j], width, color=colour,
                       label=f"joint {j + 1}")  # fmt: skip
            else:  # too many steps for bars to be read: one line per joint
                ax.plot(x, disp[:, j], ".-", ms=2, lw=0.6, color=colour, label=f"joint {j + 1}")
        every = max(1, int(np.ceil(len(disp) / MAX_BAR_STEPS)))
        ax.set_xticks(x[::every], labels[::every], fontsize=8 if every == 1 else 6,
                      rotation=0 if every == 1 else 90)  # fmt: skip
        ax.axhline(0, color="grey", lw=0.6)
        ax.set_ylabel("angular displacement [rad]")
        ax.set_title(f"{name} path", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=7, fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.12), frameon=False)
    fig.suptitle(f"{scenario_name}: angular displacement between path positions")
    fig.text(0.01, 0.01, "1, 2, ...: waypoints in visiting order (1-based, as in every message); "
             "v2.1: the first via point of segment 2 (waypoint 2 to 3)", fontsize=7)  # fmt: skip
    _margins(fig, left=0.8, right=0.15, top=0.85, bottom=0.55, hspace=0.45)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def ik_convergence_plot(out: Path, order, study, solved, scenario_name: str) -> None:
    """The paper's Table 1 per waypoint: |x|, |y| and |z| position error (target frame) of the
    global best per iteration of pure PSO (``study``), with its fitness; beside it, the solver
    the paths used (``solved``: a short PSO, then Levenberg-Marquardt) on the same axes."""
    k = len(study)
    if k > MAX_IK_PANELS:
        return _ik_convergence_summary(out, order, study, solved, scenario_name)
    fig, axes = plt.subplots(2, k, figsize=(3.0 * k + 1, 6), sharey="row", squeeze=False)
    for col, (i, pure, used) in enumerate(zip(order, study, solved, strict=True)):
        top, bottom = axes[0, col], axes[1, col]
        it = np.arange(len(pure.history["fitness"]))
        for a, colour in zip(range(3), ("tab:red", "tab:green", "tab:blue"), strict=True):
            top.semilogy(it, np.maximum(np.abs(pure.history["axis_error"][:, a]), 1e-12),
                         color=colour, lw=1.2, label=f"{'xyz'[a]} (pure PSO)")  # fmt: skip
        bottom.semilogy(it, np.maximum(pure.history["fitness"], 1e-12), color="black", lw=1.2,
                        label="fitness (pure PSO)")  # fmt: skip
        # The solver used: its PSO iterations, then every LM step, on the same axes.
        pso_used = used.history["axis_error"]
        lm = used.history["lm_error"]
        err = np.vstack([pso_used, lm[:, :3]]) if lm.size else pso_used
        steps = np.arange(len(err))
        top.semilogy(steps, np.maximum(np.linalg.norm(err, axis=1), 1e-12), color="grey",
                     ls="--", lw=1.0, label="|xyz| (PSO + LM, used)")  # fmt: skip
        top.axvline(len(pso_used) - 1, color="grey", lw=0.5, ls=":")
        top.set_title(f"position {i + 1}", fontsize=10)
        bottom.set_xlabel("iteration")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            ax.minorticks_off()
        _decade_labels(top, bottom)
    axes[0, 0].set_ylabel("position error [m]")
    axes[1, 0].set_ylabel("fitness (Eq. 5)")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(
        f"{scenario_name}: IK convergence per waypoint (pure PSO; dashed: the solver used)"
    )
    _margins(fig, left=0.85, right=0.15, top=0.6, bottom=0.5, hspace=0.25, wspace=0.08)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def _ik_convergence_summary(out: Path, order, study, solved, scenario_name: str) -> None:
    """:func:`ik_convergence_plot` for many waypoints: every waypoint's pure-PSO |xyz| error
    and fitness per iteration as a thin line, their median bold, and the solver used's final
    error per waypoint."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
    for ax, key, label in ((axes[0], "axis_error", "position error [m]"),
                           (axes[1], "fitness", "fitness (Eq. 5)")):  # fmt: skip
        runs = [np.asarray(p.history[key]) for p in study]
        runs = [np.linalg.norm(r, axis=1) if r.ndim == 2 else r for r in runs]
        length = max(len(r) for r in runs)
        grid = np.full((len(runs), length), np.nan)
        for i, r in enumerate(runs):  # a run that stopped early holds its last value
            grid[i, : len(r)] = r
            grid[i, len(r) :] = r[-1]
        grid = np.maximum(grid, 1e-12)
        ax.semilogy(np.arange(length), grid.T, color="grey", lw=0.4, alpha=0.4)
        ax.semilogy(np.arange(length), np.median(grid, axis=0), color="black", lw=1.8,
                    label=f"median of {len(runs)} waypoints (pure PSO)")  # fmt: skip
        ax.set(xlabel="iteration", ylabel=label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    final = [np.linalg.norm(u.history["lm_error"][-1, :3]) if u.history["lm_error"].size
             else np.linalg.norm(u.history["axis_error"][-1]) for u in solved]  # fmt: skip
    axes[2].semilogy(np.asarray(order) + 1, np.maximum(final, 1e-16), ".", color="tab:blue")
    axes[2].set(xlabel="waypoint", ylabel="final position error [m]",
                title="the solver used (PSO + LM)")  # fmt: skip
    axes[2].grid(alpha=0.3)
    _decade_labels(*axes)
    fig.suptitle(f"{scenario_name}: IK convergence of {len(study)} waypoints (thin: each one)")
    _margins(fig, left=0.8, right=0.2, top=0.6, bottom=0.6, wspace=0.3)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def _obstacle_faces(ob: Obstacle, around: int) -> list[np.ndarray]:
    """An obstacle's surface as polygons ((k, 3) each) in the world: a box its six faces, a
    sphere ``around`` x ``around / 2`` patches, a cylinder or capsule its side and ends (a
    capsule drawn as the cylinder that holds it)."""
    if ob.shape == "box":
        c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * ob.size
        faces = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4],
                          [1, 3, 7, 5]])  # fmt: skip
        return list((c @ ob.rotation.T + ob.position)[faces])
    u = np.linspace(0, 2 * np.pi, around + 1)
    if ob.shape == "sphere":
        v = np.linspace(0, np.pi, around // 2 + 1)
        U, V = np.meshgrid(u, v)
        r = ob.size[0]
        grid = np.stack([r * np.cos(U) * np.sin(V), r * np.sin(U) * np.sin(V), r * np.cos(V)], -1)
    else:
        r, hl = ob.size[0], ob.size[1] + (ob.size[0] if ob.shape == "capsule" else 0.0)
        U, Z = np.meshgrid(u, np.linspace(-hl, hl, 2))
        grid = np.stack([r * np.cos(U), r * np.sin(U), Z], -1)
    quads = np.stack([grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]], axis=2)
    polygons = list(quads.reshape(-1, 4, 3))
    if ob.shape != "sphere":  # the two ends
        polygons += [grid[0, :-1], grid[-1, :-1]]
    return [p @ ob.rotation.T + ob.position for p in polygons]


def _draw_obstacles(ax, obstacles, centre: np.ndarray, span: float) -> None:
    """Every obstacle that reaches into the view box (``centre`` (3,) +- ``span`` [m]; the
    sum of its sizes bounds its reach) as collections of polygons (few artists: 500 obstacles as
    500 surfaces took seconds), coarser when there are many."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    around = 24 if len(obstacles) <= 20 else 8
    inside = [ob for ob in obstacles
              if np.all(np.abs(ob.position - centre) <= span + np.sum(ob.size))]
    faces = [face for ob in inside for face in _obstacle_faces(ob, around)]
    # One collection per polygon size (quads; a cylinder's or capsule's end discs): given a
    # ragged list, matplotlib (3.11) leaves the unused vertices of the shorter polygons
    # uninitialised and autoscales on them, which ended runs with "Axis limits cannot be NaN
    # or Inf" where the memory held such bits (after a first run's compilation).
    for size in sorted({len(face) for face in faces}):
        group = [face for face in faces if len(face) == size]
        ax.add_collection3d(Poly3DCollection(group, facecolor="red", alpha=0.35, linewidth=0))


def paths_3d_plot(out: Path, plans, scenario, scenario_name: str) -> None:
    """Shortest path in black, obstacle path in blue, obstacles in red (the paper's Figs. 5-11),
    waypoints numbered, the arm's base and the floor, from the floor up; in two views: a
    three-quarter view and from above (where a detour around an obstacle shows best)."""
    fig = plt.figure(figsize=(12, 5.5))
    base = scenario.robot.base[:3, 3]
    pts = np.vstack([plans["shortest"].dense.ee, plans["avoiding"].dense.ee, base[None],
                     *[wp.position[None] for wp in scenario.waypoints]])  # fmt: skip
    centre, span = pts.mean(axis=0), max(np.ptp(pts, axis=0).max(), 0.1) * 0.6
    for k, (elev, azim, view) in enumerate(
        ((25, -60, "three-quarter view"), (89, -90, "from above"))
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        for name in ("shortest", "avoiding"):
            ee = plans[name].dense.ee
            ax.plot(ee[:, 0], ee[:, 1], ee[:, 2], color=COLOURS[name], lw=1.8, label=f"{name} path")
        _draw_obstacles(ax, scenario.obstacles, np.array([*centre[:2], span]), span)
        wps = np.array([wp.position for wp in scenario.waypoints])
        ax.scatter(wps[:, 0], wps[:, 1], wps[:, 2], color="green", s=25, label="waypoint")
        if len(wps) <= MAX_BAR_STEPS:  # numbered while the numbers can be read
            for i, p in enumerate(wps):
                ax.text(*(p + [0, 0, 0.02]), str(i + 1), fontsize=9)
        ax.scatter(*base, color="k", marker="^", s=60, label="arm's base")
        x0, x1, y0, y1 = centre[0] - span, centre[0] + span, centre[1] - span, centre[1] + span
        X, Y = np.meshgrid([x0, x1], [y0, y1])
        ax.plot_surface(X, Y, np.zeros_like(X), color="0.6", alpha=0.15, linewidth=0)  # the floor
        ax.set(xlim=(x0, x1), ylim=(y0, y1), zlim=(0.0, 2 * span), xlabel="x [m]", ylabel="y [m]",
               zlabel="z [m]")  # fmt: skip
        ax.view_init(elev=elev, azim=azim)
        if k == 1:  # from above: height is not read here
            ax.set_zticks([])
            ax.set_zlabel("")
        ax.set_title(view, fontsize=10)
    fig.axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, 1.0))
    fig.suptitle(f"{scenario_name}: end-effector paths (obstacles red, the floor grey)")
    _margins(fig, left=0.2, right=0.2, top=0.5, bottom=0.2, wspace=0.05)
    fig.savefig(out, dpi=90)
    plt.close(fig)

"""Figures of a run (matplotlib, Agg): velocity, acceleration, angular displacement, IK
convergence and the 3-D paths, in the spirit of the paper's figures (degrees only on axes)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planners.geometry import Obstacle  # noqa: E402

COLOURS = {"shortest": "black", "avoiding": "tab:blue"}


def _per_joint(
    out: Path, sims, plans, attr_plan: str, attr_sim: str, ylabel: str, title: str
) -> None:
    n = sims["shortest"].qpos.shape[1]
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.7 * n + 1), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        for name in ("shortest", "avoiding"):
            traj, sim = plans[name].trajectory, sims[name]
            ax.plot(
                traj.t,
                getattr(traj, attr_plan)[:, j],
                "--",
                color=COLOURS[name],
                lw=1.2,
                label=f"{name} planned",
            )
            ax.plot(
                sim.t,
                getattr(sim, attr_sim)[:, j],
                "-",
                color=COLOURS[name],
                lw=0.8,
                alpha=0.6,
                label=f"{name} tracked",
            )
        ax.set_ylabel(f"joint {j + 1}\n{ylabel}")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def velocity_plot(out: Path, sims, plans, scenario_name: str) -> None:
    _per_joint(out, sims, plans, "qd", "qvel", "[rad/s]", f"{scenario_name}: joint velocity")


def acceleration_plot(out: Path, sims, plans, scenario_name: str) -> None:
    _per_joint(out, sims, plans, "qdd", "qdd", "[rad/s²]", f"{scenario_name}: joint acceleration")


def angular_displacement_plot(out: Path, plans, n_via: list[int], scenario_name: str) -> None:
    """Bars of theta_current - theta_previous per joint, for every step between path nodes
    (waypoints, and for the obstacle path its via points)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5))
    for ax, name in zip(axes, ("shortest", "avoiding"), strict=True):
        nodes = plans[name].trajectory.q_waypoints
        disp = np.degrees(np.diff(nodes, axis=0))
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
            ax.bar(
                x + (j - (n - 1) / 2) * width,
                disp[:, j],
                width,
                color=cmap(j / max(n - 1, 1)),
                label=f"joint {j + 1}",
            )
        ax.set_xticks(x, labels, fontsize=8)
        ax.axhline(0, color="grey", lw=0.6)
        ax.set_ylabel("angular displacement [deg]")
        ax.set_title(f"{name} path", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=6, fontsize=7)
    fig.suptitle(f"{scenario_name}: angular displacement between path positions")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def ik_convergence_plot(out: Path, order, study, scenario_name: str) -> None:
    """Position error and fitness of the global best per PSO iteration (the paper's Table 1)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for i, res in zip(order, study, strict=True):
        it = np.arange(len(res.history["fitness"]))
        a.semilogy(it, np.maximum(res.history["position_error"], 1e-12), label=f"position {i + 1}")
        b.semilogy(it, np.maximum(res.history["fitness"], 1e-12), label=f"position {i + 1}")
    a.set(xlabel="iteration", ylabel="position error [m]", title="position error (pure PSO)")
    b.set(xlabel="iteration", ylabel="fitness (Eq. 5)", title="fitness (pure PSO)")
    for ax in (a, b):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"{scenario_name}: IK convergence per waypoint")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)


def _draw_obstacle(ax, ob: Obstacle) -> None:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    style = dict(color="red", alpha=0.35, linewidth=0)
    if ob.shape == "sphere":
        r = ob.size[0]
        pts = np.stack([r * np.cos(u) * np.sin(v), r * np.sin(u) * np.sin(v), r * np.cos(v)], -1)
    elif ob.shape == "box":
        h = ob.size
        # a box as its six faces: polygons through its 8 corners, turned and placed
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
        world = c @ ob.rotation.T + ob.position
        ax.add_collection3d(
            Poly3DCollection([world[f] for f in faces], facecolor="red", alpha=0.35)
        )
        return
    else:
        r, hl = ob.size
        z = np.linspace(-hl, hl, 12)
        uu, zz = np.meshgrid(np.linspace(0, 2 * np.pi, 24), z)
        pts = np.stack([r * np.cos(uu), r * np.sin(uu), zz], -1)
    world = pts @ ob.rotation.T + ob.position
    ax.plot_surface(world[..., 0], world[..., 1], world[..., 2], **style)


def paths_3d_plot(out: Path, plans, scenario, scenario_name: str) -> None:
    """Shortest path in black, obstacle path in blue, obstacles in red (the paper's Figs. 5-11)."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for name in ("shortest", "avoiding"):
        ee = plans[name].dense.ee
        ax.plot(ee[:, 0], ee[:, 1], ee[:, 2], color=COLOURS[name], lw=1.8, label=f"{name} path")
    for ob in scenario.obstacles:
        _draw_obstacle(ax, ob)
    for i, wp in enumerate(scenario.waypoints):
        ax.scatter(*wp.position, color="green", s=25)
        ax.text(*(wp.position + [0, 0, 0.02]), str(i + 1), fontsize=9)
    pts = np.vstack([plans["shortest"].dense.ee, plans["avoiding"].dense.ee])
    centre, span = pts.mean(axis=0), max(np.ptp(pts, axis=0).max(), 0.1) * 0.6
    ax.set(
        xlim=(centre[0] - span, centre[0] + span),
        ylim=(centre[1] - span, centre[1] + span),
        zlim=(centre[2] - span, centre[2] + span),
        xlabel="x [m]",
        ylabel="y [m]",
        zlabel="z [m]",
    )
    ax.legend(fontsize=8)
    ax.set_title(f"{scenario_name}: end-effector paths")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)

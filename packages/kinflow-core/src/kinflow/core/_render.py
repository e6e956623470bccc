"""Pictures of grippers with matplotlib (software rendering; no display or OpenGL needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._geometry import gripper_meshes

VIEWS = ((25, -60), (5, 0), (85, -90))


def _axes_equal(ax, pts: np.ndarray) -> None:
    lo, hi = pts.min(0), pts.max(0)
    c, r = (lo + hi) / 2, max((hi - lo).max() / 2, 1e-3)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def draw_gripper(ax, spec, q, T_world_base=None, color=(0.55, 0.62, 0.75), alpha=0.55, contacts=True, frames=True):
    """Draw a gripper's collision primitives (and contact normals, DoF frames) on a 3D axis.

    Returns:
        (P, 3) points drawn, for setting the view.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from . import kinematics

    kin = kinematics(spec)
    T_links = np.asarray(kin.forward(np.asarray(q, dtype=np.float32)), dtype=float)
    T0 = np.eye(4) if T_world_base is None else np.asarray(T_world_base, dtype=float)
    pts = [T0[:3, 3][None]]
    for _, v, f in gripper_meshes(spec, T_links, kin.link_names, T0):
        ax.add_collection3d(Poly3DCollection(v[f], facecolor=color, edgecolor=(0.2, 0.2, 0.25, 0.25), linewidths=0.2, alpha=alpha))
        pts.append(v)
    allp = np.concatenate(pts)
    scale = max(float(np.ptp(allp, axis=0).max()), 0.02)
    if contacts and spec.contacts:
        idx = np.array([kin.link_index(c.link) for c in spec.contacts])
        P = np.array([c.point for c in spec.contacts])
        N = np.array([c.normal for c in spec.contacts])
        Tl = T0 @ T_links[idx]
        pw = np.einsum("nij,nj->ni", Tl[:, :3, :3], P) + Tl[:, :3, 3]
        nw = np.einsum("nij,nj->ni", Tl[:, :3, :3], N)
        ax.scatter(*pw.T, color="crimson", s=8, depthshade=False)
        ax.quiver(*pw.T, *(nw * 0.12 * scale).T, color="crimson", linewidth=0.8)
    if frames:
        Fs = [T0] + ([T0 @ T for T in np.asarray(kin.dof_frames(np.asarray(q, dtype=np.float32)))] if spec.n_dofs else [])
        for k, F in enumerate(Fs):
            L = (0.15 if k == 0 else 0.06) * scale
            for axis, col in zip(range(3), ("r", "g", "b")):
                e = F[:3, 3] + L * F[:3, axis]
                ax.plot(*np.stack([F[:3, 3], e]).T, color=col, linewidth=1.2 if k == 0 else 0.6)
    return allp


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Write a matplotlib figure as PNG atomically (temp + rename) and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)
    return path


def config_for(spec, config: str, seed: int = 0) -> np.ndarray:
    """DoF vector for ``open`` / ``closed`` / ``random`` / ``zero``."""
    if config == "open":
        return spec.q_open
    if config == "closed":
        return spec.q_closed
    if config == "random":
        return np.random.default_rng(seed).uniform(spec.lower, spec.upper)
    if config == "zero":
        return np.clip(np.zeros(spec.n_dofs), spec.lower, spec.upper)
    raise ValueError(f"unknown configuration '{config}' (expected open, closed, random or zero)")


def render_gripper(spec, q, path: str | Path, title: str | None = None, dpi: int = 120) -> Path:
    """Write a PNG of the gripper at DoF vector ``q`` from three viewpoints."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 4.4))
    for i, (elev, azim) in enumerate(VIEWS):
        ax = fig.add_subplot(1, len(VIEWS), i + 1, projection="3d")
        pts = draw_gripper(ax, spec, q)
        _axes_equal(ax, pts)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.tick_params(labelsize=6)
    fig.suptitle(title or f"{spec.name} ({spec.n_dofs} DoF)")
    fig.tight_layout()
    return save_figure(fig, path, dpi)

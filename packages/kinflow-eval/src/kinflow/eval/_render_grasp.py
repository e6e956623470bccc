"""PNG pictures of grasps: the scene's objects (as compiled by MuJoCo, so meshes and primitives look
as they simulate) and the gripper at each grasp pose (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from kinflow.core._geometry import primitive_mesh

from ._world import as_scene


def _cylinder(r: float, h: float, n: int = 24):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.c_[r * np.cos(a), r * np.sin(a)]
    v = np.concatenate([np.c_[ring, np.full(n, -h)], np.c_[ring, np.full(n, h)], [[0, 0, -h], [0, 0, h]]])
    f = []
    for i in range(n):
        j = (i + 1) % n
        f += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return v, np.asarray(f)


def object_meshes(model: mujoco.MjModel, data: mujoco.MjData, geoms) -> list[tuple[np.ndarray, np.ndarray]]:
    """World-frame triangles of compiled geoms (box, sphere, capsule, cylinder, mesh)."""
    G = mujoco.mjtGeom
    out = []
    for g in geoms:
        T = np.eye(4)
        T[:3, :3] = data.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = data.geom_xpos[g]
        t, size = model.geom_type[g], model.geom_size[g]
        if t == G.mjGEOM_BOX:
            v, f = primitive_mesh("box", size)
        elif t == G.mjGEOM_SPHERE:
            v, f = primitive_mesh("sphere", size[:1])
        elif t == G.mjGEOM_CAPSULE:
            v, f = primitive_mesh("capsule", size[:2])
        elif t == G.mjGEOM_CYLINDER:
            v, f = _cylinder(size[0], size[1])
        elif t == G.mjGEOM_MESH:
            m = model.geom_dataid[g]
            va, vn = model.mesh_vertadr[m], model.mesh_vertnum[m]
            fa, fn = model.mesh_faceadr[m], model.mesh_facenum[m]
            v, f = model.mesh_vert[va : va + vn].astype(float), model.mesh_face[fa : fa + fn]
        else:
            continue
        out.append((v @ T[:3, :3].T + T[:3, 3], f))
    return out


def render_grasps(scene, spec, grasps, indices, path: str | Path, *, labels=None, dofs=None, base_dir=None,
                  title: str | None = None, cols: int = 4, dpi: int = 110) -> Path:
    """One PNG with a panel per grasp: objects (target orange, others grey) and the gripper.

    Args:
        indices: grasps to draw (at most ~8 keeps the picture readable).
        labels: optional per-panel captions (e.g. the outcome reason).
        dofs: optional (N, D) DoF vectors to draw instead of the grasps' (e.g. after closing).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from kinflow.core._render import _axes_equal, draw_gripper, save_figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ._scene_mjcf import scene_model
    from ._world import target_ids

    scene = as_scene(scene)
    model, h = scene_model(scene.model_copy(update={"table": None}), None, base_dir=base_dir)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    targets = target_ids(scene, grasps)
    meshes = {oid: object_meshes(model, data, h.geom_ids[k]) for k, oid in enumerate(h.object_ids)}
    indices = list(indices)
    n = max(len(indices), 1)
    cols = min(cols, n)
    rows = -(-n // cols)
    fig = plt.figure(figsize=(3.6 * cols, 3.6 * rows + 0.4))
    for p, i in enumerate(indices):
        ax = fig.add_subplot(rows, cols, p + 1, projection="3d")
        q = grasps.dofs[i] if dofs is None or not np.all(np.isfinite(dofs[i])) else dofs[i]
        pts = [draw_gripper(ax, spec, q, grasps.poses[i], contacts=False, frames=False)]
        for oid, ms in meshes.items():
            is_t = oid == targets[i]
            for v, f in ms:
                ax.add_collection3d(Poly3DCollection(v[f], facecolor=(0.9, 0.55, 0.25) if is_t else (0.7, 0.7, 0.7),
                                                     edgecolor=(0.3, 0.2, 0.1, 0.15), linewidths=0.1, alpha=0.7 if is_t else 0.3))
                if is_t:
                    pts.append(v)
        _axes_equal(ax, np.concatenate(pts))
        ax.view_init(elev=25, azim=-60)
        ax.set_axis_off()
        ax.set_title(f"#{i}" + (f": {labels[p]}" if labels is not None else ""), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi)

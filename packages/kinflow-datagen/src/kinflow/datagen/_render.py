"""Pictures of a scene and of its point cloud, drawn by matplotlib (software rendering, no GPU)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from kinflow.core import SceneSpec, atomic_write_bytes

from ._geometry import collision_meshes
from ._pointcloud import PointCloud
from ._raycast import TABLE_INDEX

_LIGHT = np.array([0.3, -0.4, 0.87])


def _colors(n: int) -> np.ndarray:
    import matplotlib

    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return np.array([cmap(i % cmap.N)[:3] for i in range(n)])


def _axes_equal(ax, half: float, z0: float) -> None:
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_zlim(z0, z0 + 2 * half * 0.6)
    ax.set_box_aspect((1, 1, 0.6))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def render_scene(scene: SceneSpec, cloud: PointCloud | None, path: str | Path, *, base_dir: str | Path | None = None,
                 half_extent: float = 0.25, max_points: int = 15_000, dpi: int = 110) -> Path:
    """Write a PNG: the scene's collision geometry (left) and its point cloud coloured by object (right).

    Args:
        cloud: the scene's point cloud; None draws the scene alone.
        half_extent: half the width of the shown table area (m).
    """
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    colors = _colors(max(len(scene.objects), 1))
    top = scene.table.height if scene.table is not None else 0.0
    fig = plt.figure(figsize=(12 if cloud is not None else 6.5, 6))
    ax = fig.add_subplot(1, 2 if cloud is not None else 1, 1, projection="3d")
    tris, shades = [], []
    for k, placed in enumerate(scene.objects):
        T = placed.pose.matrix()
        for m in collision_meshes(placed.object, base_dir):
            v = m.vertices @ T[:3, :3].T + T[:3, 3]
            t = v[m.faces]
            n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            tris.append(t)
            shades.append(colors[k] * (0.35 + 0.65 * np.abs(n @ _LIGHT))[:, None])
    h = half_extent
    g = np.linspace(-h, h, 13)  # table in tiles, so the painter's sort interleaves it with the objects
    tiles = np.array([[[a, b, top], [c, b, top], [c, d, top], [a, d, top]]
                      for a, c in zip(g[:-1], g[1:]) for b, d in zip(g[:-1], g[1:])])
    # quads as two triangles each, to share one collection (one depth sort) with the objects
    tris.append(np.concatenate([tiles[:, [0, 1, 2]], tiles[:, [0, 2, 3]]]))
    shades.append(np.full((2 * len(tiles), 3), 0.86))
    ax.add_collection3d(Poly3DCollection(np.concatenate(tris), facecolors=np.clip(np.concatenate(shades), 0, 1),
                                         edgecolors="none"))
    _axes_equal(ax, h, top)
    ax.view_init(elev=35, azim=-60)
    removed = f", {len(scene.removed)} removed" if scene.removed else ""
    ax.set_title(f"scene {scene.id}: {len(scene.objects)} objects{removed}")
    if cloud is not None:
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        sel = np.arange(len(cloud))
        if len(sel) > max_points:
            sel = np.random.default_rng(0).choice(len(cloud), max_points, replace=False)
        c = cloud.select(sel)
        table = c.object_index == TABLE_INDEX
        col = _colors(max(len(cloud.object_ids), 1))[np.maximum(c.object_index, 0)]
        ax2.scatter(*c.points[table].T, c=[(0.75, 0.75, 0.75)], s=0.3, depthshade=False, linewidths=0)
        ax2.scatter(*c.points[~table].T, c=col[~table], s=1.5, depthshade=False, linewidths=0)
        _axes_equal(ax2, h, top)
        ax2.view_init(elev=35, azim=-60)
        ax2.set_title(f"point cloud: {int(cloud.valid.sum())} points, {len(cloud.T_world_cameras)} views")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())

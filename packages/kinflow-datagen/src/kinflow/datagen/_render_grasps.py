"""A picture of a scene's point cloud with grasps drawn as the gripper (matplotlib, no GPU)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def render_dataset_grasps(ds, scene_id: str, gripper: str, out: str | Path, *, n: int = 12, seed: int = 0,
                          dpi: int = 120) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from kinflow.core import registry
    from kinflow.core._render import _axes_equal, draw_gripper, save_figure

    from kinflow.core._dataset import DatasetError

    spec = registry.get(gripper)
    cloud = ds.cloud(scene_id)
    gs = ds.grasps(scene_id, gripper)
    if gs is None:
        raise DatasetError(f"{ds.root}: scene '{scene_id}' has no grasps for '{gripper}'")
    rng = np.random.default_rng(seed)
    held = np.flatnonzero(gs.labels == 1) if gs.labels is not None else np.arange(len(gs))
    pick = rng.choice(held, size=min(n, len(held)), replace=False) if len(held) else []
    fig = plt.figure(figsize=(12, 6))
    for i, (elev, azim) in enumerate(((35, -60), (70, 30))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        pts = cloud.points[rng.choice(len(cloud), size=min(len(cloud), 6000), replace=False)]
        ax.scatter(*pts.T, s=0.3, c=pts[:, 2], cmap="viridis", alpha=0.6, depthshade=False)
        colors = plt.cm.tab10(np.arange(max(len(pick), 1)) % 10)
        drawn = [pts]
        for k, j in enumerate(pick):
            drawn.append(draw_gripper(ax, spec, gs.dofs[j], gs.poses[j], color=colors[k][:3], alpha=0.35, frames=False))
        _axes_equal(ax, np.concatenate(drawn))
        ax.view_init(elev=elev, azim=azim)
        ax.tick_params(labelsize=6)
    fig.suptitle(f"{scene_id} — {gripper}: {len(pick)} of {len(held)} held grasps")
    fig.tight_layout()
    return save_figure(fig, out, dpi)

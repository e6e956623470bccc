"""Host-side batch preparation: augmentation and the classifier-free-guidance relabel, deterministic per step."""

from __future__ import annotations

import numpy as np


def rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def prepare(batch: dict, *, seed: int, step: int, rotate_z: bool, shuffle_points: bool, uncond_units: int,
            dummy: str | None) -> dict:
    """A reader batch → arrays the loss takes: {points, grippers: {name: (scene, poses, dofs)}}.

    Each scene (and its grasps) is rotated about the world z axis through the scene's centroid,
    its points shuffled (so every farthest-point pyramid starts elsewhere), and ``uncond_units``
    units are also given to the 0-DoF ``dummy`` gripper (pose only) for classifier-free guidance.
    """
    rng = np.random.default_rng([seed, step, 7])
    pts = np.array(batch["points"], dtype=np.float32, copy=True)
    S = pts.shape[0]
    Ts = np.tile(np.eye(4), (S, 1, 1))
    if rotate_z:
        for s in range(S):
            c = pts[s].mean(0)
            R = rot_z(rng.uniform(0, 2 * np.pi))
            Ts[s, :3, :3] = R
            Ts[s, :3, 3] = c - R @ c
            pts[s] = (pts[s] - c) @ R.T.astype(np.float32) + c
    if shuffle_points:
        for s in range(S):
            pts[s] = pts[s][rng.permutation(pts.shape[1])]
    groups = {}
    all_units = []
    for name, g in sorted(batch["grippers"].items()):
        scene = np.asarray(g["scene"], np.int32)
        poses = np.einsum("nij,ngjk->ngik", Ts[scene], g["poses"]).astype(np.float32)
        groups[name] = (scene, poses, np.asarray(g["dofs"], np.float32))
        all_units += [(name, k) for k in range(len(scene))]
    if dummy and uncond_units:
        pick = rng.choice(len(all_units), size=uncond_units, replace=len(all_units) < uncond_units)
        scene = np.array([groups[all_units[i][0]][0][all_units[i][1]] for i in pick], np.int32)
        poses = np.stack([groups[all_units[i][0]][1][all_units[i][1]] for i in pick])
        groups[dummy] = (scene, poses, np.zeros(poses.shape[:2] + (0,), np.float32))
    return {"points": pts, "grippers": groups}

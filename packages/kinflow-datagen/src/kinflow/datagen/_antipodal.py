"""Antipodal grasp sampling for parallel jaws: surface point, inward ray, friction cones, rolls."""

from __future__ import annotations

import numpy as np
import trimesh
from pydantic import BaseModel, ConfigDict, Field

from kinflow.core import GripperSpec

from ._gripper_frame import jaw_table


class AntipodalConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    n_points: int = Field(2000, gt=0, description="surface points tried")
    rolls: int = Field(10, gt=0, description="random rolls about the grasp axis per antipodal pair")
    friction: float = Field(0.5, gt=0, description="friction coefficient of the cone test")
    width_margin: float = Field(0.01, ge=0, description="jaw opening beyond the object width (m)")
    min_width: float = Field(0.002, ge=0)
    clearance: float | None = Field(
        0.0, description="keep only grasps whose collision primitives stay this far (m) off the object's surface "
        "samples at their pre-grasp, before the per-object budget is drawn (kinflow; the reference keeps every "
        "grasp and lets the judge reject those that penetrate); None: keep all")


def surface_samples(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points uniformly on the surface and their outward face normals."""
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    return np.asarray(pts), np.asarray(mesh.face_normals[face])


def antipodal_pairs(mesh: trimesh.Trimesh, cfg: AntipodalConfig, rng: np.random.Generator):
    """Surface points whose inward ray exits inside both friction cones.

    Returns:
        p0 (M, 3), p1 (M, 3) contact points; widths (M,).
    """
    p, n = surface_samples(mesh, cfg.n_points, rng)
    origins = p - 1e-5 * n
    loc, ray, tri = mesh.ray.intersects_location(origins, -n, multiple_hits=True)
    if len(ray) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    d = np.einsum("ij,ij->i", loc - origins[ray], -n[ray])
    ok = d > cfg.min_width
    loc, ray, tri, d = loc[ok], ray[ok], tri[ok], d[ok]
    # first exit along each ray
    order = np.lexsort((d, ray))
    loc, ray, tri, d = loc[order], ray[order], tri[order], d[order]
    first = np.ones(len(ray), bool)
    first[1:] = ray[1:] != ray[:-1]
    loc, ray, tri, d = loc[first], ray[first], tri[first], d[first]
    axis = (loc - p[ray]) / np.linalg.norm(loc - p[ray], axis=1, keepdims=True)
    cos_cone = 1.0 / np.sqrt(1.0 + cfg.friction**2)
    n1 = mesh.face_normals[tri]
    keep = (np.einsum("ij,ij->i", -n[ray], axis) >= cos_cone) & (np.einsum("ij,ij->i", n1, axis) >= cos_cone)
    p0, p1 = p[ray][keep], loc[keep]
    return p0, p1, np.linalg.norm(p1 - p0, axis=1)


def _frames(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations with columns (x, z × x, z) after orthonormalising z against x."""
    z = z - x * np.sum(z * x, axis=-1, keepdims=True)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def sample_antipodal(spec: GripperSpec, mesh: trimesh.Trimesh, cfg: AntipodalConfig = AntipodalConfig(), *,
                     seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Parallel-jaw grasps on ``mesh`` (object frame).

    Returns:
        T_obj_base (N, 4, 4) and DoF vectors (N, 1): the jaw centred on each antipodal pair,
        opened to the pair's width plus the margin, rolled about the pair's axis.
    """
    rng = np.random.default_rng(seed)
    jaw = jaw_table(spec)
    p0, p1, w = antipodal_pairs(mesh, cfg, rng)
    target = w + cfg.width_margin
    ok = (target <= jaw.width.max()) & (w >= jaw.width.min() - 1e-9)
    p0, p1, target = p0[ok], p1[ok], target[ok]
    if len(p0) == 0:
        return np.zeros((0, 4, 4)), np.zeros((0, 1))
    q = jaw.q_for_width(target)
    idx = np.clip(np.searchsorted(jaw.q, q), 0, len(jaw.q) - 1)
    axis_w = (p1 - p0) / np.linalg.norm(p1 - p0, axis=1, keepdims=True)
    centre_w = (p0 + p1) / 2
    helper = np.where(np.abs(axis_w[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(axis_w, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(axis_w, e1)
    # gripper frame: (closing axis, approach) in base coordinates at each pair's q
    G = _frames(jaw.axis[idx], np.broadcast_to(jaw.approach, jaw.axis[idx].shape))
    th = rng.uniform(0, 2 * np.pi, (len(p0), cfg.rolls))  # the rolls of pair i are row i
    approach_w = np.cos(th)[..., None] * e1[:, None] + np.sin(th)[..., None] * e2[:, None]  # (P, rolls, 3)
    W = _frames(np.broadcast_to(axis_w[:, None], approach_w.shape), approach_w)
    R = W @ np.swapaxes(G, -1, -2)[:, None]
    T = np.broadcast_to(np.eye(4), (*R.shape[:2], 4, 4)).copy()
    T[..., :3, :3] = R
    T[..., :3, 3] = centre_w[:, None] - np.einsum("prij,pj->pri", R, jaw.centre[idx])
    return T.reshape(-1, 4, 4), np.repeat(q, cfg.rolls)[:, None]

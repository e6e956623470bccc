"""Differentiable signed distances between a gripper's collision primitives and points (JAX).

Used for collision-aware guidance during sampling and for penetration terms in grasp samplers.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._kinematics import GripperKinematics

KIND_BOX, KIND_SPHERE, KIND_CAPSULE = 0, 1, 2
_KINDS = {"box": KIND_BOX, "sphere": KIND_SPHERE, "capsule": KIND_CAPSULE}


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True, eq=False)
class CollisionModel:
    """A gripper's primitives as arrays: link index, pose in the link, kind and size per primitive."""

    kin: GripperKinematics
    link: np.ndarray  # (P,) link index
    T_link_geom: np.ndarray  # (P, 4, 4)
    kind: np.ndarray  # (P,) 0 box, 1 sphere, 2 capsule
    size: np.ndarray  # (P, 3): box half extents / (r, 0, 0) / (r, half length, 0)

    @property
    def n(self) -> int:
        return int(self.link.shape[0])

    def geom_frames(self, q: Float[Array, "dof"]) -> tuple[Float[Array, "P 3 3"], Float[Array, "P 3"]]:
        """Primitive frames in the gripper base frame at DoF vector ``q``."""
        R_l, t_l = self.kin.link_transforms(q)
        dt = R_l.dtype
        R = R_l[self.link] @ self.T_link_geom[:, :3, :3].astype(dt)
        t = jnp.einsum("pij,pj->pi", R_l[self.link], self.T_link_geom[:, :3, 3].astype(dt)) + t_l[self.link]
        return R, t

    def scene_frames(self, T_scene_base: Float[Array, "4 4"], q: Float[Array, "dof"]
                     ) -> tuple[Float[Array, "P 3 3"], Float[Array, "P 3"]]:
        """Primitive frames in the scene frame (the gripper base at ``T_scene_base``)."""
        R, t = self.geom_frames(q)
        return T_scene_base[:3, :3] @ R, jnp.einsum("ij,pj->pi", T_scene_base[:3, :3], t) + T_scene_base[:3, 3]

    def signed_distance(self, T_scene_base: Float[Array, "4 4"], q: Float[Array, "dof"],
                        points: Float[Array, "N 3"]) -> Float[Array, "N P"]:
        """Signed distance (m) of each scene point to each primitive (negative inside)."""
        Rs, ts = self.scene_frames(T_scene_base, q)  # (P, 3, 3), (P, 3)
        size = jnp.asarray(self.size.astype(Rs.dtype))
        kinds = np.asarray(self.kind)

        def of_kind(k, idx=None):  # points in the frames of the primitives ``idx`` (all: None), one kind
            R_, t_, s_ = (Rs, ts, size) if idx is None else (Rs[idx], ts[idx], size[idx])
            return _distance(k, points_in_frames(points, R_, t_), s_)

        if len(kinds) == 0:
            return jnp.zeros((points.shape[0], 0), Rs.dtype)
        if np.all(kinds == kinds[0]):
            return of_kind(int(kinds[0]))
        # each kind's formula only on its own primitives (the kinds are static), then back in order
        parts, order = [], []
        for k in (KIND_BOX, KIND_SPHERE, KIND_CAPSULE):
            idx = np.flatnonzero(kinds == k).astype(np.int32)
            if len(idx):
                parts.append(of_kind(k, idx))
                order.append(idx)
        inverse = np.argsort(np.concatenate(order)).astype(np.int32)
        return jnp.concatenate(parts, axis=1)[:, inverse]

    def lowest_points(self, T_scene_base: Float[Array, "4 4"], q: Float[Array, "dof"]) -> Float[Array, "P"]:
        """Lowest scene-frame z reached by each primitive (box Σ|R_zi|e_i below its centre, capsule
        |R_zz| h + r, sphere r): the primitives' clearance over a horizontal plane, in closed form."""
        R, t = self.geom_frames(q)
        Rz = T_scene_base[2, :3] @ R  # (P, 3): the scene z row of each primitive's rotation
        z = t @ T_scene_base[2, :3] + T_scene_base[2, 3]
        size = jnp.asarray(self.size.astype(Rz.dtype))
        kind = jnp.asarray(self.kind)
        box = jnp.sum(jnp.abs(Rz) * size, axis=-1)
        cap = jnp.abs(Rz[:, 2]) * size[:, 1] + size[:, 0]
        return z - jnp.where(kind == KIND_BOX, box, jnp.where(kind == KIND_CAPSULE, cap, size[:, 0]))

    def penetration_cost(self, T_scene_base, q, points, margin: float = 0.0, mask=None) -> Float[Array, ""]:
        """Sum over points of the squared depth inside the deepest primitive (plus ``margin``)."""
        if self.n == 0:
            return jnp.zeros((), points.dtype)
        sd = self.signed_distance(T_scene_base, q, points)
        depth = jax.nn.relu(margin - jnp.min(sd, axis=-1))
        if mask is not None:
            depth = depth * mask
        return jnp.sum(depth**2)


def points_in_frames(points, R, t):
    """(N, P, 3) the points (N, 3) in each of P frames (rotation R (P, 3, 3), origin t (P, 3)):
    (p − t) R computed as p R − t R, one (N, 3) × (3, 3P) product instead of an (N, P, 3)
    difference first."""
    return jnp.einsum("nj,pji->npi", points, R) - jnp.einsum("pj,pji->pi", t, R)[None]


def _safe_norm(x):
    return jnp.sqrt(jnp.sum(x * x, axis=-1) + 1e-12)


def _distance(kind: int, local, size):
    """Signed distance of points ``local`` (N, P, 3), in each primitive's frame, to P primitives of one kind."""
    if kind == KIND_BOX:
        d = jnp.abs(local) - size[None]
        outside = jnp.linalg.norm(jnp.maximum(d, 0.0) + 1e-12, axis=-1)
        return outside + jnp.minimum(jnp.max(d, axis=-1), 0.0)
    if kind == KIND_SPHERE:
        return _safe_norm(local) - size[None, :, 0]
    # capsule along z
    zc = jnp.clip(local[..., 2], -size[None, :, 1], size[None, :, 1])
    return _safe_norm(local - jnp.stack([jnp.zeros_like(zc), jnp.zeros_like(zc), zc], -1)) - size[None, :, 0]


def collision_model(spec) -> CollisionModel:
    """Arrays of a spec's collision primitives (built once per spec)."""
    return spec.cached("collision_model", lambda: _build(spec))


def _build(spec) -> CollisionModel:
    from . import kinematics

    kin = kinematics(spec)
    prims = spec.primitives
    size = np.zeros((len(prims), 3))
    for i, p in enumerate(prims):
        size[i, : len(p.size)] = p.size
    return CollisionModel(
        kin=kin,
        # Index arrays kept on long-lived objects are int32: JAX caches the conversion of a NumPy
        # array per object, so an int64 one used both with and without jax_enable_x64 would
        # come back with the other mode's dtype.
        link=np.array([kin.link_index(p.link) for p in prims], dtype=np.int32),
        T_link_geom=np.stack([p.T_link_geom for p in prims]) if prims else np.zeros((0, 4, 4)),
        kind=np.array([_KINDS[p.kind] for p in prims], dtype=np.int32),
        size=size,
    )

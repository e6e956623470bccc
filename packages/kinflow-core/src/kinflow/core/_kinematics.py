"""Forward kinematics in JAX, built once from a parsed URDF.

Moving joints are evaluated depth level by depth level, so a hand of 22 joints is 5 or 6 batched
steps rather than 22 small ones; fixed joints are folded into constants at build time.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._so3 import axis_angle_to_matrix

if TYPE_CHECKING:
    from ._gripper_spec import GripperSpec


@dataclasses.dataclass(frozen=True)
class _Level:
    anchor: tuple[int, ...]  # index into the frame stack of each joint's anchor frame
    C_R: np.ndarray  # (n, 3, 3) anchor → joint rotation
    C_t: np.ndarray  # (n, 3)
    axis: np.ndarray  # (n, 3)
    revolute: np.ndarray  # (n,) 1.0 for revolute/continuous, 0.0 for prismatic
    joint: tuple[int, ...]  # moving-joint index (topological order) of each entry


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True, eq=False)
class GripperKinematics:
    """Forward kinematics of one gripper (immutable, hashable by identity, jit-friendly).

    Frames: ``T_base_link`` of every link below the spec's base link; the base is the identity.
    Inputs ``q`` are DoF vectors (the spec's ``dofs`` order); coupled (mimic) joints follow.
    """

    name: str
    link_names: tuple[str, ...]
    joint_names: tuple[str, ...]  # moving joints, topological order
    dof_names: tuple[str, ...]
    _levels: tuple[_Level, ...]
    _link_anchor: tuple[int, ...]  # frame index per link
    _link_R: np.ndarray  # (L, 3, 3) anchor → link
    _link_t: np.ndarray  # (L, 3)
    _leader: np.ndarray  # (J,) int32 DoF index driving each moving joint
    _mult: np.ndarray  # (J,)
    _offset: np.ndarray  # (J,)
    _dof_link: tuple[int, ...]  # link index of each DoF joint's child

    @property
    def _frame_level(self) -> dict[int, tuple[int, int]]:
        """Frame id → (level of the frame stack, index within it); level 0 is the base."""
        out, f = {0: (0, 0)}, 1
        for li, lv in enumerate(self._levels):
            for k in range(len(lv.joint)):
                out[f] = (li + 1, k)
                f += 1
        return out

    @property
    def n_links(self) -> int:
        return len(self.link_names)

    @property
    def n_dofs(self) -> int:
        return len(self.dof_names)

    def link_index(self, name: str) -> int:
        try:
            return self.link_names.index(name)
        except ValueError:
            raise KeyError(f"GripperKinematics({self.name}): unknown link '{name}' (links: {', '.join(self.link_names)})") from None

    # -------------------------------------------------------------- evaluation
    def joint_values(self, q: Float[Array, "*b dof"]) -> Float[Array, "*b joint"]:
        """DoF vector → value of every moving joint (mimic joints included)."""
        q = jnp.asarray(q)
        if q.shape[-1] != self.n_dofs:
            raise ValueError(f"GripperKinematics({self.name}): expected q[..., {self.n_dofs}], got shape {q.shape}")
        if self.n_dofs == 0:
            return jnp.zeros(q.shape[:-1] + (len(self.joint_names),), q.dtype)
        return q[..., self._leader] * self._mult.astype(q.dtype) + self._offset.astype(q.dtype)

    def link_transforms(self, q: Float[Array, "*b dof"]) -> tuple[Float[Array, "*b link 3 3"], Float[Array, "*b link 3"]]:
        """Rotation and translation of every link in the base frame."""
        q = jnp.asarray(q)
        if not jnp.issubdtype(q.dtype, jnp.floating):
            q = q.astype(jnp.float32)
        dt = q.dtype
        batch = q.shape[:-1]
        qj = self.joint_values(q)
        # frames live per level; a gather reads only the levels it needs (no growing concatenation)
        Rs = [jnp.broadcast_to(jnp.eye(3, dtype=dt), batch + (1, 3, 3))]
        ts = [jnp.zeros(batch + (1, 3), dt)]
        where = self._frame_level  # frame id → (level, index in level)

        def gather(ids):
            lv_idx = {}
            for k, f in enumerate(ids):
                lv_idx.setdefault(where[f][0], []).append((k, where[f][1]))
            if len(lv_idx) == 1:
                (lvl, items), = lv_idx.items()
                sel = np.array([i for _, i in items])
                return Rs[lvl][..., sel, :, :], ts[lvl][..., sel, :]
            parts_R, parts_t, order = [], [], []
            for lvl, items in sorted(lv_idx.items()):
                sel = np.array([i for _, i in items])
                parts_R.append(Rs[lvl][..., sel, :, :])
                parts_t.append(ts[lvl][..., sel, :])
                order += [k for k, _ in items]
            inv = np.argsort(np.array(order))
            return jnp.concatenate(parts_R, axis=-3)[..., inv, :, :], jnp.concatenate(parts_t, axis=-2)[..., inv, :]

        for lv in self._levels:
            R_a, t_a = gather(lv.anchor)
            v = qj[..., np.asarray(lv.joint)]
            rev = lv.revolute.astype(dt)
            axis = lv.axis.astype(dt)
            A = jnp.einsum("...nij,njk->...nik", R_a, lv.C_R.astype(dt))
            M = axis_angle_to_matrix(axis, v * rev)
            R = A @ M
            t = t_a + jnp.einsum("...nij,nj->...ni", R_a, lv.C_t.astype(dt)) + jnp.einsum(
                "...nij,...nj->...ni", A, axis * (v * (1 - rev))[..., None]
            )
            Rs.append(R)
            ts.append(t)
        R_a, t_a = gather(self._link_anchor)
        R_link = jnp.einsum("...nij,njk->...nik", R_a, self._link_R.astype(dt))
        t_link = t_a + jnp.einsum("...nij,nj->...ni", R_a, self._link_t.astype(dt))
        return R_link, t_link

    def forward(self, q: Float[Array, "*b dof"]) -> Float[Array, "*b link 4 4"]:
        """``Ts_base_link``: homogeneous transform of every link in the base frame."""
        R, t = self.link_transforms(q)
        return to_homogeneous(R, t)

    __call__ = forward

    def dof_frames(self, q: Float[Array, "*b dof"]) -> Float[Array, "*b dof 4 4"]:
        """Frame of each DoF joint in the base frame (the paper's kin_g(q, i))."""
        return self.forward(q)[..., np.asarray(self._dof_link, dtype=int), :, :]

    def points(self, q: Float[Array, "*b dof"], links: np.ndarray, local: np.ndarray) -> Float[Array, "*b n 3"]:
        """Points fixed in links (``links`` (n,) link indices, ``local`` (n, 3)) in the base frame."""
        R, t = self.link_transforms(q)
        links = np.asarray(links, dtype=int)
        local = jnp.asarray(local, dtype=R.dtype)
        return jnp.einsum("...nij,nj->...ni", R[..., links, :, :], local) + t[..., links, :]


def to_homogeneous(R: Float[Array, "*b 3 3"], t: Float[Array, "*b 3"]) -> Float[Array, "*b 4 4"]:
    top = jnp.concatenate([R, t[..., None]], axis=-1)
    bottom = jnp.broadcast_to(jnp.array([0, 0, 0, 1], R.dtype), top.shape[:-2] + (1, 4))
    return jnp.concatenate([top, bottom], axis=-2)


def build_kinematics(spec: "GripperSpec") -> GripperKinematics:
    """Compile a validated spec's URDF into :class:`GripperKinematics`."""
    tree = spec.tree
    links = spec.links
    link_set = set(links)
    dof_index = {n: i for i, n in enumerate(spec.dof_names)}
    # frame 0 is the base; every moving joint adds one frame (its child link's frame at q)
    anchor_of_link: dict[str, tuple[int, np.ndarray]] = {spec.base_link: (0, np.eye(4))}
    moving = []  # (joint, anchor_frame_key, C)
    depth_of_frame = {0: 0}
    frame_of_joint: dict[str, int] = {}
    pending = []
    for j in tree.joints:
        if j.parent not in link_set or j.child not in link_set:
            continue
        pending.append(j)
    # joints arrive in topological order; assign provisional frame ids in that order
    next_id = 1
    for j in pending:
        a_frame, T_a_parent = anchor_of_link[j.parent]
        C = T_a_parent @ j.T_parent_joint
        if j.type == "fixed":
            anchor_of_link[j.child] = (a_frame, C)
            continue
        fid = next_id
        next_id += 1
        frame_of_joint[j.name] = fid
        depth_of_frame[fid] = depth_of_frame[a_frame] + 1
        moving.append((j, a_frame, C, fid))
        anchor_of_link[j.child] = (fid, np.eye(4))
    # renumber frames so that each level is contiguous after its parents
    order = sorted(moving, key=lambda m: depth_of_frame[m[3]])
    new_id = {0: 0}
    for k, m in enumerate(order):
        new_id[m[3]] = k + 1
    levels = []
    depths = sorted({depth_of_frame[m[3]] for m in moving})
    joint_names = tuple(m[0].name for m in moving)
    jidx = {n: i for i, n in enumerate(joint_names)}
    for d in depths:
        ms = [m for m in order if depth_of_frame[m[3]] == d]
        levels.append(
            _Level(
                anchor=tuple(new_id[m[1]] for m in ms),
                C_R=np.stack([m[2][:3, :3] for m in ms]),
                C_t=np.stack([m[2][:3, 3] for m in ms]),
                axis=np.stack([m[0].axis for m in ms]),
                revolute=np.array([0.0 if m[0].type == "prismatic" else 1.0 for m in ms]),
                joint=tuple(jidx[m[0].name] for m in ms),
            )
        )
    leader, mult, offset = [], [], []
    for j, *_ in moving:
        if j.mimic_leader is not None:
            leader.append(dof_index[j.mimic_leader])
            mult.append(j.mimic_multiplier)
            offset.append(j.mimic_offset)
        else:
            leader.append(dof_index[j.name])
            mult.append(1.0)
            offset.append(0.0)
    link_anchor, link_R, link_t = [], [], []
    for link in links:
        fid, T = anchor_of_link[link]
        link_anchor.append(new_id[fid])
        link_R.append(T[:3, :3])
        link_t.append(T[:3, 3])
    child_of = {j.name: j.child for j in pending}
    return GripperKinematics(
        name=spec.name,
        link_names=tuple(links),
        joint_names=joint_names,
        dof_names=spec.dof_names,
        _levels=tuple(levels),
        _link_anchor=tuple(link_anchor),
        _link_R=np.stack(link_R),
        _link_t=np.stack(link_t),
        _leader=np.asarray(leader, dtype=np.int32),  # int32: see _collision.py
        _mult=np.asarray(mult, dtype=float),
        _offset=np.asarray(offset, dtype=float),
        _dof_link=tuple(links.index(child_of[n]) for n in spec.dof_names),
    )

"""Forward kinematics in JAX, built once from a parsed URDF.

Fixed joints are folded into constants at build time. Evaluation is written entry by entry with
the tree's constants folded in at trace time (a joint about a unit axis costs a few products, a
zero entry costs nothing), so XLA sees a flat elementwise program of the batch.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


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

    def _entries(self, q):
        """Every link's pose as nested lists of scalar entries (arrays of the batch shape, or Python
        floats where the entry is a constant of the kinematic tree)."""
        q = jnp.asarray(q)
        if not jnp.issubdtype(q.dtype, jnp.floating):
            q = q.astype(jnp.float32)
        qj = self.joint_values(q)
        frames = [(_const3(np.eye(3)), [0.0, 0.0, 0.0])]  # frame 0: the base
        for lv in self._levels:
            for n, j in enumerate(lv.joint):
                R_a, t_a = frames[lv.anchor[n]]
                v = qj[..., j]
                C, axis = lv.C_R[n], lv.axis[n]
                if lv.revolute[n] > 0.5:
                    # C·exp(θ[a]×) = C + sin θ · C[a]× + (1 − cos θ) · C[a]×²: constant matrices
                    # times two scalars, so axis-aligned joints cost a handful of products
                    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
                    s, c1 = jnp.sin(v), 1.0 - jnp.cos(v)
                    P0, P1, P2 = _const3(C), _const3(C @ K), _const3(C @ K @ K)
                    B = [[_add(_add(P0[i][k], _mul(s, P1[i][k])), _mul(c1, P2[i][k])) for k in range(3)] for i in range(3)]
                    t_local = [float(x) for x in lv.C_t[n]]
                else:
                    B = _const3(C)
                    Ca = C @ axis
                    t_local = [_add(float(lv.C_t[n][i]), _mul(v, float(Ca[i]))) for i in range(3)]
                frames.append((_matmul(R_a, B), [_add(a, b) for a, b in zip(t_a, _matvec(R_a, t_local))]))
        out = []
        for li in range(self.n_links):
            R_a, t_a = frames[self._link_anchor[li]]
            R = _matmul(R_a, _const3(self._link_R[li]))
            t = [_add(a, b) for a, b in zip(t_a, _matvec(R_a, [float(x) for x in self._link_t[li]]))]
            out.append((R, t))
        return out, q.shape[:-1], q.dtype

    def _stacked(self, q, entries_of_link) -> Float[Array, "*b link e"]:
        """(*b, link, e) array of ``entries_of_link(R, t)`` per link, constants broadcast to the batch."""
        links, batch, dt = self._entries(q)
        fill = lambda x: jnp.full(batch, x, dt) if isinstance(x, float) else x  # noqa: E731
        per_link = [entries_of_link(R, t) for R, t in links]
        # one flat stack, then a reshape: XLA interleaves one concatenate faster than two nested ones
        flat = jnp.stack([fill(x) for e in per_link for x in e], -1)
        return flat.reshape(batch + (len(links), len(per_link[0])))

    def link_transforms(self, q: Float[Array, "*b dof"]) -> tuple[Float[Array, "*b link 3 3"], Float[Array, "*b link 3"]]:
        """Rotation and translation of every link in the base frame."""
        Rt = self._stacked(q, lambda R, t: [*R[0], *R[1], *R[2], *t])
        return Rt[..., :9].reshape(Rt.shape[:-1] + (3, 3)), Rt[..., 9:]

    def forward(self, q: Float[Array, "*b dof"]) -> Float[Array, "*b link 4 4"]:
        """``Ts_base_link``: homogeneous transform of every link in the base frame."""
        T = self._stacked(q, lambda R, t: [*R[0], t[0], *R[1], t[1], *R[2], t[2], 0.0, 0.0, 0.0, 1.0])
        return T.reshape(T.shape[:-1] + (4, 4))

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


# ---- scalar algebra with constant folding: an entry is an array (batch shape) or a Python float
_ZERO = 1e-12


def _mul(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a * b
    if isinstance(a, float):
        a, b = b, a
    if isinstance(b, float):
        if abs(b) < _ZERO:
            return 0.0
        if abs(b - 1.0) < _ZERO:
            return a
        if abs(b + 1.0) < _ZERO:
            return -a
    return a * b


def _add(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a + b
    if isinstance(a, float) and abs(a) < _ZERO:
        return b
    if isinstance(b, float) and abs(b) < _ZERO:
        return a
    return a + b


def _const3(M: np.ndarray) -> list[list[float]]:
    return [[float(M[i, k]) for k in range(3)] for i in range(3)]


def _matmul(A, B):
    out = []
    for i in range(3):
        row = []
        for k in range(3):
            acc = 0.0
            for m in range(3):
                acc = _add(acc, _mul(A[i][m], B[m][k]))
            row.append(acc)
        out.append(row)
    return out


def _matvec(A, v):
    out = []
    for i in range(3):
        acc = 0.0
        for m in range(3):
            acc = _add(acc, _mul(A[i][m], v[m]))
        out.append(acc)
    return out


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

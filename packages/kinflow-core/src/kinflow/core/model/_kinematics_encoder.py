"""Geometric gripper encoding (paper §Geometric Gripper Encoding): FK-rotated joint embeddings.

Every DoF i owns a learned equivariant embedding z_i (C channels), rotated by the Wigner-D of its
joint frame's rotation R_i in the gripper base frame: z'_i = D(R_i) z_i. Channel-wise per-ℓ dot
products ⟨z'_i, z'_parent⟩ depend only on the relative rotation (the joint angle for a revolute
joint); they gate z'_i ("attention") and drive a dir_mod of the relative position p_i − p_parent
(prismatic information). Root joints use a static per-gripper anchor embedding (base frame, at the
origin) as their parent. Two learned pose tokens at the origin join the D joint tokens, and message
passing over the all-to-all token graph (edge types from the kinematic tree) mixes them.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._config import FlowNetConfig
from ._dir_mod import DirMod
from ._encodings import encode_distance
from ._gripper_graph import N_POSE, N_RELATIONS, GripperGraph
from ._irreps import const, dot_l, per_l, safe_norm
from ._linear import MLP
from ._token_attention import TokenLayer
from ._wigner import rotate, wigner_d


class GripperEmbedding(eqx.Module):
    """Learned embeddings of one gripper, sized by its DoF (no padding)."""

    joints: Float[Array, "dof c d"]
    anchor: Float[Array, "c d"]
    pose: Float[Array, "2 c d"]

    def __init__(self, n_dofs: int, channels: int, dim: int, *, key):
        k1, k2, k3 = init.split(key, 3)
        self.joints = init.normal(k1, (n_dofs, channels, dim))
        self.anchor = init.normal(k2, (channels, dim))
        self.pose = init.normal(k3, (N_POSE, channels, dim))


def graph_scalars(rel_emb: Float[Array, "r e"], g: GripperGraph, dtype) -> Float[Array, "n n e1"]:
    """Edge scalars of the all-to-all token graph: relation embedding and tree distance."""
    hops = const(g.hops, dtype)[..., None] / 8.0
    return jnp.concatenate([rel_emb.astype(dtype)[np.asarray(g.relation, np.int32)], hops], axis=-1)


class KinematicsEncoder(eqx.Module):
    """(gripper, q_norm (D,)) → D+2 token features (D+2, C, dim) and positions (D+2, 3), gripper frame."""

    cfg: FlowNetConfig = eqx.field(static=True)
    graphs: tuple[GripperGraph, ...] = eqx.field(static=True)  # sorted by name
    embeddings: dict  # name → GripperEmbedding
    gate: MLP
    dir_mod: DirMod
    rel_emb: Float[Array, "r e"]
    layers: list

    def __init__(self, cfg: FlowNetConfig, graphs: dict[str, GripperGraph], *, key):
        self.cfg = cfg
        C, L1 = cfg.channels, cfg.l_max + 1
        ke, kg, kd, kr, kl = init.split(key, 5)
        names = sorted(graphs)
        self.graphs = tuple(graphs[n] for n in names)
        self.embeddings = {
            n: GripperEmbedding(graphs[n].n_dofs, C, cfg.dim, key=k) for n, k in zip(names, init.split(ke, max(len(names), 1)))
        }
        self.gate = MLP(C * L1, C * L1, cfg.hidden, cfg.mlp_depth, key=kg)
        self.dir_mod = DirMod(C * L1 + cfg.dist_dim, C, cfg.l_max, cfg.hidden, cfg.eps_dist, cfg.mlp_depth, key=kd)
        n_rel = cfg.relation_dim
        self.rel_emb = init.normal(kr, (N_RELATIONS, n_rel))
        self.layers = [TokenLayer(cfg, n_rel + 1, key=k) for k in init.split(kl, cfg.kin_layers)] if cfg.kin_layers else []

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.graphs)

    def graph(self, gripper: str) -> GripperGraph:
        for g in self.graphs:
            if g.name == gripper:
                return g
        raise ValueError(f"KinematicsEncoder: unknown gripper '{gripper}'; this network knows: {', '.join(self.names) or 'none'}")

    def __call__(self, gripper: str, q_norm: Float[Array, " dof"]) -> tuple[Float[Array, "n c d"], Float[Array, "n 3"]]:
        cfg = self.cfg
        g = self.graph(gripper)
        emb: GripperEmbedding = self.embeddings[gripper]
        q_norm = jnp.asarray(q_norm)
        if q_norm.shape != (g.n_dofs,):
            raise ValueError(f"KinematicsEncoder: gripper '{gripper}' has {g.n_dofs} DoF, got q_norm of shape {q_norm.shape}")
        if not jnp.issubdtype(q_norm.dtype, jnp.floating):
            q_norm = q_norm.astype(jnp.float32)
        dt = q_norm.dtype
        C, L1 = cfg.channels, cfg.l_max + 1
        with jax.named_scope("kinematics_encoder"):
            tokens = [emb.pose.astype(dt)]
            positions = [jnp.zeros((N_POSE, 3), dt)]
            if g.n_dofs:
                lo, hi = const(g.lower, dt), const(g.upper, dt)
                T = g.kin.dof_frames(lo + (q_norm + 1.0) * 0.5 * (hi - lo))
                R, p = T[:, :3, :3], T[:, :3, 3] * cfg.position_scale
                z = rotate(emb.joints.astype(dt), wigner_d(R, cfg.l_max))
                par = np.asarray(g.parent, np.int32) + 1  # 0 → the anchor
                zp = jnp.concatenate([emb.anchor.astype(dt)[None], z])[par]
                pp = jnp.concatenate([jnp.zeros((1, 3), dt), p])[par]
                dims = jnp.asarray([2 * l + 1 for l in range(L1)], dt)
                s = (dot_l(z, zp, cfg.l_max) / dims).reshape(g.n_dofs, C * L1)
                rel = p - pp
                enc = encode_distance(safe_norm(rel)[0], cfg)
                att = jax.nn.sigmoid(self.gate(s)).reshape(g.n_dofs, C, L1)
                h = z * per_l(att, cfg.l_max) + self.dir_mod.apply(rel, jnp.concatenate([s, enc], -1))
                tokens.append(h)
                positions.append(p)
            x = jnp.concatenate(tokens)
            pos = jnp.concatenate(positions)
            edge = graph_scalars(self.rel_emb, g, dt)
            for layer in self.layers:
                x = layer.apply(x, pos, edge)
        return x, pos

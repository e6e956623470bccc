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

from typing import Mapping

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
        """One configuration (vmap for more): tokens (D+2, C, dim) and positions (D+2, 3)."""
        q_norm = jnp.asarray(q_norm)
        g = self.graph(gripper)
        if q_norm.shape != (g.n_dofs,):
            raise ValueError(f"KinematicsEncoder: gripper '{gripper}' has {g.n_dofs} DoF, got q_norm of shape {q_norm.shape}")
        x, pos = self.encode({gripper: q_norm[None]})[gripper]
        return x[0], pos[0]

    def encode(self, q_norm: Mapping[str, Float[Array, "b dof"]]) -> dict[str, tuple[Float[Array, "b n c d"], Float[Array, "b n 3"]]]:
        """A batch of every gripper at once: ``{gripper: q_norm (B_g, D_g)}`` → ``{gripper: (tokens
        (B_g, D_g+2, C, dim), positions (B_g, D_g+2, 3))}``. Each gripper keeps its own DoF (no
        padding); everything but the forward kinematics and the attention inside each token graph
        runs once over the joints / tokens of all grippers."""
        cfg = self.cfg
        C, L1 = cfg.channels, cfg.l_max + 1
        names = list(q_norm)
        qs = {}
        for n in names:
            g = self.graph(n)
            q = jnp.asarray(q_norm[n])
            if q.ndim != 2 or q.shape[1] != g.n_dofs:
                raise ValueError(f"KinematicsEncoder: gripper '{n}' has {g.n_dofs} DoF, got q_norm of shape {q.shape} (need (B, {g.n_dofs}))")
            qs[n] = q if jnp.issubdtype(q.dtype, jnp.floating) else q.astype(jnp.float32)
        dt = jnp.result_type(*qs.values()) if qs else jnp.float32
        with jax.named_scope("kinematics_encoder"):
            joints = [n for n in names if self.graph(n).n_dofs]
            h_of = {}
            if joints:
                Rs, ps, z0, anchors, par_idx = [], [], [], [], []
                n_rows = sum(qs[n].shape[0] * self.graph(n).n_dofs for n in joints)
                row, arow = 0, 0
                for n in joints:
                    g, emb, q = self.graph(n), self.embeddings[n], qs[n].astype(dt)
                    B, D = q.shape
                    lo, hi = const(g.lower, dt), const(g.upper, dt)
                    T = jax.vmap(g.kin.dof_frames)(lo + (q + 1.0) * 0.5 * (hi - lo))  # (B, D, 4, 4)
                    Rs.append(T[..., :3, :3].reshape(B * D, 3, 3))
                    ps.append(T[..., :3, 3].reshape(B * D, 3) * cfg.position_scale)
                    z0.append(jnp.broadcast_to(emb.joints.astype(dt), (B, D, C, cfg.dim)).reshape(B * D, C, cfg.dim))
                    anchors.append(jnp.broadcast_to(emb.anchor.astype(dt), (B, C, cfg.dim)))
                    par = np.asarray(g.parent, np.int64)
                    b = np.arange(B)[:, None]
                    # parent rows in concat([z, anchors]): a joint's parent joint, or its graph's anchor
                    par_idx.append(np.where(par[None, :] >= 0, row + b * D + par[None, :], n_rows + arow + b).reshape(-1))
                    row, arow = row + B * D, arow + B
                R, p = jnp.concatenate(Rs), jnp.concatenate(ps)
                z = rotate(jnp.concatenate(z0), wigner_d(R, cfg.l_max))
                idx = np.concatenate(par_idx).astype(np.int32)
                zp = jnp.concatenate([z, *anchors])[idx]
                pp = jnp.concatenate([p, jnp.zeros((arow, 3), dt)])[idx]
                dims = jnp.asarray([2 * l + 1 for l in range(L1)], dt)
                s = (dot_l(z, zp, cfg.l_max) / dims).reshape(-1, C * L1)
                rel = p - pp
                enc = encode_distance(safe_norm(rel)[0], cfg)
                att = jax.nn.sigmoid(self.gate(s)).reshape(-1, C, L1)
                h = z * per_l(att, cfg.l_max) + self.dir_mod.apply(rel, jnp.concatenate([s, enc], -1))
                shapes = [(qs[n].shape[0], self.graph(n).n_dofs) for n in joints]
                h_of = dict(zip(joints, zip(_split_rows(h, shapes), _split_rows(p, shapes))))
            xs, poss, edges = [], [], []
            for n in names:
                g, emb = self.graph(n), self.embeddings[n]
                B = qs[n].shape[0]
                tok = jnp.broadcast_to(emb.pose.astype(dt), (B, N_POSE, C, cfg.dim))
                pos = jnp.zeros((B, N_POSE, 3), dt)
                if n in h_of:
                    tok = jnp.concatenate([tok, h_of[n][0]], axis=1)
                    pos = jnp.concatenate([pos, h_of[n][1]], axis=1)
                xs.append(tok)
                poss.append(pos)
                edges.append(graph_scalars(self.rel_emb, g, dt))
            for layer in self.layers:
                xs = layer.apply_blocks(xs, poss, edges)
        return {n: (x, pos) for n, x, pos in zip(names, xs, poss)}


def _split_rows(a, shapes):
    out, o = [], 0
    for B, D in shapes:
        out.append(a[o : o + B * D].reshape((B, D) + a.shape[1:]))
        o += B * D
    return out

"""Flow head (paper §Flow Decoding): message passing over the token graph, then read-outs.

ℓ=1 of pose token 0 → ω, of pose token 1 → v (both in the gripper base frame here); ℓ=0 of the D
joint tokens → q̇.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._config import FlowNetConfig
from ._encodings import encode_time
from ._gripper_graph import N_POSE, N_RELATIONS, GripperGraph
from ._kinematics_encoder import graph_scalars
from ._token_attention import TokenLayer


class FlowHead(eqx.Module):
    cfg: FlowNetConfig = eqx.field(static=True)
    rel_emb: Float[Array, "r e"]
    layers: list
    w_rot: Float[Array, " c"]
    w_trans: Float[Array, " c"]
    w_joint: Float[Array, " c"]
    b_joint: Float[Array, ""]

    def __init__(self, cfg: FlowNetConfig, *, key):
        self.cfg = cfg
        C = cfg.channels
        kr, kl, k1, k2, k3 = init.split(key, 5)
        n_rel = cfg.relation_dim
        self.rel_emb = init.normal(kr, (N_RELATIONS, n_rel))
        self.layers = (
            [TokenLayer(cfg, n_rel + 1, cfg.time_dim, key=k) for k in init.split(kl, cfg.head_layers)]
            if cfg.head_layers
            else []
        )
        self.w_rot = init.normal(k1, (C,), 1 / np.sqrt(C))
        self.w_trans = init.normal(k2, (C,), 1 / np.sqrt(C))
        self.w_joint = init.normal(k3, (C,), 1 / np.sqrt(C))
        self.b_joint = init.zeros(())

    def __call__(self, g: GripperGraph, x: Float[Array, "n c d"], pos: Float[Array, "n 3"], t) -> tuple:
        """Tokens in the gripper frame → (ω_base (3,), v_base (3,), q̇ (D,))."""
        omega, v, qdot = self.apply_blocks([g], [x[None]], [pos[None]], [jnp.asarray(t, x.dtype)[None]])[0]
        return omega[0], v[0], qdot[0]

    def apply_blocks(self, graphs, xs, poss, ts) -> list[tuple]:
        """Several grippers at once: block g holds B_g token graphs (xs[g] (B_g, n_g, C, d),
        poss[g] (B_g, n_g, 3), ts[g] (B_g,)) → per block (ω (B_g, 3), v (B_g, 3), q̇ (B_g, D_g))."""
        dt = xs[0].dtype
        with jax.named_scope("flow_head"):
            conds = [encode_time(jnp.asarray(t, dt), self.cfg) for t in ts]
            edges = [graph_scalars(self.rel_emb, g, dt) for g in graphs]
            for layer in self.layers:
                xs = layer.apply_blocks(xs, poss, edges, conds)
            out = []
            for x in xs:
                omega = x[:, 0, :, 1:4].swapaxes(-1, -2) @ self.w_rot.astype(dt)
                v = x[:, 1, :, 1:4].swapaxes(-1, -2) @ self.w_trans.astype(dt)
                qdot = x[:, N_POSE:, :, 0] @ self.w_joint.astype(dt) + self.b_joint.astype(dt)
                out.append((omega, v, qdot))
        return out

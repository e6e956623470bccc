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

from ._config import FlowNetConfig
from ._encodings import encode_time
from ._gripper_graph import N_POSE, N_RELATIONS, GripperGraph
from ._kinematics_encoder import graph_scalars
from ._message import MessageLayer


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
        kr, kl, k1, k2, k3 = jax.random.split(key, 5)
        n_rel = 8
        self.rel_emb = jax.random.normal(kr, (N_RELATIONS, n_rel))
        n_extra = n_rel + 1 + cfg.time_dim
        self.layers = (
            [MessageLayer(cfg, C, n_extra=n_extra, isotropic=True, key=k) for k in jax.random.split(kl, cfg.head_layers)]
            if cfg.head_layers
            else []
        )
        self.w_rot = jax.random.normal(k1, (C,)) / np.sqrt(C)
        self.w_trans = jax.random.normal(k2, (C,)) / np.sqrt(C)
        self.w_joint = jax.random.normal(k3, (C,)) / np.sqrt(C)
        self.b_joint = jnp.zeros(())

    def __call__(self, g: GripperGraph, x: Float[Array, "n c d"], pos: Float[Array, "n 3"], t) -> tuple:
        """Tokens in the gripper frame → (ω_base (3,), v_base (3,), q̇ (D,))."""
        dt = x.dtype
        with jax.named_scope("flow_head"):
            n = g.n_tokens
            nbr = jnp.broadcast_to(jnp.arange(n), (n, n))
            t_enc = jnp.broadcast_to(encode_time(jnp.asarray(t, dt), self.cfg), (n, n, self.cfg.time_dim))
            extra = jnp.concatenate([graph_scalars(self.rel_emb, g, dt), t_enc], axis=-1)
            for layer in self.layers:
                x = layer.apply(x, pos, nbr, extra)
            omega = self.w_rot.astype(dt) @ x[0, :, 1:4]
            v = self.w_trans.astype(dt) @ x[1, :, 1:4]
            qdot = x[N_POSE:, :, 0] @ self.w_joint.astype(dt) + self.b_joint.astype(dt)
        return omega, v, qdot

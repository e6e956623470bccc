"""Message passing over a gripper's D+2 tokens (kinematics encoder and flow head).

All-to-all equivariant attention: invariant logits from per-ℓ query·key dot products, the encoded
distance and the edge's place in the kinematic tree; values are the sender's (linearly mixed)
features plus a per-edge ``dir_mod`` of the relative position p_j − p_i (the paper's translational
/ prismatic information). The aggregate is fused with the token by a linear map and an FCTP.
Per-edge work is scalar MLPs only, so an all-to-all graph of 24 tokens stays cheap.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._attention import attend
from ._config import FlowNetConfig
from ._dir_mod import dir_mod
from ._encodings import encode_distance
from ._irreps import dot_l, safe_norm
from ._linear import MLP, EquivLinear
from ._message import l_dims
from ._norm import EquivLayerNorm, FeedForward
from ._tensor_product import FCTP


class TokenLayer(eqx.Module):
    """x (n, C, d), pos (n, 3), edge scalars (n, n, E), optional cond (n_cond,) → x (n, C, d)."""

    cfg: FlowNetConfig = eqx.field(static=True)
    n_edge: int = eqx.field(static=True)
    n_cond: int = eqx.field(static=True)
    ln1: EquivLayerNorm
    q: EquivLinear
    k: EquivLinear
    v: EquivLinear
    mlp: MLP
    cond: Float[Array, "n h"] | None  # conditioning vector → first hidden layer
    proj: EquivLinear
    fctp: FCTP
    ln2: EquivLayerNorm
    ffn: FeedForward

    def __init__(self, cfg: FlowNetConfig, n_edge: int, n_cond: int = 0, *, key):
        self.cfg, self.n_edge, self.n_cond = cfg, n_edge, n_cond
        C, L, L1, dc, cd = cfg.channels, cfg.l_max, cfg.l_max + 1, cfg.dot_channels, cfg.dir_channels
        ks = init.split(key, 8)
        self.ln1 = EquivLayerNorm(C, L)
        self.q = EquivLinear(C, dc, L, bias=False, key=ks[0])
        self.k = EquivLinear(C, dc, L, bias=False, key=ks[1])
        self.v = EquivLinear(C, C, L, key=ks[2])
        self.mlp = MLP(cfg.dist_dim + dc * L1 + n_edge, cfg.heads + cd * L1, cfg.hidden, cfg.mlp_depth, key=ks[3])
        self.cond = init.normal(ks[4], (n_cond, cfg.hidden), 1 / np.sqrt(n_cond)) if n_cond else None
        self.proj = EquivLinear(C + cd, C, L, key=ks[5])
        self.fctp = FCTP(C, C + cd, C, cfg.tp_channels, L, cfg.tp_mode, key=ks[6])
        self.ln2 = EquivLayerNorm(C, L)
        self.ffn = FeedForward(C, cfg.ffn_multiplier * C, L, key=ks[7])

    def apply(self, x, pos, edge, cond=None):
        """x (n, C, d) tokens, pos (n, 3), edge (n, n, E) static edge scalars (receiver i, sender j),
        cond (n_cond,) or None (e.g. the time encoding) → x (n, C, d)."""
        cfg, L1, n = self.cfg, self.cfg.l_max + 1, x.shape[0]
        dt = x.dtype
        h = self.ln1.apply(x)
        r = jnp.where(jnp.eye(n, dtype=bool)[..., None], 0.0, pos[None, :, :] - pos[:, None, :])  # r_ij = p_j − p_i
        dots = dot_l(self.q.apply(h)[:, None], self.k.apply(h)[None, :], cfg.l_max) / l_dims(cfg.l_max, dt)
        s = jnp.concatenate([encode_distance(safe_norm(r)[0], cfg), dots.reshape(n, n, -1), edge.astype(dt)], axis=-1)
        bias = None if cond is None else cond @ self.cond.astype(dt)
        out = self.mlp(s, bias)
        logits = out[..., : cfg.heads]
        w_dir = out[..., cfg.heads :].reshape(n, n, cfg.dir_channels, L1)
        w = jax.nn.softmax(logits, axis=1)  # (n, n, heads), over senders j
        v = self.v.apply(h).reshape(n, cfg.heads, -1, h.shape[-1])  # per-node values, heads split C
        agg_v = jnp.einsum("ijh,jhcd->ihcd", w, v).reshape(h.shape)
        agg_d = attend(logits, dir_mod(w_dir, r, cfg.l_max, cfg.eps_dist))
        agg = jnp.concatenate([agg_v, agg_d], axis=-2)
        x = x + self.proj.apply(agg) + self.fctp.apply(h, agg)
        return x + self.ffn.apply(self.ln2.apply(x))

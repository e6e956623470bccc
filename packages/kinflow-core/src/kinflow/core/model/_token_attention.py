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
        cond (n_cond,) or None (e.g. the time encoding) → x (n, C, d). One graph: ``apply_blocks``
        with a single block of batch 1."""
        c = None if cond is None else [cond[None]]
        return self.apply_blocks([x[None]], [pos[None]], [edge], c)[0][0]

    def apply_blocks(self, xs, poss, edges, conds=None):
        """Several token graphs at once, e.g. a batch of every gripper: block g holds B_g graphs of
        n_g tokens — xs[g] (B_g, n_g, C, d), poss[g] (B_g, n_g, 3), edges[g] (n_g, n_g, E) (shared by
        the block's graphs), conds[g] (B_g, n_cond) or None → list of (B_g, n_g, C, d).

        Token-wise work (norms, linear maps, FCTP, feed-forward) and the edge MLP run once over
        the tokens / edges of all blocks; only the attention inside each graph is per block."""
        cfg, L1 = self.cfg, self.cfg.l_max + 1
        dt = xs[0].dtype
        shapes = [tuple(x.shape[:2]) for x in xs]
        x = _flat(xs)
        h = self.ln1.apply(x)
        qs, ks, vs = (_split(a, shapes) for a in (self.q.apply(h), self.k.apply(h), self.v.apply(h)))
        feats, rs, biases = [], [], []
        for i, ((B, n), pos, q, k, edge) in enumerate(zip(shapes, poss, qs, ks, edges)):
            r = jnp.where(jnp.eye(n, dtype=bool)[..., None], 0.0, pos[:, None, :, :] - pos[:, :, None, :])  # r_ij = p_j − p_i
            dots = dot_l(q[:, :, None], k[:, None, :], cfg.l_max) / l_dims(cfg.l_max, dt)
            e = jnp.broadcast_to(edge.astype(dt), (B, n, n, edge.shape[-1]))
            feats.append(jnp.concatenate([encode_distance(safe_norm(r)[0], cfg), dots.reshape(B, n, n, -1), e], axis=-1))
            rs.append(r)
            if conds is not None:
                b = conds[i] @ self.cond.astype(dt)  # (B, hidden): one vector for all edges of a graph
                biases.append(jnp.broadcast_to(b[:, None, None, :], (B, n, n, b.shape[-1])))
        edge_shapes = [(B, n * n) for B, n in shapes]
        out = _split(self.mlp(_flat(feats, 3), None if conds is None else _flat(biases, 3)), edge_shapes)
        aggs = []
        for (B, n), o, r, v in zip(shapes, out, rs, vs):
            o = o.reshape(B, n, n, -1)
            logits = o[..., : cfg.heads]
            w_dir = o[..., cfg.heads :].reshape(B, n, n, cfg.dir_channels, L1)
            w = jax.nn.softmax(logits, axis=2)  # (B, n, n, heads), over senders j
            vh = v.reshape(B, n, cfg.heads, -1, v.shape[-1])  # per-node values, heads split C
            agg_v = jnp.einsum("bijh,bjhcd->bihcd", w, vh).reshape(B, n, -1, v.shape[-1])
            agg_d = attend(logits, dir_mod(w_dir, r, cfg.l_max, cfg.eps_dist))
            aggs.append(jnp.concatenate([agg_v, agg_d], axis=-2))
        agg = _flat(aggs)
        x = x + self.proj.apply(agg) + self.fctp.apply(h, agg)
        x = x + self.ffn.apply(self.ln2.apply(x))
        return _split(x, shapes)


def _flat(arrays, lead: int = 2):
    """Concatenate arrays along their first ``lead`` axes merged into one."""
    parts = [a.reshape((int(np.prod(a.shape[:lead])),) + a.shape[lead:]) for a in arrays]
    return parts[0] if len(parts) == 1 else jnp.concatenate(parts)


def _split(a, shapes):
    """Inverse of ``_flat``: ``shapes`` are the merged leading shapes of each part."""
    out, o = [], 0
    for shp in shapes:
        m = int(np.prod(shp))
        out.append(a[o : o + m].reshape(tuple(shp) + a.shape[1:]))
        o += m
    return out

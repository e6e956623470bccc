"""Equivariant message passing: attention over edges whose messages are SO(2) convolutions.

An edge i ← j is conditioned on invariant scalars: the encoded distance, per-ℓ channel-wise dot
products of (projected) receiver and sender features, and an optional conditioning vector shared
by all edges of a receiver (the flow time). One MLP of those scalars gives the convolution's input
modulation and the attention logits.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from . import _init as init
from ._attention import attend
from ._config import FlowNetConfig
from ._encodings import encode_distance
from ._irreps import dot_l, safe_norm
from ._linear import MLP, EquivLinear
from ._norm import EquivLayerNorm, FeedForward
from ._so2_conv import SO2Conv


def l_dims(l_max: int, dtype) -> Array:
    return jnp.asarray([2 * l + 1 for l in range(l_max + 1)], dtype)


class EdgeAttention(eqx.Module):
    """Aggregate k neighbours into each receiver: ``(*b, C_r, d), (*b, k, C_s, d) → (*b, C_out, d)``.

    Messages: SO(2) convolution of the sender's features along the edge, its input modulated per
    (channel, ℓ) by the edge MLP; attention weights: softmax over the k edges of MLP logits.
    """

    cfg: FlowNetConfig = eqx.field(static=True)
    c_recv: int = eqx.field(static=True)
    c_send: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    n_cond: int = eqx.field(static=True)
    dot_r: EquivLinear
    dot_s: EquivLinear
    mlp: MLP
    cond: Float[Array, "n h"] | None  # conditioning vector → first hidden layer
    conv: SO2Conv

    def __init__(self, cfg: FlowNetConfig, c_recv: int, c_send: int, c_out: int, n_cond: int = 0, *, key):
        self.cfg, self.c_recv, self.c_send, self.c_out, self.n_cond = cfg, c_recv, c_send, c_out, n_cond
        L1, dc = cfg.l_max + 1, cfg.dot_channels
        k1, k2, k3, k4, k5 = init.split(key, 5)
        self.dot_r = EquivLinear(c_recv, dc, cfg.l_max, bias=False, key=k1)
        self.dot_s = EquivLinear(c_send, dc, cfg.l_max, bias=False, key=k2)
        self.mlp = MLP(cfg.dist_dim + dc * L1, c_send * L1 + cfg.heads, cfg.hidden, cfg.mlp_depth, key=k3)
        self.cond = init.normal(k4, (n_cond, cfg.hidden), 1 / np.sqrt(n_cond)) if n_cond else None
        self.conv = SO2Conv(c_send, c_out, cfg.l_max, cfg.m_max, cfg.eps_dist, key=k5)

    def apply(
        self,
        x_recv: Float[Array, "*b cr d"],
        x_send: Float[Array, "*b k cs d"],
        r: Float[Array, "*b k 3"],
        cond: Float[Array, "*b n"] | None = None,
    ) -> Float[Array, "*b co d"]:
        cfg, L1 = self.cfg, self.cfg.l_max + 1
        dist, _ = safe_norm(r)
        dots = dot_l(self.dot_r.apply(x_recv)[..., None, :, :], self.dot_s.apply(x_send), cfg.l_max) / l_dims(cfg.l_max, r.dtype)
        s = jnp.concatenate([encode_distance(dist, cfg), dots.reshape(dots.shape[:-2] + (-1,))], axis=-1)
        bias = None
        if self.n_cond:
            bias = (cond @ self.cond.astype(r.dtype))[..., None, :]
        out = self.mlp(s, bias)
        gate = out[..., : self.c_send * L1].reshape(out.shape[:-1] + (self.c_send, L1))
        return attend(out[..., -cfg.heads :], self.conv.apply(x_send, r, gate))


class MessageLayer(eqx.Module):
    """Pre-norm residual block on a fixed-degree graph: x += Lin(EdgeAttention(LN x)); x += FFN(LN x)."""

    ln1: EquivLayerNorm
    edge: EdgeAttention
    proj: EquivLinear
    ln2: EquivLayerNorm
    ffn: FeedForward

    def __init__(self, cfg: FlowNetConfig, channels: int, *, key):
        k1, k2, k3 = init.split(key, 3)
        self.ln1 = EquivLayerNorm(channels, cfg.l_max)
        self.edge = EdgeAttention(cfg, channels, channels, channels, key=k1)
        self.proj = EquivLinear(channels, channels, cfg.l_max, key=k2)
        self.ln2 = EquivLayerNorm(channels, cfg.l_max)
        self.ffn = FeedForward(channels, cfg.ffn_multiplier * channels, cfg.l_max, key=k3)

    def apply(self, x: Float[Array, "n c d"], pos: Float[Array, "n 3"], nbr: Int[Array, "n k"]) -> Float[Array, "n c d"]:
        h = self.ln1.apply(x)
        r = pos[nbr] - pos[:, None, :]
        r = jnp.where((nbr == jnp.arange(x.shape[0])[:, None])[..., None], 0.0, r)  # self edges: exactly 0
        x = x + self.proj.apply(self.edge.apply(h, h[nbr], r))
        return x + self.ffn.apply(self.ln2.apply(x))

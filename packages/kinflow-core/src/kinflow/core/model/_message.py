"""Equivariant message passing: attention over edges whose messages are SO(2) convolutions.

An edge i ← j is conditioned on invariant scalars: the encoded distance, per-ℓ channel-wise dot
products of (projected) receiver and sender features, and optional extra scalars (time, relation
type). One MLP of those scalars gives the convolution's input modulation and the attention logits.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from ._attention import attend
from ._config import FlowNetConfig
from ._encodings import encode_distance
from ._irreps import dot_l, per_l, safe_norm
from ._linear import MLP, EquivLinear
from ._norm import EquivLayerNorm, FeedForward
from ._so2_conv import SO2Conv


class EdgeAttention(eqx.Module):
    """Aggregate k neighbours into each receiver: ``(*b, C_r, d), (*b, k, C_s, d) → (*b, C_out, d)``.

    With ``isotropic``, each message also gets a direction-free per-ℓ linear term, so that edges of
    zero length (self edges, tokens at the same place) still carry information.
    """

    cfg: FlowNetConfig = eqx.field(static=True)
    c_recv: int = eqx.field(static=True)
    c_send: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    n_extra: int = eqx.field(static=True)
    isotropic: bool = eqx.field(static=True)
    dot_r: EquivLinear
    dot_s: EquivLinear
    mlp: MLP
    conv: SO2Conv
    iso: EquivLinear | None

    def __init__(self, cfg: FlowNetConfig, c_recv: int, c_send: int, c_out: int, n_extra: int = 0, isotropic: bool = False, *, key):
        self.cfg, self.c_recv, self.c_send, self.c_out = cfg, c_recv, c_send, c_out
        self.n_extra, self.isotropic = n_extra, isotropic
        L1, dc = cfg.l_max + 1, cfg.dot_channels
        k1, k2, k3, k4, k5 = jax.random.split(key, 5)
        self.dot_r = EquivLinear(c_recv, dc, cfg.l_max, bias=False, key=k1)
        self.dot_s = EquivLinear(c_send, dc, cfg.l_max, bias=False, key=k2)
        n_gate = c_send * L1 * (2 if isotropic else 1)
        self.mlp = MLP(cfg.dist_dim + n_extra + dc * L1, n_gate + cfg.heads, cfg.hidden, key=k3)
        self.conv = SO2Conv(c_send, c_out, cfg.l_max, cfg.m_max, cfg.eps_dist, key=k4)
        self.iso = EquivLinear(c_send, c_out, cfg.l_max, bias=False, key=k5) if isotropic else None

    def apply(
        self,
        x_recv: Float[Array, "*b cr d"],
        x_send: Float[Array, "*b k cs d"],
        r: Float[Array, "*b k 3"],
        extra: Float[Array, "*b k e"] | None = None,
    ) -> Float[Array, "*b co d"]:
        cfg, L1 = self.cfg, self.cfg.l_max + 1
        dist, _ = safe_norm(r)
        dots = dot_l(self.dot_r.apply(x_recv)[..., None, :, :], self.dot_s.apply(x_send), cfg.l_max)
        dots = dots / jnp.asarray([2 * l + 1 for l in range(L1)], r.dtype)
        s = [encode_distance(dist, cfg), dots.reshape(dots.shape[:-2] + (-1,))]
        if self.n_extra:
            s.append(jnp.broadcast_to(extra, dist.shape + (self.n_extra,)))
        out = self.mlp(jnp.concatenate(s, axis=-1))
        n = self.c_send * L1
        gate = out[..., :n].reshape(out.shape[:-1] + (self.c_send, L1))
        msg = self.conv.apply(x_send, r, gate)
        if self.isotropic:
            g_iso = out[..., n : 2 * n].reshape(gate.shape)
            msg = msg + self.iso.apply(x_send * per_l(g_iso, cfg.l_max))
        return attend(out[..., -cfg.heads :], msg)


class MessageLayer(eqx.Module):
    """Pre-norm residual block on a fixed-degree graph: x += Lin(EdgeAttention(LN x)); x += FFN(LN x)."""

    ln1: EquivLayerNorm
    edge: EdgeAttention
    proj: EquivLinear
    ln2: EquivLayerNorm
    ffn: FeedForward

    def __init__(self, cfg: FlowNetConfig, channels: int, n_extra: int = 0, isotropic: bool = False, *, key):
        k1, k2, k3 = jax.random.split(key, 3)
        self.ln1 = EquivLayerNorm(channels, cfg.l_max)
        self.edge = EdgeAttention(cfg, channels, channels, channels, n_extra, isotropic, key=k1)
        self.proj = EquivLinear(channels, channels, cfg.l_max, key=k2)
        self.ln2 = EquivLayerNorm(channels, cfg.l_max)
        self.ffn = FeedForward(channels, channels, cfg.l_max, key=k3)

    def apply(
        self,
        x: Float[Array, "n c d"],
        pos: Float[Array, "n 3"],
        nbr: Int[Array, "n k"],
        extra: Float[Array, "n k e"] | None = None,
    ) -> Float[Array, "n c d"]:
        h = self.ln1.apply(x)
        r = pos[nbr] - pos[:, None, :]
        x = x + self.proj.apply(self.edge.apply(h, h[nbr], r, extra))
        return x + self.ffn.apply(self.ln2.apply(x))

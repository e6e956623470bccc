"""Multiscale tensor field (paper §Gripper-Scene Relation): gripper queries read the scene.

The D+2 query tokens and their positions are moved into the scene frame by the current pose; each
query takes its k nearest stage-0 nodes; their multi-scale features (projected per block) are
FiLM-conditioned on t; an SO(2) convolution along each edge, conditioned on t, distance and
query·scene dot products, makes the messages; attention over the k edges aggregates them; an FCTP
fuses the context with the query. Blocks stack; the result is rotated back into the gripper frame.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from . import _init as init
from ._config import FlowNetConfig
from ._encodings import encode_time
from ._graph import knn
from ._irreps import unwrap
from ._linear import EquivLinear
from ._message import EdgeAttention
from ._norm import EquivFiLM, EquivLayerNorm, FeedForward
from ._scene_encoder import SceneFeatures
from ._tensor_product import FCTP
from ._wigner import rotate, wigner_d


class FieldBlock(eqx.Module):
    """One read-out: x += Lin(ctx) + FCTP(LN x, ctx), ctx = attention over the query's k scene edges."""

    film: EquivFiLM
    ln_q: EquivLayerNorm
    edge: EdgeAttention
    ln_ctx: EquivLayerNorm
    proj: EquivLinear
    fctp: FCTP
    ln2: EquivLayerNorm
    ffn: FeedForward

    def __init__(self, cfg: FlowNetConfig, *, key):
        C, Cf, L = cfg.channels, cfg.field_channels, cfg.l_max
        k1, k2, k3, k4, k5 = init.split(key, 5)
        self.film = EquivFiLM(Cf, L, cfg.time_dim, cfg.hidden, cfg.mlp_depth, key=k1)
        self.ln_q = EquivLayerNorm(C, L)
        self.edge = EdgeAttention(cfg, C, Cf, C, n_cond=cfg.time_dim, key=k2)
        self.ln_ctx = EquivLayerNorm(C, L)
        self.proj = EquivLinear(C, C, L, key=k5)
        self.fctp = FCTP(C, C, C, cfg.tp_channels, L, cfg.tp_mode, key=k3)
        self.ln2 = EquivLayerNorm(C, L)
        self.ffn = FeedForward(C, cfg.ffn_multiplier * C, L, key=k4)

    def apply(self, x, scene_f, r, t_enc):
        """x (n, C, d) queries; scene_f (n, k, Cf, d) gathered scene features; r (n, k, 3) query → node."""
        s = self.film.apply(scene_f, t_enc)
        h = self.ln_q.apply(x)
        ctx = self.ln_ctx.apply(self.edge.apply(h, s, r, t_enc))
        x = x + self.proj.apply(ctx) + self.fctp.apply(h, ctx)
        return x + self.ffn.apply(self.ln2.apply(x))


class TensorField(eqx.Module):
    cfg: FlowNetConfig = eqx.field(static=True)
    blocks: list

    def __init__(self, cfg: FlowNetConfig, *, key):
        self.cfg = cfg
        self.blocks = [FieldBlock(cfg, key=k) for k in init.split(key, cfg.readout_blocks)]

    def __call__(
        self,
        scene: SceneFeatures,
        x: Float[Array, "n c d"],
        pos: Float[Array, "n 3"],
        R_scene_base: Float[Array, "3 3"],
        t_scene_base: Float[Array, " 3"],
        t: Float[Array, ""],
    ) -> Float[Array, "n c d"]:
        """Queries (features and positions in the gripper frame, network units) → scene-aware
        queries in the gripper frame. ``t_scene_base`` is in network units."""
        cfg = self.cfg
        with jax.named_scope("tensor_field"):
            feats = unwrap(scene.features, cfg.l_max, "TensorField", cfg.field_channels)
            Ds = wigner_d(R_scene_base, cfg.l_max)
            xs = rotate(x, Ds)
            ps = pos @ R_scene_base.T + (t_scene_base - scene.center.astype(x.dtype))
            nbr = knn(ps, scene.points.astype(x.dtype), cfg.query_knn)
            r = scene.points[nbr].astype(x.dtype) - ps[:, None, :]
            t_enc = encode_time(jnp.asarray(t, x.dtype), cfg)
            for b, block in enumerate(self.blocks):
                xs = block.apply(xs, feats[b][nbr].astype(x.dtype), r, t_enc)
            return rotate(xs, Ds, transpose=True)

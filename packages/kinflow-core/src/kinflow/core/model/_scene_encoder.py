"""Geometric scene encoder: a pyramid of FPS stages, no decoder (paper §Geometric Scene Encoder)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from . import _init as init
from ._attention import attend_segments
from ._config import FlowNetConfig
from ._dir_mod import DirMod
from ._encodings import encode_distance
from ._graph import farthest_point_sampling, knn, nearest
from ._irreps import safe_norm, wrap
from ._linear import MLP, EquivLinear
from ._message import EdgeAttention, MessageLayer
from ._norm import EquivLayerNorm, FeedForward


class SceneFeatures(eqx.Module):
    """What the gripper queries read: stage-0 nodes with their multi-scale features.

    Positions are in network units (scene frame × ``position_scale``) relative to ``center``, the
    scaled centroid of the cloud (keeps float32 coordinates small); ``features`` holds one
    projection of the concatenated stage features per read-out block.
    """

    points: Float[Array, "n0 3"]  # stage-0 node positions − center, scene frame, network units
    center: Float[Array, " 3"]  # centroid of the cloud, scene frame, network units
    features: e3nn.IrrepsArray  # (readout_blocks, n0, field_channels, dim)


class PointEmbed(eqx.Module):
    """Stage-0 node features from the raw points pooled into it (its Voronoi cell):
    f_i = Σ_j w_ij · dir_mod(r̂_ji, r_ji), with w_ij = softmax_j(MLP(enc r_ji)) per head."""

    cfg: FlowNetConfig = eqx.field(static=True)
    dir_mod: DirMod
    logits: MLP

    def __init__(self, cfg: FlowNetConfig, *, key):
        k1, k2 = init.split(key)
        self.cfg = cfg
        self.dir_mod = DirMod(cfg.dist_dim, cfg.stage_channels[0], cfg.l_max, cfg.hidden, cfg.eps_dist, cfg.mlp_depth, key=k1)
        self.logits = MLP(cfg.dist_dim, cfg.heads, cfg.hidden, cfg.mlp_depth, key=k2)

    def apply(self, raw: Float[Array, "n 3"], pick: Int[Array, " m"], cell: Int[Array, " n"]) -> Float[Array, "m c d"]:
        """``pick``: the raw points that are the nodes; ``cell``: the node of every raw point."""
        nodes = raw[pick]
        # a node's own point is an exact zero vector (XLA may not keep raw - raw[pick] exactly 0)
        own = jnp.zeros(raw.shape[:1], bool).at[pick].set(True)
        r = jnp.where(own[:, None], 0.0, raw - nodes[cell])
        enc = encode_distance(safe_norm(r)[0], self.cfg)
        return attend_segments(self.logits(enc), self.dir_mod.apply(r, enc), cell, nodes.shape[0])


class PoolLayer(eqx.Module):
    """Stage k−1 → k: each new node aggregates its k nearest previous nodes by SO(2) convolution,
    plus a linear skip of its own previous features."""

    ln: EquivLayerNorm
    edge: EdgeAttention
    skip: EquivLinear
    ln2: EquivLayerNorm
    ffn: FeedForward

    def __init__(self, cfg: FlowNetConfig, c_prev: int, c_new: int, *, key):
        k1, k2, k3 = init.split(key, 3)
        self.ln = EquivLayerNorm(c_prev, cfg.l_max)
        self.edge = EdgeAttention(cfg, c_prev, c_prev, c_new, key=k1)
        self.skip = EquivLinear(c_prev, c_new, cfg.l_max, key=k2)
        self.ln2 = EquivLayerNorm(c_new, cfg.l_max)
        self.ffn = FeedForward(c_new, cfg.ffn_multiplier * c_new, cfg.l_max, key=k3)

    def apply(self, f_prev, p_prev, pick: Int[Array, " m"], nbr: Int[Array, "m k"]) -> Float[Array, "m c d"]:
        h = self.ln.apply(f_prev)
        r = p_prev[nbr] - p_prev[pick][:, None, :]
        r = jnp.where((nbr == pick[:, None])[..., None], 0.0, r)  # its own previous node: exactly 0
        x = self.skip.apply(f_prev[pick]) + self.edge.apply(h[pick], h[nbr], r)
        return x + self.ffn.apply(self.ln2.apply(x))


class SceneEncoder(eqx.Module):
    """Point cloud (N, 3) in metres, scene frame → :class:`SceneFeatures`."""

    cfg: FlowNetConfig = eqx.field(static=True)
    embed: PointEmbed
    pools: list  # PoolLayer per stage ≥ 1
    stages: list  # per stage: list of MessageLayer
    proj: list  # per read-out block: EquivLinear(Σ stage channels → field_channels)

    def __init__(self, cfg: FlowNetConfig, *, key):
        self.cfg = cfg
        ke, kp, ks, kr = init.split(key, 4)
        self.embed = PointEmbed(cfg, key=ke)
        ch = cfg.stage_channels
        self.pools = [PoolLayer(cfg, a, b, key=k) for a, b, k in zip(ch, ch[1:], init.split(kp, max(len(ch) - 1, 1)))]
        self.stages = [
            [MessageLayer(cfg, c, key=k) for k in init.split(kk, n)] if n else []
            for c, n, kk in zip(ch, cfg.stage_layers, init.split(ks, len(ch)))
        ]
        self.proj = [EquivLinear(sum(ch), cfg.field_channels, cfg.l_max, key=k) for k in init.split(kr, cfg.readout_blocks)]

    def __call__(self, points: Float[Array, "n 3"]) -> SceneFeatures:
        cfg = self.cfg
        if points.ndim != 2 or points.shape[-1] != 3 or points.shape[0] < cfg.stage_points[0]:
            raise ValueError(f"SceneEncoder: expected points (N ≥ {cfg.stage_points[0]}, 3), got {points.shape}")
        if not jnp.issubdtype(points.dtype, jnp.floating):
            points = points.astype(jnp.float32)
        with jax.named_scope("scene_encoder"):
            center = jnp.mean(points, axis=0) * cfg.position_scale
            raw = points * cfg.position_scale - center
            pick = farthest_point_sampling(raw, cfg.stage_points[0])
            p = raw[pick]
            f = self.embed.apply(raw, pick, nearest(raw, p))
            pos, feats, parents = [p], [], []
            for k, layers in enumerate(self.stages):
                if k > 0:
                    pick = farthest_point_sampling(p, cfg.stage_points[k])
                    p_new = p[pick]
                    f = self.pools[k - 1].apply(f, p, pick, knn(p_new, p, cfg.knn))
                    parents.append(nearest(p, p_new))
                    p = p_new
                    pos.append(p)
                nbr = knn(p, p, cfg.knn, exclude_self=True)
                for layer in layers:
                    f = layer.apply(f, p, nbr)
                feats.append(f)
            # many-to-one: each stage-0 node reads the stage-k node its chain of nearest nodes ends in
            chain = jnp.arange(cfg.stage_points[0])
            gathered = [feats[0]]
            for k, par in enumerate(parents):
                chain = par[chain]
                gathered.append(feats[k + 1][chain])
            ms = jnp.concatenate(gathered, axis=-2)
            out = jnp.stack([pr.apply(ms) for pr in self.proj])
        return SceneFeatures(points=pos[0], center=center, features=wrap(out, cfg.l_max))

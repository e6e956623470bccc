"""Attention aggregation over edges: softmax over a node's neighbours of invariant logits.

Two layouts: a fixed neighbour axis (kNN graphs, all-to-all) and segments of a flat edge list
(variable neighbourhoods, e.g. raw points pooled into their nearest stage-0 node).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int


def _heads(values: Float[Array, "*b c d"], heads: int) -> Float[Array, "*b h ch d"]:
    c = values.shape[-2]
    if c % heads:
        raise ValueError(f"attention: {c} channels do not split into {heads} heads")
    return values.reshape(values.shape[:-2] + (heads, c // heads, values.shape[-1]))


def attend(logits: Float[Array, "*b k h"], values: Float[Array, "*b k c d"]) -> Float[Array, "*b c d"]:
    """Σ_k softmax_k(logits) · values, one softmax per head (heads split the channels)."""
    w = jax.nn.softmax(logits, axis=-2)
    v = _heads(values, logits.shape[-1])
    out = jnp.einsum("...kh,...khcd->...hcd", w, v)
    return out.reshape(out.shape[:-3] + (-1, out.shape[-1]))


def segment_softmax(logits: Float[Array, "e h"], segments: Int[Array, " e"], n: int) -> Float[Array, "e h"]:
    """Softmax of ``logits`` within each segment (empty segments are harmless)."""
    m = jax.ops.segment_max(logits, segments, num_segments=n)
    m = jax.lax.stop_gradient(jnp.where(jnp.isfinite(m), m, 0.0))
    e = jnp.exp(logits - m[segments])
    z = jax.ops.segment_sum(e, segments, num_segments=n)
    return e / jnp.maximum(z[segments], jnp.finfo(logits.dtype).tiny)


def attend_segments(
    logits: Float[Array, "e h"], values: Float[Array, "e c d"], segments: Int[Array, " e"], n: int
) -> Float[Array, "n c d"]:
    """Per-segment attention: (E, H) logits, (E, C, dim) values → (n, C, dim)."""
    w = segment_softmax(logits, segments, n)
    v = _heads(values, logits.shape[-1]) * w[..., None, None]
    out = jax.ops.segment_sum(v, segments, num_segments=n)
    return out.reshape((n, -1, values.shape[-1]))

"""Fixed-size graphs in JAX (jit-able, static sizes): kNN, nearest assignment, farthest points.

They return indices only, so their inputs are ``stop_gradient``-ed: no derivative work is traced
through the sorting and the sampling loop.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int


def sq_dists(a: Float[Array, "n 3"], b: Float[Array, "m 3"]) -> Float[Array, "n m"]:
    """Squared distances, computed from differences (exact for coincident points)."""
    d = a[:, None, :] - b[None, :, :]
    return jnp.sum(d * d, axis=-1)


def knn(queries: Float[Array, "q 3"], points: Float[Array, "n 3"], k: int, exclude_self: bool = False) -> Int[Array, "q k"]:
    """Indices of the k nearest ``points`` of each query, nearest first.

    With ``exclude_self`` (queries = points), a point is not its own neighbour (duplicates still are).
    """
    d = sq_dists(jax.lax.stop_gradient(queries), jax.lax.stop_gradient(points))
    if exclude_self:
        d = jnp.where(jnp.eye(d.shape[0], d.shape[1], dtype=bool), jnp.inf, d)
    _, idx = jax.lax.top_k(-d, k)
    return idx


def nearest(queries: Float[Array, "q 3"], points: Float[Array, "n 3"], chunk: int = 4096) -> Int[Array, " q"]:
    """Index of the nearest point of each query, in chunks of queries to bound memory."""
    queries, points = jax.lax.stop_gradient(queries), jax.lax.stop_gradient(points)
    q = queries.shape[0]
    if q <= chunk:
        return jnp.argmin(sq_dists(queries, points), axis=-1)
    pad = (-q) % chunk
    qp = jnp.concatenate([queries, jnp.broadcast_to(queries[:1], (pad, 3))]) if pad else queries
    out = jax.lax.map(lambda c: jnp.argmin(sq_dists(c, points), axis=-1), qp.reshape(-1, chunk, 3))
    return out.reshape(-1)[:q]


def farthest_point_sampling(points: Float[Array, "n 3"], m: int) -> Int[Array, " m"]:
    """Indices of m points by farthest-point sampling.

    Starts from the point farthest from the centroid, so the result does not depend on the order of
    the points and moves with rotations and translations of the cloud.
    """
    points = jax.lax.stop_gradient(points)
    c = jnp.mean(points, axis=0)
    start = jnp.argmax(jnp.sum((points - c) ** 2, axis=-1))

    def body(i, carry):
        idx, dmin = carry
        last = points[idx[i - 1]]
        dmin = jnp.minimum(dmin, jnp.sum((points - last) ** 2, axis=-1))
        return idx.at[i].set(jnp.argmax(dmin).astype(idx.dtype)), dmin

    idx0 = jnp.zeros((m,), jnp.int32).at[0].set(start.astype(jnp.int32))
    dmin0 = jnp.full(points.shape[:1], jnp.inf, points.dtype)
    idx, _ = jax.lax.fori_loop(1, m, body, (idx0, dmin0))
    return idx

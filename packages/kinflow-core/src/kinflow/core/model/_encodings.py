"""Scalar encodings of time and distance (bounded, so far-away grippers stay finite)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def sinusoidal(x: Float[Array, "*b"], n: int, max_freq: float) -> Float[Array, "*b n"]:
    """[sin(f_k x), cos(f_k x)] with n/2 frequencies geometric from 1 to ``max_freq``."""
    freqs = jnp.asarray(np.geomspace(1.0, max_freq, n // 2), x.dtype)
    a = x[..., None] * freqs
    return jnp.concatenate([jnp.sin(a), jnp.cos(a)], axis=-1)


def bessel(d: Float[Array, "*b"], n: int, cutoff: float) -> Float[Array, "*b n"]:
    """sin(kπ d / c) / d for k = 1..n, (kπ/c at d = 0), smoothly cut to 0 beyond c."""
    k = jnp.arange(1, n + 1, dtype=d.dtype)
    u = jnp.clip(d / cutoff, 0.0, 1.0)
    basis = (k * jnp.pi / cutoff) * jnp.sinc(k * u[..., None])
    cut = 0.5 * (jnp.cos(jnp.pi * u) + 1.0)
    return basis * cut[..., None] * jnp.sqrt(2.0 / cutoff)


def encode_distance(d: Float[Array, "*b"], cfg) -> Float[Array, "*b n"]:
    """The config's distance encoding (``dist_encoding``, ``dist_dim``, ``dist_freq``)."""
    if cfg.dist_encoding == "bessel":
        return bessel(d, cfg.dist_dim, cfg.bessel_cutoff)
    return sinusoidal(d, cfg.dist_dim, cfg.dist_freq)


def encode_time(t: Float[Array, "*b"], cfg) -> Float[Array, "*b n"]:
    return sinusoidal(t, cfg.time_dim, cfg.time_freq)

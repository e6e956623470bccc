"""Parameter initialisation without a compile per array shape.

Eager ``jax.random.normal`` compiles once per shape (≈ 0.1 s each, hundreds of shapes here), so
concrete keys seed NumPy instead; traced keys (initialisation under ``jit``) use ``jax.random``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def normal(key, shape: tuple[int, ...], std: float = 1.0) -> jax.Array:
    """Normal(0, std²) float32 array drawn deterministically from ``key``."""
    if isinstance(key, jax.core.Tracer):
        return std * jax.random.normal(key, shape)
    seed = np.asarray(jax.random.key_data(key)).ravel().astype(np.uint32)
    return jnp.asarray(np.random.default_rng(seed).standard_normal(shape) * std, jnp.float32)


def uniform(key, shape: tuple[int, ...], bound: float) -> jax.Array:
    """Uniform(−bound, bound) float32 array drawn deterministically from ``key``."""
    if isinstance(key, jax.core.Tracer):
        return jax.random.uniform(key, shape, minval=-bound, maxval=bound)
    seed = np.asarray(jax.random.key_data(key)).ravel().astype(np.uint32)
    return jnp.asarray(np.random.default_rng(seed).uniform(-bound, bound, shape), jnp.float32)


def zeros(shape: tuple[int, ...]) -> jax.Array:
    return jnp.asarray(np.zeros(shape, np.float32))


def ones(shape: tuple[int, ...]) -> jax.Array:
    return jnp.asarray(np.ones(shape, np.float32))


def split(key, n: int = 2):
    """``jax.random.split`` (one small compile per n)."""
    return jax.random.split(key, n)

"""The feature layout every block shares, as pure functions.

A feature is an ``e3nn.IrrepsArray`` of shape ``(..., C, (l_max+1)²)`` with irreps
``0e+1e+...+{l_max}e`` on the last axis and C channels before it. All irreps are *even*: the network
is SO(3)-equivariant, not O(3) — a left hand is not the mirror image of a right one, so reflection
equivariance would be wrong for grippers. ℓ=1 components are (x, y, z) (e3nn-jax's basis).
"""

from __future__ import annotations

import functools

import e3nn_jax as e3nn
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


@functools.lru_cache(maxsize=None)
def irreps(l_max: int) -> e3nn.Irreps:
    """``0e+1e+...+{l_max}e``."""
    return e3nn.Irreps("+".join(f"{l}e" for l in range(l_max + 1)))


def dim(l_max: int) -> int:
    return (l_max + 1) ** 2


@functools.lru_cache(maxsize=None)
def l_of_component(l_max: int) -> np.ndarray:
    """(dim,) the ℓ of each component (int32: cached index arrays must not change dtype with x64)."""
    return np.concatenate([np.full(2 * l + 1, l, dtype=np.int32) for l in range(l_max + 1)])


@functools.lru_cache(maxsize=None)
def l_one_hot(l_max: int) -> np.ndarray:
    """(dim, l_max+1) one-hot of each component's ℓ."""
    return np.eye(l_max + 1)[l_of_component(l_max)]


def const(a: np.ndarray, dtype) -> Float[Array, "..."]:
    """A cached NumPy table as a JAX array of ``dtype``.

    Always converted from a fresh copy: JAX caches the conversion of a NumPy array per object
    without regard to ``jax_enable_x64``, so a table first used in float32 would otherwise come
    back rounded to float32 in float64 code.
    """
    return jnp.asarray(np.array(a, dtype=jnp.dtype(dtype)))


def wrap(x: Float[Array, "*b c d"], l_max: int) -> e3nn.IrrepsArray:
    return e3nn.IrrepsArray(irreps(l_max), x)


def unwrap(x: e3nn.IrrepsArray, l_max: int, owner: str, channels: int | None = None) -> Float[Array, "*b c d"]:
    """The array of ``x``, after checking its irreps (and channel count) for ``owner``."""
    if not isinstance(x, e3nn.IrrepsArray):
        raise TypeError(f"{owner}: expected an e3nn.IrrepsArray, got {type(x).__name__}")
    if x.irreps != irreps(l_max):
        raise ValueError(f"{owner}: expected irreps {irreps(l_max)}, got {x.irreps}")
    if x.ndim < 2 or (channels is not None and x.shape[-2] != channels):
        raise ValueError(f"{owner}: expected shape (..., {channels if channels else 'C'}, {dim(l_max)}), got {x.shape}")
    return x.array


def per_l(w: Float[Array, "*b c l"], l_max: int) -> Float[Array, "*b c d"]:
    """Broadcast per-ℓ values to every component of that ℓ."""
    return w[..., l_of_component(l_max)]


def with_scalars(x: Float[Array, "*b c d"], s: Float[Array, "*b c"]) -> Float[Array, "*b c d"]:
    """``x`` with its ℓ=0 component replaced by ``s`` (a concatenation, not a scatter)."""
    return jnp.concatenate([jnp.broadcast_to(s[..., None], x.shape[:-1] + (1,)).astype(x.dtype), x[..., 1:]], axis=-1)


def add_scalars(x: Float[Array, "*b c d"], s: Float[Array, "*b c"]) -> Float[Array, "*b c d"]:
    """``x`` + ``s`` on the ℓ=0 component only."""
    e0 = np.zeros(x.shape[-1])
    e0[0] = 1.0
    return x + s[..., None] * jnp.asarray(e0, x.dtype)


def dot_l(x: Float[Array, "*b c d"], y: Float[Array, "*b c d"], l_max: int) -> Float[Array, "*b c l"]:
    """Channel-wise dot product within each ℓ (rotation invariant)."""
    return (x * y) @ const(l_one_hot(l_max), x.dtype)


def norm2_l(x: Float[Array, "*b c d"], l_max: int) -> Float[Array, "*b c l"]:
    return dot_l(x, x, l_max)


def linear_l(w: Float[Array, "l cin cout"], x: Float[Array, "*b cin d"], l_max: int) -> Float[Array, "*b cout d"]:
    """Channel mixing with one matrix per ℓ (the general equivariant linear map of this layout)."""
    return jnp.einsum("...ci,icd->...di", x, w[l_of_component(l_max)])


def safe_norm(r: Float[Array, "*b 3"]) -> tuple[Float[Array, "*b"], Float[Array, "*b 3"]]:
    """Length and unit direction of ``r``; both 0 (with finite gradients) where ``r`` = 0."""
    sq = jnp.sum(r * r, axis=-1)
    nz = sq > 0
    inv = 1.0 / jnp.sqrt(jnp.where(nz, sq, 1.0))
    n = jnp.where(nz, sq * inv, 0.0)
    return n, jnp.where(nz[..., None], r * inv[..., None], 0.0)


def spherical_harmonics(r: Float[Array, "*b 3"], l_max: int, eps: float) -> Float[Array, "*b d"]:
    """Y^ℓ of ``r / sqrt(|r|² + eps²)``: the unit-direction harmonics for |r| ≫ eps, fading to
    (1, 0, …) as r → 0 so that coincident points give a smooth, equivariant result."""
    d, _ = safe_norm(r)
    u = r / jnp.sqrt(d * d + eps * eps)[..., None]
    parity_odd = "+".join(f"{l}{'e' if l % 2 == 0 else 'o'}" for l in range(l_max + 1))
    return e3nn.spherical_harmonics(parity_odd, u, normalize=False, normalization="component").array


def envelope(d: Float[Array, "*b"], eps: float) -> Float[Array, "*b"]:
    """d² / (d² + eps²): 0 with zero slope at d = 0, ≈ 1 beyond eps."""
    return d * d / (d * d + eps * eps)

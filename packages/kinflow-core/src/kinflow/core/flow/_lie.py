"""SO(3) exponential / logarithm and geodesics in JAX (stable near 0 and π)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


def hat(w: Float[Array, "*b 3"]) -> Float[Array, "*b 3 3"]:
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


def so3_exp(w: Float[Array, "*b 3"]) -> Float[Array, "*b 3 3"]:
    """Rotation matrix of the rotation vector ``w`` (Rodrigues, Taylor-expanded near zero)."""
    th2 = jnp.sum(w * w, axis=-1)[..., None, None]
    small = th2 < 1e-8
    th2s = jnp.where(small, 1.0, th2)
    th = jnp.sqrt(th2s)
    a = jnp.where(small, 1.0 - th2 / 6.0, jnp.sin(th) / th)
    b = jnp.where(small, 0.5 - th2 / 24.0, (1.0 - jnp.cos(th)) / th2s)
    K = hat(w)
    eye = jnp.broadcast_to(jnp.eye(3, dtype=w.dtype), K.shape)
    return eye + a * K + b * (K @ K)


def so3_log(R: Float[Array, "*b 3 3"]) -> Float[Array, "*b 3"]:
    """Rotation vector of ``R`` with angle in [0, π]."""
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    c = jnp.clip((tr - 1.0) / 2.0, -1.0, 1.0)
    th = jnp.arccos(c)
    vee = jnp.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = jnp.sin(th)
    small = th < 1e-4
    near_pi = th > jnp.pi - 1e-3
    scale = jnp.where(small, 0.5 + th**2 / 12.0, th / (2.0 * jnp.where(small | near_pi, 1.0, s)))
    w_generic = scale[..., None] * vee
    # near π: axis from the largest diagonal of (R + I) / 2, sign from the antisymmetric part
    B = (R + jnp.swapaxes(R, -1, -2)) / 2.0 - c[..., None, None] * jnp.eye(3, dtype=R.dtype)
    diag = jnp.stack([B[..., 0, 0], B[..., 1, 1], B[..., 2, 2]], -1)
    k = jnp.argmax(diag, axis=-1)
    col = jnp.einsum("...ij,...j->...i", B, jax.nn.one_hot(k, 3, dtype=R.dtype))
    axis = col / jnp.sqrt(jnp.maximum(jnp.sum(col * col, -1, keepdims=True), 1e-30))
    sign = jnp.where(jnp.sum(axis * vee, -1, keepdims=True) < 0, -1.0, 1.0)
    w_pi = sign * axis * th[..., None]
    return jnp.where(near_pi[..., None], w_pi, w_generic)


def geodesic(R0: Float[Array, "*b 3 3"], R1: Float[Array, "*b 3 3"], t: Float[Array, "*b"]) -> Float[Array, "*b 3 3"]:
    """``R0 exp(t log(R0ᵀ R1))``: the geodesic from R0 (t = 0) to R1 (t = 1)."""
    w = so3_log(jnp.swapaxes(R0, -1, -2) @ R1)
    return R0 @ so3_exp(t[..., None] * w)


def random_rotation(key, shape=(), dtype=jnp.float32) -> Float[Array, "*shape 3 3"]:
    """Uniform rotations on SO(3) (normalised Gaussian quaternions)."""
    import jax

    from .._so3 import quat_wxyz_to_matrix

    q = jax.random.normal(key, tuple(shape) + (4,), dtype)
    return quat_wxyz_to_matrix(q)

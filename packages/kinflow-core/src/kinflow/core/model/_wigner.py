"""Wigner-D matrices from rotation matrices and the edge frames of the SO(2) convolution."""

from __future__ import annotations

import functools

import e3nn_jax as e3nn
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._irreps import const, safe_norm


@functools.lru_cache(maxsize=None)
def _cg_up(l: int) -> np.ndarray:
    """(3, 2l-1, 2l+1) isometric Clebsch–Gordan coupling 1 ⊗ (l-1) → l."""
    return np.sqrt(2 * l + 1) * np.asarray(e3nn.clebsch_gordan(1, l - 1, l), dtype=np.float64)


def wigner_d(R: Float[Array, "*b 3 3"], l_max: int) -> list[Float[Array, "*b _ _"]]:
    """Blocks D^ℓ(R), ℓ = 0..l_max, each (*b, 2ℓ+1, 2ℓ+1), in e3nn-jax's real basis.

    Polynomial in the entries of R (D¹ = R since the ℓ=1 basis is xyz; D^ℓ by coupling D¹ ⊗ D^{ℓ-1}
    with Clebsch–Gordan coefficients), so it is smooth everywhere, unlike an Euler-angle route.
    """
    Ds = [jnp.ones(R.shape[:-2] + (1, 1), R.dtype), R]
    for l in range(2, l_max + 1):
        C = const(_cg_up(l), R.dtype)
        Ds.append(jnp.einsum("abc,...ax,...by,xyd->...cd", C, R, Ds[-1], C))
    return Ds[: l_max + 1]


def rotate(x: Float[Array, "*b c d"], Ds: list[Float[Array, "*b _ _"]], transpose: bool = False) -> Float[Array, "*b c d"]:
    """Apply block-diagonal Wigner-D (leading dims of ``Ds`` broadcast against ``x`` without its C)."""
    out, o = [], 0
    for D in Ds:
        n = D.shape[-1]
        spec = "...ji,...cj->...ci" if transpose else "...ij,...cj->...ci"
        out.append(jnp.einsum(spec, D, x[..., o : o + n]))
        o += n
    return jnp.concatenate(out, axis=-1)


def edge_frame(r: Float[Array, "*b 3"]) -> Float[Array, "*b 3 3"]:
    """A rotation ``R_edge`` with ``R_edge @ r̂ = ŷ`` (e3nn's polar axis).

    The roll about r̂ is arbitrary (the SO(2) convolution commutes with it), so the helper axis may
    switch discontinuously. For r = 0 the result is finite but not a rotation; callers multiply such
    edges by an envelope that vanishes there.
    """
    _, u = safe_norm(r)
    ex = jnp.asarray([1.0, 0.0, 0.0], u.dtype)
    ez = jnp.asarray([0.0, 0.0, 1.0], u.dtype)
    helper = jnp.where((jnp.abs(u[..., 0]) < 0.7)[..., None], ex, ez)
    e1 = helper - jnp.sum(helper * u, -1, keepdims=True) * u
    _, e1 = safe_norm(e1)
    e3 = jnp.cross(e1, u)
    return jnp.stack([e1, u, e3], axis=-2)

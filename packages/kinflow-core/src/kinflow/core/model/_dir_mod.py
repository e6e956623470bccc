"""Directional modulation, the paper's Eq. 2: ⊕_ℓ MLP_ℓ(enc(s)) · Y^ℓ(r̂)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
from jaxtyping import Array, Float

from ._irreps import per_l, spherical_harmonics, wrap
from ._linear import MLP


def dir_mod(weights: Float[Array, "*b c l"], r: Float[Array, "*b 3"], l_max: int, eps: float) -> Float[Array, "*b c d"]:
    """Functional core: per-(channel, ℓ) weights times the harmonics of r (Y^ℓ(0) = 0 for ℓ > 0)."""
    return per_l(weights, l_max) * spherical_harmonics(r, l_max, eps)[..., None, :]


class DirMod(eqx.Module):
    """``dir_mod(r, s)``: C channels of Y^ℓ(r̂), each ℓ scaled by an MLP of the encoded scalars s.

    Args (call):
        r: (..., 3) relative position r_j − r_i.
        s: (..., n_scalars) already-encoded invariant scalars (distance, time, dot products, …).
    Returns:
        IrrepsArray (..., C, (l_max+1)²).
    """

    l_max: int = eqx.field(static=True)
    channels: int = eqx.field(static=True)
    eps: float = eqx.field(static=True)
    mlp: MLP

    def __init__(self, n_scalars: int, channels: int, l_max: int, hidden: int, eps: float = 1e-3, depth: int = 2, *, key):
        self.l_max, self.channels, self.eps = l_max, channels, eps
        self.mlp = MLP(n_scalars, channels * (l_max + 1), hidden, depth, key=key)

    def apply(self, r: Float[Array, "*b 3"], s: Float[Array, "*b n"]) -> Float[Array, "*b c d"]:
        w = self.mlp(s).reshape(s.shape[:-1] + (self.channels, self.l_max + 1))
        return dir_mod(w, r, self.l_max, self.eps)

    def __call__(self, r: Float[Array, "*b 3"], s: Float[Array, "*b n"]) -> e3nn.IrrepsArray:
        return wrap(self.apply(r, s), self.l_max)

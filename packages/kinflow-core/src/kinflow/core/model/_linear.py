"""Equivariant linear map and a scalar MLP (equinox adapters over ``_irreps.linear_l``)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._irreps import linear_l, unwrap, wrap


class EquivLinear(eqx.Module):
    """Per-ℓ channel mixing ``(..., C_in, dim) → (..., C_out, dim)``, bias on ℓ=0 only."""

    l_max: int = eqx.field(static=True)
    c_in: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    weight: Float[Array, "l cin cout"]
    bias: Float[Array, " cout"]

    def __init__(self, c_in: int, c_out: int, l_max: int, *, bias: bool = True, key):
        self.l_max, self.c_in, self.c_out = l_max, c_in, c_out
        self.weight = jax.random.normal(key, (l_max + 1, c_in, c_out)) / jnp.sqrt(c_in)
        self.bias = jnp.zeros((c_out,)) if bias else jnp.zeros((0,))

    def apply(self, x: Float[Array, "*b cin d"]) -> Float[Array, "*b cout d"]:
        """The same map on a raw array of this layout."""
        y = linear_l(self.weight.astype(x.dtype), x, self.l_max)
        if self.bias.shape[0]:
            y = y.at[..., 0].add(self.bias.astype(x.dtype))
        return y

    def __call__(self, x: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "EquivLinear", self.c_in)), self.l_max)


class MLP(eqx.Module):
    """Scalar MLP with SiLU, for invariant inputs only (last axis = features)."""

    layers: tuple[eqx.nn.Linear, ...]

    def __init__(self, d_in: int, d_out: int, hidden: int, depth: int = 2, *, key):
        sizes = [d_in] + [hidden] * (depth - 1) + [d_out]
        keys = jax.random.split(key, len(sizes) - 1)
        self.layers = tuple(eqx.nn.Linear(a, b, key=k) for a, b, k in zip(sizes, sizes[1:], keys))

    def __call__(self, x: Float[Array, "*b din"]) -> Float[Array, "*b dout"]:
        for i, lin in enumerate(self.layers):
            x = x @ lin.weight.T.astype(x.dtype) + lin.bias.astype(x.dtype)
            if i < len(self.layers) - 1:
                x = jax.nn.silu(x)
        return x

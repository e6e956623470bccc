"""Equivariant linear map and a scalar MLP (equinox adapters over ``_irreps.linear_l``)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._irreps import add_scalars, linear_l, unwrap, wrap


class EquivLinear(eqx.Module):
    """Per-ℓ channel mixing ``(..., C_in, dim) → (..., C_out, dim)``, bias on ℓ=0 only."""

    l_max: int = eqx.field(static=True)
    c_in: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    weight: Float[Array, "l cin cout"]
    bias: Float[Array, " cout"]

    def __init__(self, c_in: int, c_out: int, l_max: int, *, bias: bool = True, key):
        self.l_max, self.c_in, self.c_out = l_max, c_in, c_out
        self.weight = init.normal(key, (l_max + 1, c_in, c_out), 1 / np.sqrt(c_in))
        self.bias = init.zeros((c_out,) if bias else (0,))

    def apply(self, x: Float[Array, "*b cin d"]) -> Float[Array, "*b cout d"]:
        """The same map on a raw array of this layout."""
        y = linear_l(self.weight.astype(x.dtype), x, self.l_max)
        if self.bias.shape[0]:
            y = add_scalars(y, self.bias.astype(x.dtype))
        return y

    def __call__(self, x: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "EquivLinear", self.c_in)), self.l_max)


class MLP(eqx.Module):
    """Scalar MLP with SiLU, for invariant inputs only (last axis = features)."""

    weights: list  # per layer: (d_in, d_out)
    biases: list  # per layer: (d_out,)

    def __init__(self, d_in: int, d_out: int, hidden: int, depth: int = 2, *, key):
        sizes = [d_in] + [hidden] * (depth - 1) + [d_out]
        keys = init.split(key, 2 * (len(sizes) - 1))
        # equinox's / PyTorch's default: U(±1/√fan_in) for weights and biases
        self.weights = [init.uniform(k, (a, b), 1 / np.sqrt(a)) for a, b, k in zip(sizes, sizes[1:], keys[::2])]
        self.biases = [init.uniform(k, (b,), 1 / np.sqrt(a)) for a, b, k in zip(sizes, sizes[1:], keys[1::2])]

    def __call__(self, x: Float[Array, "*b din"], hidden_bias: Float[Array, "*b h"] | None = None) -> Float[Array, "*b dout"]:
        """``hidden_bias`` (broadcast) is added after the first layer: a cheap way to condition
        many rows on one vector (e.g. every edge of a grasp on its time)."""
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w.astype(x.dtype) + b.astype(x.dtype)
            if i == 0 and hidden_bias is not None:
                x = x + hidden_bias
            if i < len(self.weights) - 1:
                x = jax.nn.silu(x)
        return x

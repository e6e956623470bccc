"""Fully connected tensor product: e3nn's tensor product of two linearly mixed inputs, then a
linear map over all paths and channels (applied per query only, so its cost stays small)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._irreps import irreps, unwrap, wrap
from ._linear import EquivLinear


def _paths(l_max: int) -> list[int]:
    """Number of ℓ_1 ⊗ ℓ_2 → ℓ paths for each output ℓ ≤ l_max (inputs ℓ ≤ l_max)."""
    return [sum(1 for a in range(l_max + 1) for b in range(l_max + 1) if abs(a - b) <= l <= a + b) for l in range(l_max + 1)]


class FCTP(eqx.Module):
    """``FCTP(x, y)``: x, y (..., C_x|C_y, dim) → (..., C_out, dim).

    x and y are mixed to ``tp_channels`` each, coupled channel-wise by every Clebsch–Gordan path
    ℓ₁ ⊗ ℓ₂ → ℓ ≤ l_max (``e3nn.tensor_product``), and the paths × channels of each ℓ are mixed by
    a learned matrix.
    """

    l_max: int = eqx.field(static=True)
    c_x: int = eqx.field(static=True)
    c_y: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    lin_x: EquivLinear
    lin_y: EquivLinear
    weights: list  # per ℓ: (tp_channels · paths_ℓ, C_out)

    def __init__(self, c_x: int, c_y: int, c_out: int, tp_channels: int, l_max: int, *, key):
        self.l_max, self.c_x, self.c_y, self.c_out = l_max, c_x, c_y, c_out
        kx, ky, kw = jax.random.split(key, 3)
        self.lin_x = EquivLinear(c_x, tp_channels, l_max, key=kx)
        self.lin_y = EquivLinear(c_y, tp_channels, l_max, key=ky)
        ks = jax.random.split(kw, l_max + 1)
        self.weights = [
            jax.random.normal(k, (tp_channels * p, c_out)) / np.sqrt(tp_channels * p) for k, p in zip(ks, _paths(l_max))
        ]

    def apply(self, x: Float[Array, "*b cx d"], y: Float[Array, "*b cy d"]) -> Float[Array, "*b co d"]:
        a = wrap(self.lin_x.apply(x), self.l_max)
        b = wrap(self.lin_y.apply(y), self.l_max)
        tp = e3nn.tensor_product(a, b, filter_ir_out=irreps(self.l_max)).regroup()
        out = []
        for (mul, ir), chunk, w in zip(tp.irreps, tp.chunks, self.weights):
            assert ir.l == len(out) and mul * a.shape[-2] == w.shape[0], "FCTP: unexpected path layout"
            c = chunk.reshape(chunk.shape[:-3] + (-1, 2 * ir.l + 1))  # (*b, tp_channels·paths, 2ℓ+1)
            out.append(jnp.einsum("...pi,po->...oi", c, w.astype(c.dtype)))
        return jnp.concatenate(out, axis=-1)

    def __call__(self, x: e3nn.IrrepsArray, y: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        xa = unwrap(x, self.l_max, "FCTP", self.c_x)
        ya = unwrap(y, self.l_max, "FCTP", self.c_y)
        return wrap(self.apply(xa, ya), self.l_max)

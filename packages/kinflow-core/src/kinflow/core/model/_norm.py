"""Equivariant layer norm, gated nonlinearity and FiLM (time conditioning)."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._irreps import add_scalars, norm2_l, per_l, unwrap, with_scalars, wrap
from ._linear import MLP, EquivLinear


class EquivLayerNorm(eqx.Module):
    """ℓ=0: standard layer norm over channels; ℓ>0: divide by the RMS norm over channels of that ℓ.

    Learnable scale per (channel, ℓ) and bias on ℓ=0; rotations commute with it.
    """

    l_max: int = eqx.field(static=True)
    channels: int = eqx.field(static=True)
    eps: float = eqx.field(static=True)
    scale: Float[Array, "c l"]
    bias: Float[Array, " c"]

    def __init__(self, channels: int, l_max: int, eps: float = 1e-6):
        self.l_max, self.channels, self.eps = l_max, channels, eps
        self.scale = init.ones((channels, l_max + 1))
        self.bias = init.zeros((channels,))

    def apply(self, x: Float[Array, "*b c d"]) -> Float[Array, "*b c d"]:
        dt = x.dtype
        x0 = x[..., 0]
        x0 = x0 - jnp.mean(x0, axis=-1, keepdims=True)
        x0 = x0 / jnp.sqrt(jnp.mean(x0 * x0, axis=-1, keepdims=True) + self.eps)
        dims = jnp.asarray([2 * l + 1 for l in range(self.l_max + 1)], dt)
        ms = jnp.mean(norm2_l(x, self.l_max), axis=-2, keepdims=True) / dims  # (*b, 1, l)
        y = x / per_l(jnp.sqrt(ms + self.eps), self.l_max)
        y = with_scalars(y, x0) * per_l(self.scale.astype(dt), self.l_max)
        return add_scalars(y, self.bias.astype(dt))

    def __call__(self, x: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "EquivLayerNorm", self.channels)), self.l_max)


class Gate(eqx.Module):
    """Gated nonlinearity: SiLU on ℓ=0; each ℓ>0 channel scaled by a sigmoid of a linear map of the scalars."""

    l_max: int = eqx.field(static=True)
    channels: int = eqx.field(static=True)
    weight: Float[Array, "c cl"]
    bias: Float[Array, " cl"]

    def __init__(self, channels: int, l_max: int, *, key):
        self.l_max, self.channels = l_max, channels
        self.weight = init.normal(key, (channels, channels * l_max), 1 / np.sqrt(channels))
        self.bias = init.zeros((channels * l_max,))

    def apply(self, x: Float[Array, "*b c d"]) -> Float[Array, "*b c d"]:
        dt = x.dtype
        s = x[..., 0]
        g = jax.nn.sigmoid(s @ self.weight.astype(dt) + self.bias.astype(dt))
        g = jnp.swapaxes(g.reshape(s.shape[:-1] + (self.l_max, self.channels)), -1, -2)  # (*b, c, l_max)
        factor = jnp.concatenate([jnp.ones_like(s)[..., None], g], axis=-1)
        return with_scalars(x * per_l(factor, self.l_max), jax.nn.silu(s))

    def __call__(self, x: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "Gate", self.channels)), self.l_max)


class EquivFiLM(eqx.Module):
    """FiLM on a conditioning vector (e.g. the time encoding): ℓ=0 → x·(1+γ₀)+β, ℓ>0 → x·(1+γ_ℓ)."""

    l_max: int = eqx.field(static=True)
    channels: int = eqx.field(static=True)
    mlp: MLP

    def __init__(self, channels: int, l_max: int, n_cond: int, hidden: int, depth: int = 2, *, key):
        self.l_max, self.channels = l_max, channels
        self.mlp = MLP(n_cond, channels * (l_max + 2), hidden, depth, key=key)

    def apply(self, x: Float[Array, "*b c d"], cond: Float[Array, "*b n"]) -> Float[Array, "*b c d"]:
        """``cond``'s leading dims broadcast against ``x``'s without (C, dim)."""
        p = self.mlp(cond).reshape(cond.shape[:-1] + (self.channels, self.l_max + 2))
        gamma, beta = p[..., : self.l_max + 1], p[..., self.l_max + 1]
        y = x * (1.0 + per_l(gamma, self.l_max))
        return add_scalars(y, beta)

    def __call__(self, x: e3nn.IrrepsArray, cond: Float[Array, "*b n"]) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "EquivFiLM", self.channels), cond), self.l_max)


class FeedForward(eqx.Module):
    """EquivLinear → Gate → EquivLinear."""

    lin1: EquivLinear
    gate: Gate
    lin2: EquivLinear

    def __init__(self, channels: int, hidden: int, l_max: int, *, key):
        k1, k2, k3 = init.split(key, 3)
        self.lin1 = EquivLinear(channels, hidden, l_max, key=k1)
        self.gate = Gate(hidden, l_max, key=k2)
        self.lin2 = EquivLinear(hidden, channels, l_max, key=k3)

    def apply(self, x: Float[Array, "*b c d"]) -> Float[Array, "*b c d"]:
        return self.lin2.apply(self.gate.apply(self.lin1.apply(x)))

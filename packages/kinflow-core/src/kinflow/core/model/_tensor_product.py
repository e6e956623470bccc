"""Fully connected tensor product: e3nn's tensor product of two linearly mixed inputs, then a
linear map over all paths and channel pairs (applied per query only, so its cost stays small).

The coupling is ``e3nn.tensor_product`` exactly, evaluated once on basis vectors into a dense
(dim, dim, paths) coefficient tensor (it is bilinear), so the traced graph is one einsum instead
of one small op per path.
"""

from __future__ import annotations

import functools

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._irreps import const, irreps, unwrap, wrap
from ._linear import EquivLinear


@functools.lru_cache(maxsize=None)
def coupling(l_max: int) -> tuple[np.ndarray, e3nn.Irreps]:
    """Dense coefficients C (dim, dim, n) with e3nn.tensor_product(x, y) = Σ_ij x_i y_j C_ij·, and the
    (regrouped) output irreps, e.g. ``3x0e+6x1e+6x2e`` for l_max = 2."""
    # computed in float64 whatever mode the first caller runs in (the table is cached)
    with jax.enable_x64(True), jax.ensure_compile_time_eval():
        ir = irreps(l_max)
        eye = np.eye(ir.dim)
        x = e3nn.IrrepsArray(ir, jnp.asarray(eye[:, None, :], jnp.float64))
        y = e3nn.IrrepsArray(ir, jnp.asarray(eye[None, :, :], jnp.float64))
        tp = e3nn.tensor_product(x, y, filter_ir_out=ir).regroup()
        return np.asarray(tp.array, np.float64), tp.irreps


def tensor_product(
    a: Float[Array, "*b c d"], b: Float[Array, "*b c2 d"], l_max: int, full: bool = False
) -> list[Float[Array, "*b _ _"]]:
    """e3nn tensor product → per output ℓ an array (*b, pairs · paths_ℓ, 2ℓ+1).

    ``full``: every channel u of ``a`` with every channel v of ``b`` (pairs = c · c2, u major);
    otherwise channel-wise (c = c2, pairs = c).
    """
    C, out_irreps = coupling(l_max)
    if full:
        ac = jnp.einsum("...ui,ijk->...ujk", a, const(C, a.dtype))
        tp = jnp.einsum("...ujk,...vj->...uvk", ac, b)
        tp = tp.reshape(tp.shape[:-3] + (-1, tp.shape[-1]))
    else:
        tp = jnp.einsum("...ci,...cj,ijk->...ck", a, b, const(C, a.dtype))
    out, o = [], 0
    for mul, ir in out_irreps:
        n = mul * ir.dim
        chunk = tp[..., o : o + n].reshape(tp.shape[:-1] + (mul, ir.dim))
        out.append(chunk.reshape(tp.shape[:-2] + (-1, ir.dim)))
        o += n
    return out


def _paths(l_max: int) -> list[int]:
    """Number of ℓ_1 ⊗ ℓ_2 → ℓ paths for each output ℓ ≤ l_max (inputs ℓ ≤ l_max)."""
    return [sum(1 for a in range(l_max + 1) for b in range(l_max + 1) if abs(a - b) <= l <= a + b) for l in range(l_max + 1)]


class FCTP(eqx.Module):
    """``FCTP(x, y)``: x, y (..., C_x|C_y, dim) → (..., C_out, dim).

    x and y are mixed to ``tp_channels`` each and coupled by every Clebsch–Gordan path
    ℓ₁ ⊗ ℓ₂ → ℓ ≤ l_max (``e3nn.tensor_product``). ``mode="full"`` (default) couples every channel
    u of x with every channel v of y and gives each (u, v, path, output channel w) its own weight —
    e3nn's fully connected ("uvw") tensor product of the mixed inputs. ``mode="channelwise"``
    couples channel u with channel u only ("uuw"): tp_channels times fewer products and weights.
    """

    l_max: int = eqx.field(static=True)
    c_x: int = eqx.field(static=True)
    c_y: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    full: bool = eqx.field(static=True)
    lin_x: EquivLinear
    lin_y: EquivLinear
    weights: list  # per ℓ: (pairs · paths_ℓ, C_out), pairs = tp_channels² (full) or tp_channels

    def __init__(self, c_x: int, c_y: int, c_out: int, tp_channels: int, l_max: int, mode: str = "full", *, key):
        if mode not in ("full", "channelwise"):
            raise ValueError(f"FCTP: mode must be 'full' or 'channelwise', got {mode!r}")
        self.l_max, self.c_x, self.c_y, self.c_out, self.full = l_max, c_x, c_y, c_out, mode == "full"
        kx, ky, kw = init.split(key, 3)
        self.lin_x = EquivLinear(c_x, tp_channels, l_max, key=kx)
        self.lin_y = EquivLinear(c_y, tp_channels, l_max, key=ky)
        ks = init.split(kw, l_max + 1)
        pairs = tp_channels * tp_channels if self.full else tp_channels
        self.weights = [init.normal(k, (pairs * p, c_out), 1 / np.sqrt(pairs * p)) for k, p in zip(ks, _paths(l_max))]

    def apply(self, x: Float[Array, "*b cx d"], y: Float[Array, "*b cy d"]) -> Float[Array, "*b co d"]:
        paths = tensor_product(self.lin_x.apply(x), self.lin_y.apply(y), self.l_max, self.full)
        out = []
        for c, w in zip(paths, self.weights):  # c: (*b, tp_channels · paths_ℓ, 2ℓ+1)
            assert c.shape[-2] == w.shape[0], "FCTP: unexpected path layout"
            out.append(jnp.einsum("...pi,po->...oi", c, w.astype(c.dtype)))
        return jnp.concatenate(out, axis=-1)

    def __call__(self, x: e3nn.IrrepsArray, y: e3nn.IrrepsArray) -> e3nn.IrrepsArray:
        xa = unwrap(x, self.l_max, "FCTP", self.c_x)
        ya = unwrap(y, self.l_max, "FCTP", self.c_y)
        return wrap(self.apply(xa, ya), self.l_max)

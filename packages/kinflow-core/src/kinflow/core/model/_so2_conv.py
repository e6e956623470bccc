"""SO(2)-equivariant edge convolution (eSCN, Passaro & Zitnick 2023): the sparse directional
tensor product of the paper.

Features are rotated by Wigner-D into a frame where the edge points along ŷ (e3nn's polar axis).
There a rotation about the edge acts on the coefficients of each |m| as a planar rotation by mθ, so
the most general equivariant map is a complex-linear map per m (mixing ℓ ≥ |m|); orders |m| > m_max
are dropped. The result is rotated back.
"""

from __future__ import annotations

import dataclasses
import functools

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _init as init
from ._irreps import envelope, per_l, safe_norm, unwrap, wrap
from ._wigner import edge_frame, wigner_d


@dataclasses.dataclass(frozen=True)
class _M:
    zero: np.ndarray  # (l_max+1,) component of (ℓ, m=0), ℓ = 0..l_max
    minus: tuple[np.ndarray, ...]  # per m = 1..m_max: components (ℓ, -m), ℓ = m..l_max
    plus: tuple[np.ndarray, ...]  # … and (ℓ, +m)
    sign: np.ndarray  # (dim,) ±1 so that every (−m, +m) pair turns the same way about ŷ
    order: np.ndarray  # (n_kept,) the "m-ordered" layout: zero, then per m its minus then plus comps


@functools.lru_cache(maxsize=None)
def so2_index(l_max: int, m_max: int) -> _M:
    """Component bookkeeping of the m-wise maps (checked against the Wigner-D of a rotation about ŷ)."""
    c, s = np.cos(0.1), np.sin(0.1)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    with jax.ensure_compile_time_eval():
        Ds = [np.asarray(D) for D in wigner_d(jnp.asarray(Ry, jnp.float32), l_max)]
    sign = np.ones((l_max + 1) ** 2)
    for l in range(1, l_max + 1):
        o = l * l
        assert abs(Ds[l][l, l] - 1) < 1e-5, "so2_index: (ℓ, m=0) is not invariant about ŷ"
        for m in range(1, l + 1):
            sin_m = Ds[l][l - m, l + m]  # ≈ ±sin(0.1 m)
            assert abs(abs(sin_m) - np.sin(0.1 * m)) < 1e-5, "so2_index: unexpected Wigner-D layout"
            sign[o + l + m] = np.sign(sin_m)
    i32 = np.int32  # cached index arrays: a fixed dtype, whatever jax_enable_x64 says
    zero = np.array([l * l + l for l in range(l_max + 1)], i32)
    minus = tuple(np.array([l * l + l - m for l in range(m, l_max + 1)], i32) for m in range(1, m_max + 1))
    plus = tuple(np.array([l * l + l + m for l in range(m, l_max + 1)], i32) for m in range(1, m_max + 1))
    order = np.concatenate([zero, *[np.concatenate([a, b]) for a, b in zip(minus, plus)]]).astype(i32)
    return _M(zero, minus, plus, sign, order)


def edge_rotation(r: Float[Array, "*b 3"], l_max: int, m_max: int) -> Float[Array, "*b k d"]:
    """Rows of D(R_edge) (block-diagonal, sign-adjusted) in the m-ordered layout: x_m = M x, and
    Mᵀ y_m rotates back. Components with |m| > m_max are left out (k = n_kept)."""
    ix = so2_index(l_max, m_max)
    Ds = wigner_d(edge_frame(r), l_max)
    d = (l_max + 1) ** 2
    rows = [jnp.pad(D, [(0, 0)] * (D.ndim - 1) + [(l * l, d - (l + 1) ** 2)]) for l, D in enumerate(Ds)]
    full = jnp.concatenate(rows, axis=-2)  # (*b, d, d) block diagonal
    return full[..., ix.order, :] * jnp.asarray(ix.sign[ix.order], r.dtype)[:, None]


def _complex_block(w_re: Float[Array, "i o"], w_im: Float[Array, "i o"], c_in: int, c_out: int, n: int):
    """One real matrix acting on [minus | plus] per channel as the complex map w_re + i w_im."""
    a = w_re.reshape(c_in, n, c_out, n)
    b = w_im.reshape(c_in, n, c_out, n)
    W = jnp.stack([jnp.stack([a, b], axis=3), jnp.stack([-b, a], axis=3)], axis=1)  # (ci, s_in, n, co, s_out, n)
    return W.reshape(c_in * 2 * n, c_out * 2 * n)


def so2_linear(
    x: Float[Array, "*b cin k"], w0: Float[Array, "i o"], w_re: list, w_im: list, l_max: int, m_max: int, c_out: int
) -> Float[Array, "*b cout k"]:
    """Functional core: the m-wise maps on features in the edge frame and the m-ordered layout."""
    c_in = x.shape[-2]
    lead = x.shape[:-2]
    n0 = l_max + 1
    out = [(x[..., :n0].reshape(lead + (-1,)) @ w0).reshape(lead + (c_out, n0))]
    o = n0
    for mi in range(m_max):
        n = l_max - mi  # ℓ = m..l_max
        blk = x[..., o : o + 2 * n].reshape(lead + (-1,))
        out.append((blk @ _complex_block(w_re[mi], w_im[mi], c_in, c_out, n)).reshape(lead + (c_out, 2 * n)))
        o += 2 * n
    return jnp.concatenate(out, axis=-1)


class SO2Conv(eqx.Module):
    """Edge convolution of neighbour features along an edge vector.

    Args (call):
        x: IrrepsArray (..., C_in, dim) features of the sending node.
        r: (..., 3) edge vector (sender − receiver).
        gate: optional (..., C_in, l_max+1) invariant per-edge modulation of the input.
    Returns:
        IrrepsArray (..., C_out, dim); zero for edges shorter than ``eps`` (no direction).
    """

    l_max: int = eqx.field(static=True)
    m_max: int = eqx.field(static=True)
    c_in: int = eqx.field(static=True)
    c_out: int = eqx.field(static=True)
    eps: float = eqx.field(static=True)
    w0: Float[Array, "i o"]  # ((l_max+1)·C_in, (l_max+1)·C_out)
    w_re: list  # per m ≥ 1: ((l_max−m+1)·C_in, (l_max−m+1)·C_out)
    w_im: list

    def __init__(self, c_in: int, c_out: int, l_max: int, m_max: int, eps: float = 1e-3, *, key):
        self.l_max, self.m_max, self.c_in, self.c_out, self.eps = l_max, m_max, c_in, c_out, eps
        keys = init.split(key, 2 * m_max + 1)
        n0 = l_max + 1
        self.w0 = init.normal(keys[0], (n0 * c_in, n0 * c_out), 1 / np.sqrt(n0 * c_in))
        self.w_re, self.w_im = [], []
        for m in range(1, m_max + 1):
            n = l_max - m + 1
            scale = 1.0 / np.sqrt(2 * n * c_in)
            self.w_re.append(init.normal(keys[2 * m - 1], (n * c_in, n * c_out), scale))
            self.w_im.append(init.normal(keys[2 * m], (n * c_in, n * c_out), scale))

    def apply(self, x: Float[Array, "*b cin d"], r: Float[Array, "*b 3"], gate=None) -> Float[Array, "*b cout d"]:
        dt = x.dtype
        d, _ = safe_norm(r)
        M = edge_rotation(r, self.l_max, self.m_max)  # (*b, k, dim)
        if gate is not None:
            x = x * per_l(gate, self.l_max)  # per (channel, ℓ): commutes with the rotation
        xe = jnp.einsum("...kj,...cj->...ck", M, x)
        ye = so2_linear(
            xe, self.w0.astype(dt), [w.astype(dt) for w in self.w_re], [w.astype(dt) for w in self.w_im],
            self.l_max, self.m_max, self.c_out,
        )
        y = jnp.einsum("...kj,...ck->...cj", M * envelope(d, self.eps)[..., None, None], ye)
        return y

    def __call__(self, x: e3nn.IrrepsArray, r: Float[Array, "*b 3"], gate=None) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "SO2Conv", self.c_in), r, gate), self.l_max)

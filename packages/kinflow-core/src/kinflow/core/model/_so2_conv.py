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

from ._irreps import envelope, per_l, safe_norm, unwrap, wrap
from ._wigner import edge_frame, rotate, wigner_d


@dataclasses.dataclass(frozen=True)
class _M:
    zero: np.ndarray  # (l_max+1,) component of (ℓ, m=0), ℓ = 0..l_max
    minus: tuple[np.ndarray, ...]  # per m = 1..m_max: components (ℓ, -m), ℓ = m..l_max
    plus: tuple[np.ndarray, ...]  # … and (ℓ, +m)
    sign: np.ndarray  # (dim,) ±1 so that every (−m, +m) pair turns the same way about ŷ
    gather: np.ndarray  # (dim,) position of each component in the concatenated m-blocks (n_kept = zero)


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
    zero = np.array([l * l + l for l in range(l_max + 1)])
    minus = tuple(np.array([l * l + l - m for l in range(m, l_max + 1)]) for m in range(1, m_max + 1))
    plus = tuple(np.array([l * l + l + m for l in range(m, l_max + 1)]) for m in range(1, m_max + 1))
    order = np.concatenate([zero, *[np.concatenate([a, b]) for a, b in zip(minus, plus)]])
    gather = np.full((l_max + 1) ** 2, len(order))
    gather[order] = np.arange(len(order))
    return _M(zero, minus, plus, sign, gather)


def so2_linear(
    x: Float[Array, "*b cin d"], w0: Float[Array, "i o"], w_re: list, w_im: list, l_max: int, m_max: int, c_out: int
) -> Float[Array, "*b cout d"]:
    """Functional core: the m-wise maps on features already in the edge frame."""
    ix = so2_index(l_max, m_max)
    lead = x.shape[:-1]

    def flat(idx):
        return x[..., idx].reshape(x.shape[:-2] + (-1,))

    def unflat(y, n):
        return y.reshape(lead[:-1] + (c_out, n))

    blocks = [unflat(flat(ix.zero) @ w0, len(ix.zero))]
    for mi, (a_idx, b_idx) in enumerate(zip(ix.minus, ix.plus)):
        a, b = flat(a_idx), flat(b_idx)
        wr, wi = w_re[mi], w_im[mi]
        n = len(a_idx)
        blocks.append(unflat(a @ wr - b @ wi, n))
        blocks.append(unflat(b @ wr + a @ wi, n))
    y = jnp.concatenate(blocks + [jnp.zeros(lead[:-1] + (c_out, 1), x.dtype)], axis=-1)
    return y[..., ix.gather]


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

    def __init__(self, c_in: int, c_out: int, l_max: int, m_max: int, eps: float = 1e-4, *, key):
        self.l_max, self.m_max, self.c_in, self.c_out, self.eps = l_max, m_max, c_in, c_out, eps
        keys = jax.random.split(key, 2 * m_max + 1)
        n0 = l_max + 1
        self.w0 = jax.random.normal(keys[0], (n0 * c_in, n0 * c_out)) / np.sqrt(n0 * c_in)
        self.w_re, self.w_im = [], []
        for m in range(1, m_max + 1):
            n = l_max - m + 1
            scale = 1.0 / np.sqrt(2 * n * c_in)
            self.w_re.append(jax.random.normal(keys[2 * m - 1], (n * c_in, n * c_out)) * scale)
            self.w_im.append(jax.random.normal(keys[2 * m], (n * c_in, n * c_out)) * scale)

    def apply(self, x: Float[Array, "*b cin d"], r: Float[Array, "*b 3"], gate=None) -> Float[Array, "*b cout d"]:
        dt = x.dtype
        ix = so2_index(self.l_max, self.m_max)
        d, _ = safe_norm(r)
        Ds = wigner_d(edge_frame(r), self.l_max)
        sign = jnp.asarray(ix.sign, dt)
        xe = rotate(x, Ds) * sign
        if gate is not None:
            xe = xe * per_l(gate, self.l_max)
        ye = so2_linear(
            xe, self.w0.astype(dt), [w.astype(dt) for w in self.w_re], [w.astype(dt) for w in self.w_im],
            self.l_max, self.m_max, self.c_out,
        )
        y = rotate(ye * sign, Ds, transpose=True)
        return y * envelope(d, self.eps)[..., None, None]

    def __call__(self, x: e3nn.IrrepsArray, r: Float[Array, "*b 3"], gate=None) -> e3nn.IrrepsArray:
        return wrap(self.apply(unwrap(x, self.l_max, "SO2Conv", self.c_in), r, gate), self.l_max)

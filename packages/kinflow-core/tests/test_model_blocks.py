"""Per-block checks of kinflow.core.model: equivariance under random rotations (float64), the
layout conventions, degenerate inputs, and the graph utilities against NumPy references."""

from __future__ import annotations

import e3nn_jax as e3nn
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from kinflow.core._so3 import random_rotation_np
from kinflow.core.model import (
    FCTP,
    DirMod,
    EquivFiLM,
    EquivLayerNorm,
    EquivLinear,
    FlowNetConfig,
    Gate,
    SO2Conv,
    attend,
    attend_segments,
    bessel,
    edge_frame,
    farthest_point_sampling,
    knn,
    nearest,
    rotate,
    segment_softmax,
    sinusoidal,
    spherical_harmonics,
    wigner_d,
)
from kinflow.core.model._so2_conv import so2_index

L = 2
DIM = (L + 1) ** 2
TOL64 = 1e-10


@pytest.fixture(autouse=True)
def _x64():
    with jax.enable_x64(True):
        yield


def _rng(seed=0):
    return np.random.default_rng(seed)


def _feat(rng, *shape):
    return jnp.asarray(rng.normal(size=shape + (DIM,)))


def _D(R):
    return wigner_d(jnp.asarray(R), L)


def _rel(a, b):
    return float(jnp.linalg.norm(a - b) / max(float(jnp.linalg.norm(b)), 1e-300))


def _to64(m):
    return jax.tree.map(lambda a: a.astype(jnp.float64) if isinstance(a, jax.Array) and jnp.issubdtype(a.dtype, jnp.floating) else a, m)


# ------------------------------------------------------------------ Wigner-D, harmonics, frames
def test_wigner_d_matches_e3nn_and_is_a_representation():
    rng = _rng()
    R1, R2 = random_rotation_np(rng), random_rotation_np(rng)
    for l, D in enumerate(wigner_d(jnp.asarray(R1), 3)):
        assert np.allclose(D, e3nn.Irrep(l, 1).D_from_matrix(jnp.asarray(R1)), atol=1e-12)
        assert np.allclose(D @ D.T, np.eye(2 * l + 1), atol=1e-12)
    for D12, D1, D2 in zip(wigner_d(jnp.asarray(R1 @ R2), 3), wigner_d(jnp.asarray(R1), 3), wigner_d(jnp.asarray(R2), 3)):
        assert np.allclose(D12, D1 @ D2, atol=1e-12)


def test_spherical_harmonics_rotate_and_vanish_at_zero():
    rng = _rng(1)
    r = jnp.asarray(rng.normal(size=(20, 3)))
    R = random_rotation_np(rng)
    Y, Yr = spherical_harmonics(r, L, 1e-3), spherical_harmonics(r @ R.T, L, 1e-3)
    assert _rel(rotate(Y[:, None], _D(R))[:, 0], Yr) < TOL64
    assert np.allclose(spherical_harmonics(jnp.zeros(3), L, 1e-3), np.eye(DIM)[0])
    # ℓ=1 is (x, y, z) · √3 for unit vectors far above eps
    u = np.array([0.3, -0.4, 0.5])
    u /= np.linalg.norm(u)
    assert np.allclose(spherical_harmonics(jnp.asarray(u * 5), L, 1e-3)[1:4], np.sqrt(3) * u, atol=1e-6)


def test_edge_frame_maps_edge_to_y_axis():
    rng = _rng(2)
    r = np.concatenate([rng.normal(size=(50, 3)), [[1, 0, 0], [0.7, 0.714, 0], [0, 0, -1], [0, -1, 0]]])
    F = np.asarray(edge_frame(jnp.asarray(r)))
    u = r / np.linalg.norm(r, axis=-1, keepdims=True)
    assert np.allclose(np.einsum("nij,nj->ni", F, u), [0, 1, 0], atol=1e-12)
    assert np.allclose(np.linalg.det(F), 1, atol=1e-12)
    assert np.isfinite(np.asarray(edge_frame(jnp.zeros(3)))).all()


def test_so2_layout_matches_rotations_about_y():
    ix = so2_index(L, L)
    a = 0.37
    Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    D = jax.scipy.linalg.block_diag(*_D(Ry)) * ix.sign[:, None] * ix.sign[None, :]
    for l in range(L + 1):
        assert np.isclose(D[ix.zero[l], ix.zero[l]], 1.0)
    for m, (minus, plus) in enumerate(zip(ix.minus, ix.plus), start=1):
        for i, j in zip(minus, plus):  # every (−m, +m) pair turns by m·a the same way
            assert np.allclose(D[np.ix_([i, j], [i, j])], [[np.cos(m * a), np.sin(m * a)], [-np.sin(m * a), np.cos(m * a)]])


# ------------------------------------------------------------------ equivariant blocks
def test_dir_mod_is_equivariant_and_finite_at_zero():
    rng = _rng(3)
    m = _to64(DirMod(4, 5, L, 16, key=jax.random.PRNGKey(0)))
    r = jnp.asarray(rng.normal(size=(7, 3)))
    s = jnp.asarray(rng.normal(size=(7, 4)))
    R = random_rotation_np(rng)
    f = eqx.filter_jit(m)
    out, out_r = f(r, s), f(r @ R.T, s)
    assert out.irreps == e3nn.Irreps("0e+1e+2e") and out.shape == (7, 5, DIM)
    assert _rel(rotate(out.array, _D(R)), out_r.array) < TOL64
    z = f(jnp.zeros((7, 3)), s).array
    assert np.isfinite(z).all() and np.allclose(z[..., 1:], 0)


@pytest.mark.parametrize("m_max", [0, 1, 2])
def test_so2_conv_is_equivariant(m_max):
    rng = _rng(4)
    conv = _to64(SO2Conv(3, 4, L, m_max, key=jax.random.PRNGKey(1)))
    # include edges at the frame's helper switch (|r̂_x| = 0.7) and along ±y
    r = jnp.asarray(np.concatenate([rng.normal(size=(30, 3)), [[0.7, 0.714, 0.0], [0.69999, 0.71414, 0.0], [0, 1.0, 0], [0, -2.0, 0]]]))
    x = _feat(rng, r.shape[0], 3)
    gate = jnp.asarray(rng.normal(size=(r.shape[0], 3, L + 1)))
    R = random_rotation_np(rng)
    f = eqx.filter_jit(conv.apply)
    y = f(x, r, gate)
    y_r = f(rotate(x, _D(R)), r @ R.T, gate)
    assert y.shape == (r.shape[0], 4, DIM)
    assert _rel(rotate(y, _D(R)), y_r) < TOL64


def test_so2_conv_zero_length_edge_is_zero_with_finite_gradient():
    rng = _rng(5)
    conv = _to64(SO2Conv(3, 2, L, L, key=jax.random.PRNGKey(2)))
    x = _feat(rng, 3)
    assert np.allclose(eqx.filter_jit(conv.apply)(x, jnp.zeros(3)), 0)
    g = eqx.filter_jit(jax.grad(lambda r: jnp.sum(conv.apply(x, r) ** 2)))(jnp.zeros(3))
    assert np.isfinite(g).all()


def test_linear_norm_gate_film_are_equivariant():
    rng = _rng(6)
    x = _feat(rng, 5, 6)
    R = random_rotation_np(rng)
    D = _D(R)
    cond = jnp.asarray(rng.normal(size=(5, 3)))
    k = jax.random.split(jax.random.PRNGKey(3), 3)
    lin = _to64(EquivLinear(6, 4, L, key=k[0]))
    ln = EquivLayerNorm(6, L)
    gate = _to64(Gate(6, L, key=k[1]))
    film = _to64(EquivFiLM(6, L, 3, 8, key=k[2]))
    blocks = eqx.filter_jit(lambda v: (lin.apply(v), ln.apply(v), gate.apply(v), film.apply(v, cond)))
    for y, y_r in zip(blocks(x), blocks(rotate(x, D))):
        assert _rel(rotate(y, D), y_r) < TOL64
    y, y_big = blocks(x)[1], blocks(x * 1e3)[1]
    assert np.allclose(jnp.mean(y[..., 0], -1), 0, atol=1e-9)
    assert np.allclose(y_big, y, atol=1e-6)  # layer norm: scale invariant


def test_fctp_is_equivariant_and_couples_vectors():
    rng = _rng(7)
    tp = _to64(FCTP(3, 2, 4, 3, L, key=jax.random.PRNGKey(4)))
    x, y = _feat(rng, 5, 3), _feat(rng, 5, 2)
    R = random_rotation_np(rng)
    D = _D(R)
    out = tp(e3nn.IrrepsArray("0e+1e+2e", x), e3nn.IrrepsArray("0e+1e+2e", y))
    assert out.shape == (5, 4, DIM)
    f = eqx.filter_jit(tp.apply)
    assert _rel(rotate(f(x, y), D), f(rotate(x, D), rotate(y, D))) < TOL64
    # two pure vectors give scalars (dot) and vectors (cross): the 1e ⊗ 1e paths exist
    v = jnp.zeros((1, 3, DIM)).at[..., 1:4].set(jnp.asarray(rng.normal(size=(1, 3, 3))))
    w = jnp.zeros((1, 2, DIM)).at[..., 1:4].set(jnp.asarray(rng.normal(size=(1, 2, 3))))
    o = eqx.filter_jit(tp.apply)(v, w)
    assert float(jnp.abs(o[..., 0]).max()) > 1e-6 and float(jnp.abs(o[..., 1:4]).max()) > 1e-6


def test_fctp_full_mode_weights_every_channel_pair():
    """mode="full" is e3nn's uvw tensor product of the mixed inputs: checked against a loop over
    channel pairs calling e3nn.tensor_product directly, with the weight layout spelled out."""
    rng = _rng(8)
    T = 3
    for mode in ("full", "channelwise"):
        tp = _to64(FCTP(4, 2, 5, T, L, mode, key=jax.random.PRNGKey(5)))
        x, y = _feat(rng, 4), _feat(rng, 2)
        got = np.asarray(tp.apply(x, y))
        a, b = np.asarray(tp.lin_x.apply(x)), np.asarray(tp.lin_y.apply(y))
        pairs = [(u, v) for u in range(T) for v in range(T)] if mode == "full" else [(u, u) for u in range(T)]
        want = np.zeros((5, DIM))
        for k, (u, v) in enumerate(pairs):
            ab = e3nn.tensor_product(e3nn.IrrepsArray("0e+1e+2e", jnp.asarray(a[u])),
                                     e3nn.IrrepsArray("0e+1e+2e", jnp.asarray(b[v])), filter_ir_out="0e+1e+2e").regroup()
            o = 0
            for (mul, ir), w in zip(ab.irreps, tp.weights):
                chunk = np.asarray(ab.array[o : o + mul * ir.dim]).reshape(mul, ir.dim)
                o += mul * ir.dim
                wk = np.asarray(w).reshape(len(pairs), mul, 5)[k]  # rows: pair major, path minor
                want[:, ir.l ** 2 : (ir.l + 1) ** 2] += np.einsum("pi,po->oi", chunk, wk)
        np.testing.assert_allclose(got, want, atol=1e-10)
        assert sum(w.shape[0] for w in tp.weights) == len(pairs) * (3 + 6 + 6)
    with pytest.raises(ValueError, match="mode must be 'full' or 'channelwise'"):
        FCTP(4, 2, 5, T, L, "uvu", key=jax.random.PRNGKey(5))


def test_blocks_check_their_irreps():
    lin = EquivLinear(3, 2, L, key=jax.random.PRNGKey(0))
    with pytest.raises(ValueError, match=r"^EquivLinear: expected irreps 1x0e\+1x1e\+1x2e"):
        lin(e3nn.IrrepsArray("0e+1o+2e", jnp.zeros((3, DIM))))
    with pytest.raises(ValueError, match=r"^EquivLinear: expected shape \(\.\.\., 3, 9\)"):
        lin(e3nn.IrrepsArray("0e+1e+2e", jnp.zeros((4, DIM))))
    with pytest.raises(TypeError, match=r"^EquivLinear: expected an e3nn.IrrepsArray"):
        lin(jnp.zeros((3, DIM)))


# ------------------------------------------------------------------ attention
def test_attention_weights_are_a_softmax():
    rng = _rng(8)
    logits = jnp.asarray(rng.normal(size=(4, 6, 2)) * 50)
    const = jnp.broadcast_to(jnp.asarray(rng.normal(size=(1, 4, DIM))), (4, 6, 4, DIM))
    assert np.allclose(attend(logits, const), const[:, 0], atol=1e-12)
    perm = rng.permutation(6)
    vals = _feat(rng, 4, 6, 4)
    assert np.allclose(attend(logits, vals), attend(logits[:, perm], vals[:, perm]), atol=1e-12)


def test_segment_softmax_handles_empty_segments_and_order():
    rng = _rng(9)
    seg = jnp.asarray([0, 0, 2, 2, 2, 0])
    logits = jnp.asarray(rng.normal(size=(6, 2)) * 30)
    w = segment_softmax(logits, seg, 4)
    assert np.allclose(jax.ops.segment_sum(w, seg, 4)[jnp.asarray([0, 2])], 1.0)
    vals = _feat(rng, 6, 2)
    out = attend_segments(logits, vals, seg, 4)
    assert np.isfinite(out).all() and np.allclose(out[jnp.asarray([1, 3])], 0)
    perm = rng.permutation(6)
    assert np.allclose(out, attend_segments(logits[perm], vals[perm], seg[perm], 4), atol=1e-12)


# ------------------------------------------------------------------ encodings
def test_encodings_are_bounded_and_finite():
    x = jnp.asarray([0.0, 1e-8, 0.3, 5.0, 1e4])
    for e in (sinusoidal(x, 8, 400.0), bessel(x, 8, 2.0)):
        assert e.shape == (5, 8) and np.isfinite(e).all() and float(jnp.abs(e).max()) < 1e3
    assert np.allclose(bessel(jnp.asarray([2.5, 1e4]), 8, 2.0), 0)
    g = jax.grad(lambda d: jnp.sum(bessel(d, 8, 2.0)))(jnp.asarray(0.0))
    assert np.isfinite(g)


# ------------------------------------------------------------------ graphs
def _np_fps(p, m):
    idx = [int(np.argmax(((p - p.mean(0)) ** 2).sum(-1)))]
    d = ((p - p[idx[0]]) ** 2).sum(-1)
    for _ in range(m - 1):
        idx.append(int(np.argmax(d)))
        d = np.minimum(d, ((p - p[idx[-1]]) ** 2).sum(-1))
    return np.array(idx)


def test_fps_matches_numpy_and_ignores_point_order():
    rng = _rng(10)
    p = rng.normal(size=(300, 3))
    f = jax.jit(farthest_point_sampling, static_argnums=1)
    idx = np.asarray(f(jnp.asarray(p), 40))
    assert (idx == _np_fps(p, 40)).all() and len(set(idx.tolist())) == 40
    perm = rng.permutation(300)
    idx_p = np.asarray(f(jnp.asarray(p[perm]), 40))
    assert np.allclose(p[perm][idx_p], p[idx])


def test_knn_and_nearest_match_brute_force():
    rng = _rng(11)
    a, b = rng.normal(size=(50, 3)), rng.normal(size=(80, 3))
    d = ((a[:, None] - b[None]) ** 2).sum(-1)
    assert (np.asarray(knn(jnp.asarray(a), jnp.asarray(b), 4)) == np.argsort(d, -1)[:, :4]).all()
    dd = ((b[:, None] - b[None]) ** 2).sum(-1) + np.diag(np.full(80, np.inf))
    assert (np.asarray(knn(jnp.asarray(b), jnp.asarray(b), 3, exclude_self=True)) == np.argsort(dd, -1)[:, :3]).all()
    assert (np.asarray(nearest(jnp.asarray(a), jnp.asarray(b), chunk=16)) == d.argmin(-1)).all()


def test_config_defaults_are_the_reference_and_errors_are_clear():
    c = FlowNetConfig()
    assert (c.l_max, c.channels, c.n_points, c.stage_points, c.stage_channels, c.stage_layers) == (
        2, 64, 15_000, (2000, 200, 40), (32, 64, 64), (2, 3, 3))
    assert (c.knn, c.query_knn, c.readout_blocks, c.time_freq, c.dist_freq, c.position_scale) == (5, 10, 2, 400, 50, 10)
    assert c.irreps == "0e+1e+2e" and c.dim == 9
    with pytest.raises(ValueError, match="FlowNetConfig: stage_points, stage_channels and stage_layers"):
        FlowNetConfig(stage_points=(100, 10))
    with pytest.raises(ValueError, match="FlowNetConfig: knn=5 needs every stage"):
        FlowNetConfig(stage_points=(100, 10, 5))
    with pytest.raises(Exception):
        c.channels = 3  # frozen


def test_tables_keep_float64_after_float32_use():
    """The cached coefficient tables, first used by float32 code (training), stay exact in float64."""
    rng = _rng(11)
    tp = FCTP(3, 2, 4, 3, L, key=jax.random.PRNGKey(4))
    with jax.enable_x64(False):
        R32 = jnp.asarray(random_rotation_np(rng), jnp.float32)
        x32 = e3nn.IrrepsArray("0e+1e+2e", jnp.ones((5, 3, DIM), jnp.float32))
        y32 = e3nn.IrrepsArray("0e+1e+2e", jnp.ones((5, 2, DIM), jnp.float32))
        # jitted traces keep the constants they converted alive, as a training run's do
        keep = [jax.jit(lambda R: wigner_d(R, L))(R32), eqx.filter_jit(lambda m, a, b: m(a, b))(tp, x32, y32)]
        assert keep[0][2].dtype == jnp.float32
    R1, R2 = random_rotation_np(rng), random_rotation_np(rng)
    D1, D2, D12 = _D(R1), _D(R2), _D(R1 @ R2)
    for l in range(L + 1):
        assert D12[l].dtype == jnp.float64
        np.testing.assert_allclose(np.asarray(D1[l] @ D2[l]), np.asarray(D12[l]), atol=TOL64)
    test_fctp_is_equivariant_and_couples_vectors()

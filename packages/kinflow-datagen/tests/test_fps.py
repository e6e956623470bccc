"""Farthest-point sampling: JAX, NumPy reference and the fast CPU path agree; batching; bad input."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from kinflow.datagen import (
    PointCloudError,
    farthest_point_sampling,
    farthest_point_sampling_cpu,
    farthest_point_sampling_reference,
)


def _clouds():
    rng = np.random.default_rng(0)
    surface = rng.normal(size=(3000, 3)).astype(np.float32)
    surface /= np.linalg.norm(surface, axis=1, keepdims=True)
    lattice = (np.stack(np.meshgrid(*[np.arange(10)] * 3), -1).reshape(-1, 3) / 8).astype(np.float32)  # many ties
    return {"sphere": surface * 0.1, "lattice": lattice, "blob": rng.normal(size=(1500, 3)).astype(np.float32)}


@pytest.mark.parametrize("name", ["sphere", "lattice", "blob"])
def test_three_implementations_agree(name):
    pts = _clouds()[name]
    ref = farthest_point_sampling_reference(pts, 300, start=5)
    assert ref[0] == 5 and len(np.unique(ref)) == 300
    assert np.array_equal(farthest_point_sampling_cpu(pts, 300, start=5), ref)
    assert np.array_equal(np.asarray(farthest_point_sampling(pts, 300, start=5)), ref)


def test_fps_spreads_points():
    pts = _clouds()["sphere"]
    idx = farthest_point_sampling_cpu(pts, 100)
    rnd = np.random.default_rng(1).choice(len(pts), 100, replace=False)

    def min_gap(i):
        d = np.linalg.norm(pts[i, None] - pts[None, i], axis=-1)
        return d[~np.eye(len(i), dtype=bool)].min()

    assert min_gap(idx) > 2 * min_gap(rnd)


def test_jax_fps_batches_with_vmap_and_masks():
    c = _clouds()
    batch = jnp.stack([jnp.asarray(c["sphere"][:1000]), jnp.asarray(c["blob"][:1000])])
    out = jax.vmap(lambda p: farthest_point_sampling(p, 64))(batch)
    assert out.shape == (2, 64) and out.dtype == jnp.int32
    for b in range(2):
        assert np.array_equal(np.asarray(out[b]), farthest_point_sampling_reference(np.asarray(batch[b]), 64))
    # padded input of a static size: only the first 40 points are real
    pts = np.zeros((100, 3), np.float32)
    pts[:40] = c["blob"][:40]
    mask = np.arange(100) < 40
    idx = np.asarray(farthest_point_sampling(pts, 64, mask=jnp.asarray(mask)))
    assert np.all(idx < 40) and len(np.unique(idx[:40])) == 40
    assert np.array_equal(idx[:40], farthest_point_sampling_reference(pts[:40], 40))


def test_bad_inputs():
    pts = _clouds()["blob"]
    with pytest.raises(PointCloudError, match="the point cloud is empty"):
        farthest_point_sampling_cpu(np.zeros((0, 3)), 5)
    bad = pts.copy()
    bad[3, 1] = np.nan
    with pytest.raises(PointCloudError, match="1 points are NaN or infinite \\(first at index 3\\)"):
        farthest_point_sampling_reference(bad, 5)
    with pytest.raises(PointCloudError, match="2000 points requested from a cloud of 1500"):
        farthest_point_sampling_cpu(pts, 2000)
    with pytest.raises(PointCloudError, match=r"expected \(N, 3\) points"):
        farthest_point_sampling_cpu(pts[:, :2], 5)

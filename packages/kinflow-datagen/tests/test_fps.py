"""Farthest-point sampling: JAX, NumPy reference and the fast CPU path agree; batching; buckets; bad input."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from kinflow.datagen import (
    CloudConfig,
    PointCloud,
    PointCloudError,
    farthest_point_sampling,
    farthest_point_sampling_cpu,
    farthest_point_sampling_padded,
    farthest_point_sampling_reference,
    fps_bucket,
    scene_point_cloud,
)
from scipy.spatial import cKDTree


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


def _coverage(points, idx) -> float:
    """The largest distance from a point of the cloud to its nearest chosen point."""
    return float(cKDTree(points[idx]).query(points)[0].max())


def test_realistic_cloud(scene):
    """A ray-cast scene cloud (38,000 points) to 4,000: CPU path = reference; JAX differs only on near ties."""
    pts = scene_point_cloud(scene, CloudConfig(width=160, height=160, n_points=None)).points
    assert len(pts) >= 20_000
    n = 4000
    ref = farthest_point_sampling_reference(pts, n)
    assert np.array_equal(farthest_point_sampling_cpu(pts, n), ref)
    jx = np.asarray(farthest_point_sampling(pts, n))
    assert len(np.unique(jx)) == n and jx[0] == ref[0]
    assert np.isin(jx, ref).mean() >= 0.995  # the same points, up to near ties
    assert _coverage(pts, jx) == pytest.approx(_coverage(pts, ref), rel=0.02)
    padded = farthest_point_sampling_padded(pts, n)
    assert np.array_equal(padded, jx)  # padding with a mask changes nothing


def test_buckets():
    sizes = np.r_[1:300, 1000:1100, 255_000:255_100]
    buckets = np.array([fps_bucket(int(n)) for n in sizes])
    assert np.all(buckets >= sizes) and np.all(buckets <= np.ceil(sizes * 1.125))
    assert np.all(np.diff(buckets) >= 0)
    assert fps_bucket(2900) == fps_bucket(3050) == 3072 and fps_bucket(3100) == 3328
    with pytest.raises(ValueError, match="need n >= 1"):
        fps_bucket(0)


def _cloud(points) -> PointCloud:
    n = len(points)
    return PointCloud(points, np.tile(np.float32([0, 0, 1]), (n, 1)), np.full(n, -1, np.int16), np.zeros(n, np.int8),
                      np.ones(n, bool), (), np.eye(4)[None], np.array([[64, 64, 50, 50, 32, 32.0]]), "bucket")


def test_pipeline_jax_fps_shares_one_program_per_bucket():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(2900, 3)).astype(np.float32)
    b = rng.uniform(-1, 1, size=(3050, 3)).astype(np.float32)  # same bucket (3072)
    c = rng.normal(size=(3100, 3)).astype(np.float32)  # the next one (3328)
    n = 333  # a sample count no other test compiles
    sizes = []
    for pts in (a, b, c):
        out = _cloud(pts).sample(n, method="jax")
        sizes.append(farthest_point_sampling._cache_size())
        ref = farthest_point_sampling_reference(pts, n)
        assert np.array_equal(out.points, pts[ref]) and out.valid.all()
    assert sizes[1] == sizes[0] and sizes[2] == sizes[1] + 1  # a and b: one compiled program
    few = _cloud(a[:40]).sample(n, method="jax", pad=True)  # fewer points than asked: padding as on the CPU
    cpu = _cloud(a[:40]).sample(n, method="cpu", pad=True)
    assert np.array_equal(few.points, cpu.points) and np.array_equal(few.valid, cpu.valid)
    assert few.valid.sum() == 40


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

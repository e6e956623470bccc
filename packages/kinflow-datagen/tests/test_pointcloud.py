"""Point clouds: cameras, shapes, object ids, normals, partial views, crop / voxels, files, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from kinflow.datagen import (
    Camera,
    CloudConfig,
    PointCloud,
    PointCloudError,
    SceneGeometry,
    fibonacci_cameras,
    partial_point_cloud,
    render_depth,
    ring_cameras,
    scene_point_cloud,
    visual_mesh,
)

SMALL = dict(width=96, height=96)


@pytest.fixture(scope="module")
def raw(scene):
    return scene_point_cloud(scene, CloudConfig(n_points=None, **SMALL))


def test_view_sets():
    ring = ring_cameras(4, distance=0.75, target=(0, 0, 0.05))
    assert len(ring) == 4
    for cam in ring:
        eye = cam.T_world_camera[:3, 3]
        assert np.linalg.norm(eye - [0, 0, 0.05]) == pytest.approx(0.75)
        assert cam.T_world_camera[:3, 2] @ ([0, 0, 0.05] - eye) > 0  # +z looks at the target
    fib = fibonacci_cameras(10, radius=0.75)
    eyes = np.stack([c.T_world_camera[:3, 3] for c in fib])
    assert len(fib) == 10 and np.allclose(np.linalg.norm(eyes, axis=1), 0.75) and np.all(eyes[:, 2] > 0)
    R = ring[0].T_world_camera[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)


def test_cloud_shapes_and_ids(scene):
    cloud = scene_point_cloud(scene, CloudConfig(n_points=2000, **SMALL))
    assert cloud.points.shape == (2000, 3) and cloud.points.dtype == np.float32
    assert cloud.normals.shape == (2000, 3) and np.allclose(np.linalg.norm(cloud.normals, axis=1), 1, atol=1e-4)
    assert cloud.object_index.dtype == np.int16 and cloud.valid.all()
    assert cloud.object_ids == tuple(o.object.id for o in scene.objects)
    assert cloud.T_world_cameras.shape == (4, 4, 4) and set(np.unique(cloud.view)) <= {0, 1, 2, 3}
    seen = set(np.unique(cloud.object_index))
    assert -1 in seen and len(seen - {-1}) >= 1


def test_points_lie_on_their_objects(scene, raw):
    for k, placed in enumerate(scene.objects):
        pts = raw.points[raw.object_index == k][:200]
        if len(pts) == 0:
            continue
        mesh = visual_mesh(placed.object).copy().apply_transform(placed.pose.matrix())
        _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
        assert dist.max() < 1e-3, placed.object.id
    table = raw.points[raw.object_index == -1]
    assert np.abs(table[:, 2] - scene.table.height).max() < 1e-5


def test_normals_face_the_camera(raw):
    eyes = raw.T_world_cameras[raw.view][:, :3, 3]
    assert np.all(np.einsum("nd,nd->n", raw.normals, eyes - raw.points) > 0)
    table = raw.object_index == -1
    assert np.allclose(raw.normals[table], [0, 0, 1], atol=1e-6)


def test_crop_and_voxels(raw):
    assert np.all(np.abs(raw.points[:, :2]) <= 0.225 + 1e-6)
    keys = np.floor(raw.points / 0.001).astype(np.int64)
    assert len(np.unique(keys, axis=0)) == len(raw)  # one point per 1 mm voxel
    coarse = raw.voxel_downsample(0.01)
    assert len(coarse) < len(raw) and len(np.unique(np.floor(coarse.points / 0.01), axis=0)) == len(coarse)


def test_partial_single_view(scene, raw):
    part = partial_point_cloud(scene, CloudConfig(views="single", n_points=None, **SMALL))
    assert len(part.T_world_cameras) == 1 and np.all(part.view == 0)
    assert 0 < len(part) < len(raw)
    eye = part.T_world_cameras[0, :3, 3]
    assert np.all(np.einsum("nd,nd->n", part.normals, eye - part.points) > 0)
    cam = Camera.look_at((0.0, -0.6, 0.4), (0, 0, 0.05), **SMALL)
    own = partial_point_cloud(scene, camera=cam, config=CloudConfig(n_points=None))
    assert np.allclose(own.T_world_cameras[0], cam.T_world_camera)


def test_depth_image_and_noise(scene):
    geo = SceneGeometry.from_scene(scene)
    cam = ring_cameras(1, **SMALL)[0]
    exact = render_depth(geo, cam)
    assert exact.depth.shape == (96, 96) and np.isfinite(exact.depth).any()
    assert set(np.unique(exact.object_index)) >= {-1}
    noisy = render_depth(geo, cam, noise=0.002, rng=np.random.default_rng(0))
    again = render_depth(geo, cam, noise=0.002, rng=np.random.default_rng(0))
    hit = np.isfinite(exact.depth)
    diff = np.abs(noisy.depth[hit] - exact.depth[hit])
    assert 0 < diff.mean() < 0.01 and np.array_equal(noisy.depth, again.depth)
    p, _, o = exact.points()
    assert p.shape == (hit.sum(), 3) and len(o) == len(p)


def test_npz_round_trip(raw, tmp_path):
    path = raw.save(tmp_path / "c.npz")
    with np.load(path, allow_pickle=False) as z:
        assert z["points"].shape == raw.points.shape
    back = PointCloud.load(path)
    assert np.array_equal(back.points, raw.points) and np.array_equal(back.object_index, raw.object_index)
    assert back.object_ids == raw.object_ids and back.scene_id == raw.scene_id
    with pytest.raises(PointCloudError, match="point cloud file not found"):
        PointCloud.load(tmp_path / "nope.npz")
    (tmp_path / "bad.npz").write_bytes(b"junk")
    with pytest.raises(PointCloudError, match=r"bad\.npz: not a readable point cloud"):
        PointCloud.load(tmp_path / "bad.npz")


def test_bad_inputs_are_clear(raw, scene):
    with pytest.raises(PointCloudError, match="is empty: nothing to sample"):
        raw.select(np.zeros(len(raw), bool)).sample(10)
    few = raw.select(np.arange(50))
    with pytest.raises(PointCloudError, match="has 50 points, fewer than the 100 requested"):
        few.sample(100)
    padded = few.sample(100, pad=True)
    assert len(padded) == 100 and padded.valid.sum() == 50
    assert np.array_equal(padded.points[50:], padded.points[:50])
    nan = raw.points.copy()
    nan[7] = np.nan
    with pytest.raises(PointCloudError, match="1 points or normals are NaN or infinite \\(first at index 7\\)"):
        PointCloud(nan, raw.normals, raw.object_index, raw.view, raw.valid, raw.object_ids, raw.T_world_cameras,
                   raw.intrinsics)
    away = Camera.look_at((0, 0, 0.5), (0, 0, 2.0), **SMALL)  # looks at the sky
    with pytest.raises(PointCloudError, match="empty after cropping"):
        scene_point_cloud(scene, CloudConfig(n_points=None), cameras=[away])

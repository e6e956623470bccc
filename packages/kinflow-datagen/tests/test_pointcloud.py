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


def test_fibonacci_views(scene):
    cloud = scene_point_cloud(scene, CloudConfig(views="fibonacci", n_points=None, **SMALL))
    assert cloud.T_world_cameras.shape == (10, 4, 4) and cloud.intrinsics.shape == (10, 6)
    eyes = cloud.T_world_cameras[:, :3, 3]
    target = np.array([0.0, 0.0, scene.table.height + 0.05])
    assert np.allclose(np.linalg.norm(eyes - target, axis=1), 0.75) and np.all(eyes[:, 2] > target[2])
    assert len(np.unique(np.round(eyes, 6), axis=0)) == 10
    assert set(np.unique(cloud.view)) == set(range(10))  # every camera sees something
    seen = cloud.T_world_cameras[cloud.view][:, :3, 3]
    assert np.all(np.einsum("nd,nd->n", cloud.normals, seen - cloud.points) > 0)  # each point faces its camera
    ring = scene_point_cloud(scene, CloudConfig(n_points=None, **SMALL))
    assert len(cloud) > len(ring)  # more views, more surface


def test_depth_noise(scene, raw):
    cfg = CloudConfig(n_points=None, depth_noise=0.003, **SMALL)
    noisy = scene_point_cloud(scene, cfg)
    again = scene_point_cloud(scene, cfg)
    other = scene_point_cloud(scene, cfg.model_copy(update={"seed": 1}))
    assert np.array_equal(noisy.points, again.points) and not np.array_equal(noisy.points, other.points)
    top = scene.table.height
    exact_dz = np.abs(raw.points[raw.object_index == -1, 2] - top)
    on_table = noisy.object_index == -1
    T = noisy.T_world_cameras[noisy.view[on_table]]
    ray = noisy.points[on_table] - T[:, :3, 3]
    depth = np.einsum("nd,nd->n", ray, T[:, :3, 2])  # along the optical axis
    # depth noise σ = 0.003 depth² moves a point along its ray: height changes by σ |ray_z| / depth
    sigma_z = 0.003 * depth * np.abs(ray[:, 2])
    dz = np.abs(noisy.points[on_table, 2] - top)
    assert exact_dz.max() < 1e-5 and 0.55 < np.median(dz / sigma_z) < 0.8  # half-normal median: 0.674 σ
    assert np.all(noisy.points[:, 2] >= top - 0.005)  # the crop still drops what fell below the table


def test_keep_table_false(scene):
    cfg = CloudConfig(n_points=None, voxel_size=0.0, **SMALL)
    full = scene_point_cloud(scene, cfg)
    objects = scene_point_cloud(scene, cfg.model_copy(update={"keep_table": False}))
    assert len(objects) > 0 and np.all(objects.object_index >= 0)
    assert np.all(objects.points[:, 2] > scene.table.height + 0.002)
    above = (full.object_index >= 0) & (full.points[:, 2] > scene.table.height + 0.002)
    assert np.array_equal(objects.points, full.points[above])  # the object points, none lost
    assert np.array_equal(objects.object_index, full.object_index[above])


def test_jax_fps_in_the_pipeline(scene):
    cpu = scene_point_cloud(scene, CloudConfig(n_points=2000, **SMALL))
    jx = scene_point_cloud(scene, CloudConfig(n_points=2000, fps="jax", **SMALL))
    assert jx.points.shape == (2000, 3) and jx.valid.all() and jx.object_ids == cpu.object_ids
    assert np.array_equal(jx.points[0], cpu.points[0])
    same = (jx.points[:, None, :] == cpu.points[None, :, :]).all(-1).any(1)
    assert same.mean() >= 0.995
    assert set(np.unique(jx.object_index)) == set(np.unique(cpu.object_index))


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

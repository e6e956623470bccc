"""Point clouds of scenes: simulated depth views → back-projection → table crop → voxels → FPS."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from kinflow.core import SceneSpec
from pydantic import BaseModel, ConfigDict, Field

from ._cameras import Camera, fibonacci_cameras, ring_cameras, single_camera
from ._errors import PointCloudError
from ._pointcloud import PointCloud
from ._raycast import TABLE_INDEX, SceneGeometry, render_depth


class CloudConfig(BaseModel):
    """How a scene's point cloud is made. The defaults: 4 views around the table (the paper's real
    set-up), 480 × 480, table crop ±0.225 m, 1 mm voxels, 15,000 points by farthest-point sampling."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    views: Literal["ring", "fibonacci", "single"] = "ring"
    n_views: int | None = Field(None, ge=1, description="default: 4 (ring), 10 (fibonacci), 1 (single)")
    width: int = Field(480, ge=8)
    height: int = Field(480, ge=8)
    fov_deg: float = Field(45.0, gt=0, lt=180)
    distance: float = Field(0.75, gt=0, description="camera distance from the target (m); the sphere radius")
    elevation_deg: float = Field(45.0, description="ring and single views")
    azimuth_deg: float = Field(45.0, description="first ring view; the single view")
    target_height: float = Field(0.05, description="cameras look at (0, 0, table top + this)")
    depth_noise: float = Field(0.0, ge=0, description="depth noise std (m) at 1 m, grows with depth^2")
    crop_half_extent: float = Field(0.225, gt=0)
    keep_table: bool = True
    voxel_size: float = Field(0.001, ge=0)
    n_points: int | None = Field(15_000, ge=1, description="None: no farthest-point sampling")
    fps: Literal["cpu", "jax", "reference"] = "cpu"
    pad: bool = Field(False, description="fewer points than n_points: repeat them instead of failing")
    seed: int = 0

    def cameras(self, table_height: float = 0.0) -> list[Camera]:
        kw = dict(width=self.width, height=self.height, fov_deg=self.fov_deg)
        target = (0.0, 0.0, table_height + self.target_height)
        if self.views == "fibonacci":
            return fibonacci_cameras(self.n_views or 10, radius=self.distance, target=target, **kw)
        if self.views == "single":
            return single_camera(azimuth_deg=self.azimuth_deg, elevation_deg=self.elevation_deg,
                                 distance=self.distance, target=target, **kw)
        return ring_cameras(self.n_views or 4, distance=self.distance, elevation_deg=self.elevation_deg,
                            azimuth0_deg=self.azimuth_deg, target=target, **kw)


def scene_point_cloud(scene: SceneSpec, config: CloudConfig = CloudConfig(), *, base_dir: str | Path | None = None,
                      cameras: list[Camera] | None = None, geometry: SceneGeometry | None = None) -> PointCloud:
    """Ray-cast ``scene`` from its cameras and return the processed cloud.

    Steps: one depth image per camera (:func:`render_depth`, optional noise), back-projection,
    crop to the table area (points below the table top dropped; table points kept unless
    ``keep_table=False``), voxel downsampling, farthest-point sampling to ``n_points``.

    Args:
        cameras: overrides ``config``'s views (e.g. one camera for a partial cloud).
    Raises:
        PointCloudError: nothing visible in the crop, or fewer points than ``n_points`` without ``pad``.
    """
    top = scene.table.height if scene.table is not None else 0.0
    cams = cameras if cameras is not None else config.cameras(top)
    geometry = geometry or SceneGeometry.from_scene(scene, base_dir=base_dir)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, scene.seed or 0]))
    pts, nrm, obj, view = [], [], [], []
    for v, cam in enumerate(cams):
        p, n, o = render_depth(geometry, cam, noise=config.depth_noise, rng=rng).points()
        pts.append(p)
        nrm.append(n)
        obj.append(o)
        view.append(np.full(len(p), v, dtype=np.int8))
    cloud = PointCloud(np.concatenate(pts).astype(np.float32), np.concatenate(nrm).astype(np.float32),
                       np.concatenate(obj).astype(np.int16), np.concatenate(view), np.ones(sum(map(len, pts)), bool),
                       geometry.object_ids, np.stack([c.T_world_camera for c in cams]),
                       np.stack([c.intrinsics for c in cams]), scene.id)
    z_min = top - 0.005 if config.keep_table else top + 0.002
    cloud = cloud.crop(config.crop_half_extent, z_min=z_min)
    if not config.keep_table:
        cloud = cloud.select(cloud.object_index != TABLE_INDEX)
    if len(cloud) == 0:
        raise PointCloudError(f"point cloud of scene '{scene.id}' is empty after cropping to ±{config.crop_half_extent:g} m "
                              f"({len(cams)} views; check the camera poses and that objects are on the table)")
    cloud = cloud.voxel_downsample(config.voxel_size)
    if config.n_points is not None:
        cloud = cloud.sample(config.n_points, method=config.fps, pad=config.pad)
    return cloud


def partial_point_cloud(scene: SceneSpec, config: CloudConfig = CloudConfig(views="single"), *,
                        camera: Camera | None = None, base_dir: str | Path | None = None) -> PointCloud:
    """A single-view (partial) cloud: what one camera sees, ``config.views="single"`` or ``camera``."""
    cams = [camera] if camera is not None else None
    if cams is None and config.views != "single":
        config = config.model_copy(update={"views": "single"})
    return scene_point_cloud(scene, config, base_dir=base_dir, cameras=cams)

"""The point-cloud container: per-point normals, object ids and views; crop, voxels, FPS, NPZ files."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np

from ._cache import write_npz
from ._errors import PointCloudError
from ._fps import (
    farthest_point_sampling_cpu,
    farthest_point_sampling_padded,
    farthest_point_sampling_reference,
)
from ._raycast import TABLE_INDEX

CLOUD_SCHEMA_VERSION = 1


@dataclasses.dataclass(frozen=True, eq=False)
class PointCloud:
    """Points seen by one or more cameras, with what each point belongs to.

    Attributes:
        points: (N, 3) float32, scene frame (m).
        normals: (N, 3) float32 unit normals, facing the camera that saw the point.
        object_index: (N,) int16 index into ``object_ids``; -1 for the table.
        view: (N,) int8 index of the camera that saw the point.
        valid: (N,) bool; False marks padding repeats (see :meth:`sample`).
        object_ids: the scene's object ids.
        T_world_cameras: (V, 4, 4) camera poses (OpenCV frame).
        intrinsics: (V, 6) width, height, fx, fy, cx, cy.
        scene_id: the scene's id.
    """

    points: np.ndarray
    normals: np.ndarray
    object_index: np.ndarray
    view: np.ndarray
    valid: np.ndarray
    object_ids: tuple[str, ...]
    T_world_cameras: np.ndarray
    intrinsics: np.ndarray
    scene_id: str = ""

    def __post_init__(self):
        n = len(self.points)
        shapes = {"points": (n, 3), "normals": (n, 3), "object_index": (n,), "view": (n,), "valid": (n,)}
        for name, shape in shapes.items():
            a = getattr(self, name)
            if np.shape(a) != shape:
                raise PointCloudError(f"PointCloud: {name} must have shape {shape}, got {np.shape(a)}")
        bad = ~np.isfinite(self.points).all(axis=1) | ~np.isfinite(self.normals).all(axis=1)
        if bad.any():
            raise PointCloudError(f"PointCloud: {int(bad.sum())} points or normals are NaN or infinite "
                                  f"(first at index {int(np.argmax(bad))})")
        if n and (self.object_index.max(initial=-1) >= len(self.object_ids) or self.object_index.min(initial=0) < TABLE_INDEX):
            raise PointCloudError(f"PointCloud: object_index must lie in -1..{len(self.object_ids) - 1}")
        if np.shape(self.T_world_cameras)[1:] != (4, 4) or np.shape(self.intrinsics) != (len(self.T_world_cameras), 6):
            raise PointCloudError("PointCloud: T_world_cameras must be (V, 4, 4) and intrinsics (V, 6)")

    def __len__(self) -> int:
        return len(self.points)

    def select(self, idx) -> PointCloud:
        """The points at ``idx`` (indices or a boolean mask)."""
        return dataclasses.replace(self, points=self.points[idx], normals=self.normals[idx],
                                   object_index=self.object_index[idx], view=self.view[idx], valid=self.valid[idx])

    def object_mask(self, object_id: str) -> np.ndarray:
        """(N,) bool: the points of one object (``"table"`` for the table)."""
        if object_id == "table":
            return self.object_index == TABLE_INDEX
        if object_id not in self.object_ids:
            raise KeyError(f"cloud of scene '{self.scene_id}' has no object '{object_id}' (objects: {list(self.object_ids)})")
        return self.object_index == self.object_ids.index(object_id)

    def crop(self, half_extent: float = 0.225, z_min: float = -np.inf, z_max: float = np.inf) -> PointCloud:
        """Keep ``|x|, |y| <= half_extent`` and ``z_min <= z <= z_max``."""
        p = self.points
        keep = (np.abs(p[:, 0]) <= half_extent) & (np.abs(p[:, 1]) <= half_extent) & (p[:, 2] >= z_min) & (p[:, 2] <= z_max)
        return self.select(keep)

    def voxel_downsample(self, size: float = 0.001) -> PointCloud:
        """One point per occupied voxel of edge ``size`` (the first one seen, so ids and normals stay exact)."""
        if size <= 0 or len(self) == 0:
            return self
        k = np.floor(self.points / size).astype(np.int64)
        k -= k.min(axis=0)
        span = k.max(axis=0) + 1
        key = (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]
        _, first = np.unique(key, return_index=True)
        return self.select(np.sort(first))

    def sample(self, n: int = 15_000, *, method: Literal["cpu", "jax", "reference"] = "cpu", pad: bool = False,
               start: int = 0) -> PointCloud:
        """``n`` points by farthest-point sampling, in the order they were chosen.

        Args:
            method: ``cpu`` (fast, exact) or ``reference`` (NumPy loop) give the same indices; ``jax``
                pads the cloud to :func:`fps_bucket` points (one compiled program per bucket and
                ``n``) and may order near ties differently.

        Bad input: an empty cloud raises :class:`PointCloudError`; so does a cloud with fewer than ``n``
        points unless ``pad=True``, in which case every point is kept (in FPS order) and the order
        repeats cyclically up to ``n``, with ``valid`` False on the repeats. NaNs cannot occur (the
        constructor refuses them).
        """
        if len(self) == 0:
            raise PointCloudError(f"point cloud of scene '{self.scene_id}' is empty: nothing to sample")
        if len(self) < n and not pad:
            raise PointCloudError(f"point cloud of scene '{self.scene_id}' has {len(self)} points, fewer than the "
                                  f"{n} requested (pass pad=True, or --pad to 'kinflow scenes generate', "
                                  "to repeat points)")
        m = min(n, len(self))
        if method == "jax":
            idx = farthest_point_sampling_padded(self.points, n, start)
        elif method == "reference":
            idx = farthest_point_sampling_reference(self.points, m, start)
        else:
            idx = farthest_point_sampling_cpu(self.points, m, start)
        out = self.select(np.resize(idx, n))
        if m < n:
            valid = out.valid.copy()
            valid[m:] = False
            out = dataclasses.replace(out, valid=valid)
        return out

    def save(self, path: str | Path) -> Path:
        """Write an NPZ (atomically; plain arrays, loadable with ``allow_pickle=False``)."""
        return write_npz(path, schema_version=np.array(CLOUD_SCHEMA_VERSION), points=self.points, normals=self.normals,
                         object_index=self.object_index, view=self.view, valid=self.valid,
                         object_ids=np.array(self.object_ids, dtype=str), T_world_cameras=self.T_world_cameras,
                         intrinsics=self.intrinsics, scene_id=np.array(self.scene_id))

    @classmethod
    def load(cls, path: str | Path) -> PointCloud:
        """Read :meth:`save`'s NPZ; a missing file, key or wrong shape is one :class:`PointCloudError` naming the file."""
        path = Path(path)
        if not path.is_file():
            raise PointCloudError(f"{path}: point cloud file not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                d = {k: z[k] for k in z.files}
        except Exception as exc:
            raise PointCloudError(f"{path}: not a readable point cloud ({type(exc).__name__}: {exc})") from None
        for key in ("schema_version", "points", "normals", "object_index", "view", "valid", "object_ids",
                    "T_world_cameras", "intrinsics"):
            if key not in d:
                raise PointCloudError(f"{path}: field '{key}' missing")
        if int(d["schema_version"]) != CLOUD_SCHEMA_VERSION:
            raise PointCloudError(f"{path}: unsupported point cloud version {int(d['schema_version'])}")
        try:
            return cls(d["points"].astype(np.float32), d["normals"].astype(np.float32), d["object_index"].astype(np.int16),
                       d["view"].astype(np.int8), d["valid"].astype(bool), tuple(str(s) for s in d["object_ids"]),
                       d["T_world_cameras"], d["intrinsics"], str(d.get("scene_id", "")))
        except PointCloudError as exc:
            raise PointCloudError(f"{path}: {exc}") from None


def __getattr__(name: str):
    """``CloudConfig`` and the capture functions live in ``_capture`` (kept importable from here)."""
    if name in ("CloudConfig", "scene_point_cloud", "partial_point_cloud"):
        from . import _capture

        return getattr(_capture, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""Pinhole depth cameras (OpenCV frame: x right, y down, z forward) and the standard view sets."""

from __future__ import annotations

import dataclasses

import numpy as np

from ._meshes import fibonacci_sphere


@dataclasses.dataclass(frozen=True)
class Camera:
    """A pinhole camera.

    Attributes:
        T_world_camera: (4, 4) pose; the camera looks along its +z, image x right, y down.
        width, height: image size (pixels).
        fx, fy, cx, cy: intrinsics (pixels).
    """

    T_world_camera: np.ndarray
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def look_at(cls, eye, target, *, width: int = 480, height: int = 480, fov_deg: float = 45.0,
                up=(0.0, 0.0, 1.0)) -> Camera:
        """A camera at ``eye`` looking at ``target`` with vertical field of view ``fov_deg``."""
        eye, target = np.asarray(eye, dtype=float), np.asarray(target, dtype=float)
        z = target - eye
        z /= np.linalg.norm(z)
        up = np.asarray(up, dtype=float)
        if abs(z @ up) > 0.999:  # looking straight down: any horizontal up
            up = np.array([0.0, 1.0, 0.0])
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.stack([x, y, z], axis=1)
        T[:3, 3] = eye
        f = 0.5 * height / np.tan(0.5 * np.radians(fov_deg))
        return cls(T, int(width), int(height), f, f, 0.5 * width, 0.5 * height)

    @property
    def intrinsics(self) -> np.ndarray:
        """(6,) width, height, fx, fy, cx, cy."""
        return np.array([self.width, self.height, self.fx, self.fy, self.cx, self.cy], dtype=np.float64)

    def rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One ray per pixel centre, row-major.

        Returns:
            origin (3,), directions (H*W, 3) unit vectors in the world frame, and the z component
            of each direction in the camera frame (H*W,) (depth = distance × that).
        """
        u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        d_cam = np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
        d_cam /= np.linalg.norm(d_cam, axis=1, keepdims=True)
        return self.T_world_camera[:3, 3].copy(), d_cam @ self.T_world_camera[:3, :3].T, d_cam[:, 2].copy()


def ring_cameras(n: int = 4, *, distance: float = 0.75, elevation_deg: float = 45.0, azimuth0_deg: float = 45.0,
                 target=(0.0, 0.0, 0.05), **kw) -> list[Camera]:
    """``n`` cameras evenly around the table at ``elevation_deg``, ``distance`` from ``target``
    (4 by default, like the paper's real set-up)."""
    out = []
    for k in range(n):
        az, el = np.radians(azimuth0_deg + 360.0 * k / n), np.radians(elevation_deg)
        eye = np.asarray(target) + distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        out.append(Camera.look_at(eye, target, **kw))
    return out


def fibonacci_cameras(n: int = 10, *, radius: float = 0.75, target=(0.0, 0.0, 0.0), **kw) -> list[Camera]:
    """``n`` cameras on the upper half of a Fibonacci sphere of ``radius`` around ``target``, all
    looking at it (the reference simulator's 10 views at 0.75 m)."""
    dirs = fibonacci_sphere(2 * n)[:n]  # the golden spiral's first half has z > 0
    return [Camera.look_at(np.asarray(target) + radius * d, target, **kw) for d in dirs]


def single_camera(*, azimuth_deg: float = 45.0, elevation_deg: float = 45.0, distance: float = 0.75,
                  target=(0.0, 0.0, 0.05), **kw) -> list[Camera]:
    """One camera (a partial, single-view cloud), placed as one of :func:`ring_cameras`."""
    return ring_cameras(1, distance=distance, elevation_deg=elevation_deg, azimuth0_deg=azimuth_deg, target=target, **kw)

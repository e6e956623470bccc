"""Simulated depth images by ray casting (Embree through embreex, else trimesh): no OpenGL, any machine."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import trimesh
from kinflow.core import SceneSpec

from ._cameras import Camera
from ._geometry import visual_mesh

TABLE_INDEX = -1
NO_HIT = -2
SHARP_DEG = 30.0  # corners sharper than this keep their face normal


def _corner_normals(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F, 3, 3) normals at each face corner: the vertex normal, or the face normal at sharp corners."""
    fn = mesh.face_normals
    vn = mesh.vertex_normals[mesh.faces]  # (F, 3, 3)
    smooth = np.einsum("fcd,fd->fc", vn, fn) > np.cos(np.radians(SHARP_DEG))
    return np.where(smooth[..., None], vn, fn[:, None, :])


@dataclasses.dataclass(frozen=True)
class SceneGeometry:
    """Every surface of a scene as one world-frame mesh, each face tagged with its object.

    Attributes:
        mesh: the merged mesh.
        face_object: (F,) int32 index into ``object_ids``; -1 for the table.
        corner_normals: (F, 3, 3) shading normals at the face corners.
        object_ids: ids of the scene's objects, in scene order.
    """

    mesh: trimesh.Trimesh
    face_object: np.ndarray
    corner_normals: np.ndarray
    object_ids: tuple[str, ...]

    @classmethod
    def from_scene(cls, scene: SceneSpec, *, base_dir: str | Path | None = None, table: bool = True) -> SceneGeometry:
        """The visual meshes of ``scene``'s objects at their poses (and the table's box)."""
        parts, tags = [], []
        for k, placed in enumerate(scene.objects):
            parts.append(visual_mesh(placed.object, base_dir).copy().apply_transform(placed.pose.matrix()))
            tags.append(k)
        if table and scene.table is not None:
            hx, hy, hz = scene.table.half_extents
            box = trimesh.creation.box(extents=(2 * hx, 2 * hy, 2 * hz))
            parts.append(box.apply_translation((0.0, 0.0, scene.table.height - hz)))
            tags.append(TABLE_INDEX)
        if not parts:
            raise ValueError(f"scene '{scene.id}' has no objects and no table to look at")
        normals = np.concatenate([_corner_normals(p) for p in parts])
        face_object = np.concatenate([np.full(len(p.faces), t, dtype=np.int32) for p, t in zip(parts, tags)])
        mesh = trimesh.util.concatenate(parts)
        return cls(mesh, face_object, normals, tuple(o.object.id for o in scene.objects))

    def _cached(self, name: str, make):
        value = self.__dict__.get(name)
        if value is None:
            value = make()
            object.__setattr__(self, name, value)
        return value

    def _embree(self):
        try:
            from embreex import mesh_construction, rtcore_scene
        except ImportError:  # trimesh's own (slower) intersector is used instead
            return False
        scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(scene, np.ascontiguousarray(self.mesh.triangles, dtype=np.float32))
        return scene

    def _hits(self, origins: np.ndarray, directions: np.ndarray):
        """(ray, face, barycentric (H, 3)) of the first hits."""
        scene = self._cached("_embree_scene", self._embree)
        if scene is not False:
            r = scene.run(origins.astype(np.float32), directions.astype(np.float32), output=1)
            ray = np.flatnonzero(r["primID"] >= 0)
            u, v = r["u"][ray].astype(np.float64), r["v"][ray].astype(np.float64)
            return ray, r["primID"][ray], np.stack([1.0 - u - v, u, v], axis=1)
        tri, ray, loc = self.mesh.ray.intersects_id(origins, directions, multiple_hits=False, return_locations=True)
        return ray, tri, trimesh.triangles.points_to_barycentric(self.mesh.triangles[tri], loc)

    def cast(self, origins: np.ndarray, directions: np.ndarray):
        """First hits of rays (Embree through embreex when installed, else trimesh).

        Args:
            origins: (R, 3) or (3,); directions: (R, 3) unit.
        Returns:
            ray index (H,), distance (H,), point (H, 3), normal (H, 3) facing the ray, object index (H,).
        """
        directions = np.asarray(directions, dtype=np.float64)
        origins = np.ascontiguousarray(np.broadcast_to(np.asarray(origins, dtype=np.float64), directions.shape))
        ray, tri, bary = self._hits(origins, directions)
        loc = np.einsum("hc,hcd->hd", bary, self.mesh.triangles[tri])  # exact point on the triangle
        n = np.einsum("hc,hcd->hd", bary, self.corner_normals[tri])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        d = directions[ray]
        n *= -np.sign(np.einsum("hd,hd->h", n, d) + 1e-12)[:, None]  # toward the camera
        dist = np.einsum("hd,hd->h", loc - origins[ray], d)
        return ray, dist, loc, n, self.face_object[tri]


@dataclasses.dataclass(frozen=True)
class DepthImage:
    """What one simulated depth camera sees.

    Attributes:
        camera: the camera.
        depth: (H, W) float32 depth along the optical axis (m); inf where nothing was hit.
        object_index: (H, W) int16: object index, -1 table, -2 no hit.
        normals: (H, W, 3) float32 surface normals facing the camera (zero where no hit).
    """

    camera: Camera
    depth: np.ndarray
    object_index: np.ndarray
    normals: np.ndarray

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Back-projected hits: world points (P, 3), normals (P, 3), object index (P,)."""
        c = self.camera
        hit = np.isfinite(self.depth)
        v, u = np.nonzero(hit)
        z = self.depth[hit].astype(np.float64)
        p_cam = np.stack([(u + 0.5 - c.cx) / c.fx * z, (v + 0.5 - c.cy) / c.fy * z, z], axis=-1)
        T = c.T_world_camera
        return p_cam @ T[:3, :3].T + T[:3, 3], self.normals[hit], self.object_index[hit]


def render_depth(geometry: SceneGeometry, camera: Camera, *, noise: float = 0.0,
                 rng: np.random.Generator | None = None) -> DepthImage:
    """Ray-cast one depth image.

    Args:
        noise: standard deviation (m) of Gaussian depth noise at 1 m, growing with depth squared
            (as structured-light sensors do); 0 for exact depth.
        rng: noise generator (default: seeded 0).
    """
    origin, dirs, dz = camera.rays()
    ray, dist, _, normal, obj = geometry.cast(origin, dirs)
    h, w = camera.height, camera.width
    depth = np.full(h * w, np.inf, dtype=np.float64)
    depth[ray] = dist * dz[ray]
    if noise > 0 and len(ray):
        rng = rng or np.random.default_rng(0)
        depth[ray] += rng.normal(0.0, 1.0, len(ray)) * noise * depth[ray] ** 2
    index = np.full(h * w, NO_HIT, dtype=np.int16)
    index[ray] = obj
    normals = np.zeros((h * w, 3), dtype=np.float32)
    normals[ray] = normal
    return DepthImage(camera, depth.reshape(h, w).astype(np.float32), index.reshape(h, w), normals.reshape(h, w, 3))

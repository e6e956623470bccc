"""Triangle meshes of an ``ObjectSpec`` in its own frame: the visual surface and the collision pieces."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import trimesh
from kinflow.core import ObjectSpec, PrimitiveGeom

from ._meshes import load_mesh


def primitive_mesh(prim: PrimitiveGeom, scale: float = 1.0) -> trimesh.Trimesh:
    """A triangle mesh of a MuJoCo-style primitive (capsule / cylinder along local z), posed."""
    s = np.asarray(prim.size, dtype=float) * scale
    if prim.kind == "box":
        m = trimesh.creation.box(extents=2 * s)
    elif prim.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=3, radius=s[0])
    elif prim.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=48)
    else:
        m = trimesh.creation.capsule(height=2 * s[1], radius=s[0], count=[48, 24])
    T = prim.pose.matrix()
    T[:3, 3] *= scale
    return m.apply_transform(T)


@functools.lru_cache(maxsize=256)
def _mesh_file(path: str, mtime: float, scale: float) -> trimesh.Trimesh:
    return load_mesh(path, scale)


def _file(ref, base_dir, scale) -> trimesh.Trimesh:
    p = ref.resolve(base_dir).resolve()
    return _mesh_file(str(p), p.stat().st_mtime if p.exists() else 0.0, float(scale))


def collision_meshes(obj: ObjectSpec, base_dir: str | Path | None = None) -> list[trimesh.Trimesh]:
    """The collision pieces (convex hull files, then primitives), scaled, in the object frame."""
    return [_file(r, base_dir, obj.scale) for r in obj.collision] + [primitive_mesh(p, obj.scale) for p in obj.primitives]


def visual_mesh(obj: ObjectSpec, base_dir: str | Path | None = None) -> trimesh.Trimesh:
    """The surface cameras see: the visual mesh, else the collision pieces merged."""
    if obj.visual is not None:
        return _file(obj.visual, base_dir, obj.scale)
    parts = collision_meshes(obj, base_dir)
    return parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)


def primitive_volume(prim: PrimitiveGeom, scale: float = 1.0) -> float:
    """Exact volume (m^3) of a primitive."""
    s = np.asarray(prim.size, dtype=float) * scale
    if prim.kind == "box":
        return float(8 * s.prod())
    if prim.kind == "sphere":
        return float(4 / 3 * np.pi * s[0] ** 3)
    if prim.kind == "cylinder":
        return float(np.pi * s[0] ** 2 * 2 * s[1])
    return float(np.pi * s[0] ** 2 * 2 * s[1] + 4 / 3 * np.pi * s[0] ** 3)


def object_volume(obj: ObjectSpec, base_dir: str | Path | None = None) -> float:
    """Sum of the collision pieces' volumes (m^3), as MuJoCo computes masses from densities."""
    hulls = sum(abs(_file(r, base_dir, obj.scale).volume) for r in obj.collision)
    return float(hulls + sum(primitive_volume(p, obj.scale) for p in obj.primitives))


def object_mass(obj: ObjectSpec, base_dir: str | Path | None = None) -> float:
    """The mass MuJoCo gives the object (kg): ``mass`` or density × collision volume."""
    return float(obj.mass) if obj.mass is not None else float(obj.density) * object_volume(obj, base_dir)

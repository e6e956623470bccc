"""Convex decomposition with CoACD, every hull cut to ≤ 64 vertices, cached by mesh content hash."""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
from pathlib import Path

import numpy as np
import trimesh
from pydantic import BaseModel, ConfigDict, Field

from ._cache import hull_cache_dir, mesh_digest, write_npz
from ._meshes import MAX_HULL_VERTICES, simplify_hull


class CoacdConfig(BaseModel):
    """CoACD settings (its defaults, except a hull budget that suits MuJoCo / MJX)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    threshold: float = Field(0.05, gt=0, le=1, description="concavity tolerance; larger = fewer hulls")
    max_convex_hulls: int = Field(16, description="-1: no limit")
    preprocess_mode: str = "auto"
    preprocess_resolution: int = 50
    resolution: int = 2000
    mcts_nodes: int = 20
    mcts_iterations: int = 150
    mcts_max_depth: int = 3
    max_hull_vertices: int = Field(MAX_HULL_VERTICES, ge=4)
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class HullSet:
    """Convex pieces of one mesh and where they are cached."""

    hulls: tuple[trimesh.Trimesh, ...]
    cache_path: Path
    from_cache: bool


def _coacd_version() -> str:
    try:
        return md.version("coacd")
    except md.PackageNotFoundError:
        return "?"


def _load(path: Path) -> tuple[trimesh.Trimesh, ...]:
    with np.load(path, allow_pickle=False) as z:
        v, f, nv, nf = z["vertices"], z["faces"], z["vertex_counts"], z["face_counts"]
    vo, fo = np.concatenate([[0], np.cumsum(nv)]), np.concatenate([[0], np.cumsum(nf)])
    return tuple(trimesh.Trimesh(v[vo[i]:vo[i + 1]], f[fo[i]:fo[i + 1]], process=False) for i in range(len(nv)))


def _save(path: Path, hulls) -> None:
    write_npz(path, vertices=np.concatenate([h.vertices for h in hulls]).astype(np.float64),
              faces=np.concatenate([h.faces for h in hulls]).astype(np.int64),
              vertex_counts=np.array([len(h.vertices) for h in hulls], dtype=np.int64),
              face_counts=np.array([len(h.faces) for h in hulls], dtype=np.int64))


def convex_decomposition(mesh: trimesh.Trimesh, config: CoacdConfig = CoacdConfig(), *,
                         cache_dir: str | Path | None = None) -> HullSet:
    """Convex pieces of a (watertight) mesh by CoACD, each with ≤ ``config.max_hull_vertices`` vertices.

    The result is stored as ``<cache_dir>/<hash[:2]>/<hash>.npz`` (no pickles), keyed by the mesh's
    vertices and faces, the config and the CoACD version; a second call returns it without running
    CoACD. ``cache_dir`` defaults to :func:`hull_cache_dir` (``$KINFLOW_CACHE/hulls``).
    """
    key = mesh_digest(mesh.vertices, mesh.faces, config.model_dump_json(), f"coacd={_coacd_version()}")
    path = Path(cache_dir or hull_cache_dir()) / key[:2] / f"{key}.npz"
    if path.is_file():
        try:
            return HullSet(_load(path), path, True)
        except Exception:  # a damaged cache entry is recomputed
            path.unlink(missing_ok=True)
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int32)),
        threshold=config.threshold, max_convex_hull=config.max_convex_hulls, preprocess_mode=config.preprocess_mode,
        preprocess_resolution=config.preprocess_resolution, resolution=config.resolution, mcts_nodes=config.mcts_nodes,
        mcts_iterations=config.mcts_iterations, mcts_max_depth=config.mcts_max_depth,
        decimate=True, max_ch_vertex=config.max_hull_vertices, seed=config.seed)
    hulls = tuple(simplify_hull(np.asarray(v), config.max_hull_vertices) for v, _ in parts if len(v) >= 4)
    if not hulls:  # CoACD gave nothing usable: one hull of the whole mesh
        hulls = (simplify_hull(mesh.vertices, config.max_hull_vertices),)
    _save(path, hulls)
    return HullSet(hulls, path, False)

"""Mesh loading, sanity checks (watertight, plausible scale) and convex hulls with a vertex budget."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import trimesh

from ._errors import MeshError

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
MAX_HULL_VERTICES = 64


def load_mesh(path: str | Path, scale: float = 1.0) -> trimesh.Trimesh:
    """One triangle mesh (all parts of a file merged; geometry only: no UVs, vertices welded).

    Raises:
        MeshError: the file is missing, unreadable or holds no triangles.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(path, "mesh file not found")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on bad files
        raise MeshError(path, f"cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(path, "no triangles in the file")
    mesh = clean_mesh(loaded.vertices * scale, loaded.faces)
    if len(mesh.faces) == 0:
        raise MeshError(path, f"no triangles in the file (all {len(loaded.faces)} faces are degenerate)")
    return mesh


def clean_mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """Weld vertices, drop degenerate and duplicate faces, unreferenced vertices."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = trimesh.Trimesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces), process=True)
        m.update_faces(m.nondegenerate_faces())
        m.update_faces(m.unique_faces())
        m.remove_unreferenced_vertices()
    return m


@dataclasses.dataclass(frozen=True)
class MeshReport:
    """What :func:`check_mesh` found."""

    extents: tuple[float, float, float]  # axis-aligned size (m)
    volume: float  # enclosed volume (m^3)
    watertight: bool  # every edge shared by exactly two faces
    defect_edges: int  # edges used by 1 or > 2 faces


def check_mesh(mesh: trimesh.Trimesh, path: str | Path | None = None, *, min_extent: float = 0.005,
               max_extent: float = 1.0, max_defect_fraction: float = 1e-3, require_watertight: bool = True) -> MeshReport:
    """Scale and watertightness sanity checks.

    A scanned mesh may have a handful of flawed edges (open or shared by more than two faces); up to
    ``max_defect_fraction`` of its edges are tolerated, since the enclosed volume is still well
    defined. Beyond that, with ``require_watertight``, the mesh is refused.

    Raises:
        MeshError: naming ``path``: largest extent outside [min_extent, max_extent] m (with a hint at
            the likely unit), too many defective edges, or a non-positive volume.
    """
    ext = np.asarray(mesh.extents if len(mesh.vertices) else np.zeros(3), dtype=float)
    size = float(ext.max())
    if not np.isfinite(size) or size > max_extent or size < min_extent:
        hint = ""
        for factor, unit in ((0.001, "millimetres"), (0.01, "centimetres")):
            if size > max_extent and 0.01 <= size * factor <= max_extent:
                hint = f" (in {unit}? pass scale={factor:g})"
                break
        raise MeshError(path, f"largest extent {size:.4g} m is outside the expected {min_extent:g}..{max_extent:g} m{hint}")
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    defects = int(np.count_nonzero(counts != 2))
    watertight = defects == 0 and bool(mesh.is_winding_consistent)
    if require_watertight and defects > max_defect_fraction * len(counts):
        raise MeshError(path, f"not watertight: {defects} of {len(counts)} edges are open or shared by more "
                              "than two faces (repair the mesh, or pass require_watertight=False)")
    volume = float(mesh.volume)
    if require_watertight and volume <= 0:
        raise MeshError(path, f"encloses no volume ({volume:.3g} m^3): faces inverted or the surface is open")
    return MeshReport(tuple(float(e) for e in ext), abs(volume), watertight, defects)


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly on the sphere (golden-angle spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    with np.errstate(invalid="ignore", divide="ignore"):  # a flat hull has no centre of mass
        try:
            return trimesh.convex.convex_hull(points)
        except Exception:  # flat or degenerate point set: joggle it
            return trimesh.convex.convex_hull(points, qhull_options="QJ")


def simplify_hull(points: np.ndarray, max_vertices: int = MAX_HULL_VERTICES) -> trimesh.Trimesh:
    """The convex hull of ``points`` with at most ``max_vertices`` vertices.

    Hulls over the budget keep the support points of evenly spread directions (the extreme vertex in
    each direction), so the object's extent is kept in every direction; the direction count is the
    largest that stays within the budget.

    Args:
        points: (P, 3) points (e.g. a mesh piece's vertices).
    Returns:
        A convex, watertight mesh with ≤ ``max_vertices`` vertices.
    Raises:
        ValueError: ``max_vertices`` < 4 (no solid has fewer vertices).
        MeshError: the result still has too many vertices (not expected: a hull's vertices are a
            subset of the kept support points).
    """
    if max_vertices < 4:
        raise ValueError(f"simplify_hull: max_vertices must be at least 4, got {max_vertices}")
    hull = _hull(np.asarray(points, dtype=np.float64))
    v = hull.vertices
    if len(v) <= max_vertices:
        return hull

    def supports(m: int) -> np.ndarray:
        return np.unique(np.argmax(fibonacci_sphere(m) @ v.T, axis=1))

    lo, hi = 4, 4 * max_vertices
    while lo < hi:  # largest direction count whose support set fits the budget
        mid = (lo + hi + 1) // 2
        if len(supports(mid)) <= max_vertices:
            lo = mid
        else:
            hi = mid - 1
    out = _hull(v[supports(lo)])
    if len(out.vertices) > max_vertices:
        raise MeshError(None, f"simplify_hull: {len(out.vertices)} vertices after simplifying a hull of {len(v)}, "
                              f"more than max_vertices={max_vertices}")
    return out


def mesh_files(folder: str | Path) -> list[Path]:
    """Mesh files directly inside ``folder`` or one level below, sorted."""
    folder = Path(folder)
    files = [p for p in sorted(folder.glob("*")) + sorted(folder.glob("*/*")) if p.suffix.lower() in MESH_SUFFIXES]
    return [p for p in files if p.is_file()]

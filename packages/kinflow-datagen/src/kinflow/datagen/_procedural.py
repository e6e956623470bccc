"""The embedded object set: seeded household-sized shapes (3–25 cm) with masses from material densities.

Boxes, cylinders, spheres and capsules stay MuJoCo primitives (fast, MJX-friendly). Superellipsoids,
random convex hulls and revolved profiles (cups, bowls, bottles) are watertight trimesh meshes with
convex pieces built from the construction itself (no decomposition needed): the hull of a convex
shape, frusta of a bottle's profile bands, angular sectors of a cup's or bowl's wall plus its base.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from kinflow.core import MeshRef, ObjectSpec, PrimitiveGeom, atomic_write_bytes

from ._cache import cache_root, sha256_file, write_obj
from ._errors import DatagenError
from ._geometry import primitive_volume
from ._meshes import MAX_HULL_VERTICES, simplify_hull

GENERATOR_VERSION = 1
SIZE_RANGE = (0.03, 0.25)  # largest extent (m)
MASS_RANGE = (0.01, 1.5)  # kg
MATERIALS: dict[str, tuple[float, float]] = {  # effective density range (kg/m^3) of the solid as modelled
    "cardboard": (150.0, 350.0),  # packaged boxes: mostly air
    "hollow_plastic": (120.0, 300.0),  # closed toys, balls, containers
    "wood": (450.0, 750.0),
    "fruit": (800.0, 1000.0),
    "filled": (600.0, 1000.0),  # cans and bottles with contents
    "plastic": (900.0, 1200.0),  # solid plastic parts, plastic cup walls
    "ceramic": (1900.0, 2400.0),  # cup and bowl walls
}
_MATERIALS_OF = {
    "box": ("cardboard", "cardboard", "wood"),
    "cylinder": ("filled", "wood", "hollow_plastic"),
    "sphere": ("fruit", "hollow_plastic"),
    "capsule": ("plastic", "wood"),
    "superellipsoid": ("fruit", "hollow_plastic", "wood"),
    "convex": ("wood", "plastic", "hollow_plastic"),
    "cup": ("ceramic", "plastic"),
    "bowl": ("ceramic", "plastic"),
    "bottle": ("filled", "hollow_plastic"),
}
KIND_CYCLE = ("box", "cylinder", "superellipsoid", "cup", "sphere", "convex", "bottle", "capsule", "box", "bowl",
              "superellipsoid", "cylinder")
KINDS = tuple(sorted(set(KIND_CYCLE)))


def _ring(r: float, z: float, n: int, a0: float = 0.0, a1: float = 2 * np.pi) -> np.ndarray:
    a = np.linspace(a0, a1, n, endpoint=not np.isclose(a1 - a0, 2 * np.pi))
    return np.stack([r * np.cos(a), r * np.sin(a), np.full(n, z)], axis=-1)


def _revolved(profile: np.ndarray, sections: int = 48) -> trimesh.Trimesh:
    m = trimesh.creation.revolve(np.asarray(profile, dtype=float), sections=sections)
    m.merge_vertices()
    if m.volume < 0:
        m.invert()
    return m


def _superellipsoid(rng) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    a, b, c = rng.uniform(0.015, 0.08, 3)
    e1, e2 = rng.uniform(0.3, 1.4, 2)
    s = trimesh.creation.icosphere(subdivisions=3)
    u = s.vertices
    f = (np.abs(u[:, 0] / a) ** (2 / e2) + np.abs(u[:, 1] / b) ** (2 / e2)) ** (e2 / e1) + np.abs(u[:, 2] / c) ** (2 / e1)
    mesh = trimesh.Trimesh(u * f[:, None] ** (-e1 / 2), s.faces, process=True)
    return mesh, [simplify_hull(mesh.vertices)]


def _convex(rng) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    axes = rng.uniform(0.015, 0.1, 3)
    d = rng.normal(size=(int(rng.integers(8, 41)), 3))
    p = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0.6, 1.0, (len(d), 1)) * axes
    hull = simplify_hull(p)
    return hull, [hull]


def _cup(rng) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    rb, h = rng.uniform(0.025, 0.04), rng.uniform(0.06, 0.12)
    rt, t, tb = rb * rng.uniform(1.0, 1.3), rng.uniform(0.003, 0.006), rng.uniform(0.004, 0.008)
    r_out = lambda z: rb + (rt - rb) * z / h
    mesh = _revolved([[0, 0], [rb, 0], [rt, h], [rt - t, h], [r_out(tb) - t, tb], [0, tb]])
    pieces = [np.concatenate([_ring(rb, 0, 32), _ring(r_out(tb), tb, 32)])]
    k = 12
    for j in range(k):
        a0, a1 = 2 * np.pi * j / k, 2 * np.pi * (j + 1) / k
        pieces.append(np.concatenate([_ring(r_out(tb), tb, 4, a0, a1), _ring(rt, h, 4, a0, a1),
                                      _ring(r_out(tb) - t, tb, 4, a0, a1), _ring(rt - t, h, 4, a0, a1)]))
    return mesh, [simplify_hull(p) for p in pieces]


def _bowl(rng) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    rb, rt, h = rng.uniform(0.025, 0.045), rng.uniform(0.06, 0.11), rng.uniform(0.04, 0.08)
    t, tb = rng.uniform(0.004, 0.007), rng.uniform(0.004, 0.008)
    r_out = lambda z: rb + (rt - rb) * np.sin(0.5 * np.pi * z / h)
    zs = np.linspace(tb, h, 8)
    outer = [[r_out(z), z] for z in zs]
    inner = [[r_out(z) - t, z] for z in zs[::-1]]
    mesh = _revolved([[0, 0], [rb, 0]] + outer + inner + [[0, tb]])
    pieces = [np.concatenate([_ring(rb, 0, 32), _ring(r_out(tb), tb, 32)])]
    bands, k = (tb, 0.45 * h, h), 10
    for z0, z1 in zip(bands[:-1], bands[1:]):
        for j in range(k):
            a0, a1 = 2 * np.pi * j / k, 2 * np.pi * (j + 1) / k
            pts = [_ring(r_out(z) - dr, z, 3, a0, a1) for z in (z0, 0.5 * (z0 + z1), z1) for dr in (0.0, t)]
            pieces.append(np.concatenate(pts))
    return mesh, [simplify_hull(p) for p in pieces]


def _bottle(rng) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh]]:
    rb, hb, hs = rng.uniform(0.025, 0.045), rng.uniform(0.08, 0.15), rng.uniform(0.02, 0.05)
    rn, hn = rng.uniform(0.009, 0.015), rng.uniform(0.02, 0.04)
    rm = rn + 0.55 * (rb - rn)  # shoulder midpoint: a rounded shoulder in two frusta
    prof = [[0, 0], [rb, 0], [rb, hb], [rm, hb + 0.6 * hs], [rn, hb + hs], [rn, hb + hs + hn], [0, hb + hs + hn]]
    mesh = _revolved(prof)
    rings = [(rb, 0.0), (rb, hb), (rm, hb + 0.6 * hs), (rn, hb + hs), (rn, hb + hs + hn)]
    pieces = [np.concatenate([_ring(r0, z0, 32), _ring(r1, z1, 32)]) for (r0, z0), (r1, z1) in zip(rings[:-1], rings[1:])]
    return mesh, [simplify_hull(p) for p in pieces]


def _primitive(kind: str, rng) -> PrimitiveGeom:
    if kind == "box":
        dims = np.sort(np.array([rng.uniform(0.02, 0.08), rng.uniform(0.03, 0.16), rng.uniform(0.03, 0.25)]))
        return PrimitiveGeom(kind="box", size=tuple(rng.permutation(dims) / 2))
    if kind == "cylinder":
        return PrimitiveGeom(kind="cylinder", size=(rng.uniform(0.015, 0.05), rng.uniform(0.015, 0.11)))
    if kind == "sphere":
        return PrimitiveGeom(kind="sphere", size=(rng.uniform(0.015, 0.06),))
    return PrimitiveGeom(kind="capsule", size=(rng.uniform(0.01, 0.035), rng.uniform(0.01, 0.08)))


def _primitive_extent(prim: PrimitiveGeom) -> float:
    s = np.asarray(prim.size)
    if prim.kind == "box":
        return float(2 * s.max())
    if prim.kind == "sphere":
        return float(2 * s[0])
    if prim.kind == "cylinder":
        return float(2 * max(s[0], s[1]))
    return float(2 * (s[0] + s[1]))


_MESHES = {"superellipsoid": _superellipsoid, "convex": _convex, "cup": _cup, "bowl": _bowl, "bottle": _bottle}


def _sample(kind: str, rng):
    """(primitive or (mesh, pieces), extent, volume, material, density) within the size and mass ranges."""
    for _ in range(200):
        material = _MATERIALS_OF[kind][int(rng.integers(len(_MATERIALS_OF[kind])))]
        density = float(rng.uniform(*MATERIALS[material]))
        if kind in _MESHES:
            mesh, pieces = _MESHES[kind](rng)
            shape, extent, volume = (mesh, pieces), float(mesh.extents.max()), float(mesh.volume)
        else:
            prim = _primitive(kind, rng)
            shape, volume = prim, primitive_volume(prim)
            extent = _primitive_extent(prim)
        mass = density * volume
        if SIZE_RANGE[0] <= extent <= SIZE_RANGE[1] and MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
            return shape, extent, volume, material, density
    raise RuntimeError(f"procedural {kind}: no sample within the size and mass ranges")  # pragma: no cover


def procedural_objects(n: int = 48, seed: int = 0, *, out_dir: str | Path | None = None,
                       kinds: tuple[str, ...] | None = None) -> list[ObjectSpec]:
    """``n`` seeded household objects; object ``k`` depends only on (``seed``, ``k``), not on ``n``.

    Kinds cycle through :data:`KIND_CYCLE` (48 objects: 8 boxes, 8 cylinders, 8 superellipsoids,
    4 each of spheres, capsules, convex hulls, cups, bowls and bottles) unless ``kinds`` is given.
    Mesh files go to ``out_dir`` (default ``cache_root()/procedural/v<version>-seed<seed>``), written
    atomically once. Densities are effective ones: MuJoCo's mass (density × convex-piece volume)
    equals the material density × the visual mesh's volume.

    Returns:
        ``ObjectSpec``s with ids ``proc<seed>_<k>_<kind>`` and ``source="procedural:<kind>:<material>"``.
    """
    cycle = tuple(kinds) if kinds else KIND_CYCLE
    bad = sorted(set(cycle) - set(KINDS))
    if bad:
        raise ValueError(f"procedural_objects: unknown kinds {bad}; available: {list(KINDS)}")
    root = Path(out_dir) if out_dir is not None else cache_root() / "procedural" / f"v{GENERATOR_VERSION}-seed{seed}"
    out = []
    for k in range(n):
        kind = cycle[k % len(cycle)]
        rng = np.random.default_rng([seed, k, GENERATOR_VERSION])
        oid = f"proc{seed}_{k:02d}_{kind}"
        manifest = root / oid / "object.json"
        if kind in _MESHES and manifest.is_file():  # generated before: its spec, mesh files beside it
            try:
                spec = ObjectSpec.model_validate_json(manifest.read_text())
                if all(Path(r.path).is_file() for r in [spec.visual, *spec.collision]):
                    out.append(spec)
                    continue
            except ValueError:
                pass
        shape, _, volume, material, density = _sample(kind, rng)
        source = f"procedural:{kind}:{material}"
        if isinstance(shape, PrimitiveGeom):
            out.append(ObjectSpec(id=oid, source=source, primitives=[shape], density=density))
            continue
        mesh, pieces = shape
        for j, piece in enumerate(pieces):
            if len(piece.vertices) > MAX_HULL_VERTICES:
                raise DatagenError(f"procedural_objects: {oid} (seed {seed}): hull_{j:02d} has {len(piece.vertices)} "
                                   f"vertices, more than the {MAX_HULL_VERTICES} a hull may have")
        folder = root / oid
        refs = []
        for name, m in [("visual", mesh)] + [(f"hull_{j:02d}", p) for j, p in enumerate(pieces)]:
            path = folder / f"{name}.obj"
            if not path.is_file():
                write_obj(path, m.vertices, m.faces)
            refs.append(MeshRef(path=str(path.resolve()), sha256=sha256_file(path)))
        hull_volume = sum(abs(p.volume) for p in pieces)
        spec = ObjectSpec(id=oid, source=source, visual=refs[0], collision=refs[1:], density=density * volume / hull_volume)
        atomic_write_bytes(manifest, spec.model_dump_json(indent=1).encode())
        out.append(spec)
    return out

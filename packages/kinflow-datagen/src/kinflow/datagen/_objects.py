"""Objects from mesh files: any folder of meshes, YCB (``google_16k`` + URDF) and Google Scanned Objects (MJCF)."""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh
from kinflow.core import MeshRef, ObjectSpec

from ._cache import cache_root, mesh_digest, sha256_file, write_obj
from ._errors import DatagenWarning, MeshError
from ._hulls import CoacdConfig, convex_decomposition
from ._meshes import MAX_HULL_VERTICES, check_mesh, load_mesh, mesh_files, simplify_hull

DEFAULT_DENSITY = 400.0  # kg/m^3: a packaged household item (boxes, bottles, toys) filled loosely
Progress = Callable[[str], None] | None


def object_id(name: str, prefix: str = "") -> str:
    """A safe object id (letters, digits, ``_ . -``) from a file or folder name."""
    return prefix + re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def hull_files(obj_id: str, hulls: Sequence[trimesh.Trimesh], out_dir: str | Path | None = None) -> list[MeshRef]:
    """Write convex pieces as OBJ files (atomically, once) and return their references.

    The folder is ``out_dir`` or ``cache_root()/objects/<id>-<hash>``, so different geometry never
    shares a folder.
    """
    digest = mesh_digest(np.concatenate([h.vertices for h in hulls]), np.concatenate([h.faces for h in hulls]))
    folder = Path(out_dir) if out_dir is not None else cache_root() / "objects" / f"{obj_id}-{digest[:12]}"
    refs = []
    for k, h in enumerate(hulls):
        path = folder / f"hull_{k:02d}.obj"
        if not path.is_file():
            write_obj(path, h.vertices, h.faces)
        refs.append(MeshRef(path=str(path.resolve()), sha256=sha256_file(path)))
    return refs


def mesh_object(path: str | Path, *, id: str | None = None, scale: float = 1.0, mass: float | None = None,
                density: float = DEFAULT_DENSITY, hulls: Sequence[trimesh.Trimesh] | None = None,
                coacd: CoacdConfig = CoacdConfig(), source: str = "mesh", require_watertight: bool = True,
                friction: tuple[float, float, float] = (1.0, 0.3, 0.1), cache_dir: str | Path | None = None) -> ObjectSpec:
    """An object from one mesh file: checks, convex pieces (CoACD unless ``hulls`` are given) and mass.

    Args:
        path: the visual mesh (OBJ / STL / PLY / GLB), in ``scale`` units of metres.
        mass: total mass (kg); otherwise ``density`` × the mesh's enclosed volume.
        hulls: convex pieces in the mesh's units (each is re-hulled to ≤ 64 vertices).
        coacd: decomposition settings when ``hulls`` is None; results cached in ``cache_dir``.
    Returns:
        An ``ObjectSpec`` whose density makes MuJoCo's mass (density × piece volumes) equal ``mass``.
    Raises:
        MeshError: naming the file, when it is unreadable, not watertight or of implausible size.
    """
    path = Path(path)
    mesh = load_mesh(path)
    report = check_mesh(mesh.copy().apply_scale(scale), path, require_watertight=require_watertight)
    if hulls is None:
        pieces = convex_decomposition(mesh, coacd, cache_dir=cache_dir).hulls
    else:
        pieces = tuple(simplify_hull(np.asarray(h.vertices), MAX_HULL_VERTICES) for h in hulls)
        big = max((abs(h.volume) for h in pieces), default=0.0)
        pieces = tuple(h for h in pieces if abs(h.volume) > 1e-6 * big)  # flat slivers add nothing
    oid = id or object_id(path.stem)
    hull_volume = sum(abs(h.volume) for h in pieces) * scale**3
    if hull_volume <= 0:
        raise MeshError(path, "its convex pieces enclose no volume")
    total = mass if mass is not None else density * (report.volume if report.volume > 0 else hull_volume)
    return ObjectSpec(id=oid, source=source, visual=MeshRef(path=str(path.resolve()), sha256=sha256_file(path)),
                      collision=hull_files(oid, pieces), scale=scale, density=total / hull_volume, friction=friction)


def load_mesh_folder(folder: str | Path, *, scale: float = 1.0, density: float = DEFAULT_DENSITY,
                     coacd: CoacdConfig = CoacdConfig(), on_error: Literal["skip", "raise"] = "skip",
                     progress: Progress = None, **kw) -> list[ObjectSpec]:
    """Every mesh file in ``folder`` (and one level below), decomposed with CoACD (cached).

    Args:
        on_error: a file that fails the checks (unreadable, not watertight, implausible size) is
            skipped with a :class:`DatagenWarning` naming it and the reason (``"skip"``), or
            raises its :class:`MeshError` (``"raise"``).
    Raises:
        MeshError: no mesh files, or none of them usable.
    """
    if on_error not in ("skip", "raise"):
        raise ValueError(f"load_mesh_folder: on_error must be 'skip' or 'raise', not {on_error!r}")
    files = mesh_files(folder)
    if not files:
        raise MeshError(folder, "no OBJ / STL / PLY / GLB meshes found")
    out, seen, failed = [], set(), []
    for f in files:
        oid = object_id(f.stem if f.parent == Path(folder) else f"{f.parent.name}_{f.stem}")
        if oid in seen:
            oid = object_id(f"{oid}_{f.suffix[1:]}")
        seen.add(oid)
        if progress:
            progress(oid)
        try:
            out.append(mesh_object(f, id=oid, scale=scale, density=density, coacd=coacd, source=f"mesh:{folder}", **kw))
        except MeshError as exc:
            if on_error == "raise":
                raise
            failed.append(str(exc))
            warnings.warn(f"skipped mesh {exc}", DatagenWarning, stacklevel=2)
    if not out:
        raise MeshError(folder, f"none of the {len(files)} mesh files is usable ({'; '.join(failed[:3])})")
    return out


def _ycb_masses(root: Path) -> dict[str, float]:
    masses = {}
    for urdf in sorted(root.glob("*.urdf")):
        try:
            tree = ET.parse(urdf)
        except ET.ParseError as exc:
            raise MeshError(urdf, f"invalid URDF ({exc})") from None
        mesh = tree.find(".//visual/geometry/mesh")
        m = tree.find(".//inertial/mass")
        if mesh is not None and m is not None:
            try:
                value = float(m.get("value"))
            except (TypeError, ValueError):
                raise MeshError(urdf, f"<inertial><mass value=...> is {m.get('value')!r}, not a number") from None
            if not value > 0:
                raise MeshError(urdf, f"<inertial><mass value=...> is {value:g}; a mass must be positive (kg)")
            masses[Path(mesh.get("filename", "")).parts[0]] = value
    return masses


def load_ycb(root: str | Path, *, hulls: Literal["coacd", "vhacd"] = "coacd", coacd: CoacdConfig = CoacdConfig(),
             names: Sequence[str] | None = None, progress: Progress = None, **kw) -> list[ObjectSpec]:
    """YCB objects: ``<name>/google_16k/textured.obj`` with masses from the URDFs beside the folders.

    Args:
        hulls: ``coacd`` decomposes ``textured.obj`` (cached); ``vhacd`` uses the pieces of the shipped
            ``textured_vhacd.stl`` (fast, but 64–144 small hulls per object).
        names: only these folders (e.g. ``["025_mug"]``).
    """
    root = Path(root)
    masses = _ycb_masses(root)
    folders = sorted(p.parent.parent for p in root.glob("*/google_16k/textured.obj"))
    if names is not None:
        folders = [f for f in folders if f.name in set(names)]
    if not folders:
        raise MeshError(root, "no YCB objects (<name>/google_16k/textured.obj) found")
    out = []
    for f in folders:
        if progress:
            progress(f.name)
        visual = f / "google_16k" / "textured.obj"
        pieces = None
        if hulls == "vhacd":
            stl = visual.with_name("textured_vhacd.stl")
            pieces = [p for p in load_mesh(stl).split(only_watertight=False) if len(p.vertices) >= 4]
        out.append(mesh_object(visual, id=object_id(f.name, "ycb_"), mass=masses.get(f.name), hulls=pieces,
                               coacd=coacd, source=f"ycb:{f.name}", **kw))
    return out


def _gso_meshes(model_xml: Path) -> tuple[Path, list[Path]]:
    try:
        root = ET.parse(model_xml).getroot()
    except ET.ParseError as exc:
        raise MeshError(model_xml, f"invalid MJCF ({exc})") from None
    files = {}
    for m in root.iter("mesh"):
        if not m.get("file"):
            raise MeshError(model_xml, f"<mesh name={m.get('name')!r}> has no file attribute")
        files[m.get("name")] = model_xml.parent / m.get("file")
    visual, collision = None, []
    for g in root.iter("geom"):
        if g.get("type") != "mesh" or g.get("mesh") not in files:
            continue
        if g.get("contype") == "0" and g.get("conaffinity") == "0":
            visual = files[g.get("mesh")]
        else:
            collision.append(files[g.get("mesh")])
    if visual is None:
        raise MeshError(model_xml, "no visual mesh geom (contype=conaffinity=0)")
    return visual, collision


def load_gso(root: str | Path, *, hulls: Literal["source", "coacd"] = "source", coacd: CoacdConfig = CoacdConfig(),
             density: float = DEFAULT_DENSITY, names: Sequence[str] | None = None, progress: Progress = None,
             **kw) -> list[ObjectSpec]:
    """Google Scanned Objects folders (``<name>/model.xml`` with a visual OBJ and convex collision OBJs).

    Args:
        hulls: ``source`` keeps the shipped collision hulls (re-hulled to ≤ 64 vertices); ``coacd``
            decomposes the visual mesh instead.
        density: GSO has no masses; mass = density × enclosed volume.
    """
    root = Path(root)
    models = sorted(root.glob("*/model.xml"))
    if names is not None:
        models = [m for m in models if m.parent.name in set(names)]
    if not models:
        raise MeshError(root, "no Google Scanned Objects (<name>/model.xml) found")
    out = []
    for mx in models:
        if progress:
            progress(mx.parent.name)
        visual, coll = _gso_meshes(mx)
        pieces = [load_mesh(c) for c in coll] if hulls == "source" and coll else None
        out.append(mesh_object(visual, id=object_id(mx.parent.name, "gso_"), density=density, hulls=pieces,
                               coacd=coacd, source=f"gso:{mx.parent.name}", **kw))
    return out


def detect_source(path: str | Path) -> Literal["ycb", "gso", "folder"]:
    """The layout of an object folder: YCB, GSO or a plain folder of meshes."""
    path = Path(path)
    if any(path.glob("*/google_16k/textured.obj")):
        return "ycb"
    if any(path.glob("*/model.xml")):
        return "gso"
    return "folder"


def load_objects(source: str | Path, *, seed: int = 0, progress: Progress = None, **kw) -> list[ObjectSpec]:
    """Objects by name: ``"procedural"`` (the embedded set, generated from ``seed``) or a folder path."""
    if str(source) == "procedural":
        from ._procedural import procedural_objects

        return procedural_objects(seed=seed, **kw)
    path = Path(source)
    if not path.is_dir():
        raise MeshError(path, "object source is neither 'procedural' nor an existing folder")
    kind = detect_source(path)
    loader = {"ycb": load_ycb, "gso": load_gso, "folder": load_mesh_folder}[kind]
    return loader(path, progress=progress, **kw)

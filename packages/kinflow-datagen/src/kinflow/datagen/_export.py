"""Self-contained scene folders: object meshes copied beside the scenes, referenced by relative paths."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from kinflow.core import MeshRef, ObjectSpec, atomic_write_bytes

from ._cache import sha256_bytes, sha256_file
from ._errors import DatagenError

OBJECTS_DIR = "objects"


def _copy(ref: MeshRef, src_base, out_dir: Path, rel: str) -> MeshRef:
    src = ref.resolve(src_base)
    dst = out_dir / rel
    if dst.is_file():
        digest = sha256_file(dst)
        if digest != (ref.sha256 or sha256_file(src)):
            raise DatagenError(f"{dst}: holds different geometry than {src}; write into a fresh folder")
        return MeshRef(path=rel, sha256=digest)
    data = src.read_bytes()
    atomic_write_bytes(dst, data)
    return MeshRef(path=rel, sha256=sha256_bytes(data))


def bundle_objects(objects: Sequence[ObjectSpec], out_dir: str | Path, *, base_dir: str | Path | None = None) -> list[ObjectSpec]:
    """Copy every object's mesh files to ``out_dir/objects/<id>/`` (once, atomically) and return the
    specs with paths relative to ``out_dir``, so scenes saved in ``out_dir`` travel with their meshes.

    Raises:
        DatagenError: a file already in ``out_dir`` differs from the one to be copied (another library).
    """
    out_dir = Path(out_dir)
    out = []
    for obj in objects:
        folder = f"{OBJECTS_DIR}/{obj.id}"
        visual = None
        if obj.visual is not None:
            suffix = Path(obj.visual.path).suffix.lower() or ".obj"
            visual = _copy(obj.visual, base_dir, out_dir, f"{folder}/visual{suffix}")
        hulls = [_copy(r, base_dir, out_dir, f"{folder}/hull_{k:02d}{Path(r.path).suffix.lower()}")
                 for k, r in enumerate(obj.collision)]
        out.append(obj.model_copy(update={"visual": visual, "collision": hulls}))
    return out

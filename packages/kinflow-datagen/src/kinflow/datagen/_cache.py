"""The on-disk cache (``$KINFLOW_CACHE`` or ``~/.cache/kinflow``) and atomic writers for mesh files."""

from __future__ import annotations

import hashlib
import io
import os
from pathlib import Path

import numpy as np
from kinflow.core import atomic_write_bytes


def cache_root() -> Path:
    """``$KINFLOW_CACHE``, else ``$XDG_CACHE_HOME/kinflow``, else ``~/.cache/kinflow``."""
    base = os.environ.get("KINFLOW_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "kinflow")
    return Path(base)


def hull_cache_dir() -> Path:
    """Where convex decompositions are kept: ``cache_root() / "hulls"``."""
    return cache_root() / "hulls"


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def mesh_digest(vertices: np.ndarray, faces: np.ndarray, *extra: str) -> str:
    """Content hash of a mesh (float64 vertices, int64 faces) and extra strings (e.g. a config)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    for e in extra:
        h.update(e.encode())
    return h.hexdigest()


def obj_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """A minimal Wavefront OBJ (``v`` and ``f`` lines, 1-based), deterministic to the byte."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64) + 1
    lines = [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in v] + [f"f {a} {b} {c}" for a, b, c in f]
    return ("\n".join(lines) + "\n").encode()


def write_obj(path: str | Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """Write an OBJ atomically (temp file + rename)."""
    return atomic_write_bytes(path, obj_bytes(vertices, faces))


def write_npz(path: str | Path, **arrays: np.ndarray) -> Path:
    """Write a compressed NPZ atomically; object arrays are refused (loads use ``allow_pickle=False``)."""
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise TypeError(f"write_npz: '{k}' is an object array; it cannot be stored without pickles")
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())

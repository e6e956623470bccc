"""Schemas the pipeline exchanges: objects, scenes (JSON) and grasp sets (NPZ arrays, no pickles)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ._errors import KinflowError
from ._gripper_spec import Pose

SCENE_SCHEMA_VERSION = 1
GRASPS_SCHEMA_VERSION = 1


class SchemaError(KinflowError, ValueError):
    """A scene, object or grasp file does not match its schema."""

    def __init__(self, source: str | Path | None, field: str | None, message: str):
        self.source, self.field = (str(source) if source else None), field
        where = ": ".join(p for p in (self.source, f"field '{field}'" if field else None) if p)
        super().__init__(f"{where}: {message}" if where else message)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def first_error(exc: ValidationError) -> tuple[str, str]:
    """(field, message) of a pydantic error's first entry: ``objects[0].pose.pos[1]``, "... (+2 more)"."""
    err = exc.errors()[0]
    field = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in err["loc"]).replace(".[", "[")
    more = f" (+{len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
    return field, f"{err['msg'].removeprefix('Value error, ')}{more}"


def _validate(cls, data, source):
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        field, msg = first_error(exc)
        raise SchemaError(source, field or None, msg) from None


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temp file + rename, so no reader sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".partial")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a dataset should be readable like any file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class MeshRef(_Model):
    """A mesh file; ``path`` absolute or relative to the file that refers to it."""

    path: str
    sha256: str | None = None

    def resolve(self, base: str | Path | None = None) -> Path:
        p = Path(self.path)
        return p if p.is_absolute() or base is None else Path(base) / p


class PrimitiveGeom(_Model):
    """An analytic shape: box (half extents), sphere (radius), capsule / cylinder (radius, half length)."""

    kind: Literal["box", "sphere", "capsule", "cylinder"]
    size: tuple[float, ...]
    pose: Pose = Pose()

    @model_validator(mode="after")
    def _sizes(self):
        n = {"box": 3, "sphere": 1, "capsule": 2, "cylinder": 2}[self.kind]
        if len(self.size) != n or min(self.size) <= 0:
            raise ValueError(f"{self.kind} needs {n} positive size values, got {list(self.size)}")
        return self


class ObjectSpec(_Model):
    """A rigid object: visual mesh, convex collision pieces and/or primitives, scale, mass or density."""

    id: str
    source: str = "unknown"
    visual: MeshRef | None = None
    collision: list[MeshRef] = []
    primitives: list[PrimitiveGeom] = []
    scale: float = Field(1.0, gt=0)
    mass: float | None = Field(None, gt=0)
    density: float | None = Field(None, gt=0)
    friction: tuple[float, float, float] = (1.0, 0.3, 0.1)  # sliding, torsional, rolling (the reference's objects)

    @model_validator(mode="after")
    def _geometry(self):
        if not self.collision and not self.primitives:
            raise ValueError("an object needs collision meshes or primitives")
        if self.mass is None and self.density is None:
            raise ValueError("give mass or density")
        return self


class TableSpec(_Model):
    """A box table whose top face is at ``height`` (z), centred at the origin."""

    half_extents: tuple[float, float, float] = (0.4, 0.4, 0.02)
    height: float = 0.0
    friction: tuple[float, float, float] = (1.0, 0.1, 0.1)  # the reference's lift-world table


class PlacedObject(_Model):
    object: ObjectSpec
    pose: Pose


class RemovedObject(_Model):
    id: str
    reason: str


class SceneSpec(_Model):
    """Objects with poses (and a table) in the scene frame; ``seed`` and provenance make it reproducible."""

    schema_version: Literal[1] = SCENE_SCHEMA_VERSION
    id: str
    table: TableSpec | None = None
    objects: list[PlacedObject]
    seed: int | None = None
    provenance: dict[str, Any] = {}
    removed: list[RemovedObject] = []

    def object(self, object_id: str) -> PlacedObject:
        for o in self.objects:
            if o.object.id == object_id:
                return o
        raise KeyError(f"scene '{self.id}' has no object '{object_id}' (objects: {[o.object.id for o in self.objects]})")

    def save(self, path: str | Path) -> Path:
        return atomic_write_bytes(path, self.model_dump_json(indent=1).encode())

    @classmethod
    def load(cls, path: str | Path, *, root: str | Path | None = None, hashes: dict | None = None) -> "SceneSpec":
        """Read a scene JSON. With ``root`` (a dataset or scene folder from elsewhere), every mesh path
        must be relative and stay inside ``root``, and meshes with a stored ``sha256`` must match it
        (``hashes``: a cache of digests already checked, path -> digest)."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise SchemaError(path, None, "scene file not found") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SchemaError(path, None, f"not valid JSON ({exc})") from None
        scene = _validate(cls, data, path)
        if root is not None:
            check_meshes(scene, path, Path(root), hashes)
        return scene


def folder_root(path: str | Path) -> Path | None:
    """The kinflow folder a scene file belongs to (the nearest of its folder and the one above that
    holds a dataset ``manifest.json`` or a scenes ``generate.json``), None for a scene on its own:
    paths in a kinflow folder must stay inside it, a hand-written scene may name any mesh."""
    here = Path(path).resolve().parent
    for d in (here, here.parent):
        if (d / "manifest.json").is_file() or (d / "generate.json").is_file():
            return d
    return None


def outside(root: Path, rel: str, base: Path | None = None) -> str:
    """Why ``rel`` (relative to ``base``, default ``root``) does not name a file inside ``root``; ""
    when it does. Refused: absolute paths, ``..`` components, and paths that resolve outside
    ``root`` through a symbolic link."""
    from pathlib import PurePosixPath, PureWindowsPath

    if not rel:
        return "empty path"
    if PurePosixPath(rel).is_absolute() or PureWindowsPath(rel).is_absolute() or rel.startswith("~"):
        return f"absolute path '{rel}' (paths here are relative to {root})"
    if ".." in PurePosixPath(rel.replace("\\", "/")).parts:
        return f"path '{rel}' leaves {root} ('..')"
    full = (base or root) / rel
    real, top = full.resolve(), root.resolve()
    if real != top and top not in real.parents:
        return f"path '{rel}' resolves to {real}, outside {root} (a symbolic link?)"
    return ""


def check_meshes(scene: "SceneSpec", path: Path, root: Path, hashes: dict | None = None) -> None:
    """Mesh paths of ``scene`` (read from ``path``) stay inside ``root``; stored digests match."""
    import hashlib

    for i, placed in enumerate(scene.objects):
        refs = ([("visual", placed.object.visual)] if placed.object.visual is not None else []) + \
            [(f"collision[{k}]", r) for k, r in enumerate(placed.object.collision)]
        for name, ref in refs:
            field = f"objects[{i}].object.{name}.path"
            why = outside(root, ref.path, path.parent)
            if why:
                raise SchemaError(path, field, why)
            if ref.sha256 is None:
                continue
            f = ref.resolve(path.parent)
            if not f.is_file():
                raise SchemaError(path, field, f"mesh file {f} not found")
            key = (str(f), f.stat().st_size, f.stat().st_mtime_ns)
            digest = hashes.get(key) if hashes is not None else None
            if digest is None:
                digest = hashlib.sha256(f.read_bytes()).hexdigest()
                if hashes is not None:
                    hashes[key] = digest
            if digest != ref.sha256:
                raise SchemaError(path, field, f"mesh file {f} does not match its sha256 (corrupted or replaced)")


def numpy_load_error(path: str | Path, exc: BaseException) -> str:
    """Why ``np.load(path, allow_pickle=False)`` failed, in words: NumPy calls any file it does not
    recognise (a text file, an HTML page) "pickled data"."""
    try:
        with open(path, "rb") as f:
            head = f.read(6)
    except OSError as e:
        return str(e)
    if not head.startswith((b"\x93NUMPY", b"PK")):
        return f"not a NumPy file (.npy / .npz): it starts with {head!r}"
    if "pickle" in str(exc) or "Object arrays" in str(exc):
        return "holds Python objects, which are refused (no pickles)"
    return f"{type(exc).__name__}: {exc}"


RIGID_TOLERANCE = 1e-3  # |R^T R - I| of a grasp pose (float32 poses from a network pass)


class GraspSet:
    """Grasps of one gripper as arrays (never lists of dicts).

    Attributes:
        gripper: gripper name; ``gripper_version`` its spec version.
        poses: (N, 4, 4) ``T_scene_base`` of the gripper's base link.
        dofs: (N, D) DoF vectors in the spec's order.
        object_ids: (N,) str, the object each grasp targets ("" when unknown).
        labels: optional (N,) int8 (1 success, 0 failure, -1 unknown).
        scores: optional (N,) float32.
    """

    def __init__(self, gripper: str, poses, dofs, object_ids=None, labels=None, scores=None,
                 gripper_version: str = "", scene_id: str = "", extra: dict[str, np.ndarray] | None = None):
        self.gripper, self.gripper_version, self.scene_id = gripper, gripper_version, scene_id
        self.poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        n = self.poses.shape[0]
        d = np.asarray(dofs, dtype=np.float64)
        self.dofs = d.reshape(n, -1) if d.size else d.reshape(n, d.shape[-1] if d.ndim == 2 else 0)
        self.object_ids = np.asarray([""] * n if object_ids is None else object_ids, dtype=str).reshape(n)
        self.labels = None if labels is None else np.asarray(labels, dtype=np.int8).reshape(n)
        self.scores = None if scores is None else np.asarray(scores, dtype=np.float32).reshape(n)
        self.extra = {k: np.asarray(v) for k, v in (extra or {}).items()}
        for k, v in self.extra.items():
            if v.shape[:1] != (n,):
                raise SchemaError(None, f"extra.{k}", f"expected {n} rows, got shape {v.shape}")
        if not np.all(np.isfinite(self.poses)) or not np.all(np.isfinite(self.dofs)):
            raise SchemaError(None, "poses", "poses and dofs must be finite")
        self.source: str | None = None  # the file it was loaded from
        if n:
            R = self.poses[:, :3, :3]
            err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
            bad = np.flatnonzero((err > RIGID_TOLERANCE) | (np.linalg.det(R) < 0)
                                 | (np.abs(self.poses[:, 3] - [0, 0, 0, 1]).max(axis=1) > RIGID_TOLERANCE))
            if len(bad):
                raise SchemaError(None, f"poses[{bad[0]}]", f"not a rigid transform (rotation error {err[bad[0]]:.2g}, "
                                  f"det {np.linalg.det(R[bad[0]]):.3g}; {len(bad)} of {n} poses)")

    def __len__(self) -> int:
        return self.poses.shape[0]

    def subset(self, idx) -> "GraspSet":
        idx = np.asarray(idx)
        gs = GraspSet(self.gripper, self.poses[idx], self.dofs[idx], self.object_ids[idx],
                      None if self.labels is None else self.labels[idx], None if self.scores is None else self.scores[idx],
                      self.gripper_version, self.scene_id, {k: v[idx] for k, v in self.extra.items()})
        gs.source = self.source
        return gs

    def save(self, path: str | Path) -> Path:
        import io

        arrays = {
            "schema_version": np.array(GRASPS_SCHEMA_VERSION),
            "gripper": np.array(self.gripper),
            "gripper_version": np.array(self.gripper_version),
            "scene_id": np.array(self.scene_id),
            "poses": self.poses,
            "dofs": self.dofs,
            "object_ids": self.object_ids,
        }
        if self.labels is not None:
            arrays["labels"] = self.labels
        if self.scores is not None:
            arrays["scores"] = self.scores
        for k, v in self.extra.items():
            if v.dtype == object:
                raise SchemaError(path, f"extra.{k}", "object arrays cannot be stored")
            arrays[f"extra.{k}"] = v
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> "GraspSet":
        path = Path(path)
        if not path.is_file():
            raise SchemaError(path, None, "grasp file not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:
            raise SchemaError(path, None, f"not a readable grasp file ({numpy_load_error(path, exc)})") from None
        for key in ("schema_version", "gripper", "poses", "dofs"):
            if key not in data:
                raise SchemaError(path, key, "missing")
        if int(data["schema_version"]) != GRASPS_SCHEMA_VERSION:
            raise SchemaError(path, "schema_version", f"unsupported version {int(data['schema_version'])}")
        poses = data["poses"]
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise SchemaError(path, "poses", f"expected (N, 4, 4), got {poses.shape}")
        if data["dofs"].ndim != 2 or data["dofs"].shape[0] != poses.shape[0]:
            raise SchemaError(path, "dofs", f"expected ({poses.shape[0]}, D), got {data['dofs'].shape}")
        try:
            gs = cls(str(data["gripper"]), poses, data["dofs"], data.get("object_ids"), data.get("labels"),
                     data.get("scores"), str(data.get("gripper_version", "")), str(data.get("scene_id", "")),
                     {k[6:]: v for k, v in data.items() if k.startswith("extra.")})
        except SchemaError as exc:
            raise SchemaError(path, exc.field, str(exc).split(": ", 1)[-1]) from None
        except (TypeError, ValueError) as exc:
            raise SchemaError(path, None, f"not a grasp file ({exc})") from None
        gs.source = str(path)
        return gs

    def check_gripper(self, spec) -> None:
        """Raise if the grasps are not ``spec``'s: its name, its DoF width, DoFs within its limits
        (1e-6 of slack); warn when they were made for another version of its spec."""
        if self.gripper != spec.name:
            raise SchemaError(self.source, "gripper", f"grasps are for '{self.gripper}', not '{spec.name}'")
        if self.dofs.shape[1] != spec.n_dofs:
            raise SchemaError(self.source, "dofs", f"'{spec.name}' has {spec.n_dofs} DoF, grasps have {self.dofs.shape[1]}")
        if len(self) and spec.n_dofs:
            lo, hi = np.asarray(spec.lower) - 1e-6, np.asarray(spec.upper) + 1e-6
            out = (self.dofs < lo) | (self.dofs > hi)
            if out.any():
                i, j = map(int, np.argwhere(out)[0])
                raise SchemaError(self.source, f"dofs[{i}]", f"{spec.dof_names[j]} = {self.dofs[i, j]:.4g} is outside its "
                                  f"limits [{spec.lower[j]:.4g}, {spec.upper[j]:.4g}] ({int(out.any(axis=1).sum())} of "
                                  f"{len(self)} grasps)")
        if self.gripper_version and self.gripper_version != spec.version:
            import warnings

            warnings.warn(f"{self.source or 'grasps'}: made for {spec.name} {self.gripper_version}, judged with "
                          f"{spec.name} {spec.version}", UserWarning, stacklevel=2)

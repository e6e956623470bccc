"""The kinflow dataset: a folder of atomically written files and a manifest (format in docs/dataset.md).

    DIR/manifest.json                      written last, by the coordinator only
    DIR/scenes/                            a ``kinflow scenes generate`` folder: <scene>.json (SceneSpec),
                                           <scene>.cloud.npz (PointCloud), objects/ (bundled meshes)
    DIR/objects/<object>/<gripper>.npz     object-frame grasps that passed the impulse test
    DIR/grasps/<scene>/<gripper>.npz       scene-frame grasps with lift-test labels (GraspSet)
    DIR/grasps/<scene>/<gripper>.json      per-stage yields of that unit

Every file has exactly one writer (its work unit) and appears only complete (temp + rename).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import zipfile
from collections import defaultdict
from pathlib import Path
from typing import Iterator

import numpy as np

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ._errors import KinflowError
from ._scene import GraspSet, SceneSpec, atomic_write_bytes, first_error, numpy_load_error, outside

FORMAT = "kinflow-dataset"
VERSION = 1


def merge_reasons(into: dict, more: dict) -> dict:
    """Add yields' stage -> reason -> count mappings into ``into`` (in place; returns it)."""
    for stage, counts in (more or {}).items():
        dst = into.setdefault(stage, {})
        for r, n in (counts or {}).items():
            dst[r] = dst.get(r, 0) + int(n)
    return into


class DatasetError(KinflowError, ValueError):
    """A dataset folder or one of its files is missing, corrupt or inconsistent."""


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def split_of(scene_id: str, test_fraction: float) -> str:
    """Deterministic train / test split by a hash of the scene id."""
    h = int(hashlib.sha256(scene_id.encode()).hexdigest()[:8], 16) / 0xFFFFFFFF
    return "test" if h < test_fraction else "train"


class Layout:
    """Paths inside a dataset folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def scene(self, sid: str) -> Path:
        return self.root / "scenes" / f"{sid}.json"

    def cloud(self, sid: str) -> Path:
        return self.root / "scenes" / f"{sid}.cloud.npz"

    @property
    def scenes_dir(self) -> Path:
        return self.root / "scenes"

    def object_grasps(self, oid: str, gripper: str) -> Path:
        return self.root / "objects" / oid / f"{gripper}.npz"

    def grasps(self, sid: str, gripper: str) -> Path:
        return self.root / "grasps" / sid / f"{gripper}.npz"

    def yields(self, sid: str, gripper: str) -> Path:
        return self.root / "grasps" / sid / f"{gripper}.json"

    @property
    def manifest(self) -> Path:
        return self.root / "manifest.json"

    def rel(self, p: Path) -> str:
        return p.relative_to(self.root).as_posix()


@dataclasses.dataclass(frozen=True)
class CloudArrays:
    """A scene point cloud as stored in a dataset (``kinflow.datagen.PointCloud`` writes it)."""

    points: np.ndarray  # (P, 3) float32, scene frame
    normals: np.ndarray  # (P, 3)
    object_index: np.ndarray  # (P,) int16, -1 = table

    def __len__(self) -> int:
        return len(self.points)


def load_cloud(path: Path) -> CloudArrays:
    """Read a point cloud NPZ (no pickles); a missing file or field is one error naming the file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in ("points", "normals", "object_index") if k in z.files}
    except FileNotFoundError:
        raise DatasetError(f"{path}: point cloud file not found") from None
    except Exception as exc:
        raise DatasetError(f"{path}: not a readable point cloud ({numpy_load_error(path, exc)})") from None
    for key in ("points", "normals", "object_index"):
        if key not in d:
            raise DatasetError(f"{path}: field '{key}' missing")
    if d["points"].ndim != 2 or d["points"].shape[1] != 3 or d["normals"].shape != d["points"].shape:
        raise DatasetError(f"{path}: field 'points' must be (P, 3) with matching normals, got {d['points'].shape}")
    if not np.all(np.isfinite(d["points"])):
        raise DatasetError(f"{path}: field 'points' holds NaN or infinite values")
    return CloudArrays(d["points"].astype(np.float32), d["normals"].astype(np.float32), d["object_index"].astype(np.int16))


def remove_temporaries(root: str | Path) -> int:
    """Delete the ``.*.partial`` temporaries that killed writers left anywhere in a dataset folder
    (call before any writer starts); returns how many were removed."""
    n = 0
    for p in Path(root).rglob(".*.partial"):
        if p.is_file():
            p.unlink(missing_ok=True)
            n += 1
    return n


def write_manifest(root: str | Path, *, config: dict, grippers: dict[str, str], test_fraction: float,
                   scenes: list[str] | None = None) -> dict:
    """Scan the folder's complete files, checksum them and write ``manifest.json`` (coordinator only).

    ``scenes``: the scene ids the dataset holds (default: every scene file of the folder); scenes
    made for a larger count than the one asked for stay in the folder, outside the manifest."""
    lay = Layout(root)
    if scenes is None:
        scenes = sorted(p.stem for p in lay.scenes_dir.glob("*.json") if not p.name.startswith(("generate", ".")))
    entries, sums, yields = [], {}, {}
    for sid in scenes:
        files = {"scene": lay.scene(sid)}
        if lay.cloud(sid).is_file():
            files["cloud"] = lay.cloud(sid)
        for g in grippers:
            if lay.grasps(sid, g).is_file():
                files[f"grasps/{g}"] = lay.grasps(sid, g)
                if lay.yields(sid, g).is_file():
                    files[f"yields/{g}"] = lay.yields(sid, g)
                    yields[f"{sid}/{g}"] = json.loads(lay.yields(sid, g).read_text())
        for p in files.values():
            sums[lay.rel(p)] = sha256_of(p)
        entries.append({"id": sid, "split": split_of(sid, test_fraction), "files": {k: lay.rel(p) for k, p in files.items()}})
    for p in sorted((lay.root / "objects").glob("*/*.npz")):
        sums[lay.rel(p)] = sha256_of(p)
    # what the units depend on besides their own files: the settings, and the meshes the scenes name
    extra = [lay.root / "datagen.json", lay.scenes_dir / "generate.json"]
    extra += sorted(p for p in (lay.scenes_dir / "objects").rglob("*") if p.is_file() and not p.name.endswith(".partial"))
    for p in extra:
        if p.is_file():
            sums[lay.rel(p)] = sha256_of(p)
    manifest = {"format": FORMAT, "version": VERSION, "written": time.strftime("%Y-%m-%dT%H:%M:%S"), "config": config,
                "grippers": grippers, "test_fraction": test_fraction, "scenes": entries, "checksums": sums, "yields": yields}
    atomic_write_bytes(lay.manifest, json.dumps(manifest, indent=1, sort_keys=True).encode())
    return manifest


class _ManifestScene(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str = Field(pattern=r"^[A-Za-z0-9_.\-]+$")
    split: Literal["train", "test"]
    files: dict[str, str]

    @model_validator(mode="after")
    def _has_scene(self):
        if "scene" not in self.files:
            raise ValueError("needs a 'scene' file")
        return self


class _Manifest(BaseModel):
    """The manifest's schema (docs/dataset.md); unknown top-level keys are kept for newer writers."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    format: str
    version: int
    written: str = ""
    config: dict = {}
    grippers: dict[str, str]
    test_fraction: float = Field(ge=0, le=1)
    scenes: list[_ManifestScene]
    checksums: dict[str, str]
    yields: dict[str, dict] = {}


def _manifest_error(path: Path, exc: ValidationError) -> "DatasetError":
    field, msg = first_error(exc)
    return DatasetError(f"{path}: field '{field}': {msg}")


class Dataset:
    """Read a kinflow dataset folder.

    Every path the manifest or a scene names must stay inside the folder (relative, no ``..``, no
    symbolic link out); meshes are checked against their stored sha256 when a scene is loaded."""

    def __init__(self, root: str | Path):
        self.layout = Layout(root)
        self.root = self.layout.root
        path = self.layout.manifest
        if not path.is_file():
            raise DatasetError(f"{path}: no manifest (not a kinflow dataset, or generation has not finished)")
        try:
            self.manifest = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DatasetError(f"{path}: manifest is not valid JSON ({exc})") from None
        if self.manifest.get("format") != FORMAT:
            raise DatasetError(f"{path}: field 'format' is {self.manifest.get('format')!r}, expected {FORMAT!r}")
        if self.manifest.get("version") != VERSION:
            raise DatasetError(f"{path}: field 'version' is {self.manifest.get('version')!r}, this reader reads {VERSION}")
        try:
            _Manifest.model_validate(self.manifest)
        except ValidationError as exc:
            raise _manifest_error(path, exc) from None
        for i, e in enumerate(self.manifest["scenes"]):
            for key, rel in e["files"].items():
                self._inside(rel, f"scenes[{i}].files.{key}")
        for rel in self.manifest["checksums"]:
            self._inside(rel, f"checksums.{rel}")
        self._scenes = {e["id"]: e for e in self.manifest["scenes"]}
        if len(self._scenes) != len(self.manifest["scenes"]):
            raise DatasetError(f"{path}: field 'scenes': a scene id is listed twice")
        self._hashes: dict = {}

    def _inside(self, rel: str, field: str) -> Path:
        why = outside(self.root, rel)
        if why:
            raise DatasetError(f"{self.layout.manifest}: field '{field}': {why}")
        return self.root / rel

    @property
    def grippers(self) -> list[str]:
        return sorted(self.manifest["grippers"])

    def scene_ids(self, split: str | None = None) -> list[str]:
        return [s for s, e in self._scenes.items() if split is None or e["split"] == split]

    def scene(self, sid: str) -> SceneSpec:
        """The scene, its mesh paths checked to stay in the dataset and its meshes against their sha256."""
        return SceneSpec.load(self.root / self._entry(sid)["files"]["scene"], root=self.root, hashes=self._hashes)

    def cloud(self, sid: str) -> "CloudArrays":
        """The scene's point cloud arrays (``points``, ``normals``, ``object_index``)."""
        f = self._entry(sid)["files"].get("cloud")
        if f is None:
            raise DatasetError(f"{self.root}: scene '{sid}' has no point cloud")
        return load_cloud(self.root / f)

    def grasps(self, sid: str, gripper: str) -> GraspSet | None:
        f = self._entry(sid)["files"].get(f"grasps/{gripper}")
        return None if f is None else GraspSet.load(self.root / f)

    def _entry(self, sid: str) -> dict:
        try:
            return self._scenes[sid]
        except KeyError:
            raise DatasetError(f"{self.root}: no scene '{sid}' (scenes: {len(self._scenes)})") from None

    def units(self, split: str | None = "train", grippers: list[str] | None = None,
              min_held: int = 1) -> list[tuple[str, str]]:
        """(scene, gripper) pairs that have at least ``min_held`` (≥ 1) successful grasps."""
        out = []
        for sid in self.scene_ids(split):
            for g in grippers or self.grippers:
                y = self.manifest["yields"].get(f"{sid}/{g}")
                if y is not None and y.get("held", 0) >= max(1, min_held):
                    out.append((sid, g))
        return out

    def batches(self, *, units_per_gripper: int | dict[str, int] = 1, grasps_per_scene: int = 128,
                split: str = "train", grippers: list[str] | None = None, seed: int = 0, start: int = 0,
                stop: int | None = None, min_held: int = 1) -> Iterator[dict]:
        """Training batches with a fixed composition, so every batch has the same shapes.

        Each batch holds ``units_per_gripper[g]`` (scene, gripper) units of every gripper ``g``
        (grippers of different DoF side by side, no padding), ``grasps_per_scene`` held grasps each
        (drawn with replacement when a unit has fewer); a unit with fewer than ``min_held`` held
        grasps is left out (as the reference keeps only scenes with enough stable grasps). Batch ``b``
        depends only on (seed, b), so
        ``start=k`` resumes exactly where batch ``k`` would have been.

        Yields:
            dicts with ``step``; ``points`` (S, P, 3) float32, S = Σ units; ``units`` [(scene, gripper)];
            ``grippers``: {name: {``scene`` (n,) index into points, ``poses`` (n, G, 4, 4), ``dofs`` (n, G, D)}}.
        """
        names = sorted(grippers or self.grippers)
        per = {g: [u for u in self.units(split, [g], min_held)] for g in names}
        empty = [g for g in names if not per[g]]
        if empty:
            least = "held grasps" if min_held <= 1 else f"at least {min_held} held grasps (min_scene_grasps)"
            raise DatasetError(f"{self.root}: no {split} scene has {least} for {empty}")
        k = {g: units_per_gripper if isinstance(units_per_gripper, int) else units_per_gripper.get(g, 0) for g in names}
        cache: dict[tuple[str, str], GraspSet] = {}
        clouds: dict[str, np.ndarray] = {}
        b = start
        while stop is None or b < stop:
            pts, groups, chosen = [], {}, []
            for gi, g in enumerate(names):
                units = per[g]
                idx = []
                for j in range(k[g]):
                    flat = b * k[g] + j
                    epoch, pos = divmod(flat, len(units))
                    perm = np.random.default_rng([seed, gi, epoch]).permutation(len(units))
                    idx.append(units[perm[pos]])
                rng = np.random.default_rng([seed, gi, b, 1])
                grp = {"scene": [], "poses": [], "dofs": []}
                for sid, _ in idx:
                    if sid not in clouds:
                        clouds[sid] = self.cloud(sid).points
                    if (sid, g) not in cache:
                        gs = self.grasps(sid, g)
                        cache[(sid, g)] = gs.subset(np.flatnonzero(gs.labels == 1)) if gs.labels is not None else gs
                    gs = cache[(sid, g)]
                    pick = rng.choice(len(gs), size=grasps_per_scene, replace=len(gs) < grasps_per_scene)
                    grp["scene"].append(len(pts))
                    pts.append(clouds[sid])
                    grp["poses"].append(gs.poses[pick])
                    grp["dofs"].append(gs.dofs[pick])
                    chosen.append((sid, g))
                if idx:
                    groups[g] = {key: np.asarray(v) for key, v in grp.items()}
            yield {"step": b, "points": np.stack(pts).astype(np.float32), "units": chosen, "grippers": groups}
            b += 1

    def info(self) -> dict:
        """Counts per gripper: scenes, grasps tested, held; summed per-stage yields."""
        per: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        for key, y in self.manifest["yields"].items():
            g = key.split("/")[-1]
            per[g]["scenes"] += 1
            for k, v in y.items():
                if isinstance(v, (int, float)):
                    per[g][k] += v
                elif k == "reasons" and isinstance(v, dict):
                    merge_reasons(per[g].setdefault("reasons", {}), v)
        splits = defaultdict(int)
        for e in self._scenes.values():
            splits[e["split"]] += 1
        return {"scenes": len(self._scenes), "splits": dict(splits), "grippers": {g: dict(v) for g, v in sorted(per.items())}}

    def verify(self) -> list[str]:
        """Problems found (empty when intact): missing files, checksum mismatches, unreadable files,
        meshes that do not match their scene's sha256, yields that differ from their unit's file."""
        problems = []
        for rel, digest in sorted(self.manifest["checksums"].items()):
            p = self.root / rel
            if not p.is_file():
                problems.append(f"{p}: missing")
                continue
            if sha256_of(p) != digest:
                problems.append(f"{p}: checksum mismatch (corrupted or modified)")
                continue
            try:
                if rel.endswith(".cloud.npz"):
                    load_cloud(p)
                elif rel.startswith("scenes/") and rel.endswith(".json") and rel != "scenes/generate.json":
                    SceneSpec.load(p, root=self.root, hashes=self._hashes)
                elif rel.startswith(("grasps/", "objects/")) and rel.endswith(".npz"):
                    GraspSet.load(p)
                elif rel.endswith(".json"):
                    json.loads(p.read_text())
            except (KinflowError, ValueError, zipfile.BadZipFile) as exc:
                problems.append(f"{p}: unreadable ({exc})")
        sums = self.manifest["checksums"]
        for sid, e in self._scenes.items():
            for key, rel in e["files"].items():
                if rel not in sums:
                    problems.append(f"{self.root / rel}: scene '{sid}' file '{key}' has no checksum in the manifest")
        for key, y in sorted(self.manifest["yields"].items()):
            sid, _, g = key.rpartition("/")
            rel = self._scenes.get(sid, {}).get("files", {}).get(f"yields/{g}")
            if rel is None:
                problems.append(f"{self.layout.manifest}: field 'yields.{key}': no such scene unit")
                continue
            try:
                on_disk = json.loads((self.root / rel).read_text())
            except (OSError, ValueError):
                continue  # already reported above
            if on_disk != y:
                problems.append(f"{self.layout.manifest}: field 'yields.{key}' differs from {self.root / rel}")
        return problems


def merge_datasets(sources: list[str | Path], out: str | Path) -> dict:
    """One dataset from several made on the same scenes for different grippers (e.g. one
    ``kinflow datagen`` run per gripper, each with its own options): the union of their scenes and
    grippers in a new folder ``out``. Every source is read as a dataset first; a scene that two
    sources hold must be the same scene (same scene file and cloud, by checksum), the splits must
    agree (same ``test_fraction``) and a gripper may come from one source only, or nothing is written.
    The merged manifest's ``config`` lists each source's settings. Returns the manifest."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out}: the merged dataset's folder must be new or empty")
    if len(sources) < 2:
        raise DatasetError("merge needs at least two dataset folders")
    dss = [Dataset(s) for s in sources]
    fractions = {float(d.manifest["test_fraction"]) for d in dss}
    if len(fractions) > 1:
        each = ", ".join(f"{d.root}: {d.manifest['test_fraction']}" for d in dss)
        raise DatasetError(f"{dss[1].layout.manifest}: field 'test_fraction' differs between the sources ({each}): "
                           "their splits disagree")
    owner: dict[str, Path] = {}
    for d in dss:
        for g in d.manifest["grippers"]:
            if g in owner:
                raise DatasetError(f"{d.layout.manifest}: field 'grippers': '{g}' is also in {owner[g]}; "
                                   "merge datasets of different grippers")
            owner[g] = d.root
    files: dict[str, tuple[str, Path]] = {}  # rel -> (sha256, source root)
    for d in dss:
        for rel, digest in d.manifest["checksums"].items():
            if rel == "datagen.json":  # each source's settings go into the merged manifest's config
                continue
            if rel == "scenes/generate.json" and rel in files:  # the scene settings; "n" is the last run's count
                mine, theirs = (json.loads((r / rel).read_text()) for r in (d.root, files[rel][1]))
                if {**mine, "n": 0} == {**theirs, "n": 0}:
                    if mine.get("n", 0) > theirs.get("n", 0):
                        files[rel] = (digest, d.root)
                    continue
            if rel in files and files[rel][0] != digest:
                raise DatasetError(f"{d.root / rel}: differs from {files[rel][1] / rel}; the sources were not made on "
                                   "the same scenes (same seed, object set, points and resolution)")
            files.setdefault(rel, (digest, d.root))
    lay = Layout(out)
    for rel, (digest, root) in sorted(files.items()):  # the manifest comes last: until then the folder is no dataset
        data = (root / rel).read_bytes()
        if hashlib.sha256(data).hexdigest() != digest:  # checked before it is written anywhere
            raise DatasetError(f"{root / rel}: does not match its source manifest's checksum (run kinflow data verify)")
        dst = lay.root / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(dst, data)
    ids = sorted({sid for d in dss for sid in d.scene_ids()})
    config = {"merged": [{"from": str(d.root), "grippers": sorted(d.manifest["grippers"]),
                          "config": d.manifest.get("config", {})} for d in dss]}
    grippers = {g: v for d in dss for g, v in d.manifest["grippers"].items()}
    return write_manifest(out, config=config, grippers=grippers, test_fraction=fractions.pop(), scenes=ids)

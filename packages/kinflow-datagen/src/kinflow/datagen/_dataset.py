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

import hashlib
import json
import time
import zipfile
from collections import defaultdict
from pathlib import Path
from typing import Iterator

import numpy as np

from kinflow.core import GraspSet, KinflowError, SceneSpec, atomic_write_bytes

from ._errors import DatagenError

FORMAT = "kinflow-dataset"
VERSION = 1


class DatasetError(DatagenError):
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


def write_manifest(root: str | Path, *, config: dict, grippers: dict[str, str], test_fraction: float) -> dict:
    """Scan the folder's complete files, checksum them and write ``manifest.json`` (coordinator only)."""
    lay = Layout(root)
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
    manifest = {"format": FORMAT, "version": VERSION, "written": time.strftime("%Y-%m-%dT%H:%M:%S"), "config": config,
                "grippers": grippers, "test_fraction": test_fraction, "scenes": entries, "checksums": sums, "yields": yields}
    atomic_write_bytes(lay.manifest, json.dumps(manifest, indent=1, sort_keys=True).encode())
    return manifest


class Dataset:
    """Read a kinflow dataset folder."""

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
        self._scenes = {e["id"]: e for e in self.manifest["scenes"]}

    @property
    def grippers(self) -> list[str]:
        return sorted(self.manifest["grippers"])

    def scene_ids(self, split: str | None = None) -> list[str]:
        return [s for s, e in self._scenes.items() if split is None or e["split"] == split]

    def scene(self, sid: str) -> SceneSpec:
        return SceneSpec.load(self.root / self._entry(sid)["files"]["scene"])

    def cloud(self, sid: str):
        """The scene's :class:`~kinflow.datagen.PointCloud`."""
        from ._pointcloud import PointCloud

        f = self._entry(sid)["files"].get("cloud")
        if f is None:
            raise DatasetError(f"{self.root}: scene '{sid}' has no point cloud")
        return PointCloud.load(self.root / f)

    def grasps(self, sid: str, gripper: str) -> GraspSet | None:
        f = self._entry(sid)["files"].get(f"grasps/{gripper}")
        return None if f is None else GraspSet.load(self.root / f)

    def _entry(self, sid: str) -> dict:
        try:
            return self._scenes[sid]
        except KeyError:
            raise DatasetError(f"{self.root}: no scene '{sid}' (scenes: {len(self._scenes)})") from None

    def units(self, split: str | None = "train", grippers: list[str] | None = None) -> list[tuple[str, str]]:
        """(scene, gripper) pairs that have at least one successful grasp."""
        out = []
        for sid in self.scene_ids(split):
            for g in grippers or self.grippers:
                y = self.manifest["yields"].get(f"{sid}/{g}")
                if y is not None and y.get("held", 0) > 0:
                    out.append((sid, g))
        return out

    def batches(self, *, scenes_per_batch: int = 5, grasps_per_scene: int = 128, split: str = "train",
                grippers: list[str] | None = None, seed: int = 0, epochs: int | None = None,
                start: int = 0) -> Iterator[dict]:
        """Training batches of (scene, gripper) units, grouped by gripper (no padding across DoFs).

        Yields dicts: ``step``, ``points`` (S, P, 3) float32, and ``grippers``: {name: {``scene``
        (n,) index into points, ``poses`` (n, G, 4, 4), ``dofs`` (n, G, D)}}. Only held grasps,
        drawn with replacement when a unit has fewer than G. ``start`` skips that many batches of
        the same deterministic order, so a resumed run sees exactly the batches it would have seen.
        """
        units = self.units(split, grippers)
        if not units:
            raise DatasetError(f"{self.root}: no {split} scene has successful grasps for {grippers or self.grippers}")
        cache: dict[tuple[str, str], GraspSet] = {}
        clouds: dict[str, np.ndarray] = {}
        step = 0
        epoch = 0
        while epochs is None or epoch < epochs:
            order = np.random.default_rng([seed, epoch]).permutation(len(units))
            for b in range(0, len(order) - scenes_per_batch + 1, scenes_per_batch):
                if step < start:
                    step += 1
                    continue
                rng = np.random.default_rng([seed, epoch, b])
                chosen = [units[i] for i in order[b : b + scenes_per_batch]]
                pts, groups = [], defaultdict(lambda: {"scene": [], "poses": [], "dofs": []})
                for k, (sid, g) in enumerate(chosen):
                    if sid not in clouds:
                        clouds[sid] = self.cloud(sid).points
                    pts.append(clouds[sid])
                    if (sid, g) not in cache:
                        gs = self.grasps(sid, g)
                        cache[(sid, g)] = gs.subset(np.flatnonzero(gs.labels == 1)) if gs.labels is not None else gs
                    gs = cache[(sid, g)]
                    idx = rng.choice(len(gs), size=grasps_per_scene, replace=len(gs) < grasps_per_scene)
                    groups[g]["scene"].append(k)
                    groups[g]["poses"].append(gs.poses[idx])
                    groups[g]["dofs"].append(gs.dofs[idx])
                yield {"step": step, "points": np.stack(pts).astype(np.float32),
                       "units": chosen,
                       "grippers": {g: {k: np.asarray(v) for k, v in d.items()} for g, d in sorted(groups.items())}}
                step += 1
            epoch += 1

    def info(self) -> dict:
        """Counts per gripper: scenes, grasps tested, held; summed per-stage yields."""
        per: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        for key, y in self.manifest["yields"].items():
            g = key.split("/")[-1]
            per[g]["scenes"] += 1
            for k, v in y.items():
                if isinstance(v, (int, float)):
                    per[g][k] += v
        splits = defaultdict(int)
        for e in self._scenes.values():
            splits[e["split"]] += 1
        return {"scenes": len(self._scenes), "splits": dict(splits), "grippers": {g: dict(v) for g, v in sorted(per.items())}}

    def verify(self) -> list[str]:
        """Problems found (empty when intact): missing files, checksum mismatches, unreadable files."""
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
                    from ._pointcloud import PointCloud

                    PointCloud.load(p)
                elif rel.startswith("scenes/") and rel.endswith(".json"):
                    SceneSpec.load(p)
                elif rel.startswith(("grasps/", "objects/")) and rel.endswith(".npz"):
                    GraspSet.load(p)
                elif rel.endswith(".json"):
                    json.loads(p.read_text())
            except (KinflowError, ValueError, zipfile.BadZipFile) as exc:
                problems.append(f"{p}: unreadable ({exc})")
        return problems

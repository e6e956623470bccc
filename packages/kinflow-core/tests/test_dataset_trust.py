"""A dataset from elsewhere is read only inside its folder: paths in the manifest and in scenes stay
inside, meshes match their stored digests, the manifest is validated, verify covers every file the
dataset depends on and every cross-reference; non-finite values are refused with file and field."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import pytest
from kinflow_testing import run_cli, toy_dataset

from kinflow.core import SceneSpec, SchemaError, write_manifest
from kinflow.core._dataset import Dataset, DatasetError

TETRA = "v 0 0 0\nv 0.02 0 0\nv 0 0.02 0\nv 0 0 0.02\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


@pytest.fixture()
def ds(tmp_path) -> Path:
    """The toy dataset, its box given a visual mesh bundled under scenes/objects/ (with its sha256)."""
    root = toy_dataset(tmp_path / "data", n_grasps=8, n_points=256)
    mesh = root / "scenes" / "objects" / "box" / "visual.obj"
    mesh.parent.mkdir(parents=True)
    mesh.write_text(TETRA)
    scene = root / "scenes" / "scene_000000.json"
    d = json.loads(scene.read_text())
    d["objects"][0]["object"]["visual"] = {"path": "objects/box/visual.obj",
                                           "sha256": hashlib.sha256(TETRA.encode()).hexdigest()}
    scene.write_text(json.dumps(d))
    write_manifest(root, config={"toy": True}, grippers={"franka": "1.0.0"}, test_fraction=0.0)
    return root


def _edit(path: Path, fn) -> None:
    d = json.loads(path.read_text())
    fn(d)
    path.write_text(json.dumps(d))


@dataclasses.dataclass
class _Done:
    returncode: int
    stdout: str
    stderr: str


def _kinflow(capsys, *args) -> _Done:
    return _Done(*run_cli(capsys, *args))


def test_an_intact_dataset_verifies_and_checksums_its_meshes_and_settings(ds):
    d = Dataset(ds)
    assert d.verify() == []
    assert "scenes/objects/box/visual.obj" in d.manifest["checksums"]
    assert d.scene("scene_000000").objects[0].object.visual.path == "objects/box/visual.obj"


@pytest.mark.parametrize("path, why", [("../outside.cloud.npz", "leaves"), ("/etc/passwd", "absolute path")])
def test_manifest_paths_must_stay_inside(ds, path, why):
    _edit(ds / "manifest.json", lambda m: m["scenes"][0]["files"].update(cloud=path))
    with pytest.raises(DatasetError) as info:
        Dataset(ds)
    msg = str(info.value)
    assert str(ds / "manifest.json") in msg and "scenes[0].files.cloud" in msg and why in msg


def test_a_checksummed_path_outside_is_refused(ds):
    _edit(ds / "manifest.json", lambda m: m["checksums"].update({"/etc/passwd": "0" * 64}))
    with pytest.raises(DatasetError, match="absolute path '/etc/passwd'"):
        Dataset(ds)


def test_a_symlink_out_of_the_folder_is_refused(ds, tmp_path):
    outside = tmp_path / "elsewhere.npz"
    outside.write_bytes((ds / "scenes" / "scene_000000.cloud.npz").read_bytes())
    (ds / "scenes" / "link.cloud.npz").symlink_to(outside)
    _edit(ds / "manifest.json", lambda m: m["scenes"][0]["files"].update(cloud="scenes/link.cloud.npz"))
    with pytest.raises(DatasetError, match="outside .* symbolic link"):
        Dataset(ds)


@pytest.mark.parametrize("path", ["../../../etc/hosts", "/etc/hosts"])
def test_scene_mesh_paths_must_stay_inside(ds, path):
    _edit(ds / "scenes" / "scene_000000.json", lambda d: d["objects"][0]["object"]["visual"].update(path=path))
    with pytest.raises(SchemaError) as info:
        Dataset(ds).scene("scene_000000")
    assert info.value.field == "objects[0].object.visual.path" and str(ds / "scenes" / "scene_000000.json") in str(info.value)


def test_a_replaced_mesh_is_refused_when_loaded_and_named_by_verify(ds, capsys):
    (ds / "scenes" / "objects" / "box" / "visual.obj").write_text(TETRA[: len(TETRA) // 2])  # truncated
    with pytest.raises(SchemaError, match="does not match its sha256"):
        Dataset(ds).scene("scene_000000")
    problems = Dataset(ds).verify()
    assert any("visual.obj: checksum mismatch" in p for p in problems), problems
    p = _kinflow(capsys, "data", "verify", str(ds))
    assert p.returncode == 1 and "visual.obj" in p.stderr and "Traceback" not in p.stderr


def test_tampered_manifest_yields_are_found(ds):
    _edit(ds / "manifest.json", lambda m: m["yields"]["scene_000000/franka"].update(held=10_000))
    problems = Dataset(ds).verify()
    assert any("yields.scene_000000/franka' differs" in p for p in problems), problems


@pytest.mark.parametrize("edit, field", [
    (lambda m: m.pop("scenes"), "scenes"),
    (lambda m: m.update(scenes={"a": 1}), "scenes"),
    (lambda m: m["scenes"][0].pop("split"), "scenes[0].split"),
    (lambda m: m["scenes"][0]["files"].pop("scene"), "scenes[0]"),
    (lambda m: m.update(test_fraction=float("nan")), "test_fraction"),
    (lambda m: m.update(checksums=[1, 2]), "checksums"),
])
def test_a_malformed_manifest_is_one_error_naming_the_field(ds, edit, field):
    m = json.loads((ds / "manifest.json").read_text())
    edit(m)
    (ds / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DatasetError) as info:
        Dataset(ds)
    assert f"field '{field}" in str(info.value) and str(ds / "manifest.json") in str(info.value)


def test_cli_on_a_malformed_manifest_exits_2_without_a_traceback(ds, capsys):
    _edit(ds / "manifest.json", lambda m: m.pop("scenes"))
    for cmd in ("verify", "info"):
        p = _kinflow(capsys, "data", cmd, str(ds))
        assert p.returncode == 2 and "field 'scenes'" in p.stderr and "Traceback" not in p.stderr, p.stderr


@pytest.mark.parametrize("where, value", [("pos", [float("nan"), 0, 0]), ("quat_wxyz", [float("nan"), 0, 0, 1])])
def test_non_finite_scene_values_are_refused_with_the_field(ds, where, value):
    scene = ds / "scenes" / "scene_000000.json"
    text = scene.read_text()
    d = json.loads(text)
    d["objects"][0]["pose"][where] = value
    scene.write_text(json.dumps(d))  # NaN as JSON's NaN literal, which Python writes and reads
    with pytest.raises(SchemaError) as info:
        SceneSpec.load(scene)
    assert info.value.field.startswith(f"objects[0].pose.{where}") and "finite" in str(info.value)


def test_infinite_table_height_is_refused(ds):
    scene = ds / "scenes" / "scene_000000.json"
    _edit(scene, lambda d: d["table"].update(height=float("inf")))
    with pytest.raises(SchemaError, match="table.height"):
        SceneSpec.load(scene)


def test_a_scene_file_in_a_kinflow_folder_keeps_its_meshes_inside(ds, capsys):
    """`kinflow eval run --scene` / `scenes render` / `view` on a scene of a downloaded folder."""
    from kinflow.core._scene import folder_root

    scene = ds / "scenes" / "scene_000000.json"
    assert folder_root(scene) == ds.resolve()
    _edit(scene, lambda d: d["objects"][0]["object"]["visual"].update(path="../../../etc/hosts"))
    with pytest.raises(SchemaError, match="leaves"):
        SceneSpec.load(scene, root=folder_root(scene))
    p = _kinflow(capsys, "eval", "run", "--scene", str(scene), "--grasps", str(ds / "grasps" / "scene_000000" / "franka.npz"), "-o", str(ds.parent / "ev"))
    assert p.returncode == 2 and "objects[0].object.visual.path" in p.stderr and "Traceback" not in p.stderr, p.stderr[-2000:]


def test_grasp_files_with_non_rigid_poses_or_dofs_out_of_limits_are_refused(tmp_path):
    import numpy as np

    from kinflow.core import GraspSet, registry

    spec = registry.get("franka")
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[1, :3, :3] *= 1.5  # a scaled "rotation"
    raw = {"schema_version": np.array(1), "gripper": np.array("franka"), "poses": poses, "dofs": np.full((3, 1), 0.02)}
    np.savez(tmp_path / "g.npz", **raw)
    with pytest.raises(SchemaError) as info:
        GraspSet.load(tmp_path / "g.npz")
    assert str(tmp_path / "g.npz") in str(info.value) and info.value.field == "poses[1]" and "rigid" in str(info.value)
    raw["poses"] = np.tile(np.eye(4), (3, 1, 1))
    raw["dofs"] = np.array([[0.02], [0.09], [0.01]])  # 9 cm: beyond the 4 cm limit
    raw["gripper_version"] = np.array("0.9.0")
    np.savez(tmp_path / "g.npz", **raw)
    gs = GraspSet.load(tmp_path / "g.npz")
    with pytest.raises(SchemaError) as info:
        gs.check_gripper(spec)
    assert str(tmp_path / "g.npz") in str(info.value) and info.value.field == "dofs[1]" and "limits" in str(info.value)
    with pytest.warns(UserWarning, match="made for franka 0.9.0"):
        gs.subset([0, 2]).check_gripper(spec)  # the subset still names its file


def test_numpy_files_that_are_not_numpy_say_so(tmp_path):
    import numpy as np

    from kinflow.core import GraspSet
    from kinflow.core._dataset import load_cloud
    from kinflow.core.train._checkpoint import CheckpointError, read_meta
    from kinflow.core.train._commands import load_points

    text = tmp_path / "x.npz"
    text.write_text("<html>not found</html>")
    for load, err in ((GraspSet.load, SchemaError), (load_cloud, DatasetError), (read_meta, CheckpointError)):
        with pytest.raises(err, match=r"x\.npz: .*not a NumPy file"):
            load(text)
    objects = tmp_path / "o.npy"
    np.save(objects, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(DatasetError, match="Python objects"):
        load_points(objects, 16)
    nan = tmp_path / "nan.npy"
    np.save(nan, np.r_[np.random.default_rng(0).normal(size=(20, 3)), [[np.nan, 0, 0]]])
    with pytest.raises(DatasetError, match=r"nan\.npy: 1 of 21 points hold NaN"):
        load_points(nan, 16)


def test_a_checkpoint_without_its_counts_names_the_field(tmp_path):
    import numpy as np

    from kinflow.core.train._checkpoint import CheckpointError, read_meta

    np.savez(tmp_path / "c.npz", meta=np.array(json.dumps({"format": "kinflow-checkpoint", "version": 1})))
    with pytest.raises(CheckpointError, match=r"c\.npz: field 'meta.n_params'"):
        read_meta(tmp_path / "c.npz")

"""A corpus of broken inputs through the `kinflow` CLI: every one is refused with exit code 2 and one
message naming the file, never a traceback; nothing is judged, sampled or trained on it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from kinflow_testing import run_cli, toy_dataset

GOOD_GRASPS = "grasps/scene_000000/franka.npz"
GOOD_SCENE = "scenes/scene_000000.json"


@pytest.fixture(scope="module")
def toy(tmp_path_factory) -> Path:
    return toy_dataset(tmp_path_factory.mktemp("bad") / "data", n_grasps=8, n_points=256)


def _kinflow(capsys, *args) -> tuple[int, str]:
    code, out, err = run_cli(capsys, *args)
    return code, out + err


def _scene(toy, tmp, edit) -> Path:
    d = json.loads((toy / GOOD_SCENE).read_text())
    edit(d)
    p = tmp / "bad_scene.json"
    p.write_text(json.dumps(d))
    return p


def _grasps(toy, tmp, **change) -> Path:
    with np.load(toy / GOOD_GRASPS, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    d.update(change)
    p = tmp / "bad_grasps.npz"
    np.savez(p, **d)
    return p


def _text(tmp, name, text="<html>404</html>") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def _manifest(toy, tmp, edit) -> Path:
    root = tmp / "copy"
    shutil.copytree(toy, root)
    m = json.loads((root / "manifest.json").read_text())
    edit(m)
    (root / "manifest.json").write_text(json.dumps(m))
    return root


def _pose(d, **kw):
    d["objects"][0]["pose"].update(kw)


NON_RIGID = np.tile(np.diag([1.5, 1.0, 1.0, 1.0]), (8, 1, 1))

# (case, builder(toy, tmp) -> (argv, the file the message must name))
CASES = {
    # scenes given to `kinflow eval run --scene`
    "scene NaN position": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: _pose(s, pos=[float("nan"), 0, 0]))),
    "scene NaN quaternion": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: _pose(s, quat_wxyz=[float("nan"), 0, 0, 1]))),
    "scene infinite table": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s["table"].update(height=float("inf")))),
    "scene zero quaternion": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: _pose(s, quat_wxyz=[0, 0, 0, 0]))),
    "scene without objects key": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s.pop("objects") and s.update(x=1))),
    "scene object without geometry": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s["objects"][0]["object"].update(primitives=[]))),
    "scene negative mass": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s["objects"][0]["object"].update(mass=-1))),
    "scene box with 2 sizes": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s["objects"][0]["object"]["primitives"][0].update(size=[0.1, 0.1]))),
    "scene unknown field": lambda t, d: _eval(t, scene=_scene(t, d, lambda s: s.update(gravity=0))),
    "scene not JSON": lambda t, d: _eval(t, scene=_text(d, "s.json", "{objects: ")),
    "scene missing": lambda t, d: _eval(t, scene=d / "nowhere.json"),
    # grasp files given to `kinflow eval run --grasps`
    "grasps text file": lambda t, d: _eval(t, grasps=_text(d, "g.npz")),
    "grasps truncated": lambda t, d: _eval(t, grasps=_cut(t, d)),
    "grasps non-rigid poses": lambda t, d: _eval(t, grasps=_grasps(t, d, poses=NON_RIGID)),
    "grasps NaN pose": lambda t, d: _eval(t, grasps=_grasps(t, d, poses=np.full((8, 4, 4), np.nan))),
    "grasps DoF out of limits": lambda t, d: _eval(t, grasps=_grasps(t, d, dofs=np.full((8, 1), 0.5))),
    "grasps wrong DoF width": lambda t, d: _eval(t, grasps=_grasps(t, d, dofs=np.zeros((8, 3)))),
    "grasps of another gripper": lambda t, d: _eval(t, grasps=_grasps(t, d, gripper=np.array("shadow"))),
    "grasps unknown gripper": lambda t, d: _eval(t, grasps=_grasps(t, d, gripper=np.array("nonesuch"))),
    "grasps without poses": lambda t, d: _eval(t, grasps=_drop(t, d, "poses")),
    "grasps future schema": lambda t, d: _eval(t, grasps=_grasps(t, d, schema_version=np.array(99))),
    # datasets given to `kinflow data verify`
    "manifest missing scenes": lambda t, d: _verify(_manifest(t, d, lambda m: m.pop("scenes"))),
    "manifest wrong type": lambda t, d: _verify(_manifest(t, d, lambda m: m.update(checksums=[1]))),
    "manifest path escape": lambda t, d: _verify(_manifest(t, d, lambda m: m["scenes"][0]["files"].update(cloud="../x"))),
    "manifest absolute path": lambda t, d: _verify(_manifest(t, d, lambda m: m["checksums"].update({"/etc/hosts": "0"}))),
    "manifest bad split": lambda t, d: _verify(_manifest(t, d, lambda m: m["scenes"][0].update(split="val"))),
    "manifest other format": lambda t, d: _verify(_manifest(t, d, lambda m: m.update(format="zip"))),
    "manifest not JSON": lambda t, d: _verify(_manifest_text(t, d)),
    # clouds and checkpoints given to `kinflow sample`
    "cloud npy with NaN": lambda t, d: _sample(t, scene=_npy(d, np.r_[np.zeros((9, 3)), [[np.nan, 0, 0]]])),
    "cloud npy of objects": lambda t, d: _sample(t, scene=_npy(d, np.array([{"a": 1}], dtype=object))),
    "cloud npy of strings": lambda t, d: _sample(t, scene=_npy(d, np.array(["a", "b"]))),
    "cloud npy wrong shape": lambda t, d: _sample(t, scene=_npy(d, np.zeros((10, 2)))),
    "checkpoint text file": lambda t, d: _sample(t, checkpoint=_text(d, "c.npz")),
    "checkpoint without counts": lambda t, d: _sample(t, checkpoint=_meta_only(d)),
    # configs given to `kinflow train`
    "train config not TOML": lambda t, d: (["train", "--config", _text(d, "t.toml", "steps = = 3")], d / "t.toml"),
    "train config unknown field": lambda t, d: (["train", "--config", _text(d, "u.toml", 'dataset = "x"\nstepz = 3\n')], d / "u.toml"),
    "train config negative steps": lambda t, d: (["train", "--config", _text(d, "n.toml", f'dataset = "{t}"\nsteps = -3\n')], d / "n.toml"),
}


def _eval(toy, *, scene=None, grasps=None):
    scene = scene or toy / GOOD_SCENE
    grasps = grasps or toy / GOOD_GRASPS
    named = scene if scene != toy / GOOD_SCENE else grasps
    return ["eval", "run", "--scene", scene, "--grasps", grasps, "-o", Path(grasps).parent / "report", "--quick"], named


def _verify(root):
    return ["data", "verify", root], root / "manifest.json"


def _sample(toy, *, scene=None, checkpoint=None):
    """`kinflow sample` on a broken cloud (with the installed model) or with a broken checkpoint."""
    ckpt = ["--checkpoint", checkpoint] if checkpoint is not None else []
    return ["sample", "--scene", scene or toy / GOOD_SCENE, "--gripper", "franka", "-n", "2", *ckpt,
            "-o", toy.parent / "out.npz"], scene or checkpoint


def _cut(toy, tmp):
    data = (toy / GOOD_GRASPS).read_bytes()
    p = tmp / "cut.npz"
    p.write_bytes(data[: len(data) // 2])
    return p


def _drop(toy, tmp, key):
    with np.load(toy / GOOD_GRASPS, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files if k != key}
    p = tmp / "dropped.npz"
    np.savez(p, **d)
    return p


def _manifest_text(toy, tmp):
    root = tmp / "copy"
    shutil.copytree(toy, root)
    (root / "manifest.json").write_text("{ not json")
    return root


def _npy(tmp, a):
    p = tmp / "cloud.npy"
    np.save(p, a, allow_pickle=a.dtype == object)
    return p


def _meta_only(tmp):
    p = tmp / "meta_only.npz"
    np.savez(p, meta=np.array(json.dumps({"format": "kinflow-checkpoint", "version": 1})))
    return p


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_broken_input_is_one_clear_error(case, toy, tmp_path, capsys):
    argv, named = CASES[case](toy, tmp_path)
    code, out = _kinflow(capsys, *argv)
    assert code == 2, f"{case}: exit {code}\n{out[-3000:]}"
    assert "Traceback" not in out, f"{case}: a traceback\n{out[-3000:]}"
    flat = "".join(out.split())  # rich wraps long lines, paths too
    assert str(named).replace(" ", "") in flat, f"{case}: the message does not name {named}\n{out[-2000:]}"

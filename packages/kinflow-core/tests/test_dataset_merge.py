"""Datasets made on the same scenes for different grippers merge into one; anything that would mix
different scenes, splits or one gripper's data twice is refused before a file is written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from kinflow_testing import run_cli, toy_dataset

from kinflow.core import Dataset, DatasetError, merge_datasets, write_manifest


def _as_gripper(src: Path, dst: Path, gripper: str, version: str = "9.9.9") -> Path:
    """The same scenes with the source's Franka grasps filed under another gripper's name."""
    shutil.copytree(src, dst)
    for p in list(dst.rglob("franka.*")):
        p.rename(p.with_name(f"{gripper}{p.suffix}"))
    m = json.loads((dst / "manifest.json").read_text())
    write_manifest(dst, config={"made_for": gripper}, grippers={gripper: version}, test_fraction=m["test_fraction"])
    return dst


@pytest.fixture()
def pair(tmp_path):
    a = toy_dataset(tmp_path / "a", n_grasps=8, n_points=256, n_scenes=3)
    b = _as_gripper(a, tmp_path / "b", "viperx")
    return a, b


def test_two_grippers_on_the_same_scenes_make_one_dataset(pair, tmp_path):
    a, b = pair
    m = merge_datasets([a, b], tmp_path / "ab")
    ds = Dataset(tmp_path / "ab")
    assert ds.grippers == ["franka", "viperx"] and ds.verify() == []
    assert ds.scene_ids() == Dataset(a).scene_ids() and len(m["scenes"]) == 3
    for sid in ds.scene_ids():
        np.testing.assert_array_equal(ds.grasps(sid, "viperx").poses, Dataset(a).grasps(sid, "franka").poses)
        assert ds.cloud(sid).points.shape == Dataset(a).cloud(sid).points.shape
    assert [c["grippers"] for c in m["config"]["merged"]] == [["franka"], ["viperx"]]
    assert set(ds.info()["grippers"]) == {"franka", "viperx"}


def test_the_cli_merges_and_prints_the_yields(pair, tmp_path, capsys):
    a, b = pair
    code, out, err = run_cli(capsys, "data", "merge", str(a), str(b), "-o", str(tmp_path / "ab"))
    assert code == 0, out + err
    assert "merged 2 datasets: 3 scenes, grippers franka, viperx" in " ".join(out.split())


def test_different_scenes_are_refused_naming_the_file(pair, tmp_path):
    a, _ = pair
    other = toy_dataset(tmp_path / "c", n_grasps=8, n_points=256, n_scenes=3, seed=5)
    other = _as_gripper(other, tmp_path / "c2", "viperx")
    with pytest.raises(DatasetError, match=r"scene_00000\d\.(cloud\.npz|json).*same scenes"):
        merge_datasets([a, other], tmp_path / "ab")
    assert not (tmp_path / "ab" / "manifest.json").exists()


def test_one_gripper_from_two_sources_is_refused(pair, tmp_path):
    a, _ = pair
    again = _as_gripper(a, tmp_path / "a2", "franka")
    with pytest.raises(DatasetError, match="'franka' is also in"):
        merge_datasets([a, again], tmp_path / "ab")
    assert not (tmp_path / "ab").exists()


def test_splits_that_disagree_are_refused(pair, tmp_path):
    a, b = pair
    m = json.loads((b / "manifest.json").read_text())
    write_manifest(b, config=m["config"], grippers=m["grippers"], test_fraction=0.5)
    with pytest.raises(DatasetError, match="test_fraction"):
        merge_datasets([a, b], tmp_path / "ab")


def test_an_existing_folder_is_left_alone(pair, tmp_path):
    a, b = pair
    out = tmp_path / "ab"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="new or empty"):
        merge_datasets([a, b], out)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_scene_settings_may_differ_only_in_the_count_they_were_last_run_with(pair, tmp_path):
    a, b = pair
    for root, n, seed in ((a, 3, 11), (b, 2, 11)):
        (root / "scenes" / "generate.json").write_text(json.dumps({"n": n, "seed": seed}))
        m = json.loads((root / "manifest.json").read_text())
        write_manifest(root, config=m["config"], grippers=m["grippers"], test_fraction=m["test_fraction"])
    merge_datasets([b, a], tmp_path / "ab")
    assert json.loads((tmp_path / "ab" / "scenes" / "generate.json").read_text()) == {"n": 3, "seed": 11}
    (b / "scenes" / "generate.json").write_text(json.dumps({"n": 2, "seed": 12}))
    m = json.loads((b / "manifest.json").read_text())
    write_manifest(b, config=m["config"], grippers=m["grippers"], test_fraction=m["test_fraction"])
    with pytest.raises(DatasetError, match="generate.json.*same scenes"):
        merge_datasets([a, b], tmp_path / "ab2")


def test_a_source_file_changed_since_its_manifest_is_refused(pair, tmp_path):
    a, b = pair
    damaged = next(b.glob("grasps/*/viperx.npz"))
    damaged.write_bytes(damaged.read_bytes()[:-10])
    with pytest.raises(DatasetError, match=r"viperx\.npz: does not match its source manifest"):
        merge_datasets([a, b], tmp_path / "ab")
    assert not (tmp_path / "ab" / "manifest.json").exists()

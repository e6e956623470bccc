"""``kinflow scenes generate`` (resumable, run log) and ``kinflow scenes render`` (PNG)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import trimesh
from kinflow.core import SceneSpec, read_run
from kinflow_testing import shared_assets
from PIL import Image

ARGS = ["--resolution", "64", "--points", "500", "--max-objects", "3"]


def _run_log(output: str) -> str:
    return output.split("run log:")[1].split(")")[0].strip().replace("\n", "")


def _same_cloud(a, b) -> bool:
    with np.load(a, allow_pickle=False) as za, np.load(b, allow_pickle=False) as zb:
        return sorted(za.files) == sorted(zb.files) and all(np.array_equal(za[k], zb[k]) for k in za.files)


@pytest.fixture(autouse=True)
def _wide(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich output: no wrapped paths


@pytest.fixture(scope="module")
def cli():
    from kinflow.core.cli import app, load_command_plugins
    from typer.testing import CliRunner

    if "datagen" not in load_command_plugins(app):
        pytest.fail("the 'datagen' kinflow.commands entry point is not installed (run uv sync)")
    runner = CliRunner()
    return lambda *a: runner.invoke(app, list(a), catch_exceptions=False)


def test_generate_then_resume(cli, tmp_path):
    out = tmp_path / "scenes"
    r = cli("scenes", "generate", "--n", "2", "--seed", "3", "-o", str(out), *ARGS)
    assert r.exit_code == 0, r.output
    assert "2 written, 0 already there" in r.output
    first = {p.name: p.stat().st_mtime_ns for p in out.glob("scene_*")}
    assert sorted(first) == ["scene_000000.cloud.npz", "scene_000000.json", "scene_000001.cloud.npz", "scene_000001.json"]
    scene = SceneSpec.load(out / "scene_000000.json")
    assert all(not os.path.isabs(o.object.collision[0].path) for o in scene.objects if o.object.collision)
    r = cli("scenes", "generate", "--n", "3", "--seed", "3", "-o", str(out), *ARGS)
    assert r.exit_code == 0 and "1 written, 2 already there" in r.output, r.output
    assert all(out.joinpath(n).stat().st_mtime_ns == t for n, t in first.items())  # not rewritten
    assert not list(out.rglob("*.partial"))
    run = read_run(_run_log(r.output))
    assert run.config["seed"] == 3 and len(run.metrics) == 1
    assert json.loads((out / "generate.json").read_text())["seed"] == 3
    # --jobs: the scenes made in other processes are the same scenes
    par = tmp_path / "parallel"
    r = cli("scenes", "generate", "--n", "3", "--seed", "3", "-o", str(par), "--jobs", "2", *ARGS)
    assert r.exit_code == 0 and "3 written, 0 already there" in r.output, r.output
    for f in sorted(out.glob("scene_*")):
        if f.suffix == ".json":
            assert par.joinpath(f.name).read_text() == f.read_text(), f.name
        else:
            with np.load(f, allow_pickle=False) as a, np.load(par / f.name, allow_pickle=False) as b:
                assert a.files == b.files and all(np.array_equal(a[k], b[k]) for k in a.files), f.name
    assert len(read_run(_run_log(r.output)).metrics) == 3


def test_generate_refuses_other_settings(cli, tmp_path):
    from kinflow.core import KinflowError

    out = tmp_path / "s"
    assert cli("scenes", "generate", "--n", "1", "--seed", "1", "-o", str(out), *ARGS).exit_code == 0
    with pytest.raises(KinflowError, match="generated with other settings \\(seed 1 -> 2"):
        cli("scenes", "generate", "--n", "1", "--seed", "2", "-o", str(out), *ARGS)


def test_datagen_refuses_a_folder_of_other_settings_naming_the_field(cli, tmp_path):
    """A dataset made elsewhere (another machine's defaults, another recipe) is not resumed: the
    error names each differing setting, nested config fields by their dotted path."""
    from kinflow.core import KinflowError

    out, none = tmp_path / "ds", tmp_path / "no-objects"
    none.mkdir()
    args = ["datagen", "--gripper", "franka", "--scenes", "1", "--objects", str(none), "-o", str(out)]
    with pytest.raises(KinflowError):  # no objects: it stops in stage 1, after recording its settings
        cli(*args, "--candidates", "8")
    assert json.loads((out / "datagen.json").read_text())["config"]["candidates_per_object"] == 8
    with pytest.raises(KinflowError, match=r"datagen.json: this folder was generated with other settings "
                                           r"\(config.candidates_per_object 8 -> 9, config.object_batch 1 -> 4\)"):
        cli(*args, "--candidates", "9", "--object-batch", "4")
    # a folder made before placement grasps existed was made without them: it says so, and extends with --per-placement 0
    made = json.loads((out / "datagen.json").read_text())
    for field in ("placement_candidates", "neighbour_clearance"):
        del made["config"][field]
    (out / "datagen.json").write_text(json.dumps(made))
    with pytest.raises(KinflowError, match=r"other settings \(config.placement_candidates 0 -> 64\)"):
        cli(*args, "--candidates", "8")
    with pytest.raises(KinflowError, match="no OBJ"):  # accepted: on to stage 1, which finds no objects again
        cli(*args, "--candidates", "8", "--per-placement", "0")
    # table-facing seeds came later: a parallel jaw's folder is the same under any value and resumes ...
    made = json.loads((out / "datagen.json").read_text())
    del made["config"]["contact"]["seed_up_min"]
    (out / "datagen.json").write_text(json.dumps(made))
    with pytest.raises(KinflowError, match="no OBJ"):
        cli(*args, "--candidates", "8", "--per-placement", "0")
    # the finger pre-close came later too (contact matching only): a jaw's folder made before it, or with
    # it off, resumes ...
    made = json.loads((out / "datagen.json").read_text())
    assert made["config"]["contact"]["finger_gap"] == 0.0025
    for old in (None, "absent"):
        if old is None:
            made["config"]["contact"]["finger_gap"] = None
        else:
            del made["config"]["contact"]["finger_gap"]
        (out / "datagen.json").write_text(json.dumps(made))
        with pytest.raises(KinflowError, match="no OBJ"):
            cli(*args, "--candidates", "8", "--per-placement", "0")
    # ... a hand's folder with placement grasps was made with seeds everywhere, and is not resumed as today's
    hand = ["datagen", "--gripper", "allegro", "--scenes", "1", "--objects", str(none), "--per-placement", "8",
            "-o", str(tmp_path / "hand")]
    with pytest.raises(KinflowError, match="no OBJ"):
        cli(*hand)
    made = json.loads((tmp_path / "hand" / "datagen.json").read_text())
    del made["config"]["contact"]["seed_up_min"]
    (tmp_path / "hand" / "datagen.json").write_text(json.dumps(made))
    with pytest.raises(KinflowError, match=r"other settings \(config.contact.seed_up_min -1.0 -> 0.8\)"):
        cli(*hand)
    # ... and a hand's folder made before the finger pre-close was made without it
    made = json.loads((tmp_path / "hand" / "datagen.json").read_text())
    made["config"]["contact"]["seed_up_min"] = 0.8
    del made["config"]["contact"]["finger_gap"]
    (tmp_path / "hand" / "datagen.json").write_text(json.dumps(made))
    with pytest.raises(KinflowError, match=r"other settings \(config.contact.finger_gap None -> 0.0025\)"):
        cli(*hand)


def test_a_bad_recipe_is_one_error_naming_the_file_and_the_field(cli, tmp_path):
    """Before anything is written: an unknown key, a wrong value, a scene count for a gripper the run
    does not make, TOML that does not parse, a missing file."""
    from kinflow.core import KinflowError

    out = tmp_path / "ds"
    cases = {"unknown.toml": ("seed = 3\nsamples = 5\n", r"unknown.toml: field 'samples': Extra inputs"),
             "value.toml": ("scenes = 0\n", r"value.toml: field 'scenes': Input should be greater than or equal to 1"),
             "table.toml": ('gripper = "franka"\n[scenes_per_gripper]\nshadow = 3\n',
                            r"table.toml: field 'scenes_per_gripper.shadow': not one of this run's grippers \(franka\)"),
             "count.toml": ("[scenes_per_gripper]\nfranka = -1\n", r"count.toml: field 'scenes_per_gripper.franka': Input should be"),
             "placement.toml": ('gripper = "franka"\n[per_placement_per_gripper]\nallegro = 64\n',
                                r"placement.toml: field 'per_placement_per_gripper.allegro': not one of this run's grippers"),
             "negative.toml": ("[per_placement_per_gripper]\nfranka = -1\n",
                               r"negative.toml: field 'per_placement_per_gripper.franka': Input should be"),
             "syntax.toml": ("seed = = 3\n", r"syntax.toml: not valid TOML")}
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(KinflowError, match=message):
            cli("datagen", "--recipe", str(tmp_path / name), "-o", str(out))
    with pytest.raises(KinflowError, match="missing.toml: recipe file not found"):
        cli("datagen", "--recipe", str(tmp_path / "missing.toml"), "-o", str(out))
    assert not out.exists()


def test_the_training_set_recipe_reads_and_names_built_in_grippers():
    """configs/training-set.toml, the shipped models' recipe: it validates, and its per-gripper tables
    name only built-in grippers (a plugin's hand gets the recipe's defaults, so a user without the
    plugin can still run it)."""
    from pathlib import Path

    from kinflow.datagen._data_commands import PER_GRIPPER_TABLES, load_recipe
    from kinflow.grippers import BUILTIN

    path = Path(__file__).resolve().parents[3] / "configs" / "training-set.toml"
    if not path.is_file():
        pytest.skip(f"{path} is not in this checkout")
    r = load_recipe(path)
    assert r.gripper == "all" and r.per_placement > 0
    for table in PER_GRIPPER_TABLES:
        assert set(getattr(r, table)) <= set(BUILTIN), table


def _picture(path) -> np.ndarray:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def test_render_writes_a_png(cli, tmp_path):
    out = tmp_path / "scenes"
    assert cli("scenes", "generate", "--n", "1", "--seed", "5", "-o", str(out), *ARGS).exit_code == 0
    png, again = tmp_path / "scene.png", tmp_path / "raycast.png"
    r = cli("scenes", "render", str(out / "scene_000000.json"), "-o", str(png))
    assert r.exit_code == 0, r.output
    first = _picture(png)
    assert first.shape[0] >= 200 and first.shape[1] >= 400  # the scene beside its cloud
    assert (first.std(axis=(0, 1)) > 10).all()  # not a blank canvas
    (out / "scene_000000.cloud.npz").unlink()  # without a cloud file it is ray-cast on the spot
    r = cli("scenes", "render", str(out / "scene_000000.json"), "-o", str(again), "--resolution", "48")
    assert r.exit_code == 0, r.output
    assert f"wrote {again}" in r.output.replace("\n", "")
    second = _picture(again)
    assert second.shape == first.shape and (second.std(axis=(0, 1)) > 10).all()
    differ = np.abs(second - first).max(axis=2) > 30
    assert 0 < differ.mean() < 0.5  # the same scene, another (coarser) cloud


def test_resume_after_an_interrupted_run_matches_an_uninterrupted_one(cli, tmp_path):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert cli("scenes", "generate", "--n", "3", "--seed", "8", "-o", str(whole), *ARGS).exit_code == 0
    assert cli("scenes", "generate", "--n", "3", "--seed", "8", "-o", str(cut), *ARGS).exit_code == 0
    # what a kill leaves: scene 1 written but not its cloud, scene 2 only as an unfinished temp file
    (cut / "scene_000001.cloud.npz").unlink()
    (cut / "scene_000002.json").unlink()
    (cut / "scene_000002.cloud.npz").unlink()
    (cut / ".scene_000002.json.x1y2z3.partial").write_text('{"schema_version": 1, "id": "sce')
    r = cli("scenes", "generate", "--n", "3", "--seed", "8", "-o", str(cut), *ARGS)
    assert r.exit_code == 0 and "2 written, 1 already there" in r.output, r.output
    names = sorted(p.name for p in whole.glob("scene_*"))
    assert len(names) == 6 and sorted(p.name for p in cut.glob("scene_*")) == names
    for name in names:
        if name.endswith(".json"):
            assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
        else:
            assert _same_cloud(cut / name, whole / name), name
    assert not list(cut.rglob("*.partial"))


def test_generate_from_a_folder_of_meshes(cli, tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.box(extents=(0.05, 0.04, 0.1)).export(meshes / "block.stl")
    trimesh.creation.icosphere(2, radius=0.03).export(meshes / "ball.ply")
    (meshes / "broken.obj").write_text("v 0 0 0\nf 1 1 1\n")
    out = tmp_path / "scenes"
    r = cli("scenes", "generate", "--n", "2", "--seed", "1", "--objects", str(meshes), "-o", str(out), *ARGS)
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "warning: skipped mesh" in text and "broken.obj: no triangles in the file" in text
    assert "2 written" in text
    ids = set()
    for k in range(2):
        scene = SceneSpec.load(out / f"scene_{k:06d}.json")
        ids |= {o.object.id for o in scene.objects} | {r.id for r in scene.removed}
        for placed in scene.objects:
            assert placed.object.source == f"mesh:{meshes}"
            assert (out / placed.object.visual.path).is_file() and placed.object.visual.path.startswith("objects/")
    assert ids and ids <= {"ball", "block"}
    assert sorted(p.name for p in (out / "objects").iterdir()) == ["ball", "block"]
    events = read_run(_run_log(r.output)).events
    assert any(e["kind"] == "warning" and "broken.obj" in e["message"] for e in events)


def test_object_counts_and_padding_options(cli, tmp_path):
    from kinflow.core import KinflowError
    from kinflow.datagen import PointCloudError

    with pytest.raises(KinflowError, match="--min-objects 4 and --max-objects 3: need 1 <= --min-objects <= --max-objects"):
        cli("scenes", "generate", "--n", "1", "-o", str(tmp_path / "bad"), "--min-objects", "4", "--max-objects", "3")
    out = tmp_path / "few"
    small = ["--resolution", "32", "--points", "50000", "--min-objects", "2", "--max-objects", "2"]
    with pytest.raises(PointCloudError, match=r"fewer than the 50000 requested \(pass pad=True, or --pad"):
        cli("scenes", "generate", "--n", "1", "--seed", "2", "-o", str(out), *small)
    assert (out / "scene_000000.json").is_file() and not (out / "scene_000000.cloud.npz").exists()
    r = cli("scenes", "generate", "--n", "1", "--seed", "2", "-o", str(out), *small, "--pad")  # resumes the same folder
    assert r.exit_code == 0 and "1 written" in r.output, r.output
    with np.load(out / "scene_000000.cloud.npz", allow_pickle=False) as z:
        assert len(z["points"]) == 50_000 and 0 < z["valid"].sum() < 50_000
    scene_cfg = json.loads((out / "generate.json").read_text())["scene"]
    assert scene_cfg["n_objects"] == [2, 2] and scene_cfg["min_objects"] == 2  # --min-objects: the fewest kept
    scene = SceneSpec.load(out / "scene_000000.json")
    assert len(scene.objects) >= 2 or scene.provenance["warnings"]


@pytest.mark.slow
@pytest.mark.shared_assets
def test_generate_from_ycb_with_default_hulls(cli, tmp_path):
    """``--hulls auto`` on a YCB folder: CoACD with its default settings (cached for later runs)."""
    root = shared_assets("objects/ycb_elpis")
    ycb = tmp_path / "ycb"
    ycb.mkdir()
    (ycb / "014_lemon").symlink_to(root / "014_lemon", target_is_directory=True)
    (ycb / "lemon.urdf").symlink_to(root / "lemon.urdf")
    out = tmp_path / "scenes"
    r = cli("scenes", "generate", "--n", "1", "--objects", str(ycb), "--hulls", "auto", "-o", str(out), *ARGS)
    assert r.exit_code == 0, r.output
    (placed,) = SceneSpec.load(out / "scene_000000.json").objects
    assert placed.object.id == "ycb_014_lemon" and placed.object.source == "ycb:014_lemon"
    assert 1 <= len(placed.object.collision) <= 16  # CoACD's cap, not the 64 V-HACD pieces
    for ref in placed.object.collision:
        hull = trimesh.load(out / ref.path, force="mesh")
        assert len(hull.vertices) <= 64 and hull.is_watertight

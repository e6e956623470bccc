"""Grasp data end to end: the pipeline, the dataset format, verify/info, resume after SIGKILL, Ray."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from kinflow_testing import run_cli_captured

from kinflow.core import GraspSet
from kinflow.core._dataset import Dataset, DatasetError

# placement grasps are off here (their search is most of a unit's time at this size); the placement
# tests below run them through a scene unit
ARGS = ["--gripper", "franka", "--scenes", "2", "--quick", "--candidates", "12", "--resolution", "96",
        "--points", "2000", "--seed", "3", "--keep", "1500", "--test-fraction", "0.1", "--per-placement", "0"]


class Ran(NamedTuple):
    returncode: int
    stdout: str
    stderr: str


def kinflow(*args, env_extra=None, timeout=900, check=True, fresh_process=False) -> Ran:
    """``kinflow ARGS``: in this process (its compiled programs and loaded models are reused by the
    next call, as a long-lived caller's would be), or in a fresh one where the process matters."""
    env = {"KINFLOW_RUNS": os.environ.get("KINFLOW_RUNS", "runs"), "COLUMNS": "160", **(env_extra or {})}
    if fresh_process:
        p = subprocess.run([sys.executable, "-m", "kinflow.core.cli", *args], capture_output=True, text=True,
                           env={**os.environ, **env}, timeout=timeout)
        ran = Ran(p.returncode, p.stdout, p.stderr)
    else:
        ran = Ran(*run_cli_captured(*args, env=env))
    if check:
        assert ran.returncode == 0, ran.stdout[-3000:] + ran.stderr[-3000:]
    return ran


def content(root: Path) -> dict[str, object]:
    """Everything a dataset says, file by file (arrays compared exactly; run-time fields dropped)."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if not p.is_file() or rel in ("manifest.json",) or rel.startswith("runs"):
            continue
        if p.suffix == ".npz":
            with np.load(p, allow_pickle=False) as z:
                out[rel] = {k: z[k].tolist() for k in z.files}
        elif p.suffix == ".json":
            out[rel] = json.loads(p.read_text())
        else:
            out[rel] = p.read_bytes()
    m = json.loads((root / "manifest.json").read_text())
    m.pop("written")
    out["manifest.json"] = m
    return out


@pytest.fixture(scope="module")
def reference_dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "data"
    os.environ.setdefault("KINFLOW_RUNS", str(root.parent / "runs"))
    kinflow("datagen", *ARGS, "-o", str(root))
    return root


def test_dataset_layout_info_and_reader(reference_dataset, capsys):
    ds = Dataset(reference_dataset)
    assert ds.grippers == ["franka"]
    assert len(ds.scene_ids()) == 2
    sid = ds.scene_ids()[0]
    gs = ds.grasps(sid, "franka")
    assert isinstance(gs, GraspSet) and gs.labels is not None and gs.dofs.shape[1] == 1
    y = json.loads((reference_dataset / "grasps" / sid / "franka.json").read_text())
    assert y["held"] == int((gs.labels == 1).sum())
    assert y["candidates"] >= y["impulse_stable"] >= 0 and y["transferred"] >= y["collision_free"] >= y["lift_tested"] >= y["held"]
    assert y["sampled"] >= y["table_clear"] >= y["candidates"] > 0  # table-aware selection ran
    # every stage's reasons account for each grasp it judged
    r = y["reasons"]
    assert sum(r["table"].values()) == y["sampled"] - y["table_clear"]
    assert sum(r["impulse"].values()) == y["candidates"] and r["impulse"].get("held", 0) == y["impulse_stable"]
    if y["transferred"]:
        plain = {k: v for k, v in r["collision"].items() if "/" not in k}
        assert sum(plain.values()) == y["transferred"] and plain.get("collision_free", 0) == y["collision_free"]
        split = {k: v for k, v in r["collision"].items() if "/" in k}
        assert sum(split.values()) == y["transferred"] - y["collision_free"]
    if y["lift_tested"]:
        assert sum(r["lift"].values()) == y["lift_tested"]
    info = ds.info()
    assert info["scenes"] == 2 and "franka" in info["grippers"]
    total = info["grippers"]["franka"]
    assert sum(total["reasons"]["impulse"].values()) == total["candidates"]
    assert ds.cloud(sid).points.shape == (2000, 3)
    if ds.units(split=None):
        batch = next(ds.batches(units_per_gripper=1, grasps_per_scene=4, split=None))
        g = batch["grippers"]["franka"]
        assert batch["points"].shape == (1, 2000, 3) and g["poses"].shape == (1, 4, 4, 4) and g["dofs"].shape == (1, 4, 1)
        again = next(ds.batches(units_per_gripper=1, grasps_per_scene=4, split=None, start=3))
        third = list(ds.batches(units_per_gripper=1, grasps_per_scene=4, split=None, stop=4))[3]
        np.testing.assert_array_equal(again["grippers"]["franka"]["poses"], third["grippers"]["franka"]["poses"])
    p = kinflow("data", "info", str(reference_dataset))
    assert "franka" in p.stdout and "top reasons" in p.stdout


def test_verify_names_corrupt_and_truncated_files(reference_dataset, tmp_path):
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(reference_dataset, root)
    assert kinflow("data", "verify", str(root)).returncode == 0
    sid = Dataset(root).scene_ids()[0]
    victim = root / "grasps" / sid / "franka.npz"
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])  # truncated
    cloud = root / "scenes" / f"{sid}.cloud.npz"
    b = bytearray(cloud.read_bytes())
    b[len(b) // 2] ^= 0xFF  # one flipped byte
    cloud.write_bytes(bytes(b))
    p = kinflow("data", "verify", str(root), check=False)
    assert p.returncode == 1
    assert str(victim) in p.stderr and str(cloud) in p.stderr
    assert "Traceback" not in p.stderr
    with pytest.raises(Exception) as ei:
        GraspSet.load(victim)
    assert str(victim) in str(ei.value)


def test_bad_options_are_refused_before_anything_is_written(tmp_path):
    from typer.testing import CliRunner

    from kinflow.core.cli import app, load_command_plugins

    load_command_plugins()
    root = tmp_path / "data"
    for args, option in ((["--points", "0"], "--points"), (["--resolution", "0"], "--resolution"),
                         (["--scenes", "0"], "--scenes"), (["--gripper", "dummy"], "--gripper"),
                         (["--jobs", "2", "--ray", "local"], "--jobs"), (["--per-placement", "-1"], "--per-placement")):
        res = CliRunner().invoke(app, ["datagen", *args, "-o", str(root)])
        assert res.exit_code == 2 and option in res.output, res.output
        assert not root.exists(), f"{args}: wrote {list(root.rglob('*'))}"


def test_not_a_dataset_is_one_clear_error(tmp_path):
    with pytest.raises(DatasetError, match="no manifest"):
        Dataset(tmp_path)
    p = kinflow("data", "info", str(tmp_path), check=False)
    assert p.returncode == 2 and "no manifest" in p.stderr


@pytest.mark.slow
def test_resume_after_sigkill_gives_the_same_dataset(reference_dataset, tmp_path):
    root = tmp_path / "data"
    rng = np.random.default_rng(0)
    env = {**os.environ, "KINFLOW_RUNS": str(tmp_path / "runs"), "COLUMNS": "160"}
    kills = 0
    for delay in rng.uniform(4, 20, size=3):
        proc = subprocess.Popen([sys.executable, "-m", "kinflow.core.cli", "datagen", *ARGS, "-o", str(root)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        time.sleep(delay)
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait()
    kinflow("datagen", *ARGS, "-o", str(root))
    assert kills >= 1
    assert not list(root.rglob("*.partial")), "a finished run leaves no temporaries"
    assert content(root) == content(reference_dataset)


def test_a_smaller_scene_count_closes_the_folder_there(reference_dataset, tmp_path):
    """`--scenes N` below what the folder has made writes a manifest of the first N scenes only (the
    others' files stay for a later, larger count), e.g. to close a folder whose run was stopped."""
    import shutil

    root = tmp_path / "data"
    shutil.copytree(reference_dataset, root)
    kinflow("datagen", *[("1" if a == "2" and ARGS[i - 1] == "--scenes" else a) for i, a in enumerate(ARGS)],
            "-o", str(root))
    ds = Dataset(root)
    assert ds.scene_ids() == ["scene_000000"] and list(ds.manifest["yields"]) == ["scene_000000/franka"]
    assert (root / "grasps" / "scene_000001" / "franka.npz").is_file() and ds.verify() == []
    kinflow("datagen", *ARGS, "-o", str(root))
    assert content(root) == content(reference_dataset)


def test_the_test_split_alone_then_the_rest_gives_the_same_dataset(reference_dataset, tmp_path):
    """`--split test` makes only the held-out scenes' units (at --test-fraction 0.4 the first of the two
    scenes; the objects' units only for its objects, each as a whole run makes it), and its manifest
    lists that scene as a test scene for `kinflow benchmark`; a run without it adds the rest, and the
    folder equals one made in one go. A split that holds none of the scenes is one error."""
    root = tmp_path / "data"
    args = [("0.4" if ARGS[i - 1] == "--test-fraction" else a) for i, a in enumerate(ARGS)]
    kinflow("datagen", *args, "--split", "test", "-o", str(root))
    ds = Dataset(root)
    assert ds.scene_ids() == ds.scene_ids("test") == ["scene_000000"] and ds.verify() == []
    assert not (root / "grasps" / "scene_000001").exists()
    made = {p.parent.name for p in (root / "objects").glob("*/franka.npz")}
    assert made == {p.object.id for p in ds.scene("scene_000000").objects}
    ref = content(reference_dataset)
    got = content(root)
    same = [k for k in got if k in ref and k != "manifest.json"]
    assert {k: got[k] for k in same} == {k: ref[k] for k in same} and len(same) == len(got) - 1
    kinflow("datagen", *ARGS, "-o", str(root))
    assert content(root) == ref
    r = kinflow("datagen", *ARGS, "--split", "test", "-o", str(tmp_path / "y"), check=False)  # 0.1: neither scene
    assert r.returncode != 0 and "--split test: none of the 2 scenes is in it" in r.stderr + r.stdout


def test_resume_redoes_damaged_files_and_removes_temporaries(reference_dataset, tmp_path):
    """A resumed run reads back what it finds: truncated unit and cloud files are made again, the
    temporaries of killed writers anywhere in the folder are removed; the result equals a clean run."""
    import shutil

    root = tmp_path / "copy"
    shutil.copytree(reference_dataset, root)
    sid = Dataset(root).scene_ids()[0]
    for victim in (root / "grasps" / sid / "franka.npz", next((root / "objects").glob("*/franka.npz")),
                   root / "scenes" / f"{sid}.cloud.npz"):
        victim.write_bytes(victim.read_bytes()[:100])
    for stale in (root / ".manifest.json.x1.partial", root / "grasps" / sid / ".franka.npz.x2.partial",
                  next((root / "objects").glob("*")) / ".franka.json.x3.partial"):
        stale.write_bytes(b"half")
    p = kinflow("datagen", *ARGS, "-o", str(root))
    assert "damaged" in p.stdout + p.stderr
    assert not list(root.rglob("*.partial"))
    assert content(root) == content(reference_dataset)


def test_object_units_in_groups_write_each_objects_own_file(reference_dataset, tmp_path):
    """With several objects per work unit, the objects still missing are grouped, and each group's
    results land in each object's own file, equal to those of the run that made them one by one."""
    import shutil

    from kinflow.core import SceneSpec
    from kinflow.core._dataset import Layout
    from kinflow.datagen._grasp_data import GraspDataConfig, run_units

    root = tmp_path / "data"
    shutil.copytree(reference_dataset, root)
    lay = Layout(root)
    settings = json.loads((root / "datagen.json").read_text())
    cfg = GraspDataConfig(**{**settings["config"], "object_batch": 2})
    files = sorted(p for p in lay.root.rglob("franka.npz") if p == lay.object_grasps(p.parent.name, "franka"))
    assert len(files) >= 3, files

    def arrays(f):
        with np.load(f, allow_pickle=False) as z:
            return {k: z[k].tolist() for k in z.files}

    before = {f: (arrays(f), f.with_suffix(".json").read_text()) for f in files[:3]}
    for f in before:
        f.unlink()
        f.with_suffix(".json").unlink()
    scenes = [SceneSpec.load(p) for p in sorted(lay.scenes_dir.glob("scene_*.json"))]
    done = []
    run_units(root, scenes, ["franka"], cfg, base_dir=lay.scenes_dir, on_unit=lambda *a: done.append(a[:3]))
    assert sorted(u[1] for u in done if u[0] == "object") == sorted(f.parent.name for f in before)
    for f, (data, yields) in before.items():
        assert arrays(f) == data and f.with_suffix(".json").read_text() == yields


def test_a_unit_that_finishes_is_written_even_if_the_run_stops_before_an_earlier_one(reference_dataset, tmp_path):
    """Results are written as they arrive: a run whose first scene unit never finishes (a slow unit
    when the run is killed) still keeps the second; resuming then makes the first, and both equal
    the reference's files."""
    import shutil

    from kinflow.core import SceneSpec
    from kinflow.core._dataset import Layout
    from kinflow.datagen._grasp_data import GraspDataConfig, run_units

    root = tmp_path / "data"
    shutil.copytree(reference_dataset, root)
    lay = Layout(root)
    cfg = GraspDataConfig(**json.loads((root / "datagen.json").read_text())["config"])
    scenes = [SceneSpec.load(p) for p in sorted(lay.scenes_dir.glob("scene_*.json"))]
    first, second = (lay.grasps(s.id, "franka") for s in scenes[:2])
    for f in (first, second):
        f.unlink()

    def last_only_then_stop(fn, jobs):  # the last job finishes first; the run stops before the others
        jobs = list(jobs)
        if jobs:  # (the object stage has nothing left to do)
            yield len(jobs) - 1, fn(*jobs[-1])
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_units(root, scenes, ["franka"], cfg, base_dir=lay.scenes_dir, map_fn=last_only_then_stop)
    assert second.is_file() and not first.is_file()
    run_units(root, scenes, ["franka"], cfg, base_dir=lay.scenes_dir)
    ref = content(reference_dataset)
    got = content(root)
    for f in (first, second):
        rel = f.relative_to(root).as_posix()
        assert got[rel] == ref[rel], rel


def test_process_map_yields_each_result_as_it_finishes(tmp_path):
    """process_map pairs each result with its job's index, in the order the jobs finish: the first
    job waits (up to 60 s) for a file that the caller writes only once it has the second's result,
    so a mapper that yielded in job order would get the first job's timeout instead."""
    from kinflow.datagen._grasp_data import process_map

    flag = tmp_path / "second-arrived"
    wait = f"timeout 60 sh -c 'until [ -e {flag} ]; do sleep 0.05; done'"
    got = []
    for i, status in process_map(2)(os.system, [(wait,), ("true",)]):
        got.append((i, status))
        flag.touch()
    assert got == [(1, 0), (0, 0)]


def test_units_in_parallel_processes_give_the_same_dataset(reference_dataset, tmp_path):
    """--jobs 2: two units at a time, each in a spawned process; every file equals the one-by-one run's.
    The options come from a recipe file (the command line's --seed wins over its seed) that adds a
    second gripper on the first scene only, with placement grasps of its own: the first gripper's
    files are still the reference's; the folder resumes only with that gripper's placement count."""
    recipe = tmp_path / "recipe.toml"
    recipe.write_text('gripper = "franka,viperx"\nscenes = 2\nquick = true\ncandidates = 12\nresolution = 96\n'
                      'points = 2000\nseed = 99\nkeep = 1500\ntest_fraction = 0.1\nper_placement = 0\n'
                      '[scenes_per_gripper]\nviperx = 1\n[per_placement_per_gripper]\nviperx = 4\nfranka = 0\n')
    root = tmp_path / "data"
    kinflow("datagen", "--recipe", str(recipe), "--seed", "3", "-o", str(root), "--jobs", "2", fresh_process=True)
    got, ref = content(root), content(reference_dataset)
    assert {k: v for k, v in got.items() if "viperx" not in k and k not in ("datagen.json", "manifest.json")} == \
        {k: v for k, v in ref.items() if k not in ("datagen.json", "manifest.json")}
    assert got["datagen.json"] == {**ref["datagen.json"], "grippers": {**ref["datagen.json"]["grippers"],
                                                                         "viperx": got["datagen.json"]["grippers"]["viperx"]},
                                   "per_placement_per_gripper": {"viperx": 4}}
    info = Dataset(root).info()["grippers"]
    assert (info["franka"]["scenes"], info["viperx"]["scenes"]) == (2, 1)
    first, second = Dataset(root).scene_ids()
    assert (root / "grasps" / first / "viperx.npz").is_file() and not (root / "grasps" / second / "viperx.npz").exists()
    first_objects = {p.object.id for p in Dataset(root).scene(first).objects}
    assert {p.parent.name for p in (root / "objects").glob("*/viperx.npz")} == first_objects
    assert got[f"grasps/{first}/viperx.json"]["placement_sampled"] > 0  # its own count, not per_placement's 0
    assert all(v.get("placement_sampled", 0) == 0 for k, v in got.items() if k.endswith("franka.json"))
    (root / "manifest.json").unlink()
    recipe.write_text(recipe.read_text().replace("viperx = 4", "viperx = 8"))
    r = kinflow("datagen", "--recipe", str(recipe), "--seed", "3", "-o", str(root), check=False)
    assert r.returncode != 0 and "per_placement_per_gripper.viperx 4 -> 8" in r.stderr + r.stdout, r.stderr
    assert not (root / "manifest.json").exists()


@pytest.mark.slow
def test_ray_local_cluster_gives_the_same_dataset(reference_dataset, tmp_path):
    pytest.importorskip("ray")
    root = tmp_path / "data"
    kinflow("datagen", *ARGS, "-o", str(root), "--ray", "local", env_extra={"RAY_DISABLE_IMPORT_WARNING": "1"},
            fresh_process=True)
    assert content(root) == content(reference_dataset)


@pytest.mark.parametrize("gripper", ["franka", "dexee"])
def test_table_clearance_agrees_with_mujoco(gripper):
    """The table-aware pre-selection only drops grasps that MuJoCo's collision check rejects too."""
    from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec, registry
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates, table_clearance, to_scene
    from kinflow.eval import EvalConfig, collision_check

    spec = registry.get(gripper)
    cfg = GraspDataConfig(candidates_per_object=24)
    objs = [ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.03, 0.05, 0.04))], mass=0.2),
            ObjectSpec(id="can", source="test", primitives=[PrimitiveGeom(kind="cylinder", size=(0.035, 0.06))], mass=0.2)]
    dropped = hits = 0
    for obj, z in zip(objs, (0.04, 0.06)):
        T, q = sample_candidates(spec, obj, cfg, seed=1)
        pose = Pose(pos=(0.01, -0.02, z))
        scene = SceneSpec(id="s", table=TableSpec(), objects=[PlacedObject(object=obj, pose=pose)], seed=0)
        clear = table_clearance(spec, T, q, pose.matrix()[None], cfg) >= -EvalConfig().collision_tolerance
        res = collision_check(scene, spec, to_scene(scene, {obj.id: GraspSet(gripper, T, q, [obj.id] * len(T))}),
                              EvalConfig(), workers=1)
        pose_col = res.info["penetration"][:, 0] > EvalConfig().collision_tolerance
        assert not np.any(~clear & ~pose_col), "dropped a grasp whose pre-grasp MuJoCo finds collision-free"
        dropped += int((~clear).sum())
        hits += int(((res.info["collision_kind"][:, 0] == 2)).sum())
    assert dropped >= hits > 0, f"{dropped} dropped, {hits} table hits found by MuJoCo"


def test_scene_lift_tests_stop_once_enough_held():
    """Lift tests run in seeded rounds until keep_per_scene grasps held; the rest are never simulated."""
    from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec
    from kinflow.datagen._grasp_data import GraspDataConfig, scene_unit
    from kinflow.core import registry

    half = (0.02, 0.04, 0.03)
    box = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=half)], mass=0.1)
    scene = SceneSpec(id="s", table=TableSpec(), objects=[PlacedObject(object=box, pose=Pose(pos=(0, 0, half[2])))])
    rng = np.random.default_rng(0)
    n = 40
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = np.stack([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]], axis=1)
    poses[:, :3, 3] = np.c_[np.zeros(n), rng.uniform(-0.02, 0.02, n), np.full(n, half[2] + 0.078)]  # object frame: pads at the box top
    per_object = {"box": GraspSet("franka", poses, np.full((n, 1), 0.032), ["box"] * n)}
    quick = {"close_steps": 300, "lift_steps": 300, "lift_height": 0.05, "lift_check_every": 100}
    cfg = GraspDataConfig(keep_per_scene=5, eval=quick, workers=1, placement_candidates=0)
    gs, y = scene_unit(registry.get("franka"), scene, per_object, cfg)
    assert y["collision_free"] == n and y["held"] >= 5
    assert y["lift_tested"] <= 16 + 16 and y["lift_tested"] < n  # one or two rounds of 16
    assert sum(y["reasons"]["lift"].values()) == y["lift_tested"]
    failed = y["lift_tested"] - y["reasons"]["lift"].get("held", 0)
    assert len(gs) == y["held"] + failed and int((gs.labels == 1).sum()) == y["held"] == 5  # held kept: at most 5
    again = scene_unit(registry.get("franka"), scene, per_object, cfg)[0]
    np.testing.assert_array_equal(again.poses, gs.poses)  # seeded: the same grasps every time
    every = scene_unit(registry.get("franka"), scene, per_object, cfg.model_copy(update={"lift_until_kept": False}))[1]
    assert every["lift_tested"] == n


def test_placement_candidates_clear_the_scene_where_shared_grasps_do_not():
    """Grasps searched for where an object lies (its table, its neighbour) pass MuJoCo's collision
    check in that scene far more often than the object's shared grasps; their yields account for
    every sampled grasp; the search is seeded; the scene unit places them, impulse-testing them
    first only when ``placement_impulse`` says so (by default the scene's lift test decides)."""
    from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec, registry
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates, scene_unit, to_scene
    from kinflow.datagen._placement import placement_candidates
    from kinflow.eval import EvalConfig, collision_check

    spec = registry.get("franka")
    box = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.025, 0.05, 0.03))], mass=0.2)
    can = ObjectSpec(id="can", source="test", primitives=[PrimitiveGeom(kind="cylinder", size=(0.035, 0.06))], mass=0.2)
    scene = SceneSpec(id="s", table=TableSpec(), seed=0, objects=[
        PlacedObject(object=box, pose=Pose(pos=(0.0, 0.0, 0.03))), PlacedObject(object=can, pose=Pose(pos=(0.075, 0.0, 0.06)))])
    cfg = GraspDataConfig(placement_candidates=32, workers=1)

    def free_fraction(T, q):
        grasps = to_scene(scene, {"box": GraspSet("franka", T, q, ["box"] * len(T))})
        return float(collision_check(scene, spec, grasps, EvalConfig(), workers=1).success.mean())

    cand, y = placement_candidates(spec, scene, 0, cfg)
    assert len(cand) == 32 and set(cand.object_ids) == {"box"}
    r = y["reasons"]["placement"]
    assert y["sampled"] - y["table_clear"] == r["pregrasp_in_table"] > 0 and r["pregrasp_near_other_object"] > 0
    again, _ = placement_candidates(spec, scene, 0, cfg)
    np.testing.assert_array_equal(again.poses, cand.poses)
    T, q = sample_candidates(spec, box, cfg, seed=1)
    shared, own = free_fraction(T[:64], q[:64]), free_fraction(cand.poses, cand.dofs)
    assert own >= 0.8 and own >= shared + 0.25, (own, shared)

    quick = EvalConfig.quick().model_dump(mode="json")
    gs, y = scene_unit(spec, scene, {}, cfg.model_copy(update={"eval": quick, "keep_per_scene": 8,
                                                               "placement_impulse": True}))
    assert y["shared_transferred"] == 0 and y["placement_candidates"] > 32  # both objects searched
    assert sum(y["reasons"]["placement_impulse"].values()) == y["placement_candidates"]
    assert y["transferred"] == y["placement_impulse_stable"] > 0 and y["held"] > 0
    gs2, y2 = scene_unit(spec, scene, {}, cfg.model_copy(update={"eval": quick, "keep_per_scene": 8}))
    assert not y2["reasons"]["placement_impulse"]  # no impulse test: every candidate goes on to the scene
    assert y2["transferred"] == y2["placement_impulse_stable"] == y2["placement_candidates"] == y["placement_candidates"]
    assert y2["collision_free"] >= y["collision_free"] and y2["held"] > 0


def test_a_hands_placement_search_draws_one_seed_per_grasp():
    """A hand's placement search for N grasps draws ``table_oversample`` × N contact-matching seeds
    (one grasp each), past the shared grasps' ``contact.seeds`` per object."""
    from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec, registry
    from kinflow.datagen._grasp_data import GraspDataConfig
    from kinflow.datagen._placement import placement_candidates

    box = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.03, 0.03, 0.03))], mass=0.2)
    scene = SceneSpec(id="s", table=TableSpec(), seed=0, objects=[PlacedObject(object=box, pose=Pose(pos=(0.0, 0.0, 0.03)))])
    loose = {"seeds": 4, "steps": 5, "target_draws": 1, "max_error": 1.0, "max_inside": 1.0, "clearance": 0.0,
             "finger_gap": None, "penetration_points": 16}
    cfg = GraspDataConfig(placement_candidates=6, table_oversample=2, surface_points=2000, contact=loose, workers=1)
    _, y = placement_candidates(registry.get("allegro"), scene, 0, cfg)
    assert y["sampled"] == 12 > cfg.contact.seeds, y

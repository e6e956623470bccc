"""Shared fixtures: the registered grippers and the optional reference assets in ../shared."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_ASSETS = Path(os.environ.get("KINFLOW_SHARED_ASSETS", REPO.parent / "shared" / "assets"))


def shared_assets(sub: str = "") -> Path:
    """The reference assets folder, or skip the test with the reason."""
    path = SHARED_ASSETS / sub
    if not path.exists():
        pytest.skip(f"reference assets not found at {path} (set KINFLOW_SHARED_ASSETS to use them)")
    return path


def run_cli(capsys, *args) -> tuple[int, str, str]:
    """``kinflow ARGS`` in this process, its error handling included: (exit code, stdout, stderr)."""
    from kinflow.core.cli import main

    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def run_cli_captured(*args, env: dict[str, str] | None = None) -> tuple[int, str, str]:
    """``kinflow ARGS`` in this process without pytest's capsys (fixtures, helpers): (exit code,
    stdout, stderr), with ``env`` set for the call and restored after."""
    import contextlib
    import io

    from kinflow.core.cli import main

    env = env or {}
    out, err, saved = io.StringIO(), io.StringIO(), {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main([str(a) for a in args])
                code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else int(e.code is not None)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return code, out.getvalue(), err.getvalue()


def gripper_names() -> list[str]:
    from kinflow.core import registry

    return registry.names()


def toy_dataset(root: Path, *, n_grasps: int | list[int] = 64, n_points: int = 1024, seed: int = 0, n_scenes: int = 1) -> Path:
    """A one-object dataset: a box on the table with top-down Franka grasps across its short side
    (``n_grasps`` per scene, or one count per scene).

    Written with the real dataset machinery (scene JSON, cloud NPZ, labelled GraspSet, manifest).
    """
    import json

    import numpy as np

    from kinflow.core import GraspSet, Layout, ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec
    from kinflow.core import atomic_write_bytes, write_manifest

    rng = np.random.default_rng(seed)
    half = np.array([0.02, 0.04, 0.03])
    box = ObjectSpec(id="box", source="toy", primitives=[PrimitiveGeom(kind="box", size=tuple(half))], mass=0.1)
    lay = Layout(root)
    counts = [n_grasps] * n_scenes if isinstance(n_grasps, int) else list(n_grasps)
    assert len(counts) == n_scenes, "one grasp count per scene"
    for k in range(n_scenes):
        sid = f"scene_{k:06d}"
        n_grasps = counts[k]
        scene = SceneSpec(id=sid, table=TableSpec(), objects=[PlacedObject(object=box, pose=Pose(pos=(0.0, 0.0, half[2])))], seed=k)
        scene.save(lay.scene(sid))
        # surface points of the box (5 visible faces) and of the table around it
        m = n_points // 2
        face = rng.integers(0, 5, m)
        u = rng.uniform(-1, 1, (m, 3)) * half
        axis = np.array([0, 0, 1, 1, 2])[face]
        sign = np.array([-1, 1, -1, 1, 1])[face]
        u[np.arange(m), axis] = sign * half[axis]
        box_pts = u + np.array([0, 0, half[2]])
        normals = np.zeros((m, 3))
        normals[np.arange(m), axis] = sign
        tab = np.c_[rng.uniform(-0.15, 0.15, (n_points - m, 2)), np.zeros(n_points - m)]
        tab = tab[~((np.abs(tab[:, 0]) < half[0]) & (np.abs(tab[:, 1]) < half[1]))]
        tab = np.concatenate([tab, tab[: n_points - m - len(tab)]])[: n_points - m]
        pts = np.concatenate([box_pts, tab]).astype(np.float32)
        nrm = np.concatenate([normals, np.tile([0, 0, 1.0], (len(tab), 1))]).astype(np.float32)
        idx = np.concatenate([np.zeros(m), -np.ones(len(tab))]).astype(np.int16)
        import io

        buf = io.BytesIO()
        np.savez(buf, schema_version=np.array(1), points=pts, normals=nrm, object_index=idx,
                 view=np.zeros(len(pts), np.int8), valid=np.ones(len(pts), bool), object_ids=np.array(["box"]),
                 T_world_cameras=np.eye(4)[None], intrinsics=np.array([[64, 64, 50, 50, 32, 32.0]]), scene_id=np.array(sid))
        atomic_write_bytes(lay.cloud(sid), buf.getvalue())
        # top-down grasps: base y along world x (the box's short side), base z pointing down
        poses = np.tile(np.eye(4), (n_grasps, 1, 1))
        for i in range(n_grasps):
            flip = rng.integers(2) * 2 - 1
            poses[i, :3, :3] = np.stack([[0, flip, 0], [flip, 0, 0], [0, 0, -1.0]], axis=1)
            poses[i, :3, 3] = [0.0, rng.uniform(-0.02, 0.02), 2 * half[2] + 0.078 + rng.uniform(-0.004, 0.004)]
        dofs = rng.uniform(0.026, 0.036, (n_grasps, 1))
        gs = GraspSet("franka", poses, dofs, ["box"] * n_grasps, np.ones(n_grasps, np.int8), gripper_version="1.0.0", scene_id=sid)
        y = {"candidates": n_grasps, "impulse_stable": n_grasps, "transferred": n_grasps, "collision_free": n_grasps,
             "lift_tested": n_grasps, "held": n_grasps}
        atomic_write_bytes(lay.yields(sid, "franka"), json.dumps(y).encode())
        gs.save(lay.grasps(sid, "franka"))
    write_manifest(root, config={"toy": True}, grippers={"franka": "1.0.0"}, test_fraction=0.0)
    return root


@pytest.fixture(scope="session")
def private_cache(tmp_path_factory):
    """Hulls, procedural meshes and run logs under a temporary folder for the whole session (a
    package's conftest re-exports it as an autouse fixture)."""
    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("kinflow-cache")
    mp.setenv("KINFLOW_CACHE", str(root))
    mp.setenv("KINFLOW_RUNS", str(root / "runs"))
    yield root
    mp.undo()

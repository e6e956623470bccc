"""Run logs: MCAP round trip, atomic rename, corrupt files, Foxglove schemas and quaternions."""

from __future__ import annotations

import json
import threading

import numpy as np
import pydantic
import pytest
from kinflow.core import (
    KinflowError,
    RunLog,
    RunLogError,
    SceneEntity,
    ScenePrimitive,
    decode_point_cloud,
    read_run,
)
from kinflow.core._runlog import SCHEMAS, pose_to_foxglove
from kinflow.core._so3 import quat_wxyz_to_matrix_np


class _Cfg(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(frozen=True)
    gripper: str = "leap"
    n_scenes: int = 3
    lr: float = 1e-3


def _rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _write_sample(path) -> None:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _rot_x(90), (0.1, 0.2, 0.3)
    with RunLog.create(path, "train", _Cfg()) as log:
        log.event("stage", "start", n=np.int64(3))
        for step in range(5):
            log.log_metrics(step, loss=np.float32(1.0 / (step + 1)), acc=np.array(0.5))
        log.log_metrics(5, loss=float("nan"), hist=np.array([1.0, np.nan, 2.0]))
        log.frame_transform("world", "palm", T, timestamp_ns=1_000)
        log.frame_transform("world", "obj", ((1.0, 2.0, 0.0), (1.0, 0.0, 0.0, 0.0)), 2_000)
        log.point_cloud("/cloud", np.arange(12.0).reshape(4, 3), np.full((4, 3), 0.5))
        log.point_cloud("/cloud_plain", np.zeros((2, 3)))
        log.scene_entities(
            "/scene",
            [
                SceneEntity(
                    "grasp0",
                    [
                        ScenePrimitive.box(T, (0.1, 0.2, 0.3), (1, 0, 0)),
                        ScenePrimitive.sphere((0, 0, 1), 0.05),
                        ScenePrimitive.cylinder(np.eye(4), 0.01, 0.2),
                        ScenePrimitive.arrow((0, 0, 0), (0, 0, 2)),
                        ScenePrimitive.line_strip(np.zeros((3, 3)), loop=True),
                        ScenePrimitive.text((0, 0, 0.1), "q=0.9"),
                    ],
                    metadata={"score": 0.9},
                )
            ],
        )


def test_round_trip(tmp_path):
    path = tmp_path / "run.mcap"
    _write_sample(path)
    rec = read_run(path)
    assert rec.config == {"gripper": "leap", "n_scenes": 3, "lr": 1e-3}
    assert rec.metadata["command"] == "train"
    assert rec.metadata["status"] == "ok"
    assert "kinflow-core" in rec.metadata["kinflow_versions"]
    assert {"python", "platform", "start_time", "start_time_ns"} <= rec.metadata.keys()
    assert rec.metadata["config_type"].endswith("_Cfg")

    steps, loss = rec.metric("loss")
    np.testing.assert_array_equal(steps, np.arange(6))
    np.testing.assert_allclose(loss[:5], 1.0 / np.arange(1, 6), rtol=1e-6)
    assert np.isnan(loss[5])
    assert rec.metrics[-1]["values"]["hist"] == [1.0, None, 2.0]
    assert isinstance(rec.metrics[0]["wall_time_ns"], int)
    with pytest.raises(KeyError, match="'loss'"):
        rec.metric("los")

    assert [(e["kind"], e["message"], e["fields"]) for e in rec.events] == [
        ("stage", "start", {"n": 3})
    ]

    palm, obj = rec.messages("/tf")
    assert (palm["parent_frame_id"], palm["child_frame_id"]) == ("world", "palm")
    assert palm["timestamp"] == {"sec": 0, "nsec": 1_000}
    assert palm["translation"] == pytest.approx({"x": 0.1, "y": 0.2, "z": 0.3})
    assert obj["rotation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}

    cloud = next(rec.messages("/cloud"))
    assert cloud["point_stride"] == 16
    assert [f["name"] for f in cloud["fields"]] == ["x", "y", "z", "red", "green", "blue", "alpha"]
    pts, cols = decode_point_cloud(cloud)
    np.testing.assert_array_equal(pts, np.arange(12.0).reshape(4, 3))
    np.testing.assert_allclose(cols, [[128 / 255] * 3 + [1.0]] * 4)
    plain = next(rec.messages("/cloud_plain"))
    assert plain["point_stride"] == 12
    assert decode_point_cloud(plain)[1] is None

    (update,) = rec.messages("/scene")
    (ent,) = update["entities"]
    assert ent["id"] == "grasp0" and ent["frame_id"] == "world"
    assert ent["metadata"] == [{"key": "score", "value": "0.9"}]
    assert ent["cubes"][0]["size"] == {"x": 0.1, "y": 0.2, "z": 0.3}
    assert ent["cubes"][0]["color"] == {"r": 1.0, "g": 0.0, "b": 0.0, "a": 1.0}
    assert ent["spheres"][0]["size"] == pytest.approx({"x": 0.1, "y": 0.1, "z": 0.1})
    assert ent["cylinders"][0]["size"] == pytest.approx({"x": 0.02, "y": 0.02, "z": 0.2})
    assert ent["lines"][0]["type"] == 1 and len(ent["lines"][0]["points"]) == 3
    assert ent["texts"][0]["text"] == "q=0.9" and ent["triangles"] == ent["models"] == []
    arrow = ent["arrows"][0]
    assert arrow["shaft_length"] + arrow["head_length"] == pytest.approx(2.0)
    q = arrow["pose"]["orientation"]
    R = quat_wxyz_to_matrix_np([q["w"], q["x"], q["y"], q["z"]])
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], atol=1e-12)
    with pytest.raises(KeyError, match="/cloud"):
        rec.messages("/nope")


def test_schema_records_use_foxglove_names(tmp_path):
    path = tmp_path / "run.mcap"
    _write_sample(path)
    rec = read_run(path)
    assert rec.topics == {
        "/run/config": "kinflow.RunConfig",
        "/events": "kinflow.Event",
        "/metrics": "kinflow.Metrics",
        "/tf": "foxglove.FrameTransform",
        "/cloud": "foxglove.PointCloud",
        "/cloud_plain": "foxglove.PointCloud",
        "/scene": "foxglove.SceneUpdate",
    }
    for name in ("foxglove.FrameTransform", "foxglove.PointCloud", "foxglove.SceneUpdate"):
        assert rec.schemas[name] == SCHEMAS[name]
        assert rec.schemas[name]["title"] == name
    tf = rec.schemas["foxglove.FrameTransform"]
    assert tf["required"] == [
        "timestamp",
        "parent_frame_id",
        "child_frame_id",
        "translation",
        "rotation",
    ]
    assert tf["properties"]["rotation"]["title"] == "foxglove.Quaternion"
    assert rec.schemas["foxglove.PointCloud"]["properties"]["data"]["contentEncoding"] == "base64"
    entity = rec.schemas["foxglove.SceneUpdate"]["properties"]["entities"]["items"]
    assert {"cubes", "spheres", "cylinders", "arrows", "lines"} <= entity["properties"].keys()


def test_written_messages_satisfy_their_schema(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    path = tmp_path / "run.mcap"
    _write_sample(path)
    rec = read_run(path)
    for topic, schema in rec.topics.items():
        for msg in rec.messages(topic):
            jsonschema.validate(msg, rec.schemas[schema])


def test_quaternion_wxyz_to_foxglove_xyzw():
    # T_parent_child, t = (1, 2, 0), 90 deg about z: child (1, 0, 0) -> parent (1, 3, 0).
    s = np.sqrt(0.5)
    pose = pose_to_foxglove(((1.0, 2.0, 0.0), (s, 0.0, 0.0, s)))
    assert pose["orientation"] == pytest.approx({"x": 0.0, "y": 0.0, "z": s, "w": s})
    T = np.eye(4)
    T[:3, :3] = _rot_x(90)
    assert pose_to_foxglove(T)["orientation"] == pytest.approx({"x": s, "y": 0.0, "z": 0.0, "w": s})
    q = pose["orientation"]
    R = quat_wxyz_to_matrix_np([q["w"], q["x"], q["y"], q["z"]])
    p = pose["position"]
    np.testing.assert_allclose(R @ [1, 0, 0] + [p["x"], p["y"], p["z"]], [1, 3, 0], atol=1e-12)
    with pytest.raises(ValueError, match="pose"):
        pose_to_foxglove(np.zeros((2, 2)))


def test_atomic_rename_and_error_event(tmp_path):
    final = tmp_path / "job.mcap"
    log = RunLog.create(final, "job", {"a": 1})
    log.log_metrics(0, x=1.0)
    assert not final.exists() and log.partial_path.exists()
    log.close()
    assert final.exists() and not log.partial_path.exists()
    log.close()  # idempotent

    crashed = tmp_path / "crash.mcap"
    with pytest.raises(RuntimeError, match="boom"), RunLog.create(crashed, "job", {}) as log:
        log.log_metrics(0, x=1.0)
        raise RuntimeError("boom")
    rec = read_run(crashed)
    assert rec.metadata["status"] == "error"
    (err,) = rec.events
    assert err["kind"] == "error" and err["message"] == "RuntimeError: boom"
    assert "Traceback" in err["fields"]["traceback"]
    with pytest.raises(ValueError, match="closed"):
        log.log_metrics(1, x=2.0)


def test_killed_job_leaves_only_partial(tmp_path):
    log = RunLog.create(tmp_path, "datagen", {})
    log.event("stage", "started")  # events are flushed to disk
    assert [p.name for p in tmp_path.iterdir()] == [log.partial_path.name]
    with pytest.raises(RunLogError, match=r"\.partial.*did not finish"):
        read_run(log.partial_path, partial=False)
    log.close()


def test_a_killed_jobs_log_reads_up_to_its_last_flush(tmp_path):
    import subprocess
    import sys

    code = ("import os, signal\nfrom kinflow.core._runlog import RunLog\n"
            f"log = RunLog.create({str(tmp_path)!r}, 'train', {{'steps': 9}})\n"
            "for s in range(3): log.log_metrics(s, loss=1.0 / (s + 1))\n"
            "log.event('checkpoint', 'step 3')\n"
            "for s in range(3, 6): log.log_metrics(s, loss=0.1)\n"  # not flushed yet: lost with the kill
            "os.kill(os.getpid(), signal.SIGKILL)\n")
    subprocess.run([sys.executable, "-c", code], timeout=120)
    (partial,) = tmp_path.iterdir()
    assert partial.name.endswith(".mcap.partial") and partial.stat().st_size > 0
    rec = read_run(partial)
    assert rec.metadata["status"] == "unfinished" and rec.config == {"steps": 9}
    assert [m["step"] for m in rec.metrics] == [0, 1, 2] and rec.events[-1]["kind"] == "checkpoint"


def test_directory_target_picks_timestamped_name(tmp_path, monkeypatch):
    a = RunLog.create(tmp_path / "runs", "datagen objects", {})
    b = RunLog.create(tmp_path / "runs", "datagen objects", {})
    a.close(), b.close()
    assert a.path.parent == tmp_path / "runs"
    assert a.path.name.startswith("datagen-objects-") and a.path.suffix == ".mcap"
    assert len(a.path.stem.split("-")[-2]) == 8 and a.path != b.path  # YYYYmmdd, no clobbering
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "env_runs"))
    c = RunLog.create(None, "eval", {})
    c.close()
    assert c.path.parent == tmp_path / "env_runs" and c.path.exists()


def test_two_jobs_started_in_the_same_second_get_two_logs(tmp_path, monkeypatch):
    """The name is claimed atomically: a job that checked a name just before another one took it
    (two datagen runs started together) moves to the next name instead of writing over its log."""
    import kinflow.core._runlog as runlog

    monkeypatch.setattr(runlog.time, "strftime", lambda fmt: "20261222-120000")
    a = RunLog.create(tmp_path, "datagen", {})
    monkeypatch.setattr(runlog.Path, "exists", lambda self: False)  # the other job's check saw nothing yet
    b = RunLog.create(tmp_path, "datagen", {})
    monkeypatch.undo()
    a.close(), b.close()
    assert a.path.name == "datagen-20261222-120000.mcap" and b.path.name == "datagen-20261222-120000-1.mcap"
    assert read_run(a.path).config == {} and read_run(b.path).config == {}


@pytest.mark.parametrize("cut", ["header", "middle", "footer"])
def test_truncated_file_gives_one_clear_error(tmp_path, cut):
    path = tmp_path / "run.mcap"
    _write_sample(path)
    data = path.read_bytes()
    path.write_bytes(data[: {"header": 12, "middle": len(data) // 2, "footer": len(data) - 3}[cut]])
    with pytest.raises(RunLogError) as info:
        read_run(path)
    assert isinstance(info.value, KinflowError)
    assert str(info.value).startswith(f"{path}: cannot read run log: ")
    assert "\n" not in str(info.value)


def test_corrupt_or_missing_file_gives_clear_error(tmp_path):
    path = tmp_path / "run.mcap"
    _write_sample(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 16] = b"\xff" * 16
    path.write_bytes(bytes(data))
    with pytest.raises(RunLogError, match=str(path)):
        read_run(path)
    (tmp_path / "notes.mcap").write_text("not an mcap file")
    with pytest.raises(RunLogError, match="notes.mcap"):
        read_run(tmp_path / "notes.mcap")
    with pytest.raises(RunLogError, match="no such file"):
        read_run(tmp_path / "missing.mcap")


def test_numpy_and_nan_serialised(tmp_path):
    path = tmp_path / "run.mcap"
    cfg = {"arr": np.arange(3), "nan": float("nan"), "inf": np.float64(np.inf), "t": (1, 2)}
    with RunLog.create(path, "x", cfg) as log:
        log.log_metrics(np.int64(1), m=np.array([[1.5, np.nan]]), b=np.bool_(True))
    rec = read_run(path)
    assert rec.config == {"arr": [0, 1, 2], "nan": None, "inf": None, "t": [1, 2]}
    assert rec.metrics[0]["values"] == {"m": [[1.5, None]], "b": True}
    with pytest.raises(TypeError, match="object"):
        RunLog.create(tmp_path / "bad.mcap", "x", {"o": object()})
    assert not list(tmp_path.glob("bad*"))


def test_concurrent_writers(tmp_path):
    path = tmp_path / "run.mcap"
    with RunLog.create(path, "x", {}) as log:

        def work(k: int) -> None:
            for i in range(200):
                log.log_metrics(i, **{f"w{k}": float(i)})
                if i % 50 == 0:
                    log.event("tick", worker=k)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    rec = read_run(path)
    assert len(rec.metrics) == 800 and len(rec.events) == 16
    for k in range(4):
        np.testing.assert_array_equal(np.sort(rec.metric(f"w{k}")[0]), np.arange(200))
    json.dumps(rec.config)


def test_the_cli_compilation_cache_keeps_a_folder_named_for_jax(tmp_path, monkeypatch):
    """`kinflow …` turns on JAX's persistent cache in the user's cache folder, unless the user (or a
    test session) named one with JAX_COMPILATION_CACHE_DIR."""
    import jax

    from kinflow.core._jax_cache import enable_compilation_cache

    before = jax.config.jax_compilation_cache_dir
    try:
        monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "mine"))
        assert enable_compilation_cache() == tmp_path / "mine"
        assert jax.config.jax_compilation_cache_dir == before  # JAX reads the variable itself
        monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR")
        monkeypatch.setenv("KINFLOW_CACHE", str(tmp_path / "kf"))
        assert enable_compilation_cache() == tmp_path / "kf" / "jax"
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "kf" / "jax")
    finally:
        jax.config.update("jax_compilation_cache_dir", before)

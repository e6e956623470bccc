"""The README's main job, at an even smaller size: every stage runs and the report says what happened."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys

import numpy as np
import pytest

from kinflow.core import Dataset, GraspSet, read_run
from kinflow_testing import run_cli
from test_viewer import _frames_the_objects

SHIPPED = ("franka",)  # the grippers the installed models are judged for (each model compiles its own samplers)
GRIPPERS = ("franka",)  # one gripper: each more compiles its own training graph and samplers (minutes on CI); several grippers in one model: test_training
MODES = {"plain": "none", "guided": "collision-aware and contact"}
N = 8  # --samples
FRESH, FRESH_TARGET = 1, 6  # the installed models' fresh scenes and lift-tested grasps per scene
MIN_HELD = 12  # the demo's default on the CPU
LINE = re.compile(r"^(\w+)\s+(none|collision-aware and contact) guidance\s+success\s+([\d.]+) % \[([\d.–]+), ([\d.–]+)\]"
                  r"\s+collision\s+([\d.]+) %\s+NJD (–|[\d.]+)$", re.M)


def _no_nan(name):
    raise ValueError(f"report.json holds {name}")


def _pct(x):
    return f"{100 * x:.1f}"


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demo")
    out = tmp / "demo"
    env = {**os.environ, "KINFLOW_RUNS": str(tmp / "runs"), "COLUMNS": "160"}
    p = subprocess.run([sys.executable, "-m", "kinflow.core.cli", "demo", "-o", str(out), "--scenes", "3",
                        "--grippers", ",".join(GRIPPERS),
                        "--minutes", "0.4", "--candidates", "32", "--points", "768", "--samples", str(N),
                        "--fresh-scenes", str(FRESH), "--fresh-target", str(FRESH_TARGET),
                        "--shipped-grippers", ",".join(SHIPPED), "--model", "tiny"],
                       capture_output=True, text=True, env=env, timeout=1500)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    return out, p.stdout


@pytest.mark.slow
def test_demo_writes_a_complete_report(demo_run):
    out, stdout = demo_run
    report = out / "report"
    text = (report / "report.json").read_text()
    rep = json.loads(text, parse_constant=_no_nan)  # strict JSON: no NaN / Infinity
    assert rep["kind"] == "kinflow-demo" and rep["trained_on"] == list(GRIPPERS)

    # every gripper got validated data (extra scenes where the first three were not enough)
    ds = Dataset(out / "data")
    info = ds.info()
    assert rep["dataset"] == info and set(info["grippers"]) == set(GRIPPERS)
    for g in GRIPPERS:
        assert rep["data"]["held"][g] >= MIN_HELD and info["grippers"][g]["held"] == rep["data"]["held"][g]
        assert ds.units("train", [g]), g
        assert info["grippers"][g]["scenes"] == 3 + rep["data"]["extra_scenes"][g]
    assert rep["data"]["scenes"] == ["scene_000000", "scene_000001", "scene_000002"]
    assert rep["training"]["steps"] > 0 and np.isfinite(rep["training"]["final_loss"])
    assert rep["training"]["init"] is None  # 768-point clouds: no installed model has this network
    assert rep["training"]["model"] == "tiny" == rep["config"]["model"]  # --model reached the short pipeline
    assert "from random weights" in (out / "report" / "README.md").read_text()

    # both grippers sampled and evaluated, plain and guided; the printed lines say the same
    from kinflow.core import SceneSpec
    from kinflow.core.train import closing_occupancy
    from kinflow.datagen import PointCloud

    heldout = SceneSpec.load(report / rep["heldout"]["scene"])
    heldout_cloud = PointCloud.load(report / rep["heldout"]["cloud"])
    printed = {(m[0], m[1]): m for m in LINE.findall(stdout)}
    assert len(printed) == len(GRIPPERS) * len(MODES), stdout[-3000:]
    assert set(rep["results"]) == set(GRIPPERS) and set(rep["grasp_files"]) == set(GRIPPERS)
    for g in GRIPPERS:
        for mode, shown in MODES.items():
            e = rep["results"][g][mode]
            assert e["n"] == N and sum(e["outcomes"].values()) == N and sum(e["collision_outcomes"].values()) == N
            assert e["held"] == e["outcomes"].get("held", 0) and e["success_rate"] == e["held"] / N
            assert e["collision_rate"] == (N - e["collision_outcomes"].get("collision_free", 0)) / N
            lo, hi = e["success_ci95"]
            assert 0.0 <= lo <= e["success_rate"] <= hi <= 1.0
            if e["held"] >= 2:
                assert isinstance(e["njd"], float) and 0.0 <= e["njd"] <= 1.0
            else:
                assert e["njd"] is None  # undefined for fewer than two held grasps
            _, _, sr, ci_lo, ci_hi, cr, njd = printed[(g, shown)]
            assert (sr, ci_lo, ci_hi, cr) == (_pct(e["success_rate"]), _pct(lo), _pct(hi), _pct(e["collision_rate"]))
            assert njd == ("–" if e["njd"] is None else f"{e['njd']:.3f}")

            # the grasp file: verdicts and the flow path, t from 0 to the sampler's 0.99
            gs = GraspSet.load(report / rep["grasp_files"][g][mode])
            assert gs.gripper == g and len(gs) == N
            assert list(gs.labels) == [int(c == 0) for c in gs.extra["outcome_lift"]] and gs.labels.sum() == e["held"]
            assert gs.extra["path_poses"].shape == (N, 21, 4, 4) and gs.extra["path_dofs"].shape[:2] == (N, 21)
            np.testing.assert_allclose(gs.extra["path_times"][:, [0, -1]], np.tile([0.0, 0.99], (N, 1)))
            np.testing.assert_allclose(gs.extra["path_poses"][:, -1], gs.poses, atol=1e-6)
            # the closing-region column: the collision-free grasps with >= 3 cloud points between the contacts
            occ = closing_occupancy(gs, heldout_cloud.points, table_height=heldout.table.height) >= 3
            free = np.asarray([c == 0 for c in gs.extra["outcome_collision"]])
            assert e["occupied"] == {"min_points": 3, "lift_tested": int((occ & free).sum()),
                                     "held": int((occ & free & (gs.labels == 1)).sum())}
    assert "report:" in stdout and str(report / "README.md") in stdout

    # pictures: held-out + two training scenes, the loss curve, grasps of every sampled set
    img = rep["images"]
    assert img["shipped"] == [f"shipped-{g}-grasps.png" for g, r in rep["shipped"]["rows"].items()
                              if r["model"] and r.get("scenes")]
    assert img["scenes"] == ["scene-heldout.png", "scene-train-scene_000000.png", "scene-train-scene_000001.png"]
    assert img["training"] == ["loss.png"]
    assert img["grasps"] == [f"{g}-{m}-grasps.png" for g in GRIPPERS for m in MODES]
    md = (report / "README.md").read_text()
    assert "| gripper | guidance | success % [95 % CI] | collision % | NJD | held / sampled |" in md
    assert "quick protocol" in md and "EvalConfig.quick()" in md
    for g in GRIPPERS:
        assert f"| {g} | none |" in md and f"| {g} | collision-aware and contact |" in md
    for name in [p for kind in img.values() for p in kind]:
        assert (report / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in md

    # this run's own logs, in the report, readable; the demo's log has every stage and the results
    assert sorted(p.name for p in (report / "logs").iterdir()) == sorted(p.split("/")[-1] for p in rep["logs"])
    demo_log, train_log = (read_run(report / p) for p in rep["logs"])
    assert demo_log.metadata["command"] == "demo" and demo_log.metadata["status"] == "ok"
    assert demo_log.config["samples"] == N and demo_log.config["grippers"] == list(GRIPPERS)
    stages = [e["fields"]["stage"] for e in demo_log.events if e["kind"] == "stage" and "seconds" in e["fields"]]
    assert stages == ["shipped", "data", "train", "sample", "eval", "report"]
    assert len([e for e in demo_log.events if e["kind"] == "sampled"]) == len(GRIPPERS) * len(MODES)
    (final,) = [e for e in demo_log.events if e["kind"] == "results"]
    assert final["fields"]["results"] == rep["results"]
    assert {m["values"]["gripper"] for m in demo_log.metrics if m["values"].get("stage") == "scene"} == set(GRIPPERS)
    assert train_log.metadata["command"] == "train" and len(train_log.metric("loss")[0]) > 0


@pytest.mark.slow
def test_demo_first_judges_the_installed_models_on_fresh_scenes(demo_run):
    from kinflow.core import registry
    from kinflow.core.train._models import installed_models

    out, stdout = demo_run
    report = out / "report"
    rep = json.loads((report / "report.json").read_text())
    sh = rep["shipped"]
    img_names = rep["images"]["shipped"]
    models = installed_models()
    # every gripper asked for has a row (without --shipped-grippers: every gripper with joints): the
    # first installed model that knows it, or none
    assert set(sh["rows"]) == set(SHIPPED) and all(registry.get(g).n_dofs for g in sh["rows"])
    assert rep["config"]["shipped_grippers"] == list(SHIPPED) and set(sh["models"]) == {"jaws-small"}
    for g, row in sh["rows"].items():
        first = next((m.name for m in models if g in m.grippers), None)
        assert row["model"] == first, g
        if first is None:
            continue
        # judged on the first FRESH scenes that hold a grasp of it in the data, fewer when the (at most
        # three) batches of fresh scenes ran out first; the ones passed over are counted
        if not row["scenes"]:  # none of the fresh scenes holds a grasp of it in the data
            assert row["ungraspable_skipped"] == len(sh["scenes"]) and f"shipped-{g}-grasps.png" not in img_names
            for info in sh["models"].values():  # the folder its model was judged on (or would have been)
                y = Dataset(info["data"]).manifest["yields"]
                assert not any(y.get(f"{sid}/{g}", {}).get("held", 0) for sid in sh["scenes"]), g
            continue
        fresh_yields = Dataset(sh["models"][first]["data"]).manifest["yields"]
        graspable = [sid for sid in sh["scenes"] if fresh_yields.get(f"{sid}/{g}", {}).get("held", 0) > 0]
        assert row["scenes"] == min(FRESH, len(graspable)), (g, row, graspable)
        assert 0 < row["lift_tested"] <= FRESH_TARGET and row["sampled"] >= row["lift_tested"]
        assert row["success_rate"] == row["held"] / row["lift_tested"] and row["raw_rate"] == row["held"] / row["sampled"]
        grasps = sorted((report / "shipped" / first / "grasps").glob(f"{g}-*.npz"))
        assert len(grasps) == row["scenes"]
        gs = GraspSet.load(grasps[0])
        assert len(gs) == row["lift_tested"] and int((gs.labels == 1).sum()) == row["held"]
        assert list(gs.labels) == [int(c == 0) for c in gs.extra["outcome_lift"]]
        printed = re.search(rf"^{g}\s+model {first}\s+success\s+([\d.]+) %", stdout, re.M)
        assert printed and printed[1] == _pct(row["success_rate"]), stdout[-3000:]
    assert sh["rows"]["franka"]["model"] == "jaws-small"  # kinflow-models ships it
    assert sh["rows"]["franka"]["paper"] == {"me": 97.9, "njd": 0.247, "se": 98.1}
    # fresh objects: a procedural library no training set of the shipped models is drawn from
    fresh = Dataset(sh["models"]["jaws-small"]["data"])
    assert fresh.scene_ids("test") == sh["scenes"] and FRESH <= len(sh["scenes"]) <= 3 * FRESH
    assert sh["object_seed"] >= 1000 and all(fresh.scene(sid).objects for sid in sh["scenes"])
    # as the paper's test set, the judged scenes are those whose data unit holds a grasp for the gripper;
    # the ones passed over before them are counted
    held = {sid: fresh.manifest["yields"].get(f"{sid}/franka", {}).get("held", 0) for sid in sh["scenes"]}
    judged = sorted({GraspSet.load(p).scene_id for p in (report / "shipped" / "jaws-small" / "grasps").glob("franka-*.npz")})
    assert judged and all(held[sid] > 0 for sid in judged), (held, judged)
    before = [sid for sid in sh["scenes"] if sid < judged[-1]]
    assert sh["rows"]["franka"]["ungraspable_skipped"] == sum(held[sid] == 0 for sid in before)
    md = (report / "README.md").read_text()
    assert "## The installed models on fresh scenes" in md and "| paper ME success % / NJD |" in md
    assert "| franka | jaws-small |" in md and "97.9 / 0.247 | 98.1 |" in md
    assert "reference protocol" in md
    assert (report / "shipped" / "jaws-small" / "benchmark.md").is_file()


@pytest.mark.slow
def test_the_viewer_opens_the_demo_report(demo_run):
    from kinflow.core._viewer import view

    out, _ = demo_run
    rep = json.loads((out / "report" / "report.json").read_text())
    for g in GRIPPERS:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        v = view(out / "report", gripper=g, port=port)
        try:
            assert sorted(n for n in v.nodes if n.startswith("/grasps/")) == [f"/grasps/{i:05d}" for i in range(N)]
            assert {"/cloud", "/scene/table", "/flow/path"} <= set(v.nodes)
            assert sum(n.startswith("/scene/objects/") for n in v.nodes) == len(rep["heldout"]["objects"])
            assert (v.n_grasps, v.n_steps) == (N, 21) and v.gui["colour_by"].value == "lift"
            assert "collision-aware" in v.data.title and g in v.data.title
            assert "t = 0.99" in v.gui["info"].content
            _frames_the_objects(v)  # the held-out scene fills the view, not the table
            v.select(0, step=0)
            assert "t = 0.00" in v.gui["info"].content
        finally:
            v.stop()


def _cli(capsys, *args) -> tuple[int, str]:
    code, out, err = run_cli(capsys, *args)
    return code, " ".join((out + err).split())


@pytest.fixture
def _cli_env(tmp_path, monkeypatch):
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    monkeypatch.setenv("COLUMNS", "200")


def test_demo_bad_device(capsys, tmp_path, _cli_env):
    code, text = _cli(capsys, "demo", "-o", str(tmp_path / "d"), "--device", "tpu")
    assert code == 2 and "Invalid value for '--device'" in text and "'tpu' is not one of 'cpu', 'gpu'" in text
    assert "Traceback" not in text and not (tmp_path / "d").exists()


def test_demo_gpu_without_a_gpu_backend(capsys, tmp_path, _cli_env):
    import jax

    if jax.default_backend() == "gpu":
        pytest.skip("JAX has a GPU here; the check under test is for machines without one")
    code, text = _cli(capsys, "demo", "-o", str(tmp_path / "d"), "--device", "gpu")
    assert code == 2 and "Invalid value for '--device': JAX has no GPU backend here" in text
    assert not (tmp_path / "d").exists()


def test_demo_bad_model(capsys, tmp_path, _cli_env):
    code, text = _cli(capsys, "demo", "-o", str(tmp_path / "d"), "--model", "huge")
    assert code == 2 and "Invalid value for '--model'" in text and "'huge' is not one of 'tiny', 'small', 'reference'" in text
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("option", ["--grippers", "--shipped-grippers"])
@pytest.mark.parametrize("arg, message", [
    ("franka,alegro", "unknown gripper 'alegro'; available:"),
    ("franka,dummy", "gripper 'dummy' has no joints"),
    (" , ", "expected comma-separated gripper names"),
])
def test_demo_grippers_are_checked_first(capsys, tmp_path, _cli_env, option, arg, message):
    code, text = _cli(capsys, "demo", "-o", str(tmp_path / "d"), option, arg)
    assert code == 2 and f"Invalid value for '{option}'" in text and message in text
    assert "Traceback" not in text and not (tmp_path / "d").exists()

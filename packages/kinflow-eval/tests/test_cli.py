"""``kinflow eval run``: the report folder, the run log, and one-line errors."""

from __future__ import annotations

import json

import pytest
from kinflow.core import GraspSet, read_run
from kinflow.core.cli import main


def _files(tmp_path, helpers):
    scene = helpers.box_scene()
    grasps = helpers.franka_grasps([(0, 0, 0.18), (0.10, 0, 0.18), (0, 0, 0.12)])
    return scene.save(tmp_path / "scene.json"), grasps.save(tmp_path / "grasps.npz")


def _run(args, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    out = capsys.readouterr()
    return e.value.code, out.out, out.err


def test_eval_run_writes_the_report(tmp_path, helpers, capsys):
    scene, grasps = _files(tmp_path, helpers)
    out = tmp_path / "report"
    code, stdout, _ = _run(["eval", "run", "--grasps", str(grasps), "--scene", str(scene), "-o", str(out), "--quick",
                            "--workers", "1", "--set", "lift_height=0.04"], capsys)
    assert code in (0, None), stdout
    for name in ("report.json", "report.md", "collision.npz", "impulse.npz", "lift.npz", "held.png", "failed.png"):
        assert (out / name).is_file(), name
    rep = json.loads((out / "report.json").read_text())
    lift = rep["protocols"]["lift"]
    assert lift["reasons"] == {"held": 1, "no_contact_after_close": 1, "collision_at_pregrasp": 1}
    assert lift["success_rate_collision_free"] == 0.5 and rep["config"]["lift_height"] == 0.04
    md = (out / "report.md").read_text()
    assert "| success % / NJD | franka |" in md and "![held](held.png)" in md
    assert "lift: 1/3 ok" in stdout and "run log:" in stdout
    logs = list(out.glob("eval-run-*.mcap"))
    assert len(logs) == 1
    run = read_run(logs[0])
    assert run.config["eval"]["lift_height"] == 0.04 and run.config["protocols"] == ["collision", "impulse", "lift"]
    assert any(e["kind"] == "artifact" and e["fields"]["path"].endswith("report.md") for e in run.events)
    assert [m["values"]["protocol"] for m in run.metrics] == ["collision", "impulse", "lift"]


def test_eval_run_one_protocol_object_file(tmp_path, helpers, capsys):
    scene, grasps = _files(tmp_path, helpers)
    obj = tmp_path / "box.json"
    obj.write_text(helpers.box_scene().objects[0].object.model_dump_json())
    g = GraspSet.load(grasps)
    g.poses[:, 2, 3] -= 0.05  # the object alone sits at the origin, not on the table
    g.save(grasps)
    code, stdout, _ = _run(["eval", "run", "--grasps", str(grasps), "--scene", str(obj), "-o", str(tmp_path / "r"),
                            "--protocol", "collision", "--renders", "0", "--workers", "1"], capsys)
    assert code in (0, None)
    assert not (tmp_path / "r" / "lift.npz").exists() and not (tmp_path / "r" / "held.png").exists()
    assert "collision: 2/3 ok" in stdout


@pytest.mark.parametrize("extra, message", [
    (["--set", "impulse_force=-1"], "error: EvalConfig field 'impulse_force': Input should be greater than or equal to 0"),
    (["--set", "lift_steps"], "error: --set 'lift_steps': expected FIELD=VALUE"),
    (["--backend", "gpu"], "error: --backend 'gpu': expected cpu, mjx, warp"),
    (["--protocol", "drop"], "error: --protocol 'drop': expected lift, impulse, collision or all"),
])
def test_eval_run_errors_are_one_line(tmp_path, helpers, capsys, extra, message):
    scene, grasps = _files(tmp_path, helpers)
    code, _, err = _run(["eval", "run", "--grasps", str(grasps), "--scene", str(scene), "-o", str(tmp_path / "r")] + extra,
                        capsys)
    assert code == 2
    assert " ".join(err.split()).endswith(message)  # rich wraps long lines


def test_missing_grasp_file(tmp_path, helpers, capsys):
    scene, _ = _files(tmp_path, helpers)
    code, _, err = _run(["eval", "run", "--grasps", str(tmp_path / "nope.npz"), "--scene", str(scene), "-o",
                         str(tmp_path / "r")], capsys)
    assert code == 2 and " ".join(err.split()).endswith(f"error: {tmp_path / 'nope.npz'}: grasp file not found")

"""``kinflow grippers check`` finds what stops a plugin from getting grasps, on deliberately broken
copies of the Franka hand (spec file + URDF in a temporary folder, as a plugin author has them)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from kinflow.core import GripperSpec, registry
from kinflow.core.cli import app, load_command_plugins
from kinflow.datagen._check import check_gripper

load_command_plugins()


def _copy_franka(tmp_path: Path, *, urdf=lambda s: s, yaml=lambda s: s) -> Path:
    src = Path(registry.get("franka").source)
    (tmp_path / "franka.urdf").write_text(urdf((src.parent / "franka.urdf").read_text()))
    out = tmp_path / "broken.yaml"
    out.write_text(yaml(src.read_text()).replace("name: franka", "name: broken"))
    return out


def _failed(findings) -> dict[str, str]:
    return {f.check: f.detail for f in findings if f.status == "fail"}


PAD_BLOCK = """    <collision name="left_cover">
      <origin xyz="0 -0.0045 0.0445"/>
      <geometry><box size="0.017 0.012 0.017"/></geometry>
    </collision>
  </link>
  <link name="right_finger">"""


def test_a_box_in_front_of_the_pads_is_found(tmp_path):
    path = _copy_franka(tmp_path, urdf=lambda s: s.replace("  </link>\n  <link name=\"right_finger\">", PAD_BLOCK))
    failed = _failed(check_gripper(GripperSpec.from_file(path), candidates=0))
    assert "pads clear" in failed, failed
    assert "left_cover" in failed["pads clear"] and "12.0 mm" in failed["pads clear"], failed["pads clear"]


def test_a_300x_weak_actuator_is_found(tmp_path):
    path = _copy_franka(tmp_path, yaml=lambda s: s.replace("kp: 1000.0", "kp: 3.3"))
    failed = _failed(check_gripper(GripperSpec.from_file(path), candidates=0))
    assert set(failed) == {"squeeze"}, failed


def test_a_wrong_joint_axis_is_found(tmp_path):
    # the left finger slides along z instead of y: closing no longer brings the fingers together
    path = _copy_franka(tmp_path, urdf=lambda s: s.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>', 1))
    failed = _failed(check_gripper(GripperSpec.from_file(path), candidates=0))
    assert "closing" in failed, failed


def test_cli_passes_a_builtin_and_fails_a_broken_file(tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["grippers", "check", "franka", "--candidates", "8", "--json", str(tmp_path / "f.json")])
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "f.json").read_text())
    assert report["ok"] and {f["check"] for f in report["findings"]} >= {"kinematics", "pads clear", "squeeze", "sampler"}
    assert "8 held" in next(f["detail"] for f in report["findings"] if f["check"] == "sampler")
    (tmp_path / "weak").mkdir()
    path = _copy_franka(tmp_path / "weak", yaml=lambda s: s.replace("kp: 1000.0", "kp: 3.3"))
    res = runner.invoke(app, ["grippers", "check", str(path), "--candidates", "0"])
    assert res.exit_code == 1, res.output
    assert "squeeze" in res.output and "fail" in res.output


def test_a_spec_file_that_does_not_load_names_the_file(tmp_path):
    path = _copy_franka(tmp_path, yaml=lambda s: s.replace("base_link: hand", "base_link: nowhere"))
    res = CliRunner().invoke(app, ["grippers", "check", str(path), "--candidates", "0"])
    assert res.exit_code != 0
    assert "broken.yaml" in str(res.exception) + res.output and "base_link" in str(res.exception) + res.output


@pytest.mark.parametrize("name", [n for n in registry.names() if registry.get(n).n_dofs])
def test_every_registered_gripper_passes_the_physical_checks(name):
    """The built-in grippers and installed plugins pass the doctor's checks (sampler not judged here)."""
    failed = _failed(check_gripper(registry.get(name), candidates=0))
    assert not failed, failed

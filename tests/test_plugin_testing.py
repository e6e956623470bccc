"""A plugin's suite runs with plain `pytest` from the plugin's own folder, using kinflow.testing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_a_plugin_suite_collects_with_plain_pytest_from_its_folder():
    # -p no:xdist: the workspace's `-n auto` must not be needed (the plugin's own pytest settings apply)
    res = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:xdist"],
                         cwd=REPO / "plugins" / "kinflow-gripper-leap", capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for name in ("test_check_passes", "test_matches_reference_model", "test_datagen_unit", "test_some_grasp_holds"):
        assert f"tests/test_generic.py::TestLeap::{name}" in res.stdout, res.stdout[-3000:]


def test_a_generic_suite_without_a_gripper_name_fails_with_the_reason(tmp_path):
    (tmp_path / "test_x.py").write_text("from kinflow.testing import GripperPluginTests\n\n\n"
                                        "class TestNothing(GripperPluginTests):\n    pass\n")
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-k", "spec_and_urdf", str(tmp_path)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 1 and "set the class attribute 'gripper'" in res.stdout, res.stdout[-3000:]

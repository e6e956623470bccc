"""The README's main job, at an even smaller size: every stage runs and the report says what happened."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_demo_writes_a_complete_report(tmp_path):
    out = tmp_path / "demo"
    env = {**os.environ, "KINFLOW_RUNS": str(tmp_path / "runs"), "COLUMNS": "160"}
    p = subprocess.run([sys.executable, "-m", "kinflow.core.cli", "demo", "-o", str(out), "--scenes", "3",
                        "--minutes", "0.4", "--candidates", "32", "--points", "768", "--samples", "8"],
                       capture_output=True, text=True, env=env, timeout=1500)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    assert "report:" in p.stdout and "success" in p.stdout
    rep = json.loads((out / "report" / "report.json").read_text())
    assert rep["trained_on"], "no gripper had training data"
    assert set(rep["trained_on"]) | set(rep["no_training_data"]) == {"franka", "dexee"}
    assert rep["training"]["steps"] > 0 and rep["training"]["final_loss"] > 0
    assert rep["dataset"]["scenes"] == 3
    for g in rep["trained_on"]:
        for mode in ("plain", "guided"):
            e = rep["results"][g][mode]
            assert e["n"] == 8
            assert 0.0 <= e["success_rate"] <= 1.0 and 0.0 <= e["collision_rate"] <= 1.0
            assert sum(e["outcomes"].values()) == 8
    md = (out / "report" / "README.md").read_text()
    assert "| gripper | guidance | success % [95 % CI] | collision % | NJD |" in md
    for img in rep["images"]:
        assert (out / "report" / img).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({img})" in md
    assert "loss.png" in rep["images"] and "scene.png" in rep["images"]
    assert rep["logs"] and all(os.path.exists(p) for p in rep["logs"])

"""kinflow-eval on its own: a fresh virtual environment with only kinflow-core, kinflow-grippers and
kinflow-eval scores a saved grasp file; importing kinflow.eval loads no network code."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
UV = shutil.which("uv")
NETWORK_CODE = ("e3nn_jax", "equinox", "flax")
_PROBE = ("import sys, kinflow.eval\n"
          "from kinflow.eval import EvalConfig, lift_test, impulse_test, collision_check, write_report, render_grasps\n"
          "import kinflow.eval._commands, kinflow.eval._mjx\n"
          f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({NETWORK_CODE!r})))")


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "KINFLOW_PLUGINS", "PYTHONPATH")}
    env["COLUMNS"] = "200"
    return env


def _run(*args, **kw) -> subprocess.CompletedProcess:
    cmd = [str(a) for a in args]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=900, **kw)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_import_loads_no_network_code():
    out = _run(sys.executable, "-c", _PROBE).stdout.strip().splitlines()[-1]
    assert out == "[]", f"import kinflow.eval pulled in {out}"


@pytest.mark.slow
@pytest.mark.skipif(UV is None, reason="uv not found on PATH (needed to build wheels and create a venv)")
def test_fresh_venv_scores_a_grasp_file(tmp_path, helpers):
    dist = tmp_path / "dist"
    wheels = []
    for pkg in ("kinflow-core", "kinflow-grippers", "kinflow-eval"):
        _run(UV, "build", "--package", pkg, "--wheel", "-o", dist, cwd=REPO)
        found = sorted(dist.glob(f"{pkg.replace('-', '_')}-*.whl"))
        assert len(found) == 1, found
        wheels.append(found[0])
    venv = tmp_path / "venv"
    _run(UV, "venv", "-q", "--python", sys.executable, venv)
    python = venv / "bin" / "python"
    pins = tmp_path / "constraints.txt"  # uv.lock's versions, so that uv's cache serves them
    lock = subprocess.run([UV, "export", "--frozen", "--package", "kinflow-eval", "--no-emit-workspace", "--no-hashes",
                           "--no-dev", "--format", "requirements-txt", "-o", str(pins)],
                          cwd=REPO, capture_output=True, text=True, env=_env())
    _run(UV, "pip", "install", "-q", "--python", python, *(["-c", pins] if lock.returncode == 0 else []), *wheels)
    kinflow_dists = _run(python, "-c", "import importlib.metadata as m; print(sorted(d.metadata['Name'] for d in "
                                       "m.distributions() if d.metadata['Name'].startswith('kinflow')))").stdout
    assert kinflow_dists.strip() == "['kinflow-core', 'kinflow-eval', 'kinflow-grippers']"

    scene = helpers.box_scene().save(tmp_path / "scene.json")
    grasps = helpers.franka_grasps([(0, 0, 0.18), (0.10, 0, 0.18), (0, 0, 0.12)]).save(tmp_path / "grasps.npz")
    out = tmp_path / "report"
    _run(venv / "bin" / "kinflow", "eval", "run", "--grasps", grasps, "--scene", scene, "-o", out, "--quick",
         "--workers", "2", "--renders", "1", cwd=tmp_path)
    rep = json.loads((out / "report.json").read_text())
    assert rep["protocols"]["lift"]["reasons"] == {"held": 1, "no_contact_after_close": 1, "collision_at_pregrasp": 1}
    assert (out / "held.png").is_file() and list(out.glob("*.mcap"))
    probe = _run(python, "-c", _PROBE).stdout.strip().splitlines()[-1]
    assert probe == "[]", f"import kinflow.eval pulled in {probe} in the fresh environment"

"""Releases: every package builds its own wheel and sdist (own version, own CHANGELOG); from the wheels
alone, a fresh virtual environment with kinflow-core + kinflow-grippers + kinflow-eval scores a grasp
file and opens the viewer, and the LEAP plugin wheel installed on top adds its hand.

The wheels are built once per module (``uv build --package NAME``). Dependencies are pinned to
``uv.lock`` (``uv export``) so that uv's cache serves them. Helpers come from the plugin-install test
and from kinflow-eval's known-answer scenes, so the expected outcomes are the ones tested there.
"""

from __future__ import annotations

import importlib.util
import json
import re
import socket
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest
from test_plugin_install import UV, _env, _lists_leap, _run

REPO = Path(__file__).resolve().parents[1]
PROJECTS = {tomllib.loads(p.read_text())["project"]["name"]: p.parent
            for p in sorted([*REPO.glob("packages/*/pyproject.toml"), *REPO.glob("plugins/*/pyproject.toml")])}
SCORING = ("kinflow-core", "kinflow-grippers", "kinflow-eval")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(UV is None, reason="uv not found on PATH (needed to build wheels and create a venv)"),
]


def _known_answers():
    """kinflow-eval's scenes and grasps with known answers (its tests' conftest, loaded by path)."""
    path = REPO / "packages" / "kinflow-eval" / "tests" / "conftest.py"
    spec = importlib.util.spec_from_file_location("kinflow_eval_known_answers", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _version(name: str) -> str:
    return tomllib.loads((PROJECTS[name] / "pyproject.toml").read_text())["project"]["version"]


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """name → (wheel, sdist) of every workspace package, each built by its own ``uv build --package``."""
    out = tmp_path_factory.mktemp("dist")
    built = {}
    for name in PROJECTS:
        _run(UV, "build", "-q", "--package", name, "-o", out, cwd=REPO)
        stem = f"{name.replace('-', '_')}-{_version(name)}"
        wheels, sdists = sorted(out.glob(f"{stem}-*.whl")), sorted(out.glob(f"{stem}.tar.gz"))
        assert len(wheels) == 1 and len(sdists) == 1, f"{name}: expected one wheel and one sdist, got {wheels + sdists}"
        built[name] = (wheels[0], sdists[0])
    return built


@pytest.fixture(scope="module")
def venv(dist, tmp_path_factory) -> Path:
    """A fresh environment holding only kinflow-core, kinflow-grippers and kinflow-eval (from the wheels)."""
    tmp = tmp_path_factory.mktemp("release-venv")
    venv = tmp / "venv"
    _run(UV, "venv", "-q", "--python", sys.executable, venv)
    python = venv / "bin" / "python"
    pins = tmp / "constraints.txt"
    lock = subprocess.run([UV, "export", "--frozen", "--package", "kinflow-eval", "--no-emit-workspace", "--no-hashes",
                           "--no-dev", "--format", "requirements-txt", "-o", str(pins)],
                          cwd=REPO, capture_output=True, text=True, env=_env(), check=False)
    _run(UV, "pip", "install", "-q", "--python", python, *(["-c", pins] if lock.returncode == 0 else []),
         *(dist[n][0] for n in SCORING))
    names = _run(python, "-c", "import importlib.metadata as m; print(sorted(d.metadata['Name'] for d in "
                               "m.distributions() if d.metadata['Name'].startswith('kinflow')))").stdout
    assert names.strip() == str(sorted(SCORING)), f"the fresh environment holds {names.strip()}"
    return venv


def test_every_package_has_its_wheel_sdist_and_changelog(dist):
    assert {"kinflow-core", "kinflow-grippers", "kinflow-eval", "kinflow-datagen", "kinflow-models", "kinflow",
            "kinflow-gripper-leap"} <= set(dist)
    for name, (wheel, sdist) in dist.items():
        version = _version(name)
        changelog = (PROJECTS[name] / "CHANGELOG.md").read_text()
        releases = re.findall(r"^## \[(\d[^\]]*)\] - \d{4}-\d{2}-\d{2}$", changelog, re.M)
        assert releases and releases[0] == version, f"{name}: newest CHANGELOG release {releases[:1]} != {version}"
        assert "## [Unreleased]" in changelog and "### Added" in changelog
        with tarfile.open(sdist) as tar:
            members = {m.split("/", 1)[1] for m in tar.getnames() if "/" in m}
        assert {"CHANGELOG.md", "README.md", "pyproject.toml"} <= members, f"{sdist.name}: {sorted(members)[:10]}"
        with zipfile.ZipFile(wheel) as whl:
            meta = next(n for n in whl.namelist() if n.endswith(".dist-info/METADATA"))
            text = whl.read(meta).decode()
        assert f"Name: {name}\n" in text and f"Version: {version}\n" in text
        assert re.search(r"^License-Expression: Apache-2.0$", text, re.M), f"{wheel.name}: not Apache-2.0"


def test_the_meta_package_is_every_package_plus_the_pipeline_commands(dist):
    """``pip install kinflow`` pulls in every package of the workspace (plugins stay separate) and
    brings ``kinflow demo`` / ``kinflow benchmark`` through the same entry point as the others'."""
    with zipfile.ZipFile(dist["kinflow"][0]) as whl:
        names = whl.namelist()
        meta = whl.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
        eps = whl.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt"))).decode()
    required = {re.split(r"[<>=!~ ;\[]", line.split(": ", 1)[1])[0] for line in meta.splitlines()
                if line.startswith("Requires-Dist: ")}
    packages = {n for n in PROJECTS if (PROJECTS[n].parent.name == "packages" and n != "kinflow")}
    assert packages == {"kinflow-core", "kinflow-grippers", "kinflow-eval", "kinflow-datagen", "kinflow-models"}
    assert packages <= required and not any(r.startswith("kinflow-gripper-") for r in required)
    for n in packages:  # each range admits the workspace's version of the package
        (spec,) = [line.split(": ", 1)[1][len(n):] for line in meta.splitlines() if re.match(rf"Requires-Dist: {n}[<>=]", line)]
        low = re.search(r">=([\d.]+)", spec)[1]
        high = re.search(r"<([\d.]+)", spec)[1]
        version = tuple(map(int, _version(n).split(".")))
        assert tuple(map(int, low.split("."))) <= version < tuple(map(int, high.split("."))), (n, spec)
    assert "[kinflow.commands]" in eps and "pipeline = kinflow.pipeline._commands" in eps
    assert "kinflow/pipeline/_demo.py" in names and not any(n.startswith("kinflow/__init__") for n in names)
    with zipfile.ZipFile(dist["kinflow-datagen"][0]) as whl:  # the data package no longer trains or evaluates
        assert not any("_demo" in n or "_benchmark" in n for n in whl.namelist())


def test_scoring_install_evaluates_a_grasp_file(venv, tmp_path):
    ka = _known_answers()
    scene = ka.box_scene().save(tmp_path / "scene.json")
    grasps = ka.franka_grasps([(0, 0, 0.18), (0.10, 0, 0.18), (0, 0, 0.12)]).save(tmp_path / "grasps.npz")
    out = tmp_path / "report"
    _run(venv / "bin" / "kinflow", "eval", "run", "--grasps", grasps, "--scene", scene, "-o", out, "--quick",
         "--workers", "2", "--renders", "0", cwd=tmp_path)
    rep = json.loads((out / "report.json").read_text())
    assert rep["gripper"] == "franka" and rep["n_grasps"] == 3
    assert set(rep["protocols"]) == {"collision", "impulse", "lift"}
    lift = rep["protocols"]["lift"]
    assert lift["reasons"] == {"held": 1, "no_contact_after_close": 1, "collision_at_pregrasp": 1}
    assert (lift["n"], lift["success"], lift["backend"]) == (3, 1, "cpu")
    assert rep["protocols"]["collision"]["codes"]["collision"] == 1 and lift["success_rate_collision_free"] == 0.5
    assert (out / "report.md").is_file() and len(list(out.glob("eval-run-*.mcap"))) == 1

    with socket.socket() as s:  # the viewer runs from the wheels too (viser's client ships in its wheel)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    shown = _run(venv / "bin" / "kinflow", "view", out, "--port", port, "--no-block", cwd=tmp_path).stdout
    assert "3 of 3 grasps" in " ".join(shown.split())


def test_leap_wheel_on_top_adds_the_hand(venv, dist):
    python = venv / "bin" / "python"
    before = _run(venv / "bin" / "kinflow", "grippers", "list").stdout
    assert not _lists_leap(before) and "franka" in before
    _run(UV, "pip", "install", "-q", "--python", python, dist["kinflow-gripper-leap"][0])
    after = _run(venv / "bin" / "kinflow", "grippers", "list").stdout
    assert _lists_leap(after), f"'leap' not listed after installing the plugin wheel:\n{after}"
    assert "kinflow-gripper-leap" in after and "franka" in after

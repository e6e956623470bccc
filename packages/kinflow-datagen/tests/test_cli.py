"""``kinflow scenes generate`` (resumable, run log) and ``kinflow scenes render`` (PNG)."""

from __future__ import annotations

import json
import os

import pytest
from kinflow.core import SceneSpec, read_run

ARGS = ["--resolution", "64", "--points", "500", "--max-objects", "3"]


@pytest.fixture(scope="module")
def cli():
    from kinflow.core.cli import app, load_command_plugins
    from typer.testing import CliRunner

    if "datagen" not in load_command_plugins(app):
        pytest.fail("the 'datagen' kinflow.commands entry point is not installed (run uv sync)")
    runner = CliRunner()
    return lambda *a: runner.invoke(app, list(a), catch_exceptions=False)


def test_generate_then_resume(cli, tmp_path):
    out = tmp_path / "scenes"
    r = cli("scenes", "generate", "--n", "2", "--seed", "3", "-o", str(out), *ARGS)
    assert r.exit_code == 0, r.output
    assert "2 written, 0 already there" in r.output
    first = {p.name: p.stat().st_mtime_ns for p in out.glob("scene_*")}
    assert sorted(first) == ["scene_000000.cloud.npz", "scene_000000.json", "scene_000001.cloud.npz", "scene_000001.json"]
    scene = SceneSpec.load(out / "scene_000000.json")
    assert all(not os.path.isabs(o.object.collision[0].path) for o in scene.objects if o.object.collision)
    r = cli("scenes", "generate", "--n", "3", "--seed", "3", "-o", str(out), *ARGS)
    assert r.exit_code == 0 and "1 written, 2 already there" in r.output, r.output
    assert all(out.joinpath(n).stat().st_mtime_ns == t for n, t in first.items())  # not rewritten
    assert not list(out.rglob("*.partial"))
    log = r.output.split("run log:")[1].split(")")[0].strip().replace("\n", "")
    run = read_run(log)
    assert run.config["seed"] == 3 and len(run.metrics) == 1
    assert json.loads((out / "generate.json").read_text())["seed"] == 3


def test_generate_refuses_other_settings(cli, tmp_path):
    from kinflow.core import KinflowError

    out = tmp_path / "s"
    assert cli("scenes", "generate", "--n", "1", "--seed", "1", "-o", str(out), *ARGS).exit_code == 0
    with pytest.raises(KinflowError, match="generated with other settings \\(seed 1 -> 2"):
        cli("scenes", "generate", "--n", "1", "--seed", "2", "-o", str(out), *ARGS)


def test_render_writes_a_png(cli, tmp_path):
    out = tmp_path / "scenes"
    assert cli("scenes", "generate", "--n", "1", "--seed", "5", "-o", str(out), *ARGS).exit_code == 0
    png = tmp_path / "scene.png"
    r = cli("scenes", "render", str(out / "scene_000000.json"), "-o", str(png))
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    (out / "scene_000000.cloud.npz").unlink()  # without a cloud file it is ray-cast on the spot
    r = cli("scenes", "render", str(out / "scene_000000.json"), "-o", str(png), "--resolution", "48")
    assert r.exit_code == 0, r.output

"""The kinflow CLI: gripper commands, run logs, one-line errors."""

from __future__ import annotations

import pytest
from kinflow_testing import gripper_names, run_cli

from kinflow.core import read_run


def run(capsys, *args) -> tuple[int, str, str]:
    return run_cli(capsys, *args)


@pytest.fixture(autouse=True)
def _runs(tmp_path, monkeypatch):
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    monkeypatch.setenv("COLUMNS", "200")


def test_grippers_list_shows_every_registered_gripper(capsys):
    code, out, _ = run(capsys, "grippers", "list")
    assert code == 0
    for name in gripper_names():
        assert name in out
    assert "kinflow-grippers" in out
    assert "spec version" in out and "package version" in out
    from kinflow.core import registry

    franka = next(line for line in out.splitlines() if "franka" in line)
    assert registry.get("franka").version in franka and registry.provider("franka").version in franka


def test_grippers_show(capsys):
    code, out, _ = run(capsys, "grippers", "show", "franka")
    assert code == 0
    assert "finger_joint1" in out and "finger_joint2" in out  # DoF and its mimic coupling
    assert "contact candidates" in out
    assert "sampler's contact guidance: 3 cloud points within 10 mm, 5 mm a step (the defaults)" in out
    code, out, _ = run(capsys, "grippers", "show", "dexee")
    assert code == 0 and "sampler's contact guidance: 10 cloud points within 5 mm, 10 mm a step (this spec)" in out


def test_render_writes_png_and_run_log(capsys, tmp_path):
    png = tmp_path / "f.png"
    code, out, _ = run(capsys, "grippers", "render", "franka", "--config", "closed", "-o", str(png))
    assert code == 0, out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    logs = list((tmp_path / "runs").glob("grippers-render-*.mcap"))
    assert len(logs) == 1
    rec = read_run(logs[0])
    assert rec.config["gripper"] == "franka" and rec.config["config"] == "closed"
    assert any(e.get("kind") == "artifact" for e in rec.events)


def test_unknown_gripper_is_one_clear_line(capsys):
    code, out, err = run(capsys, "grippers", "render", "alegro")
    assert code == 2
    assert "unknown gripper 'alegro'; available:" in err
    assert "Traceback" not in err and err.strip().count("\n") == 0


def test_bad_config_value(capsys, tmp_path):
    code, _, err = run(capsys, "grippers", "render", "franka", "--config", "halfway", "-o", str(tmp_path / "x.png"))
    assert code == 2 and "unknown configuration 'halfway'" in err


def test_plugins_add_their_commands_once_per_process(capsys):
    """In-process ``main()`` calls (tests, notebooks) reuse the commands the plugins added: the
    command tree stays the same size, so typer's rebuild of it on every call does not grow."""
    import typer.main

    from kinflow.core import cli

    def size(cmd) -> int:
        return 1 + sum(size(c) for c in getattr(cmd, "commands", {}).values())

    assert run(capsys, "grippers", "list")[0] == 0
    first = ([g.name for g in cli.app.registered_groups], [c.name for c in cli.app.registered_commands],
             size(typer.main.get_command(cli.app)))
    assert "datagen" in first[1] and "eval" in first[0]  # the plugins' commands are there
    for _ in range(3):
        assert run(capsys, "grippers", "list")[0] == 0
    again = ([g.name for g in cli.app.registered_groups], [c.name for c in cli.app.registered_commands],
             size(typer.main.get_command(cli.app)))
    assert again == first
    assert cli.load_command_plugins() == cli.load_command_plugins(cli.app) and "datagen" in cli.load_command_plugins()

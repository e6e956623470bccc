"""The docs cannot drift (README.md, docs/*.md, every package's and plugin's README):

- the site builds strictly, and every nav entry's page exists;
- every ``kinflow ...`` line names a real command path and real options (checked against the CLI's
  command tree, then parsed by the CLI itself with ``--help`` appended);
- every ``python benchmarks/X.py ...`` line parses with that script's own argument parser;
- the TOML shown is valid: docs/training.md's a ``TrainConfig`` with the defaults it claims,
  docs/adding-a-gripper.md's the LEAP plugin's own ``pyproject.toml``;
- package READMEs stand alone (links stay inside the package).

That every command runs, and every Python block, is tests/test_docs_run.py.
"""

from __future__ import annotations

import argparse
import os
import re
import runpy
import subprocess
import sys
import tomllib

import pytest
import yaml
from doc_sources import (
    BENCHMARKS,
    COMMANDS,
    DOCS,
    REPO,
    blocks,
    command_tree,
    invocations,
    kinflow_argv,
    kinflow_commands,
    options,
    rel,
    resolve,
    run_cli,
    shell_lines,
    unwrap,
)


@pytest.fixture(scope="module")
def cli_tree():
    return command_tree()


# ------------------------------------------------------------------------------------ site
def test_docs_have_kinflow_commands():
    assert len(COMMANDS) >= 10, COMMANDS
    assert any(c.argv[:2] == ("eval", "run") for c in COMMANDS)
    assert any(rel(d).startswith("plugins/") for d in DOCS) and any(rel(d).startswith("packages/") for d in DOCS)


def _nav_pages(items):
    for item in items:
        if isinstance(item, str):
            yield item
        elif isinstance(item, dict):
            for v in item.values():
                yield from (_nav_pages(v) if isinstance(v, list) else _nav_pages([v]))


def test_every_nav_page_exists():
    sys.path.insert(0, str(REPO / "docs" / "hooks"))
    try:
        from kinflow_docs import GENERATED
    finally:
        sys.path.pop(0)
    nav = yaml.safe_load((REPO / "mkdocs.yml").read_text())["nav"]
    pages = list(_nav_pages(nav))
    assert "index.md" in pages and "cli.md" in pages
    missing = [p for p in pages if p not in GENERATED and not (REPO / "docs" / p).is_file()]
    assert not missing, f"mkdocs.yml nav names pages that do not exist under docs/: {missing}"


@pytest.mark.slow
def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "COLUMNS": "200", "KINFLOW_RUNS": str(tmp_path / "runs")}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)], cwd=REPO,
                          capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    cli = (site / "cli" / "index.html").read_text()
    for name in ("kinflow grippers list", "kinflow eval run", "kinflow view", "--max-grasps"):
        assert name in cli, f"{name} missing from the generated CLI reference"
    index = (site / "index.html").read_text()
    assert "Quickstart" in index and 'href="adding-a-gripper/"' in index  # the README, links into the site


def test_package_readmes_stand_alone():
    """Package READMEs are shown outside the repository (sdists, the package index): their links
    point into the package itself or to a full URL, and each says how to install and use it."""
    for doc in DOCS:
        if not rel(doc).startswith(("packages/", "plugins/")):
            continue
        text = doc.read_text()
        for target in re.findall(r"\]\(([^)\s#]+)", text):
            if not re.match(r"^[a-z]+://", target):
                real = (doc.parent / target).resolve()
                assert real.is_relative_to(doc.parent.resolve()) and real.exists(), f"{rel(doc)}: link {target} leaves the package"
        assert "pip install" in text and re.search(r"^```(python|bash)$", text, re.M), f"{rel(doc)}: no install / usage"

# ------------------------------------------------------------------------------------ command names
@pytest.mark.parametrize("c", COMMANDS, ids=[str(c)[:90] for c in COMMANDS])
def test_doc_command_is_valid(c, cli_tree, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    cmd, path, rest = resolve(cli_tree, c.argv)
    root_opts = {o for p in cli_tree.params for o in (*p.opts, *p.secondary_opts)}
    opts = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)} | root_opts | {"--help"}
    for name in options(rest):
        assert name in opts, f"{c.where}: `{' '.join(path)}` has no option {name} (options: {', '.join(sorted(opts))})"
    out = run_cli([*c.argv, "--help"], capsys)
    assert "Usage" in out


def test_the_check_catches_drift(cli_tree, capsys):
    """A renamed command or option fails the check (so the docs test above means something)."""
    with pytest.raises(AssertionError, match="no such command"):
        resolve(cli_tree, ["grippers", "lst"])
    cmd, _, rest = resolve(cli_tree, ["eval", "run", "--grasp", "g.npz"])
    assert "--grasp" not in {o for p in cmd.params for o in p.opts} and rest[0] == "--grasp"
    assert kinflow_argv("uv run kinflow eval run [--backend cpu|mjx] -o r/ | tee log  # note") == [
        ["eval", "run", "--backend", "cpu|mjx", "-o", "r/"]]
    (c,) = kinflow_commands("kinflow scenes generate --n N -o DIR", "x", inline=False)
    assert not c.concrete
    (c,) = kinflow_commands("uv run kinflow grippers show leap", "x", inline=False)
    assert c.concrete and c.argv == ("grippers", "show", "leap")
    assert unwrap(["uv", "run", "--with", "torch", "python", "b.py"]) == ["python", "b.py"]
    from kinflow.core.cli import main

    with pytest.raises(SystemExit) as e:
        main(["eval", "run", "--grasp", "g.npz", "--help"])
    assert e.value.code == 2 and "No such option" in capsys.readouterr().err

# ------------------------------------------------------------------------------------ benchmarks
@pytest.mark.parametrize("where, script, args", BENCHMARKS, ids=[f"{w} {s}" for w, s, _ in BENCHMARKS])
def test_benchmark_command_parses(where, script, args, monkeypatch, capsys):
    """The script's own argparse parser accepts the documented arguments (found through --help)."""
    path = REPO / script
    assert path.is_file(), f"{where}: {script} does not exist"
    parsers = []

    def capture(self, args=None, namespace=None):
        parsers.append(self)
        raise SystemExit(0)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    monkeypatch.setattr(sys, "argv", [str(path), "--help"])
    monkeypatch.setattr(sys, "path", list(sys.path))
    with pytest.raises(SystemExit):
        runpy.run_path(str(path), run_name="__main__")
    sys.modules.pop("_common", None)
    assert parsers, f"{script}: no argparse parser reached"
    monkeypatch.undo()
    parser = parsers[-1]
    assert "usage" in parser.format_help()
    try:
        parser.parse_args(args)
    except SystemExit:
        pytest.fail(f"{where}: python {script} {' '.join(args)}: {capsys.readouterr().err.strip().splitlines()[-1]}")


def test_docs_have_benchmark_commands():
    assert {s for _, s, _ in BENCHMARKS} >= {"benchmarks/fk.py", "benchmarks/eval_throughput.py", "benchmarks/model.py"}


def test_scripts_and_test_paths_in_docs_exist():
    for doc in DOCS:
        for lineno, line in shell_lines(doc.read_text()):
            for argv in invocations(line):
                if argv[:1] == ["python"] and len(argv) > 1 and argv[1].endswith(".py"):
                    assert (REPO / argv[1]).is_file(), f"{rel(doc)}:{lineno}: {argv[1]} does not exist"
                if argv[:1] == ["pytest"]:
                    for a in argv[1:]:
                        if not a.startswith("-") and ("/" in a or a.endswith(".py")) and argv[argv.index(a) - 1] != "-k":
                            assert (REPO / a.split("::")[0]).exists(), f"{rel(doc)}:{lineno}: {a} does not exist"

# ------------------------------------------------------------------------------------ TOML
def test_training_toml_is_a_valid_config(tmp_path):
    from kinflow.core.train import TrainConfig

    path = tmp_path / "train.toml"
    (block,) = [code for _, code in blocks((REPO / "docs" / "training.md").read_text(), {"toml"})]
    path.write_text(block)
    cfg = TrainConfig.from_file(path)
    doc = tomllib.loads(block)
    # "every field has the reference's default": all but the dataset and output folders
    for key, value in doc.items():
        if key in ("dataset", "out"):
            continue
        if isinstance(value, dict):
            for k, v in value.items():
                assert getattr(getattr(cfg, key), k) == v == getattr(type(getattr(cfg, key))(), k), f"[{key}] {k}"
        else:
            assert value == TrainConfig.model_fields[key].default, f"training.md: {key} = {value} is not the default"
    o = cfg.optim
    assert (o.init_lr, o.peak_lr, o.warmup_steps, o.end_lr, o.decay_steps) == (1e-4, 3e-4, 100, 8e-5, 10_000)  # the comment
    m = cfg.model
    assert (m.l_max, m.channels, m.n_points, m.stage_points) == (2, 64, 15_000, (2000, 200, 40))  # the comment


def test_plugin_pyproject_in_docs_matches_the_plugin():
    (block,) = [code for _, code in blocks((REPO / "docs" / "adding-a-gripper.md").read_text(), {"toml"})]
    doc = tomllib.loads(block)
    real = tomllib.loads((REPO / "plugins" / "kinflow-gripper-leap" / "pyproject.toml").read_text())
    assert doc["project"]["name"] == real["project"]["name"]
    assert doc["project"]["entry-points"] == real["project"]["entry-points"]
    assert doc["build-system"] == real["build-system"]
    assert doc["tool"]["hatch"]["build"]["targets"]["wheel"] == real["tool"]["hatch"]["build"]["targets"]["wheel"]

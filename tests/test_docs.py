"""The docs cannot drift: the site builds strictly, and every ``kinflow ...`` command line in README.md
and docs/*.md names a real command path and real options (checked against the CLI's command tree,
then run with ``--help`` appended, which parses the line without doing the work)."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL_LANGS = {"", "bash", "sh", "shell", "console", "text"}
_FENCE = re.compile(r"^([ \t]*)(```+|~~~+)[ \t]*([\w+-]*)[^\n]*\n(.*?)^\1\2[ \t]*$", re.M | re.S)
_INLINE = re.compile(r"(?<!`)`((?:uv run )?kinflow [^`]+)`(?!`)")


def _shell_lines(text: str):
    """(line number, command line) of every line of the shell-like fenced blocks; continuations joined."""
    for m in _FENCE.finditer(text):
        if m.group(3).lower() not in SHELL_LANGS:
            continue
        first = text.count("\n", 0, m.start(4)) + 1
        pending, start = "", None
        for k, line in enumerate(m.group(4).splitlines()):
            start = first + k if not pending else start
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            yield start, pending + line
            pending = ""


def _kinflow_argv(line: str) -> list[list[str]]:
    """The ``kinflow`` invocations in a shell line (after ``$``, ``uv run``; split at pipes and ``&&``).

    Synopsis brackets (``[--backend cpu|mjx]``) and ellipses are dropped: the test checks names only.
    """
    line = line.strip().removeprefix("$ ")
    try:
        tokens = shlex.split(line, comments=True)
    except ValueError:
        return []
    out, cur = [], []
    for t in tokens + ["&&"]:
        if t in ("&&", "||", ";", "|"):
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(t)
    found = []
    for argv in out:
        while argv[:2] == ["uv", "run"] or argv[:1] in (["env"], ["time"]):
            argv = argv[2:] if argv[:2] == ["uv", "run"] else argv[1:]
        if argv[:1] == ["kinflow"]:
            argv = [a.strip("[]") for a in argv[1:]]
            found.append([a for a in argv if a and a not in ("...", "…")])
    return found


def doc_commands() -> list[tuple[str, list[str]]]:
    cmds = []
    for doc in DOCS:
        text = doc.read_text()
        seen = set()
        for lineno, line in _shell_lines(text):
            for argv in _kinflow_argv(line):
                cmds.append((f"{doc.relative_to(REPO)}:{lineno}", argv))
                seen.add(tuple(argv))
        fenced = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
        for m in _INLINE.finditer(fenced):
            for argv in _kinflow_argv(m.group(1)):
                if tuple(argv) not in seen:
                    cmds.append((f"{doc.relative_to(REPO)}:{fenced.count(chr(10), 0, m.start()) + 1}", argv))
    return cmds


COMMANDS = doc_commands()


@pytest.fixture(scope="module")
def cli_tree():
    import typer.main
    from kinflow.core import cli

    cli.load_command_plugins()
    return typer.main.get_command(cli.app)


def _resolve(root, argv: list[str]):
    """The command an argv names, and the arguments left for it; a typo names what exists."""
    cmd, path, rest = root, ["kinflow"], list(argv)
    while getattr(cmd, "commands", None) is not None and rest and not rest[0].startswith("-"):
        name = rest.pop(0)
        if name not in cmd.commands:
            raise AssertionError(f"`{' '.join(path)} {name}`: no such command (has: {', '.join(sorted(cmd.commands))})")
        cmd, path = cmd.commands[name], path + [name]
    return cmd, path, rest


def test_docs_have_kinflow_commands():
    assert len(COMMANDS) >= 10, COMMANDS
    assert any(argv[:2] == ["eval", "run"] for _, argv in COMMANDS)


@pytest.mark.parametrize("where, argv", COMMANDS, ids=[f"{w} kinflow {' '.join(a)}"[:90] for w, a in COMMANDS])
def test_doc_command_is_valid(where, argv, cli_tree, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    cmd, path, rest = _resolve(cli_tree, argv)
    root_opts = {o for p in cli_tree.params for o in (*p.opts, *p.secondary_opts)}
    opts = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)} | root_opts | {"--help"}
    for tok in rest:
        if tok.startswith("-") and not re.fullmatch(r"-\d.*", tok):
            name = tok.split("=", 1)[0]
            assert name in opts, f"{where}: `{' '.join(path)}` has no option {name} (options: {', '.join(sorted(opts))})"
    from kinflow.core.cli import main

    with pytest.raises(SystemExit) as e:
        main(argv + ["--help"])
    out = capsys.readouterr()
    assert e.value.code in (0, None), f"{where}: kinflow {' '.join(argv)} --help exited {e.value.code}:\n{out.err}"
    assert "Usage" in out.out


def test_python_scripts_in_docs_exist():
    for doc in DOCS:
        for lineno, line in _shell_lines(doc.read_text()):
            for script in re.findall(r"\bpython\s+(\S+\.py)\b", line):
                assert (REPO / script).is_file(), f"{doc.relative_to(REPO)}:{lineno}: {script} does not exist"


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


def test_the_check_catches_drift(cli_tree, capsys):
    """A renamed command or option fails the check (so the docs test above means something)."""
    with pytest.raises(AssertionError, match="no such command"):
        _resolve(cli_tree, ["grippers", "lst"])
    cmd, _, rest = _resolve(cli_tree, ["eval", "run", "--grasp", "g.npz"])
    assert "--grasp" not in {o for p in cmd.params for o in p.opts} and rest[0] == "--grasp"
    assert _kinflow_argv("uv run kinflow eval run [--backend cpu|mjx] -o r/ | tee log  # note") == [
        ["eval", "run", "--backend", "cpu|mjx", "-o", "r/"]]
    from kinflow.core.cli import main

    with pytest.raises(SystemExit) as e:
        main(["eval", "run", "--grasp", "g.npz", "--help"])
    assert e.value.code == 2 and "No such option" in capsys.readouterr().err

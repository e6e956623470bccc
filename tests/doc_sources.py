"""The commands, code blocks and config files that README.md, docs/*.md and every package's and
plugin's README show, parsed (for tests/test_docs.py and tests/test_docs_run.py)."""

from __future__ import annotations

import dataclasses
import re
import shlex
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), *sorted(REPO.glob("packages/*/README.md")),
        *sorted(REPO.glob("plugins/*/README.md"))]
SHELL_LANGS = {"", "bash", "sh", "shell", "console", "text"}
_FENCE = re.compile(r"^([ \t]*)(```+|~~~+)[ \t]*([\w+-]*)[^\n]*\n(.*?)^\1\2[ \t]*$", re.M | re.S)
_SPAN = re.compile(r"(?<!`)`([^`]+?)`(?!`)")
_PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(=[A-Z_]+)?$")  # NAME, DIR, FIELD=VALUE


def rel(doc: Path) -> str:
    return doc.relative_to(REPO).as_posix()


# ------------------------------------------------------------------------------------ parsing
def blocks(text: str, langs: set[str]):
    """(first line number, code) of the fenced blocks in one of ``langs``."""
    for m in _FENCE.finditer(text):
        if m.group(3).lower() in langs:
            code = "\n".join(line[len(m.group(1)):] for line in m.group(4).splitlines())
            yield text.count("\n", 0, m.start(4)) + 1, code


def shell_lines(text: str):
    """(line number, command line) of every line of the shell-like fenced blocks; continuations joined."""
    for first, code in blocks(text, SHELL_LANGS):
        pending, start = "", None
        for k, line in enumerate(code.splitlines()):
            start = first + k if not pending else start
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            yield start, pending + line
            pending = ""


def spans(text: str):
    """(line number, text) of the inline code spans outside fenced blocks; line breaks inside joined."""
    blanked = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    for m in _SPAN.finditer(blanked):
        if "\n\n" not in m.group(1):
            yield blanked.count("\n", 0, m.start()) + 1, " ".join(m.group(1).split())


def invocations(line: str) -> list[list[str]]:
    """The commands of a shell line (after ``$``; split at pipes, ``&&``, ``;``), comments dropped."""
    try:
        tokens = shlex.split(line.strip().removeprefix("$ "), comments=True)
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
    return [unwrap(argv) for argv in out]


def unwrap(argv: list[str]) -> list[str]:
    """Drop what launches a command: ``uv run [--with X ...]``, ``env``, ``time``, ``VAR=value``."""
    while argv:
        if argv[:2] == ["uv", "run"]:
            argv = argv[2:]
            while argv and argv[0].startswith("--"):
                argv = argv[2:] if "=" not in argv[0] else argv[1:]
        elif argv[0] in ("env", "time") or re.fullmatch(r"[A-Z_][A-Z0-9_]*=\S*", argv[0]):
            argv = argv[1:]
        else:
            return argv
    return argv


@dataclasses.dataclass(frozen=True)
class DocCommand:
    where: str        # file:line
    argv: tuple       # after `kinflow`, synopsis brackets and ellipses dropped
    concrete: bool    # a command line to type (no placeholders, alternatives, brackets)
    inline: bool      # written in prose (`kinflow sample --path`): names only, never run

    def __str__(self):
        return f"{self.where}: kinflow {' '.join(self.argv)}"


def kinflow_argv(line: str) -> list[list[str]]:
    """The ``kinflow`` invocations in a shell line, synopsis brackets (``[--backend cpu|mjx]``) and
    ellipses dropped: the names are checked, not the values."""
    return [list(c.argv) for c in kinflow_commands(line, "-", inline=False)]


def kinflow_commands(line: str, where: str, *, inline: bool) -> list[DocCommand]:
    found = []
    for argv in invocations(line):
        if argv[:1] != ["kinflow"]:
            continue
        raw = argv[1:]
        names = [a.strip("[]") for a in raw]
        names = [a for a in names if a and a not in ("...", "…")]
        synopsis = any(set(a) & set("[]|…") or "..." in a or _PLACEHOLDER.match(a) for a in raw)
        found.append(DocCommand(where, tuple(names), not synopsis and not inline, inline))
    return found


def doc_commands() -> list[DocCommand]:
    cmds = []
    for doc in DOCS:
        text = doc.read_text()
        seen = set()
        for lineno, line in shell_lines(text):
            for c in kinflow_commands(line, f"{rel(doc)}:{lineno}", inline=False):
                cmds.append(c)
                seen.add(c.argv)
        for lineno, span in spans(text):
            if re.match(r"^(uv run )?kinflow ", span):
                cmds += [c for c in kinflow_commands(span, f"{rel(doc)}:{lineno}", inline=True) if c.argv not in seen]
    return cmds


def benchmark_commands() -> list[tuple[str, str, list[str]]]:
    """(where, script, arguments) of every ``python benchmarks/X.py ...`` line and inline span."""
    out = []
    for doc in DOCS:
        text = doc.read_text()
        lines = [*shell_lines(text), *((n, s) for n, s in spans(text) if "benchmarks/" in s)]
        for lineno, line in lines:
            for argv in invocations(line):
                if argv[:1] == ["python"] and len(argv) > 1 and argv[1].startswith("benchmarks/"):
                    out.append((f"{rel(doc)}:{lineno}", argv[1], argv[2:]))
    return out


COMMANDS = doc_commands()
BENCHMARKS = benchmark_commands()
PY_DOCS = [doc for doc in DOCS if any(blocks(doc.read_text(), {"python", "py"}))]


def command_tree():
    """The root click command of ``kinflow``, every plugin's sub-commands added."""
    import typer.main
    from kinflow.core import cli

    cli.load_command_plugins()
    return typer.main.get_command(cli.app)


def resolve(root, argv):
    """The command an argv names, and the arguments left for it; a typo names what exists."""
    cmd, path, rest = root, ["kinflow"], list(argv)
    while getattr(cmd, "commands", None) is not None and rest and not rest[0].startswith("-"):
        name = rest.pop(0)
        if name not in cmd.commands:
            raise AssertionError(f"`{' '.join(path)} {name}`: no such command (has: {', '.join(sorted(cmd.commands))})")
        cmd, path = cmd.commands[name], path + [name]
    return cmd, path, rest


def options(argv_rest) -> dict[str, list[str | None]]:
    """Option → the values the docs give it (None for a flag or a value-less synopsis)."""
    out: dict[str, list] = {}
    for i, tok in enumerate(argv_rest):
        if tok.startswith("-") and not re.fullmatch(r"-\d.*", tok):
            name, _, val = tok.partition("=")
            nxt = argv_rest[i + 1] if i + 1 < len(argv_rest) else None
            out.setdefault(name, []).append(val or (nxt if nxt is not None and not nxt.startswith("-") else None))
    return out


def run_cli(argv, capsys) -> str:
    from kinflow.core.cli import main

    with pytest.raises(SystemExit) as e:
        main(list(argv))
    out = capsys.readouterr()
    assert e.value.code in (0, None), f"kinflow {' '.join(argv)} exited {e.value.code}:\n{out.out[-3000:]}\n{out.err[-3000:]}"
    return out.out + out.err

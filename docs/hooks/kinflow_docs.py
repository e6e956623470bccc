"""MkDocs hooks: pages made from the code at build time, so the site cannot drift from it.

- ``index.md`` is the README (links into ``docs/`` made relative to the site);
- ``cli.md`` is the reference of every ``kinflow`` command, read from the CLI's own command tree
  after the ``kinflow.commands`` plugins have added theirs;
- files outside ``docs/`` that a page links to (pictures under ``packages/*/docs``) are copied in;

``python docs/hooks/kinflow_docs.py`` prints the CLI reference.
"""

from __future__ import annotations

import os
import posixpath
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
GENERATED = ("index.md", "cli.md")
ASSETS = "_repo"  # where files from outside docs/ go in the site
_LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s#]+)(#[^)\s]*)?(\s+\"[^\"]*\")?\)")


# ------------------------------------------------------------------------------------ CLI reference
def _cell(s: str) -> str:
    return " ".join(str(s).split()).replace("|", "\\|")


def _command_tree():
    """The root click group of ``kinflow`` with every plugin command, and plugin name → distribution."""
    import importlib.metadata as md

    import typer.main
    from kinflow.core import cli
    from kinflow.core._hookspecs import COMMAND_GROUP

    if not getattr(cli, "_docs_plugins_loaded", False):  # `mkdocs serve` rebuilds in one process
        cli.load_command_plugins()
        cli._docs_plugins_loaded = True
    providers = {ep.name: ep.dist.name if ep.dist else ep.value for ep in md.entry_points(group=COMMAND_GROUP)}
    return typer.main.get_command(cli.app), providers


def _walk(cmd, ctx, path):
    import typer

    yield path, cmd, ctx
    for name in sorted(getattr(cmd, "commands", {}) or {}):
        sub = cmd.commands[name]
        if not sub.hidden:
            yield from _walk(sub, typer.Context(sub, info_name=name, parent=ctx), path + [name])


def cli_markdown() -> str:
    """Markdown reference of ``kinflow`` and every sub-command: usage, arguments and options."""
    import typer

    root, providers = _command_tree()
    out = ["# CLI reference", "",
           "Generated from the `kinflow` command tree when the site is built, plugins' commands included "
           "(`kinflow COMMAND --help` prints the same).", ""]
    for path, cmd, ctx in _walk(root, typer.Context(root, info_name="kinflow"), ["kinflow"]):
        name = " ".join(path)
        level = "#" * min(len(path) + 1, 4)
        out += [f"{level} `{name}`", ""]
        if len(path) == 2 and path[1] in providers:
            out += [f"*Added by the plugin `{path[1]}` of `{providers[path[1]]}`.*", ""]
        if cmd.help:
            out += [cmd.help.strip(), ""]
        out += ["```text", cmd.get_usage(ctx).strip(), "```", ""]
        rows = [p.get_help_record(ctx) for p in cmd.get_params(ctx)]
        rows = [r for r in rows if r is not None and not r[0].startswith("--help")]
        if rows:
            out += ["| argument / option | description |", "|---|---|"]
            out += [f"| `{_cell(opt)}` | {_cell(desc)} |" for opt, desc in rows]
            out.append("")
        subs = {n: c for n, c in (getattr(cmd, "commands", {}) or {}).items() if not c.hidden}
        if subs:
            out += ["| command | what |", "|---|---|"]
            out += [f"| `{name} {n}` | {_cell(c.get_short_help_str(limit=120))} |" for n, c in sorted(subs.items())]
            out.append("")
    return "\n".join(out)


# ------------------------------------------------------------------------------------ links and files
def _rewrite_links(text: str, src_dir: Path, page_dir: str, docs_dir: Path, outside: dict[str, Path]) -> str:
    """Point relative links of a page (written in ``src_dir``, served at ``page_dir``) into the site."""

    def sub(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"^[a-z]+:", target) or target.startswith("/"):
            return m.group(0)
        real = (src_dir / target).resolve()
        if not real.exists():
            return m.group(0)  # left for mkdocs to report
        try:
            uri = real.relative_to(docs_dir.resolve()).as_posix()
        except ValueError:
            uri = f"{ASSETS}/{real.relative_to(REPO).as_posix()}"
            outside[uri] = real
        new = posixpath.relpath(uri, page_dir or ".")
        return f"{m.group(1)}{new}{m.group(3) or ''}{m.group(4) or ''})"

    return _LINK.sub(sub, text)


def _outside_links(docs_dir: Path) -> dict[str, Path]:
    found: dict[str, Path] = {}
    _rewrite_links((REPO / "README.md").read_text(), REPO, "", docs_dir, found)
    for md in docs_dir.glob("**/*.md"):
        rel = md.relative_to(docs_dir).parent.as_posix()
        _rewrite_links(md.read_text(), md.parent, "" if rel == "." else rel, docs_dir, found)
    return found


# ------------------------------------------------------------------------------------ mkdocs events
def on_files(files, config, **_):
    from mkdocs.structure.files import File

    docs = Path(config["docs_dir"])
    readme = _rewrite_links((REPO / "README.md").read_text(), REPO, "", docs, {})
    for uri, content in (("index.md", readme), ("cli.md", cli_markdown())):
        if files.get_file_from_path(uri) is not None:
            files.remove(files.get_file_from_path(uri))
        files.append(File.generated(config, uri, content=content))
    for uri, real in _outside_links(docs).items():
        if files.get_file_from_path(uri) is None:
            files.append(File.generated(config, uri, abs_src_path=os.fspath(real)))
    return files


def on_page_markdown(markdown, page, config, **_):
    if page.file.src_uri in GENERATED:
        return markdown
    docs = Path(config["docs_dir"])
    src = Path(page.file.abs_src_path).parent
    page_dir = posixpath.dirname(page.file.src_uri)
    return _rewrite_links(markdown, src, page_dir, docs, {})


if __name__ == "__main__":
    print(cli_markdown())

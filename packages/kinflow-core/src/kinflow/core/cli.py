"""The ``kinflow`` command. Packages add sub-commands through the ``kinflow.commands`` entry points."""

from __future__ import annotations

import importlib.metadata as md
import os
import sys
import warnings
import weakref
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from ._errors import KinflowError
from ._hookspecs import COMMAND_GROUP, PROJECT, CommandHooks

app = typer.Typer(name="kinflow", help="Grasp synthesis for any gripper.", no_args_is_help=True, add_completion=False,
                  pretty_exceptions_enable=False)
grippers_app = typer.Typer(help="Inspect the registered grippers.", no_args_is_help=True)
app.add_typer(grippers_app, name="grippers")
console = Console()
err_console = Console(stderr=True)

RUNS_ENV = "KINFLOW_RUNS"


def runs_dir() -> Path:
    """Where run logs go: ``$KINFLOW_RUNS`` or ``./runs``."""
    return Path(os.environ.get(RUNS_ENV, "runs"))


def run_log(command: str, config: dict):
    """Open the MCAP run log of a command (see :class:`kinflow.core.RunLog`)."""
    from ._runlog import RunLog

    return RunLog.create(runs_dir(), command=command, config=config)


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show full tracebacks on errors.")) -> None:
    """kinflow: one model, any gripper."""


# ---------------------------------------------------------------------------------- grippers
@grippers_app.command("list")
def grippers_list() -> None:
    """List the registered grippers: DoF, spec version, and the package (and its version) providing each."""
    from . import registry

    table = Table(title="kinflow grippers")
    for col in ("name", "DoF", "contacts", "spec version", "package", "package version", "description"):
        table.add_column(col)
    for spec in registry.all():
        prov = registry.provider(spec.name)
        table.add_row(spec.name, str(spec.n_dofs), str(len(spec.contacts)), spec.version, prov.distribution, prov.version,
                      spec.description)
    console.print(table)
    for f in registry.failures():
        err_console.print(f"[yellow]skipped plugin[/] {f.provider}: {f.reason}")


@grippers_app.command("show")
def grippers_show(name: str) -> None:
    """Joints, limits, couplings, actuators and contact candidates of one gripper."""
    from . import registry

    spec = registry.get(name)
    prov = registry.provider(name)
    console.print(f"[bold]{spec.name}[/] {spec.version} — {spec.description}")
    console.print(f"provider: {prov}   urdf: {spec.urdf_path}   base link: {spec.base_link}")
    t = Table(title=f"DoF vector ({spec.n_dofs})")
    for col in ("#", "joint", "type", "lower", "upper", "parent", "open", "closed"):
        t.add_column(col)
    for i, d in enumerate(spec.dofs):
        t.add_row(str(i), d.name, d.type, f"{d.lower:.4g}", f"{d.upper:.4g}", d.parent,
                  f"{spec.motion.open[d.name]:.4g}", f"{spec.motion.closed[d.name]:.4g}")
    console.print(t)
    if spec.couplings:
        t = Table(title="couplings (joint = multiplier · leader + offset)")
        for col in ("joint", "leader", "multiplier", "offset"):
            t.add_column(col)
        for c in spec.couplings:
            t.add_row(c.joint, c.leader, f"{c.multiplier:g}", f"{c.offset:g}")
        console.print(t)
    t = Table(title="actuators")
    for col in ("name", "joints", "kp", "kv", "force limit"):
        t.add_column(col)
    for a in spec.resolved_actuators():
        t.add_row(a.name, " + ".join(f"{c:g}·{j}" for j, c in a.joints.items()), f"{a.kp:g}", f"{a.kv:g}", "unlimited" if a.force_limit is None else f"{a.force_limit:g}")
    console.print(t)
    if spec.contacts:
        t = Table(title=f"contact candidates ({len(spec.contacts)})")
        for col in ("link", "point", "normal"):
            t.add_column(col)
        for c in spec.contacts:
            t.add_row(c.link, str(tuple(round(x, 4) for x in c.point)), str(tuple(round(x, 3) for x in c.normal)))
        console.print(t)
    console.print(f"closing motion: {spec.motion.close_steps} steps; collision primitives: {len(spec.primitives)}")
    if spec.contacts:
        from ._gripper_spec import DEFAULT_CONTACT_GUIDANCE

        cg = spec.contact_guidance or DEFAULT_CONTACT_GUIDANCE
        console.print(f"sampler's contact guidance: {cg.min_points} cloud points within {1000 * cg.radius:g} mm, "
                      f"{1000 * cg.step:g} mm a step ({'this spec' if spec.contact_guidance else 'the defaults'})")
    if spec.primitives:  # the guidance moves grasps whose primitives penetrate the cloud
        from ._gripper_spec import DEFAULT_COLLISION_GUIDANCE

        av = spec.collision_guidance or DEFAULT_COLLISION_GUIDANCE
        console.print(f"sampler's collision guidance: {av.iters} steps of {1000 * av.step:g} mm, {av.rot_step:g} rad "
                      f"and {av.joint_step:g} on the normalised joints per flow step "
                      f"({'this spec' if spec.collision_guidance else 'the defaults'})")


@grippers_app.command("render")
def grippers_render(
    name: str,
    config: str = typer.Option("open", help="open, closed, random or zero"),
    seed: int = typer.Option(0, help="seed for --config random"),
    out: Path = typer.Option(None, "-o", "--out", help="PNG path (default NAME-CONFIG.png)"),
) -> None:
    """A picture of a gripper with its contact candidates and DoF frames."""
    from . import registry
    from ._render import config_for, render_gripper

    spec = registry.get(name)
    q = config_for(spec, config, seed)
    out = out or Path(f"{name}-{config}.png")
    with run_log("grippers-render", {"gripper": name, "config": config, "seed": seed, "out": str(out)}) as log:
        render_gripper(spec, q, out, title=f"{spec.name} — {config} ({spec.n_dofs} DoF)")
        log.event("artifact", f"wrote {out}", path=str(out))
    console.print(f"wrote {out}  (run log: {log.path})")


# ---------------------------------------------------------------------------------- demo
@grippers_app.command("tour")
def grippers_tour(out: Path = typer.Option(Path("kinflow-grippers"), "-o", "--out", help="picture folder")) -> None:
    """List the grippers and render each one, open and closed, into a folder."""
    from rich.progress import Progress

    from . import registry
    from ._render import render_gripper

    grippers_list()
    specs = registry.all()
    with run_log("grippers-tour", {"out": str(out), "grippers": [s.name for s in specs]}) as log, Progress(console=console) as bar:
        task = bar.add_task("rendering grippers", total=len(specs))
        for spec in specs:
            for config, q in (("open", spec.q_open), ("closed", spec.q_closed)):
                path = render_gripper(spec, q, out / f"{spec.name}-{config}.png", title=f"{spec.name} — {config}")
                log.event("artifact", f"wrote {path}", path=str(path))
            bar.advance(task)
    console.print(f"[green]tour done[/]: {len(specs)} grippers rendered into {out}/  (run log: {log.path})")


# ---------------------------------------------------------------------------------- view
@app.command("view")
def view(
    path: Path = typer.Argument(..., help="grasp file (.npz), dataset folder, eval or demo report folder, scene .json or cloud .npz"),
    scene: Optional[str] = typer.Option(None, "--scene", help="scene JSON (grasp file, report) or scene id (dataset)"),
    cloud: Optional[Path] = typer.Option(None, "--cloud", help="point cloud NPZ (with 'points')"),
    grasps: Optional[Path] = typer.Option(None, "--grasps", help="the grasp file of an eval report (default: from its "
                                          "run log) or of a demo report (default: the collision-aware set)"),
    gripper: Optional[str] = typer.Option(None, "--gripper", help="which gripper's grasps of a dataset scene or a demo report"),
    max_grasps: int = typer.Option(100, "--max-grasps", help="grasps drawn (the first ones)"),
    host: str = typer.Option("127.0.0.1", help="address to listen on (0.0.0.0 for other machines)"),
    port: int = typer.Option(8080, help="port (the next free one if taken)"),
    no_block: bool = typer.Option(False, "--no-block", help="build the scene, print its summary and exit (tests)"),
) -> None:
    """Open grasps, a dataset scene, an eval or a demo report in the browser (viser): cloud, grippers, outcomes, flow."""
    from ._viewer import view as open_viewer

    v = open_viewer(path, scene=scene, cloud=cloud, grasps=grasps, gripper=gripper, max_grasps=max_grasps, host=host, port=port)
    console.print(f"[bold]{v.data.title}[/]: {len(v.nodes)} scene nodes, {v.n_grasps} of {v.n_total} grasps"
                  + (f", {v.n_steps} flow steps" if v.n_steps else ""))
    console.print(f"viewer at [link={v.url}]{v.url}[/]" + ("" if no_block else "  (Ctrl-C to stop)"))
    if no_block:
        v.stop()
    else:
        v.wait()


# ---------------------------------------------------------------------------------- plugins
_COMMAND_PLUGINS: "weakref.WeakKeyDictionary[typer.Typer, tuple[list[str], list[str]]]" = weakref.WeakKeyDictionary()


def load_command_plugins(target: typer.Typer = app) -> list[str]:
    """Let every installed ``kinflow.commands`` plugin add its sub-commands; report broken ones.

    Each app gets them once per process: a later call (a second in-process ``main()``) reports the
    same plugins and warnings without adding the sub-commands again, so the command tree, and the
    time typer takes to build it on every call, does not grow with the calls."""
    if target in _COMMAND_PLUGINS:
        loaded, skipped = _COMMAND_PLUGINS[target]
        for line in skipped:
            err_console.print(line)
        return list(loaded)
    import pluggy

    pm = pluggy.PluginManager(PROJECT)
    pm.add_hookspecs(CommandHooks)
    loaded, skipped = [], []
    for ep in sorted(md.entry_points(group=COMMAND_GROUP), key=lambda e: e.name):
        try:
            plugin = ep.load()
            pm.register(plugin, name=ep.name)
            for impl in pm.hook.kinflow_commands.get_hookimpls():
                if impl.plugin is plugin:
                    impl.function(app=target)
            loaded.append(ep.name)
        except Exception as exc:
            skipped.append(f"[yellow]warning[/]: skipped command plugin '{ep.name}' ({ep.value}): {type(exc).__name__}: {exc}")
            err_console.print(skipped[-1])
    _COMMAND_PLUGINS[target] = (loaded, skipped)
    return list(loaded)


def main(argv: Optional[list[str]] = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    from ._jax_cache import enable_compilation_cache

    enable_compilation_cache()
    load_command_plugins()
    try:
        app(args=args, prog_name="kinflow")
    except KinflowError as e:
        if debug:
            raise
        err_console.print(f"[red]error[/]: {e}")
        raise SystemExit(2) from None
    except (OSError, ValueError) as e:
        if debug:
            raise
        err_console.print(f"[red]error[/]: {type(e).__name__}: {e}")
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()

"""``kinflow eval ...``: score a grasp file in a scene and write a report (typer + rich)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from kinflow.core import KinflowError, hookimpl

eval_app = typer.Typer(help="Judge grasps in simulation (MuJoCo / MJX) and report.", no_args_is_help=True)


class EvalCLIError(KinflowError, ValueError):
    """A bad command-line value; shown as one line by the kinflow CLI."""


def load_target(path: Path):
    """A scene JSON (with ``objects``) or a single object JSON."""
    from kinflow.core import ObjectSpec, SceneSpec, SchemaError
    from kinflow.core._scene import _validate

    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SchemaError(path, None, "scene file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SchemaError(path, None, f"not valid JSON ({exc})") from None
    if isinstance(data, dict) and "objects" in data:
        from kinflow.core._scene import folder_root

        return SceneSpec.load(path, root=folder_root(path))
    return _validate(ObjectSpec, data, path)


def resolve_config(config_file: Path | None, overrides: list[str], quick: bool):
    """EvalConfig from defaults (or the quick preset), a JSON/YAML file, then ``key=value`` overrides."""
    import yaml
    from pydantic import ValidationError

    from ._config import EvalConfig

    values: dict = {}
    if config_file is not None:
        try:
            loaded = yaml.safe_load(Path(config_file).read_text())
        except FileNotFoundError:
            raise EvalCLIError(f"{config_file}: config file not found") from None
        if not isinstance(loaded, dict):
            raise EvalCLIError(f"{config_file}: expected a mapping of EvalConfig fields")
        values.update(loaded)
    for item in overrides:
        if "=" not in item:
            raise EvalCLIError(f"--set {item!r}: expected FIELD=VALUE")
        k, v = item.split("=", 1)
        values[k.strip()] = yaml.safe_load(v)
    try:
        return EvalConfig.quick(**values) if quick else EvalConfig(**values)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"])
        raise EvalCLIError(f"EvalConfig field '{field}': {err['msg']}") from None


@eval_app.command("run")
def run(
    grasps: Path = typer.Option(..., "--grasps", help="grasp set (.npz, kinflow GraspSet)"),
    scene: Path = typer.Option(..., "--scene", help="scene JSON (or a single object JSON)"),
    out: Path = typer.Option(..., "-o", "--out", help="report folder"),
    backend: str = typer.Option("cpu", help="cpu (process pool), mjx (jit + vmap, for the GPU) or warp (MuJoCo Warp: "
                                              "the CPU judge's model, batched on the GPU; kinflow-eval[warp])"),
    protocol: str = typer.Option("all", help="lift, impulse, collision or all"),
    workers: Optional[int] = typer.Option(None, help="CPU processes (default: all cores; 1 = in-process)"),
    chunk: Optional[int] = typer.Option(None, help="grasps per CPU task / per MJX batch"),
    config: Optional[Path] = typer.Option(None, "--config", help="JSON/YAML file of EvalConfig fields"),
    set_: list[str] = typer.Option([], "--set", help="EvalConfig override FIELD=VALUE (repeatable)"),
    quick: bool = typer.Option(False, help="tiny step counts (smoke tests; not the reference protocol)"),
    renders: int = typer.Option(4, help="grasps drawn per PNG (held / failed); 0 for none"),
) -> None:
    """Score a grasp file: JSON + Markdown report, results NPZ, PNG renders and an MCAP run log in OUT."""
    from kinflow.core import GraspSet, RunLog, registry
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ._protocols import BACKENDS, PROTOCOLS, evaluate
    from ._report import report_dict, write_report

    console = Console()
    if backend not in BACKENDS:
        raise EvalCLIError(f"--backend {backend!r}: expected {', '.join(BACKENDS)}")
    if protocol not in (*PROTOCOLS, "all"):
        raise EvalCLIError(f"--protocol {protocol!r}: expected lift, impulse, collision or all")
    cfg = resolve_config(config, set_, quick)
    grasp_set = GraspSet.load(grasps)
    target = load_target(scene)
    if grasp_set.gripper not in registry:
        from kinflow.core import SchemaError

        raise SchemaError(grasps, "gripper", f"grasps for '{grasp_set.gripper}', which is not installed "
                          f"(grippers: {', '.join(registry.names())})")
    spec = registry.get(grasp_set.gripper)
    base_dir = scene.resolve().parent
    names = PROTOCOLS if protocol == "all" else (protocol,)
    run_config = {"grasps": str(grasps), "scene": str(scene), "out": str(out), "backend": backend,
                  "protocols": list(names), "workers": workers, "gripper": spec.name, "eval": cfg.model_dump(mode="json")}
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with RunLog.create(out, command="eval-run", config=run_config) as log, Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            console=console) as bar:
        for step, name in enumerate(names):
            task = bar.add_task(f"{name} ({backend})", total=len(grasp_set))
            log.event("stage", f"{name} on {len(grasp_set)} grasps", protocol=name, backend=backend)
            results[name] = evaluate(target, spec, grasp_set, cfg, protocol=name, backend=backend, workers=workers,
                                     chunk_size=chunk, base_dir=base_dir,
                                     progress=lambda d, t, task=task: bar.update(task, completed=d, total=t))[name]
            r = results[name]
            log.log_metrics(step, protocol=name, success_rate=float(r.success.mean()) if len(r) else None,
                            **{f"n_{k}": v for k, v in r.counts().items()})
        files = write_report(out, results, spec, grasp_set, target, base_dir=base_dir, n_renders=renders)
        for p in files.values():
            log.event("artifact", f"wrote {p}", path=str(p))
    rep = report_dict(results, spec, grasp_set)
    for name, e in rep["protocols"].items():
        s = "–" if e["success_rate"] is None else f"{100 * e['success_rate']:.1f} %"
        console.print(f"[bold]{name}[/]: {e['success']}/{e['n']} ok ({s}); " +
                      ", ".join(f"{k} {v}" for k, v in sorted(e["reasons"].items(), key=lambda kv: -kv[1])))
    console.print(f"report: {out / 'report.md'}  (run log: {log.path})")


@hookimpl
def kinflow_commands(app):
    app.add_typer(eval_app, name="eval")

"""``kinflow demo`` (the shipped model on fresh scenes, then the whole pipeline, small) and
``kinflow benchmark`` (the paper's evaluation protocol for a checkpoint)."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Optional

import typer

from kinflow.core import hookimpl


@hookimpl
def kinflow_commands(app: typer.Typer) -> None:
    app.command("demo")(demo)
    app.command("benchmark")(benchmark)


class Device(enum.StrEnum):
    cpu = "cpu"
    gpu = "gpu"


class Model(enum.StrEnum):
    tiny = "tiny"
    small = "small"
    reference = "reference"


def _demo_grippers(arg: str, option: str = "--grippers") -> tuple[str, ...]:
    """--grippers (or ``option``): known names with joints, each once, in the given order."""
    from kinflow.core import KinflowError, registry

    names = tuple(dict.fromkeys(s.strip() for s in arg.split(",") if s.strip()))
    if not names:
        raise typer.BadParameter("expected comma-separated gripper names, e.g. franka,dexee", param_hint=f"'{option}'")
    for n in names:
        try:
            spec = registry.get(n)
        except KinflowError as exc:
            raise typer.BadParameter(str(exc), param_hint=f"'{option}'") from None
        if not spec.n_dofs:
            raise typer.BadParameter(f"gripper '{n}' has no joints; the demo trains grippers that grasp",
                                     param_hint=f"'{option}'")
    return names


def _need_gpu() -> None:
    """Fail at once when JAX has no GPU backend (the GPU run would silently fall back to the CPU)."""
    import jax

    try:
        n = len(jax.devices("gpu"))
    except RuntimeError:
        n = 0
    if not n:
        raise typer.BadParameter(f"JAX has no GPU backend here (it runs on {jax.default_backend()}); install JAX with "
                                 "CUDA (pip install 'jax[cuda12]') or use --device cpu", param_hint="'--device'")


def demo(
    out: Path = typer.Option(Path("kinflow-demo"), "-o", "--out", help="working and report folder"),
    scenes: Optional[int] = typer.Option(None, "--scenes", min=1, help="training scenes made first, before any extra "
                                         "ones for a gripper short of held grasps (default 4; 16 with --device gpu)"),
    grippers: str = typer.Option("franka,dexee", "--grippers", help="comma-separated gripper names"),
    minutes: float = typer.Option(3.0, "--minutes", min=0.01, help="training time budget"),
    device: Device = typer.Option(Device.cpu, "--device", case_sensitive=False,
                                  help="cpu: the small run (small network, quick judge protocol for the short pipeline, MuJoCo processes); "
                                  "gpu: GPU-sized (reference network, 512 candidates, 128 grasps per scene, 256 "
                                  "samples, the MuJoCo Warp judge (MJX without kinflow-eval[warp]) with the reference protocol); needs "
                                  "JAX with a GPU backend"),
    seed: int = typer.Option(0, "--seed"),
    candidates: Optional[int] = typer.Option(None, min=1, help="sampled grasps per object and gripper (default 48; 512 with --device gpu)"),
    points: Optional[int] = typer.Option(None, min=64, help="points per scene cloud (default 2048; 8192 with --device gpu)"),
    samples: Optional[int] = typer.Option(None, min=1, help="grasps sampled per gripper on the held-out scene "
                                          "(default 32; 256 with --device gpu)"),
    min_held: Optional[int] = typer.Option(None, "--min-held", min=1, help="held grasps each gripper needs before "
                                           "training; extra scenes are made until it has them (default 12; 64 with --device gpu)"),
    fresh_scenes: Optional[int] = typer.Option(None, "--fresh-scenes", min=0, help="fresh procedural scenes the "
                                               "installed models are judged on first, per gripper (default 5; 10 with --device gpu; 0 skips)"),
    fresh_target: Optional[int] = typer.Option(None, "--fresh-target", min=1, help="collision-free grasps lift-tested "
                                               "per fresh scene (default 25; 100, the paper's, with --device gpu)"),
    shipped_grippers: str = typer.Option("", "--shipped-grippers", help="comma-separated grippers the installed "
                                         "models are judged for on the fresh scenes (default: every gripper with joints)"),
    from_scratch: bool = typer.Option(False, "--from-scratch", help="train from random weights (default: fine-tune "
                                      "the installed model of the same network when there is one)"),
    model: Optional[Model] = typer.Option(None, "--model", case_sensitive=False, help="the short pipeline's network: "
                                          "tiny (sees little; compiles fastest), small or reference (default small; "
                                          "reference with --device gpu)"),
) -> None:
    """The installed models on fresh scenes (paper protocol), then the whole pipeline, small: scenes →
    grasp data → training → sampling → evaluation → report."""
    from pydantic import ValidationError

    from kinflow.core.cli import console

    from ._demo import DemoConfig, run_demo
    from ._demo_report import result_line, shipped_line

    names = _demo_grippers(grippers)
    shipped = _demo_grippers(shipped_grippers, "--shipped-grippers") if shipped_grippers.strip() else None
    if device == Device.gpu:
        _need_gpu()
    try:
        cfg = DemoConfig.for_device(device.value, scenes=scenes, grippers=names, minutes=minutes, seed=seed,
                                    candidates=candidates, points=points, samples=samples, min_held=min_held,
                                    fresh_scenes=fresh_scenes, fresh_target=fresh_target, from_scratch=from_scratch,
                                    shipped_grippers=shipped, model=model.value if model else None)
    except ValidationError as exc:
        e = exc.errors()[0]
        field = str(e["loc"][0]) if e["loc"] else "points"
        raise typer.BadParameter(e["msg"].removeprefix("Value error, "),
                                 param_hint=f"'--{field.replace('_', '-')}'") from None
    rep = run_demo(out, cfg, console)
    console.rule("kinflow demo: done")
    if rep["shipped"]["models"]:
        console.print(f"installed models on fresh scenes ({len(rep['shipped']['scenes'])} drawn; paper protocol):", markup=False)
        for g, row in rep["shipped"]["rows"].items():
            console.print(shipped_line(g, row), markup=False, highlight=False)
        console.print("the short pipeline, on its held-out scene:", markup=False)
    for g, r in rep["results"].items():
        for mode, e in r.items():
            console.print(result_line(g, mode, e), markup=False, highlight=False)
    report = out / "report"
    console.print(f"report: {report / 'README.md'}  ({rep['timings']['total_s'] / 60:.1f} min; "
                  f"run logs in {report / 'logs'}; view it: kinflow view {report})", markup=False, highlight=False)


def benchmark(
    checkpoint: Path = typer.Option(..., "--checkpoint", help="a model checkpoint (.npz), or an installed model's "
                                    "name (kinflow models list)"),
    data: Path = typer.Option(..., "--data", help="a dataset folder whose scenes are evaluated"),
    out: Path = typer.Option(Path("benchmark"), "-o", "--out", help="folder for benchmark.json / benchmark.md"),
    gripper: str = typer.Option("", "--gripper", help="grippers to evaluate (default: every one the model knows)"),
    split: str = typer.Option("test", "--split", help="dataset split: test (held-out scenes), train, or all"),
    scenes: int = typer.Option(0, "--scenes", help="at most this many scenes (0: all of the split)"),
    target: int = typer.Option(100, "--target", help="collision-free grasps lift-tested per scene (paper: 100)"),
    batch: int = typer.Option(100, "--batch", help="grasps sampled per round"),
    rounds: int = typer.Option(5, "--rounds", help="sampling rounds per scene at most"),
    seed: int = typer.Option(0, "--seed"),
    steps: int = typer.Option(20, "--steps", help="the sampler's integration steps"),
    method: str = typer.Option("euler", "--method", help="euler or heun"),
    guidance: float = typer.Option(2.0, "--guidance", help="classifier-free guidance weight on pose (1 = off)"),
    min_occupancy: int = typer.Option(0, "--min-occupancy", min=0, help="lift-test only collision-free grasps whose "
                                      "closing region holds at least this many cloud points (0: off, the paper's protocol)"),
    collision_guidance: bool = typer.Option(True, "--collision-guidance/--no-collision-guidance",
                                            help="the sampler's collision-aware guidance (off: the collision check "
                                            "alone filters, as the reference)"),
    contact_guidance: bool = typer.Option(True, "--contact-guidance/--no-contact-guidance",
                                          help="the sampler's contact guidance: grasps whose closing region holds "
                                          "too few cloud points are moved towards the nearest object points "
                                          "(off: as the reference, which has none)"),
    contact_min: Optional[int] = typer.Option(None, "--contact-min", min=1, help="the contact guidance moves a grasp "
                                              "whose closing region holds fewer cloud points than this (default: the gripper spec's, else 3)"),
    contact_radius: Optional[float] = typer.Option(None, "--contact-radius", help="m: the closing region's radius "
                                                   "for the contact guidance (default: the gripper spec's, else 0.01)"),
    contact_lr: Optional[float] = typer.Option(None, "--contact-lr", help="m the contact guidance moves such a grasp "
                                               "per step (default: the gripper spec's, else 0.005)"),
    collision_lr: Optional[float] = typer.Option(None, "--collision-lr", help="m the collision guidance moves a "
                                                 "penetrating grasp per gradient step (default: the gripper spec's, else 0.0005)"),
    collision_rot_lr: Optional[float] = typer.Option(None, "--collision-rot-lr", help="rad the collision guidance "
                                                     "turns it per step (default: the gripper spec's, else 0.005)"),
    collision_joint_lr: Optional[float] = typer.Option(None, "--collision-joint-lr", help="the collision guidance's "
                                                       "step on the normalised joints (default: the gripper spec's, else 0.02)"),
    collision_iters: Optional[int] = typer.Option(None, "--collision-iters", min=1, help="the collision guidance's "
                                                  "gradient steps per flow step (default: the gripper spec's, else 3)"),
    quick: bool = typer.Option(False, "--quick", help="short simulations (smoke runs; never in a results table)"),
    all_scenes: bool = typer.Option(False, "--all-scenes", help="also scenes whose data holds no grasp for the "
                                    "gripper (left out by default, as the paper's test set holds graspable objects only)"),
) -> None:
    """The paper's protocol for a checkpoint: sample until --target grasps per scene are collision-free,
    lift-test them; success with a 95 % CI, NJD, raw and collision rates per gripper."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from kinflow.core.cli import console, run_log
    from kinflow.core.train._models import checkpoint_path

    from ._benchmark import run_benchmark

    checkpoint = checkpoint_path(checkpoint)
    names = [s.strip() for s in gripper.split(",") if s.strip()] or None
    if target < 1 or batch < 1 or rounds < 1 or steps < 1:
        raise typer.BadParameter("--target, --batch, --rounds and --steps must be at least 1")
    if method not in ("euler", "heun"):
        raise typer.BadParameter(f"--method must be euler or heun, not '{method}'")
    sp = None if split == "all" else split
    settings = {"checkpoint": str(checkpoint), "data": str(data), "split": split, "target": target, "batch": batch,
                "rounds": rounds, "seed": seed, "quick": quick, "grippers": names, "all_scenes": all_scenes,
                "steps": steps, "method": method, "guidance": guidance, "min_occupancy": min_occupancy,
                "collision_guidance": collision_guidance, "contact_guidance": contact_guidance,
                "contact_min": contact_min, "contact_radius": contact_radius, "contact_lr": contact_lr,
                "collision_lr": collision_lr, "collision_rot_lr": collision_rot_lr,
                "collision_joint_lr": collision_joint_lr, "collision_iters": collision_iters}
    for name, v in (("--contact-radius", contact_radius), ("--contact-lr", contact_lr), ("--collision-lr", collision_lr),
                    ("--collision-rot-lr", collision_rot_lr), ("--collision-joint-lr", collision_joint_lr)):
        if v is not None and not v > 0:
            raise typer.BadParameter(f"must be above 0 (got {v})", param_hint=name)
    with run_log("benchmark", settings) as log, Progress(TextColumn("{task.description}"), BarColumn(),
                                                          MofNCompleteColumn(), TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task("benchmark (sample, collision check, lift test)", total=None)

        def progress(g, sid, row, total):
            bar.update(task, total=total)
            bar.advance(task)
            log.event("scene", f"{g} {sid}: {row['held']} of {row['lift_tested']} held", **row)

        report = run_benchmark(checkpoint, data, out, grippers=names, split=sp, scenes=scenes or None, target=target,
                               batch=batch, max_rounds=rounds, seed=seed, quick=quick, progress=progress,
                               all_scenes=all_scenes, steps=steps, method=method, guidance=guidance,
                               min_occupancy=min_occupancy, collision_guidance=collision_guidance,
                               contact_guidance=contact_guidance, contact_min=contact_min,
                               contact_radius=contact_radius, contact_lr=contact_lr, collision_lr=collision_lr,
                               collision_rot_lr=collision_rot_lr, collision_joint_lr=collision_joint_lr,
                               collision_iters=collision_iters)
        log.event("benchmark", "done", **{k: v for k, v in report.items() if k != "scenes"})
    from ._benchmark import markdown

    console.print(markdown(report))
    console.print(f"[green]benchmark[/]: {out}/benchmark.md  (run log: {log.path})")

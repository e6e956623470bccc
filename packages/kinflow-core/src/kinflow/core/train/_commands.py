"""``kinflow train`` and ``kinflow sample``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .._hookspecs import hookimpl


models_app = typer.Typer(help="Trained models: the installed ones, and exporting a checkpoint for shipping.",
                         no_args_is_help=True)


@hookimpl
def kinflow_commands(app: typer.Typer) -> None:
    app.command("train")(train_cmd)
    app.command("sample")(sample_cmd)
    app.add_typer(models_app, name="models")


@models_app.command("list")
def models_list() -> None:
    """The models installed packages provide (``kinflow sample`` uses the first that knows the gripper)."""
    from rich.table import Table

    from ..cli import console
    from ._models import installed_models

    table = Table(title="kinflow models")
    for col in ("name", "grippers", "package", "version", "steps", "results"):
        table.add_column(col, overflow="fold")
    for m in installed_models():
        res = m.meta.get("results", {}).get("grippers", {})
        shown = ", ".join(f"{g} {100 * r['success_rate']:.1f} %" for g, r in res.items() if "success_rate" in r)
        table.add_row(m.name, ", ".join(m.grippers), m.distribution, m.version, str(m.meta.get("step", "")), shown)
    console.print(table)


@models_app.command("export")
def models_export(
    checkpoint: Path = typer.Option(..., "--checkpoint", help="a checkpoint written by kinflow train"),
    out: Path = typer.Option(..., "-o", "--out", help="the weights-only file to write (.npz)"),
    results: Optional[Path] = typer.Option(None, "--results", help="a benchmark.json to store inside"),
    fp32: bool = typer.Option(False, "--fp32", help="keep float32 weights (default float16)"),
) -> None:
    """A weights-only, float16 copy of a checkpoint (config, gripper list, provenance and results inside)."""
    import json

    from ..cli import console
    from ._checkpoint import export_weights

    extra = {}
    if results is not None:
        rep = json.loads(Path(results).read_text())
        extra["results"] = {k: rep[k] for k in ("grippers", "protocol", "data", "split", "machine", "seconds", "train_step",
                                                "target_collision_free") if k in rep}
    path = export_weights(checkpoint, out, half=not fp32, extra=extra)
    console.print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")


def train_cmd(
    config: Path = typer.Option(..., "--config", help="training config (TOML or YAML; see docs/training.md)"),
    resume: bool = typer.Option(False, "--resume", help="continue from the latest checkpoint in the config's out folder"),
    steps: Optional[int] = typer.Option(None, "--steps", help="override the config's number of steps"),
    dataset: Optional[str] = typer.Option(None, "--dataset", help="override the config's dataset folder"),
    out: Optional[str] = typer.Option(None, "--out", help="override the config's output folder"),
    init: Optional[Path] = typer.Option(None, "--init", help="start from this checkpoint's weights, or an installed "
                                        "model's (its name, e.g. jaws-small; fine-tuning: same network, fresh "
                                        "optimiser; a gripper it lacks starts fresh)"),
    max_minutes: Optional[float] = typer.Option(None, "--max-minutes", min=0.0, help="stop after this long, with a "
                                                "checkpoint (continue with --resume)"),
) -> None:
    """Train the grasp flow on a kinflow dataset (checkpoints, MCAP log, progress bar)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from ..cli import console, run_log
    from ._config import TrainConfig
    from ._trainer import train

    from ._models import checkpoint_path

    cfg = TrainConfig.from_file(config, steps=steps, dataset=dataset, out=out)
    init = None if init is None else checkpoint_path(init)
    cols = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("loss {task.fields[loss]}"),
            TimeRemainingColumn())
    with run_log("train", cfg.model_dump(mode="json")) as log, Progress(*cols, console=console) as bar:
        task = bar.add_task("training", total=cfg.steps, loss="-")
        result = train(cfg, resume=resume, log=log, init=init,
                       max_seconds=None if max_minutes is None else 60 * max_minutes,
                       progress=lambda s, m: bar.update(task, completed=s, loss=f"{m['loss']:.4g}"))
    console.print(f"[green]trained[/] to step {result['step']}: loss {result['metrics'].get('loss', float('nan')):.4g}; "
                  f"checkpoint {result['checkpoint']}  (run log: {log.path})")


def load_points(path: Path, n_points: int, voxel: float = 0.001):
    """Scene points from a scene JSON (+ its cloud), a cloud NPZ, a PLY or an NPY; voxelised + FPS to ``n_points``."""
    import numpy as np

    from .._dataset import DatasetError, load_cloud

    path = Path(path)
    if path.suffix == ".json":
        cloud = path.with_suffix(".cloud.npz")
        if not cloud.is_file():
            raise DatasetError(f"{path}: no point cloud beside it ({cloud.name}); pass the cloud or a .ply/.npy")
        pts = load_cloud(cloud).points
    elif path.suffix == ".npz":
        pts = load_cloud(path).points
    elif path.suffix == ".npy":
        try:
            pts = np.load(path, allow_pickle=False)
        except Exception as exc:
            from .._scene import numpy_load_error

            raise DatasetError(f"{path}: not a readable .npy ({numpy_load_error(path, exc)})") from None
        if not isinstance(pts, np.ndarray) or pts.dtype.kind not in "fiu":
            raise DatasetError(f"{path}: expected an (N, 3) array of numbers, got {getattr(pts, 'dtype', type(pts))}")
    elif path.suffix == ".ply":
        import trimesh

        try:
            pts = np.asarray(trimesh.load(path).vertices)
        except Exception as exc:
            raise DatasetError(f"{path}: not a readable PLY ({exc})") from None
    else:
        raise DatasetError(f"{path}: expected a scene .json, a cloud .npz, a .ply or a .npy")
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise DatasetError(f"{path}: expected (N, 3) points, got shape {pts.shape}")
    pts = pts[:, :3]
    bad = ~np.all(np.isfinite(pts), axis=1)
    if bad.any():  # as a cloud NPZ: refused, not silently thinned
        raise DatasetError(f"{path}: {int(bad.sum())} of {len(pts)} points hold NaN or infinite values")
    if len(pts) == 0:
        raise DatasetError(f"{path}: the point cloud is empty")
    keys = np.floor(pts / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    pts = pts[np.sort(first)]
    if len(pts) < n_points:
        pts = pts[np.resize(np.arange(len(pts)), n_points)]  # documented padding: points repeat
    else:
        import jax.numpy as jnp

        from ..model import farthest_point_sampling

        pts = pts[np.asarray(farthest_point_sampling(jnp.asarray(pts, jnp.float32), n_points))]
    return pts.astype(np.float32)


def _cloud_labels(scene: Path, pts):
    """(object_index, object_ids) for sampled points, when the scene's cloud labels them."""
    import numpy as np

    cloud = scene.with_suffix(".cloud.npz") if scene.suffix == ".json" else scene
    if cloud.suffix != ".npz" or not cloud.is_file():
        return None
    with np.load(cloud, allow_pickle=False) as z:
        if "object_ids" not in z.files:
            return None
        P, idx, ids = z["points"], z["object_index"], [str(s) for s in z["object_ids"]]
    nearest = np.concatenate([np.argmin(((c[:, None, :] - P[None]) ** 2).sum(-1), axis=1)
                              for c in np.array_split(np.asarray(pts), max(1, len(pts) // 512))])
    return idx[nearest], ids


def sample_cmd(
    checkpoint: Optional[Path] = typer.Option(
        None, "--checkpoint", help="a checkpoint written by kinflow train, or an installed model's name (default: "
        "the installed model that knows the gripper, see kinflow models list)"),
    scene: Path = typer.Option(..., "--scene", help="scene JSON (with its .cloud.npz), cloud .npz, .ply or .npy"),
    gripper: str = typer.Option(..., "--gripper"),
    n: int = typer.Option(100, "-n", help="grasps to sample"),
    out: Path = typer.Option(Path("grasps.npz"), "-o", "--out"),
    steps: int = typer.Option(20, help="integration steps"),
    method: str = typer.Option("euler", help="euler or heun"),
    guidance: float = typer.Option(2.0, help="classifier-free guidance weight on pose (1 = off)"),
    collision_guidance: bool = typer.Option(True, "--collision-guidance/--no-collision-guidance"),
    contact_guidance: bool = typer.Option(True, "--contact-guidance/--no-contact-guidance",
                                          help="move grasps whose closing region holds too few cloud points "
                                          "towards the nearest object points (the table's points do not count)"),
    table_z: Optional[float] = typer.Option(
        None, "--table-z", help="z of the support plane in the cloud's frame (read from a scene JSON when omitted); "
        "collision guidance keeps grasps above it"),
    seed: int = typer.Option(0),
    path: bool = typer.Option(False, "--path", help="store each grasp's flow trajectory (for kinflow view)"),
    min_occupancy: int = typer.Option(0, "--min-occupancy", min=0, help="keep only grasps whose closing region "
                                      "holds at least this many cloud points (each grasp's count is stored as "
                                      "extra.closing_occupancy; 0 keeps every grasp)"),
) -> None:
    """Sample grasps for one gripper on a scene or a raw point cloud; write a GraspSet NPZ."""
    import jax
    import numpy as np

    from .._registry import registry
    from ..cli import console, run_log
    from ..flow import time_grid
    from ._models import checkpoint_path, default_model
    from ._sample import assign_objects, closing_occupancy, make_sampler, to_grasp_set
    from ._trainer import load_model

    registry.get(gripper)
    if checkpoint is not None:
        checkpoint = checkpoint_path(checkpoint)
    else:
        model = default_model(gripper)
        checkpoint = model.path
        console.print(f"model: {model.name} from {model.distribution} {model.version}")
    net, cfg, meta = load_model(checkpoint)
    if gripper not in net.grippers:
        from .._errors import RegistryError

        raise RegistryError(f"{checkpoint}: the model was trained for {list(net.grippers)}, not '{gripper}'")
    if method not in ("euler", "heun"):
        raise ValueError(f"--method must be euler or heun, not '{method}'")
    pts = load_points(scene, cfg.model.n_points)
    labels = _cloud_labels(scene, pts)
    if table_z is None and scene.suffix == ".json":
        from .._scene import SceneSpec

        table_z = SceneSpec.load(scene).table.height
    settings = {"checkpoint": str(checkpoint), "scene": str(scene), "gripper": gripper, "n": n, "steps": steps,
                "method": method, "guidance": guidance, "collision_guidance": collision_guidance, "table_z": table_z,
                "seed": seed, "min_occupancy": min_occupancy, "contact_guidance": contact_guidance}
    with run_log("sample", settings) as log:
        sampler = make_sampler(net, gripper, n=n, flow=cfg.flow, steps=steps, method=method, guidance=guidance,
                               dummy=cfg.dummy, collision_guidance=collision_guidance, table_height=table_z,
                               contact_guidance=contact_guidance, return_path=path)
        res = sampler(jax.numpy.asarray(pts), jax.random.PRNGKey(seed))
        state, traj = res if path else (res, None)
        gs = to_grasp_set(gripper, state, traj, scene_id=scene.stem, times=time_grid(steps, cfg.flow.t_max))
        if labels is not None:
            gs = assign_objects(gs, pts, *labels)
        occ = closing_occupancy(gs, pts, table_height=table_z)
        gs.extra["closing_occupancy"] = occ
        if min_occupancy:
            gs = gs.subset(np.flatnonzero(occ >= min_occupancy))
        gs.save(out)
        log.point_cloud("/scene/cloud", pts)
        log.event("artifact", f"wrote {out}", path=str(out), n=len(gs))
    kept = f" ({n - len(gs)} of {n} dropped: fewer than {min_occupancy} cloud points in their closing region)" \
        if min_occupancy else ""
    console.print(f"wrote {len(gs)} {gripper} grasps to {out}{kept}  (run log: {log.path})")

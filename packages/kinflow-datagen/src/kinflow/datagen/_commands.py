"""``kinflow scenes``: generate cluttered tabletop scenes (resumable) and render them."""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path
from typing import Annotated, Optional

import typer
from kinflow.core import KinflowError, SceneSpec, atomic_write_bytes, hookimpl
from kinflow.core._scene import folder_root

from ._scenes import scene_seed

scenes_app = typer.Typer(help="Generate and look at cluttered tabletop scenes.", no_args_is_help=True)


@hookimpl
def kinflow_commands(app: typer.Typer) -> None:
    app.add_typer(scenes_app, name="scenes")


def _library(objects: str, seed: int, hulls: str, progress):
    from ._errors import DatagenError
    from ._objects import detect_source, load_objects

    if objects == "procedural":
        return load_objects("procedural", seed=seed)
    kind, kw = detect_source(objects), {}
    if hulls not in ("auto", "coacd", "source"):
        raise DatagenError(f"--hulls must be auto, coacd or source, not '{hulls}'")
    if hulls != "auto" and kind == "ycb":
        kw["hulls"] = "vhacd" if hulls == "source" else "coacd"
    elif hulls != "auto" and kind == "gso":
        kw["hulls"] = hulls
    elif hulls == "source":
        raise DatagenError(f"{objects}: a plain mesh folder ships no hulls; use --hulls coacd")
    return load_objects(objects, progress=progress, **kw)


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


# settings that may change between runs into one folder: how many scenes, and padding (it only
# changes clouds that would otherwise have failed)
_RESUMABLE = ("n", "start", "cloud.pad")


def settings_differ(path: Path, old: dict, new: dict, *, may_change=()) -> None:
    """Raise naming every setting (dotted path, old -> new) where ``new`` differs from the ``old``
    recorded in ``path``, but those in ``may_change``."""
    from ._errors import DatagenError

    was, now = _flat(old), _flat(new)
    diff = [k for k in sorted(set(was) | set(now)) if k not in may_change and was.get(k) != now.get(k)]
    if diff:
        shown = ", ".join(f"{k} {was.get(k)!r} -> {now.get(k)!r}" for k in diff[:4])
        more = f" (+{len(diff) - 4} more)" if len(diff) > 4 else ""
        raise DatagenError(f"{path}: this folder was generated with other settings ({shown}{more}); "
                           "use another folder, or give the options it was made with")


def _check_manifest(out: Path, settings: dict) -> None:
    """Refuse to resume into a folder made with other settings; record the settings."""
    path = out / "generate.json"
    if path.is_file():
        settings_differ(path, json.loads(path.read_text()), settings, may_change=_RESUMABLE)
    atomic_write_bytes(path, json.dumps(settings, indent=1).encode())


def _report(caught, log) -> None:
    """Show datagen warnings (a skipped mesh, a scene short of objects) above the bar and log them."""
    from kinflow.core.cli import console
    from rich.markup import escape

    from ._errors import DatagenWarning

    for w in caught:
        if issubclass(w.category, DatagenWarning):
            console.print(f"[yellow]warning[/]: {escape(str(w.message))}", highlight=False)
            log.event("warning", str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _reads_back(scene_path: Path, cloud_path: Path | None, log) -> bool:
    """A finished scene of an earlier run is kept only if its files read back; damaged ones are redone."""
    from kinflow.core.cli import console

    from ._pointcloud import PointCloud

    try:
        SceneSpec.load(scene_path)
        if cloud_path is not None:
            PointCloud.load(cloud_path)
        return True
    except (OSError, ValueError, KinflowError) as exc:
        log.event("warning", f"{scene_path.name}: damaged, generated again ({exc})")
        console.print(f"[yellow]warning[/]: {scene_path.name} is damaged and is generated again ({exc})")
        scene_path.unlink(missing_ok=True)
        if cloud_path is not None:
            cloud_path.unlink(missing_ok=True)
        return False


def make_scene(library, seed: int, i: int, scene_cfg, cloud_cfg, out: Path):
    """Scene ``i`` of run ``seed`` (settled, saved) and its point cloud when ``cloud_cfg`` is given; a
    module-level function so that ``--jobs`` can run it in other processes. Returns (i, metrics, the
    removed objects, the warnings raised as (message, category, file, line))."""
    from ._capture import scene_point_cloud
    from ._errors import DatagenWarning
    from ._scenes import generate_scene

    name = f"scene_{i:06d}"
    scene_path, cloud_path = out / f"{name}.json", out / f"{name}.cloud.npz"
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DatagenWarning)
        if scene_path.is_file():
            scene = SceneSpec.load(scene_path)
        else:
            scene = generate_scene(library, scene_seed(seed, i), scene_cfg, scene_id=name, base_dir=out)
            scene.save(scene_path)
    t1 = time.perf_counter()
    metrics = {"objects": len(scene.objects), "removed": len(scene.removed), "scene_s": t1 - t0}
    if cloud_cfg is not None:
        scene_point_cloud(scene, cloud_cfg, base_dir=out).save(cloud_path)
        metrics["cloud_s"] = time.perf_counter() - t1
    return i, metrics, [r.model_dump() for r in scene.removed], [(w.message, w.category, w.filename, w.lineno)
                                                                   for w in caught]


@scenes_app.command("generate")
def generate(
    n: int = typer.Option(100, "--n", help="number of scenes"),
    objects: str = typer.Option("procedural", "--objects", help="'procedural' or a folder (YCB, GSO or meshes)"),
    seed: int = typer.Option(0, "--seed", help="run seed; scene i gets a seed derived from (seed, i)"),
    out: Path = typer.Option(..., "-o", "--out", help="output folder"),
    start: int = typer.Option(0, "--start", help="index of the first scene"),
    min_objects: int = typer.Option(1, help="fewest objects a scene keeps: at least this many are dropped, and a scene "
                                           "with fewer left after removals is redrawn (SceneConfig.min_objects)"),
    max_objects: int = typer.Option(7, help="most objects dropped per scene"),
    cloud: bool = typer.Option(True, "--cloud/--no-cloud", help="also write each scene's point cloud"),
    views: str = typer.Option("ring", help="ring (4 around the table), fibonacci (10 on a sphere) or single"),
    n_views: Optional[int] = typer.Option(None, help="number of views (default 4 / 10 / 1)"),
    resolution: int = typer.Option(480, help="depth image width = height (pixels)"),
    points: int = typer.Option(15_000, help="points per cloud (farthest-point sampling)"),
    noise: float = typer.Option(0.0, help="depth noise std at 1 m (m)"),
    hulls: str = typer.Option("auto", help="auto, coacd or source (the hulls shipped with YCB / GSO)"),
    pad: Annotated[bool, typer.Option("--pad/--no-pad", help="a cloud with fewer points than --points repeats its "
                                      "points (marked invalid) instead of failing")] = False,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="scenes made at once, each in a process of its own "
                                      "(the same files as one by one)")] = 1,
) -> None:
    """Generate N settled scenes (SceneSpec JSON + point cloud NPZ); re-running skips finished ones."""
    from kinflow.core.cli import console, run_log
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from ._capture import CloudConfig
    from ._errors import DatagenError, DatagenWarning
    from ._export import bundle_objects
    from ._scenes import SceneConfig

    if not 1 <= min_objects <= max_objects:
        raise DatagenError(f"--min-objects {min_objects} and --max-objects {max_objects}: need "
                           "1 <= --min-objects <= --max-objects")
    scene_cfg = SceneConfig(n_objects=(min_objects, max_objects), min_objects=min_objects)
    cloud_cfg = CloudConfig(views=views, n_views=n_views, width=resolution, height=resolution, n_points=points,
                            depth_noise=noise, pad=pad)
    settings = {"objects": objects, "seed": seed, "hulls": hulls, "scene": scene_cfg.model_dump(mode="json"),
                "cloud": cloud_cfg.model_dump(mode="json") if cloud else None, "n": n, "start": start}
    out.mkdir(parents=True, exist_ok=True)
    _check_manifest(out, settings)
    for stale in [*out.glob(".scene_*.partial"), *out.glob("objects/*/.*.partial")]:
        stale.unlink(missing_ok=True)  # temp files of a killed run (its atomic writes never finished)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with run_log("scenes-generate", {**settings, "out": str(out)}) as log, Progress(*columns, console=console) as bar:
        task = bar.add_task("loading objects", total=None)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DatagenWarning)
            library = _library(objects, seed, hulls, lambda name: bar.update(task, description=f"objects: {name}"))
        _report(caught, log)
        library = bundle_objects(library, out)
        log.event("objects", f"{len(library)} objects from {objects}", ids=[o.id for o in library])
        bar.update(task, description="scenes", total=n, completed=0)
        written = skipped = 0
        todo = []
        for i in range(start, start + n):
            name = f"scene_{i:06d}"
            scene_path, cloud_path = out / f"{name}.json", out / f"{name}.cloud.npz"
            if scene_path.is_file() and (not cloud or cloud_path.is_file()) and _reads_back(scene_path, cloud_path if cloud else None, log):
                skipped += 1
                bar.advance(task)
            else:
                todo.append((library, seed, i, scene_cfg, cloud_cfg if cloud else None, out))
        if jobs > 1 and len(todo) > 1:
            from ._grasp_data import process_map

            results = (r for _, r in process_map(jobs)(make_scene, todo))  # as each finishes
        else:
            results = (make_scene(*job) for job in todo)
        for i, metrics, removed, caught in results:
            name = f"scene_{i:06d}"
            scene_path = out / f"{name}.json"
            _report([warnings.WarningMessage(m, c, f, ln) for m, c, f, ln in caught], log)
            if cloud and written == 0:
                from ._pointcloud import PointCloud

                log.point_cloud(f"/scenes/{name}/cloud", PointCloud.load(out / f"{name}.cloud.npz").points)
            log.log_metrics(i, **metrics)
            log.event("scene", f"wrote {scene_path}", path=str(scene_path), removed=removed)
            written += 1
            bar.advance(task)
    console.print(f"[green]scenes[/]: {written} written, {skipped} already there, in {out}/  (run log: {log.path})")


@scenes_app.command("render")
def render(
    scene: Path = typer.Argument(..., help="a scene JSON written by 'kinflow scenes generate'"),
    out: Path = typer.Option(None, "-o", "--out", help="PNG path (default: beside the scene)"),
    cloud: Optional[Path] = typer.Option(None, help="point cloud NPZ (default: <scene>.cloud.npz, else ray-cast)"),
    resolution: int = typer.Option(240, help="depth image size when the cloud is ray-cast here"),
) -> None:
    """A picture of a scene and of its point cloud (matplotlib, no GPU)."""
    from kinflow.core.cli import console, run_log

    from ._capture import CloudConfig, scene_point_cloud
    from ._pointcloud import PointCloud
    from ._render import render_scene

    spec = SceneSpec.load(scene, root=folder_root(scene))
    out = out or scene.with_suffix(".png")
    cloud = cloud or scene.with_name(f"{scene.stem}.cloud.npz")
    with run_log("scenes-render", {"scene": str(scene), "out": str(out), "cloud": str(cloud)}) as log:
        if cloud.is_file():
            pc = PointCloud.load(cloud)
        else:
            pc = scene_point_cloud(spec, CloudConfig(width=resolution, height=resolution, n_points=None),
                                   base_dir=scene.parent)
        render_scene(spec, pc, out, base_dir=scene.parent)
        log.event("artifact", f"wrote {out}", path=str(out))
    console.print(f"wrote {out}  (run log: {log.path})")

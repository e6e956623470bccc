"""The demo's data stage: scenes → validated grasps per gripper, topped up until each gripper has enough.

The first ``scenes`` scenes are made as ``kinflow datagen`` makes them (1–7 procedural objects).
A gripper with fewer than ``min_held`` held grasps over them gets extra scenes, ``topup_batch`` at a
time and at most ``max_extra_scenes`` in all, of 1–3 objects drawn from those it has impulse-stable
grasps on (from the objects it has not tried yet while it has none); only that gripper's units run
on them, so the expensive per-object sampling is not repeated. Every unit writes one file, so a
re-run resumes.
"""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

from kinflow.core import SceneSpec, registry, write_manifest
from kinflow.core._dataset import Layout

from kinflow.datagen import DatagenError, DatagenWarning


def _scene(lay: Layout, sid: str, seed: int, library, scene_cfg, cloud_cfg, log) -> SceneSpec:
    """Make (or reload) one scene and its point cloud."""
    from kinflow.datagen import generate_scene, scene_point_cloud

    path, cloud = lay.scene(sid), lay.cloud(sid)
    if path.is_file():
        scene = SceneSpec.load(path)
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DatagenWarning)
            scene = generate_scene(library, seed, scene_cfg, scene_id=sid, base_dir=lay.scenes_dir)
        for w in caught:
            log.event("warning", str(w.message), scene=sid)
        scene.save(path)
    if not cloud.is_file():
        scene_point_cloud(scene, cloud_cfg, base_dir=lay.scenes_dir).save(cloud)
    return scene


def held_counts(lay: Layout, grippers) -> dict[str, int]:
    """Held grasps per gripper over every scene unit written so far."""
    out = {g: 0 for g in grippers}
    for sid in sorted(p.stem for p in lay.scenes_dir.glob("*.json")):
        for g in grippers:
            f = lay.yields(sid, g)
            if f.is_file():
                out[g] += int(json.loads(f.read_text()).get("held", 0))
    return out


def _object_yields(lay: Layout, oid: str, g: str) -> dict | None:
    f = lay.object_grasps(oid, g).with_suffix(".json")
    return json.loads(f.read_text()) if f.is_file() else None


def build_data(root: Path, cfg, log, console) -> dict:
    """Run the data stage of ``cfg`` (a DemoConfig) into the dataset folder ``root``.

    Returns:
        ``{"scenes": [ids of the first cfg.scenes scenes], "extra_scenes": {gripper: count},
        "held": {gripper: held grasps}}``; the folder holds a manifest (``kinflow data info``).
    Raises:
        DatagenError: a gripper still has fewer than ``cfg.min_held`` held grasps after its
            ``cfg.max_extra_scenes`` extra scenes, or no object gives it a stable grasp.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from kinflow.datagen import (CloudConfig, GraspDataConfig, SceneConfig, bundle_objects, default_object_batch,
                                 load_objects, run_units, scene_seed, unit_seed)

    lay = Layout(root)
    lay.scenes_dir.mkdir(parents=True, exist_ok=True)
    grippers = list(cfg.grippers)
    library = bundle_objects(load_objects("procedural", seed=cfg.seed), lay.scenes_dir)
    gcfg = GraspDataConfig(seed=cfg.seed, candidates_per_object=cfg.candidates, backend=cfg.backend,
                           placement_candidates=cfg.per_placement,
                           object_batch=default_object_batch(), eval=cfg.eval_config().model_dump(mode="json"))
    scene_cfg = SceneConfig(n_objects=(1, 7), min_objects=1)
    extra_cfg = SceneConfig(n_objects=tuple(cfg.topup_objects), min_objects=1)
    cloud_cfg = CloudConfig(width=cfg.resolution, height=cfg.resolution, n_points=cfg.points)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console) as bar:
        totals = {"scenes": cfg.scenes, "object": 0, "scene": 0}
        t_scenes = bar.add_task("scenes and point clouds", total=totals["scenes"])
        tasks = {"object": bar.add_task("object grasps (sample + impulse test)", total=0),
                 "scene": bar.add_task("scene grasps (collision + lift test)", total=0)}
        count = [0]

        def units(scenes: list[SceneSpec], names: list[str]) -> None:
            oids = sorted({p.object.id for s in scenes for p in s.objects})
            totals["object"] += sum(not lay.object_grasps(o, g).is_file() for g in names for o in oids)
            totals["scene"] += sum(not lay.grasps(s.id, g).is_file() for g in names for s in scenes)
            for stage, task in tasks.items():
                bar.update(task, total=totals[stage])
            last = [time.perf_counter()]

            def on_unit(stage, name, g, y):
                now = time.perf_counter()
                count[0] += 1
                log.log_metrics(count[0], stage=stage, gripper=g, unit=name, unit_s=now - last[0], **y)
                last[0] = now
                bar.advance(tasks[stage])

            run_units(root, scenes, names, gcfg, base_dir=lay.scenes_dir, on_unit=on_unit)

        base = []
        for i in range(cfg.scenes):
            base.append(_scene(lay, f"scene_{i:06d}", scene_seed(cfg.seed, i), library, scene_cfg, cloud_cfg, log))
            bar.advance(t_scenes)
        units(base, grippers)
        extra = {g: 0 for g in grippers}
        while True:
            held = held_counts(lay, grippers)
            short = [g for g in grippers if held[g] < cfg.min_held]
            log.event("yields", "held grasps per gripper: " + ", ".join(f"{g} {n}" for g, n in held.items()),
                      held=held, extra_scenes=extra)
            if not short:
                break
            for g in short:
                if extra[g] >= cfg.max_extra_scenes:
                    raise DatagenError(
                        f"gripper '{g}': {held[g]} held grasps after {cfg.scenes} scenes and {extra[g]} extra ones; "
                        f"the demo trains on at least {cfg.min_held} (min_held); raise --candidates or --scenes")
                stable = [o for o in library if (_object_yields(lay, o.id, g) or {}).get("impulse_stable", 0) > 0]
                untried = [o for o in library if _object_yields(lay, o.id, g) is None]
                pool = stable or untried
                if not pool:
                    raise DatagenError(f"gripper '{g}': none of the {len(library)} procedural objects gave it an "
                                       "impulse-stable grasp; raise --candidates")
                ids = range(extra[g], extra[g] + cfg.topup_batch)
                totals["scenes"] += len(ids)
                bar.update(t_scenes, total=totals["scenes"])
                new = []
                for k in ids:
                    new.append(_scene(lay, f"extra_{g}_{k:04d}", unit_seed(cfg.seed, "extra", g, str(k)), pool,
                                      extra_cfg, cloud_cfg, log))
                    bar.advance(t_scenes)
                extra[g] += len(ids)
                log.event("top-up", f"{g}: {held[g]} held grasps < {cfg.min_held}; {len(ids)} more scenes from "
                          f"{len(pool)} {'stable' if stable else 'untried'} objects", gripper=g, held=held[g],
                          objects=[o.id for o in pool], scenes=[s.id for s in new])
                units(new, [g])
    settings = {"demo": cfg.model_dump(mode="json"), "grippers": {g: registry.get(g).version for g in grippers},
                "objects": "procedural", "seed": cfg.seed, "config": gcfg.model_dump(mode="json", exclude={"workers"}),
                "points": cfg.points, "resolution": cfg.resolution}
    manifest = write_manifest(root, config=settings, grippers=settings["grippers"], test_fraction=0.0)
    log.event("dataset", f"wrote {lay.manifest}: {len(manifest['scenes'])} scenes", held=held, extra_scenes=extra)
    return {"scenes": [s.id for s in base], "extra_scenes": extra, "held": held}

"""The demo's first stage: the installed models on fresh procedural scenes, beside the paper's Table I.

Fresh means objects and arrangements no shipped model was trained on: the procedural library is
drawn with seed ``FRESH_OBJECT_SEED + demo seed`` (shipped models train on seeds below 1,000) and the
scenes with their own seeds. Every gripper with joints is listed; one that no installed model knows
gets a row that says so. Each model is judged by :func:`run_benchmark` (the paper's protocol:
sample in rounds until ``target`` grasps per scene are collision-free, lift-test them) over every
fresh scene.

As the paper's test set (scenes of its dataset, objects with stable grasps), the fresh scenes hold only
objects that some judged gripper can hold, and a gripper is judged only on scenes in which the data
pipeline holds a grasp for it. Objects of the fresh library, in a seeded order, get
``GRASPABLE_CANDIDATES`` sampled grasps per gripper, impulse-tested as in data generation; an object
is kept when at least ``GRASPABLE_MIN`` of them are stable for one gripper, until ``FRESH_OBJECTS``
are kept. Scenes are drawn from those and made into a small dataset by the data generator itself
(:func:`run_units`: ``GRASPABLE_CANDIDATES`` table-aware candidates per object and gripper, impulse
test, and ``FRESH_PLACEMENT`` placement grasps per object searched in the scene as it lies there; the
scene's collision check, lift tests until one is held). Without the placement grasps most ViperX
units held nothing: an object's few shared grasps mostly pass through the table of the scene. As ``kinflow benchmark`` on a
dataset, a gripper skips the scenes whose unit holds no grasp (a box lying flat on its only side a
jaw spans) and counts them; scenes are drawn, a batch at a time, until every judged gripper has
``n`` it can be judged on, or ``FRESH_MAX_BATCHES`` batches were drawn.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

# The paper's Table I (success %, NJD): its multi-embodiment model, and the single-embodiment
# models' success. The rows of grippers it did not train are absent.
PAPER_TABLE_I = {
    "franka": {"me": 97.9, "njd": 0.247, "se": 98.1},
    "viperx": {"me": 95.9, "njd": 0.172, "se": 98.3},
    "dexee": {"me": 74.4, "njd": 0.115, "se": 80.4},
    "allegro": {"me": 86.2, "njd": 0.295, "se": 82.9},
    "shadow": {"me": 80.7, "njd": 0.252, "se": 79.3},
}
FRESH_OBJECT_SEED = 1000
FRESH_SCENE_SEED = 30_000
FRESH_RESOLUTION = 200  # depth image size of the clouds (the shipped models' training data's)
GRASPABLE_CANDIDATES = 32
GRASPABLE_MIN = 2
FRESH_OBJECTS = 10  # graspable objects the fresh scenes are drawn from
FRESH_MAX_BATCHES = 3  # batches of n scenes drawn at most, until every judged gripper has n graspable ones
FRESH_PLACEMENT = 32  # placement grasps per object and scene in the fresh scene units (0: only the shared ones)
FRESH_KEEP = 1  # held grasps a scene unit looks for (one makes the scene graspable for its gripper)


def graspable(library, grippers: list[str], seed: int, base_dir, backend: str = "cpu") -> dict[str, dict[str, int]]:
    """Impulse-stable grasps of ``GRASPABLE_CANDIDATES`` sampled per object and gripper: {object: {gripper: n}}."""
    from kinflow.core import registry
    from kinflow.datagen import GraspDataConfig, object_units

    cfg = GraspDataConfig(seed=seed, candidates_per_object=GRASPABLE_CANDIDATES, backend=backend)
    out = {o.id: {} for o in library}
    for g in grippers:
        for obj, (stable, _) in zip(library, object_units(registry.get(g), library, cfg, base_dir=base_dir)):
            out[obj.id][g] = len(stable)
    return out


def fresh_scenes(root: Path, n: int, seed: int, n_points: int, grippers: list[str], log, backend: str = "cpu") -> Path:
    """A dataset of fresh scenes (clouds of ``n_points``) of objects some gripper of ``grippers`` can
    hold, in ``root``, with a grasp unit per scene and gripper (its ``held`` says whether the scene
    is graspable for it): at least ``n`` graspable ones per gripper unless ``FRESH_MAX_BATCHES``
    batches of ``n`` ran out first; reused when it is already there with the same settings."""
    from kinflow.core import Dataset, Layout, atomic_write_bytes, registry, write_manifest
    from kinflow.datagen import CloudConfig, DatagenWarning, GraspDataConfig, bundle_objects, generate_scene, \
        load_objects, run_units, scene_point_cloud, scene_seed

    settings = {"kind": "kinflow-demo-fresh", "scenes": n, "seed": seed, "points": n_points,
                "object_seed": FRESH_OBJECT_SEED + seed, "resolution": FRESH_RESOLUTION, "grippers": sorted(grippers),
                "graspable_candidates": GRASPABLE_CANDIDATES, "graspable_min": GRASPABLE_MIN,
                "objects": FRESH_OBJECTS, "filter": "scene-units", "max_batches": FRESH_MAX_BATCHES, "keep": FRESH_KEEP,
                "placement": FRESH_PLACEMENT}
    lay = Layout(root)
    made = root / "datagen.json"
    if made.is_file() and json.loads(made.read_text()).get("settings") == settings and (root / "manifest.json").is_file():
        return root
    if root.exists():  # made with other settings: its units would not be this run's
        import shutil

        shutil.rmtree(root)
    lay.scenes_dir.mkdir(parents=True, exist_ok=True)
    library = load_objects("procedural", seed=FRESH_OBJECT_SEED + seed)
    order = np.random.default_rng(FRESH_OBJECT_SEED + seed).permutation(len(library))
    stable, kept = {}, []
    for i in range(0, len(order), 4):  # judge objects in a seeded order, four at a time, until enough are kept
        batch = bundle_objects([library[j] for j in order[i : i + 4]], lay.scenes_dir)
        stable.update(graspable(batch, sorted(grippers), FRESH_OBJECT_SEED + seed, lay.scenes_dir, backend))
        kept += [o for o in batch if max(stable[o.id].values(), default=0) >= GRASPABLE_MIN]
        if len(kept) >= FRESH_OBJECTS:
            break
    log.event("fresh", f"{len(kept)} of {len(stable)} judged fresh objects graspable by {sorted(grippers)}",
              graspable=stable)
    if not kept:
        raise ValueError(f"no fresh procedural object (seed {FRESH_OBJECT_SEED + seed}) has {GRASPABLE_MIN} "
                         f"impulse-stable grasps of {GRASPABLE_CANDIDATES} for {sorted(grippers)}")
    library = kept
    cloud_cfg = CloudConfig(width=FRESH_RESOLUTION, height=FRESH_RESOLUTION, n_points=n_points)
    data_cfg = GraspDataConfig(seed=FRESH_OBJECT_SEED + seed, candidates_per_object=GRASPABLE_CANDIDATES,
                               placement_candidates=FRESH_PLACEMENT, keep_per_scene=FRESH_KEEP, backend=backend)
    held: dict[str, list[str]] = {g: [] for g in grippers}
    made_ids: list[str] = []
    for b in range(FRESH_MAX_BATCHES):
        scenes = []
        for i in range(b * n, (b + 1) * n):
            sid = f"fresh_{i:03d}"
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", DatagenWarning)
                scene = generate_scene(library, scene_seed(FRESH_SCENE_SEED + seed, i), scene_id=sid,
                                       base_dir=lay.scenes_dir)
            for w in caught:
                log.event("warning", str(w.message), scene=sid)
            scene.save(lay.scene(sid))
            scene_point_cloud(scene, cloud_cfg, base_dir=lay.scenes_dir).save(lay.cloud(sid))
            scenes.append(scene)
        todo = [g for g in grippers if len(held[g]) < n]

        def unit(stage, name, g, y):
            if stage == "scene" and y.get("held", 0) > 0:
                held[g].append(name)

        run_units(root, scenes, todo, data_cfg, base_dir=lay.scenes_dir, on_unit=unit)
        made_ids += [s.id for s in scenes]
        if all(len(held[g]) >= n for g in grippers):
            break
    log.event("fresh", "graspable fresh scenes per gripper: "
              + ", ".join(f"{g} {len(held[g])} of {len(made_ids)}" for g in sorted(grippers)), held=held)
    record = {"settings": settings, "graspable": stable, "kept": [o.id for o in kept], "scenes": made_ids,
              "graspable_scenes": held}
    atomic_write_bytes(made, json.dumps(record, indent=1).encode())
    write_manifest(root, config=settings, grippers={g: registry.get(g).version for g in grippers}, test_fraction=1.0)
    Dataset(root)  # the folder reads back
    return root


def shipped_rows(out: Path, report_dir: Path, cfg, log, bar=None) -> dict:
    """Every gripper with joints (``cfg.shipped_grippers`` when given): the first installed model
    that knows it, judged on fresh scenes.

    Returns ``{"scenes": [...], "models": {name: {...}}, "rows": {gripper: row}}``; a row is the
    benchmark's (success, CI, NJD, raw and collision rates) plus ``model`` and ``paper``, or
    ``{"model": None}``. Each model's ``benchmark.json`` / ``.md`` and lift-tested grasps are written
    under ``report_dir / "shipped" / model``.
    """
    from kinflow.core import Dataset, registry
    from kinflow.core.train._models import installed_models

    from ._benchmark import run_benchmark

    grippers = [g for g in registry.names() if registry.get(g).n_dofs]
    if cfg.shipped_grippers is not None:  # the ones asked for, in the registry's order
        grippers = [g for g in grippers if g in cfg.shipped_grippers]
    models = installed_models()
    chosen: dict[str, list[str]] = {}
    by_name = {m.name: m for m in models}
    for g in grippers:
        m = next((m for m in models if g in m.grippers), None)
        if m is not None:
            chosen.setdefault(m.name, []).append(g)
    rows = {g: {"model": None, "paper": PAPER_TABLE_I.get(g)} for g in grippers}
    info = {"scenes": [], "object_seed": FRESH_OBJECT_SEED + cfg.seed, "graspable_min": GRASPABLE_MIN,
            "graspable_candidates": GRASPABLE_CANDIDATES, "models": {}, "rows": rows}
    if not chosen or not cfg.fresh_scenes:
        return info
    points = {name: int(by_name[name].meta["config"]["model"]["n_points"]) for name in chosen}  # the network's input
    judged = sorted(g for gs in chosen.values() for g in gs)
    for n_points in sorted(set(points.values())):
        fresh_scenes(out / f"fresh-{n_points}", cfg.fresh_scenes, cfg.seed, n_points, judged, log, cfg.backend)
    for name, gs in chosen.items():
        m = by_name[name]
        data = out / f"fresh-{points[name]}"
        ds = Dataset(data)
        info["scenes"] = ds.scene_ids()
        dest = report_dir / "shipped" / name
        yields = ds.manifest["yields"]
        judged_here = [g for g in gs if any(yields.get(f"{s}/{g}", {}).get("held", 0) > 0 for s in info["scenes"])]
        for g in gs:
            if g not in judged_here:  # no fresh scene holds a grasp of this gripper in the data
                rows[g] = {"model": name, "paper": PAPER_TABLE_I.get(g), "scenes": 0,
                           "ungraspable_skipped": len(info["scenes"])}
        if not judged_here:
            continue

        def progress(g, sid, row, total):
            if bar is not None:
                bar(g, sid, row, total)
            log.event("shipped", f"{name} {g} {sid}: {row['held']} of {row['lift_tested']} held", model=name, **row)

        rep = run_benchmark(m.path, data, dest, grippers=judged_here, split=None, scenes=cfg.fresh_scenes,
                            target=cfg.fresh_target, batch=100, max_rounds=5, seed=cfg.seed, backend=cfg.backend,
                            progress=progress, grasps_dir=dest / "grasps")
        info["models"][name] = {"path": str(m.path), "distribution": m.distribution, "version": m.version,
                                "train_step": rep["train_step"], "benchmark": f"shipped/{name}/benchmark.md",
                                "data": str(data), "seconds": rep["seconds"]}
        for g in judged_here:
            rows[g] = {**rep["grippers"][g], "model": name, "paper": PAPER_TABLE_I.get(g)}
    return info

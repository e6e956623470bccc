"""Validated grasps for any gripper: sample per object, impulse-test, place in scenes, filter, lift-test.

Work units are (object, gripper) and (scene, gripper); each writes one file, atomically, and is
seeded from (dataset seed, unit), so units run in any order, on any worker, and resume exactly.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable, Collection, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from kinflow.core import GraspSet, GripperSpec, KinflowError, ObjectSpec, SceneSpec, atomic_write_bytes, registry

from ._antipodal import AntipodalConfig, sample_antipodal, surface_samples
from ._contact_matching import (
    ContactMatchingConfig,
    _on_accelerator,
    close_fingers_until,
    open_until_clear,
    pow2_bucket,
    sample_contact_matching_many,
)
from kinflow.core._dataset import Layout, merge_reasons
from ._errors import DatagenWarning
from ._geometry import collision_meshes, visual_mesh
from ._gripper_frame import is_parallel_jaw
from ._placement import clear_of, placement_grasps


class GraspDataConfig(BaseModel):
    """How grasp data is made; defaults follow the reference where it has one."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    seed: int = 0
    candidates_per_object: int = Field(512, gt=0, description="sampled grasps per object before the impulse test")
    table_oversample: int = Field(
        4, ge=1, description="sample this many times more candidates and impulse-test first those whose pre-grasp "
        "clears the table in at least one scene the object rests in (1: no table-aware selection); a parallel jaw "
        "searches all its antipodal grasps for ones clear of the table and of the object instead")
    placement_candidates: int = Field(
        64, ge=0, description="per object and scene: grasps sampled for the object as it lies there, kept if their "
        "pre-grasp clears that table and the objects beside it (kinematic checks), and placed beside the object's "
        "shared grasps (kinflow; 0: only the shared grasps, which each placement's table mostly blocks)")
    placement_impulse: bool = Field(
        False, description="impulse-test the placement candidates (the object alone in zero gravity), as the "
        "shared grasps are, before the scene's collision check and lift test; False: the scene's lift test, the "
        "evaluation protocol, decides them (kinflow: a placement grasp is only ever used in its own scene, and a "
        "light object in zero gravity is struck out of a hand's closing fingers that the table and gravity hold "
        "in place)")
    neighbour_clearance: float = Field(
        0.002, ge=0, description="m: a placement candidate's collision primitives stay this far off the other "
        "objects' surface samples (the collision check's shifts are 2 mm)")
    max_lift_per_scene: int = Field(3000, gt=0, description="collision-free grasps lift-tested per scene at most")
    lift_until_kept: bool = Field(True, description="stop lift-testing a scene once keep_per_scene grasps held "
                                                    "(kinflow; False: test up to max_lift_per_scene)")
    keep_per_scene: int = Field(1500, gt=0, description="held grasps kept per scene and gripper")
    surface_points: int = Field(30000, gt=0, description="surface samples per object for contact matching")
    antipodal: AntipodalConfig = AntipodalConfig()
    contact: ContactMatchingConfig = ContactMatchingConfig()
    backend: Literal["cpu", "mjx", "warp"] = "cpu"
    workers: int | None = Field(None, description="simulation processes (CPU backend); None = all cores")
    object_batch: int = Field(
        1, ge=1, description="objects per work unit: a dexterous gripper's contact matching runs for them in one "
        "batched optimiser call of this many objects (padded), which keeps an accelerator busy; an object's grasps "
        "depend on this size (float rounding), not on which objects share its call")
    eval: dict = Field(default_factory=dict, description="EvalConfig overrides (the judge's parameters)")


def default_object_batch() -> int:
    """Objects per contact-matching call: 1 where JAX computes on the CPU (a batch of one object's
    seeds already fills it), 16 on a GPU or TPU."""
    return 16 if _on_accelerator() else 1


def unit_seed(seed: int, *parts: str) -> int:
    h = hashlib.sha256("/".join([str(seed), *parts]).encode()).hexdigest()
    return int(h[:8], 16)


def _eval_config(cfg: GraspDataConfig):
    from kinflow.eval import EvalConfig

    return EvalConfig(**cfg.eval)


def sample_candidates(spec: GripperSpec, obj: ObjectSpec, cfg: GraspDataConfig, *, seed: int,
                      base_dir: str | Path | None = None, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Object-frame candidate grasps from the sampler the gripper's structure calls for (at most
    ``n``, default ``cfg.candidates_per_object``)."""
    return sample_candidates_many(spec, [obj], cfg, seeds=[seed], base_dir=base_dir, n=n)[0]


def sample_candidates_many(spec: GripperSpec, objs: list[ObjectSpec], cfg: GraspDataConfig, *, seeds: list[int],
                           base_dir: str | Path | None = None, n: int | None = None,
                           pad_to: int | None = None, ups=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`sample_candidates` for several objects, each with its own seed; a dexterous gripper's
    contact matching runs for all of them in one batched optimiser call (``pad_to`` objects, see
    :func:`sample_contact_matching_many`; ``ups``: per object the table's up direction in its
    frame, or None)."""
    n = n or cfg.candidates_per_object
    if spec.n_dofs == 0:
        return [(np.zeros((0, 4, 4)), np.zeros((0, 0))) for _ in objs]
    meshes = [visual_mesh(obj, base_dir) for obj in objs]
    rngs = [np.random.default_rng(seed) for seed in seeds]
    if is_parallel_jaw(spec):
        out = [antipodal_candidates(spec, mesh, cfg, seed=seed, rng=rng, n=n, surface=collision_surface(obj, base_dir))[:2]
               for obj, mesh, seed, rng in zip(objs, meshes, seeds, rngs)]
    else:
        clouds = [surface_samples(mesh, cfg.surface_points, rng) for mesh, rng in zip(meshes, rngs)]
        contact = cfg.contact.model_copy(update={"seeds": max(1, min(cfg.contact.seeds, n))})
        found = sample_contact_matching_many(spec, clouds, contact, seeds=seeds, pad_to=pad_to, ups=ups)
        out = []
        for (p, _), (T, q, _, _), rng in zip(clouds, found, rngs):
            if (cfg.contact.clearance > 0 or cfg.contact.finger_gap is not None) and len(T):
                sub = p[rng.choice(len(p), min(cfg.contact.clearance_points, len(p)), replace=False)]
                if cfg.contact.clearance > 0:
                    keep, q = open_until_clear(spec, T, q, sub, cfg.contact.clearance)
                    T = T[keep]
                if cfg.contact.finger_gap is not None and len(T):
                    q = close_fingers_until(spec, T, q, sub, cfg.contact.finger_gap)
            out.append((T, q))
    result = []
    for (T, q), rng in zip(out, rngs):
        if len(T) > n:
            idx = np.sort(rng.choice(len(T), n, replace=False))
            T, q = T[idx], q[idx]
        result.append((T, q))
    return result


def collision_surface(obj: ObjectSpec, base_dir=None):
    """The surface the judge collides with: the convex hull of every collision piece, merged (a
    cup's hulls fill what its visual mesh leaves open)."""
    import trimesh

    parts = [m.convex_hull for m in collision_meshes(obj, base_dir)]
    return parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)


def antipodal_candidates(spec: GripperSpec, mesh, cfg: GraspDataConfig, *, seed: int, rng, n: int,
                         placements: np.ndarray | None = None, surface=None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Antipodal grasps on ``mesh``, searched until ``n`` pass the cheap pre-checks: with
    ``placements`` (the object's poses on the table in its scenes) the pre-grasp must clear the
    table in one of them, then (``cfg.antipodal.clearance``) the collision primitives must stay off
    the object's surface samples (of ``surface``, the collision pieces; default ``mesh``). Returns
    (T_obj_base, DoFs, counts: sampled, table_clear)."""
    T, q = sample_antipodal(spec, mesh, cfg.antipodal, seed=seed)
    counts = {"sampled": len(T), "table_clear": len(T)}
    if placements is not None and len(T):
        tol = _eval_config(cfg).collision_tolerance + 1e-6
        clear = table_clearance(spec, T, q, np.asarray(placements, np.float64), cfg) >= -tol
        counts["table_clear"] = int(clear.sum())
        T, q = T[clear], q[clear]
    if cfg.antipodal.clearance is not None and len(T):
        p, _ = surface_samples(mesh if surface is None else surface, cfg.contact.clearance_points, rng)
        ok, _ = clear_of(spec, T, q, [(p, cfg.antipodal.clearance)], n, rng)
        T, q = T[ok], q[ok]
    if len(T) > n:
        idx = np.sort(rng.choice(len(T), n, replace=False))
        T, q = T[idx], q[idx]
    return T, q, counts


def table_clearance(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray, placements: np.ndarray,
                    cfg: GraspDataConfig, block: int = 2048) -> np.ndarray:
    """(N,) lowest point of the gripper's collision primitives over the table top (m), in the best of
    ``placements`` (M, 4, 4) — the object's pose relative to the table top in each scene it rests in —
    with the fingers as the collision check poses them (open or at the grasp's DoFs)."""
    from kinflow.core import collision_model

    n = len(T_obj_base)
    if collision_model(spec).n == 0 or n == 0 or len(placements) == 0:
        return np.full(n, np.inf)
    q = np.asarray(dofs, np.float32)
    if _eval_config(cfg).collision_dofs == "open":
        q = np.broadcast_to(np.asarray(spec.q_open, np.float32), q.shape)
    placements = np.asarray(placements, np.float64)
    m = len(placements)
    placements = placements[np.minimum(np.arange(pow2_bucket(m, 1)), m - 1)]  # repeats change no maximum
    fn = _table_fn(spec)
    out = np.empty(n)
    for a in range(0, n, block):  # power-of-two blocks: a few compiled sizes for any N and M
        idx = np.arange(a, min(a + block, n))
        pad = idx[np.minimum(np.arange(pow2_bucket(len(idx), 16)), len(idx) - 1)]
        T = np.einsum("mij,njk->mnik", placements, T_obj_base[pad]).astype(np.float32)  # base over the table
        out[idx] = np.asarray(fn(T, q[pad]), np.float64)[: len(idx)]
    return out


def _table_fn(spec: GripperSpec):
    """Jitted (T (M, N, 4, 4), q (N, D)) → (N,) the best placement's lowest primitive point, once per spec."""
    import jax
    import jax.numpy as jnp

    from kinflow.core import collision_model

    def build():
        cm = collision_model(spec)
        low = jax.vmap(jax.vmap(lambda T_, q_: jnp.min(cm.lowest_points(T_, q_))), in_axes=(0, None))
        return jax.jit(lambda T, q: jnp.max(low(T, q), axis=0))

    return spec.cached("table_clearance_fn", build)


def object_unit(spec: GripperSpec, obj: ObjectSpec, cfg: GraspDataConfig, *, base_dir=None,
                placements: np.ndarray | None = None,
                progress: Callable[[int, int], None] | None = None) -> tuple[GraspSet, dict]:
    """Sample on one object and keep the grasps that pass the zero-gravity impulse test.

    ``placements`` (M, 4, 4): the object's poses relative to the table top in the scenes it rests
    in. With them, ``table_oversample`` × more grasps are sampled and those whose pre-grasp sinks
    into the table in every one of those scenes (they could only fail the scenes' collision check)
    are dropped before the impulse test; the rest are impulse-tested up to the usual budget.
    """
    return object_units(spec, [obj], cfg, base_dir=base_dir, placements=[placements], progress=progress)[0]


def object_units(spec: GripperSpec, objs: list[ObjectSpec], cfg: GraspDataConfig, *, base_dir=None,
                 placements: list[np.ndarray | None] | None = None, pad_to: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[tuple[GraspSet, dict]]:
    """:func:`object_unit` for several objects, their sampling batched in one call (``pad_to``
    objects); each object is still seeded from (dataset seed, object, gripper) and judged alone."""
    from kinflow.eval import impulse_test

    placements = placements if placements is not None else [None] * len(objs)
    if len({p is None for p in placements}) > 1:
        raise ValueError("object_units: give placements for every object or for none")
    seeds = [unit_seed(cfg.seed, "object", obj.id, spec.name) for obj in objs]
    oversample = cfg.table_oversample > 1 and bool(objs) and placements[0] is not None
    jaw = is_parallel_jaw(spec) and spec.n_dofs > 0
    if jaw:  # the table and object pre-checks run inside the candidate search, over every sampled grasp
        sampled, pre = [], []
        for obj, seed, where in zip(objs, seeds, placements):
            T, q, c = antipodal_candidates(spec, visual_mesh(obj, base_dir), cfg, seed=seed,
                                           rng=np.random.default_rng(seed), n=cfg.candidates_per_object,
                                           placements=where if oversample else None,
                                           surface=collision_surface(obj, base_dir))
            sampled.append((T, q))
            pre.append(c)
    else:
        n = cfg.candidates_per_object * (cfg.table_oversample if oversample else 1)
        sampled = sample_candidates_many(spec, objs, cfg, seeds=seeds, base_dir=base_dir, n=n, pad_to=pad_to)
        pre = [None] * len(objs)
    ecfg = _eval_config(cfg)
    out = []
    for obj, where, (T, q), c in zip(objs, placements, sampled, pre):
        yields = {}
        if c is not None and oversample:
            yields = {**c, "reasons": {"table": {"pregrasp_in_table": c["sampled"] - c["table_clear"]}}}
        elif oversample:
            clear = table_clearance(spec, T, q, np.asarray(where, np.float64), cfg) >= -(ecfg.collision_tolerance + 1e-6)
            keep = np.flatnonzero(clear)[: cfg.candidates_per_object]
            yields = {"sampled": len(T), "table_clear": int(clear.sum()),
                      "reasons": {"table": {"pregrasp_in_table": int(len(T) - clear.sum())}}}
            T, q = T[keep], q[keep]
        cand = GraspSet(spec.name, T, q, [obj.id] * len(T), gripper_version=spec.version)
        yields["candidates"] = len(cand)
        yields.setdefault("reasons", {})
        if len(cand) == 0:
            out.append((cand, {**yields, "impulse_stable": 0}))
            continue
        res = impulse_test(obj, spec, cand, ecfg, backend=cfg.backend, workers=cfg.workers,
                           base_dir=base_dir, progress=progress)
        stable = cand.subset(np.flatnonzero(res.success))
        yields["reasons"]["impulse"] = res.counts()
        out.append((stable, {**yields, "impulse_stable": len(stable)}))
    return out


def to_scene(scene: SceneSpec, per_object: dict[str, GraspSet]) -> GraspSet:
    """Object-frame grasps → scene frame by each object's pose."""
    poses, dofs, ids, gripper, version = [], [], [], None, ""
    for placed in scene.objects:
        gs = per_object.get(placed.object.id)
        if gs is None or len(gs) == 0:
            continue
        gripper, version = gs.gripper, gs.gripper_version
        T = placed.pose.matrix()
        poses.append(np.einsum("ij,njk->nik", T, gs.poses))
        dofs.append(gs.dofs)
        ids += [placed.object.id] * len(gs)
    if not poses:
        first = next(iter(per_object.values()), None)
        d = first.dofs.shape[1] if first is not None else 0
        return GraspSet(first.gripper if first else "", np.zeros((0, 4, 4)), np.zeros((0, d)), scene_id=scene.id)
    return GraspSet(gripper, np.concatenate(poses), np.concatenate(dofs), ids, gripper_version=version, scene_id=scene.id)


def scene_unit(spec: GripperSpec, scene: SceneSpec, per_object: dict[str, GraspSet], cfg: GraspDataConfig, *,
               base_dir=None, progress: Callable[[int, int], None] | None = None) -> tuple[GraspSet, dict]:
    """Place the objects' stable grasps into the scene, drop collisions, lift-test, keep the best."""
    from kinflow.eval import collision_check, lift_test

    ecfg = _eval_config(cfg)
    rng = np.random.default_rng(unit_seed(cfg.seed, "scene", scene.id, spec.name))
    placed = to_scene(scene, per_object)
    if not placed.gripper:
        placed = GraspSet(spec.name, np.zeros((0, 4, 4)), np.zeros((0, spec.n_dofs)), scene_id=scene.id)
    own, yields = placement_grasps(spec, scene, cfg, base_dir=base_dir, progress=progress)
    yields["shared_transferred"] = len(placed)
    if len(own):
        placed = GraspSet(spec.name, np.concatenate([placed.poses, own.poses]), np.concatenate([placed.dofs, own.dofs]),
                          np.concatenate([placed.object_ids, own.object_ids]), gripper_version=spec.version,
                          scene_id=scene.id)
    yields["transferred"] = len(placed)
    if len(placed):
        col = collision_check(scene, spec, placed, ecfg, backend=cfg.backend, workers=cfg.workers, base_dir=base_dir)
        free = placed.subset(np.flatnonzero(col.success))
        yields["reasons"]["collision"] = _collision_reasons(col)
    else:
        free = placed
    yields["collision_free"] = len(free)
    if len(free) > cfg.max_lift_per_scene:
        free = free.subset(np.sort(rng.choice(len(free), cfg.max_lift_per_scene, replace=False)))
    # lift-test in a seeded random order, in rounds, until keep_per_scene grasps held: a grasp that
    # would be dropped unused is never simulated (all of them with lift_until_kept=False)
    order = rng.permutation(len(free))
    tested, codes, held_n = [], {}, 0
    while len(tested) < len(free) and (held_n < cfg.keep_per_scene or not cfg.lift_until_kept):
        need = cfg.keep_per_scene - held_n if cfg.lift_until_kept else len(free)
        done = sum(len(t) for t, _ in tested)
        take = order[done: done + max(int(1.2 * need) + 4, 16)]
        res = lift_test(scene, spec, free.subset(np.sort(take)), ecfg, backend=cfg.backend, workers=cfg.workers,
                        base_dir=base_dir, progress=progress)
        tested.append((np.sort(take), res.success.astype(np.int8)))
        held_n += int(res.success.sum())
        for r, c in res.counts().items():
            codes[r] = codes.get(r, 0) + c
        if sum(len(t) for t, _ in tested) >= len(free):
            break
    idx = np.sort(np.concatenate([t for t, _ in tested])) if tested else np.zeros(0, int)
    labels = np.zeros(len(free), np.int8)
    for t, lab in tested:
        labels[t] = lab
    free, labels = free.subset(idx), labels[idx]
    yields["lift_tested"] = len(free)
    if tested:
        yields["reasons"]["lift"] = codes
    held = np.flatnonzero(labels == 1)
    failed = np.flatnonzero(labels == 0)
    if len(held) > cfg.keep_per_scene:
        held = np.sort(rng.choice(held, cfg.keep_per_scene, replace=False))
    keep = np.sort(np.concatenate([held, failed]))
    out = free.subset(keep)
    out = GraspSet(spec.name, out.poses, out.dofs, out.object_ids, labels[keep], gripper_version=spec.version,
                   scene_id=scene.id)
    yields["held"] = int(len(held))
    return out, yields


_KINDS = {0: "target", 1: "other_object", 2: "table"}


def _collision_reasons(col) -> dict[str, int]:
    """Collision-check outcomes, each collision also split by what the gripper hit first
    (``collision_at_pregrasp/table``, ``.../other_object``, ``.../target``)."""
    out = col.counts()
    kind = col.info.get("collision_kind")
    if kind is not None:
        for i in np.flatnonzero(~col.success):
            hit = next((k for k in kind[i] if k >= 0), -1)
            key = f"{col.vocabulary[col.reason_ids[i]]}/{_KINDS.get(int(hit), 'unknown')}"
            out[key] = out.get(key, 0) + 1
    return out


def _object_job(gripper: str, objs: list[ObjectSpec], cfg: GraspDataConfig, base_dir,
                placements: list[np.ndarray]) -> list[tuple[GraspSet, dict]]:
    return object_units(registry.get(gripper), objs, cfg, base_dir=base_dir, placements=placements,
                        pad_to=cfg.object_batch)


def placements_of(scenes: list[SceneSpec]) -> dict[str, np.ndarray]:
    """Object id → (M, 4, 4) its poses relative to the table top, one per scene it rests in."""
    out: dict[str, list[np.ndarray]] = {}
    for s in scenes:
        for p in s.objects:
            T = p.pose.matrix().copy()
            T[2, 3] -= s.table.height
            out.setdefault(p.object.id, []).append(T)
    return {k: np.stack(v) for k, v in out.items()}


def _scene_job(gripper: str, scene: SceneSpec, root: str, cfg: GraspDataConfig, base_dir) -> tuple[GraspSet, dict]:
    lay = Layout(root)
    per_object = {}
    for p in scene.objects:
        f = lay.object_grasps(p.object.id, gripper)
        if f.is_file():
            per_object[p.object.id] = GraspSet.load(f)
    return scene_unit(registry.get(gripper), scene, per_object, cfg, base_dir=base_dir)


def local_map(fn, jobs):
    """Run jobs one after another in this process, yielding ``(index, result)`` as each finishes."""
    for i, job in enumerate(jobs):
        yield i, fn(*job)


def unit_done(path: Path, gripper: str, yields: Path) -> bool:
    """A unit's files exist and read back (a resumed run redoes a damaged unit: its grasp file is
    removed with a warning, not trusted because it exists)."""
    import warnings

    if not path.is_file():
        return False
    try:
        gs = GraspSet.load(path)
        ok = gs.gripper == gripper and isinstance(json.loads(yields.read_text()), dict)
        why = "" if ok else f"it holds grasps of '{gs.gripper}'"
    except (OSError, ValueError, KinflowError) as exc:
        ok, why = False, str(exc)
    if not ok:
        warnings.warn(f"{path}: damaged unit redone ({why})", DatagenWarning, stacklevel=2)
        path.unlink(missing_ok=True)
    return ok


def run_units(root: str | Path, scenes: list[SceneSpec], grippers: list[str], cfg: GraspDataConfig, *,
              base_dir=None, on_unit: Callable[[str, str, str, dict], None] | None = None,
              map_fn: Callable | None = None, only: Collection[str] | None = None) -> None:
    """Run every missing object unit, then every missing scene unit (skipping files already written).

    ``map_fn(fn, jobs)`` runs independent jobs and yields ``(index into jobs, result)`` as each
    finishes, in any order (default: :func:`local_map`; :func:`process_map` runs them in processes,
    :func:`ray_map` on a Ray cluster). Results are written here, by this process only, the moment
    they arrive: a run stopped early keeps every unit finished before it, not only those before the
    first unfinished one. ``on_unit(stage, name, gripper, yields)`` reports each finished unit.
    ``only``: the ids of the scenes whose units to run (and of whose objects); the objects' units
    still see where they lie in every scene of ``scenes``, so each unit is the one a run of all of
    them writes.
    """
    lay = Layout(root)
    mapper = map_fn or local_map
    specs = {g: registry.get(g) for g in grippers}
    where = placements_of(scenes)
    if only is not None:
        only = set(only)
        scenes = [s for s in scenes if s.id in only]
    objects: dict[str, ObjectSpec] = {}
    for s in scenes:
        for p in s.objects:
            objects.setdefault(p.object.id, p.object)
    jobs = []
    for g in grippers:  # the objects still to do, cfg.object_batch per job
        todo = [oid for oid in sorted(objects) if specs[g].n_dofs and not unit_done(
            lay.object_grasps(oid, g), g, lay.object_grasps(oid, g).with_suffix(".json"))]
        for i in range(0, len(todo), cfg.object_batch):
            group = todo[i : i + cfg.object_batch]
            jobs.append((g, [objects[o] for o in group], cfg, base_dir, [where[o] for o in group]))
    for i, results in mapper(_object_job, jobs):
        g, objs = jobs[i][0], jobs[i][1]
        for obj, (gs, y) in zip(objs, results):
            f = lay.object_grasps(obj.id, g)
            atomic_write_bytes(f.with_suffix(".json"), json.dumps(y, sort_keys=True).encode())
            GraspSet(g, gs.poses, gs.dofs, gs.object_ids, gripper_version=specs[g].version).save(f)
            if on_unit:
                on_unit("object", obj.id, g, y)
    jobs = [(g, s, str(root), cfg, base_dir) for g in grippers for s in scenes
            if specs[g].n_dofs and not unit_done(lay.grasps(s.id, g), g, lay.yields(s.id, g))]
    for i, (gs, y) in mapper(_scene_job, jobs):
        g, scene = jobs[i][0], jobs[i][1]
        for key in ("sampled", "table_clear", "candidates", "impulse_stable"):
            y[key] = 0
        for p in scene.objects:
            f = lay.object_grasps(p.object.id, g).with_suffix(".json")
            if f.is_file():
                oy = json.loads(f.read_text())
                for key in ("sampled", "table_clear", "candidates", "impulse_stable"):
                    y[key] += int(oy.get(key, 0))
                merge_reasons(y.setdefault("reasons", {}), oy.get("reasons", {}))
        atomic_write_bytes(lay.yields(scene.id, g), json.dumps(y, sort_keys=True).encode())
        gs.save(lay.grasps(scene.id, g))  # written last: its presence marks the unit done
        if on_unit:
            on_unit("scene", scene.id, g, y)


def _die_with_parent() -> None:
    """Worker initializer: on Linux, end this process when the one that spawned it dies (a killed
    ``kinflow datagen`` leaves no workers behind; the units they were on are redone on resume)."""
    import ctypes
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def process_map(jobs: int):
    """A ``map_fn`` that runs up to ``jobs`` units at once, each in a process of its own (spawned:
    no JAX state is forked), yielding ``(index, result)`` as each finishes (so one slow unit holds
    back no finished one); what is still queued is cancelled when the caller stops early."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    def mapper(fn, work):
        work = list(work)
        if not work:
            return
        ex = ProcessPoolExecutor(max_workers=max(1, min(jobs, len(work))), mp_context=mp.get_context("spawn"),
                                 initializer=_die_with_parent)
        try:
            index = {ex.submit(fn, *job): i for i, job in enumerate(work)}
            for f in as_completed(index):
                yield index[f], f.result()
        finally:
            ex.shutdown(wait=True, cancel_futures=True)

    return mapper


def ray_map(address: str | None = None, *, num_cpus: int | None = None):
    """A ``map_fn`` that runs jobs as Ray tasks (``address`` None or "local" starts a local cluster),
    yielding ``(index, result)`` as each finishes."""
    import ray

    if not ray.is_initialized():
        kw = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address in (None, "", "local"):
            ray.init(num_cpus=num_cpus, **kw)
        else:
            ray.init(address=address, **kw)

    @ray.remote
    def call(fn, *args):
        return fn(*args)

    def mapper(fn, jobs):
        index = {call.remote(fn, *job): i for i, job in enumerate(jobs)}
        pending = list(index)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield index[done[0]], ray.get(done[0])

    return mapper

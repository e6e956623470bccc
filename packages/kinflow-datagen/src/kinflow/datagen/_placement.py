"""Grasps sampled for one object where it lies in one scene: clear of that scene's table and of the
objects beside it before any simulation, then impulse-tested as the object's shared grasps are.

An object's shared grasps are judged once and placed in every scene it rests in; each placement
puts another side of it against the table, so most of them sink into the table there. The
placement's own candidates fill that gap: they are searched among many cheap kinematic samples
for ones the scene leaves room for, so the scene's collision check keeps most of them.
"""

from __future__ import annotations

import numpy as np

from kinflow.core import GraspSet, GripperSpec, SceneSpec

from ._antipodal import sample_antipodal, surface_samples
from ._contact_matching import primitive_near
from ._geometry import visual_mesh
from ._gripper_frame import is_parallel_jaw


def placement_seed(seed: int, scene_id: str, index: int, object_id: str, gripper: str) -> int:
    from ._grasp_data import unit_seed

    return unit_seed(seed, "placement", scene_id, str(index), object_id, gripper)


def neighbour_points(scene: SceneSpec, index: int, n: int, rng: np.random.Generator, base_dir=None) -> np.ndarray:
    """(M, 3) surface samples of every other object's collision pieces, in object ``index``'s frame."""
    from ._grasp_data import collision_surface

    inv = np.linalg.inv(scene.objects[index].pose.matrix())
    pts = []
    for j, other in enumerate(scene.objects):
        if j == index:
            continue
        p, _ = surface_samples(collision_surface(other.object, base_dir), n, rng)
        T = inv @ other.pose.matrix()
        pts.append(p @ T[:3, :3].T + T[:3, 3])
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def table_pose(scene: SceneSpec, index: int) -> np.ndarray:
    """(1, 4, 4) object ``index``'s pose relative to the table top."""
    T = scene.objects[index].pose.matrix().copy()
    T[2, 3] -= scene.table.height
    return T[None]


def clear_of(spec, T, q, checks: list[tuple[np.ndarray, float]], need: int, rng):
    """Sorted indices of up to ``need`` grasps whose collision primitives stay ``clearance`` off
    each point set of ``checks``, checked in a random order block by block (4 × ``need``, at most
    1,024) until enough are found — the first ``need`` clear ones of that order, whatever the block
    size; also the count rejected by each check (of those checked)."""
    block = min(1024, max(64, 4 * need))
    order = rng.permutation(len(T))
    found, lost = [], [0] * len(checks)
    for a in range(0, len(order), block):
        idx = order[a : a + block]
        for k, (points, clearance) in enumerate(checks):
            if len(points) == 0 or len(idx) == 0:
                continue
            n0 = len(idx)
            idx = idx[~primitive_near(spec, T[idx], q[idx], points, clearance).any(axis=1)]
            lost[k] += n0 - len(idx)
        found.append(idx)
        if sum(len(f) for f in found) >= need:
            break
    idx = np.sort(np.concatenate(found)[:need]) if found else np.zeros(0, int)
    return idx, lost


def placement_candidates(spec: GripperSpec, scene: SceneSpec, index: int, cfg, *, base_dir=None) -> tuple[GraspSet, dict]:
    """Up to ``cfg.placement_candidates`` grasps (object frame) for object ``index`` as it lies in
    ``scene``: sampled as its shared grasps are (antipodal for a parallel jaw, contact matching
    otherwise, its seeds on the surface that faces up from this table:
    ``ContactMatchingConfig.seed_up_min``), kept if the pre-grasp clears this scene's table and stays
    ``cfg.neighbour_clearance`` off the other objects' surfaces (a parallel jaw: and off its own
    object's), each with room for the collision check's ±``collision_shift`` shifts (kinematic
    checks only).

    Returns:
        (candidates, yields) with ``sampled``, ``table_clear``, ``candidates`` and the reasons of
        the losses under ``placement``.
    """
    from ._grasp_data import _eval_config, collision_surface, sample_candidates_many, table_clearance

    obj = scene.objects[index].object
    seed = placement_seed(cfg.seed, scene.id, index, obj.id, spec.name)
    rng = np.random.default_rng(seed)
    n = cfg.placement_candidates
    P = table_pose(scene, index)
    if is_parallel_jaw(spec):
        T, q = sample_antipodal(spec, visual_mesh(obj, base_dir), cfg.antipodal, seed=seed)
    else:  # seeds where the hand can come from: the table's up direction in the object's frame is P's third row;
        # one seed per grasp drawn (contact matching gives one grasp per seed), not the shared grasps' cap
        k = n * cfg.table_oversample
        pcfg = cfg.model_copy(update={"contact": cfg.contact.model_copy(update={"seeds": max(cfg.contact.seeds, k)})})
        T, q = sample_candidates_many(spec, [obj], pcfg, seeds=[seed], base_dir=base_dir, ups=[P[0, 2, :3]],
                                      n=k, pad_to=cfg.object_batch)[0]
    sampled = len(T)
    ecfg = _eval_config(cfg)
    tol, shift = ecfg.collision_tolerance + 1e-6, ecfg.collision_shift
    if len(T):
        # the collision check also shifts the gripper by ±shift along its base axes: the lowest point
        # then drops by shift × the largest |z| component of those axes over the table
        drop = shift * np.abs(np.einsum("j,njk->nk", P[0, 2, :3], T[:, :3, :3])).max(axis=1)
        clear = table_clearance(spec, T, q, P, cfg) - drop >= -tol
    else:
        clear = np.zeros(0, bool)
    T, q = T[clear], q[clear]
    checks = [(neighbour_points(scene, index, cfg.contact.clearance_points, rng, base_dir),
               max(cfg.neighbour_clearance, shift))]
    if is_parallel_jaw(spec) and cfg.antipodal.clearance is not None:  # a shift moves no primitive farther than shift
        own, _ = surface_samples(collision_surface(obj, base_dir), cfg.contact.clearance_points, rng)
        checks.insert(0, (own, max(cfg.antipodal.clearance, shift)))
    keep, lost = clear_of(spec, T, q, checks, n, rng)
    reasons = {"pregrasp_in_table": int(sampled - len(T)), "pregrasp_near_other_object": lost[-1]}
    if len(checks) == 2:
        reasons["pregrasp_in_object"] = lost[0]
    cand = GraspSet(spec.name, T[keep], q[keep], [obj.id] * len(keep), gripper_version=spec.version)
    return cand, {"sampled": sampled, "table_clear": int(len(T)), "candidates": len(cand),
                  "reasons": {"placement": {k: v for k, v in reasons.items() if v}}}


def placement_grasps(spec: GripperSpec, scene: SceneSpec, cfg, *, base_dir=None, progress=None) -> tuple[GraspSet, dict]:
    """Every object's placement candidates in ``scene``, impulse-tested (the object alone, as its
    shared grasps) where ``cfg.placement_impulse`` says so; the ones passed on in the scene frame,
    and the summed yields under ``placement_*`` keys (impulse reasons under
    ``reasons.placement_impulse``; without the test every candidate is passed on and
    ``placement_impulse_stable`` equals ``placement_candidates``)."""
    from kinflow.eval import impulse_test

    from ._grasp_data import _eval_config

    poses, dofs, ids = [], [], []
    y = {"placement_sampled": 0, "placement_table_clear": 0, "placement_candidates": 0,
         "placement_impulse_stable": 0, "reasons": {"placement": {}, "placement_impulse": {}}}
    if cfg.placement_candidates == 0 or spec.n_dofs == 0:
        return GraspSet(spec.name, np.zeros((0, 4, 4)), np.zeros((0, spec.n_dofs)), scene_id=scene.id), y
    from kinflow.core._dataset import merge_reasons

    for i, placed in enumerate(scene.objects):
        cand, cy = placement_candidates(spec, scene, i, cfg, base_dir=base_dir)
        for k in ("sampled", "table_clear", "candidates"):
            y[f"placement_{k}"] += cy[k]
        merge_reasons(y["reasons"], cy["reasons"])
        if len(cand) == 0:
            continue
        if cfg.placement_impulse:
            res = impulse_test(placed.object, spec, cand, _eval_config(cfg), backend=cfg.backend,
                               workers=cfg.workers, base_dir=base_dir, progress=progress)
            merge_reasons(y["reasons"], {"placement_impulse": res.counts()})
            ok = np.flatnonzero(res.success)
        else:
            ok = np.arange(len(cand))
        y["placement_impulse_stable"] += len(ok)
        T = placed.pose.matrix()
        poses.append(np.einsum("ij,njk->nik", T, cand.poses[ok]))
        dofs.append(cand.dofs[ok])
        ids += [placed.object.id] * len(ok)
    if not poses:
        return GraspSet(spec.name, np.zeros((0, 4, 4)), np.zeros((0, spec.n_dofs)), scene_id=scene.id), y
    return GraspSet(spec.name, np.concatenate(poses), np.concatenate(dofs), ids, gripper_version=spec.version,
                    scene_id=scene.id), y

"""The paper's evaluation protocol for a checkpoint over a dataset's scenes (its Table I).

Per scene and gripper: sample with the model (collision-aware guidance on) in rounds until
``target`` grasps pass the collision check (at most ``max_rounds`` rounds), lift-test the first
``target`` collision-free ones. Per gripper: success = held / lift-tested with a 95 % scene-level
bootstrap interval, NJD over the held grasps, the collision rate of everything sampled (before filtering)
and the raw rate (held / sampled).
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections import Counter
from pathlib import Path

import numpy as np

from kinflow.core import GraspSet, atomic_write_bytes


OCCUPIED = 3  # cloud points in the closing region that the table's "occupied" column counts a grasp from


def _sample_scene(net, tcfg, gripper: str, scene, cloud, *, target: int, batch: int, max_rounds: int, seed: int,
                  ecfg, backend: str, base_dir, guidance: bool = True, sampler: dict | None = None,
                  min_occupancy: int = 0):
    """Sampled grasps of one scene until ``target`` are collision-free (and, with ``min_occupancy``,
    hold that many cloud points in their closing region): (all sampled, each with its
    ``extra["closing_occupancy"]``, their collision results, indices of the first ``target`` that
    pass, how many collision-free ones the occupancy filter dropped)."""
    import jax

    from kinflow.core.train import assign_objects, closing_occupancy, make_sampler, to_grasp_set
    from kinflow.eval import collision_check

    sample = make_sampler(net, gripper, n=batch, flow=tcfg.flow, dummy=tcfg.dummy, collision_guidance=guidance,
                          table_height=scene.table.height if scene.table is not None else None, **(sampler or {}))
    pts = jax.numpy.asarray(cloud.points)
    sets, cols, occs, passes = [], [], [], []
    n_pass = 0
    table = scene.table.height if scene.table is not None else None
    for r in range(max_rounds):
        state = sample(pts, jax.random.PRNGKey(seed * 1000 + r))
        gs = assign_objects(to_grasp_set(gripper, state, scene_id=scene.id), cloud.points, cloud.object_index,
                            [o.object.id for o in scene.objects])
        col = collision_check(scene, gripper, gs, ecfg, backend=backend, base_dir=base_dir)
        occ = closing_occupancy(gs, cloud.points, table_height=table)
        ok = col.success & (occ >= min_occupancy)
        sets.append(gs)
        cols.append(col.success)
        occs.append(occ)
        passes.append(ok)
        n_pass += int(ok.sum())
        if n_pass >= target:
            break
    poses = np.concatenate([g.poses for g in sets])
    dofs = np.concatenate([g.dofs for g in sets])
    ids = [i for g in sets for i in g.object_ids]
    ok, good = np.concatenate(cols), np.concatenate(passes)
    all_gs = GraspSet(gripper, poses, dofs, ids, gripper_version=sets[0].gripper_version, scene_id=scene.id,
                      extra={"closing_occupancy": np.concatenate(occs)})
    return all_gs, ok, np.flatnonzero(good)[:target], int((ok & ~good).sum())


def run_benchmark(checkpoint: str | Path, data: str | Path, out: str | Path, *, grippers: list[str] | None = None,
                  split: str = "test", scenes: int | None = None, target: int = 100, batch: int = 100,
                  max_rounds: int = 5, seed: int = 0, quick: bool = False, backend: str = "cpu",
                  progress=None, all_scenes: bool = False, grasps_dir: str | Path | None = None,
                  steps: int = 20, method: str = "euler", guidance: float = 2.0, min_occupancy: int = 0,
                  collision_guidance: bool = True, contact_guidance: bool = True, contact_min: int | None = None,
                  contact_radius: float | None = None, contact_lr: float | None = None,
                  collision_lr: float | None = None, collision_rot_lr: float | None = None,
                  collision_joint_lr: float | None = None, collision_iters: int | None = None) -> dict:
    """Evaluate ``checkpoint`` on the ``split`` scenes of dataset ``data``; writes
    ``benchmark.json`` and ``benchmark.md`` into ``out`` and returns the JSON's content.

    As the paper's test set holds only objects with stable grasps, a scene whose dataset unit for a
    gripper holds no grasp (the generator found none: an object too wide for a jaw) is left out for
    that gripper and counted as ``ungraspable``; ``all_scenes`` keeps it. Scenes without grasp data
    for the gripper (a scenes-only folder) are all evaluated. With ``grasps_dir``, the lift-tested
    grasps of every scene are saved there (``{gripper}-{scene}.npz``, labels = held, the lift
    test's outcome in ``extra``). ``steps``, ``method``, ``guidance``: the sampler's integration steps,
    method (euler or heun) and classifier-free guidance weight (1 = off), as ``kinflow sample``'s.
    ``min_occupancy`` (0: off, the paper's protocol): a collision-free grasp is lift-tested only when
    its closing region holds at least that many points of the scene's cloud
    (:func:`kinflow.core.train.closing_occupancy`; the cloud alone decides, as on a robot), and the
    collision-free grasps it drops are counted (``empty_closing``). ``collision_guidance`` (on by
    default): the sampler's collision-aware guidance; off, the samples are only filtered by the
    collision check, as the reference does. ``contact_guidance`` (on by default; the reference has none): the sampler's
    contact guidance (grasps that would close on nothing are moved towards the object, see
    :func:`kinflow.core.train.make_sampler`); every collision-free grasp is still lift-tested.
    ``contact_min``, ``contact_radius`` (m), ``contact_lr`` (m per step; None: the gripper spec's
    ``contact_guidance``, else the sampler's defaults ``kinflow.core.train.CONTACT_MIN`` …): how the
    contact guidance decides that a grasp closes on too little (fewer than ``contact_min`` cloud
    points within ``contact_radius`` of its closing region) and how far it moves such a grasp per
    step; the ones given are recorded in the report's sampler, and each gripper's row records those
    it was sampled with (``contact_guidance``: the values and whether they came from an option, its
    spec or the defaults). ``collision_lr`` (m), ``collision_rot_lr`` (rad), ``collision_joint_lr``,
    ``collision_iters`` (None: the gripper spec's ``collision_guidance``, else the sampler's defaults,
    :func:`kinflow.core.train.collision_settings`): the collision guidance's gradient steps, recorded
    the same way (each row's ``collision_guidance``)."""
    from kinflow.core import Dataset, Layout, registry
    from kinflow.core.train import load_model
    from kinflow.eval import EvalConfig, lift_test, njd_of, success_rate

    contact = {k: v for k, v in (("contact_min", contact_min), ("contact_radius", contact_radius),
                                 ("contact_lr", contact_lr)) if v is not None}
    if any(not v > 0 for v in contact.values()):  # before anything is written
        raise ValueError(f"contact guidance: contact_min, contact_radius and contact_lr must be above 0 (got {contact})")
    avoid = {k: v for k, v in (("collision_lr", collision_lr), ("collision_rot_lr", collision_rot_lr),
                               ("collision_joint_lr", collision_joint_lr), ("collision_iters", collision_iters))
             if v is not None}
    if any(not v > 0 for v in avoid.values()):
        raise ValueError("collision guidance: collision_lr, collision_rot_lr, collision_joint_lr and collision_iters "
                         f"must be above 0 (got {avoid})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    net, tcfg, meta = load_model(checkpoint)
    ds = Dataset(data)
    base_dir = Layout(ds.root).scenes_dir
    names = [g for g in (grippers or [g for g in net.grippers if registry.get(g).n_dofs])]
    unknown = [g for g in names if g not in net.grippers]
    if unknown:
        raise ValueError(f"{checkpoint}: the model has no {unknown} (trained for {list(net.grippers)})")
    split_ids = ds.scene_ids(split)
    if not split_ids:
        raise ValueError(f"{data}: no scenes in split '{split}'")
    if method not in ("euler", "heun") or steps < 1:
        raise ValueError(f"sampler: method must be euler or heun and steps at least 1 (got {method!r}, {steps})")
    if min_occupancy < 0:
        raise ValueError(f"min_occupancy must be at least 0 (got {min_occupancy})")
    flow = {"steps": steps, "method": method, "guidance": guidance, "contact_guidance": contact_guidance, **contact,
            **avoid}
    sampler = {**flow, "min_occupancy": min_occupancy, "collision_guidance": collision_guidance}
    ecfg = EvalConfig.quick() if quick else EvalConfig()
    rows, per_scene = {}, []
    t_all = time.perf_counter()
    for g in names:
        spec = registry.get(g)
        yields = ds.manifest["yields"]
        ungraspable = [] if all_scenes else [s for s in split_ids if yields.get(f"{s}/{g}", {}).get("held", 1) == 0]
        graspable = [s for s in split_ids if s not in ungraspable]
        sids = graspable[: scenes or None]
        if sids and len(sids) < len(graspable):  # --scenes cut the split: count those passed over before the cut
            passed = set(split_ids[: split_ids.index(sids[-1])])
            ungraspable = [s for s in ungraspable if s in passed]
        if not sids:
            raise ValueError(f"{data}: no {split} scene has a grasp for {g} in its data ({len(ungraspable)} left out "
                             "as ungraspable; --all-scenes evaluates them anyway)")
        held_all, sampled, collided, tested, dofs_held, empty, occ_tested, occ_held = 0, 0, 0, 0, [], 0, 0, 0
        flags, groups, cflags, cgroups, outcomes = [], [], [], [], Counter()
        t0 = time.perf_counter()
        for k, sid in enumerate(sids):
            scene, cloud = ds.scene(sid), ds.cloud(sid)
            gs, ok, pick, dropped = _sample_scene(net, tcfg, g, scene, cloud, target=target, batch=batch,
                                                  max_rounds=max_rounds, seed=seed + k, ecfg=ecfg, backend=backend,
                                                  base_dir=base_dir, sampler=flow, min_occupancy=min_occupancy,
                                                  guidance=collision_guidance)
            empty += dropped
            sub = gs.subset(pick)
            lift = lift_test(scene, g, sub, ecfg, backend=backend, base_dir=base_dir) if len(sub) else None
            held = lift.success if lift is not None else np.zeros(0, bool)
            if grasps_dir is not None and lift is not None:
                Path(grasps_dir).mkdir(parents=True, exist_ok=True)
                GraspSet(g, sub.poses, sub.dofs, sub.object_ids, held.astype(np.int8), gripper_version=sub.gripper_version,
                         scene_id=sid, extra={"outcome_lift": lift.codes, "reason_lift": np.asarray(lift.reasons)}
                         ).save(Path(grasps_dir) / f"{g}-{sid}.npz")
            sampled += len(gs)
            collided += int((~ok).sum())
            tested += len(sub)
            held_all += int(held.sum())
            occ = sub.extra["closing_occupancy"] >= OCCUPIED  # lift-tested and closing on OCCUPIED cloud points
            occ_tested += int(occ.sum())
            occ_held += int((occ & held).sum())
            dofs_held.append(sub.dofs[held])
            flags.append(held)
            groups += [sid] * len(held)
            cflags.append(~ok)
            cgroups += [sid] * len(ok)
            counts = lift.counts() if lift is not None else {}
            outcomes.update(counts)
            per_scene.append({"gripper": g, "scene": sid, "sampled": len(gs), "collision_free": int(ok.sum()),
                              "empty_closing": dropped, "lift_tested": len(sub), "held": int(held.sum()),
                              "lift_outcomes": counts})
            if progress:
                progress(g, sid, per_scene[-1], len(names) * len(sids))
        # intervals by a scene-level (cluster) bootstrap: grasps of one scene are not independent
        sr = success_rate(np.concatenate(flags), groups=np.asarray(groups)) if tested else success_rate(np.zeros(0, bool))
        cr = success_rate(np.concatenate(cflags), groups=np.asarray(cgroups))
        d = np.concatenate(dofs_held) if dofs_held else np.zeros((0, spec.n_dofs))
        njd = float(njd_of(spec, d, np.ones(len(d), bool))) if len(d) >= 2 and spec.n_dofs else None
        rows[g] = {"scenes": len(sids), "ungraspable_skipped": len(ungraspable), "lift_tested": tested, "held": held_all, "success_rate": sr.rate,
                   **({"contact_guidance": _contact_of(spec, contact)} if contact_guidance and spec.contacts else {}),
                   **({"collision_guidance": _avoid_of(spec, avoid)} if collision_guidance else {}),
                   "success_ci95": [sr.low, sr.high], "raw_rate": held_all / max(sampled, 1), "sampled": sampled,
                   "collision_rate": cr.rate, "empty_closing": empty, "njd": njd if njd is None or np.isfinite(njd) else None,
                   "occupied": {"min_points": OCCUPIED, "lift_tested": occ_tested, "held": occ_held},
                   "lift_outcomes": dict(sorted(outcomes.items())), "seconds": time.perf_counter() - t0}
    report = {"checkpoint": str(checkpoint), "data": str(data), "split": split, "protocol": "quick" if quick else "reference",
              "target_collision_free": target, "batch": batch, "max_rounds": max_rounds, "seed": seed, "sampler": sampler,
              "backend": backend, "machine": f"{platform.machine()}, {os.cpu_count()} cores",
              "train_step": meta.get("step") if isinstance(meta, dict) else None,
              "seconds": time.perf_counter() - t_all, "grippers": rows, "scenes": per_scene}
    atomic_write_bytes(out / "benchmark.json", json.dumps(report, indent=1).encode())
    atomic_write_bytes(out / "benchmark.md", markdown(report).encode())
    return report


def _source(given: dict, fields: int, in_spec: bool) -> str:
    """Where a gripper's guidance settings came from: every one an option, the spec (some values
    at least), some options over the defaults, or the defaults."""
    return "option" if len(given) == fields else "spec" if in_spec else "option" if given else "default"


def _contact_of(spec, given: dict) -> dict:
    """The contact guidance a gripper was sampled with, and where each setting came from."""
    from kinflow.core.train import contact_settings

    n, radius, step = contact_settings(spec, **given)
    return {"min_points": n, "radius": radius, "step": step,
            "from": _source(given, 3, spec.contact_guidance is not None)}


def _avoid_of(spec, given: dict) -> dict:
    """The collision guidance a gripper was sampled with, and where its settings came from."""
    from kinflow.core.train import collision_settings

    step, rot, joint, iters = collision_settings(spec, **given)
    return {"step": step, "rot_step": rot, "joint_step": joint, "iters": iters,
            "from": _source(given, 4, spec.collision_guidance is not None)}


def markdown(report: dict) -> str:
    """The benchmark's table, as the paper's Table I plus the raw and collision rates, and the
    lift test's most frequent failure reasons per gripper (reports that record them)."""
    from kinflow.eval import top_reasons

    smp = report.get("sampler") or {"steps": 20, "method": "euler", "guidance": 2.0}
    occupancy = (f"; lift-tested only where at least {smp['min_occupancy']} cloud points lie in the closing region"
                 if smp.get("min_occupancy") else "")
    if smp.get("collision_guidance") is False:
        occupancy += "; no collision-aware guidance (the collision check alone filters)"
    if not smp.get("contact_guidance", False):  # reports from before it existed had none
        occupancy += "; no contact guidance"
    elif any(k in smp for k in ("contact_min", "contact_radius", "contact_lr")):  # the options given, only:
        # the others are each gripper's own (its spec's or the defaults; its row records them)
        where = " ".join(([f"to {smp['contact_min']} cloud points"] if "contact_min" in smp else [])
                         + ([f"within {1000 * smp['contact_radius']:g} mm"] if "contact_radius" in smp else []))
        step = f"{1000 * smp['contact_lr']:g} mm a step" if "contact_lr" in smp else ""
        occupancy += "; contact guidance " + ", ".join(p for p in (where, step) if p)
    given = [f"{label} {smp[k]:g}" for k, label in (("collision_lr", "step (m)"), ("collision_rot_lr", "rotation step (rad)"),
                                                    ("collision_joint_lr", "joint step"), ("collision_iters", "iterations"))
             if k in smp]
    if given and smp.get("collision_guidance") is not False:
        occupancy += "; collision guidance " + ", ".join(given)
    lines = [f"Checkpoint `{report['checkpoint']}` on `{report['data']}` ({'all scenes' if report['split'] is None else report['split'] + ' split'}, "
             f"{report['protocol']} protocol, {report['backend']} judge, sampler {smp['steps']} {smp['method']} steps "
             f"with guidance {smp['guidance']:g}{occupancy}, {report['machine']}, "
             f"{report['seconds'] / 60:.1f} min)", "",
             "| gripper | scenes | success (95 % CI) | NJD | raw rate | collisions before filtering | lift-tested | "
             f"held of those with ≥ {OCCUPIED} cloud points in the closing region |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]
    for g, r in report["grippers"].items():
        lo, hi = r["success_ci95"]
        njd = "–" if r["njd"] is None else f"{r['njd']:.3f}"
        skipped = f" (+{r['ungraspable_skipped']} ungraspable)" if r.get("ungraspable_skipped") else ""
        lines.append(f"| {g} | {r['scenes']}{skipped} | {100 * r['success_rate']:.1f} % ({100 * lo:.1f}–{100 * hi:.1f}) | {njd} | "
                     f"{100 * r['raw_rate']:.1f} % | {100 * r['collision_rate']:.1f} % | {r['lift_tested']} | "
                     f"{_occupied(r)} |")
    own = [(g, r["contact_guidance"]) for g, r in report["grippers"].items()
           if r.get("contact_guidance", {}).get("from") == "spec"]
    if own:
        lines += ["", "Contact guidance from the gripper's spec: " + "; ".join(
            f"{g} to {c['min_points']} cloud points within {1000 * c['radius']:g} mm, {1000 * c['step']:g} mm a step"
            for g, c in own) + "."]
    avoid = [(g, r["collision_guidance"]) for g, r in report["grippers"].items()
             if r.get("collision_guidance", {}).get("from") == "spec"]
    if avoid:
        lines += ["", "Collision guidance from the gripper's spec: " + "; ".join(
            f"{g} {c['iters']} steps of {1000 * c['step']:g} mm, {c['rot_step']:g} rad and {c['joint_step']:g} "
            "on the normalised joints" for g, c in avoid) + "."]
    lost = [(g, top_reasons(r["lift_outcomes"])) for g, r in report["grippers"].items() if r.get("lift_outcomes")]
    if any(top for _, top in lost):
        lines += ["", "Where the lift-tested grasps were lost (the judge's reasons, most frequent first):", ""]
        lines += [f"- {g}: " + ", ".join(f"{reason} {n}" for reason, n in top) for g, top in lost if top]
    return "\n".join(lines) + "\n"


def _occupied(row: dict) -> str:
    o = row.get("occupied")
    if not o or not o["lift_tested"]:
        return "–"
    return f"{o['held']} / {o['lift_tested']} ({100 * o['held'] / o['lift_tested']:.1f} %)"

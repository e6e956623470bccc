"""Why a hand's placement candidates fail the impulse test: for every candidate of the given scenes
(the placement search of ``kinflow datagen``, then the reference impulse test, the object alone in
zero gravity), close the hand once as the judge does and measure how far the object was pushed
while closing, the summed normal force of the fingers on it at the end of the close and how many
fingers touch it. Variants of the sampler or the judge (``--variant name:field=value,...``; fields
of ``GraspDataConfig``, ``contact.*`` of its contact matching, ``eval.*`` of the judge) report
their candidate and stable counts beside the default; a variant of the judge only (``eval.*``)
judges the default's own candidates and also counts the verdicts it flips. ``--lift`` also puts
the default's candidates in their scene (collision check, then the scene's lift test with table and
gravity, the evaluation protocol) and cross-tabulates the two verdicts: how many grasps the
zero-gravity test drops that the lift test holds.

Run: python benchmarks/hand_closing.py --data FOLDER [--gripper allegro] [--scenes 0,1]
     [--per-placement 32] [--variant offset5:contact.target_offset=0.005 ...] [--lift] [--no-probe]
FOLDER: a ``kinflow datagen`` output whose scenes/ holds the scene files.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

from kinflow.core import Pose, SceneSpec, registry  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig, to_scene  # noqa: E402
from kinflow.datagen._placement import placement_candidates  # noqa: E402
from kinflow.eval import EvalConfig, collision_check, impulse_test, lift_test  # noqa: E402
from kinflow.eval._probe import close_on  # noqa: E402


def _pose(M: np.ndarray) -> Pose:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(M[:3, :3], float).reshape(-1))
    return Pose(pos=tuple(float(x) for x in M[:3, 3]), quat_wxyz=tuple(float(x) for x in q))


def close_once(spec, obj, T_obj_base, q, ecfg, base_dir):
    """(object displacement while closing (m), summed finger normal force at the end (N), bodies
    touching): the judge's close probe from the grasp's own pose and DoFs."""
    p = close_on(spec, obj, _pose(np.linalg.inv(T_obj_base)), ecfg, q=q, base_dir=base_dir)
    return p.pushed, p.total_force, len(p.force)


def _config(base: dict, sets: dict) -> GraspDataConfig:
    c = json.loads(json.dumps(base))
    for k, v in sets.items():
        head, _, field = k.partition(".")
        if field:
            c.setdefault(head, {})[field] = v
        else:
            c[k] = v
    return GraspDataConfig(**c)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--gripper", default="allegro")
    ap.add_argument("--scenes", default="0,1", help="scene indices, comma-separated")
    ap.add_argument("--per-placement", type=int, default=32)
    ap.add_argument("--workers", type=int, default=None, help="judge processes (default: all cores)")
    ap.add_argument("--no-probe", action="store_true", help="skip the default's per-candidate close probe")
    ap.add_argument("--lift", action="store_true", help="also lift-test the default's candidates in their scene")
    ap.add_argument("--variant", nargs="*", default=[], help="name:field=value,field=value (values as JSON)")
    a = ap.parse_args()
    spec, root = registry.get(a.gripper), Path(a.data)
    scenes = [SceneSpec.load(root / "scenes" / f"scene_{int(i):06d}.json", root=root) for i in a.scenes.split(",")]
    made = root / "datagen.json"  # the folder's own recipe (its seed) where it has one
    base = json.loads(made.read_text())["config"] if made.is_file() else GraspDataConfig().model_dump(mode="json")
    base["placement_candidates"] = a.per_placement
    variants = {"default": {}}
    for v in a.variant:
        name, _, body = v.partition(":")
        variants[name] = {k: json.loads(x) for k, x in (kv.split("=", 1) for kv in body.split(",") if kv)}
    print(f"{a.gripper}, scenes {a.scenes} of {root}, {a.per_placement} placement candidates per object; {machine()}")
    rows = []
    print("| variant | candidates | impulse-stable | fail → held | held → fail | top losses | time |")
    print("|---|---:|---:|---:|---:|---|---:|")
    first: dict[tuple[int, int], np.ndarray] = {}  # the default's verdicts per (scene, object)
    cross = np.zeros((2, 2), int)  # impulse fail / held × lift fail / held, collision-free candidates
    n_free, lift_reasons = 0, {}
    for name, sets in variants.items():
        cfg = _config(base, sets)
        ecfg = EvalConfig(**cfg.eval)
        t0 = time.perf_counter()
        n_cand = n_ok = gained = lost = 0
        same = all(k.startswith("eval.") for k in sets)  # the default's candidates, judged otherwise
        losses: dict[str, int] = {}
        for s_i, scene in enumerate(scenes):
            for i, placed in enumerate(scene.objects):
                cand, _ = placement_candidates(spec, scene, i, cfg, base_dir=root / "scenes")
                if not len(cand):
                    continue
                res = impulse_test(placed.object, spec, cand, ecfg, base_dir=root / "scenes", workers=a.workers)
                n_cand += len(cand)
                n_ok += int(res.success.sum())
                ok = np.asarray(res.success, bool)
                if name == "default":
                    first[s_i, i] = ok
                elif same and (s_i, i) in first and len(first[s_i, i]) == len(ok):
                    gained += int((ok & ~first[s_i, i]).sum())
                    lost += int((~ok & first[s_i, i]).sum())
                for r, c in res.counts().items():
                    if r != "held":
                        losses[r] = losses.get(r, 0) + c
                if name == "default" and a.lift:
                    gs = to_scene(scene, {placed.object.id: cand})
                    free = np.flatnonzero(collision_check(scene, spec, gs, ecfg, workers=a.workers,
                                                          base_dir=root / "scenes").success)
                    n_free += len(free)
                    if len(free):
                        lr = lift_test(scene, spec, gs.subset(free), ecfg, workers=a.workers, base_dir=root / "scenes")
                        np.add.at(cross, (ok[free].astype(int), np.asarray(lr.success, bool).astype(int)), 1)
                        for r, c in lr.counts().items():
                            lift_reasons[r] = lift_reasons.get(r, 0) + c
                if name == "default" and not a.no_probe:
                    for k in range(len(cand)):
                        d, f, n = close_once(spec, placed.object, cand.poses[k], cand.dofs[k], ecfg, root / "scenes")
                        rows.append((res.reasons[k], d, f, n))
        top = ", ".join(f"{r} {c}" for r, c in sorted(losses.items(), key=lambda x: -x[1])[:3])
        flips = (f"{gained} | {lost}" if name != "default" and same else "– | –")
        print(f"| {name} | {n_cand} | {n_ok} | {flips} | {top} | {time.perf_counter() - t0:.0f} s |", flush=True)
    if a.lift:
        print(f"\nThe default's candidates in their scene: {n_free} collision-free, lift-tested "
              f"(top outcomes {', '.join(f'{r} {c}' for r, c in sorted(lift_reasons.items(), key=lambda x: -x[1])[:3])}):\n")
        print("| zero-gravity impulse test | lift test: dropped | lift test: held |")
        print("|---|---:|---:|")
        for k, label in ((1, "held"), (0, "failed")):
            print(f"| {label} | {cross[k, 0]} | {cross[k, 1]} |")
    if not rows:
        return
    print("\nThe default's candidates after one close (medians):\n")
    print("| impulse outcome | grasps | object pushed while closing | finger normal force on it | bodies touching |")
    print("|---|---:|---:|---:|---:|")
    groups: dict[str, list] = {}
    for r, d, f, n in rows:
        key = "held" if r == "held" else "lost_contact_impulse_*" if r.startswith("lost_contact") else r
        groups.setdefault(key, []).append((d, f, n))
    for key, g in sorted(groups.items(), key=lambda x: -len(x[1])):
        d, f, n = (np.median([x[j] for x in g]) for j in range(3))
        print(f"| {key} | {len(g)} | {1000 * d:.0f} mm | {f:.1f} N | {n:.0f} |")


if __name__ == "__main__":
    main()

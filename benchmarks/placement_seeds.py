"""A hand's placement search with its contact-matching seeds anywhere on the object against seeds
only on the surface facing up from the scene's table (``ContactMatchingConfig.seed_up_min``): how
many sampled grasps clear the table and how many candidates pass the neighbour checks, summed over
every object of the given scenes. Kinematic checks only (no simulation).

Run: python benchmarks/placement_seeds.py --data FOLDER [--gripper allegro] [--scenes 0,1]
     [--up-min -1 0.5 0.8] [--per-placement 32]
FOLDER: a kinflow dataset (or `kinflow datagen` output) whose scenes/ holds the scene files.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

from kinflow.core import SceneSpec, registry  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig  # noqa: E402
from kinflow.datagen._placement import placement_candidates  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--gripper", default="allegro")
    ap.add_argument("--scenes", default="0,1", help="scene indices, comma-separated")
    ap.add_argument("--up-min", type=float, nargs="+", default=[-1.0, 0.5, 0.8])
    ap.add_argument("--per-placement", type=int, default=32)
    a = ap.parse_args()
    spec, root = registry.get(a.gripper), Path(a.data)
    scenes = [SceneSpec.load(root / "scenes" / f"scene_{int(i):06d}.json", root=root) for i in a.scenes.split(",")]
    print(f"{a.gripper}, scenes {a.scenes} of {root}, {a.per_placement} candidates per object; {machine()}")
    print("| seed_up_min | sampled | clear of the table | candidates | time |")
    print("|---:|---:|---:|---:|---:|")
    base = GraspDataConfig(placement_candidates=a.per_placement)
    for up in a.up_min:
        cfg = base.model_copy(update={"contact": base.contact.model_copy(update={"seed_up_min": up})})
        tot, t0 = {"sampled": 0, "table_clear": 0, "candidates": 0}, time.perf_counter()
        for sc in scenes:
            for i in range(len(sc.objects)):
                _, y = placement_candidates(spec, sc, i, cfg, base_dir=root / "scenes")
                for k in tot:
                    tot[k] += y[k]
        print(f"| {up:g} | {tot['sampled']} | {tot['table_clear']} | {tot['candidates']} | {time.perf_counter() - t0:.0f} s |")


if __name__ == "__main__":
    main()

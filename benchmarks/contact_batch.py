"""Contact matching for many objects: one optimiser call per object against several objects per call.

Run (CPU; on a GPU machine the same command with more objects, e.g. ``--objects 32 --batch 16``):
    uv run python benchmarks/contact_batch.py --gripper dexee --objects 4 --seeds 64 --batch 4

Procedural objects (``procedural_objects(N, seed=0)``), the default ``GraspDataConfig`` with
``--seeds`` contact-matching seeds per object, the whole sampling step of a work unit (surface
samples, targets, optimiser, clearance). Baseline, in the same process: each object in its own
call (``object_batch`` 1, what datagen does on a CPU). The other arm: ``--batch`` objects per call
(the last call padded). Both arms are compiled before timing and run in interleaved rounds; the
script prints their times, the ratio and whether every object got the same number of candidates
(the grasps themselves differ at float rounding between the two call shapes).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402
from kinflow.core import registry  # noqa: E402
from kinflow.datagen import procedural_objects  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates_many  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gripper", default="dexee")
    ap.add_argument("--objects", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=64, help="contact-matching seeds (= candidates) per object")
    ap.add_argument("--batch", type=int, default=4, help="objects per call in the batched arm")
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args()
    spec = registry.get(a.gripper)
    objs = procedural_objects(a.objects, seed=0)
    base = GraspDataConfig()
    cfg = base.model_copy(update={"candidates_per_object": a.seeds,
                                  "contact": base.contact.model_copy(update={"seeds": a.seeds})})
    seeds = list(range(len(objs)))

    def run(batch: int):
        out = []
        for i in range(0, len(objs), batch):
            out += sample_candidates_many(spec, objs[i : i + batch], cfg, seeds=seeds[i : i + batch], pad_to=batch)
        return out

    arms = {"one object per call": 1, f"{a.batch} objects per call": a.batch}
    for b in arms.values():  # compile both shapes
        run(b)
    times = {k: [] for k in arms}
    counts = {}
    for _ in range(a.repeats):
        for name, b in arms.items():
            t = time.perf_counter()
            got = run(b)
            times[name].append(time.perf_counter() - t)
            counts[name] = [len(T) for T, _ in got]
    (n1, t1), (nb, tb) = ((k, float(np.median(v))) for k, v in times.items())
    total = sum(counts[n1])
    print(f"# contact matching — {machine()}; {a.gripper}, {len(objs)} objects × {a.seeds} seeds, {a.repeats} rounds")
    print(f"{n1} (baseline) {t1:.2f} s ({total / t1:.1f} candidates/s)   {nb} {tb:.2f} s "
          f"({sum(counts[nb]) / tb:.1f} candidates/s)   {t1 / tb:.2f}x   same candidate counts: {counts[n1] == counts[nb]}")


if __name__ == "__main__":
    main()

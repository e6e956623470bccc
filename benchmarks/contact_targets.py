"""Contact-matching quality per target setting: candidates and impulse-stable grasps per gripper.

Run (2-core CPU, about a minute per gripper and setting):
    uv run python benchmarks/contact_targets.py --grippers shadow,dexee --object-set 0 \\
        --settings '{"targets": "region"}' '{"targets": "projected"}'

Each setting overrides ``ContactMatchingConfig`` fields; every object unit runs as data generation
does (contact matching, the clearance step, the reference impulse test on CPU MuJoCo, no table),
64 seeds per object on ``procedural_objects(4, seed=OBJECT_SET)``. The first setting is the
baseline of the printed ratios.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402
from kinflow.core import registry  # noqa: E402
from kinflow.datagen import procedural_objects  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig, object_unit  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grippers", default="shadow,dexee")
    ap.add_argument("--object-set", type=int, default=0, help="seed of procedural_objects(4, seed=...)")
    ap.add_argument("--seeds", type=int, default=64, help="contact-matching seeds (= candidates) per object")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--settings", nargs="+", default=['{"targets": "region"}', '{"targets": "projected"}'])
    a = ap.parse_args()
    print(machine())
    objs = procedural_objects(4, seed=a.object_set)
    settings = [json.loads(s) for s in a.settings]
    for g in a.grippers.split(","):
        spec = registry.get(g)
        base = None
        for over in settings:
            cfg = GraspDataConfig(candidates_per_object=a.seeds, table_oversample=1, workers=a.workers,
                                  contact=GraspDataConfig().contact.model_copy(update={"seeds": a.seeds, **over}))
            tot, per, t0 = {"candidates": 0, "impulse_stable": 0}, [], time.perf_counter()
            for o in objs:
                _, y = object_unit(spec, o, cfg)
                per.append(f"{o.id}:{y['candidates']}/{y['impulse_stable']}")
                for k in tot:
                    tot[k] += y[k]
            base = base or tot
            ratio = tot["impulse_stable"] / base["impulse_stable"] if base["impulse_stable"] else float("nan")
            print(f"{g:8s} {json.dumps(over):45s} candidates {tot['candidates']:4d}  stable {tot['impulse_stable']:4d} "
                  f"({ratio:.2f}× the first setting)  {' '.join(per)}  {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()

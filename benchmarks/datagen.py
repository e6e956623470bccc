"""Validated grasps per second, per gripper and stage: sampling (antipodal or contact matching) and the
zero-gravity impulse test, on procedural objects, judged by CPU MuJoCo, MJX or MuJoCo Warp.

Run (GPU machine, e.g. one H100 80 GB):
    python benchmarks/datagen.py --backend mjx,warp --grippers dexee,allegro,shadow,franka --objects 4 --candidates 2048
Run (CPU smoke run):
    uv run python benchmarks/datagen.py --backend cpu --grippers dexee --objects 1 --candidates 32 --quick

Per gripper, the first object pays the compilations (the sampler once per gripper; the MJX
impulse program once per object world and batch size, Warp's kernels once); the same object is then sampled again with
another seed and judged again, and that second pass is the steady-state figure. "Validated/s" is
impulse-stable grasps ÷ (sampling + impulse time) of the steady pass. The baseline printed beside
it is the same stages on the CPU backend when ``cpu`` is among the backends.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import judge_backends, machine, solver_caps  # noqa: E402
from kinflow.core import GraspSet, registry  # noqa: E402
from kinflow.datagen import procedural_objects  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates  # noqa: E402
from kinflow.eval import EvalConfig, impulse_test  # noqa: E402

KINDS = ("box", "cylinder", "sphere", "capsule")


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def _profiled(fn, top: int = 25):
    """``fn()`` under cProfile; prints the ``top`` entries by cumulative time."""
    import cProfile
    import pstats

    pr = cProfile.Profile()
    pr.enable()
    try:
        return fn()
    finally:
        pr.disable()
        pstats.Stats(pr).sort_stats("cumulative").print_stats(top)


def run_gripper(name: str, objects, cfg: GraspDataConfig, ecfg: EvalConfig, backend: str, workers: int | None,
                profile: bool = False) -> list[dict]:
    spec = registry.get(name)
    rows = []
    for k, obj in enumerate(objects):
        for rep, seed in enumerate((k, 1000 + k)):
            sample = lambda: sample_candidates(spec, obj, cfg, seed=seed)  # noqa: E731
            (T, q), ts = _timed(lambda: _profiled(sample) if profile and rep == 1 and k == 0 else sample())
            cand = GraspSet(spec.name, T, q, [obj.id] * len(T))
            print(f"{name:8s} {obj.id:26s} sampled {len(cand)} candidates in {ts:.1f} s; impulse test ...", flush=True)
            if len(cand):
                res, ti = _timed(lambda: impulse_test(obj, spec, cand, ecfg, backend=backend, workers=workers))
                stable = int(res.success.sum())
            else:
                ti, stable = 0.0, 0
            rows.append(dict(gripper=name, object=obj.id, pass_=("first" if rep == 0 else "steady"),
                             candidates=len(cand), stable=stable, sample_s=ts, impulse_s=ti))
            r = rows[-1]
            print(f"{name:8s} {obj.id:26s} {r['pass_']:6s} cand {len(cand):5d} stable {stable:5d}  "
                  f"sample {ts:7.2f} s ({len(cand) / max(ts, 1e-9):8.1f}/s)  impulse {ti:7.2f} s "
                  f"({len(cand) / max(ti, 1e-9):8.1f}/s)  validated {stable / max(ts + ti, 1e-9):7.1f}/s", flush=True)
    return rows


def summary(rows: list[dict]) -> dict:
    out = {}
    for g in dict.fromkeys(r["gripper"] for r in rows):
        st = [r for r in rows if r["gripper"] == g and r["pass_"] == "steady"]
        allr = [r for r in rows if r["gripper"] == g]
        c, s = sum(r["candidates"] for r in st), sum(r["stable"] for r in st)
        ts, ti = sum(r["sample_s"] for r in st), sum(r["impulse_s"] for r in st)
        tot = sum(r["sample_s"] + r["impulse_s"] for r in allr)
        out[g] = dict(candidates=c, stable=s, sample_per_s=c / max(ts, 1e-9), impulse_per_s=c / max(ti, 1e-9),
                      validated_per_s=s / max(ts + ti, 1e-9),
                      validated_per_s_with_compile=sum(r["stable"] for r in allr) / max(tot, 1e-9))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu",
                    help="comma-separated judges of cpu, mjx, warp ('both': cpu,mjx); ratios against cpu when it runs")
    ap.add_argument("--grippers", default="dexee,allegro,shadow")
    ap.add_argument("--objects", type=int, default=4, help="procedural primitive objects (box, cylinder, sphere, capsule)")
    ap.add_argument("--candidates", type=int, default=512, help="candidates per object (contact-matching seeds)")
    ap.add_argument("--quick", action="store_true", help="EvalConfig.quick() step counts (not the reference)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--mjx-solver", default=None, help="ITERATIONS/LS_ITERATIONS caps for MJX (default: the config's)")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of each gripper's first steady sampling pass")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    print(machine())
    objs = procedural_objects(a.objects, seed=0, kinds=KINDS)
    base = GraspDataConfig()
    cfg = base.model_copy(update={"candidates_per_object": a.candidates,
                                  "contact": base.contact.model_copy(update={"seeds": a.candidates})})
    ecfg = EvalConfig.quick() if a.quick else EvalConfig()
    if a.mjx_solver:
        ((it, ls),) = solver_caps(a.mjx_solver)
        ecfg = ecfg.model_copy(update={"mjx_iterations": it, "mjx_ls_iterations": ls})
    backends = judge_backends(ap, a.backend)
    result = {"machine": machine(), "args": vars(a)}
    for b in backends:
        rows = []
        for g in a.grippers.split(","):
            rows += run_gripper(g, objs, cfg, ecfg, b, a.workers, a.profile)
        result[b] = {"rows": rows, "summary": summary(rows)}
        print(f"\n[{b}] steady state per gripper:")
        for g, s in result[b]["summary"].items():
            print(f"  {g:8s} candidates {s['candidates']:6d} stable {s['stable']:5d}  sampling {s['sample_per_s']:9.1f}/s  "
                  f"impulse {s['impulse_per_s']:8.1f}/s  validated {s['validated_per_s']:7.1f}/s "
                  f"(with compilation {s['validated_per_s_with_compile']:6.1f}/s)")
    for other in [b for b in backends if b != "cpu" and "cpu" in backends]:
        print(f"\n{other} ÷ cpu, steady state:")
        for g, m in result[other]["summary"].items():
            c = result["cpu"]["summary"][g]
            ratio = lambda k: f"{m[k] / c[k]:.2f}×" if c[k] else "–"  # noqa: E731
            print(f"  {g:8s} sampling {ratio('sample_per_s')}  impulse {ratio('impulse_per_s')}  "
                  f"validated {ratio('validated_per_s')}")
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

"""A benchmark's per-scene sampler: a program traced and compiled for every scene (the baseline,
as before samplers of the same settings shared one) against the one program reused, in one process.

Run: python benchmarks/sampler_programs.py [--gripper dexee] [--scenes 3] [--grasps 100] [--small]
Each "scene" is a synthetic cloud with its own table height; the time is make_sampler plus its
first call (tracing, compiling, one sampling), as a benchmark's first round of a scene pays it.
JAX's persistent compilation cache is off, so the baseline compiles for real.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

import kinflow.core.train._sample as S  # noqa: E402
from kinflow.core.model import FlowNetConfig  # noqa: E402
from kinflow.core.train import TrainConfig, build_model, make_sampler  # noqa: E402


def first_calls(net, cfg, gripper, clouds, grasps, fresh: bool):
    out = []
    for k, (pts, table) in enumerate(clouds):
        if fresh:
            S._PROGRAMS.clear()  # the baseline: nothing reused from the scene before
        t = time.perf_counter()
        sample = make_sampler(net, gripper, n=grasps, flow=cfg.flow, table_height=table)
        state = sample(pts, jax.random.PRNGKey(k))
        jax.block_until_ready(state.p)
        out.append(time.perf_counter() - t)
    return out, np.asarray(state.p)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gripper", default="dexee")
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--grasps", type=int, default=100)
    ap.add_argument("--points", type=int, default=2048)
    ap.add_argument("--small", action="store_true", help="FlowNetConfig.small() (the hands' CPU models; default tiny)")
    args = ap.parse_args()
    model = FlowNetConfig.small() if args.small else FlowNetConfig.tiny(n_points=args.points)
    cfg = TrainConfig(dataset="-", model=model)
    net = build_model(cfg, sorted([args.gripper, cfg.dummy]))
    rng = np.random.default_rng(0)
    clouds = [(jax.numpy.asarray(rng.normal(size=(args.points, 3)).astype(np.float32) * 0.05), float(h))
              for h in np.linspace(0.0, 0.02, args.scenes)]
    base, p_base = first_calls(net, cfg, args.gripper, clouds, args.grasps, fresh=True)
    S._PROGRAMS.clear()
    reuse, p_reuse = first_calls(net, cfg, args.gripper, clouds, args.grasps, fresh=False)
    print(f"# {machine()}; {args.gripper}, {'small' if args.small else 'tiny'} model, {args.grasps} grasps, "
          f"{args.points} points")
    print("| scene | a program per scene | one program reused | ratio |")
    print("|---:|---:|---:|---:|")
    for k, (b, r) in enumerate(zip(base, reuse)):
        print(f"| {k} | {b:.1f} s | {r:.1f} s | {b / r:.1f}× |")
    print(f"| all | {sum(base):.1f} s | {sum(reuse):.1f} s | {sum(base) / sum(reuse):.1f}× |")
    print(f"last scene's samples equal: {bool(np.array_equal(p_base, p_reuse))}")


if __name__ == "__main__":
    main()

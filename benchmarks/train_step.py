"""Training-step time and peak memory at S scenes × G grasps (all grippers + the dummy), and 20-step
sampling time for 100 grasps of one gripper, with the default (reference-size) model.

Run: python benchmarks/train_step.py [--grasps 128] [--points 15000] [--tiny]
The reference implementation's published figures on one H100 80GB are printed beside ours as ratios:
training step 0.71 s and 76.4 GB, 20-step sampling of 100 Shadow grasps 4.22 s, compile 277 s.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

from kinflow.core import registry  # noqa: E402
from kinflow.core.model import FlowNetConfig  # noqa: E402
from kinflow.core.train import TrainConfig, build_model, make_sampler, optimizer  # noqa: E402
from kinflow.core.train._trainer import make_step  # noqa: E402

REF = {"step_s": 0.71, "step_gb": 76.4, "sample_s": 4.22, "compile_s": 277.0}


def synthetic_batch(names, grasps, points, rng):
    pts = rng.normal(size=(len(names), points, 3)).astype(np.float32) * 0.1
    groups = {}
    for i, n in enumerate(names):
        spec = registry.get(n)
        T = np.tile(np.eye(4, dtype=np.float32), (1, grasps, 1, 1))
        q, _ = np.linalg.qr(rng.normal(size=(grasps, 3, 3)))
        T[0, :, :3, :3] = q
        T[0, :, :3, 3] = rng.normal(size=(grasps, 3)) * 0.1
        d = rng.uniform(spec.lower, spec.upper, (1, grasps, spec.n_dofs)).astype(np.float32) if spec.n_dofs else np.zeros((1, grasps, 0), np.float32)
        groups[n] = (np.array([i], np.int32), T, d)
    return {"points": jnp.asarray(pts), "grippers": {k: tuple(jnp.asarray(a) for a in v) for k, v in groups.items()}}


def peak_gb():
    try:
        s = jax.devices()[0].memory_stats() or {}
        return s.get("peak_bytes_in_use", 0) / 2**30
    except Exception:
        return float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grasps", type=int, default=128)
    ap.add_argument("--points", type=int, default=15_000)
    ap.add_argument("--tiny", action="store_true", help="tiny model (CPU smoke run)")
    ap.add_argument("--sample-gripper", default="shadow")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sample-only", action="store_true", help="skip the training step (random weights)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    names = [n for n in ("franka", "viperx", "dexee", "allegro", "shadow") if n in registry]
    model = FlowNetConfig.tiny(n_points=args.points) if args.tiny else FlowNetConfig(n_points=args.points)
    cfg = TrainConfig(dataset=".", model=model, grasps_per_scene=args.grasps)
    net = build_model(cfg, names + ["dummy"])
    params, static = eqx.partition(net, eqx.is_inexact_array)
    n_params = sum(x.size for x in jax.tree.leaves(params))
    print(f"model: {'tiny' if args.tiny else 'default'}, {n_params / 1e6:.2f} M parameters; batch {len(names)} scenes × {args.grasps} grasps + dummy")
    tx, _ = optimizer(cfg)
    opt = tx.init(params)
    step = make_step(cfg, tx, static)
    rng = np.random.default_rng(0)
    batch = synthetic_batch(names, args.grasps, args.points, rng)
    batch["grippers"]["dummy"] = (batch["grippers"][names[-1]][0], batch["grippers"][names[-1]][1],
                                  jnp.zeros((1, args.grasps, 0), jnp.float32))
    key = jax.random.PRNGKey(0)
    if args.sample_only:
        return sample(eqx.combine(params, static), cfg, batch, args, key)
    t0 = time.perf_counter()
    out = step(params, opt, batch, key)
    jax.block_until_ready(out[2])
    compile_s = time.perf_counter() - t0
    times = []
    p, o = params, opt
    for i in range(args.repeats):
        t0 = time.perf_counter()
        p, o, loss, *_ = step(p, o, batch, jax.random.fold_in(key, i))
        jax.block_until_ready(loss)
        times.append(time.perf_counter() - t0)
    step_s = float(np.median(times))
    gb = peak_gb()
    print(f"train step: {step_s:.3f} s (ratio to reference {REF['step_s'] / step_s:.2f}x faster), "
          f"peak {gb:.1f} GB (reference {REF['step_gb']} GB: {REF['step_gb'] / max(gb, 1e-9):.1f}x less), "
          f"first call incl. compile {compile_s:.0f} s (reference {REF['compile_s']:.0f} s)")
    sample(eqx.combine(p, static), cfg, batch, args, key)


def sample(net, cfg, batch, args, key):
    """20-step sampling of 100 grasps of one gripper, without and with collision guidance."""
    g = args.sample_gripper
    pts = batch["points"][0]
    for cg in (False, True):
        sampler = make_sampler(net, g, n=100, flow=cfg.flow, steps=20, collision_guidance=cg)
        t0 = time.perf_counter()
        jax.block_until_ready(sampler(pts, key).p)
        c = time.perf_counter() - t0
        ts = []
        for i in range(args.repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(sampler(pts, jax.random.fold_in(key, i)).p)
            ts.append(time.perf_counter() - t0)
        s = float(np.median(ts))
        print(f"sampling 100 {g} grasps, 20 steps + guidance{' + collision guidance' if cg else ''}: {s:.3f} s "
              f"(reference {REF['sample_s']} s: {REF['sample_s'] / s:.1f}x faster; first call {c:.0f} s)")


if __name__ == "__main__":
    main()

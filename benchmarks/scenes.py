"""Scene generation, point clouds and farthest-point sampling speed (not a test).

Run on a CPU:
    uv run python benchmarks/scenes.py [--scenes 10] [--clouds 3]
FPS alone (e.g. on a GPU, where only JAX is needed):
    python benchmarks/scenes.py --fps-only [--points 250000] [--batch 8]
Each figure is printed with a baseline measured in the same process: scenes against the reference
protocol (dt 1 ms, 900 steps per drop, 5,000 settle steps), clouds against the reference camera
set-up (10 Fibonacci views, 2 mm voxels), ray casting against MuJoCo's mj_multiRay, the fast CPU FPS
against the textbook NumPy loop.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine

FPS_FILE = Path(__file__).parents[1] / "packages/kinflow-datagen/src/kinflow/datagen/_fps.py"


def _fps_module():
    try:
        from kinflow.datagen import _fps

        return _fps
    except ImportError:  # a machine with JAX but without kinflow's dependencies
        spec = importlib.util.spec_from_file_location("kinflow_fps", FPS_FILE)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod


def _timed(fn, repeats: int = 1):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_fps(points: np.ndarray, n: int, batch: int, cpu_paths: bool) -> None:
    import jax
    import jax.numpy as jnp

    fps = _fps_module()
    dev = jax.devices()[0]
    print(f"\n## FPS {len(points):,} -> {n:,} points  (jax device: {getattr(dev, 'device_kind', dev.platform)})")
    pj = jnp.asarray(points)
    f = jax.jit(lambda p: fps.farthest_point_sampling(p, n))
    t_compile, _ = _timed(lambda: f(pj).block_until_ready())
    t_jax, idx_jax = _timed(lambda: f(pj).block_until_ready(), 3)
    print(f"jax single        {t_jax * 1e3:9.1f} ms   (first call incl. compile {t_compile:.1f} s)")
    if batch > 1:
        pb = jnp.stack([pj] * batch)
        fb = jax.jit(jax.vmap(lambda p: fps.farthest_point_sampling(p, n)))
        fb(pb).block_until_ready()
        t_b, _ = _timed(lambda: fb(pb).block_until_ready(), 3)
        print(f"jax vmap x{batch:<3d}     {t_b * 1e3:9.1f} ms   = {t_b / batch * 1e3:.1f} ms per cloud")
    if cpu_paths:
        fps.farthest_point_sampling_cpu(points[:100], 10)  # warm-up: imports scipy's k-d tree
        t_cpu, idx_cpu = _timed(lambda: fps.farthest_point_sampling_cpu(points, n))
        k = min(n, 1000)
        t_ref_k, _ = _timed(lambda: fps.farthest_point_sampling_reference(points, k))
        t_ref = t_ref_k * (n - 1) / (k - 1)  # the loop's cost is the same every step
        same = np.mean(np.asarray(idx_jax) == idx_cpu)
        print(f"cpu fast path     {t_cpu * 1e3:9.1f} ms")
        print(f"numpy reference   {t_ref * 1e3:9.1f} ms   (timed for {k} points, scaled by {(n - 1) / (k - 1):.1f})")
        print(f"ratio: fast CPU path {t_ref / t_cpu:.1f}x the NumPy loop, {t_jax / t_cpu:.1f}x JAX on this device; "
              f"same indices as JAX: {same:.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--clouds", type=int, default=3)
    ap.add_argument("--fps-only", action="store_true")
    ap.add_argument("--points", type=int, default=250_000, help="cloud size for --fps-only")
    ap.add_argument("--n", type=int, default=15_000)
    ap.add_argument("--batch", type=int, default=1)
    args = ap.parse_args()
    print(f"# benchmarks/scenes.py  {time.strftime('%Y-%m-%d %H:%M')}  {machine()}")
    if args.fps_only:
        rng = np.random.default_rng(0)
        p = rng.uniform(-0.225, 0.225, (args.points, 3)).astype(np.float32)
        p[: args.points // 2, 2] = 0.0  # half on the table plane, half in the volume above
        p[args.points // 2:, 2] = np.abs(p[args.points // 2:, 2])
        bench_fps(p, args.n, args.batch, cpu_paths=args.batch == 1 and args.points <= 300_000)
        return

    import mujoco
    from kinflow.datagen import (
        CloudConfig,
        SceneConfig,
        SceneGeometry,
        generate_scene,
        procedural_objects,
        scene_point_cloud,
    )
    from kinflow.eval import scene_model

    lib = procedural_objects()
    print("\n## scenes (procedural objects, 1-7 per scene, MuJoCo, one process)")
    t, scenes = _timed(lambda: [generate_scene(lib, s) for s in range(args.scenes)])
    steps = sum(s.provenance["sim_steps"] for s in scenes)
    kept = sum(len(s.objects) for s in scenes)
    removed = sum(len(s.removed) for s in scenes)
    print(f"kinflow      {args.scenes / t:6.2f} scenes/s  ({t / args.scenes * 1e3:.0f} ms each, {steps / args.scenes:.0f} "
          f"steps of 2 ms, {kept} objects kept, {removed} removed)")
    ref_cfg = SceneConfig(timestep=0.001, release_steps=900, max_settle_steps=5000, rest_checks=10**6)
    m = max(1, min(3, args.scenes))
    t_ref, _ = _timed(lambda: [generate_scene(lib, s, ref_cfg) for s in range(m)])
    print(f"reference protocol {m / t_ref:6.2f} scenes/s  (dt 1 ms, 900 steps per drop + 5,000 settle steps)")
    print(f"ratio: {t_ref / m / (t / args.scenes):.1f}x")

    print("\n## point clouds (ray casting, crop, voxels, FPS to 15,000 on the CPU)")
    sel = scenes[: args.clouds]
    cfg = CloudConfig()
    t_c, _ = _timed(lambda: [scene_point_cloud(s, cfg) for s in sel])
    print(f"kinflow default    {len(sel) / t_c:6.3f} clouds/s  ({t_c / len(sel):.2f} s each: 4 views 480x480, 1 mm voxels)")
    ref = CloudConfig(views="fibonacci", voxel_size=0.002, target_height=0.0)
    t_r, _ = _timed(lambda: [scene_point_cloud(s, ref) for s in sel])
    print(f"reference set-up   {len(sel) / t_r:6.3f} clouds/s  ({t_r / len(sel):.2f} s each: 10 views 480x480, 2 mm voxels)")
    raw_cfg = CloudConfig(n_points=None)
    t_raw, raws = _timed(lambda: [scene_point_cloud(s, raw_cfg) for s in sel])
    print(f"  of which rays + crop + voxels {t_raw / len(sel):.2f} s, FPS {(t_c - t_raw) / len(sel):.2f} s "
          f"(raw clouds of {np.mean([len(r) for r in raws]):,.0f} points)")

    print("\n## ray casting, one 480x480 view")
    s = sel[0]
    cam = cfg.cameras()[0]
    origin, dirs, _ = cam.rays()
    geo = SceneGeometry.from_scene(s)
    t_e, _ = _timed(lambda: geo.cast(origin, dirs), 3)
    model, _ = scene_model(s)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    gid, dist = np.zeros(len(dirs), np.int32), np.zeros(len(dirs))
    vec = np.ascontiguousarray(dirs).ravel()
    t_m, _ = _timed(lambda: mujoco.mj_multiRay(model, data, origin, vec, None, 1, -1, gid, dist, None, len(dirs), 10.0), 3)
    print(f"trimesh/Embree (visual meshes, normals) {len(dirs) / t_e / 1e6:5.2f} M rays/s; "
          f"mujoco.mj_multiRay (collision geoms) {len(dirs) / t_m / 1e6:5.2f} M rays/s; ratio {t_m / t_e:.1f}x")

    big = max(raws, key=len)
    bench_fps(big.points, args.n, 1, cpu_paths=True)


if __name__ == "__main__":
    main()

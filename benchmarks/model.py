"""The flow network's size and speed (random weights).

Figures: parameter count of the config; scene encoding of one N-point cloud; one flow evaluation
(``velocity``) of 100 grasps per gripper on that scene; the kinematics encoder on 640
configurations (128 × the 5 paper grippers); XLA's buffer sizes for each compiled call.

Baseline in the same process: the same grasps laid out as the reference implementation does,
every gripper padded to the largest DoF (evaluated through the largest gripper's graph); the ratio
is padded time / kinflow time.

Run:
    uv run python benchmarks/model.py                 # default config, 15,000 points
    uv run python benchmarks/model.py --reduced       # 3,000 points, fewer repeats (a 2-core CPU)
    uv run python benchmarks/model.py --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine, median_time  # noqa: E402

from kinflow.core import registry  # noqa: E402
from kinflow.core._so3 import random_rotation_np  # noqa: E402
from kinflow.core.model import FlowNet, FlowNetConfig  # noqa: E402

PAPER_GRIPPERS = ("franka", "viperx", "dexee", "allegro", "shadow")


def n_params(tree) -> int:
    return int(sum(x.size for x in jax.tree.leaves(eqx.filter(tree, eqx.is_inexact_array))))


def buffers(jitted, *args) -> dict:
    """XLA's memory analysis of the compiled call (bytes): arguments, outputs, temporaries."""
    try:
        c = jitted.lower(*args).compile()
        m = getattr(c, "compiled", c).memory_analysis()  # equinox wraps jax's Compiled
        return {k: int(getattr(m, f"{k}_size_in_bytes")) for k in ("argument", "output", "temp")}
    except Exception as exc:  # not every backend reports it
        return {"error": str(exc).splitlines()[0]}


def device_peak() -> int | None:
    stats = getattr(jax.devices()[0], "memory_stats", lambda: None)()
    return None if not stats else int(stats.get("peak_bytes_in_use", 0)) or None


def grasps(rng, spec, b, centre):
    T = np.tile(np.eye(4, dtype=np.float32), (b, 1, 1))
    T[:, :3, :3] = random_rotation_np(rng, b)
    T[:, :3, 3] = centre + rng.normal(size=(b, 3)) * 0.1
    q = rng.uniform(-1, 1, size=(b, spec.n_dofs)).astype(np.float32)
    return jnp.asarray(T), jnp.asarray(q), jnp.full((b,), 0.5, jnp.float32)


def timed_first(f, *args) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*args))
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reduced", action="store_true", help="3,000 points, 3 repeats: for a 2-core CPU")
    ap.add_argument("--points", type=int, default=None)
    ap.add_argument("--grasps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--grippers", default=",".join(registry.names()))
    ap.add_argument("--json", default=None, help="also write the figures here")
    ap.add_argument("--no-kin", action="store_true", help="skip the kinematics-encoder and mixed-batch figures")
    ap.add_argument("--no-velocity", action="store_true", help="skip the per-gripper flow evaluations")
    args = ap.parse_args()
    n_points = args.points or (3000 if args.reduced else 15_000)
    repeats = args.repeats or (3 if args.reduced else 7)
    cfg = FlowNetConfig(n_points=n_points)
    names = [n for n in args.grippers.split(",") if n in registry]
    specs = [registry.get(n) for n in names]
    res: dict = {"machine": machine(), "backend": jax.default_backend(), "n_points": n_points, "grasps": args.grasps}
    print(f"machine: {res['machine']}  backend: {res['backend']}  jax {jax.__version__}", flush=True)

    # compile time of the test-size model (scene encoder + one gripper's vmapped flow evaluation)
    tiny = FlowNetConfig.tiny()
    tname = max(names, key=lambda n: registry.get(n).n_dofs)
    tnet = FlowNet(tiny, [registry.get(tname)], key=jax.random.PRNGKey(0))
    tpts = jnp.asarray(np.random.default_rng(1).normal(size=(tiny.n_points, 3)) * 0.1, jnp.float32)
    tT, tq, tt = grasps(np.random.default_rng(2), registry.get(tname), 4, np.zeros(3))

    @eqx.filter_jit
    def tiny_call(net, p, T, q, t):
        sc = net.encode_scene(p)
        return jax.vmap(lambda a, b, c: net.velocity(sc, tname, a, b, c))(T, q, t)

    res["tiny_compile_s"] = timed_first(tiny_call, tnet, tpts, tT, tq, tt)[0]
    print(f"tiny config: first call (compile + run) of scene encoder + {tname} velocity: {res['tiny_compile_s']:.1f} s", flush=True)

    net = FlowNet(cfg, specs, key=jax.random.PRNGKey(0))
    per_gripper = {n: n_params(net.kinematics_encoder.embeddings[n]) for n in names}
    res["params"] = {"total": n_params(net), "shared": n_params(net) - sum(per_gripper.values()), "per_gripper": per_gripper}
    res["params_5_paper_grippers"] = res["params"]["shared"] + sum(per_gripper.get(n, 0) for n in PAPER_GRIPPERS)
    print(f"parameters: {res['params']['total']:,} ({res['params']['shared']:,} shared; per gripper {per_gripper})", flush=True)

    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.2, -0.2, 0.0], [0.2, 0.2, 0.15], size=(n_points, 3)).astype(np.float32)
    pts = jnp.asarray(pts)
    centre = np.asarray(pts.mean(0))
    enc = eqx.filter_jit(FlowNet.encode_scene)
    first, scene = timed_first(enc, net, pts)
    t_enc = median_time(lambda: jax.block_until_ready(enc(net, pts)), repeats=repeats, min_time=0)
    res["scene"] = {"first_call_s": first, "ms": t_enc * 1e3, "buffers": buffers(enc, net, pts)}
    print(f"scene encoder ({n_points} points): {t_enc * 1e3:.1f} ms (first call {first:.1f} s) {res['scene']['buffers']}", flush=True)

    vel = eqx.filter_jit(lambda net, scene, name, T, q, t: jax.vmap(lambda a, b, c: net.velocity(scene, name, a, b, c))(T, q, t))
    res["velocity"] = {}
    print(f"{'gripper':8s} {'DoF':>4s} {'flow eval ms':>13s} {'first call s':>13s} {'temp MiB':>9s} {'args+out+temp MiB':>18s}", flush=True)
    for spec in [] if args.no_velocity else specs:
        T, q, t = grasps(rng, spec, args.grasps, centre)
        first, _ = timed_first(vel, net, scene, spec.name, T, q, t)
        dt = median_time(lambda: jax.block_until_ready(vel(net, scene, spec.name, T, q, t)), repeats=repeats, min_time=0)
        buf = buffers(vel, net, scene, spec.name, T, q, t)
        res["velocity"][spec.name] = {"dofs": spec.n_dofs, "ms": dt * 1e3, "first_call_s": first, "buffers": buf}
        temp = buf.get("temp", 0) / 2**20
        live = sum(buf.get(k, 0) for k in ("argument", "output", "temp")) / 2**20
        print(f"{spec.name:8s} {spec.n_dofs:4d} {dt * 1e3:13.1f} {first:13.1f} {temp:9.1f} {live:18.1f}", flush=True)

    # kinematics encoder: 128 configurations × the paper's grippers, one call, each group at its DoF
    kin_names = [] if args.no_kin else [n for n in PAPER_GRIPPERS if n in names]
    if kin_names:
        largest = max(kin_names, key=lambda n: registry.get(n).n_dofs)
        D = registry.get(largest).n_dofs
        qs = {n: jnp.asarray(rng.uniform(-1, 1, (128, registry.get(n).n_dofs)), jnp.float32) for n in kin_names}
        q_pad = jnp.asarray(rng.uniform(-1, 1, (128 * len(kin_names), D)), jnp.float32)

        @eqx.filter_jit
        def kin_all(net, qs):  # every gripper in one pass
            return net.encode_kinematics_batch(qs)

        @eqx.filter_jit
        def kin_each(net, qs):  # one vmapped call per gripper, inside one jit
            return {n: jax.vmap(lambda u, _n=n: net.encode_kinematics(_n, u))(q) for n, q in qs.items()}

        @eqx.filter_jit
        def kin_padded(net, q):
            return jax.vmap(lambda u: net.encode_kinematics(largest, u))(q)

        jax.block_until_ready(kin_all(net, qs))
        jax.block_until_ready(kin_padded(net, q_pad))
        t_kin = median_time(lambda: jax.block_until_ready(kin_all(net, qs)), repeats=repeats)
        t_pad = median_time(lambda: jax.block_until_ready(kin_padded(net, q_pad)), repeats=repeats)
        # the same work without the per-call dispatch of a 500-leaf module: K different batches in
        # one compiled scan, time per batch (what a training step or a sampler pays inside its jit)
        K = 32 if jax.default_backend() == "gpu" else 2
        qk = {n: jnp.asarray(rng.uniform(-1, 1, (K, 128, registry.get(n).n_dofs)), jnp.float32) for n in kin_names}
        qk_pad = jnp.asarray(rng.uniform(-1, 1, (K, 128 * len(kin_names), D)), jnp.float32)

        def scanned(body):
            def run(net, xs):
                def step(c, x):
                    out = body(net, x)
                    return c + sum(jnp.sum(tok[..., 0, 0]) for tok, _ in jax.tree.leaves(out, is_leaf=lambda z: isinstance(z, tuple))), None
                return jax.lax.scan(step, jnp.float32(0), xs)[0]
            return eqx.filter_jit(run)

        kin_scan = scanned(lambda net, qs: net.encode_kinematics_batch(qs))
        each_scan = scanned(lambda net, qs: {n: jax.vmap(lambda u, _n=n: net.encode_kinematics(_n, u))(q) for n, q in qs.items()})
        pad_scan = scanned(lambda net, q: {"p": jax.vmap(lambda u: net.encode_kinematics(largest, u))(q)})
        jax.block_until_ready(kin_scan(net, qk))
        jax.block_until_ready(pad_scan(net, qk_pad))
        d_kin = median_time(lambda: jax.block_until_ready(kin_scan(net, qk)), repeats=repeats) / K
        d_pad = median_time(lambda: jax.block_until_ready(pad_scan(net, qk_pad)), repeats=repeats) / K
        jax.block_until_ready(kin_each(net, qs))
        jax.block_until_ready(each_scan(net, qk))
        t_each = median_time(lambda: jax.block_until_ready(kin_each(net, qs)), repeats=repeats)
        d_each = median_time(lambda: jax.block_until_ready(each_scan(net, qk)), repeats=repeats) / K
        res["kinematics_encoder"] = {"grippers": kin_names, "configs": 128 * len(kin_names), "ms": t_kin * 1e3,
                                     "padded_ms": t_pad * 1e3, "padded_to": largest,
                                     "in_scan_ms": d_kin * 1e3, "padded_in_scan_ms": d_pad * 1e3,
                                     "per_gripper_vmaps_ms": t_each * 1e3, "per_gripper_vmaps_in_scan_ms": d_each * 1e3}
        print(f"kinematics encoder, {128 * len(kin_names)} configurations ({', '.join(kin_names)}): {t_kin * 1e3:.2f} ms"
              f" per call, {d_kin * 1e3:.2f} ms per batch inside a compiled loop of {K};"
              f" padded to {largest} ({D} DoF): {t_pad * 1e3:.2f} / {d_pad * 1e3:.2f} ms → ratio {t_pad / t_kin:.2f}× / {d_pad / d_kin:.2f}×",
              flush=True)
        print(f"  the same as one vmapped call per gripper: {t_each * 1e3:.2f} / {d_each * 1e3:.2f} ms", flush=True)

        # a mixed batch of the paper grippers, 100 grasps each, vs the same padded to the largest
        mixed = {n: grasps(rng, registry.get(n), args.grasps, centre) for n in kin_names}
        Tp, qp, tp = grasps(rng, registry.get(largest), args.grasps * len(kin_names), centre)
        mix = eqx.filter_jit(FlowNet.velocities)
        jax.block_until_ready(mix(net, scene, mixed))
        jax.block_until_ready(vel(net, scene, largest, Tp, qp, tp))
        t_mix = median_time(lambda: jax.block_until_ready(mix(net, scene, mixed)), repeats=repeats, min_time=0)
        t_mpad = median_time(lambda: jax.block_until_ready(vel(net, scene, largest, Tp, qp, tp)), repeats=repeats, min_time=0)
        res["mixed"] = {"grippers": kin_names, "grasps_each": args.grasps, "ms": t_mix * 1e3, "padded_ms": t_mpad * 1e3}
        print(f"mixed batch {len(kin_names)} × {args.grasps} grasps: {t_mix * 1e3:.1f} ms; padded to {largest}:"
              f" {t_mpad * 1e3:.1f} ms → ratio {t_mpad / t_mix:.2f}×", flush=True)

    # where the time of one flow evaluation goes (largest gripper)
    big = max(specs, key=lambda s: s.n_dofs)
    T, q, t = grasps(rng, big, args.grasps, centre)

    @eqx.filter_jit
    def kin(net, q):
        return jax.vmap(lambda u: net.encode_kinematics(big.name, u))(q)

    @eqx.filter_jit
    def field(net, scene, x, pos, T, t):
        return jax.vmap(lambda a, b, c, d: net.field(scene, a, b, c[:3, :3], c[:3, 3] * cfg.position_scale, d))(x, pos, T, t)

    @eqx.filter_jit
    def head(net, x, pos, t):
        g = net.kinematics_encoder.graph(big.name)
        return jax.vmap(lambda a, b, c: net.head(g, a, b, c))(x, pos, t)

    x, pos = jax.block_until_ready(kin(net, q))
    xf = jax.block_until_ready(field(net, scene, x, pos, T, t))
    jax.block_until_ready(head(net, xf, pos, t))
    parts = {
        "kinematics_encoder": median_time(lambda: jax.block_until_ready(kin(net, q)), repeats=repeats),
        "tensor_field": median_time(lambda: jax.block_until_ready(field(net, scene, x, pos, T, t)), repeats=repeats),
        "flow_head": median_time(lambda: jax.block_until_ready(head(net, xf, pos, t)), repeats=repeats),
    }
    res["breakdown"] = {"gripper": big.name, **{k: v * 1e3 for k, v in parts.items()}}
    print(f"breakdown ({big.name}, {args.grasps} grasps, ms): " + ", ".join(f"{k} {v * 1e3:.1f}" for k, v in parts.items()), flush=True)

    peak = device_peak()
    if peak:
        res["device_peak_bytes"] = peak
        print(f"device peak memory in use: {peak / 2**20:.0f} MiB", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()

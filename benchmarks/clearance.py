"""The kinematic clearance checks of a hand's grasp search (kinflow-datagen's contact matching):
the finger pre-close (``close_fingers_until``: every finger stepped towards its closed pose until it
comes within ``finger_gap`` of the object) and the open-until-clear check, on a scene's objects,
timed against a point-by-point baseline in the same process: kinflow-core's
``CollisionModel.signed_distance`` of every primitive to every surface point (what both checks
computed before the two-pass test). Also checks that the decisions are the same. With
``--signed-distance``: kinflow-core's signed distances (forward, and with their gradient, as the
contact-matching penetration term uses them) against the formula before, points moved into each
primitive's frame as (p − t) R, in the same process.

Run: python benchmarks/clearance.py --data FOLDER [--gripper allegro] [--scene 0] [--grasps 256]
     python benchmarks/clearance.py --signed-distance [--gripper allegro] [--grasps 256]
FOLDER: a kinflow dataset (or `kinflow datagen` output) whose scenes/ holds the scene files. The
grasps are contact-matching candidates of each object (as the placement search samples them).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from kinflow.core import SceneSpec, collision_model, registry  # noqa: E402
from kinflow.datagen._antipodal import surface_samples  # noqa: E402
from kinflow.datagen._contact_matching import (  # noqa: E402
    ContactMatchingConfig,
    close_fingers_until,
    finger_groups,
    primitive_near,
    sample_contact_matching_many,
)
from kinflow.datagen._geometry import visual_mesh  # noqa: E402


def point_by_point(spec):
    cm = collision_model(spec)
    fn = jax.jit(jax.vmap(lambda T, q, P: jnp.min(cm.signed_distance(T, q, P), axis=0), in_axes=(0, 0, None)))

    def clearances(T, q, points, block=1024):
        out = []
        for a in range(0, len(T), block):
            out.append(np.asarray(fn(jnp.asarray(T[a:a + block], jnp.float32), jnp.asarray(q[a:a + block], jnp.float32),
                                     jnp.asarray(points, jnp.float32))))
        return np.concatenate(out)

    return clearances


def baseline_close(spec, clearances, T, q, points, gap, steps=20):
    """The finger pre-close with every fraction of every grasp measured point by point."""
    groups = finger_groups(spec)
    own = np.zeros(spec.n_dofs, bool)
    for d, _ in groups:
        own[d] = True
    delta = np.where(own, np.asarray(spec.q_closed, float) - q, 0.0)
    fr = np.arange(steps + 1) / steps
    qs = (q[:, None] + fr[None, :, None] * delta[:, None]).reshape(-1, spec.n_dofs)
    sd = clearances(np.repeat(T, steps + 1, axis=0), qs, points).reshape(len(T), steps + 1, -1)
    out = q.copy()
    for d, prims in groups:
        if len(d) and len(prims):
            near = sd[:, :, prims].min(-1) < gap
            first = np.where(near.any(1), near.argmax(1), steps + 1)
            out[:, d] = q[:, d] + fr[np.maximum(first - 1, 0)][:, None] * delta[:, d]
    return out


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def signed_distance_table(name: str, n: int, repeats: int = 5):
    from kinflow.core import _collision as C

    spec = registry.get(name)
    cm = collision_model(spec)
    rng = np.random.default_rng(0)
    T = np.tile(np.eye(4, dtype=np.float32), (n, 1, 1))
    T[:, :3, 3] = rng.normal(0, 0.05, (n, 3))
    q = np.tile(np.asarray(spec.q_open, np.float32), (n, 1))
    P = jnp.asarray(rng.normal(0, 0.05, (256, 3)).astype(np.float32))
    new = C.points_in_frames

    def before(points, R, t):
        return jnp.einsum("pji,npj->npi", R, points[:, None, :] - t[None])

    def fns():
        fwd = jax.jit(jax.vmap(lambda T, q, P: cm.penetration_cost(T, q, P), in_axes=(0, 0, None)))
        grad = jax.jit(jax.vmap(jax.grad(lambda q, T, P: cm.penetration_cost(T, q, P)), in_axes=(0, 0, None)))
        return (("forward", fwd, (T, q, P)), ("with gradient", grad, (q, T, P)))

    times = {}
    for label, formula in (("before", before), ("one product", new)):
        C.points_in_frames = formula
        try:
            for what, fn, args in fns():
                jax.block_until_ready(fn(*args))
                t0 = time.perf_counter()
                for _ in range(repeats):
                    out = jax.block_until_ready(fn(*args))
                times[label, what] = ((time.perf_counter() - t0) / repeats, np.asarray(out))
        finally:
            C.points_in_frames = new
    print(f"{name}: penetration cost of {n} grasps x 256 points, {cm.n} primitives; {machine()}")
    print("| | before | one product | ratio | max difference |")
    print("|---|---:|---:|---:|---:|")
    for what in ("forward", "with gradient"):
        (a, x), (b, y) = times["before", what], times["one product", what]
        print(f"| {what} | {a * 1e3:.0f} ms | {b * 1e3:.0f} ms | {a / b:.1f}x | {np.abs(x - y).max():.1e} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data")
    ap.add_argument("--signed-distance", action="store_true")
    ap.add_argument("--gripper", default="allegro")
    ap.add_argument("--scene", type=int, default=0)
    ap.add_argument("--grasps", type=int, default=256, help="contact-matching seeds per object")
    a = ap.parse_args()
    if a.signed_distance:
        return signed_distance_table(a.gripper, a.grasps)
    if not a.data:
        ap.error("--data is required (or --signed-distance)")
    spec, root = registry.get(a.gripper), Path(a.data)
    scene = SceneSpec.load(root / "scenes" / f"scene_{a.scene:06d}.json", root=root)
    cfg = ContactMatchingConfig(seeds=a.grasps)
    clear_pp = point_by_point(spec)
    print(f"{a.gripper}, scene {a.scene} of {root} ({len(scene.objects)} objects), {a.grasps} seeds per object, "
          f"{cfg.clearance_points} surface points; {machine()}")
    print("| object | grasps | pre-close: point by point | two-pass | ratio | same DoFs | open-until-clear: point by point "
          "| two-pass | ratio | same |")
    print("|---|---:|---:|---:|---:|---|---:|---:|---:|---|")
    totals = np.zeros(4)
    for i, placed in enumerate(scene.objects):
        rng = np.random.default_rng(i)
        mesh = visual_mesh(placed.object, root / "scenes")
        p, n = surface_samples(mesh, 30_000, rng)
        (T, q, _, _), = sample_contact_matching_many(spec, [(p, n)], cfg, seeds=[i])
        sub = p[rng.choice(len(p), cfg.clearance_points, replace=False)]
        if not len(T):
            continue
        if i == 0:  # compile both paths once
            baseline_close(spec, clear_pp, T[:16], q[:16], sub, cfg.finger_gap)
            close_fingers_until(spec, T[:16], q[:16], sub, cfg.finger_gap)
        ref, t0 = timed(baseline_close, spec, clear_pp, T, q, sub, cfg.finger_gap)
        got, t1 = timed(close_fingers_until, spec, T, q, sub, cfg.finger_gap)
        o_ref, t2 = timed(lambda: clear_pp(T, q, sub).min(axis=1) >= cfg.clearance)
        o_got, t3 = timed(lambda: ~primitive_near(spec, T, q, sub, cfg.clearance).any(axis=1))
        totals += (t0, t1, t2, t3)
        print(f"| {placed.object.id} | {len(T)} | {t0:.2f} s | {t1:.2f} s | {t0 / t1:.1f}x | {bool(np.array_equal(ref, got))} "
              f"| {t2:.2f} s | {t3:.2f} s | {t2 / t3:.1f}x | {bool(np.array_equal(o_ref, o_got))} |")
    print(f"| all | | {totals[0]:.1f} s | {totals[1]:.1f} s | {totals[0] / totals[1]:.1f}x | | {totals[2]:.1f} s "
          f"| {totals[3]:.1f} s | {totals[2] / totals[3]:.1f}x | |")


if __name__ == "__main__":
    main()

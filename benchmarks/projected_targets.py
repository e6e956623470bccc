"""Host time of contact matching's projected targets: the vectorised search against one seed at a time.

Run:
    uv run python benchmarks/projected_targets.py [--gripper dexee] [--seeds 1024] [--repeats 3]

One procedural box, ``GraspDataConfig().surface_points`` surface samples, FPS seeds, the default
``ContactMatchingConfig`` (16 rolls per seed). Baseline, in the same process and on the same input:
each seed's region scanned in full for every fingertip (a distance matrix per seed), as the
sampler did before the KD-tree search. Both must return the same targets, rotations and
translations; the script prints their times and the ratio. A third arm times the accelerator form
of the two searches (JAX brute force in float32: what the sampler runs when JAX computes on a GPU
or TPU) on whatever device JAX has, with the share of targets equal to the KD-tree's.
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
from kinflow.datagen import _contact_matching as cm  # noqa: E402
from kinflow.datagen._antipodal import surface_samples  # noqa: E402
from kinflow.datagen._geometry import visual_mesh  # noqa: E402
from kinflow.datagen._grasp_data import GraspDataConfig  # noqa: E402


def per_seed_nearest(points, centres, queries, radius):
    """The baseline: per centre, its whole region against all its queries, squared distances as one
    matrix product (|q|² + |p|² − 2 q·p), the sampler's former loop."""
    sq = np.einsum("ij,ij->i", points, points)
    nn, gap = [], []
    for c, q in zip(centres, queries):
        region = np.flatnonzero(sq - 2.0 * points @ c + c @ c < radius**2)
        P = points[region]
        d2 = np.einsum("ij,ij->i", q, q)[:, None] + sq[region][None] - 2.0 * q @ P.T
        nn.append(region[np.argmin(d2, axis=1)])
        gap.append(np.sqrt(np.maximum(d2.min(axis=1), 0)))
    return np.concatenate(nn), np.concatenate(gap)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gripper", default="dexee")
    ap.add_argument("--seeds", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    spec = registry.get(a.gripper)
    cfg = GraspDataConfig()
    contact = cfg.contact.model_copy(update={"seeds": a.seeds})
    p, n = surface_samples(visual_mesh(procedural_objects(1, seed=0)[0], None), cfg.surface_points, np.random.default_rng(0))
    seeds = cm._fps_np(p, a.seeds, start=0)
    fast = cm._nearest_in_region

    host = cm._on_accelerator

    def run(search, device=False):
        cm._nearest_in_region = search
        cm._on_accelerator = lambda: device
        try:
            t = time.perf_counter()
            out = cm._projected(spec, p, n, seeds, contact, np.random.default_rng(1))
            return time.perf_counter() - t, out
        finally:
            cm._nearest_in_region, cm._on_accelerator = fast, host

    arms = {"KD-tree": (fast, False), "per seed": (per_seed_nearest, False), "accelerator form": (fast, True)}
    for search, device in arms.values():  # warm-up (the FK of the pre-shape and the JAX searches compile once)
        run(search, device)
    times = {k: [] for k in arms}
    for _ in range(a.repeats):  # rounds interleaved
        for name, (search, device) in arms.items():
            dt, out = run(search, device)
            times[name].append(dt)
            if name == "KD-tree":
                ref = out
            elif name == "per seed":
                same = all(np.array_equal(x, y) for x, y in zip(out, ref))
            else:
                equal_targets = float(np.mean(np.all(np.isclose(out[0], ref[0], atol=1e-6), axis=-1)))
    t_fast, t_base, t_dev = (np.median(times[k]) for k in arms)
    print(f"# projected targets — {machine()}; {a.gripper}, {a.seeds} seeds, "
          f"{len(p)} surface samples, {contact.target_draws} rolls")
    print(f"per seed (baseline) {t_base:.2f} s   KD-tree {t_fast:.2f} s   {t_base / t_fast:.1f}x   same output: {same}")
    print(f"accelerator form {t_dev:.2f} s   {t_base / t_dev:.1f}x the baseline   targets equal to the KD-tree's: "
          f"{equal_targets:.1%}")


if __name__ == "__main__":
    main()

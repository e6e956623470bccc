"""A newly trained model's first sampling call, with JAX's persistent compilation cache on.

Run:
    uv run python benchmarks/sampler_cache.py
Two tiny networks of one configuration with different weights (seeds 0 and 1), a fresh cache
directory: the first model's first call compiles the sampling program (the baseline), the second
model's first call should find it in the cache, since the weights are inputs of the program.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
os.environ["KINFLOW_CACHE"] = tempfile.mkdtemp(prefix="kinflow-sampler-cache-")
from _common import machine  # noqa: E402

import jax  # noqa: E402

from kinflow.core import registry  # noqa: E402
from kinflow.core._jax_cache import enable_compilation_cache  # noqa: E402
from kinflow.core.model import FlowNet, FlowNetConfig  # noqa: E402
from kinflow.core.train import make_sampler  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grasps", type=int, default=16, help="grasps per sampling call")
    ap.add_argument("--steps", type=int, default=4, help="flow steps")
    a = ap.parse_args()
    print(machine())
    enable_compilation_cache()
    cfg = FlowNetConfig.tiny()
    specs = [registry.get("franka"), registry.get("dummy")]
    pts = jax.random.normal(jax.random.PRNGKey(0), (cfg.n_points, 3)) * 0.05
    first = []
    for seed in (0, 1):
        net = FlowNet(cfg, specs, key=jax.random.PRNGKey(seed))
        sampler = make_sampler(net, "franka", n=a.grasps, steps=a.steps)
        t = time.perf_counter()
        jax.block_until_ready(sampler(pts, jax.random.PRNGKey(0)))
        first.append(time.perf_counter() - t)
        print(f"model seed {seed}: first sampling call {first[-1]:.1f} s", flush=True)
    print(f"second model / first model: {first[1] / first[0]:.2f}×")


if __name__ == "__main__":
    main()

"""FK throughput per gripper on CPU: kinflow's jitted FK vs pytorch_kinematics on the same URDF.

Run (needs torch CPU and pytorch_kinematics beside kinflow):
    uv run --with torch --with pytorch-kinematics python benchmarks/fk.py [--grippers shadow,allegro]
Prints configurations/s and the ratio kinflow / pytorch_kinematics (torch.compile'd).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine, median_time  # noqa: E402

from kinflow.core import kinematics, registry  # noqa: E402

BATCHES = (1, 1024, 4096)


def kinflow_rate(spec, batch: int) -> float:
    kin = kinematics(spec)
    f = jax.jit(kin.forward)
    q = jnp.asarray(np.random.default_rng(0).uniform(spec.lower, spec.upper, (batch, spec.n_dofs)), jnp.float32)
    t = median_time(lambda: f(q).block_until_ready())
    return batch / t


def pk_rates(spec, batch: int, compiled_cache: dict) -> tuple[float, float | None]:
    import pytorch_kinematics as pk
    import torch

    with contextlib.redirect_stderr(io.StringIO()):  # its URDF parser warns about every named <collision>
        chain = pk.build_chain_from_urdf(spec.urdf_path.read_bytes()).to(dtype=torch.float32)
    names = chain.get_joint_parameter_names()
    kin = kinematics(spec)
    qj = np.asarray(kin.joint_values(np.random.default_rng(0).uniform(spec.lower, spec.upper, (batch, spec.n_dofs))))
    col = {n: i for i, n in enumerate(kin.joint_names)}
    th = torch.tensor(qj[:, [col[n] for n in names]], dtype=torch.float32)

    def run(x):
        # pytorch_kinematics' batched path: every frame's 4 × 4 as one (frames, B, 4, 4) tensor, the
        # same output as kinflow's forward (its dict-of-Transform3d API is much slower per call)
        return chain.forward_kinematics_tensor(x)

    with torch.no_grad():
        eager = batch / median_time(lambda: run(th))
        key = (spec.name, batch)
        if key not in compiled_cache:
            compiled_cache[key] = torch.compile(run, dynamic=False)
        try:
            comp = compiled_cache[key]
            comp(th)
            compiled = batch / median_time(lambda: comp(th))
        except Exception as exc:  # torch.compile may not support every chain
            warnings.warn(f"torch.compile failed for {spec.name}: {exc}")
            compiled = None
    return eager, compiled


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grippers", default=",".join(n for n in registry.names() if registry.get(n).n_dofs))
    ap.add_argument("--no-torch", action="store_true", help="kinflow only")
    args = ap.parse_args()
    torch_ok = not args.no_torch
    if torch_ok:
        try:
            import torch

            torch.set_num_threads(2)
            import torch._dynamo

            # one compiled graph per (gripper, batch): keep dynamo from falling back to eager
            torch._dynamo.config.recompile_limit = 64
            print(f"torch {torch.__version__}, threads {torch.get_num_threads()}")
        except ImportError:
            torch_ok = False
            print("torch / pytorch_kinematics not installed: kinflow only")
    print(f"machine: {machine()}")
    print(f"{'gripper':10s} {'batch':>6s} {'kinflow cfg/s':>14s} {'pk eager':>12s} {'pk compiled':>12s} {'ratio':>7s}")
    cache: dict = {}
    for name in args.grippers.split(","):
        spec = registry.get(name)
        for b in BATCHES:
            ours = kinflow_rate(spec, b)
            eager = comp = None
            if torch_ok:
                eager, comp = pk_rates(spec, b, cache)
            base = comp or eager
            ratio = f"{ours / base:6.1f}x" if base else "   n/a"
            fmt = lambda v: f"{v:12,.0f}" if v else f"{'n/a':>12s}"  # noqa: E731
            print(f"{name:10s} {b:6d} {ours:14,.0f} {fmt(eager)} {fmt(comp)} {ratio}", flush=True)


if __name__ == "__main__":
    main()

"""Where batched FK time goes on the CPU: the arithmetic against writing the output.

Run:
    uv run python benchmarks/fk_layouts.py [--gripper shadow] [--batch 4096] [--xla-option KEY=VALUE ...]
Same process, rounds interleaved, best of 15: kinflow's ``forward`` (every link's 4 × 4, the
baseline), the non-constant entries returned as separate arrays (no concatenate), all entries
reduced to one sum (the arithmetic alone), and ``forward`` compiled with each ``--xla-option``
(``jax.jit(..., compiler_options=...)``, e.g.
``xla_cpu_experimental_xnn_graph_fusion_mode=XNN_GRAPH_FUSION_MODE_GREEDY``); for each, XLA's fusion,
sine and XNNPACK-call counts of the compiled program and whether its output equals the baseline's.
Then the fusion count of a single stack of the last n entries, for n = 2 … 250.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from kinflow.core import kinematics, registry  # noqa: E402


def _varying(kin, q):
    links, _, _ = kin._entries(q)
    return [x for R, t in links for x in (*R[0], t[0], *R[1], t[1], *R[2], t[2]) if not isinstance(x, float)]


def _counts(f, q):
    txt = f.lower(q).compile().as_text()
    return len(re.findall(r" fusion\(", txt)), txt.count(" sine("), txt.lower().count("xnn")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gripper", default="shadow")
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--xla-option", action="append", default=[], metavar="KEY=VALUE",
                    help="also time forward compiled with this XLA option (repeatable)")
    a = ap.parse_args()
    print(machine())
    spec = registry.get(a.gripper)
    kin = kinematics(spec)
    q = jnp.asarray(np.random.default_rng(0).uniform(spec.lower, spec.upper, (a.batch, spec.n_dofs)), jnp.float32)
    fs = {
        "forward (baseline)": jax.jit(kin.forward),
        "separate outputs": jax.jit(lambda q: _varying(kin, q)),
        "one sum of all entries": jax.jit(lambda q: sum(_varying(kin, q))),
    }
    for opt in a.xla_option:
        key, _, value = opt.partition("=")
        fs[f"forward, {key}"] = jax.jit(kin.forward, compiler_options={key: value})
    ref = np.asarray(fs["forward (baseline)"](q))
    for f in fs.values():
        jax.block_until_ready(f(q))
    best = dict.fromkeys(fs, np.inf)
    for _ in range(15):
        for k, f in fs.items():
            t = time.perf_counter()
            for _ in range(5):
                jax.block_until_ready(f(q))
            best[k] = min(best[k], (time.perf_counter() - t) / 5)
    for k, f in fs.items():
        nf, ns, nx = _counts(f, q)
        same = f" same output: {np.array_equal(np.asarray(f(q)), ref)}" if k.startswith("forward,") else ""
        print(f"{k:24s} {a.batch / best[k] / 1e6:6.2f} M cfg/s  ({best['forward (baseline)'] / best[k]:.2f}× forward)  "
              f"fusions {nf:4d}  sines {ns:4d}  xnn {nx}{same}")
    for n in (2, 4, 8, 16, 64, 250):
        nf, ns, _ = _counts(jax.jit(lambda q, n=n: jnp.stack(_varying(kin, q)[-n:], -1)), q)
        print(f"stack of the last {n:3d} entries: fusions {nf:4d}  sines {ns:4d}")


if __name__ == "__main__":
    main()

"""Timing helpers for benchmarks: warm up, then the median of repeats."""

from __future__ import annotations

import os
import platform
import statistics
import time


def median_time(fn, *, repeats: int = 7, min_time: float = 0.2) -> float:
    """Median seconds per call of ``fn()`` (which must block until its result is ready)."""
    fn()
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time / repeats or n >= 1 << 16:
            break
        n *= 4
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - t0) / n)
    return statistics.median(samples)


def machine() -> str:
    try:
        import jax

        dev = jax.devices()[0]
        kind = getattr(dev, "device_kind", dev.platform)
    except Exception:
        kind = "?"
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}, jax device: {kind}"


def solver_caps(text: str) -> list[tuple[int, int]]:
    """``"10/5,4/4"`` → [(10, 5), (4, 4)]: MJX solver iterations / line-search iterations."""
    return [tuple(int(v) for v in x.split("/")) for x in text.split(",")]


JUDGES = ("cpu", "mjx", "warp")


def judge_backends(ap, text: str) -> list[str]:
    """``--backend`` of the judge benchmarks: a comma list of cpu, mjx, warp ('both': cpu,mjx)."""
    backends = ["cpu", "mjx"] if text == "both" else text.split(",")
    unknown = sorted(set(backends) - set(JUDGES))
    if unknown:
        ap.error(f"--backend: unknown {unknown} (choose from {', '.join(JUDGES)})")
    return backends

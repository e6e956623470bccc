"""Metrics: success rate with a bootstrap interval, collision rate, NJD, and the paper's Table I."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np


@dataclasses.dataclass(frozen=True)
class Rate:
    """A proportion with a bootstrap confidence interval (NaN for no samples)."""

    rate: float
    low: float
    high: float
    n: int

    def __str__(self) -> str:
        return f"{100 * self.rate:.1f} % [{100 * self.low:.1f}, {100 * self.high:.1f}] (n={self.n})"


def success_rate(success, *, groups=None, level: float = 0.95, n_boot: int = 10_000, seed: int = 0) -> Rate:
    """Mean of a boolean array with a percentile bootstrap interval.

    Args:
        success: (N,) bool.
        groups: optional (N,) labels (e.g. scene ids): resample whole groups (cluster bootstrap),
            since grasps of one scene are not independent.
        level: confidence level of the interval.
    Returns:
        :class:`Rate`. Without groups, resampling N Bernoulli outcomes is a Binomial(N, k/N) draw,
        which is what is sampled.
    """
    s = np.asarray(success, dtype=bool).reshape(-1)
    n = len(s)
    if n == 0:
        return Rate(math.nan, math.nan, math.nan, 0)
    rng = np.random.default_rng(seed)
    p = float(s.mean())
    if groups is None:
        boot = rng.binomial(n, p, size=n_boot) / n
    else:
        g = np.asarray(groups).reshape(n)
        _, inv = np.unique(g, return_inverse=True)
        k = np.bincount(inv, weights=s.astype(float))
        m = np.bincount(inv).astype(float)
        pick = rng.integers(0, len(m), size=(n_boot, len(m)))
        boot = k[pick].sum(1) / m[pick].sum(1)
    a = (1 - level) / 2
    lo, hi = np.quantile(boot, [a, 1 - a])
    return Rate(p, float(lo), float(hi), n)


def collision_rate(results, **kw) -> Rate:
    """Fraction of grasps rejected as collisions (any :class:`GraspResults`)."""
    from ._results import Outcome

    return success_rate(results.codes == Outcome.COLLISION, **kw)


def njd(dofs, lower, upper, success=None) -> float:
    """Normalised joint diversity: each DoF mapped to [-1, 1] by its limits, standard deviation
    (ddof 0) over the successful grasps, mean over DoFs.

    Args:
        dofs: (N, D) DoF vectors; lower, upper: (D,) limits; success: optional (N,) bool mask.
    Returns:
        NJD, or NaN for a 0-DoF gripper or fewer than two successful grasps.
    """
    q = np.asarray(dofs, dtype=float)
    q = q.reshape(len(q), -1)
    if success is not None:
        q = q[np.asarray(success, dtype=bool)]
    lo, hi = np.asarray(lower, float).reshape(-1), np.asarray(upper, float).reshape(-1)
    if q.shape[1] == 0 or len(q) < 2:
        return math.nan
    u = 2.0 * (q - lo) / (hi - lo) - 1.0
    return float(np.mean(np.std(u, axis=0)))


def njd_of(spec, dofs, success=None) -> float:
    """:func:`njd` with the limits of a gripper spec."""
    return njd(dofs, spec.lower, spec.upper, success)


def table_markdown(rows: Mapping[str, Mapping[str, tuple[float, float]]], grippers: Sequence[str] | None = None,
                   title: str = "success % / NJD") -> str:
    """A table in the paper's Table I format: one row per method, one column per gripper,
    each cell ``success % / NJD`` (NJD "–" when undefined, e.g. 0 DoF).

    Args:
        rows: method → gripper → (success rate in [0, 1], NJD).
        grippers: column order (default: first appearance).
    """
    cols = list(grippers) if grippers is not None else list(dict.fromkeys(g for r in rows.values() for g in r))
    head = f"| {title} | " + " | ".join(cols) + " |"
    sep = "|---|" + "|".join("---:" for _ in cols) + "|"
    lines = [head, sep]
    for name, r in rows.items():
        cells = []
        for g in cols:
            if g not in r:
                cells.append("")
                continue
            s, d = r[g]
            cells.append(f"{'–' if s != s else f'{100 * s:.1f}'} / {'–' if d != d else f'{d:.3f}'}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def gripper_cell(results, dofs, spec) -> tuple[float, float]:
    """(success rate, NJD over the held grasps) of one gripper's results."""
    s = results.success
    return (float(s.mean()) if len(s) else math.nan, njd_of(spec, dofs, s))

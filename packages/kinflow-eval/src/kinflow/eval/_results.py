"""Per-grasp verdicts: an outcome code, a reason from a fixed vocabulary, and per-phase arrays."""

from __future__ import annotations

import enum
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

RESULTS_SCHEMA_VERSION = 1


class Outcome(enum.IntEnum):
    """Coarse verdict of one grasp; the reason string says where and why."""

    OK = 0  # held (impulse / lift) or collision-free (collision check)
    COLLISION = 1  # penetrates the scene at the pose or a shifted pose
    NO_CONTACT = 2  # no gripper-object contact after closing
    LOST_CONTACT = 3  # contact lost during the impulses or the lift
    DROPPED = 4  # contact kept but the object did not rise with the gripper
    UNSTABLE = 5  # the simulation diverged (NaN, solver reset or runaway speed)


class GraspResults:
    """Verdicts of one protocol over a grasp set, as arrays.

    Attributes:
        protocol: "collision", "impulse" or "lift".
        gripper: gripper name.
        codes: (N,) int8 :class:`Outcome` values.
        reason_ids: (N,) int16 indices into ``vocabulary``.
        vocabulary: every reason this protocol can give, e.g. ``lost_contact_lift_step_1200``.
        object_ids: (N,) str target object of each grasp.
        info: per-phase arrays, each with N rows (see docs/evaluation.md).
        config: the resolved :class:`EvalConfig` as a dict.
        backend: "cpu" or "mjx".
    """

    def __init__(self, protocol: str, gripper: str, codes, reason_ids, vocabulary, object_ids=None,
                 info: dict[str, np.ndarray] | None = None, config: dict | None = None, backend: str = "cpu",
                 scene_id: str = ""):
        self.protocol, self.gripper, self.backend, self.scene_id = protocol, gripper, backend, scene_id
        self.codes = np.asarray(codes, dtype=np.int8).reshape(-1)
        n = len(self.codes)
        self.reason_ids = np.asarray(reason_ids, dtype=np.int16).reshape(n)
        self.vocabulary = tuple(str(v) for v in vocabulary)
        self.object_ids = np.asarray([""] * n if object_ids is None else object_ids, dtype=str).reshape(n)
        self.info = {k: np.asarray(v) for k, v in (info or {}).items()}
        self.config = dict(config or {})
        for k, v in self.info.items():
            if v.shape[:1] != (n,):
                raise ValueError(f"GraspResults: info '{k}' has shape {v.shape}, expected {n} rows")
        if n and (self.reason_ids.min() < 0 or self.reason_ids.max() >= len(self.vocabulary)):
            raise ValueError("GraspResults: reason id outside the vocabulary")

    def __len__(self) -> int:
        return len(self.codes)

    def __repr__(self) -> str:
        return f"GraspResults({self.protocol}, {self.gripper}, n={len(self)}, success={self.success.mean() if len(self) else float('nan'):.3f})"

    @property
    def success(self) -> np.ndarray:
        """(N,) bool: held (or collision-free for the collision check)."""
        return self.codes == Outcome.OK

    @property
    def reasons(self) -> list[str]:
        return [self.vocabulary[i] for i in self.reason_ids]

    def counts(self) -> dict[str, int]:
        """How many grasps got each reason (reasons that occurred only)."""
        ids, n = np.unique(self.reason_ids, return_counts=True)
        return {self.vocabulary[i]: int(c) for i, c in zip(ids, n)}

    def subset(self, idx) -> GraspResults:
        idx = np.asarray(idx)
        return GraspResults(self.protocol, self.gripper, self.codes[idx], self.reason_ids[idx], self.vocabulary,
                            self.object_ids[idx], {k: v[idx] for k, v in self.info.items()}, self.config,
                            self.backend, self.scene_id)

    def summary(self) -> dict[str, Any]:
        """Counts and rates, JSON-ready."""
        from ._metrics import success_rate

        rate = success_rate(self.success)
        fin = lambda x: x if x == x else None  # NaN → null in JSON
        return {
            "protocol": self.protocol, "gripper": self.gripper, "backend": self.backend, "scene_id": self.scene_id,
            "n": len(self), "success": int(self.success.sum()), "success_rate": fin(rate.rate),
            "success_ci95": [fin(rate.low), fin(rate.high)],
            "codes": {o.name.lower(): int((self.codes == o).sum()) for o in Outcome},
            "reasons": self.counts(),
        }

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """NPZ of the arrays (loadable with ``allow_pickle=False``), written atomically."""
        from kinflow.core import atomic_write_bytes

        arrays = {
            "schema_version": np.array(RESULTS_SCHEMA_VERSION), "protocol": np.array(self.protocol),
            "gripper": np.array(self.gripper), "backend": np.array(self.backend), "scene_id": np.array(self.scene_id),
            "codes": self.codes, "reason_ids": self.reason_ids, "vocabulary": np.array(self.vocabulary, dtype=str),
            "object_ids": self.object_ids, "config": np.array(json.dumps(self.config)),
        }
        arrays.update({f"info.{k}": v for k, v in self.info.items()})
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> GraspResults:
        with np.load(Path(path), allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        if int(d["schema_version"]) != RESULTS_SCHEMA_VERSION:
            raise ValueError(f"{path}: unsupported results version {int(d['schema_version'])}")
        return cls(str(d["protocol"]), str(d["gripper"]), d["codes"], d["reason_ids"], [str(v) for v in d["vocabulary"]],
                   d["object_ids"], {k[5:]: v for k, v in d.items() if k.startswith("info.")},
                   json.loads(str(d["config"])), str(d["backend"]), str(d["scene_id"]))

    def save_json(self, path: str | Path) -> Path:
        """The :meth:`summary` plus the config as JSON."""
        from kinflow.core import atomic_write_bytes

        return atomic_write_bytes(path, json.dumps({**self.summary(), "config": self.config}, indent=1).encode())


def agreement(a: GraspResults, b: GraspResults, level: str = "success") -> float:
    """Fraction of grasps on which two results agree: ``success`` (held or not) or ``code``."""
    if len(a) != len(b):
        raise ValueError(f"agreement: {len(a)} vs {len(b)} grasps")
    if level not in ("success", "code"):
        raise ValueError(f"agreement: level must be 'success' or 'code', got {level!r}")
    x, y = (a.success, b.success) if level == "success" else (a.codes, b.codes)
    return float(np.mean(x == y)) if len(a) else float("nan")

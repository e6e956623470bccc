"""A protocol as a step-by-step schedule (NumPy only), shared by both backends, and its verdict.

Both backends execute the same schedule and report the same raw checks; :func:`decide` turns them
into outcome codes in one place, so CPU and MJX can only differ through the physics.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._results import Outcome

DIRECTION_VECTORS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}
SHIFT_LABELS = ("+x", "-x", "+y", "-y", "+z", "-z")


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Per-step inputs of a dynamic protocol; row t is applied, then step t is taken.

    Attributes:
        kind: "impulse" or "lift".
        alpha: (T,) closing fraction: actuator target = c_grasp + alpha (c_closed - c_grasp).
        lift: (T,) mocap offset along world z (m).
        force: (T, 3) force on the target object in the grasp (base) frame (N).
        check: (T,) index of the check taken after the step, -1 for none.
        save: (T,) snapshot the state after the step.
        restore: (T,) restore the snapshot before the step.
        labels: (C,) what each check is: "close", "impulse:+x", "lift:1200".
    """

    kind: str
    alpha: np.ndarray
    lift: np.ndarray
    force: np.ndarray
    check: np.ndarray
    save: np.ndarray
    restore: np.ndarray
    labels: tuple[str, ...]

    @property
    def n_steps(self) -> int:
        return len(self.alpha)

    @property
    def check_steps(self) -> np.ndarray:
        """(C,) step index of each check."""
        return np.flatnonzero(self.check >= 0)

    def segments(self) -> list[tuple[int, float, float, tuple, bool, bool, int]]:
        """Runs of identical rows: (n_steps, alpha, lift, force, restore_first, save_last, check_last)."""
        out, t, T = [], 0, self.n_steps
        while t < T:
            e = t + 1
            while (e < T and not self.restore[e] and self.check[e - 1] < 0 and not self.save[e - 1]
                   and self.alpha[e] == self.alpha[t] and self.lift[e] == self.lift[t]
                   and np.array_equal(self.force[e], self.force[t])):
                e += 1
            out.append((e - t, float(self.alpha[t]), float(self.lift[t]), tuple(float(f) for f in self.force[t]),
                        bool(self.restore[t]), bool(self.save[e - 1]), int(self.check[e - 1])))
            t = e
        return out


class _Builder:
    def __init__(self):
        self.rows: list[tuple] = []
        self.labels: list[str] = []

    def add(self, n, alpha=1.0, lift=0.0, force=(0.0, 0.0, 0.0), restore=False):
        for k in range(n):
            self.rows.append([alpha(k) if callable(alpha) else alpha, lift(k) if callable(lift) else lift,
                              force, restore and k == 0, False, -1])

    def mark(self, label=None, save=False):
        if label is not None:
            self.rows[-1][5] = len(self.labels)
            self.labels.append(label)
        self.rows[-1][4] = self.rows[-1][4] or save

    def build(self, kind) -> Schedule:
        r = self.rows
        return Schedule(kind, np.array([x[0] for x in r], float), np.array([x[1] for x in r], float),
                        np.array([x[2] for x in r], float).reshape(-1, 3), np.array([x[5] for x in r], np.int32),
                        np.array([x[4] for x in r], bool), np.array([x[3] for x in r], bool), tuple(self.labels))


def _close(b: _Builder, cfg, close_steps: int, profile: str | None) -> None:
    n = max(int(close_steps), 1)
    profile = profile or cfg.close_profile or "step"
    if profile not in ("step", "linear"):
        raise ValueError(f"close profile must be 'step' or 'linear', not {profile!r}")
    alpha = 1.0 if profile == "step" else (lambda k: (k + 1) / n)
    b.add(n, alpha=alpha)


def impulse_schedule(cfg, close_steps: int, close_profile: str | None = None) -> Schedule:
    """Close, then per direction: pulses of force (on for pulse_steps, then free_steps), settle, check.
    ``close_profile``: the gripper's (``cfg.resolved_close_profile(spec)``); None: the config's, else step."""
    b = _Builder()
    _close(b, cfg, close_steps, close_profile)
    b.mark("close", save=True)
    for i, d in enumerate(cfg.directions):
        f = tuple(cfg.impulse_force * np.asarray(DIRECTION_VECTORS[d], float))
        start = len(b.rows)
        restore = cfg.impulse_reset and i > 0
        for _ in range(cfg.impulse_pulses):
            b.add(cfg.impulse_pulse_steps, force=f)
            b.add(cfg.impulse_free_steps)
        b.add(cfg.impulse_settle_steps)
        if len(b.rows) == start:
            b.add(1)
        b.rows[start][3] = restore
        b.mark(f"impulse:{d}")
    return b.build("impulse")


def lift_schedule(cfg, close_steps: int, close_profile: str | None = None) -> Schedule:
    """Close, then raise the mocap base by lift_height along world z over lift_steps, checking contact."""
    b = _Builder()
    _close(b, cfg, close_steps, close_profile)
    b.mark("close")
    n, h, every = cfg.lift_steps, cfg.lift_height, cfg.lift_check_every
    for k in range(n):
        b.add(1, lift=h * (k + 1) / n)
        if (k + 1) % every == 0 or k + 1 == n:
            b.mark(f"lift:{k + 1}")
    return b.build("lift")


# ---------------------------------------------------------------------------------- verdicts
def vocabulary(kind: str, labels: tuple[str, ...] = ()) -> tuple[str, ...]:
    """Every reason a protocol can report, in a fixed order."""
    if kind == "collision":
        return ("collision_free", "collision_at_pregrasp") + tuple(f"collision_at_shift_{s}" for s in SHIFT_LABELS)
    lost = []
    for lab in labels:
        if lab.startswith("impulse:"):
            lost.append(f"lost_contact_impulse_{lab.split(':')[1]}")
        elif lab.startswith("lift:"):
            lost.append(f"lost_contact_lift_step_{lab.split(':')[1]}")
    return ("held", "collision_at_pregrasp", "no_contact_after_close", *lost, "dropped", "sim_unstable")


def decide_collision(penetration: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Codes and reason ids from (N, 7) penetration depths (pose, then +-x, +-y, +-z shifts)."""
    hit = penetration > tol
    first = np.argmax(hit, axis=1)
    any_hit = hit.any(axis=1)
    codes = np.where(any_hit, Outcome.COLLISION, Outcome.OK).astype(np.int8)
    reasons = np.where(any_hit, 1 + first, 0).astype(np.int16)
    return codes, reasons


def decide_dynamic(sched: Schedule, penetration0, contact, unstable, rise, cfg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Codes, reason ids and the index of the deciding check (-1: none) of each grasp.

    Args:
        penetration0: (N,) penetration at the start pose (m).
        contact: (N, C) 1 gripper-object contact at the check, 0 none, -1 not simulated.
        unstable: (N, C) the simulation had diverged at the check.
        rise: (N,) object rise (m) between the start and the last check (lift).
    """
    voc = vocabulary(sched.kind, sched.labels)
    idx = {r: i for i, r in enumerate(voc)}
    n = len(penetration0)
    codes = np.zeros(n, np.int8)
    reasons = np.zeros(n, np.int16)
    decided_at = np.full(n, -1, np.int32)
    lost_reason = [None] + list(voc[3 : 3 + len(sched.labels) - 1])
    for i in range(n):
        if cfg.reject_initial_collision and penetration0[i] > cfg.collision_tolerance:
            codes[i], reasons[i] = Outcome.COLLISION, idx["collision_at_pregrasp"]
            continue
        for c in range(len(sched.labels)):
            if unstable[i, c]:
                codes[i], reasons[i], decided_at[i] = Outcome.UNSTABLE, idx["sim_unstable"], c
                break
            if contact[i, c] <= 0:
                if c == 0:
                    codes[i], reasons[i] = Outcome.NO_CONTACT, idx["no_contact_after_close"]
                else:
                    codes[i], reasons[i] = Outcome.LOST_CONTACT, idx[lost_reason[c]]
                decided_at[i] = c
                break
        else:
            if sched.kind == "lift" and rise[i] < cfg.lift_min_rise * cfg.lift_height:
                codes[i], reasons[i] = Outcome.DROPPED, idx["dropped"]
    return codes, reasons, decided_at

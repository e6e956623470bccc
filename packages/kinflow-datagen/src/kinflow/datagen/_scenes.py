"""Tabletop clutter: objects dropped one by one onto a table in MuJoCo and simulated until at rest."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from kinflow.core import ObjectSpec, PlacedObject, Pose, RemovedObject, SceneSpec, TableSpec
from kinflow.eval import SimOptions, scene_model
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ._errors import DatagenWarning
from ._geometry import collision_meshes
from ._meshes import simplify_hull

_PARK = np.array([100.0, 0.0, 5.0])  # waiting objects fall freely far away and are put back between drops


class SceneConfig(BaseModel):
    """How scenes are built; defaults follow the reference (1–7 objects, kept within |x|, |y| < 0.2 m)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    n_objects: tuple[int, int] = Field((1, 7), description="inclusive range of objects dropped")
    table: TableSpec = TableSpec()
    spawn_half_extent: float = Field(0.12, gt=0, description="drop positions: |x|, |y| <= this (m)")
    area_half_extent: float = Field(0.2, gt=0, description="objects resting outside |x|, |y| < this are removed")
    drop_clearance: float = Field(0.02, ge=0, description="gap (m) between an object and what lies below it")
    release_steps: int = Field(150, ge=1, description="steps between two drops")
    max_settle_steps: int = Field(3000, ge=1, description="steps after the last drop before giving up")
    check_every: int = Field(25, ge=1)
    rest_checks: int = Field(4, ge=1, description="consecutive checks below the tolerances = at rest")
    linear_tol: float = Field(0.005, gt=0, description="m/s")
    angular_tol: float = Field(0.1, gt=0, description="rad/s")
    timestep: float = Field(0.002, gt=0)
    resettle_rounds: int = Field(2, ge=0, description="settle again after removals, at most this often")
    min_objects: int = Field(1, ge=0, description="objects a scene must keep after removals; fewer: redrawn "
                                                  "from a derived seed, at most max_attempts times")
    max_attempts: int = Field(5, ge=1)

    @model_validator(mode="after")
    def _check_counts(self) -> SceneConfig:
        lo, hi = self.n_objects
        if not 1 <= lo <= hi:
            raise ValueError(f"SceneConfig: n_objects must be (low, high) with 1 <= low <= high, got {self.n_objects}")
        if self.min_objects > hi:
            raise ValueError(f"SceneConfig: min_objects={self.min_objects} can never be met when at most "
                             f"n_objects[1]={hi} objects are dropped")
        return self

    def sim_options(self) -> SimOptions:
        return SimOptions(timestep=self.timestep)


@dataclasses.dataclass
class _Sim:
    model: mujoco.MjModel
    data: mujoco.MjData
    qadr: np.ndarray  # (O,) free-joint qpos address per object
    dadr: np.ndarray  # (O,) free-joint dof address per object
    bodies: np.ndarray  # (O,) body ids

    def pose(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        a = self.qadr[i]
        return self.data.qpos[a:a + 3].copy(), self.data.qpos[a + 3:a + 7].copy()

    def put(self, i: int, pos, quat_wxyz) -> None:
        a, v = self.qadr[i], self.dadr[i]
        self.data.qpos[a:a + 3], self.data.qpos[a + 3:a + 7] = pos, quat_wxyz
        self.data.qvel[v:v + 6] = 0.0

    def speeds(self) -> tuple[np.ndarray, np.ndarray]:
        v = np.stack([self.data.qvel[d:d + 6] for d in self.dadr])
        return np.linalg.norm(v[:, :3], axis=1), np.linalg.norm(v[:, 3:], axis=1)


def _stable_pose(pos, quat_wxyz) -> Pose:
    """A Pose whose quaternion survives ``Pose``'s re-normalisation on every JSON load unchanged."""
    pose = Pose(pos=tuple(float(v) for v in pos), quat_wxyz=tuple(float(v) for v in quat_wxyz))
    for _ in range(8):  # normalising is not idempotent in floating point; iterate to a fixed point
        again = Pose(pos=pose.pos, quat_wxyz=pose.quat_wxyz)
        if again.quat_wxyz == pose.quat_wxyz:
            break
        pose = again
    return pose


def _build(placed: list[tuple[ObjectSpec, Pose]], config: SceneConfig, base_dir) -> _Sim:
    model, handle = scene_model(objects=placed, table=config.table, options=config.sim_options(), base_dir=base_dir)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return _Sim(model, data, handle.qpos_adr, handle.dof_adr, handle.body_ids)


def _support_points(obj: ObjectSpec, base_dir) -> np.ndarray:
    pts = np.concatenate([m.vertices for m in collision_meshes(obj, base_dir)])
    return np.asarray(simplify_hull(pts, 64).vertices)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def _drop_height(sim: _Sim, xy: np.ndarray, pts_world: np.ndarray, floor: float) -> float:
    """Lowest z offset that puts every support point above the surface below it (``floor`` where none)."""
    geomid = np.zeros(1, np.int32)
    down = np.array([0.0, 0.0, -1.0])
    z = -np.inf
    for p in pts_world:
        start = np.array([xy[0] + p[0], xy[1] + p[1], 3.0])
        d = mujoco.mj_ray(sim.model, sim.data, start, down, None, 1, -1, geomid)
        ground = 3.0 - d if d >= 0 else floor
        z = max(z, ground - p[2])
    return float(z)


def _settle(sim: _Sim, config: SceneConfig) -> tuple[np.ndarray, int, np.ndarray]:
    """Step until every object still in the table area is at rest.

    Returns:
        (O,) consecutive checks each object has been under the tolerances (at rest: ``>= rest_checks``),
        steps taken, last (O, 2) linear and angular speeds.
    """
    rest = np.zeros(len(sim.bodies), dtype=int)
    steps, speed = 0, np.zeros((len(sim.bodies), 2))
    top, lim = config.table.height, config.area_half_extent
    while steps < config.max_settle_steps:
        mujoco.mj_step(sim.model, sim.data, nstep=config.check_every)
        steps += config.check_every
        lin, ang = sim.speeds()
        speed = np.stack([lin, ang], axis=1)
        rest = np.where((lin < config.linear_tol) & (ang < config.angular_tol), rest + 1, 0)
        c = sim.data.xipos[sim.bodies]
        in_area = (c[:, 2] > top - 0.02) & (np.abs(c[:, 0]) < lim) & (np.abs(c[:, 1]) < lim)
        if np.all((rest >= config.rest_checks) | ~in_area):  # the others are removed anyway
            break
    return rest, steps, speed


def _classify(sim: _Sim, rest: np.ndarray, speed: np.ndarray, steps: int, config: SceneConfig) -> list[str | None]:
    w = sim.data.warning
    if any(w[k].number for k in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                 mujoco.mjtWarning.mjWARN_BADQACC)):
        return ["the simulation became unstable (MuJoCo reset it)"] * len(sim.bodies)
    reasons = []
    lim, top = config.area_half_extent, config.table.height
    for i in range(len(sim.bodies)):
        x, y, z = sim.data.xipos[sim.bodies[i]]
        if z < top - 0.02:
            reasons.append(f"fell off the table (centre of mass at z = {z:.3f} m)")
        elif abs(x) >= lim or abs(y) >= lim:
            reasons.append(f"left the table area (x = {x:.3f}, y = {y:.3f} m; the limit is |x|, |y| < {lim:g} m)")
        elif rest[i] < config.rest_checks:
            k = int(rest[i])
            reasons.append(f"did not come to rest within {steps} settle steps (at rest means under {config.linear_tol:g} "
                           f"m/s and {config.angular_tol:g} rad/s for {config.rest_checks} consecutive checks "
                           f"{config.check_every} steps apart; it was for the last {k} check{'' if k == 1 else 's'}; "
                           f"last speeds {speed[i, 0]:.3g} m/s, {speed[i, 1]:.3g} rad/s)")
        else:
            reasons.append(None)
    return reasons


def _attempt(objects: Sequence[ObjectSpec], rng: np.random.Generator, config: SceneConfig, base_dir):
    lo, hi = config.n_objects
    k = int(rng.integers(lo, hi + 1))
    chosen = [objects[i] for i in rng.choice(len(objects), size=min(k, len(objects)), replace=False)]
    n = len(chosen)
    parks = [_PARK + [2.0 * i, 0.0, 0.0] for i in range(n)]
    sim = _build([(o, Pose(pos=tuple(p))) for o, p in zip(chosen, parks)], config, base_dir)
    unit = np.array([1.0, 0.0, 0.0, 0.0])
    steps = 0
    for i, obj in enumerate(chosen):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        xy = rng.uniform(-config.spawn_half_extent, config.spawn_half_extent, 2)
        pts = _support_points(obj, base_dir) @ _quat_matrix(q).T
        z = _drop_height(sim, xy, pts, config.table.height) + config.drop_clearance
        sim.put(i, [xy[0], xy[1], z], q)
        mujoco.mj_forward(sim.model, sim.data)
        mujoco.mj_step(sim.model, sim.data, nstep=config.release_steps)
        steps += config.release_steps
        for j in range(i + 1, n):
            sim.put(j, parks[j], unit)
    rest, settle_steps, speed = _settle(sim, config)
    steps += settle_steps
    kept, removed = list(range(n)), []
    for round_ in range(config.resettle_rounds + 1):
        reasons = _classify(sim, rest, speed, settle_steps, config)
        poses = {i: sim.pose(j) for j, i in enumerate(kept)}
        bad = {i: r for i, r in zip(kept, reasons) if r is not None}
        removed += [RemovedObject(id=chosen[i].id, reason=r) for i, r in bad.items()]
        kept = [i for i in kept if i not in bad]
        if not bad or not kept or round_ == config.resettle_rounds:
            break
        sim = _build([(chosen[i], Pose(pos=tuple(poses[i][0]), quat_wxyz=tuple(poses[i][1]))) for i in kept],
                     config, base_dir)
        rest, settle_steps, speed = _settle(sim, config)
        steps += settle_steps
    placed = [PlacedObject(object=chosen[i], pose=_stable_pose(*poses[i])) for i in kept]
    return placed, removed, [o.id for o in chosen], steps


def generate_scene(objects: Sequence[ObjectSpec], seed: int, config: SceneConfig = SceneConfig(), *,
                   scene_id: str | None = None, base_dir: str | Path | None = None) -> SceneSpec:
    """A settled tabletop scene, deterministic from ``seed``.

    Objects (drawn without replacement) are dropped one by one at random orientations just above
    whatever lies below them, ``release_steps`` apart, then simulated until at rest (every object's
    speed under the tolerances for ``rest_checks`` checks) or ``max_settle_steps``. Objects that
    fall off, end outside ``|x|, |y| < area_half_extent`` or never settle are removed with the
    reason in ``SceneSpec.removed``; the rest settle again. With fewer than ``min_objects`` left the
    scene is redrawn from a derived seed (``provenance["attempt"]``). When all ``max_attempts`` keep
    too few, the attempt that kept the most is returned, with the shortfall in
    ``provenance["warnings"]`` and a :class:`DatagenWarning`.

    Args:
        objects: the object library (``ObjectSpec``s with mesh paths relative to ``base_dir``).
        seed: the scene's seed.
    Returns:
        The ``SceneSpec`` (objects at their settled poses, table, seed, provenance, removed).
    """
    if not objects:
        raise ValueError("generate_scene: the object library is empty")
    need = min(config.min_objects, len(objects))
    best = None
    for attempt in range(config.max_attempts):
        rng = np.random.default_rng(np.random.SeedSequence([seed, attempt]))
        result = _attempt(objects, rng, config, base_dir)
        if best is None or len(result[0]) > len(best[1][0]):
            best = (attempt, result)
        if len(result[0]) >= need:
            break
    attempt, (placed, removed, dropped, steps) = best
    from . import __version__

    provenance = {"generator": "kinflow.datagen.generate_scene", "version": __version__, "attempt": attempt,
                  "dropped": dropped, "sim_steps": steps, "timestep": config.timestep,
                  "config": config.model_dump(mode="json")}
    sid = scene_id or f"scene_{seed}"
    if len(placed) < need:
        kept = f"{len(placed)} object{'' if len(placed) == 1 else 's'}"
        message = (f"scene '{sid}' (seed {seed}) keeps {kept}, fewer than min_objects={config.min_objects}, "
                   f"after max_attempts={config.max_attempts} attempts; kept attempt {attempt}, the one with the most")
        provenance["warnings"] = [message]
        warnings.warn(message, DatagenWarning, stacklevel=2)
    return SceneSpec(id=sid, table=config.table, objects=placed, seed=seed,
                     provenance=provenance, removed=removed)


def scene_seed(seed: int, index: int) -> int:
    """The seed of scene ``index`` of a run seeded ``seed`` (independent of how many scenes are made)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])

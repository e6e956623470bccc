"""The three protocols as functions of (scene or object, gripper, grasp set) → :class:`GraspResults`."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
from kinflow.core import GraspSet, GripperSpec, ObjectSpec, PlacedObject, SceneSpec, registry

from ._config import EvalConfig
from ._results import GraspResults, Outcome
from ._schedule import (
    Schedule,
    decide_collision,
    decide_dynamic,
    impulse_schedule,
    lift_schedule,
    vocabulary,
)
from ._world import as_scene, build_job, grasp_batch, sim_options, target_ids

Backend = Literal["cpu", "mjx", "warp"]
BACKENDS = ("cpu", "mjx", "warp")
Target = SceneSpec | ObjectSpec | PlacedObject
PROTOCOLS = ("collision", "impulse", "lift")
MJX_CYLINDER_SEGMENTS = 32
_DEVICE_WORLDS: dict[str, object] = {}


def _setup(scene, spec, grasps, config):
    scene = as_scene(scene)
    spec = registry.get(spec) if isinstance(spec, str) else spec
    if not isinstance(spec, GripperSpec):
        raise TypeError(f"expected a GripperSpec or a registered gripper name, got {type(spec).__name__}")
    grasps.check_gripper(spec)
    return scene, spec, target_ids(scene, grasps), config or EvalConfig()


def gpu_backend() -> str:
    """The GPU judge to use: ``"warp"`` where MuJoCo Warp is installed (it simulates the CPU judge's
    own model, so its labels are the CPU's), else ``"mjx"`` (whose verdicts on mesh objects differ
    from the CPU's; see the evaluation docs)."""
    import importlib.util

    return "warp" if importlib.util.find_spec("warp") is not None else "mjx"


def _options(cfg, backend, *, gravity):
    return sim_options(cfg, gravity=gravity, mjx=backend == "mjx", warp=backend == "warp")


def _device_world(backend, job, model, chunk):
    """The backend's world for ``job`` (kept: its device model and compiled programs are reused)."""
    if backend == "mjx":
        from ._mjx import MjxWorld as World
    else:
        from ._warp import WarpWorld as World

    key = f"{backend}/" + hashlib.sha1(job.xml.encode()).hexdigest() + f"/{chunk}"
    if key not in _DEVICE_WORLDS:
        if len(_DEVICE_WORLDS) >= 8:
            _DEVICE_WORLDS.pop(next(iter(_DEVICE_WORLDS)))
        _DEVICE_WORLDS[key] = World(job, model, chunk=chunk)
    return _DEVICE_WORLDS[key]


def _default_chunk(backend: str) -> int:
    """Worlds stepped together: thousands on a GPU, a few dozen on the CPU."""
    if backend == "warp":
        from ._warp import _warp

        gpu = _warp()[0].get_device().is_cuda
    else:
        import jax

        gpu = jax.default_backend() == "gpu"
    return 4096 if gpu else 32


def _run(kind, items, backend, cfg, *, schedule=None, workers=None, chunk_size=None, progress=None, early_exit=True):
    """Run (job, model, batch) items on a backend; one raw dict per item."""
    if backend == "cpu":
        from ._cpu import run_tasks

        if kind == "collision":
            tasks = [("collision_chunk", j, b, {"shift": cfg.collision_shift}) for j, _, b in items]
        else:
            kw = {"segments": schedule.segments(), "n_checks": len(schedule.labels), "max_speed": cfg.max_speed,
                  "reject_tol": cfg.collision_tolerance if cfg.reject_initial_collision and early_exit else None,
                  "stop_at_failure": early_exit}
            tasks = [("dynamic_chunk", j, b, kw) for j, _, b in items]
        return run_tasks(tasks, workers=workers, chunk_size=chunk_size, progress=progress)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r} (expected one of {', '.join(BACKENDS)})")
    chunk = chunk_size or _default_chunk(backend)
    if backend == "mjx":
        early_exit = early_exit and cfg.mjx_early_exit
    total, done, out = sum(len(b) for *_, b in items), 0, []
    if progress:
        progress(0, total)
    for job, model, batch in items:
        w = _device_world(backend, job, model, chunk)
        if kind == "collision":
            out.append(w.collision(batch, cfg.collision_shift))
        else:
            reject = cfg.collision_tolerance if cfg.reject_initial_collision and early_exit else None
            out.append(w.dynamic(batch, schedule, cfg.max_speed, early_exit=early_exit, reject_tol=reject))
        done += len(batch)
        if progress:
            progress(done, total)
    return out


def _scatter(n: int, parts: list[tuple[np.ndarray, dict]]) -> dict[str, np.ndarray]:
    keys = parts[0][1].keys()
    out = {}
    for k in keys:
        ref = parts[0][1][k]
        arr = np.zeros((n,) + ref.shape[1:], ref.dtype)
        for idx, raw in parts:
            arr[idx] = raw[k]
        out[k] = arr
    return out


def _config_record(cfg: EvalConfig, spec, backend: str, **extra) -> dict:
    """The config as given plus what the run actually used."""
    return {**cfg.model_dump(mode="json"), "close_steps_resolved": cfg.resolved_close_steps(spec),
            "close_profile_resolved": cfg.resolved_close_profile(spec),
            "noslip_iterations_used": 0 if backend == "mjx" else cfg.noslip_iterations, **extra}


def collision_check(scene: Target, spec: GripperSpec | str, grasps: GraspSet, config: EvalConfig | None = None, *,
                    backend: Backend = "cpu", workers: int | None = None, chunk_size: int | None = None,
                    base_dir: str | Path | None = None, progress: Callable[[int, int], None] | None = None) -> GraspResults:
    """Penetration of the gripper into anything (objects, table) at each grasp pose and its 6 shifts.

    Returns:
        GraspResults with info ``penetration`` (N, 7) m and ``collision_kind`` (N, 7) (0 target,
        1 other object, 2 table, -1 none), columns: pose, +x, -x, +y, -y, +z, -z.
    """
    scene, spec, targets, cfg = _setup(scene, spec, grasps, config)
    job, model = build_job(scene, spec, options=_options(cfg, backend, gravity=False), base_dir=base_dir,
                           cylinder_segments=MJX_CYLINDER_SEGMENTS if backend == "mjx" else 0)
    dofs = spec.q_open if cfg.collision_dofs == "open" else None
    n = len(grasps)
    if n:
        batch = grasp_batch(job, model, spec, grasps, targets, dofs)
        raw = _run("collision", [(job, model, batch)], backend, cfg, workers=workers, chunk_size=chunk_size, progress=progress)[0]
    else:
        raw = {"penetration": np.zeros((0, 7), np.float32), "collision_kind": np.zeros((0, 7), np.int8)}
    codes, reasons = decide_collision(raw["penetration"], cfg.collision_tolerance)
    return GraspResults("collision", spec.name, codes, reasons, vocabulary("collision"), targets, raw,
                        _config_record(cfg, spec, backend), backend, scene.id)


def _dynamic(kind, schedule: Schedule, items_idx, n, spec, cfg, backend, targets, scene_id, **run_kw) -> GraspResults:
    items = [it for it, _ in items_idx]
    raws = _run(kind, items, backend, cfg, schedule=schedule, **run_kw) if n else []
    C = len(schedule.labels)
    if n:
        raw = _scatter(n, [(idx, r) for (_, idx), r in zip(items_idx, raws)])
    else:
        raw = {"penetration0": np.zeros(0, np.float32), "collision_kind": np.zeros(0, np.int8),
               "contact": np.zeros((0, C), np.int8), "n_contacts": np.zeros((0, C), np.int16),
               "unstable": np.zeros((0, C), bool), "object_z": np.zeros((0, C), np.float32),
               "object_z0": np.zeros(0, np.float32), "q_after_close": np.zeros((0, spec.n_dofs), np.float32)}
    rise = raw["object_z"][:, -1] - raw["object_z0"] if C else np.zeros(n)
    codes, reasons, decided = decide_dynamic(schedule, raw["penetration0"], raw["contact"], raw["unstable"],
                                             np.nan_to_num(rise, nan=-np.inf), cfg)
    # what was not simulated reads the same on both backends: -1 / NaN after the deciding check
    rejected = codes == Outcome.COLLISION
    after = np.where(decided[:, None] >= 0, np.arange(C)[None, :] > decided[:, None], False) | rejected[:, None]
    raw["contact"] = np.where(after, -1, raw["contact"]).astype(np.int8)
    raw["n_contacts"] = np.where(after, 0, raw["n_contacts"]).astype(np.int16)
    raw["unstable"] = np.where(after, False, raw["unstable"])
    raw["object_z"] = np.where(after, np.nan, raw["object_z"]).astype(np.float32)
    raw["q_after_close"] = np.where(rejected[:, None], np.nan, raw["q_after_close"]).astype(np.float32)
    raw["object_rise"] = np.where(rejected | (decided >= 0), np.nan, rise).astype(np.float32)
    raw["decided_at"] = decided
    return GraspResults(kind, spec.name, codes, reasons, vocabulary(kind, schedule.labels), targets, raw,
                        _config_record(cfg, spec, backend, check_labels=list(schedule.labels)), backend, scene_id)


def impulse_test(scene: Target, spec: GripperSpec | str, grasps: GraspSet, config: EvalConfig | None = None, *,
                 backend: Backend = "cpu", workers: int | None = None, chunk_size: int | None = None,
                 base_dir: str | Path | None = None, progress: Callable[[int, int], None] | None = None,
                 early_exit: bool = True) -> GraspResults:
    """Zero-gravity impulse test: each grasp's target object alone (no table, no gravity), base held
    by the mocap weld; close, then for each direction pulses of force on the object, settle, check.

    ``early_exit``: stop simulating a grasp once its verdict is known (MJX: only with
    ``config.mjx_early_exit``, where its slot is refilled with the next grasp); verdicts are the
    same either way.

    Returns:
        GraspResults; info per check (``check_labels`` in config): ``contact``, ``n_contacts``,
        ``unstable``, ``object_z``; per grasp ``penetration0``, ``q_after_close``, ``decided_at``.
    """
    scene, spec, targets, cfg = _setup(scene, spec, grasps, config)
    sched = impulse_schedule(cfg, cfg.resolved_close_steps(spec), cfg.resolved_close_profile(spec))
    opts = _options(cfg, backend, gravity=False)
    items = []
    for oid in dict.fromkeys(targets):
        idx = np.flatnonzero(targets == oid)
        sub = SceneSpec(id=f"{scene.id}/{oid}", objects=[scene.object(oid)])
        job, model = build_job(sub, spec, options=opts, table=False, base_dir=base_dir,
                               cylinder_segments=MJX_CYLINDER_SEGMENTS if backend == "mjx" else 0)
        items.append(((job, model, grasp_batch(job, model, spec, grasps.subset(idx), targets[idx])), idx))
    return _dynamic("impulse", sched, items, len(grasps), spec, cfg, backend, targets, scene.id,
                    workers=workers, chunk_size=chunk_size, progress=progress, early_exit=early_exit)


def lift_test(scene: Target, spec: GripperSpec | str, grasps: GraspSet, config: EvalConfig | None = None, *,
              backend: Backend = "cpu", workers: int | None = None, chunk_size: int | None = None,
              base_dir: str | Path | None = None, progress: Callable[[int, int], None] | None = None,
              early_exit: bool = True) -> GraspResults:
    """Lift test in the whole scene with gravity: close, raise the mocap base along world z,
    contact checked every ``lift_check_every`` steps; held if contact is kept and the object rose.

    Returns:
        GraspResults with the same info as :func:`impulse_test` plus ``object_rise`` (N,) m.
    """
    scene, spec, targets, cfg = _setup(scene, spec, grasps, config)
    sched = lift_schedule(cfg, cfg.resolved_close_steps(spec), cfg.resolved_close_profile(spec))
    job, model = build_job(scene, spec, options=_options(cfg, backend, gravity=True), base_dir=base_dir,
                           cylinder_segments=MJX_CYLINDER_SEGMENTS if backend == "mjx" else 0)
    items = [((job, model, grasp_batch(job, model, spec, grasps, targets)), np.arange(len(grasps)))] if len(grasps) else []
    return _dynamic("lift", sched, items, len(grasps), spec, cfg, backend, targets, scene.id,
                    workers=workers, chunk_size=chunk_size, progress=progress, early_exit=early_exit)


def evaluate(scene: Target, spec: GripperSpec | str, grasps: GraspSet, config: EvalConfig | None = None, *,
             protocol: str = "all", **kw) -> dict[str, GraspResults]:
    """Run one protocol or ``all`` three; keyword arguments go to each protocol function."""
    names = PROTOCOLS if protocol == "all" else (protocol,)
    fns = {"collision": collision_check, "impulse": impulse_test, "lift": lift_test}
    unknown = [p for p in names if p not in fns]
    if unknown:
        raise ValueError(f"unknown protocol {unknown[0]!r} (expected collision, impulse, lift or all)")
    return {p: fns[p](scene, spec, grasps, config, **kw) for p in names}

"""CPU MuJoCo simulation of one world at a time. Imports only mujoco and NumPy, so pool workers
start fast; each worker compiles a model once per MJCF string and keeps it."""

from __future__ import annotations

import hashlib

import mujoco
import numpy as np

from ._job import GRIPPER, SHIFTS, TABLE

_MODELS: dict[str, tuple] = {}


def _world(job):
    key = hashlib.sha1(job.xml.encode()).hexdigest()
    if key not in _MODELS:
        model = mujoco.MjModel.from_xml_string(job.xml)
        if len(_MODELS) >= 4:  # chunks of one job arrive together; keep a few
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = (model, mujoco.MjData(model))
    return _MODELS[key]


def _place(model, data, job, pos, quat, qj, ctrl) -> None:
    mujoco.mj_resetData(model, data)
    a = job.base_qpos_adr
    data.qpos[a : a + 3] = pos
    data.qpos[a + 3 : a + 7] = quat
    data.mocap_pos[job.mocap_id] = pos
    data.mocap_quat[job.mocap_id] = quat
    data.qpos[job.qpos_adr] = qj
    if len(job.actuator_ids):
        data.ctrl[job.actuator_ids] = ctrl
    mujoco.mj_forward(model, data)


def _penetration(data, owner, target: int) -> tuple[float, int]:
    """Deepest penetration of a gripper geom into anything, and what it touches (0 target, 1 other, 2 table)."""
    n = data.ncon
    if n == 0:
        return 0.0, -1
    c = data.contact
    o1, o2 = owner[c.geom1[:n]], owner[c.geom2[:n]]
    grip = (o1 == GRIPPER) | (o2 == GRIPPER)
    if not grip.any():
        return 0.0, -1
    other = np.where(o1 == GRIPPER, o2, o1)[grip]
    depth = -c.dist[:n][grip]
    k = int(np.argmax(depth))
    if depth[k] <= 0:
        return 0.0, -1
    return float(depth[k]), 2 if other[k] == TABLE else (0 if other[k] == target else 1)


def _contacts(data, owner, target: int) -> int:
    n = data.ncon
    if n == 0:
        return 0
    c = data.contact
    o1, o2 = owner[c.geom1[:n]], owner[c.geom2[:n]]
    return int((((o1 == GRIPPER) & (o2 == target)) | ((o2 == GRIPPER) & (o1 == target))).sum())


def collision_chunk(job, batch, shift: float) -> dict[str, np.ndarray]:
    """Penetration (n, 7) and what it touches (n, 7) at the pose and its +-shift along local x, y, z."""
    model, data = _world(job)
    offsets = SHIFTS * shift
    n = len(batch)
    pen = np.zeros((n, 7), np.float32)
    kind = np.full((n, 7), -1, np.int8)
    for i in range(n):
        for s, off in enumerate(offsets):
            pos = batch.base_pos[i] + batch.R[i] @ off
            _place(model, data, job, pos, batch.base_quat[i], batch.qj[i], batch.ctrl_grasp[i])
            pen[i, s], kind[i, s] = _penetration(data, job.geom_owner, int(batch.target[i]))
    return {"penetration": pen, "collision_kind": kind}


def _unstable(model, data, max_speed: float) -> bool:
    return bool(data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 or not np.all(np.isfinite(data.qpos))
                or not np.all(np.isfinite(data.qvel)) or np.abs(data.qvel).max(initial=0.0) > max_speed)


def dynamic_chunk(job, batch, segments, n_checks: int, *, reject_tol: float | None, max_speed: float,
                  stop_at_failure: bool = True, observe=None) -> dict[str, np.ndarray]:
    """Run a protocol schedule (as :meth:`Schedule.segments`) for each grasp of ``batch``.

    ``observe(i, check, model, data)``, if given, sees grasp i's state at its pose (check -1) and
    after each check (diagnostics; the judge passes none)."""
    model, data = _world(job)
    n, d = len(batch), len(job.dof_joint)
    out = {
        "penetration0": np.zeros(n, np.float32), "collision_kind": np.full(n, -1, np.int8),
        "contact": np.full((n, n_checks), -1, np.int8), "n_contacts": np.zeros((n, n_checks), np.int16),
        "unstable": np.zeros((n, n_checks), bool), "object_z": np.full((n, n_checks), np.nan, np.float32),
        "object_z0": np.zeros(n, np.float32), "q_after_close": np.full((n, d), np.nan, np.float32),
    }
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    saved = np.empty_like(state)
    for i in range(n):
        tgt = int(batch.target[i])
        body = int(job.object_bodies[tgt])
        _place(model, data, job, batch.base_pos[i], batch.base_quat[i], batch.qj[i], batch.ctrl_grasp[i])
        pen, kind = _penetration(data, job.geom_owner, tgt)
        out["penetration0"][i], out["collision_kind"][i] = pen, kind
        out["object_z0"][i] = data.xpos[body, 2]
        if observe is not None:
            observe(i, -1, model, data)
        if reject_tol is not None and pen > reject_tol:
            continue
        c0, c1 = batch.ctrl_grasp[i], batch.ctrl_closed
        R = batch.R[i]
        mocap0 = data.mocap_pos[job.mocap_id].copy()
        for nsteps, alpha, lift, force, restore, save, check in segments:
            if restore:
                mujoco.mj_setState(model, data, saved, mujoco.mjtState.mjSTATE_INTEGRATION)
            if len(job.actuator_ids):
                data.ctrl[job.actuator_ids] = c0 + alpha * (c1 - c0)
            data.mocap_pos[job.mocap_id] = mocap0 + (0.0, 0.0, lift)
            data.xfrc_applied[body, :3] = R @ np.asarray(force)
            mujoco.mj_step(model, data, nsteps)
            if save:
                mujoco.mj_getState(model, data, saved, mujoco.mjtState.mjSTATE_INTEGRATION)
            if check >= 0:
                if check == 0:
                    out["q_after_close"][i] = data.qpos[job.qpos_adr][job.dof_joint]
                bad = _unstable(model, data, max_speed)
                nc = _contacts(data, job.geom_owner, tgt)
                out["unstable"][i, check] = bad
                out["n_contacts"][i, check] = nc
                out["contact"][i, check] = int(nc > 0)
                out["object_z"][i, check] = data.xpos[body, 2]
                if observe is not None:
                    observe(i, check, model, data)
                if stop_at_failure and (bad or nc == 0):
                    break
        data.xfrc_applied[:] = 0
    return out

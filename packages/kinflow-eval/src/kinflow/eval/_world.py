"""Turn (scene, gripper spec, grasp set) into what a backend simulates: an MJCF string, indices
into the compiled model, and per-grasp arrays. Backends never see the spec itself."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from kinflow.core import (
    GraspSet,
    GripperSpec,
    ObjectSpec,
    PlacedObject,
    Pose,
    SceneSpec,
    SchemaError,
    kinematics,
)
from kinflow.core._so3 import matrix_to_quat_wxyz_np

from ._job import GRIPPER, NONE, TABLE, GraspBatch, WorldJob
from ._mjcf import SimOptions
from ._scene_mjcf import find_scene, scene_xml


def as_scene(target: SceneSpec | ObjectSpec | PlacedObject) -> SceneSpec:
    """A scene from a scene, a placed object or an object (at the origin, no table)."""
    if isinstance(target, SceneSpec):
        return target
    if isinstance(target, ObjectSpec):
        target = PlacedObject(object=target, pose=Pose())
    if isinstance(target, PlacedObject):
        return SceneSpec(id=target.object.id, objects=[target])
    raise TypeError(f"expected a SceneSpec, ObjectSpec or PlacedObject, got {type(target).__name__}")


def target_ids(scene: SceneSpec, grasps: GraspSet) -> np.ndarray:
    """(N,) object id of every grasp; an empty id means the scene's only object."""
    ids = np.array(grasps.object_ids, dtype=object)
    known = [o.object.id for o in scene.objects]
    empty = ids == ""
    if empty.any():
        if len(known) != 1:
            raise SchemaError(None, "object_ids", f"{int(empty.sum())} grasps name no object and scene '{scene.id}' "
                                                  f"has {len(known)} objects ({known})")
        ids[empty] = known[0]
    missing = sorted(set(ids) - set(known))
    if missing:
        raise SchemaError(None, "object_ids", f"objects {missing} are not in scene '{scene.id}' (objects: {known})")
    return ids.astype(str)


def sim_options(cfg, *, gravity: bool, mjx: bool = False, warp: bool = False) -> SimOptions:
    """The simulator options of a backend's worlds: MJX's and MuJoCo Warp's solver caps, MJX without noslip."""
    iterations, ls_iterations = cfg.iterations, cfg.ls_iterations
    if mjx:
        iterations, ls_iterations = cfg.mjx_iterations or iterations, cfg.mjx_ls_iterations or ls_iterations
    elif warp:
        iterations, ls_iterations = cfg.warp_iterations or iterations, cfg.warp_ls_iterations or ls_iterations
    noslip = cfg.noslip_iterations if gravity else cfg.impulse_noslip_iterations
    tol = cfg.tolerance if gravity else cfg.impulse_tolerance
    return SimOptions(timestep=cfg.timestep, impratio=cfg.impratio, noslip_iterations=0 if mjx else noslip,
                      iterations=iterations, ls_iterations=ls_iterations,
                      gravity=(0.0, 0.0, -cfg.gravity if gravity else 0.0), tolerance=tol, noslip_tolerance=tol,
                      object_condim=cfg.object_condim, object_solref=cfg.object_solref,
                      object_solimp=cfg.object_solimp, object_damping=cfg.object_damping)


def build_job(scene: SceneSpec, spec: GripperSpec, *, options: SimOptions, table: bool = True,
              base_dir: str | Path | None = None, cylinder_segments: int = 0) -> tuple[WorldJob, mujoco.MjModel]:
    """Compile ``scene`` (optionally without its table) with the gripper and index it."""
    if not table:
        scene = scene.model_copy(update={"table": None})
    xml = scene_xml(scene, spec, options=options, base_dir=base_dir, cylinder_segments=cylinder_segments)
    model = mujoco.MjModel.from_xml_string(xml)
    h = find_scene(model, spec)
    g = h.gripper
    owner = np.full(model.ngeom, NONE, np.int32)
    for k, ids in enumerate(h.geom_ids):
        owner[ids] = k
    if h.table_geom >= 0:
        owner[h.table_geom] = TABLE
    owner[g.geom_ids] = GRIPPER
    joint_names = kinematics(spec).joint_names
    job = WorldJob(xml, owner, h.body_ids, h.object_ids, g.base_qpos_adr, g.base_dof_adr, g.mocap_id, g.qpos_adr,
                   np.array([joint_names.index(n) for n in spec.dof_names], dtype=int), g.actuator_ids)
    return job, model


def ctrl_matrix(model: mujoco.MjModel, spec: GripperSpec) -> np.ndarray:
    from ._mjcf import GripperHandle

    return GripperHandle.find(model, spec).ctrl_from_dofs


def batch_bucket(n: int) -> int:
    """The power of two at or above ``n`` (1 for ``n`` ≤ 1): JAX then compiles a few batch shapes,
    not one per grasp count."""
    return 1 << max(n - 1, 0).bit_length()


def grasp_batch(job: WorldJob, model: mujoco.MjModel, spec: GripperSpec, grasps: GraspSet, targets: np.ndarray,
                dofs: np.ndarray | None = None) -> GraspBatch:
    """Per-grasp arrays for ``job`` (``dofs`` overrides the grasps' DoF vectors, e.g. q_open)."""
    grasps.check_gripper(spec)
    q = grasps.dofs if dofs is None else np.broadcast_to(np.asarray(dofs, float), grasps.dofs.shape)
    n = len(grasps)
    kin = kinematics(spec)
    pad = batch_bucket(n)
    qp = np.zeros((pad, q.shape[1]), np.float32)
    qp[:n] = q
    qj = np.asarray(kin.joint_values(qp), dtype=float)[:n].reshape(n, len(kin.joint_names))
    M = ctrl_matrix(model, spec)
    R = grasps.poses[:, :3, :3]
    quat = np.stack([matrix_to_quat_wxyz_np(r) for r in R]) if n else np.zeros((0, 4))
    index = {o: i for i, o in enumerate(job.object_ids)}
    return GraspBatch(grasps.poses[:, :3, 3].copy(), quat, R.copy(), qj, q @ M.T, M @ spec.q_closed,
                      np.array([index[t] for t in targets], dtype=np.int32))

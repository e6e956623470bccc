"""What a backend is handed: one compiled model's indices and per-grasp arrays (NumPy only, so
pool workers unpickle them without importing kinflow.core or JAX)."""

from __future__ import annotations

import dataclasses

import numpy as np

GRIPPER, TABLE, NONE = -3, -2, -1  # geom owners; objects are 0..O-1
# the collision check's 7 poses as unit shifts in the base frame: the pose, then +x, -x, +y, -y, +z, -z
SHIFTS = np.concatenate([np.zeros((1, 3)), np.repeat(np.eye(3), 2, axis=0) * np.tile([1.0, -1.0], 3)[:, None]])


@dataclasses.dataclass(frozen=True)
class WorldJob:
    """One compiled model's worth of work, picklable and free of kinflow.core (workers rebuild the
    model from ``xml`` once).

    Attributes:
        xml: the MJCF document.
        geom_owner: (ngeom,) GRIPPER, TABLE, NONE or the object index of every geom.
        object_bodies: (O,) body id of each object.
        base_qpos_adr, base_dof_adr, mocap_id: the gripper's free base and its mocap body.
        qpos_adr: (J,) qpos address of each moving gripper joint (kinematics order).
        dof_joint: (D,) index into ``qpos_adr`` of each DoF.
        actuator_ids: (A,) the gripper's actuators.
    """

    xml: str
    geom_owner: np.ndarray
    object_bodies: np.ndarray
    object_ids: tuple[str, ...]
    base_qpos_adr: int
    base_dof_adr: int
    mocap_id: int
    qpos_adr: np.ndarray
    dof_joint: np.ndarray
    actuator_ids: np.ndarray


@dataclasses.dataclass(frozen=True)
class GraspBatch:
    """Per-grasp inputs: base pose, joint positions, actuator targets, target object.

    Attributes:
        base_pos: (N, 3); base_quat: (N, 4) wxyz; R: (N, 3, 3) ``R_world_base``.
        qj: (N, J) joint positions at the start.
        ctrl_grasp: (N, A) actuator targets of the grasp's DoF vector; ctrl_closed: (A,) of q_closed.
        target: (N,) object index.
    """

    base_pos: np.ndarray
    base_quat: np.ndarray
    R: np.ndarray
    qj: np.ndarray
    ctrl_grasp: np.ndarray
    ctrl_closed: np.ndarray
    target: np.ndarray

    def __len__(self) -> int:
        return len(self.target)

    def take(self, idx) -> GraspBatch:
        idx = np.asarray(idx)
        return GraspBatch(self.base_pos[idx], self.base_quat[idx], self.R[idx], self.qj[idx], self.ctrl_grasp[idx],
                          self.ctrl_closed, self.target[idx])

"""Each gripper with a declared reference model agrees with it (e.g. MuJoCo Menagerie) at its points."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kinflow_testing import gripper_names, shared_assets

from kinflow.core import kinematics, registry

WITH_REFERENCE = [n for n in gripper_names() if registry.get(n).reference is not None]


def reference_errors(spec, root, n: int = 200, seed: int = 0) -> np.ndarray:
    """Distances (m) between our points and the reference model's, for ``n`` random DoF vectors."""
    ref = spec.reference
    model = mujoco.MjModel.from_xml_path(str(root / ref.model))
    data = mujoco.MjData(model)
    kin = kinematics(spec)
    rng = np.random.default_rng(seed)
    q = rng.uniform(spec.lower, spec.upper, size=(n, spec.n_dofs))
    qj = np.asarray(kin.joint_values(q))
    adr = {}
    for ours, theirs in ref.joints.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, theirs)
        assert jid >= 0, f"{spec.name}: reference joint '{theirs}' not in {ref.model}"
        adr[kin.joint_names.index(ours)] = model.jnt_qposadr[jid]
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ref.base_body)
    assert base >= 0, f"{spec.name}: reference body '{ref.base_body}' not in {ref.model}"
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p.body) for p in ref.points]
    assert min(bodies) >= 0, f"{spec.name}: a reference point's body is not in {ref.model}"
    links = np.array([kin.link_index(p.link) for p in ref.points])
    ours = np.asarray(kin.points(q, links, np.array([p.point for p in ref.points])))
    T_ref_base = ref.T_ref_base.matrix()
    errs = np.zeros((n, len(ref.points)))
    for i in range(n):
        data.qpos[:] = model.qpos0
        for k, a in adr.items():
            data.qpos[a] = qj[i, k]
        mujoco.mj_kinematics(model, data)
        T_w_ref = np.eye(4)
        T_w_ref[:3, :3] = data.xmat[base].reshape(3, 3)
        T_w_ref[:3, 3] = data.xpos[base]
        T_base_w = np.linalg.inv(T_w_ref @ T_ref_base)
        for k, (b, p) in enumerate(zip(bodies, ref.points)):
            p_w = data.xmat[b].reshape(3, 3) @ np.asarray(p.body_point) + data.xpos[b]
            p_base = T_base_w[:3, :3] @ p_w + T_base_w[:3, 3]
            errs[i, k] = np.linalg.norm(p_base - ours[i, k])
    return errs


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", WITH_REFERENCE)
def test_points_match_reference_model(name):
    spec = registry.get(name)
    root = shared_assets(spec.reference.collection)
    errs = reference_errors(spec, root)
    worst = errs.max(axis=0)
    assert worst.max() <= spec.reference.tolerance, (
        f"{name}: worst point error {worst.max() * 1000:.2f} mm > {spec.reference.tolerance * 1000:.1f} mm; "
        f"per point (mm): {np.round(worst * 1000, 2).tolist()}"
    )


def test_every_dexterous_builtin_declares_a_reference():
    builtin = {"franka", "viperx", "dexee", "allegro", "shadow", "leap"} & set(gripper_names())
    missing = [n for n in builtin if registry.get(n).reference is None]
    assert not missing, f"grippers without a reference cross-check: {missing}"

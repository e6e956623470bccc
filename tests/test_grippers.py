"""Every registered gripper: spec, JAX kinematics, MuJoCo model. A new plugin gets these for free."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from kinflow_testing import gripper_names

from kinflow.core import kinematics, registry
from kinflow.eval import gripper_model

NAMES = gripper_names()


def random_q(spec, n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(spec.lower, spec.upper, size=(n, spec.n_dofs))


@pytest.mark.parametrize("name", NAMES)
def test_fk_jit_vmap_grad_no_nan(name):
    spec = registry.get(name)
    kin = kinematics(spec)
    q = jnp.asarray(random_q(spec, 8), jnp.float32)
    T = jax.jit(kin.forward)(q)
    assert T.shape == (8, kin.n_links, 4, 4) and T.dtype == jnp.float32
    assert bool(jnp.all(jnp.isfinite(T)))
    single = jnp.stack([kin.forward(qi) for qi in q])
    vmapped = jax.vmap(kin.forward)(q)
    np.testing.assert_allclose(single, T, atol=1e-6)
    np.testing.assert_allclose(vmapped, T, atol=1e-6)
    np.testing.assert_allclose(T[:, 0], np.broadcast_to(np.eye(4), (8, 4, 4)), atol=1e-7)
    if spec.n_dofs:
        g = jax.grad(lambda x: jnp.sum(kin.forward(x)[..., :3, 3] ** 2))(q[0])
        assert g.shape == (spec.n_dofs,) and bool(jnp.all(jnp.isfinite(g)))
        frames = kin.dof_frames(q)
        assert frames.shape == (8, spec.n_dofs, 4, 4)


def _mujoco_from_urdf(spec) -> mujoco.MjModel:
    """Load our URDF with MuJoCo's own URDF importer (an independent parser)."""
    text = spec.urdf_path.read_text()
    text = re.sub(r"<mimic[^>]*/>", "", text)
    text = re.sub(r"(<robot[^>]*>)", r'\1<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true"/></mujoco>', text, count=1)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "robot.urdf"
        p.write_text(text)
        return mujoco.MjModel.from_xml_path(str(p))


def _compare_link_poses(spec, model, body_name, n=1000):
    kin = kinematics(spec)
    q = random_q(spec, n, seed=1)
    with jax.enable_x64(True):
        T = np.asarray(jax.jit(kin.forward)(jnp.asarray(q, jnp.float64)))
        qj = np.asarray(kin.joint_values(jnp.asarray(q, jnp.float64)))
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, body_name(j, joint=True))] for j in kin.joint_names]
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(link)) for link in kin.link_names]
    assert min(bodies) >= 0
    base = bodies[0]
    worst_p = worst_r = 0.0
    for i in range(n):
        data.qpos[:] = model.qpos0
        data.qpos[adr] = qj[i]
        mujoco.mj_kinematics(model, data)
        R_wb = data.xmat[base].reshape(3, 3)
        p_wb = data.xpos[base]
        for k, b in enumerate(bodies):
            R = R_wb.T @ data.xmat[b].reshape(3, 3)
            p = R_wb.T @ (data.xpos[b] - p_wb)
            worst_p = max(worst_p, float(np.abs(p - T[i, k, :3, 3]).max()))
            c = np.clip((np.trace(R.T @ T[i, k, :3, :3]) - 1) / 2, -1, 1)
            worst_r = max(worst_r, float(np.arccos(c)))
    return worst_p, worst_r


@pytest.mark.parametrize("name", NAMES)
def test_fk_matches_mujoco_urdf_import(name):
    """1,000 random configurations, float64: link poses within 1e-5 m and 1e-5 rad."""
    spec = registry.get(name)
    if not spec.n_dofs:
        pytest.skip("no joints")
    model = _mujoco_from_urdf(spec)
    worst_p, worst_r = _compare_link_poses(spec, model, lambda n, joint=False: n)
    assert worst_p <= 1e-5 and worst_r <= 1e-5, (worst_p, worst_r)


@pytest.mark.parametrize("name", NAMES)
def test_fk_matches_kinflow_mujoco_model(name):
    spec = registry.get(name)
    model, _ = gripper_model(spec)
    worst_p, worst_r = _compare_link_poses(spec, model, lambda n, joint=False: f"gripper/{n}", n=200)
    assert worst_p <= 1e-5 and worst_r <= 1e-5, (worst_p, worst_r)


@pytest.mark.parametrize("name", NAMES)
def test_drives_open_to_closed_in_free_space(name):
    """Closing in free space (no gravity, base held by the mocap weld) is stable and reaches the targets."""
    spec = registry.get(name)
    from kinflow.eval import SimOptions

    model, h = gripper_model(spec, options=SimOptions(gravity=(0.0, 0.0, 0.0)))
    data = mujoco.MjData(model)
    h.set_pose(model, data, np.eye(4), spec.q_open)
    mujoco.mj_forward(model, data)
    h.set_targets(data, spec.q_closed)
    steps = max(spec.motion.close_steps, 100)
    max_speed = 0.0
    for _ in range(steps + 500):
        mujoco.mj_step(model, data)
        max_speed = max(max_speed, float(np.abs(data.qvel).max()))
    assert np.all(np.isfinite(data.qpos)), "simulation diverged"
    assert max_speed < 50.0, f"joint speed {max_speed:.1f} suggests instability"
    base = data.qpos[h.base_qpos_adr : h.base_qpos_adr + 3]
    assert np.linalg.norm(base) < 2e-3, f"base drifted {base}"
    q_final = data.qpos[h.qpos_adr]
    kin = kinematics(spec)
    target = np.asarray(kin.joint_values(spec.q_closed))
    span = np.array([registry.get(name).tree.joint(j).upper - registry.get(name).tree.joint(j).lower for j in kin.joint_names]) if kin.joint_names else np.zeros(0)
    err = np.abs(q_final - target)
    assert np.all(err <= 0.05 * span + 1e-3), dict(zip(kin.joint_names, np.round(err, 4)))

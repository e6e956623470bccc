"""Signed distances of gripper primitives against points: checked against MuJoCo's own distances."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from kinflow.core import collision_model, registry
from kinflow.core._so3 import random_rotation_np


@pytest.mark.parametrize("name", ["franka", "shadow", "allegro", "dexee", "viperx"])
def test_signed_distance_matches_mujoco(name):
    if name not in registry:
        pytest.skip(f"{name} not registered")
    from kinflow.eval import SimOptions, model_xml

    spec = registry.get(name)
    cm = collision_model(spec)
    rng = np.random.default_rng(0)
    q = rng.uniform(spec.lower, spec.upper)
    T = np.eye(4)
    T[:3, :3] = random_rotation_np(rng)
    T[:3, 3] = rng.normal(size=3) * 0.02
    # probe spheres of tiny radius at random points near the hand; MuJoCo gives their distance to each geom
    import xml.etree.ElementTree as ET

    pts = T[:3, 3] + rng.normal(size=(40, 3)) * 0.05
    probes = [ET.Element("body", name=f"probe{i}", pos=" ".join(map(str, p))) for i, p in enumerate(pts)]
    for i, b in enumerate(probes):
        ET.SubElement(b, "geom", name=f"probe{i}", type="sphere", size="1e-4", contype="1", conaffinity="3")
    model = mujoco.MjModel.from_xml_string(model_xml(spec, options=SimOptions(gravity=(0, 0, 0)), extra={"worldbody": probes}))
    from kinflow.eval import GripperHandle

    h = GripperHandle.find(model, spec)
    data = mujoco.MjData(model)
    h.set_pose(model, data, T, q)
    mujoco.mj_forward(model, data)
    with jax.enable_x64(True):
        sd = np.asarray(cm.signed_distance(jnp.asarray(T), jnp.asarray(q), jnp.asarray(pts)))
    fromto = np.zeros(6)
    for i in range(len(pts)):
        pg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"probe{i}")
        for k, g in enumerate(h.geom_ids):
            d = mujoco.mj_geomDistance(model, data, pg, g, 1.0, fromto)
            if d < 1.0:
                assert sd[i, k] == pytest.approx(d + 1e-4, abs=2e-5), (i, k)


def test_penetration_cost_gradient_pushes_out():
    spec = registry.get("franka")
    cm = collision_model(spec)
    T = jnp.eye(4)
    pts = jnp.array([[0.0, 0.0, 0.03], [0.0, 0.01, 0.02]])  # inside the palm box
    cost, g = jax.value_and_grad(lambda p: cm.penetration_cost(T.at[:3, 3].set(p), jnp.array([0.04]), pts))(jnp.zeros(3))
    assert cost > 0 and bool(jnp.all(jnp.isfinite(g)))
    step = -1e-2 * g / jnp.linalg.norm(g)
    assert cm.penetration_cost(T.at[:3, 3].set(step), jnp.array([0.04]), pts) < cost


def test_collision_guidance_reduces_penetration_of_a_gripper():
    """The sampler's correction step, on the real Franka primitives against a cloud of box points."""
    from kinflow.core.flow import GraspState, collision_correction

    spec = registry.get("franka")
    cm = collision_model(spec)
    rng = np.random.default_rng(0)
    pts = jnp.asarray(rng.uniform(-1, 1, (800, 3)) * np.array([0.05, 0.05, 0.03]) + np.array([0, 0, 0.1]))
    lo, hi = spec.lower, spec.upper

    def cost(x):
        T = jnp.eye(4).at[:3, :3].set(x.R).at[:3, 3].set(x.p)
        return cm.penetration_cost(T, lo + (x.u + 1) * 0.5 * (hi - lo), pts)

    x = GraspState(jnp.eye(3), jnp.array([0.0, 0.0, 0.02]), jnp.array([1.0]))  # palm buried in the points
    c0 = float(cost(x))
    assert c0 > 0
    corr = jax.jit(collision_correction(cost, start=0.0, iters=10, lr=0.005))
    y = corr(x, jnp.asarray(0.9))
    assert float(cost(y)) < 0.5 * c0


@pytest.mark.parametrize("name", ["franka", "shadow"])
def test_same_model_works_with_and_without_x64(name):
    """A kinematics / collision model built once is used by float32 code and float64 tests alike."""
    if name not in registry:
        pytest.skip(f"{name} not registered")
    spec = registry.get(name)
    cm = collision_model(spec)
    q = np.asarray((spec.lower + spec.upper) / 2)
    pts = np.random.default_rng(0).normal(size=(8, 3)) * 0.05
    results, keep = [], []
    for x64 in (False, True, False, True):
        with jax.enable_x64(x64):
            dt = jnp.float64 if x64 else jnp.float32
            args = jnp.eye(4, dtype=dt), jnp.asarray(q, dt), jnp.asarray(pts, dt)
            # a jitted trace keeps the constants it converted alive; eager code then meets them
            keep.append(jax.jit(cm.signed_distance))
            results.append(np.asarray(keep[-1](*args), np.float64))
            sd = cm.signed_distance(*args)
            assert sd.dtype == dt
            results.append(np.asarray(sd, np.float64))
    np.testing.assert_allclose(results[0], results[2], atol=1e-5)
    np.testing.assert_allclose(results[2], results[3], atol=1e-12)
    np.testing.assert_allclose(results[2], results[6], atol=0)


@pytest.mark.parametrize("name", ["franka", "shadow", "dexee"])
def test_lowest_points_match_mujoco_plane_distance(name):
    """Each primitive's lowest point over a horizontal plane equals MuJoCo's geom-to-plane distance."""
    if name not in registry:
        pytest.skip(f"{name} not registered")
    import xml.etree.ElementTree as ET

    from kinflow.eval import GripperHandle, SimOptions, model_xml

    spec = registry.get(name)
    cm = collision_model(spec)
    rng = np.random.default_rng(3)
    plane = ET.Element("geom", name="floor", type="plane", size="2 2 0.01", pos="0 0 0", contype="1", conaffinity="3")
    model = mujoco.MjModel.from_xml_string(model_xml(spec, options=SimOptions(gravity=(0, 0, 0)), extra={"worldbody": [plane]}))
    h = GripperHandle.find(model, spec)
    data = mujoco.MjData(model)
    fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    for _ in range(3):
        T = np.eye(4)
        T[:3, :3] = random_rotation_np(rng)
        T[:3, 3] = (0.0, 0.0, 0.3)
        q = rng.uniform(spec.lower, spec.upper)
        h.set_pose(model, data, T, q)
        mujoco.mj_forward(model, data)
        mj = min(mujoco.mj_geomDistance(model, data, int(g), fid, 1.0, None) for g in h.geom_ids)
        with jax.enable_x64(True):
            ours = float(jnp.min(cm.lowest_points(jnp.asarray(T), jnp.asarray(q))))
        assert abs(ours - mj) < 1e-6, f"{name}: lowest point {ours:.6f} m, MuJoCo {mj:.6f} m"

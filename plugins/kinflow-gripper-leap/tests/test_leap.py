"""The LEAP plugin: its spec loads from package data and its kinematics are JAX-clean."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import kinflow_gripper_leap
from kinflow.core import GripperSpec, build_kinematics, registry

FINGERS = ("index", "middle", "ring", "thumb")


@pytest.fixture(scope="module")
def spec() -> GripperSpec:
    (spec,) = kinflow_gripper_leap.kinflow_grippers()
    return spec


@pytest.fixture(scope="module")
def kin(spec):
    return build_kinematics(spec)


def test_spec_loads_with_16_dofs(spec):
    assert spec.name == "leap"
    assert spec.n_dofs == 16
    assert spec.base_link == "palm"
    assert [n.split("_")[0] for n in spec.dof_names] == [f for f in FINGERS for _ in range(4)]
    assert spec.couplings == ()
    assert {p.kind for p in spec.primitives} <= {"box", "sphere", "capsule"}
    assert np.all(spec.lower < spec.q_open) and np.all(spec.q_closed < spec.upper)


def test_contacts_three_per_fingertip(spec):
    links = [c.link for c in spec.contacts]
    assert sorted(set(links)) == sorted(f"{f}_distal" for f in FINGERS)
    assert all(links.count(link) == 3 for link in set(links))


def test_registered_through_the_entry_point():
    assert "leap" in registry
    assert registry.provider("leap").distribution == "kinflow-gripper-leap"
    assert registry.get("leap").n_dofs == 16


def test_pads_face_the_grasp_when_open(spec, kin):
    """Finger pads face the palm side (-z); the opposed thumb's pad faces the fingers (+x)."""
    T = np.asarray(kin.forward(spec.q_open))
    for c in spec.contacts:
        n = T[kin.link_index(c.link), :3, :3] @ np.asarray(c.normal)
        if c.link == "thumb_distal":
            assert n[0] > 0.5, (c, n)
        else:
            assert n[2] < -0.5, (c, n)


def test_fk_jit_vmap_grad_finite(spec, kin):
    rng = np.random.default_rng(0)
    q = jnp.asarray(rng.uniform(spec.lower, spec.upper, size=(8, spec.n_dofs)), jnp.float32)
    batched = kin.forward(q)
    assert batched.shape == (8, len(spec.links), 4, 4)
    jitted = jax.jit(kin.forward)(q)
    vmapped = jax.vmap(kin.forward)(q)
    single = kin.forward(q[3])
    for T in (batched, jitted, vmapped):
        assert bool(jnp.all(jnp.isfinite(T)))
    np.testing.assert_allclose(jitted, batched, atol=1e-6)
    np.testing.assert_allclose(vmapped, batched, atol=1e-6)
    np.testing.assert_allclose(single, batched[3], atol=1e-6)

    links = np.array([kin.link_index(c.link) for c in spec.contacts])
    local = np.array([c.point for c in spec.contacts])

    def spread(qi):
        p = kin.points(qi, links, local)
        return jnp.sum((p - p.mean(axis=0)) ** 2)

    g = jax.jit(jax.vmap(jax.grad(spread)))(q)
    assert g.shape == q.shape
    assert bool(jnp.all(jnp.isfinite(g)))
    assert bool(jnp.all(jnp.abs(g).sum(axis=0) > 0)), "every DoF should move some fingertip"

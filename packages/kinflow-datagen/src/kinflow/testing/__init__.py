"""Generic tests for a gripper plugin's own test suite, runnable with plain ``pytest``.

A plugin subclasses :class:`GripperPluginTests` in one of its test files and names its gripper::

    # tests/test_generic.py of the plugin
    from kinflow.testing import GripperPluginTests

    class TestMyHand(GripperPluginTests):
        gripper = "myhand"

pytest then runs, against the installed plugin: registration through the entry point, spec and
URDF loading, JAX kinematics (finite, jit / vmap / grad), forward kinematics against the reference
MJCF the spec names (skipped with the reason when the model file is not found), pictures of the
open and closed hand, every check of ``kinflow grippers check`` and a small data-generation unit
(sample, impulse test, collision and lift test in a one-object scene). Needs ``pytest``
(``pip install "kinflow-datagen[testing]"``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

__all__ = ["GripperPluginTests", "reference_assets", "reference_errors"]

ASSETS_VARIABLE = "KINFLOW_SHARED_ASSETS"


def reference_assets(start: str | Path | None = None) -> Path | None:
    """The reference assets folder (``<collection>/<model>/...``, e.g. ``menagerie/shadow_hand/``):
    ``$KINFLOW_SHARED_ASSETS``, else the first ``shared/assets`` folder next to ``start`` or one of
    its parents; None when there is none."""
    if os.environ.get(ASSETS_VARIABLE):
        return Path(os.environ[ASSETS_VARIABLE])
    here = Path(start or Path.cwd()).resolve()
    for d in (here, *here.parents):
        if (d / "shared" / "assets").is_dir():
            return d / "shared" / "assets"
    return None


def reference_model_file(spec, assets: Path | None = None) -> Path:
    """The reference MJCF file of ``spec``, or skip the test naming the file and the variable."""
    if spec.reference is None:
        pytest.skip(f"{spec.name}: the spec names no reference model (reference:)")
    assets = assets if assets is not None else reference_assets()
    if assets is None:
        pytest.skip(f"{spec.name}: no reference assets folder; set {ASSETS_VARIABLE} to the folder that holds "
                    f"'{spec.reference.collection}/{spec.reference.model}'")
    path = Path(assets) / spec.reference.collection / spec.reference.model
    if not path.is_file():
        pytest.skip(f"{spec.name}: reference model {path} not found; set {ASSETS_VARIABLE} to the folder that holds "
                    f"'{spec.reference.collection}/{spec.reference.model}'")
    return path


def reference_errors(spec, model_file: str | Path, n: int = 200, seed: int = 0) -> np.ndarray:
    """(n, P) distances (m) between the spec's kinematics and its reference MJCF at the reference
    points, for ``n`` random DoF vectors within the limits."""
    import mujoco

    from kinflow.core import kinematics

    ref = spec.reference
    model = mujoco.MjModel.from_xml_path(str(model_file))
    data = mujoco.MjData(model)
    kin = kinematics(spec)
    rng = np.random.default_rng(seed)
    q = rng.uniform(spec.lower, spec.upper, size=(n, spec.n_dofs))
    qj = np.asarray(kin.joint_values(q))
    adr = {}
    for ours, theirs in ref.joints.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, theirs)
        if jid < 0:
            raise AssertionError(f"{spec.name}: reference joint '{theirs}' not in {model_file}")
        adr[kin.joint_names.index(ours)] = model.jnt_qposadr[jid]
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ref.base_body)
    if base < 0:
        raise AssertionError(f"{spec.name}: reference body '{ref.base_body}' not in {model_file}")
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p.body) for p in ref.points]
    if min(bodies) < 0:
        raise AssertionError(f"{spec.name}: a reference point's body is not in {model_file}")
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


class GripperPluginTests:
    """Subclass with ``gripper = "<name>"``; see the module docstring."""

    gripper: str = ""
    candidates: int = 16  # sampler candidates of the data-generation unit
    reference_samples: int = 200

    @pytest.fixture(scope="class")
    @classmethod
    def spec(cls):
        from kinflow.core import registry

        if not cls.gripper:
            pytest.fail(f"{cls.__name__}: set the class attribute 'gripper' to the plugin's gripper name")
        return registry.get(cls.gripper)

    @pytest.fixture(scope="class")
    @classmethod
    def unit(cls, spec):
        """(object-level grasps, their yields, scene-level grasps, their yields) of a 6 cm cube: sampled
        and impulse-tested alone, then placed on a table for the collision and lift tests."""
        from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec
        from kinflow.datagen._grasp_data import GraspDataConfig, object_unit, scene_unit

        if spec.n_dofs == 0:
            pytest.skip(f"{spec.name}: no DoF, no grasps to generate")
        half = 0.03
        box = ObjectSpec(id="box", source="testing", primitives=[PrimitiveGeom(kind="box", size=(half,) * 3)], mass=0.2)
        cfg = GraspDataConfig(seed=0, candidates_per_object=cls.candidates, keep_per_scene=cls.candidates, workers=1,
                              placement_candidates=0)  # the shared grasps only: what the assertions below count
        stable, oy = object_unit(spec, box, cfg)
        scene = SceneSpec(id="scene_000000", table=TableSpec(),
                          objects=[PlacedObject(object=box, pose=Pose(pos=(0.0, 0.0, half)))])
        held, sy = scene_unit(spec, scene, {"box": stable}, cfg)
        return stable, oy, held, sy

    def test_registered_through_an_entry_point(self, spec):
        from kinflow.core import registry

        prov = registry.provider(spec.name)
        assert prov.distribution, f"{spec.name}: no distribution provides it"
        assert not [f for f in registry.failures() if spec.name in str(f.provider)], registry.failures()

    def test_spec_and_urdf_load(self, spec):
        assert spec.tree is not None
        assert set(c.link for c in spec.contacts) <= set(spec.links), "contact candidates on links the URDF lacks"
        assert np.all(spec.lower <= spec.q_open) and np.all(spec.q_open <= spec.upper), "q_open outside the limits"
        assert np.all(spec.lower <= spec.q_closed) and np.all(spec.q_closed <= spec.upper), "q_closed outside the limits"

    def test_kinematics_jit_vmap_grad_finite(self, spec):
        import jax
        import jax.numpy as jnp

        from kinflow.core import kinematics

        kin = kinematics(spec)
        rng = np.random.default_rng(0)
        q = jnp.asarray(rng.uniform(spec.lower, spec.upper, size=(8, spec.n_dofs)), jnp.float32)
        batched = kin.forward(q)
        assert bool(jnp.all(jnp.isfinite(batched)))
        np.testing.assert_allclose(jax.jit(kin.forward)(q), batched, atol=1e-5)
        np.testing.assert_allclose(jax.vmap(kin.forward)(q), batched, atol=1e-5)
        if spec.n_dofs and spec.contacts:
            links = np.array([kin.link_index(c.link) for c in spec.contacts])
            local = np.array([c.point for c in spec.contacts])
            g = jax.vmap(jax.grad(lambda qi: jnp.sum(kin.points(qi, links, local) ** 2)))(q)
            assert bool(jnp.all(jnp.isfinite(g)))

    def test_matches_reference_model(self, spec):
        path = reference_model_file(spec)
        worst = reference_errors(spec, path, n=self.reference_samples).max(axis=0)
        assert worst.max() <= spec.reference.tolerance, (
            f"{spec.name}: worst point error {worst.max() * 1000:.2f} mm > {spec.reference.tolerance * 1000:.1f} mm "
            f"against {path}; per point (mm): {np.round(worst * 1000, 2).tolist()}")

    def test_renders_open_and_closed(self, spec, tmp_path):
        from kinflow.core._render import render_gripper

        for name, q in (("open", spec.q_open), ("closed", spec.q_closed)):
            out = render_gripper(spec, q, tmp_path / f"{name}.png")
            assert out.stat().st_size > 1000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    def test_check_passes(self, spec):
        from kinflow.datagen._check import check_gripper

        failed = {f.check: f"{f.detail} ({f.hint})" for f in check_gripper(spec, candidates=0) if f.status == "fail"}
        assert not failed, f"kinflow grippers check {spec.name}: {failed}"

    def test_datagen_unit(self, spec, unit, tmp_path):
        """The data generator's two stages run on the plugin and account for every candidate."""
        from kinflow.core import GraspSet

        stable, oy, scene_grasps, sy = unit
        assert oy["candidates"] > 0, f"{spec.name}: the sampler found no candidate on a 6 cm cube"
        assert len(stable) == oy["impulse_stable"] == oy["candidates"] - (sum(oy["reasons"]["impulse"].values()) -
                                                                        oy["reasons"]["impulse"].get("held", 0))
        assert sy["transferred"] == len(stable)
        assert sy["held"] <= sy["lift_tested"] <= sy["collision_free"] <= sy["transferred"]
        scene_grasps.save(tmp_path / "g.npz")
        back = GraspSet.load(tmp_path / "g.npz")
        np.testing.assert_array_equal(back.dofs, scene_grasps.dofs)
        assert back.gripper == spec.name and back.gripper_version == spec.version

    def test_some_grasp_holds(self, spec, unit):
        """At least one sampled grasp on a 6 cm cube survives the impulse test."""
        from kinflow.eval import top_reasons

        _, oy, _, _ = unit
        assert oy["impulse_stable"] > 0, (f"{spec.name}: none of {oy['candidates']} candidates on a 6 cm cube survives the "
                                          f"impulse test; top losses {top_reasons(oy['reasons'].get('impulse', {}))}")

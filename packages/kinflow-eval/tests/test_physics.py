"""The judge's hands carry the physics the reference simulator gives them: fingers that close on a
box stop at its surface, each finger squeezes with its own motor, a held box survives the impulses."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kinflow.core import GraspSet, ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, registry
from kinflow.eval import EvalConfig, impulse_test
from kinflow.eval._mjcf import gripper_model
from kinflow.eval._probe import box_between_fingers, close_on
from kinflow.eval._scene_mjcf import scene_model
from kinflow.eval._world import sim_options
from kinflow_testing import gripper_names

FRANKA_SQUEEZE = (15.0, 16.0)  # N per finger, the reference's hand closing on a 0.3 kg box


def _box_between_fingers(spec, mass=0.3, at=0.5):
    obj, pose, _ = box_between_fingers(spec, mass=mass, at=at)
    return obj, pose


def _close(spec, obj, pose, cfg=EvalConfig()):
    p = close_on(spec, obj, pose, cfg)
    return p.deepest, p.final, p.force


@pytest.mark.parametrize("name", gripper_names())
def test_closing_on_a_box_stops_at_its_surface(name):
    spec = registry.get(name)
    if len(spec.contacts) < 2:
        pytest.skip(f"{name}: fewer than two contact candidates, no box between fingers")
    for at in (0.5, 0.7, 0.85):  # the first box the closing fingers reach
        obj, pose = _box_between_fingers(spec, at=at)
        deepest, final, force = _close(spec, obj, pose)
        if force:
            break
    assert force, f"{name}: the fingers never reached the box"
    assert final <= 1e-3, f"{name}: the closed fingers sit {1000 * final:.2f} mm inside the box"
    assert deepest <= 3e-3, f"{name}: a finger struck {1000 * deepest:.2f} mm into the box while closing"


@pytest.mark.parametrize("name", [n for n in gripper_names() if n in ("franka", "viperx")])
def test_parallel_jaw_each_finger_squeezes_and_holds(name):
    spec = registry.get(name)
    obj, pose = _box_between_fingers(spec, at=0.25)  # fingers stop early: the motors reach their force limit
    _, _, force = _close(spec, obj, pose)
    fingers = sorted({c.link for c in spec.contacts})
    per_finger = [force.get(f"gripper/{f}", 0.0) for f in fingers]
    assert min(per_finger) > 0.9 * max(per_finger), f"{name}: unequal squeeze {per_finger}"
    if name == "franka":  # the reference's figure, within 10 %
        lo, hi = FRANKA_SQUEEZE
        assert 0.9 * lo <= min(per_finger) and max(per_finger) <= 1.1 * hi, per_finger
    grasps = GraspSet(name, np.eye(4)[None], spec.q_open[None], ["box"])
    res = impulse_test(PlacedObject(object=obj, pose=pose), spec, grasps, EvalConfig(), workers=1)
    assert res.reasons == ["held"], res.reasons


def test_sim_params_reach_the_model():
    """Per-joint damping / armature / frictionloss, per-link contact classes, one motor per finger
    and no mimic constraint on an independent joint, as the Franka spec declares them."""
    spec = registry.get("franka")
    model, h = gripper_model(spec)
    for jn in ("finger_joint1", "finger_joint2"):
        j = model.joint(f"gripper/{jn}")
        dof = model.jnt_dofadr[j.id]
        assert (model.dof_damping[dof], model.dof_armature[dof], model.dof_frictionloss[dof]) == (100.0, 1.0, 1.0)
    assert model.neq == 1  # the base weld only: the fingers are not tied by their mimic
    assert model.nu == 2 and np.allclose(model.actuator_forcerange, [[-15, 15], [-15, 15]])
    pads = [g for g in h.geom_ids if model.body(model.geom_bodyid[g]).name.endswith("finger")]
    assert pads and np.allclose(model.geom_friction[pads], [1.5, 0.3, 0.1])
    np.testing.assert_allclose(h.ctrl_from_dofs, [[1.0], [1.0]])  # both motors follow the one DoF


def test_object_contacts_are_the_reference_objects():
    spec = registry.get("franka")
    box = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.02, 0.02, 0.02))], mass=0.1)
    scene = SceneSpec(id="s", objects=[PlacedObject(object=box, pose=Pose())])
    cfg = EvalConfig()
    model, h = scene_model(scene, spec, options=sim_options(cfg, gravity=False))
    g = int(h.geom_ids[0][0])
    assert model.geom_condim[g] == 4
    np.testing.assert_allclose(model.geom_solref[g], cfg.object_solref)
    np.testing.assert_allclose(model.geom_solimp[g, :3], cfg.object_solimp)
    np.testing.assert_allclose(model.geom_friction[g], (1.0, 0.3, 0.1))
    assert model.opt.noslip_iterations == cfg.impulse_noslip_iterations
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_MULTICCD
    lift, _ = scene_model(scene, spec, options=sim_options(cfg, gravity=True))
    assert lift.opt.noslip_iterations == cfg.noslip_iterations and lift.opt.tolerance == cfg.tolerance


def test_unlimited_servos_stay_unlimited():
    spec = registry.get("allegro")
    assert all(a.force_limit is None for a in spec.resolved_actuators())
    model, _ = gripper_model(spec)
    assert not model.actuator_forcelimited.any()


def test_reason_families_and_hints():
    from kinflow.eval import reason_hint, top_reasons

    counts = {"held": 50, "lost_contact_impulse_+x": 4, "lost_contact_impulse_-y": 3, "collision_at_pregrasp": 5,
              "collision_at_pregrasp/table": 5, "no_contact_after_close": 1}
    assert top_reasons(counts, 2) == [("lost_contact_impulse", 7), ("collision_at_pregrasp", 5)]
    assert top_reasons(counts, 5, families=False)[0] == ("collision_at_pregrasp", 5)
    assert "pads" in reason_hint("collision_at_pregrasp") and reason_hint("lost_contact_lift_step_900")
    assert reason_hint("held") == ""

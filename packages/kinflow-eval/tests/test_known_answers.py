"""Grasps whose verdict is known: centred grasps hold, distant ones touch nothing, buried ones collide."""

from __future__ import annotations

import numpy as np
import pytest
from kinflow.core import registry
from kinflow.eval import EvalConfig, Outcome, collision_check, evaluate, impulse_test, lift_test

# the reference protocol with shorter settle / lift phases (the verdicts below do not depend on them)
CFG = EvalConfig(impulse_settle_steps=200, lift_steps=1000, lift_height=0.1)


def test_franka_box_known_answers(helpers):
    scene = helpers.box_scene()
    # centred across the 5 cm side; the same 10 cm along the box's long axis; pads inside the box
    grasps = helpers.franka_grasps([(0, 0, 0.18), (0.10, 0, 0.18), (0, 0, 0.12)])
    res = evaluate(scene, "franka", grasps, CFG, workers=1)
    assert res["collision"].reasons == ["collision_free", "collision_free", "collision_at_pregrasp"]
    assert res["impulse"].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"]
    assert res["lift"].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"]
    lift = res["lift"]
    assert lift.info["object_rise"][0] > 0.08  # it really went up with the gripper
    assert 0.015 < lift.info["q_after_close"][0, 0] < 0.025  # fingers stopped on the 2.5 cm half-width
    assert res["collision"].info["collision_kind"][2, 0] == 0  # the buried grasp hits the target
    assert list(res["collision"].codes) == [Outcome.OK, Outcome.OK, Outcome.COLLISION]


def test_franka_collision_with_table_and_shifts(helpers):
    scene = helpers.box_scene()
    # fingertips (0.112 m below the hand) reach 1 mm into the table; 1.5 mm above it only the -z shift hits
    grasps = helpers.franka_grasps([(0.3, 0, 0.111), (0.3, 0, 0.1139)])
    res = collision_check(scene, "franka", grasps, workers=1)
    assert res.reasons == ["collision_at_pregrasp", "collision_at_shift_+z"]  # +z of the hand points down
    assert res.info["collision_kind"][0, 0] == 2  # the table
    np.testing.assert_allclose(res.info["penetration"][1, 5], 0.0021 - 0.0015, atol=2e-4)


def test_shadow_power_grasp_known_answers(helpers):
    scene = helpers.capsule_scene()
    # the power grasp; 10 cm back along the palm normal; 3 cm into the capsule
    grasps = helpers.shadow_grasps([(0, 0, 0), (-0.10, 0, 0), (0.03, 0, 0)])
    res = evaluate(scene, "shadow", grasps, CFG, workers=1)
    assert res["collision"].reasons == ["collision_free", "collision_free", "collision_at_pregrasp"]
    assert res["impulse"].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"]
    assert res["lift"].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"]
    assert res["lift"].info["object_rise"][0] > 0.08
    assert res["impulse"].info["n_contacts"][0].min() >= 2  # fingers and thumb on it in every direction


def test_results_per_phase_info(helpers):
    scene = helpers.box_scene()
    grasps = helpers.franka_grasps([(0, 0, 0.18), (0.10, 0, 0.18)])
    cfg = EvalConfig.quick()
    r = impulse_test(scene, "franka", grasps, cfg, workers=1)
    labels = r.config["check_labels"]
    assert labels == ["close"] + [f"impulse:{d}" for d in cfg.impulse_directions]
    assert r.info["contact"].shape == (2, 7)
    assert (r.info["contact"][0] == 1).all()
    assert r.info["contact"][1, 0] == 0 and (r.info["contact"][1, 1:] == -1).all()  # not simulated after failing
    assert r.info["decided_at"].tolist() == [-1, 0]
    lift = lift_test(scene, "franka", grasps, cfg, workers=1)
    assert lift.config["check_labels"][-1] == f"lift:{cfg.lift_steps}"
    assert np.isnan(lift.info["object_rise"][1])


def test_single_object_target_and_errors(helpers):
    scene = helpers.box_scene()
    obj = scene.objects[0]
    grasps = helpers.franka_grasps([(0, 0, 0.18)], object_id="")  # an empty id means the only object
    r = collision_check(obj, "franka", grasps, workers=1)  # a PlacedObject works as a one-object scene
    assert r.reasons == ["collision_free"] and r.object_ids.tolist() == ["box"]
    bad = helpers.franka_grasps([(0, 0, 0.18)], object_id="mug")
    with pytest.raises(ValueError, match=r"objects \['mug'\] are not in scene 'box-on-table'"):
        collision_check(scene, "franka", bad, workers=1)
    with pytest.raises(ValueError, match="grasps are for 'franka', not 'shadow'"):
        collision_check(scene, registry.get("shadow"), bad, workers=1)

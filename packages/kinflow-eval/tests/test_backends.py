"""The backends give the same verdicts: the process pool equals in-process, and MJX agrees with CPU
MuJoCo on >= 95 % of grasps (primitive objects; MJX on CPU compiles slowly, so one function per test)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from kinflow.core import GraspSet
from kinflow.eval import EvalConfig, agreement, collision_check, lift_test

LIFT = EvalConfig(close_steps=200, lift_steps=100, lift_check_every=50, lift_height=0.02)


def test_process_pool_equals_in_process(helpers):
    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=6)
    a = lift_test(scene, "franka", grasps, LIFT, workers=1)
    b = lift_test(scene, "franka", grasps, LIFT, workers=2, chunk_size=2)
    assert a.reasons == b.reasons
    for k in a.info:
        np.testing.assert_array_equal(a.info[k], b.info[k], err_msg=k)
    assert len(set(a.reasons)) == 3  # held, no contact and collision all occur


@pytest.mark.slow
def test_mjx_agrees_with_cpu_collision(helpers):
    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=24, seed=1)
    cpu = collision_check(scene, "franka", grasps, workers=1)
    mjx = collision_check(scene, "franka", grasps, backend="mjx")
    assert mjx.backend == "mjx" and len(set(cpu.reasons)) >= 2
    assert agreement(cpu, mjx) >= 0.95, list(zip(cpu.reasons, mjx.reasons))
    free = cpu.success & mjx.success
    np.testing.assert_allclose(mjx.info["penetration"][free], cpu.info["penetration"][free], atol=2e-4)


@pytest.mark.slow
def test_mjx_agrees_with_cpu_lift(helpers):
    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=21, seed=2)
    cpu = lift_test(scene, "franka", grasps, LIFT, workers=1)
    mjx = lift_test(scene, "franka", grasps, LIFT, backend="mjx", chunk_size=21)
    assert len(set(cpu.reasons)) == 3
    assert agreement(cpu, mjx) >= 0.95, list(zip(cpu.reasons, mjx.reasons))
    assert agreement(cpu, mjx, level="code") >= 0.9
    assert (mjx.config["noslip_iterations"], mjx.config["noslip_iterations_used"]) == (3, 0)  # MJX has no noslip


@pytest.mark.slow
def test_mjx_worlds_of_one_structure_share_a_program(helpers):
    """Two boxes of different sizes compile one collision program; the second box's verdicts with the
    shared program equal those of a program compiled for it alone (nothing of the first box leaks)."""
    from kinflow.eval import _mjx, _protocols

    grasps = helpers.mixed_franka_grasps(n=12, seed=3)
    small, large = helpers.box_scene(), helpers.box_scene(half=(0.05, 0.04, 0.07), mass=0.3)
    # another object id too: names differ between the worlds (they must not split the cache)
    box2 = large.objects[0].object.model_copy(update={"id": "another_box"})
    large = large.model_copy(update={"objects": [large.objects[0].model_copy(update={"object": box2})]})
    grasps2 = GraspSet(grasps.gripper, grasps.poses, grasps.dofs, ["another_box"] * len(grasps))
    _mjx._PROGRAMS.clear()
    _protocols._DEVICE_WORLDS.clear()
    first = collision_check(small, "franka", grasps, backend="mjx")
    shared = collision_check(large, "franka", grasps2, backend="mjx")
    assert not np.array_equal(first.info["penetration"], shared.info["penetration"])  # the sizes matter
    assert len(_mjx._PROGRAMS) == 1 and len(_protocols._DEVICE_WORLDS) == 2
    _mjx._PROGRAMS.clear()
    alone = collision_check(large, "franka", grasps2, backend="mjx")
    assert shared.reasons == alone.reasons
    np.testing.assert_array_equal(shared.info["penetration"], alone.info["penetration"])
    cpu = collision_check(large, "franka", grasps2, workers=1)
    assert agreement(cpu, shared) >= 0.95
    assert len(set(cpu.reasons)) >= 2


def test_solver_caps_reach_each_backends_model(helpers):
    """MJX worlds carry the MJX solver caps, CPU worlds MuJoCo's (the reference's) iterations, Warp
    worlds the CPU's unless capped."""
    from kinflow.core import registry
    from kinflow.eval._world import build_job, sim_options

    spec = registry.get("franka")
    cfg = EvalConfig(mjx_iterations=7, mjx_ls_iterations=3)
    opts = {"cpu": sim_options(cfg, gravity=True), "mjx": sim_options(cfg, gravity=True, mjx=True)}
    models = {k: build_job(helpers.box_scene(), spec, options=o)[1] for k, o in opts.items()}
    assert (models["cpu"].opt.iterations, models["cpu"].opt.ls_iterations, models["cpu"].opt.noslip_iterations) == (100, 50, 3)
    assert (models["mjx"].opt.iterations, models["mjx"].opt.ls_iterations, models["mjx"].opt.noslip_iterations) == (7, 3, 0)
    uncapped = sim_options(EvalConfig(mjx_iterations=None, mjx_ls_iterations=None), gravity=True, mjx=True)
    assert (uncapped.iterations, uncapped.ls_iterations) == (100, 50)
    # MuJoCo Warp: the CPU judge's model unless capped, noslip kept either way
    warp = sim_options(cfg, gravity=True, warp=True)
    assert (warp.iterations, warp.ls_iterations, warp.noslip_iterations) == (100, 50, 3)
    capped = sim_options(EvalConfig(warp_iterations=10), gravity=True, warp=True)
    assert (capped.iterations, capped.ls_iterations, capped.noslip_iterations) == (10, 50, 3)


@pytest.mark.slow
@pytest.mark.xfail(reason="MJX's slot queue (mjx_early_exit, off by default) lets the box fly off at the 100 N "
                          "-y pulse of grasp 3 (object_z -2 m, sim_unstable) where the fixed-batch program holds it, "
                          "since the judge's stiff object contacts (solref 0.001, condim 4); float32 sensitivity "
                          "or a queue defect, not yet found; not run by default (170 s on a 2-core CPU for a "
                          "known failure): KINFLOW_RUN_KNOWN_FAILURES=1 runs it",
                   strict=False, run=bool(os.environ.get("KINFLOW_RUN_KNOWN_FAILURES")))
def test_mjx_early_exit_matches_the_full_schedule(helpers):
    """Slots refilled as grasps are decided give the verdicts of running every grasp to the end, in
    fewer world-steps; rejected and failed grasps read the same as on the CPU."""
    from kinflow.eval import _protocols, impulse_test

    cfg = EvalConfig.quick()
    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=10, seed=4)
    _protocols._DEVICE_WORLDS.clear()
    full = impulse_test(scene, "franka", grasps, cfg, backend="mjx", chunk_size=4, early_exit=False)
    (world,) = _protocols._DEVICE_WORLDS.values()
    steps_full = world.steps_simulated
    early = impulse_test(scene, "franka", grasps, cfg.model_copy(update={"mjx_early_exit": True}), backend="mjx",
                         chunk_size=4)
    steps_early = world.steps_simulated - steps_full
    default = impulse_test(scene, "franka", grasps, cfg, backend="mjx", chunk_size=4)  # early exit requested, queue off
    assert world.steps_simulated - steps_full - steps_early == steps_full
    assert default.reasons == full.reasons, (default.reasons, full.reasons, early.reasons)
    assert len(set(full.reasons)) == 3
    assert early.reasons == full.reasons
    assert steps_early < 0.8 * steps_full, (steps_early, steps_full)
    same = early.success
    np.testing.assert_allclose(early.info["object_z"][same], full.info["object_z"][same], atol=2e-3)
    np.testing.assert_array_equal(early.info["decided_at"], full.info["decided_at"])
    cpu = impulse_test(scene, "franka", grasps, cfg, workers=1)
    assert agreement(cpu, early) >= 0.9
    np.testing.assert_array_equal(np.isnan(early.info["object_z"]), np.isnan(cpu.info["object_z"]))

"""The MuJoCo Warp backend simulates the CPU judge's own model (noslip included), so its verdicts
equal the CPU's; here on Warp's CPU device with primitive objects (the first run compiles Warp's
kernels, ≈ 30 s, cached on disk after that)."""

from __future__ import annotations

import numpy as np
import pytest
from kinflow.eval import EvalConfig, agreement, collision_check, impulse_test, lift_test

pytest.importorskip("mujoco_warp", reason="the warp backend needs kinflow-eval[warp] (MuJoCo Warp)")

LIFT = EvalConfig(close_steps=200, lift_steps=100, lift_check_every=50, lift_height=0.02)


def test_warp_gives_the_cpu_verdicts_in_every_protocol(helpers):
    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=9, seed=5)
    cpu = collision_check(scene, "franka", grasps, workers=1)
    warp = collision_check(scene, "franka", grasps, backend="warp")
    assert warp.backend == "warp" and len(set(cpu.reasons)) == 2
    assert warp.reasons == cpu.reasons
    np.testing.assert_allclose(warp.info["penetration"], cpu.info["penetration"], atol=1e-4)
    np.testing.assert_array_equal(warp.info["collision_kind"], cpu.info["collision_kind"])

    quick = EvalConfig.quick()
    cpu = impulse_test(scene, "franka", grasps, quick, workers=1)
    warp = impulse_test(scene, "franka", grasps, quick, backend="warp")
    assert len(set(cpu.reasons)) == 3
    assert warp.reasons == cpu.reasons, list(zip(cpu.reasons, warp.reasons))
    # the CPU layout: checks after a grasp's deciding one are not simulated (-1 / NaN) on both
    np.testing.assert_array_equal(warp.info["contact"], cpu.info["contact"])
    np.testing.assert_array_equal(np.isnan(warp.info["object_z"]), np.isnan(cpu.info["object_z"]))
    z = ~np.isnan(cpu.info["object_z"])
    np.testing.assert_allclose(warp.info["object_z"][z], cpu.info["object_z"][z], atol=2e-3)
    assert warp.config["noslip_iterations_used"] == cpu.config["noslip_iterations_used"] == 3

    cpu = lift_test(scene, "franka", grasps, LIFT, workers=1)
    warp = lift_test(scene, "franka", grasps, LIFT, backend="warp", chunk_size=4)  # 3 chunks, the last padded
    assert len(set(cpu.reasons)) == 3
    assert agreement(cpu, warp) >= 0.95, list(zip(cpu.reasons, warp.reasons))
    np.testing.assert_array_equal(warp.info["decided_at"], cpu.info["decided_at"])


def test_warp_early_exit_stops_a_batch_once_every_grasp_is_decided(helpers):
    """Missed and colliding grasps only: with early exit the batch stops after the close check;
    the verdicts equal those of the whole schedule."""
    from kinflow.eval import _protocols

    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=6, seed=6)
    failing = grasps.subset([i for i in range(6) if i % 3])
    quick = EvalConfig.quick()
    _protocols._DEVICE_WORLDS.clear()
    full = impulse_test(scene, "franka", failing, quick, backend="warp", early_exit=False)
    (world,) = _protocols._DEVICE_WORLDS.values()
    steps_full = world.steps_simulated
    early = impulse_test(scene, "franka", failing, quick, backend="warp")
    steps_early = world.steps_simulated - steps_full
    assert early.reasons == full.reasons
    assert set(full.reasons) == {"no_contact_after_close", "collision_at_pregrasp"}
    assert 0 < steps_early < steps_full / 2, (steps_early, steps_full)  # the close phase only


def test_warp_reruns_a_batch_that_overflows_its_contacts(helpers):
    """One contact slot per world cannot hold a Franka grasp's contacts: the batch runs again with
    more room and gives what a world with room to spare gives."""
    from kinflow.core import registry
    from kinflow.eval._protocols import _setup
    from kinflow.eval._warp import WarpWorld
    from kinflow.eval._world import build_job, grasp_batch, sim_options

    scene = helpers.box_scene()
    grasps = helpers.mixed_franka_grasps(n=3, seed=7)
    scene, spec, targets, cfg = _setup(scene, registry.get("franka"), grasps, None)
    job, model = build_job(scene, spec, options=sim_options(cfg, gravity=False))
    batch = grasp_batch(job, model, spec, grasps, targets, spec.q_open)
    tight = WarpWorld(job, model, chunk=4, contacts_per_world=1)
    roomy = WarpWorld(job, model, chunk=4, contacts_per_world=64)
    a, b = tight.collision(batch, 0.002), roomy.collision(batch, 0.002)
    assert tight.contacts_per_world > 1
    np.testing.assert_allclose(a["penetration"], b["penetration"], atol=1e-6)
    np.testing.assert_array_equal(a["collision_kind"], b["collision_kind"])
    assert (a["penetration"] > 0).any()


def test_warp_capacity_check_sees_a_fill_between_two_reads(helpers):
    """Close a Franka grasp on the box, then open it: contacts rise and fall back to none within
    one stretch of steps. The capacity check sees the largest count of any step (read step by
    step for the reference), so a batch that filled its room mid-stretch is caught although the
    last step's count is low."""
    from kinflow.core import registry
    from kinflow.eval._protocols import _setup
    from kinflow.eval._warp import WarpWorld
    from kinflow.eval._world import build_job, grasp_batch, sim_options

    grasps = helpers.mixed_franka_grasps(n=1, seed=7)  # a centred grasp that holds
    scene, spec, targets, cfg = _setup(helpers.box_scene(), registry.get("franka"), grasps, None)
    job, model = build_job(scene, spec, options=sim_options(cfg, gravity=False))
    batch = grasp_batch(job, model, spec, grasps, targets, spec.q_open)

    def close_then_open(world, stepwise):
        slot = world._get(1)
        d = slot["d"]
        world._place(slot, batch)
        counts = [int(d.nacon.numpy()[0])]
        ctrl = np.zeros((1, model.nu), np.float32)
        for n, target in ((300, batch.ctrl_closed), (600, batch.ctrl_grasp[0])):
            ctrl[0, job.actuator_ids] = target
            d.ctrl.assign(ctrl)
            for k in [1] * n if stepwise else [n]:
                world._step(slot, k)
                counts.append(int(d.nacon.numpy()[0]))
        return counts, slot

    counts, _ = close_then_open(WarpWorld(job, model, chunk=1), stepwise=True)
    _, slot = close_then_open(WarpWorld(job, model, chunk=1), stepwise=False)
    assert max(counts) >= 4 and counts[-1] == 0, counts  # the stiff pads on the box: 4 or more contacts
    assert int(slot["peak"].numpy()[0]) == max(counts)
    tight = WarpWorld(job, model, chunk=1, contacts_per_world=max(counts) - 2)
    last, slot = close_then_open(tight, stepwise=False)
    assert last[-1] < slot["d"].naconmax and tight._full(slot)


@pytest.mark.slow
def test_warp_dexterous_power_grasp_holds(helpers):
    """The hand-built Shadow power grasp on a capsule holds under Warp as on the CPU; the same
    grasp 10 cm back along the palm normal touches nothing."""
    scene = helpers.capsule_scene()
    grasps = helpers.shadow_grasps([(0, 0, 0), (-0.10, 0, 0)])
    quick = EvalConfig.quick()
    cpu = impulse_test(scene, "shadow", grasps, quick, workers=1)
    warp = impulse_test(scene, "shadow", grasps, quick, backend="warp")
    assert cpu.reasons == ["held", "no_contact_after_close"]
    assert warp.reasons == cpu.reasons

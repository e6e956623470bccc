"""Every registered gripper runs each protocol (tiny step counts): a new plugin gets this for free."""

from __future__ import annotations

import numpy as np
import pytest
from kinflow.core import GraspSet, registry
from kinflow.eval import EvalConfig, Outcome, evaluate
from kinflow_testing import gripper_names

TINY = EvalConfig(close_steps=20, impulse_pulses=1, impulse_free_steps=2, impulse_settle_steps=10, lift_steps=40,
                  lift_check_every=20, lift_height=0.02)


@pytest.mark.parametrize("name", gripper_names())
def test_every_protocol_runs(name, helpers):
    spec = registry.get(name)
    scene = helpers.box_scene(half=(0.03, 0.03, 0.03), mass=0.1)
    P = np.tile(np.eye(4), (2, 1, 1))
    P[0, :3, 3] = (0.0, 0.0, 0.4)  # far above the box: touches nothing
    P[1, :3, 3] = (0.0, 0.0, 0.03)  # the base at the box centre: buried
    grasps = GraspSet(name, P, np.tile(spec.q_open, (2, 1)), ["box", "box"])
    res = evaluate(scene, spec, grasps, TINY, workers=1)
    assert res["collision"].reasons == ["collision_free", "collision_at_pregrasp"]
    for p in ("impulse", "lift"):
        r = res[p]
        assert r.reasons == ["no_contact_after_close", "collision_at_pregrasp"], p
        assert r.codes.tolist() == [Outcome.NO_CONTACT, Outcome.COLLISION]
        assert r.info["q_after_close"].shape == (2, spec.n_dofs)
        assert np.all(np.isfinite(r.info["q_after_close"][0]))
        q = r.info["q_after_close"][0]
        assert np.all(q >= spec.lower - 0.05) and np.all(q <= spec.upper + 0.05)  # joint limits hold in simulation

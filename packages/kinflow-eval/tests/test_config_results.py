"""EvalConfig defaults, protocol schedules, verdict rules and the result files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from kinflow.eval import (
    EvalConfig,
    GraspResults,
    Outcome,
    agreement,
    impulse_schedule,
    lift_schedule,
)
from kinflow.eval._schedule import decide_collision, decide_dynamic, vocabulary
from pydantic import ValidationError


def test_defaults_are_the_reference_protocol():
    c = EvalConfig()
    assert (c.collision_shift, c.impulse_force, c.impulse_pulses, c.impulse_pulse_steps, c.impulse_free_steps,
            c.impulse_settle_steps) == (0.002, 100.0, 5, 1, 10, 500)
    assert (c.lift_height, c.lift_steps, c.lift_check_every, c.timestep, c.impratio, c.noslip_iterations) == (
        0.3, 3000, 100, 0.001, 3.0, 3)
    assert c.directions == ("+x", "-x", "+y", "-y", "+z", "-z") and c.close_steps is None
    with pytest.raises(ValidationError, match="frozen"):
        c.impulse_force = 5.0
    with pytest.raises(ValidationError, match="impulse_forse"):
        EvalConfig(impulse_forse=5.0)


def test_impulse_schedule_rows():
    s = impulse_schedule(EvalConfig(), close_steps=1000)
    assert s.n_steps == 1000 + 6 * (5 * 11 + 500)
    assert s.labels == ("close", "impulse:+x", "impulse:-x", "impulse:+y", "impulse:-y", "impulse:+z", "impulse:-z")
    assert s.check_steps.tolist() == [999 + k * 555 for k in range(7)]
    on = np.flatnonzero(np.abs(s.force).sum(1) > 0)
    assert len(on) == 30 and on[:2].tolist() == [1000, 1011]  # 1 step on, 10 free
    np.testing.assert_array_equal(s.force[1000], [100, 0, 0])
    np.testing.assert_array_equal(s.force[1000 + 555 * 5], [0, 0, -100])
    assert s.save.sum() == 1 and s.save[999] and np.flatnonzero(s.restore).tolist() == [1000 + 555 * k for k in range(1, 6)]
    assert (s.alpha == 1).all()  # 'step' closing: targets at q_closed from the first step
    # the CPU backend's run-length segments replay exactly the same rows
    rows = []
    for n, alpha, lift, force, restore, save, check in s.segments():
        rows += [(alpha, lift, force)] * n
    assert len(rows) == s.n_steps and rows[1000][2] == (100.0, 0.0, 0.0)


def test_lift_schedule_rows():
    c = EvalConfig(close_profile="linear")
    s = lift_schedule(c, close_steps=300)
    assert s.n_steps == 3300 and len(s.labels) == 31 and s.labels[-1] == "lift:3000"
    assert s.alpha[0] == pytest.approx(1 / 300) and s.alpha[299] == 1.0
    assert s.lift[299] == 0 and s.lift[300] == pytest.approx(0.3 / 3000) and s.lift[-1] == pytest.approx(0.3)
    assert s.check_steps.tolist() == [299] + [299 + 100 * k for k in range(1, 31)]
    assert vocabulary("lift", s.labels)[3] == "lost_contact_lift_step_100"


def test_the_closing_profile_is_the_grippers_unless_the_config_says():
    """``motion.close_profile`` of the spec decides how the judge closes; ``EvalConfig.close_profile``
    overrides it for every gripper; a result file records the profile that was used."""
    from kinflow.core import registry
    from kinflow.eval._protocols import _config_record

    spec = registry.get("franka")
    ramped = spec.model_copy(update={"motion": spec.motion.model_copy(update={"close_profile": "linear"})})
    cfg = EvalConfig()
    for sp, want in ((spec, "step"), (ramped, "linear")):
        assert cfg.resolved_close_profile(sp) == want
        assert _config_record(cfg, sp, "cpu")["close_profile_resolved"] == want
        s = impulse_schedule(cfg, cfg.resolved_close_steps(sp), cfg.resolved_close_profile(sp))
        assert (s.alpha[:1000] == 1).all() if want == "step" else s.alpha[0] == pytest.approx(1e-3)
    assert EvalConfig(close_profile="step").resolved_close_profile(ramped) == "step"
    with pytest.raises(ValueError, match="close profile"):
        impulse_schedule(cfg, 10, "ramp")


def test_decide_rules():
    cfg = EvalConfig()
    s = lift_schedule(EvalConfig(lift_steps=300), close_steps=10)  # checks: close, lift:100, lift:200, lift:300
    C = len(s.labels)
    pen = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])
    contact = np.ones((6, C), np.int8)
    unstable = np.zeros((6, C), bool)
    contact[2, 0] = 0
    contact[3, 2:] = 0
    unstable[4, 1] = True
    rise = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.01])
    codes, reasons, at = decide_dynamic(s, pen, contact, unstable, rise, cfg)
    voc = vocabulary("lift", s.labels)
    assert [voc[r] for r in reasons] == ["held", "collision_at_pregrasp", "no_contact_after_close",
                                         "lost_contact_lift_step_200", "sim_unstable", "dropped"]
    assert codes.tolist() == [Outcome.OK, Outcome.COLLISION, Outcome.NO_CONTACT, Outcome.LOST_CONTACT,
                              Outcome.UNSTABLE, Outcome.DROPPED]
    assert at.tolist() == [-1, -1, 0, 2, 1, -1]
    pen7 = np.zeros((3, 7))
    pen7[1, 4] = 0.001
    pen7[2, [0, 3]] = 0.01
    codes, reasons = decide_collision(pen7, 1e-4)
    assert [vocabulary("collision")[r] for r in reasons] == ["collision_free", "collision_at_shift_-y", "collision_at_pregrasp"]


def test_results_npz_and_json_roundtrip(tmp_path):
    voc = vocabulary("collision")
    r = GraspResults("collision", "franka", [0, 1, 1], [0, 1, 3], voc, ["a", "b", "a"],
                     {"penetration": np.zeros((3, 7), np.float32)}, {"collision_shift": 0.002}, "cpu", "scene-1")
    p = r.save(tmp_path / "r.npz")
    with np.load(p, allow_pickle=False) as z:  # nothing pickled
        assert "info.penetration" in z.files
    back = GraspResults.load(p)
    assert back.reasons == ["collision_free", "collision_at_pregrasp", "collision_at_shift_-x"]
    assert back.config == {"collision_shift": 0.002} and back.scene_id == "scene-1"
    np.testing.assert_array_equal(back.codes, r.codes)
    assert agreement(r, back) == 1.0 and agreement(r, back.subset([0, 0, 0])) == pytest.approx(1 / 3)
    summary = json.loads(r.save_json(tmp_path / "r.json").read_text())
    assert summary["n"] == 3 and summary["success"] == 1 and summary["codes"]["collision"] == 2
    assert summary["reasons"] == {"collision_free": 1, "collision_at_pregrasp": 1, "collision_at_shift_-x": 1}
    with pytest.raises(ValueError, match="reason id outside the vocabulary"):
        GraspResults("collision", "franka", [0], [99], voc)

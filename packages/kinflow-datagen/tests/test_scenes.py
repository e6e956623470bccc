"""Scenes: determinism, settling, removal reasons, the saved schema."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kinflow.core import SceneSpec, TableSpec
from kinflow.datagen import DatagenWarning, SceneConfig, generate_scene
from kinflow.datagen._scenes import _attempt
from kinflow.eval import scene_model
from pydantic import ValidationError

FAST = dict(max_settle_steps=1000, resettle_rounds=0)


def test_same_seed_same_scene(library, scene):
    again = generate_scene(library, seed=4)
    assert again.model_dump_json() == scene.model_dump_json()
    other = generate_scene(library, seed=5)
    assert other.model_dump_json() != scene.model_dump_json()


def test_scene_is_settled_on_the_table(scene):
    cfg = SceneConfig()
    assert 1 <= len(scene.objects) + len(scene.removed) <= 7
    assert scene.seed == 4 and scene.provenance["generator"] == "kinflow.datagen.generate_scene"
    assert len({o.object.id for o in scene.objects}) == len(scene.objects)
    model, handle = scene_model(scene)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    com = data.xipos[handle.body_ids].copy()
    assert np.all(np.abs(com[:, :2]) < cfg.area_half_extent) and np.all(com[:, 2] > 0)
    mujoco.mj_step(model, data, nstep=200)  # at rest: nothing moves much when simulated on
    assert np.abs(data.xipos[handle.body_ids] - com).max() < 0.005


def test_objects_outside_the_area_are_removed_with_the_reason(library):
    cfg = SceneConfig(n_objects=(3, 3), spawn_half_extent=0.38, area_half_extent=0.05, **FAST)
    s = generate_scene(library, seed=1, config=cfg)
    assert s.removed and all("left the table area" in r.reason or "fell off" in r.reason for r in s.removed)
    assert all("limit is |x|, |y| < 0.05 m" in r.reason for r in s.removed if "left" in r.reason)
    assert {r.id for r in s.removed}.isdisjoint({o.object.id for o in s.objects})


def test_objects_that_fall_off_or_never_settle_are_removed(library):
    tiny_table = SceneConfig(n_objects=(2, 2), table=TableSpec(half_extents=(0.02, 0.02, 0.02)), min_objects=0, **FAST)
    s = generate_scene(library, seed=2, config=tiny_table)
    assert any("fell off the table" in r.reason for r in s.removed)
    restless = SceneConfig(n_objects=(2, 2), max_settle_steps=25, rest_checks=4, resettle_rounds=0, min_objects=0)
    s = generate_scene(library, seed=3, config=restless)
    restless_reasons = [r.reason for r in s.removed if "did not come to rest" in r.reason]
    assert len(s.removed) == 2 and not s.objects  # 25 steps allow one check: nothing can be at rest
    assert len(restless_reasons) == 2
    for reason in restless_reasons:
        assert reason.startswith("did not come to rest within 25 settle steps (at rest means under 0.005 m/s and "
                                 "0.1 rad/s for 4 consecutive checks 25 steps apart; it was for the last ")
    assert any("for the last 1 check;" in r for r in restless_reasons)  # still, yet one check is not enough


def test_config_errors_name_the_fields():
    with pytest.raises(ValidationError, match=r"SceneConfig: n_objects must be \(low, high\) with 1 <= low <= high, "
                                              r"got \(5, 3\)"):
        SceneConfig(n_objects=(5, 3))
    with pytest.raises(ValidationError, match=r"min_objects=4 can never be met when at most n_objects\[1\]=3"):
        SceneConfig(n_objects=(1, 3), min_objects=4)
    assert SceneConfig(n_objects=(1, 3), min_objects=3).min_objects == 3  # fewer dropped: redrawn


def test_too_few_objects_after_every_attempt_is_recorded(library):
    cfg = SceneConfig(n_objects=(3, 3), spawn_half_extent=0.15, area_half_extent=0.07, min_objects=3, max_attempts=3,
                      **FAST)
    kept = [len(_attempt(library, np.random.default_rng(np.random.SeedSequence([3, a])), cfg, None)[0])
            for a in range(3)]
    assert kept == [0, 1, 0]  # no attempt keeps 3; the second keeps the most
    with pytest.warns(DatagenWarning, match=r"scene 'short' \(seed 3\) keeps 1 object, fewer than min_objects=3, "
                                            r"after max_attempts=3 attempts; kept attempt 1"):
        s = generate_scene(library, seed=3, config=cfg, scene_id="short")
    assert len(s.objects) == 1 and s.provenance["attempt"] == 1
    assert s.provenance["warnings"] == [
        "scene 'short' (seed 3) keeps 1 object, fewer than min_objects=3, after max_attempts=3 attempts; "
        "kept attempt 1, the one with the most"]
    assert SceneSpec.model_validate_json(s.model_dump_json()).provenance["warnings"] == s.provenance["warnings"]


def test_scene_round_trips_as_json(scene, tmp_path):
    path = scene.save(tmp_path / "s.json")
    loaded = SceneSpec.load(path)
    assert loaded == scene
    _, handle = scene_model(loaded)
    assert handle.object_ids == tuple(o.object.id for o in scene.objects)


def test_empty_library_is_an_error():
    with pytest.raises(ValueError, match="object library is empty"):
        generate_scene([], seed=0)

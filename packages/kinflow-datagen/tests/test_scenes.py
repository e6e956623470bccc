"""Scenes: determinism, settling, removal reasons, the saved schema."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kinflow.core import SceneSpec, TableSpec
from kinflow.datagen import SceneConfig, generate_scene
from kinflow.eval import scene_model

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
    assert s.removed and all("did not come to rest within 25 settle steps" in r.reason
                             for r in s.removed if "table" not in r.reason)


def test_scene_round_trips_as_json(scene, tmp_path):
    path = scene.save(tmp_path / "s.json")
    loaded = SceneSpec.load(path)
    assert loaded == scene
    _, handle = scene_model(loaded)
    assert handle.object_ids == tuple(o.object.id for o in scene.objects)


def test_empty_library_is_an_error():
    with pytest.raises(ValueError, match="object library is empty"):
        generate_scene([], seed=0)

"""The shipped model grasps: on a simple fixed scene it samples collision-free Franka grasps that
hold in the reference lift test.

The scene is one object alone on the table, seen by the datagen's four-camera ring at the
resolution of the model's training data; grasps are sampled as ``kinflow sample`` does (collision-
aware and contact guidance) until ``COLLISION_FREE`` pass the collision check, and those are
lift-tested with the reference protocol (``EvalConfig()``), as the paper's evaluation does: no
other filter.

Both sampler seeds' grasps are pooled (40 per scene): on an AMD EPYC 2-core machine seed 0 alone
held 15 of 20 on the box, seed 1 19 of 20 (2026-12-24, late; the cylinder 17 and 20).

Measured 2026-12-24 (2-core CPU), sampler seeds 0 and 1, jaws-small 0.3.0, rounds of 100 as the
benchmark's (so the compiled sampler is the one ``kinflow demo`` judges the model with): 19 and 20 of
20 held on the cylinder, 17 and 17 of 20 on the box (rounds of 64, 2026-12-23: 19 / 20 and 18 / 18).
Without contact guidance (2026-12-22) the same sampling
held 9 and 13 of 20 on the cylinder and 11 and 13 on the box, which is why this test used to
lift-test only grasps with at least 3 cloud points in their closing region (``kinflow sample
--min-occupancy 3``: 18 and 18 of 20 on both). jaws-small-multi, the better Franka model on held-out
scenes, finds only 6 collision-free grasps in 256 samples on the cylinder (5 of them held), so it
is not the Franka's default.
"""

from __future__ import annotations

import pytest

from kinflow.core import ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec

COLLISION_FREE = 20  # per sampler seed
SEEDS = (0, 1)
BOUND = 0.8
SCENES = {  # (primitive, the object's centre height on the table)
    "cylinder": (PrimitiveGeom(kind="cylinder", size=(0.03, 0.05)), 0.05),
    "box": (PrimitiveGeom(kind="box", size=(0.025, 0.035, 0.04)), 0.04),
}


@pytest.fixture(scope="module")
def shipped():
    pytest.importorskip("kinflow.models")
    from kinflow.core.train import load_model
    from kinflow.core.train._models import default_model

    m = default_model("franka")
    return m, *load_model(m.path)


@pytest.mark.parametrize("shape", sorted(SCENES))
def test_the_shipped_model_holds_on_a_simple_scene(shipped, shape):
    from kinflow.datagen import CloudConfig, scene_point_cloud
    from kinflow.eval import EvalConfig, lift_test
    from kinflow.pipeline._benchmark import _sample_scene
    from kinflow.pipeline._shipped import FRESH_RESOLUTION

    model, net, tcfg, _ = shipped
    prim, height = SCENES[shape]
    obj = ObjectSpec(id=shape, source="test", primitives=[prim], mass=0.2)
    scene = SceneSpec(id=shape, table=TableSpec(), objects=[PlacedObject(object=obj, pose=Pose(pos=(0.0, 0.0, height)))])
    cloud = scene_point_cloud(scene, CloudConfig(width=FRESH_RESOLUTION, height=FRESH_RESOLUTION,
                                                 n_points=tcfg.model.n_points))
    ecfg = EvalConfig()
    held, counts = 0, {}
    for seed in SEEDS:  # pooled: 20 grasps of one seed vary by ±2 held between CPUs' code generation
        gs, ok, pick, _ = _sample_scene(net, tcfg, "franka", scene, cloud, target=COLLISION_FREE, batch=100,
                                        max_rounds=3, seed=seed, ecfg=ecfg, backend="cpu", base_dir=None)
        assert len(pick) == COLLISION_FREE, f"{model.name}, seed {seed}: {len(pick)} of {len(gs)} samples collision-free"
        res = lift_test(scene, "franka", gs.subset(pick), ecfg)
        held += int(res.success.sum())
        counts[seed] = res.counts()
    n = COLLISION_FREE * len(SEEDS)
    assert held / n >= BOUND, f"{model.name} on the {shape}: {held} of {n} held {counts}"

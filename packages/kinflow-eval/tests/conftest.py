"""Scenes and grasps with known answers: primitive objects only, poses built by hand."""

from __future__ import annotations

import numpy as np
import pytest
from kinflow.core import (
    GraspSet,
    ObjectSpec,
    PlacedObject,
    Pose,
    PrimitiveGeom,
    SceneSpec,
    TableSpec,
    registry,
)

# Franka: fingers slide along the hand's y, pads 0.103 m down its z (the approach axis)
TOP_DOWN = np.diag([1.0, -1.0, -1.0])
# Shadow: palm x along world -z (across the fingers), palm normal (-y) toward +x, fingers along +y
PALM_SIDE = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
CAPSULE_R, CAPSULE_HALF = 0.025, 0.06
POWER_GRASP_OFFSET = np.array([0.01, -0.045, 0.115])  # capsule centre in the palm frame


def pose(R, pos, yaw: float = 0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ R
    T[:3, 3] = pos
    return T


def box_scene(half=(0.05, 0.025, 0.05), mass=0.2) -> SceneSpec:
    box = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=half)], mass=mass)
    return SceneSpec(id="box-on-table", table=TableSpec(), objects=[PlacedObject(object=box, pose=Pose(pos=(0, 0, half[2])))])


def capsule_scene() -> SceneSpec:
    cap = ObjectSpec(id="capsule", source="test", primitives=[PrimitiveGeom(kind="capsule", size=(CAPSULE_R, CAPSULE_HALF))],
                     mass=0.1)
    return SceneSpec(id="capsule-on-table", table=TableSpec(),
                     objects=[PlacedObject(object=cap, pose=Pose(pos=(0, 0, CAPSULE_R + CAPSULE_HALF)))])


def franka_grasps(positions, yaws=None, object_id="box") -> GraspSet:
    yaws = np.zeros(len(positions)) if yaws is None else yaws
    P = np.stack([pose(TOP_DOWN, p, y) for p, y in zip(positions, yaws)])
    return GraspSet("franka", P, np.full((len(P), 1), 0.04), [object_id] * len(P))


def mixed_franka_grasps(n=20, seed=0) -> GraspSet:
    """Near-centred grasps on the box (hold), far ones (touch nothing) and low ones (collide), in
    turn, with random yaw."""
    rng = np.random.default_rng(seed)
    pos, yaw = [], []
    for i in range(n):
        kind = i % 3
        x = rng.uniform(-0.025, 0.025) if kind == 0 else (rng.uniform(0.12, 0.2) if kind == 1 else rng.uniform(-0.03, 0.03))
        z = rng.uniform(0.175, 0.185) if kind < 2 else rng.uniform(0.11, 0.14)
        pos.append((x, rng.uniform(-0.004, 0.004), z))
        yaw.append(rng.uniform(-0.2, 0.2))
    return franka_grasps(pos, np.array(yaw))


def shadow_grasps(offsets_world) -> GraspSet:
    spec = registry.get("shadow")
    centre = np.array([0, 0, CAPSULE_R + CAPSULE_HALF])
    base = centre - PALM_SIDE @ POWER_GRASP_OFFSET
    P = np.stack([pose(PALM_SIDE, base + np.asarray(o)) for o in offsets_world])
    return GraspSet("shadow", P, np.tile(spec.q_open, (len(P), 1)), ["capsule"] * len(P))


@pytest.fixture
def helpers():
    """The module's helpers, for tests (importlib import mode keeps conftest out of sys.path)."""
    import types

    return types.SimpleNamespace(box_scene=box_scene, capsule_scene=capsule_scene, franka_grasps=franka_grasps,
                                 mixed_franka_grasps=mixed_franka_grasps,
                                 shadow_grasps=shadow_grasps, pose=pose, TOP_DOWN=TOP_DOWN)

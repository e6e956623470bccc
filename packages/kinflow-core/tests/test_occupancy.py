"""closing_occupancy: the cloud points a grasp would close on, from its contact points alone."""

from __future__ import annotations

import numpy as np
import pytest

from kinflow.core import GraspSet, kinematics, registry
from kinflow.core.train import closing_occupancy

WITH_CONTACTS = [g for g in registry.names() if registry.get(g).contacts]


def _tips(spec, q, T):
    kin = kinematics(spec)
    links = np.array([kin.link_index(c.link) for c in spec.contacts])
    local = np.array([c.point for c in spec.contacts])
    tips = np.asarray(kin.points(np.asarray(q, np.float32)[None], links, local), float)[0]
    return tips @ T[:3, :3].T + T[:3, 3]


@pytest.mark.parametrize("gripper", WITH_CONTACTS)
def test_points_between_the_contacts_count_and_points_elsewhere_do_not(gripper):
    spec = registry.get(gripper)
    rng = np.random.default_rng(0)
    q = 0.5 * (np.asarray(spec.lower) + np.asarray(spec.upper))
    T = np.eye(4)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    T[:3, :3] = R if np.linalg.det(R) > 0 else -R  # a random rotation
    T[:3, 3] = [0.1, -0.2, 0.3]
    tips = _tips(spec, q, T)
    centre = tips.mean(0)
    # 50 points on the segments from each contact point to the centroid: all in the region
    k = rng.integers(0, len(tips), 50)
    on = tips[k] + rng.uniform(0, 1, (50, 1)) * (centre - tips[k])
    far = centre + 0.5 + rng.uniform(0, 0.1, (30, 3))  # half a metre away: none
    gs = GraspSet(gripper, np.stack([T, T]), np.stack([q, q]))
    moved = T.copy()
    moved[:3, 3] += 1.0
    assert list(closing_occupancy(gs, np.concatenate([on, far]))) == [50, 50]
    assert closing_occupancy(GraspSet(gripper, moved[None], q[None]), np.concatenate([on, far]))[0] == 0
    # the table's points are not counted
    assert closing_occupancy(gs, on, table_height=float(on[:, 2].max()))[0] == 0


def test_a_parallel_jaw_counts_the_cylinder_between_its_pads():
    spec = registry.get("franka")
    q = np.asarray(spec.upper)  # open
    T = np.eye(4)
    a, b = _tips(spec, q, T)
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross(axis, [0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.cross(axis, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    mid = 0.5 * (a + b)
    pts = np.stack([mid, mid + 0.009 * side, mid + 0.011 * side, a - 0.02 * axis, mid + 0.03 * side])
    gs = GraspSet("franka", T[None], q[None])
    assert closing_occupancy(gs, pts)[0] == 2  # the centre and 9 mm off the axis; 11 mm, beyond a pad, 3 cm: out
    assert closing_occupancy(gs, pts, radius=0.012)[0] == 3
    assert len(closing_occupancy(GraspSet("franka", np.zeros((0, 4, 4)), np.zeros((0, 1))), pts)) == 0

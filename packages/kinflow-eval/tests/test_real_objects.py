"""Real meshes from ../shared: a YCB can (V-HACD STL) and a GSO bottle (three OBJ hulls)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from kinflow.core import MeshRef, ObjectSpec, PlacedObject, Pose, SceneSpec, TableSpec
from kinflow.eval import EvalConfig, evaluate, scene_model
from kinflow_testing import shared_assets

pytestmark = pytest.mark.shared_assets
CFG = EvalConfig(impulse_settle_steps=200, lift_steps=1000, lift_height=0.1)


def _extent(obj):
    model, h = scene_model(SceneSpec(id="probe", objects=[PlacedObject(object=obj, pose=Pose())]))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    pts = []
    for g in h.geom_ids[0]:
        m = model.geom_dataid[g]
        v = model.mesh_vert[model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        pts.append(v @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    pts = np.concatenate(pts)
    return len(h.geom_ids[0]), pts.min(0), pts.max(0)


def _franka_on(obj, helpers):
    n_geoms, lo, hi = _extent(obj)
    # centre the object's footprint on the origin, resting on the table
    pos = (-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2])
    scene = SceneSpec(id=f"{obj.id}-on-table", table=TableSpec(), objects=[PlacedObject(object=obj, pose=Pose(pos=pos))])
    top = hi[2] - lo[2]
    z = top + 0.075  # palm 9 mm above the top, pads 0.103 m below the hand
    grasps = helpers.franka_grasps([(0, 0, z), (0.15, 0, z), (0, 0, z - 0.06)], object_id=obj.id)
    return n_geoms, scene, grasps


def test_ycb_soup_can_vhacd_stl(helpers):
    path = shared_assets("objects/ycb_elpis/005_tomato_soup_can/google_16k/textured_vhacd.stl")
    soup = ObjectSpec(id="soup", source="ycb", collision=[MeshRef(path=str(path))], mass=0.35)
    n_geoms, scene, grasps = _franka_on(soup, helpers)
    # a V-HACD STL holds its hulls as one triangle soup: MuJoCo makes one convex hull of all of it,
    # which for a can is the can (6.7 cm across)
    _, lo, hi = _extent(soup)
    assert n_geoms == 1 and np.allclose(hi[:2] - lo[:2], 0.067, atol=0.003)
    res = evaluate(scene, "franka", grasps, CFG, workers=2)  # also exercises the process pool
    for p in ("impulse", "lift"):
        assert res[p].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"], p
    assert res["collision"].reasons[:2] == ["collision_free", "collision_free"]


def test_gso_bottle_three_hulls(helpers):
    folder = shared_assets("objects/gso_object_sim/Beta_Glucan")
    hulls = sorted(folder.glob("model_collision_*.obj"))
    bottle = ObjectSpec(id="beta_glucan", source="gso", collision=[MeshRef(path=str(h)) for h in hulls], mass=0.2)
    n_geoms, scene, grasps = _franka_on(bottle, helpers)
    assert n_geoms == 3
    res = evaluate(scene, "franka", grasps, CFG, workers=1)
    for p in ("impulse", "lift"):
        assert res[p].reasons == ["held", "no_contact_after_close", "collision_at_pregrasp"], p
    assert res["lift"].info["object_rise"][0] > 0.08

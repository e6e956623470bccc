"""Objects: the procedural set, mesh checks, hull limits, the CoACD cache, YCB and GSO folders."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from kinflow.core import Pose
from kinflow.datagen import (
    KINDS,
    MAX_HULL_VERTICES,
    MeshError,
    collision_meshes,
    convex_decomposition,
    detect_source,
    load_gso,
    load_mesh_folder,
    load_ycb,
    mesh_object,
    object_mass,
    procedural_objects,
    simplify_hull,
    visual_mesh,
)
from kinflow.datagen._procedural import MASS_RANGE, SIZE_RANGE
from kinflow.eval import scene_model
from kinflow_testing import shared_assets

PRIMITIVE_KINDS = {"box", "cylinder", "sphere", "capsule"}


def _kind(obj) -> str:
    return obj.source.split(":")[1]


def _mujoco_mass(obj) -> float:
    model, handle = scene_model(objects=[(obj, Pose())])
    return float(model.body_mass[handle.body_ids[0]])


def test_procedural_set_has_every_kind(library):
    assert len(library) >= 40
    assert {_kind(o) for o in library} == set(KINDS)
    assert len({o.id for o in library}) == len(library)


def test_procedural_is_deterministic_and_independent_of_n(tmp_path):
    a = procedural_objects(10, seed=3, out_dir=tmp_path / "a")
    b = procedural_objects(4, seed=3, out_dir=tmp_path / "b")
    c = procedural_objects(10, seed=4, out_dir=tmp_path / "c")
    strip = lambda o: o.model_dump(exclude={"visual": {"path"}, "collision": {"__all__": {"path"}}})
    assert [strip(o) for o in a[:4]] == [strip(o) for o in b]
    assert [strip(o) for o in a] != [strip(o) for o in c]


def test_sizes_and_masses_in_range(library):
    for obj in library:
        extent = float(visual_mesh(obj).extents.max())
        assert SIZE_RANGE[0] - 1e-3 <= extent <= SIZE_RANGE[1] + 1e-3, (obj.id, extent)
        mass = _mujoco_mass(obj)  # MuJoCo's own mass from density × geometry
        assert MASS_RANGE[0] * 0.98 <= mass <= MASS_RANGE[1] * 1.02, (obj.id, mass)
        assert mass == pytest.approx(object_mass(obj), rel=0.02), obj.id


def test_primitives_stay_primitives_and_meshes_are_watertight_hulls(library):
    for obj in library:
        if _kind(obj) in PRIMITIVE_KINDS:
            assert obj.primitives and not obj.collision and obj.visual is None, obj.id
            continue
        assert obj.collision and not obj.primitives and obj.visual is not None, obj.id
        assert visual_mesh(obj).is_watertight, obj.id
        for hull in collision_meshes(obj):
            assert len(hull.vertices) <= MAX_HULL_VERTICES
            assert hull.volume == pytest.approx(hull.convex_hull.volume, rel=1e-6)  # convex


def test_simplify_hull_keeps_budget_and_extent():
    pts = np.random.default_rng(0).normal(size=(2000, 3)) * [0.05, 0.03, 0.02]
    hull = simplify_hull(pts, 64)
    assert len(hull.vertices) <= 64 and hull.is_watertight
    full = trimesh.convex.convex_hull(pts)
    assert np.allclose(hull.bounds, full.bounds, atol=0.003)
    assert hull.volume > 0.8 * full.volume


def test_coacd_is_cached_by_content(tmp_path, tiny_coacd):
    ring = trimesh.creation.annulus(r_min=0.02, r_max=0.04, height=0.03, sections=16)
    first = convex_decomposition(ring, tiny_coacd, cache_dir=tmp_path)
    assert not first.from_cache and len(first.hulls) > 1
    assert all(len(h.vertices) <= MAX_HULL_VERTICES for h in first.hulls)
    assert first.cache_path.suffix == ".npz" and first.cache_path.parent.parent == tmp_path
    np.load(first.cache_path, allow_pickle=False).close()
    again = convex_decomposition(ring, tiny_coacd, cache_dir=tmp_path)
    assert again.from_cache and again.cache_path == first.cache_path
    assert all(np.allclose(a.vertices, b.vertices) for a, b in zip(first.hulls, again.hulls))
    other = convex_decomposition(ring.copy().apply_scale(1.1), tiny_coacd, cache_dir=tmp_path)
    assert not other.from_cache and other.cache_path != first.cache_path


def test_mesh_checks_name_the_file(tmp_path):
    mm = tmp_path / "box_mm.stl"
    trimesh.creation.box(extents=(50, 60, 70)).export(mm)
    with pytest.raises(MeshError, match=r"box_mm\.stl.*millimetres"):
        mesh_object(mm)
    box = trimesh.creation.box(extents=(0.05, 0.06, 0.07))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])
    path = tmp_path / "open.obj"
    open_box.export(path)
    with pytest.raises(MeshError, match=r"open\.obj: not watertight"):
        mesh_object(path)
    bad = tmp_path / "garbage.ply"
    bad.write_text("not a mesh")
    with pytest.raises(MeshError, match=r"garbage\.ply"):
        mesh_object(bad)
    with pytest.raises(MeshError, match="mesh file not found"):
        mesh_object(tmp_path / "missing.obj")


def test_mesh_folder_loads_each_format(tmp_path, tiny_coacd):
    trimesh.creation.box(extents=(0.05, 0.04, 0.1)).export(tmp_path / "block.stl")
    trimesh.creation.icosphere(2, radius=0.03).export(tmp_path / "ball.ply")
    trimesh.creation.cylinder(0.02, 0.08).export(tmp_path / "can.glb")
    objs = load_mesh_folder(tmp_path, coacd=tiny_coacd, density=500.0)
    assert [o.id for o in objs] == ["ball", "block", "can"]
    block = objs[1]
    assert object_mass(block) == pytest.approx(500.0 * 0.05 * 0.04 * 0.1, rel=1e-3)
    assert _mujoco_mass(block) == pytest.approx(object_mass(block), rel=1e-3)


@pytest.mark.shared_assets
def test_ycb_objects_load_with_urdf_masses():
    root = shared_assets("objects/ycb_elpis")
    assert detect_source(root) == "ycb"
    from kinflow.datagen._objects import _ycb_masses

    masses = _ycb_masses(root)
    assert len(masses) == 29 and masses["003_cracker_box"] == pytest.approx(0.411)
    names = ["003_cracker_box", "011_banana", "025_mug"]
    objs = load_ycb(root, hulls="vhacd", names=names)
    assert [o.id for o in objs] == [f"ycb_{n}" for n in names]
    for obj, name in zip(objs, names):
        assert obj.visual.path.endswith("google_16k/textured.obj")
        assert all(len(h.vertices) <= MAX_HULL_VERTICES for h in collision_meshes(obj))
        assert _mujoco_mass(obj) == pytest.approx(masses[name], rel=1e-3)


@pytest.mark.shared_assets
def test_gso_objects_load_all_48():
    root = shared_assets("objects/gso_object_sim")
    assert detect_source(root) == "gso"
    objs = load_gso(root)
    assert len(objs) == 48
    for obj in objs:
        assert obj.id.startswith("gso_") and 1 <= len(obj.collision) <= 3
        assert all(len(h.vertices) <= MAX_HULL_VERTICES for h in collision_meshes(obj))
        assert 0.002 < object_mass(obj) < 10.0, obj.id
    _, handle = scene_model(objects=[(o, Pose(pos=(0.3 * k, 0, 0.2))) for k, o in enumerate(objs[:4])])
    assert len(handle.object_ids) == 4

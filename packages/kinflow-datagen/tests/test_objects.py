"""Objects: the procedural set, mesh checks, hull limits, the CoACD cache, YCB and GSO folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh
from kinflow.core import Pose
from kinflow.datagen import (
    KINDS,
    MAX_HULL_VERTICES,
    CoacdConfig,
    DatagenError,
    DatagenWarning,
    MeshError,
    check_mesh,
    collision_meshes,
    convex_decomposition,
    detect_source,
    load_gso,
    load_mesh,
    load_mesh_folder,
    load_ycb,
    mesh_object,
    object_mass,
    object_volume,
    procedural_objects,
    simplify_hull,
    visual_mesh,
)
from kinflow.datagen._procedural import MASS_RANGE, SIZE_RANGE
from kinflow.eval import scene_model
from kinflow_testing import shared_assets

YCB_LEMON = "014_lemon"  # nearly convex: default CoACD takes ~10 s on 2 cores
GSO_TAPE = "Shurtape_Gaffers_Tape_Silver_2_x_60_yd"  # a ring: the hole must stay open
# a cheaper CoACD run that still hits the hull-count cap on the tape (~3 s)
CAPPED_COACD = CoacdConfig(preprocess_resolution=30, resolution=1000, mcts_iterations=60, mcts_nodes=10,
                           mcts_max_depth=2, max_convex_hulls=8)

PRIMITIVE_KINDS = {"box", "cylinder", "sphere", "capsule"}


def _kind(obj) -> str:
    return obj.source.split(":")[1]


def _mujoco_mass(obj) -> float:
    model, handle = scene_model(objects=[(obj, Pose())])
    return float(model.body_mass[handle.body_ids[0]])


def _obj_vertices(path) -> np.ndarray:
    """The ``v`` lines of an OBJ file, read without trimesh."""
    rows = [line.split()[1:4] for line in Path(path).read_text().splitlines() if line.startswith("v ")]
    return np.asarray(rows, dtype=float)


def _check_hulls(obj, visual: trimesh.Trimesh, *, max_hulls: int, bounds_tol: float) -> list[trimesh.Trimesh]:
    """Convex pieces within the caps: ≤ 64 vertices, watertight, convex, together as large as the object."""
    hulls = collision_meshes(obj)
    assert 1 <= len(hulls) <= max_hulls, (obj.id, len(hulls))
    for h in hulls:
        assert len(h.vertices) <= MAX_HULL_VERTICES and h.is_watertight, obj.id
        assert h.volume == pytest.approx(h.convex_hull.volume, rel=1e-6), obj.id  # convex
    lo = np.min([h.bounds[0] for h in hulls], axis=0)
    hi = np.max([h.bounds[1] for h in hulls], axis=0)
    assert np.abs(lo - visual.bounds[0]).max() < bounds_tol and np.abs(hi - visual.bounds[1]).max() < bounds_tol, obj.id
    return hulls


def _no_coacd(monkeypatch):
    import coacd

    def fail(*a, **k):
        raise AssertionError("CoACD ran although the decomposition is cached")

    monkeypatch.setattr(coacd, "run_coacd", fail)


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
    sources = {
        "ball.ply": trimesh.creation.icosphere(2, radius=0.03),
        "block.stl": trimesh.creation.box(extents=(0.05, 0.04, 0.1)),
        "can.glb": trimesh.creation.cylinder(0.02, 0.08, sections=24),
        "ring.obj": trimesh.creation.annulus(r_min=0.015, r_max=0.035, height=0.02, sections=24),
    }
    for name, mesh in sources.items():
        mesh.export(tmp_path / name)
    objs = load_mesh_folder(tmp_path, coacd=tiny_coacd, density=500.0)
    assert [o.id for o in objs] == ["ball", "block", "can", "ring"]
    for obj, (name, src) in zip(objs, sources.items()):
        assert obj.visual.path.endswith(name) and obj.source == f"mesh:{tmp_path}"
        vis = visual_mesh(obj)
        assert len(vis.vertices) == len(src.vertices) and len(vis.faces) == len(src.faces), name  # welded back
        assert np.allclose(vis.bounds, src.bounds, atol=1e-6), name  # no unit or axis change
        assert check_mesh(vis).volume == pytest.approx(src.volume, rel=1e-6), name
        mass = 500.0 * src.volume
        assert object_mass(obj) == pytest.approx(mass, rel=1e-3), name
        assert _mujoco_mass(obj) == pytest.approx(mass, rel=1e-3), name
        _check_hulls(obj, src, max_hulls=tiny_coacd.max_convex_hulls, bounds_tol=2e-3)
    assert len(objs[3].collision) > 1  # the ring is not convex
    assert object_volume(objs[1]) == pytest.approx(0.05 * 0.04 * 0.1, rel=1e-3)  # a box: about one hull of itself


def test_mesh_folder_skips_a_bad_file_with_a_warning(tmp_path, tiny_coacd):
    trimesh.creation.box(extents=(0.05, 0.04, 0.1)).export(tmp_path / "block.stl")
    (tmp_path / "garbage.ply").write_text("not a mesh")
    trimesh.creation.box(extents=(50, 40, 100)).export(tmp_path / "in_mm.stl")
    with pytest.warns(DatagenWarning) as caught:
        objs = load_mesh_folder(tmp_path, coacd=tiny_coacd)
    assert [o.id for o in objs] == ["block"]
    messages = sorted(str(w.message) for w in caught if issubclass(w.category, DatagenWarning))
    assert len(messages) == 2
    assert messages[0].startswith(f"skipped mesh {tmp_path / 'garbage.ply'}: cannot read mesh")
    assert messages[1].startswith(f"skipped mesh {tmp_path / 'in_mm.stl'}: largest extent 100 m")
    assert "pass scale=0.001" in messages[1]
    with pytest.raises(MeshError, match=r"garbage\.ply: cannot read mesh"):
        load_mesh_folder(tmp_path, coacd=tiny_coacd, on_error="raise")
    (tmp_path / "block.stl").unlink()
    with pytest.warns(DatagenWarning), pytest.raises(MeshError, match=r"none of the 2 mesh files is usable \(.*garbage\.ply"):
        load_mesh_folder(tmp_path, coacd=tiny_coacd)


def test_hull_invariants_raise_errors(tmp_path, monkeypatch):
    pts = np.random.default_rng(0).normal(size=(200, 3))
    with pytest.raises(ValueError, match="simplify_hull: max_vertices must be at least 4, got 3"):
        simplify_hull(pts, 3)
    from kinflow.datagen import _meshes, _procedural

    monkeypatch.setattr(_meshes, "_hull", lambda p: trimesh.convex.convex_hull(pts))
    with pytest.raises(MeshError, match="simplify_hull: .* more than max_vertices=8"):
        simplify_hull(pts, 8)
    monkeypatch.undo()
    ball = trimesh.creation.icosphere(3, radius=0.05)  # 642 vertices: over the budget
    monkeypatch.setattr(_procedural, "_sample", lambda kind, rng: ((ball, [ball]), 0.1, ball.volume, "wood", 500.0))
    with pytest.raises(DatagenError, match=r"proc0_00_convex \(seed 0\): hull_00 has 642 vertices, more than the 64"):
        procedural_objects(1, kinds=("convex",), out_dir=tmp_path)
    assert not list(tmp_path.rglob("*.obj"))  # refused before any file is written


@pytest.mark.slow
@pytest.mark.shared_assets
def test_all_29_ycb_objects_load_with_urdf_masses():
    """The cheap path (the shipped V-HACD pieces) on every object: scale, mesh, masses, hull budget."""
    root = shared_assets("objects/ycb_elpis")
    assert detect_source(root) == "ycb"
    from kinflow.datagen._objects import _ycb_masses

    masses = _ycb_masses(root)
    assert len(masses) == 29 and masses["003_cracker_box"] == pytest.approx(0.411)
    assert all(0.005 <= m <= 1.5 for m in masses.values()), masses
    objs = load_ycb(root, hulls="vhacd")
    names = sorted(p.parent.parent.name for p in root.glob("*/google_16k/textured.obj"))
    assert len(names) == 29 and [o.id for o in objs] == [f"ycb_{n}" for n in names]
    for obj, name in zip(objs, names):
        assert obj.visual.path.endswith(f"{name}/google_16k/textured.obj") and obj.source == f"ycb:{name}"
        mesh = load_mesh(obj.visual.path)
        report = check_mesh(mesh, obj.visual.path)
        assert 0.04 <= max(report.extents) <= 0.35 and min(report.extents) >= 0.01, (name, report.extents)
        assert report.defect_edges <= 1e-3 * len(mesh.edges_unique) and report.volume > 0, name
        hulls = [_obj_vertices(r.path) for r in obj.collision]
        assert 50 <= len(hulls) <= 150, (name, len(hulls))  # V-HACD ships many small pieces
        assert max(len(v) for v in hulls) <= MAX_HULL_VERTICES, name
        allv = np.concatenate(hulls)
        assert np.abs(allv.min(0) - mesh.bounds[0]).max() < 0.006, name  # the pieces cover the object
        assert np.abs(allv.max(0) - mesh.bounds[1]).max() < 0.006, name
        model, handle = scene_model(objects=[(obj, Pose())])
        body = handle.body_ids[0]
        assert np.count_nonzero(model.geom_bodyid == body) == len(hulls), name  # every piece reaches MuJoCo
        assert model.mesh_vertnum.max() <= MAX_HULL_VERTICES, name
        assert float(model.body_mass[body]) == pytest.approx(masses[name], rel=1e-3), name


@pytest.mark.slow
@pytest.mark.shared_assets
def test_ycb_default_coacd_on_a_real_mesh(monkeypatch, tmp_path):
    """The default path (``hulls="coacd"``, ``CoacdConfig()``): hull caps, closed convex pieces, the cache."""
    root = shared_assets("objects/ycb_elpis")
    (obj,) = load_ycb(root, names=[YCB_LEMON])
    visual = load_mesh(obj.visual.path)
    hulls = _check_hulls(obj, visual, max_hulls=CoacdConfig().max_convex_hulls, bounds_tol=0.002)
    assert 0.8 < sum(h.volume for h in hulls) / visual.volume < 1.2  # 64 vertices inscribe a round shape
    assert _mujoco_mass(obj) == pytest.approx(0.029, rel=1e-3)  # lemon.urdf
    _no_coacd(monkeypatch)
    (again,) = load_ycb(root, names=[YCB_LEMON])  # second call: read from the cache
    assert [r.sha256 for r in again.collision] == [r.sha256 for r in obj.collision]
    copy = tmp_path / "lemon_copy.obj"  # the key is the content, not the file name
    shutil.copy(obj.visual.path, copy)
    hit = convex_decomposition(load_mesh(copy))
    assert hit.from_cache and len(hit.hulls) == len(hulls)
    assert [np.allclose(a.vertices, b.vertices) for a, b in zip(hit.hulls, hulls)] == [True] * len(hulls)


def test_bad_urdf_and_mjcf_fields_are_named(tmp_path):
    ycb = tmp_path / "ycb"
    (ycb / "001_box" / "google_16k").mkdir(parents=True)
    trimesh.creation.box(extents=(0.05, 0.04, 0.1)).export(ycb / "001_box" / "google_16k" / "textured.obj")
    (ycb / "box.urdf").write_text('<robot name="box"><link name="l"><visual><geometry>'
                                  '<mesh filename="001_box/google_16k/textured.obj"/></geometry></visual>'
                                  '<inertial><mass value="heavy"/></inertial></link></robot>')
    with pytest.raises(MeshError, match=r"box\.urdf: <inertial><mass value=\.\.\.> is 'heavy', not a number"):
        load_ycb(ycb, hulls="vhacd")
    gso = tmp_path / "gso" / "thing"
    gso.mkdir(parents=True)
    (gso / "model.xml").write_text('<mujoco><asset><mesh name="body"/></asset><worldbody><body>'
                                   '<geom type="mesh" mesh="body"/></body></worldbody></mujoco>')
    with pytest.raises(MeshError, match=r"thing/model\.xml: <mesh name='body'> has no file attribute"):
        load_gso(tmp_path / "gso")


@pytest.mark.shared_assets
def test_gso_coacd_on_a_real_mesh(monkeypatch, tmp_path):
    root = shared_assets("objects/gso_object_sim")
    (obj,) = load_gso(root, hulls="coacd", names=[GSO_TAPE], coacd=CAPPED_COACD, cache_dir=tmp_path)
    visual = visual_mesh(obj)
    hulls = _check_hulls(obj, visual, max_hulls=CAPPED_COACD.max_convex_hulls, bounds_tol=0.002)
    assert len(hulls) >= 4  # a ring needs several pieces ...
    centre = visual.bounds.mean(axis=0)
    assert not visual.contains([centre])[0] and not any(h.contains([centre])[0] for h in hulls)  # ... around the hole
    assert 0.95 < sum(h.volume for h in hulls) / visual.volume < 1.2
    assert object_mass(obj) == pytest.approx(400.0 * check_mesh(visual).volume, rel=1e-3)
    assert _mujoco_mass(obj) == pytest.approx(object_mass(obj), rel=1e-3)
    entries = list(tmp_path.rglob("*.npz"))
    assert len(entries) == 1 and entries[0].parent.parent == tmp_path
    _no_coacd(monkeypatch)
    (again,) = load_gso(root, hulls="coacd", names=[GSO_TAPE], coacd=CAPPED_COACD, cache_dir=tmp_path)
    assert [r.sha256 for r in again.collision] == [r.sha256 for r in obj.collision]
    copy = tmp_path / "renamed" / "tape.obj"  # same content under another name: the same entry
    copy.parent.mkdir()
    shutil.copy(obj.visual.path, copy)
    hit = convex_decomposition(load_mesh(copy), CAPPED_COACD, cache_dir=tmp_path)
    assert hit.from_cache and hit.cache_path == entries[0]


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

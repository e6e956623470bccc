"""Grasp samplers: chosen by the gripper's structure, checked geometrically."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from kinflow.core import registry
from kinflow.datagen._antipodal import AntipodalConfig, antipodal_pairs, sample_antipodal, surface_samples
from kinflow.datagen._contact_matching import ContactMatchingConfig, sample_contact_matching
from kinflow.datagen._gripper_frame import approach_axis, contact_centroids, is_parallel_jaw, jaw_table

JAWS = [n for n in registry.names() if is_parallel_jaw(registry.get(n))]
HANDS = [n for n in registry.names() if registry.get(n).n_dofs > 1]


def test_structure_decides_the_sampler():
    assert "franka" in JAWS and "viperx" in JAWS
    assert not {"shadow", "dexee"} & set(JAWS)


@pytest.mark.parametrize("name", JAWS)
def test_jaw_table_is_monotone_and_orthogonal(name):
    jaw = jaw_table(registry.get(name))
    assert np.all(np.diff(jaw.width) > 0) or np.all(np.diff(jaw.width) < 0)
    assert abs(float(jaw.approach @ jaw.axis[0])) < 1e-6


def test_antipodal_pairs_on_a_box_are_opposite_faces():
    box = trimesh.creation.box(extents=(0.04, 0.06, 0.10))
    p0, p1, w = antipodal_pairs(box, AntipodalConfig(n_points=500, friction=0.3), np.random.default_rng(0))
    assert len(w) > 100
    d = p1 - p0
    # every pair crosses the box along one of its axes, width = that extent
    axis = np.argmax(np.abs(d), axis=1)
    np.testing.assert_allclose(w, np.array([0.04, 0.06, 0.10])[axis], atol=1e-6)


@pytest.mark.parametrize("name", JAWS)
def test_antipodal_grasps_straddle_the_object(name):
    spec = registry.get(name)
    box = trimesh.creation.box(extents=(0.03, 0.05, 0.08))
    cfg = AntipodalConfig(n_points=300, rolls=3)
    T, q = sample_antipodal(spec, box, cfg, seed=1)
    assert len(T) > 0 and q.shape == (len(T), 1)
    assert np.all(q >= spec.lower - 1e-9) and np.all(q <= spec.upper + 1e-9)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", T[:, :3, :3], T[:, :3, :3])[0], np.eye(3), atol=1e-9)
    c = contact_centroids(spec, q)  # (N, 2, 3) base frame
    cw = np.einsum("nij,nkj->nki", T[:, :3, :3], c) + T[:, None, :3, 3]
    # the two pads lie on opposite sides of the box centre, outside the box
    mid = cw.mean(1)
    assert np.abs(mid).max() < 0.05
    inside = np.all(np.abs(cw) < np.array([0.015, 0.025, 0.04]) - 1e-4, axis=-1)
    assert not inside.any()


@pytest.mark.parametrize("name", HANDS)
def test_approach_axis_points_from_palm_to_fingers(name):
    spec = registry.get(name)
    a = approach_axis(spec)
    c = contact_centroids(spec, spec.q_closed)
    assert np.all(c @ a > 0), "every fingertip should lie in front of the palm when closed"


@pytest.mark.slow
def test_contact_matching_reaches_targets_on_a_sphere():
    name = "dexee" if "dexee" in HANDS else HANDS[0]
    spec = registry.get(name)
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    p, n = surface_samples(sphere, 3000, np.random.default_rng(0))
    cfg = ContactMatchingConfig(seeds=8, steps=150)
    T, q, err, err_all = sample_contact_matching(spec, p, n, cfg, seed=0)
    assert err_all.shape == (8,) and np.all(np.isfinite(err_all))
    assert len(T) >= 2, f"only {len(T)} of 8 seeds converged: errors {np.round(err_all * 1000, 1)} mm"
    assert np.all(q >= spec.lower - 1e-6) and np.all(q <= spec.upper + 1e-6)
    # fingertips end up near the sphere's surface, not inside it
    c = contact_centroids(spec, q)
    cw = np.einsum("nij,nkj->nki", T[:, :3, :3], c) + T[:, None, :3, 3]
    r = np.linalg.norm(cw, axis=-1)
    assert np.all(r > 0.03) and np.median(r) < 0.08


def test_contact_targets_oppose_each_other_when_drawn_several_times():
    """With several draws per seed the kept targets' normals cancel far better than one draw's (on a
    box: as well as three face normals can); targets stay within the region radius of their seed,
    on the object's surface pushed out along the normal."""
    from kinflow.datagen._contact_matching import _fps_np, _targets

    box = trimesh.creation.box(extents=(0.06, 0.08, 0.10))
    p, n = surface_samples(box, 4000, np.random.default_rng(0))
    seeds = _fps_np(p, 32)
    net = {}
    for m in (1, 16):
        cfg = ContactMatchingConfig(target_draws=m)
        tp, tn = _targets(p, n, seeds, 3, cfg, np.random.default_rng(1))
        assert tp.shape == (32, 3, 3) and tn.shape == (32, 3, 3)
        on_surface = tp - cfg.target_offset * tn
        assert np.all(np.linalg.norm(on_surface - p[seeds][:, None], axis=-1) < cfg.region_radius)
        assert np.all(np.abs(on_surface).max(-1) <= np.array([0.03, 0.04, 0.05]).max() + 1e-6)
        net[m] = np.linalg.norm(tn.mean(1), axis=-1).mean()
    # three face normals of a box cancel at best to |mean| = 1/3 (two opposite faces and a third)
    assert net[16] < 0.34 and net[1] > net[16] + 0.1, net


def test_dexterous_candidates_start_clear_of_the_object():
    """Contact-matching candidates have their fingers opened until clear: MuJoCo finds (almost) none
    of them penetrating the object at their pose, where most did before."""
    from kinflow.core import GraspSet, ObjectSpec, PlacedObject, Pose, PrimitiveGeom, SceneSpec, TableSpec
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates, to_scene
    from kinflow.eval import EvalConfig, collision_check

    spec = registry.get("dexee")
    obj = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.03, 0.04, 0.05))], mass=0.2)
    scene = SceneSpec(id="s", table=TableSpec(), objects=[PlacedObject(object=obj, pose=Pose(pos=(0.0, 0.0, 0.5)))], seed=0)
    rates = {}
    for clearance in (0.0, 0.002):
        cfg = GraspDataConfig(candidates_per_object=24, contact=ContactMatchingConfig(seeds=24, clearance=clearance))
        T, q = sample_candidates(spec, obj, cfg, seed=2)
        assert len(T) > 0
        res = collision_check(scene, spec, to_scene(scene, {"box": GraspSet("dexee", T, q, ["box"] * len(T))}),
                              EvalConfig(), workers=1)
        rates[clearance] = float((res.info["penetration"][:, 0] > EvalConfig().collision_tolerance).mean())
    assert rates[0.002] <= 0.1 and rates[0.0] >= rates[0.002] + 0.2, rates


def test_projected_targets_are_reachable_and_converge_more_often():
    """'projected' targets lie within the seed's region, on the surface pushed out along the normal,
    each near its own fingertip at the pre-shape; on a box the Shadow Hand (five fingertips, the
    hardest to match to random points) gets several times more candidates that converge and start
    clear of the object than with 'region' targets (measured 8–10 against 0–1 of 32 seeds)."""
    from kinflow.datagen._contact_matching import _fps_np, _preshape, _projected

    name = "shadow" if "shadow" in HANDS else HANDS[-1]
    spec = registry.get(name)
    box = trimesh.creation.box(extents=(0.06, 0.08, 0.10))
    p, n = surface_samples(box, 6000, np.random.default_rng(0))
    cfg = ContactMatchingConfig(seeds=32)
    seeds = _fps_np(p, 32)
    tp, tn, R0, t0 = _projected(spec, p, n, seeds, cfg, np.random.default_rng(1))
    k = contact_centroids(spec, spec.q_open).shape[0]
    assert tp.shape == (32, k, 3) and R0.shape == (32, 3, 3) and t0.shape == (32, 3)
    on_surface = tp - cfg.target_offset * tn
    assert np.all(np.linalg.norm(on_surface - p[seeds][:, None], axis=-1) < cfg.region_radius)
    assert np.allclose(np.max(np.abs(on_surface) / np.array([0.03, 0.04, 0.05]), -1), 1.0, atol=1e-5)  # on a face
    tips = np.einsum("nij,kj->nki", R0, contact_centroids(spec, _preshape(spec, cfg))) + t0[:, None]
    own = np.linalg.norm(tips - on_surface, axis=-1)  # each fingertip to its own target
    other = np.linalg.norm(tips[:, :, None] - on_surface[:, None], axis=-1).mean(-1)  # to all targets
    assert np.median(own) < np.median(other)
    from kinflow.core import ObjectSpec, PrimitiveGeom
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates

    obj = ObjectSpec(id="box", source="test", primitives=[PrimitiveGeom(kind="box", size=(0.03, 0.04, 0.05))], mass=0.2)
    kept = {}
    for mode in ("region", "projected"):
        gcfg = GraspDataConfig(candidates_per_object=32, contact=cfg.model_copy(update={"targets": mode}))
        kept[mode] = len(sample_candidates(spec, obj, gcfg, seed=0)[0])
    assert kept["projected"] >= 6 and kept["projected"] >= 4 * max(kept["region"], 1), kept


def test_vectorised_target_helpers_equal_brute_force():
    """The KD-tree nearest-region-point search, the batched look-at and the blocked through-depth
    give what one seed at a time over every point gives (queries far from their region included);
    so do the searches' accelerator forms (JAX, float32), run here on the CPU."""
    from kinflow.datagen._contact_matching import _look_at, _nearest_in_region, _through_depth

    rng = np.random.default_rng(3)
    pts = rng.normal(size=(3000, 3)) * 0.05
    nrm = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    centres = pts[rng.choice(len(pts), 12, replace=False)]
    queries = centres[:, None] + rng.normal(size=(12, 9, 3)) * 0.03
    queries[0, :3] += 0.5  # far from the object: none of the k nearest points lies in the region
    nn, gap = _nearest_in_region(pts, centres, queries, 0.04, device=False)
    nn_d, gap_d = _nearest_in_region(pts, centres, queries, 0.04, device=True)
    for i in range(12):
        region = np.flatnonzero(np.linalg.norm(pts - centres[i], axis=1) < 0.04)
        for j in range(9):
            d = np.linalg.norm(pts[region] - queries[i, j], axis=1)
            assert nn[i * 9 + j] == nn_d[i * 9 + j] == region[np.argmin(d)]
            assert np.isclose(gap[i * 9 + j], d.min()) and np.isclose(gap_d[i * 9 + j], d.min(), rtol=1e-5, atol=1e-7)

    up = np.array([0.0, 0.0, 1.0])
    dirs = np.concatenate([rng.normal(size=(20, 3)), [[0, 0, -1.0], [0, 0, 1.0]]])
    R = _look_at(dirs, up)
    np.testing.assert_allclose(R @ up, dirs / np.linalg.norm(dirs, axis=1, keepdims=True), atol=1e-9)
    np.testing.assert_allclose(R @ np.transpose(R, (0, 2, 1)), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)

    sp, sn = pts[:70], nrm[:70]
    depth = _through_depth(pts, nrm, sp, sn, cap=0.2, radius=0.01, block=16, device=False)
    np.testing.assert_allclose(_through_depth(pts, nrm, sp, sn, cap=0.2, radius=0.01, block=16, device=True), depth,
                               rtol=1e-5, atol=1e-7)
    for i in range(70):
        d = pts - sp[i]
        s = -(d @ sn[i])
        ok = (s > 0.005) & (np.einsum("ij,ij->i", d, d) - s**2 < 0.01**2) & (nrm @ sn[i] < 0)
        assert np.isclose(depth[i], min(s[ok].min(), 0.2) if ok.any() else 0.2)


def test_contact_matching_of_several_objects_in_one_call_is_each_objects_own():
    """Objects batched into one optimiser call of a fixed size get the grasps they get in any other
    call of that size, whichever objects share it and wherever they sit in it (so a resumed run
    that groups the remaining objects differently writes the same files); a call without padding
    matches the one-object function."""
    from kinflow.datagen import procedural_objects
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates, sample_candidates_many

    spec = registry.get("dexee" if "dexee" in HANDS else HANDS[0])
    objs = procedural_objects(3, seed=0)
    cfg = GraspDataConfig(candidates_per_object=8, surface_points=3000,
                          contact={"seeds": 8, "steps": 10, "max_error": 1.0, "clearance_points": 512})
    together = sample_candidates_many(spec, objs, cfg, seeds=[0, 1, 2], pad_to=4)
    apart = sample_candidates_many(spec, [objs[2], objs[0]], cfg, seeds=[2, 0], pad_to=4)
    alone = sample_candidates_many(spec, [objs[1]], cfg, seeds=[1], pad_to=4)
    for a, b in ((together[0], apart[1]), (together[2], apart[0]), (together[1], alone[0])):
        assert len(a[0]) > 0
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
    one = sample_candidates(spec, objs[1], cfg, seed=1)
    (same,) = sample_candidates_many(spec, [objs[1]], cfg, seeds=[1], pad_to=1)
    np.testing.assert_array_equal(one[0], same[0])
    with pytest.raises(ValueError, match="2 objects but 1 seeds"):
        from kinflow.datagen._contact_matching import sample_contact_matching_many

        sample_contact_matching_many(spec, [(np.zeros((4, 3)), np.ones((4, 3)))] * 2, seeds=[0])


def test_contact_seeds_face_up_from_the_table_when_it_is_known():
    """A placement search knows where the table is: its seeds lie on the surface facing up from it
    (a tilted up direction, in the object's frame), spread over that cap; without an up direction
    the seeds are the farthest-point seeds of the whole surface, as before."""
    from kinflow.datagen._contact_matching import _fps_np, seed_points

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    p, n = surface_samples(sphere, 4000, np.random.default_rng(0))
    up = np.array([0.0, 0.6, 0.8])
    sd = seed_points(p, n, 32, np.random.default_rng(2), up=up, up_min=0.8)
    assert len(sd) == 32 and len(set(sd.tolist())) == 32
    assert np.all(n[sd] @ up >= 0.8)
    cap = np.flatnonzero(n @ up >= 0.8)
    assert len(cap) < 0.2 * len(p)  # a real restriction, and the seeds spread over it:
    assert np.linalg.norm(p[sd] - p[sd].mean(0), axis=1).mean() > 0.5 * np.linalg.norm(p[cap] - p[cap].mean(0), axis=1).mean()
    everywhere = seed_points(p, n, 32, np.random.default_rng(2))
    assert np.array_equal(everywhere, _fps_np(p, 32, start=int(np.random.default_rng(2).integers(len(p)))))
    assert (n[everywhere] @ up < 0).any()
    # an up direction no normal faces falls back to the whole surface
    flat = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    assert len(seed_points(p, flat, 8, np.random.default_rng(0), up=[0, 0, -1], up_min=0.8)) == 8


@pytest.mark.parametrize("name", ["allegro", "shadow"])
def test_fingers_are_chains_of_their_own(name):
    """Each fingertip's group holds the DoFs that move it and no other fingertip (disjoint, one per
    finger), read off the kinematics, and the primitives those DoFs move."""
    from kinflow.core import collision_model
    from kinflow.datagen._contact_matching import finger_groups
    from kinflow.datagen._gripper_frame import fingertips

    spec = registry.get(name)
    groups = finger_groups(spec)
    assert len(groups) == fingertips(spec).k
    dofs = np.concatenate([d for d, _ in groups])
    assert len(dofs) == len(set(dofs.tolist())) and all(len(d) >= 3 for d, _ in groups)
    prims = [set(p.tolist()) for _, p in groups]
    assert all(prims) and all(not (a & b) for i, a in enumerate(prims) for b in prims[i + 1:])
    assert max(max(p) for p in prims) < collision_model(spec).n


def test_fingers_close_until_next_to_the_object():
    """``finger_gap``: every finger of an open hand around a box moves towards its closed pose and
    stops just before it comes within the gap — the last step it took keeps the gap, one more would
    not (or it ends closed, touching nothing); the other DoFs and the pose stay as they were."""
    from kinflow.core import collision_model
    from kinflow.datagen._contact_matching import close_fingers_until, finger_groups
    import jax.numpy as jnp

    spec = registry.get("allegro")
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    p, _ = surface_samples(box, 3000, np.random.default_rng(0))
    half = 0.5 * (np.asarray(spec.q_open, float) + np.asarray(spec.q_closed, float))
    T = np.eye(4)
    T[:3, 3] = -contact_centroids(spec, half).mean(0)  # the half-closed fingertips' centroid at the box's centre
    q0 = np.asarray(spec.q_open, float)[None]
    gap, steps = 0.003, 20
    q = close_fingers_until(spec, T[None], q0, p, gap, steps=steps)
    cm = collision_model(spec)  # the signed distances of kinflow-core, point by point
    sd = lambda qq: np.asarray(cm.signed_distance(jnp.asarray(T, jnp.float32), jnp.asarray(qq[0], jnp.float32),  # noqa: E731
                                                  jnp.asarray(p, jnp.float32))).min(axis=0)
    closed, moved = np.asarray(spec.q_closed, float), 0
    for d, prims in finger_groups(spec):
        frac = (q[0, d] - q0[0, d]) / np.where(np.abs(closed[d] - q0[0, d]) > 1e-9, closed[d] - q0[0, d], 1.0)
        f = float(np.max(frac))
        assert np.allclose(frac[np.abs(closed[d] - q0[0, d]) > 1e-9], f) and 0 <= f <= 1
        assert sd(q)[prims].min() >= gap
        if f < 1:  # stopped by the box: one more step brings this finger within the gap
            nxt = q.copy()
            nxt[0, d] = q0[0, d] + min(f + 1 / steps, 1) * (closed[d] - q0[0, d])
            assert sd(nxt)[prims].min() < gap
            moved += f > 0
    assert moved >= 2  # most fingers closed part of the way onto the box
    assert collision_model(spec).n > 0


@pytest.mark.parametrize("name", ["allegro", "franka"])
def test_clearance_checks_equal_the_point_by_point_distances(name):
    """The clearance kernels (each primitive against the points; the two-pass threshold test over a
    farthest-point cover) give kinflow-core's signed distances, point by point, for grasps around a
    mesh: every distance to 1e-5 m and every near / clear decision whose distance is not within
    1e-5 m of the threshold."""
    import jax.numpy as jnp

    from kinflow.core import collision_model
    from kinflow.datagen._contact_matching import primitive_clearances, primitive_near

    spec = registry.get(name)
    cm = collision_model(spec)
    rng = np.random.default_rng(3)
    mesh = trimesh.creation.capsule(height=0.08, radius=0.03)
    p, _ = surface_samples(mesh, 4096, rng)
    n = 48
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    T[:, :3, 3] = -contact_centroids(spec, np.asarray(spec.q_open, float)).mean(0) @ T[0, :3, :3].T \
        + rng.normal(0, 0.03, (n, 3))
    q = rng.uniform(spec.lower, spec.upper, (n, spec.n_dofs))
    ref = np.stack([np.asarray(cm.signed_distance(jnp.asarray(T[i], jnp.float32), jnp.asarray(q[i], jnp.float32),
                                                  jnp.asarray(p, jnp.float32))).min(axis=0) for i in range(n)])
    assert np.abs(primitive_clearances(spec, T, q, p) - ref).max() < 1e-5
    for thr in (0.0025, 0.01, 0.03):
        got = primitive_near(spec, T, q, p, thr)
        sure = np.abs(ref - thr) > 1e-5
        assert (got == (ref < thr))[sure].all()
        assert 0 < (ref < thr).mean() < 1  # the grasps are neither all clear nor all near

"""The whole FlowNet (tiny config): equivariance, invariances, every registered gripper,
degenerate scenes, batching, API errors. Compiles are shared: one jitted call per gripper
evaluates several scenes at once (vmapped), so each test reuses the same executable."""

from __future__ import annotations

import subprocess
import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from kinflow.core import kinematics, registry
from kinflow.core._so3 import random_rotation_np
from kinflow.core.model import FlowNet, FlowNetConfig

CFG = FlowNetConfig.tiny()
S, B = 3, 2  # scenes and grasps per call: every call has these shapes, so compiles are reused


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-30))


@eqx.filter_jit
def _encode(net, points):
    """points (S, N, 3) → SceneFeatures batched over S."""
    return jax.vmap(net.encode_scene)(points)


@eqx.filter_jit
def _velocity(net, gripper, scenes, T, q, t):
    """scenes batched over S; T (S, B, 4, 4), q (S, B, D), t (S, B) → (ω, v, q̇) each (S, B, ·)."""
    per_grasp = lambda sc: jax.vmap(lambda a, b, c: net.velocity(sc, gripper, a, b, c))  # noqa: E731
    return jax.vmap(lambda sc, a, b, c: per_grasp(sc)(a, b, c))(scenes, T, q, t)


_FIRST_CALL_S: dict[str, float] = {}


def _timed(name, f, *args):
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*args))
    _FIRST_CALL_S.setdefault(name, time.perf_counter() - t0)
    return out


def run(net, gripper, points, T, q, t):
    """Encode S scenes, then B grasps of ``gripper`` on each (one compile per gripper and dtype)."""
    dt = str(jnp.asarray(points).dtype)
    scenes = _timed(f"scene encoder, {dt}", _encode, net, points)
    return _timed(f"velocity of {gripper}, {dt}", _velocity, net, gripper, scenes, T, q, t)


@pytest.fixture(scope="module")
def net():
    return FlowNet(CFG, registry.all(), key=jax.random.PRNGKey(0))


@pytest.fixture(scope="module", autouse=True)
def _report_compile_times():
    yield
    for k, v in sorted(_FIRST_CALL_S.items()):
        print(f"\n[model] first call (jit compile + run) of the tiny model, {k}: {v:.1f} s", end="")


def _scene(rng, n=CFG.n_points):
    return rng.uniform(-0.15, 0.15, size=(n, 3)) * np.array([1, 1, 0.4]) + np.array([0, 0, 0.05])


def _grasps(rng, spec, b=B):
    T = np.tile(np.eye(4), (b, 1, 1))
    for i in range(b):
        T[i, :3, :3] = random_rotation_np(rng)
        T[i, :3, 3] = rng.normal(size=3) * 0.05 + [0, 0, 0.1]
    return T, rng.uniform(-1, 1, size=(b, spec.n_dofs)), rng.uniform(0, 1, size=b)


def _transform(G, pts, T):
    return pts @ G[:3, :3].T + G[:3, 3], np.einsum("ij,bjk->bik", G, T)


def _equivariance_inputs(seed, gripper="shadow"):
    """Scene 0 as drawn, scene 1 rotated + translated, scene 2 with its points shuffled."""
    rng = np.random.default_rng(seed)
    spec = registry.get(gripper)
    pts = _scene(rng)
    T, q, t = _grasps(rng, spec)
    G = np.eye(4)
    G[:3, :3], G[:3, 3] = random_rotation_np(rng), rng.normal(size=3) * 0.5
    pts_g, T_g = _transform(G, pts, T)
    perm = rng.permutation(len(pts))
    P = np.stack([pts, pts_g, pts[perm]])
    return G[:3, :3], P, np.stack([T, T_g, T]), np.stack([q] * 3), np.stack([t] * 3)


def _check_equivariance(out, R, tol):
    omega, v, qdot = (np.asarray(o) for o in out)
    assert _rel(omega[0] @ R.T, omega[1]) < tol
    assert _rel(v[0] @ R.T, v[1]) < tol
    assert _rel(qdot[0], qdot[1]) < tol
    for o in (omega, v, qdot):  # scene 2: same points in another order
        assert _rel(o[2], o[0]) < tol


def test_the_plugin_hand_and_the_dummy_are_covered():
    """The per-gripper tests below run over every registered gripper; in this workspace that must
    include the LEAP plugin (an external package) and the 0-DoF dummy."""
    assert {"leap", "dummy", "franka", "shadow"} <= set(registry.names())
    assert registry.get("dummy").n_dofs == 0


@pytest.mark.parametrize("gripper", registry.names())
def test_rotation_translation_and_order_float32(net, gripper):
    R, P, T, q, t = _equivariance_inputs(0, gripper)
    out = run(net, gripper, jnp.asarray(P, jnp.float32), jnp.asarray(T, jnp.float32), jnp.asarray(q, jnp.float32), jnp.asarray(t, jnp.float32))
    assert out[0].dtype == jnp.float32
    _check_equivariance(out, R, 1e-4)


def test_translation_alone_changes_nothing(net):
    rng = np.random.default_rng(2)
    spec = registry.get("shadow")
    pts = _scene(rng)
    T, q, t = _grasps(rng, spec)
    P, Ts = [pts], [T]
    for shift in ([0.3, -0.2, 0.1], [2.0, 1.0, -1.0]):
        G = np.eye(4)
        G[:3, 3] = shift
        a, b = _transform(G, pts, T)
        P.append(a), Ts.append(b)
    out = run(net, "shadow", *(jnp.asarray(np.stack(x), jnp.float32) for x in (P, Ts, [q] * 3, [t] * 3)))
    for o in out:
        o = np.asarray(o)
        assert _rel(o[1], o[0]) < 1e-4 and _rel(o[2], o[0]) < 1e-4


@pytest.mark.parametrize("gripper", registry.names())
def test_every_registered_gripper(net, gripper):
    spec = registry.get(gripper)
    rng = np.random.default_rng(3)
    P = np.stack([_scene(rng) for _ in range(S)])
    T, q, t = (np.stack(x) for x in zip(*[_grasps(rng, spec) for _ in range(S)]))
    omega, v, qdot = run(net, gripper, *(jnp.asarray(x, jnp.float32) for x in (P, T, q, t)))
    assert omega.shape == (S, B, 3) and v.shape == (S, B, 3) and qdot.shape == (S, B, spec.n_dofs)
    for o in (omega, v, qdot):
        assert np.isfinite(np.asarray(o)).all()
    # the output depends on the joints whenever there are any
    if spec.n_dofs:
        q2 = q.copy()
        q2[..., 0] = -q2[..., 0]
        o2 = run(net, gripper, *(jnp.asarray(x, jnp.float32) for x in (P, T, q2, t)))
        assert _rel(o2[0], omega) > 1e-6


def _degenerate_inputs(spec):
    """Scene 0: every point doubled; scene 1: the base and every joint origin on a scene point;
    scene 2: the gripper 100 m away."""
    rng = np.random.default_rng(4)
    T, q, t = _grasps(rng, spec)
    half = _scene(rng, CFG.n_points // 2)
    dup = np.concatenate([half, half])
    coinc = _scene(rng)
    kin = kinematics(spec)
    qd = spec.denormalize(q[0])
    joints = np.asarray(kin.dof_frames(jnp.asarray(qd)))[:, :3, 3] if spec.n_dofs else np.zeros((0, 3))
    on = np.concatenate([[T[0, :3, 3]], joints @ T[0, :3, :3].T + T[0, :3, 3]])[: CFG.n_points // 4]
    coinc[: len(on)] = on
    far_T = T.copy()
    far_T[:, :3, 3] += [100.0, -50.0, 30.0]
    return (np.stack([dup, coinc, _scene(rng)]), np.stack([T, T, far_T]), np.stack([q] * 3), np.stack([t] * 3))


@pytest.mark.parametrize("gripper", registry.names())
def test_no_nan_on_degenerate_scenes(net, gripper):
    spec = registry.get(gripper)
    args = [jnp.asarray(x, jnp.float32) for x in _degenerate_inputs(spec)]
    for o in run(net, gripper, *args):
        assert np.isfinite(np.asarray(o)).all()


def test_gradients_are_finite_on_degenerate_scenes(net):
    spec = registry.get("viperx")
    P, T, q, t = _degenerate_inputs(spec)
    P, T, q, t = (jnp.asarray(x, jnp.float32) for x in (P[:2], T[:2, 0], q[:2, 0], t[:2, 0]))  # 2 scenes, 1 grasp each

    @eqx.filter_jit
    @eqx.filter_grad
    def grad(net):
        out = jax.vmap(lambda p, T_, q_, t_: net.velocity(net.encode_scene(p), "viperx", T_, q_, t_))(P, T, q, t)
        return sum(jnp.sum(o**2) for o in out)

    g = _timed("gradient (viperx, 2 scenes)", grad, net)
    leaves = jax.tree.leaves(eqx.filter(g, eqx.is_inexact_array))
    assert leaves and all(np.isfinite(np.asarray(x)).all() for x in leaves)
    assert any(float(jnp.abs(x).max()) > 0 for x in leaves)


def test_single_vmapped_and_mixed_batches_agree(net):
    rng = np.random.default_rng(5)
    P = jnp.asarray(np.stack([_scene(rng) for _ in range(S)]), jnp.float32)
    scenes = _encode(net, P)
    scene0 = jax.tree.map(lambda a: a[0], scenes)
    grasps, batched = {}, {}
    for name in ("franka", "shadow"):
        T, q, t = (np.stack(x) for x in zip(*[_grasps(rng, registry.get(name)) for _ in range(S)]))
        batched[name] = run(net, name, P, *(jnp.asarray(x, jnp.float32) for x in (T, q, t)))
        grasps[name] = tuple(jnp.asarray(x[0], jnp.float32) for x in (T, q, t))
    mixed = eqx.filter_jit(FlowNet.velocities)(net, scene0, grasps)
    # every scene row at once, both grippers in one pass: each row's grasps read that row's scene
    full = {}
    for name in grasps:
        T, q, t = (jnp.asarray(np.stack(x), jnp.float32) for x in zip(*[_grasps(rng, registry.get(name)) for _ in range(S)]))
        full[name] = (scenes, T, q, t)
    in_rows = eqx.filter_jit(FlowNet.velocities_in_rows)(net, full)
    for name, (_, T, q, t) in full.items():
        ref = run(net, name, P, T, q, t)
        for k in range(3):
            assert in_rows[name][k].shape == ref[k].shape and _rel(in_rows[name][k], ref[k]) < 1e-5
    T, q, t = grasps["franka"]
    single = eqx.filter_jit(FlowNet.velocity)(net, scene0, "franka", T[1], q[1], t[1])
    for k in range(3):
        assert _rel(single[k], mixed["franka"][k][1]) < 1e-5
        for name in grasps:
            assert mixed[name][k].shape == batched[name][k].shape[1:]  # each gripper at its own DoF
            assert _rel(mixed[name][k], batched[name][k][0]) < 1e-5


def test_kinematics_batch_of_every_gripper_matches_one_configuration_at_a_time(net):
    """encode() packs the joints and token graphs of several grippers (different B and DoF) into
    shared arrays; each gripper's result must be what it gets alone, one configuration per call."""
    rng = np.random.default_rng(9)
    sizes = {"shadow": 3, "franka": 2, "dummy": 2, "dexee": 1}
    qs = {n: jnp.asarray(rng.uniform(-1, 1, (b, registry.get(n).n_dofs)), jnp.float32) for n, b in sizes.items()}
    packed = eqx.filter_jit(FlowNet.encode_kinematics_batch)(net, qs)
    assert set(packed) == set(sizes)
    for n, q in qs.items():
        alone = eqx.filter_jit(lambda net, q, _n=n: jax.vmap(lambda u: net.encode_kinematics(_n, u))(q))(net, q)
        D = registry.get(n).n_dofs
        assert packed[n][0].shape == (sizes[n], D + 2, CFG.channels, CFG.dim) and packed[n][1].shape == (sizes[n], D + 2, 3)
        assert _rel(packed[n][0], alone[0]) < 1e-5 and _rel(packed[n][1], alone[1]) < 1e-6
    with pytest.raises(ValueError, match=r"^KinematicsEncoder: gripper 'franka' has 1 DoF, got q_norm of shape \(2, 3\)"):
        net.encode_kinematics_batch({"franka": jnp.zeros((2, 3))})


def test_errors_name_the_problem(net):
    rng = np.random.default_rng(6)
    scenes = _encode(net, jnp.asarray(np.stack([_scene(rng) for _ in range(S)]), jnp.float32))
    scene = jax.tree.map(lambda a: a[0], scenes)
    with pytest.raises(ValueError, match=r"^KinematicsEncoder: unknown gripper 'alegro'; this network knows: .*shadow"):
        net.velocity(scene, "alegro", jnp.eye(4), jnp.zeros(16), 0.5)
    with pytest.raises(ValueError, match=r"^KinematicsEncoder: gripper 'shadow' has 22 DoF, got q_norm of shape \(16,\)"):
        net.velocity(scene, "shadow", jnp.eye(4), jnp.zeros(16), 0.5)
    with pytest.raises(ValueError, match=r"^FlowNet: T_scene_base must be \(4, 4\)"):
        net.velocity(scene, "shadow", jnp.eye(3), jnp.zeros(22), 0.5)
    with pytest.raises(ValueError, match=r"^SceneEncoder: expected points \(N ≥ 32, 3\)"):
        net.encode_scene(jnp.zeros((10, 3)))


def test_embeddings_are_sized_by_each_grippers_dof(net):
    for name in registry.names():
        emb = net.kinematics_encoder.embeddings[name]
        assert emb.joints.shape == (registry.get(name).n_dofs, CFG.channels, CFG.dim)
        assert emb.pose.shape == (2, CFG.channels, CFG.dim)


def test_import_kinflow_core_loads_no_network_code():
    code = "import sys, kinflow.core; print(any(m.split('.')[0] in ('equinox', 'e3nn_jax') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_bessel_distance_encoding_keeps_equivariance():
    cfg = FlowNetConfig.tiny(dist_encoding="bessel", tp_mode="channelwise")
    net_b = FlowNet(cfg, [registry.get("allegro")], key=jax.random.PRNGKey(1))
    R, P, T, q, t = _equivariance_inputs(7, "allegro")
    out = run(net_b, "allegro", *(jnp.asarray(x, jnp.float32) for x in (P, T, q, t)))
    _check_equivariance(out, R, 1e-4)
    other = run(net_b, "allegro", *(jnp.asarray(x, jnp.float32) for x in (P * 1.3, T, q, t)))
    assert _rel(other[0], out[0]) > 1e-4  # distances reach the output through the Bessel basis


def test_tiny_model_compiles_within_a_minute():
    """Compile (no cached executable: lowered and compiled explicitly) of the scene encoder plus a
    vmapped flow evaluation of the largest registered gripper, tiny config, this CPU."""
    spec = max(registry.all(), key=lambda g: g.n_dofs)
    net_c = FlowNet(CFG, [spec], key=jax.random.PRNGKey(2))
    rng = np.random.default_rng(8)
    T, q, t = (jnp.asarray(x, jnp.float32) for x in _grasps(rng, spec, 4))
    pts = jnp.asarray(_scene(rng), jnp.float32)

    def call(net, p, T, q, t):
        sc = net.encode_scene(p)
        return jax.vmap(lambda a, b, c: net.velocity(sc, spec.name, a, b, c))(T, q, t)

    t0 = time.perf_counter()
    compiled = eqx.filter_jit(call).lower(net_c, pts, T, q, t).compile()
    dt = time.perf_counter() - t0
    print(f"\n[model] tiny model ({spec.name}) lower + compile: {dt:.1f} s", end="")
    assert dt < 60.0, f"the tiny model took {dt:.1f} s to compile (limit 60 s)"
    assert all(np.isfinite(np.asarray(o)).all() for o in compiled(net_c, pts, T, q, t))


# last: clearing the caches makes every later test compile again
def test_rotation_translation_and_order_float64(net):
    R, P, T, q, t = _equivariance_inputs(1)
    jax.clear_caches()  # executables traced with x64 off must not be reused with it on
    with jax.enable_x64(True):
        net64 = jax.tree.map(lambda a: a.astype(jnp.float64) if eqx.is_inexact_array(a) else a, net)
        out = run(net64, "shadow", jnp.asarray(P), jnp.asarray(T), jnp.asarray(q), jnp.asarray(t))
        assert out[0].dtype == jnp.float64
        _check_equivariance(out, R, 1e-10)
    jax.clear_caches()

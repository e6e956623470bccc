"""Flow-matching math: SO(3) exp/log, geodesics, targets, integrators, guidance."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from kinflow.core.flow import (
    FlowConfig,
    GraspState,
    collision_correction,
    displacement,
    geodesic,
    guided,
    integrate,
    interpolate,
    loss_terms,
    sample_prior,
    sample_time,
    so3_exp,
    so3_log,
)


def test_exp_log_roundtrip_including_small_and_near_pi():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi - 1e-3, 180), np.full(10, 1e-7), np.full(10, np.pi - 1e-5)])
    w = axes * angles[:, None]
    with jax.enable_x64(True):
        R = so3_exp(jnp.asarray(w))
        np.testing.assert_allclose(np.asarray(jnp.swapaxes(R, -1, -2) @ R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        w2 = np.asarray(so3_log(R))
    np.testing.assert_allclose(w2, w, atol=1e-6)


def test_log_of_exact_pi_rotation():
    R = jnp.diag(jnp.array([1.0, -1.0, -1.0]))
    w = so3_log(R)
    np.testing.assert_allclose(np.abs(np.asarray(w)), [np.pi, 0, 0], atol=1e-5)


def test_geodesic_end_points_and_midpoint():
    key = jax.random.PRNGKey(0)
    x0 = sample_prior(key, 16, 3, jnp.zeros(3), FlowConfig())
    x1 = sample_prior(jax.random.PRNGKey(1), 16, 3, jnp.zeros(3), FlowConfig())
    np.testing.assert_allclose(geodesic(x0.R, x1.R, jnp.zeros(16)), x0.R, atol=1e-5)
    np.testing.assert_allclose(geodesic(x0.R, x1.R, jnp.ones(16)), x1.R, atol=1e-4)
    mid = geodesic(x0.R, x1.R, jnp.full(16, 0.5))
    a = np.linalg.norm(np.asarray(so3_log(jnp.swapaxes(x0.R, -1, -2) @ mid)), axis=-1)
    b = np.linalg.norm(np.asarray(so3_log(jnp.swapaxes(mid, -1, -2) @ x1.R)), axis=-1)
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_exact_target_field_lands_on_data():
    """Integrating the exact displacement field from x0 reaches x1 (target consistency), float64."""
    cfg = FlowConfig()
    with jax.enable_x64(True):
        x0 = sample_prior(jax.random.PRNGKey(2), 32, 4, jnp.zeros(3), cfg, jnp.float64)
        x1 = sample_prior(jax.random.PRNGKey(3), 32, 4, jnp.array([0.1, 0.0, 0.2]), cfg, jnp.float64)

        def exact(x, t):
            return displacement(x, x1)

        xf = integrate(exact, x0, steps=20, method="euler", t_max=1.0 - 1e-9)
        np.testing.assert_allclose(xf.p, x1.p, atol=1e-8)
        np.testing.assert_allclose(xf.u, x1.u, atol=1e-8)
        np.testing.assert_allclose(xf.R, x1.R, atol=1e-7)
        # both integrators follow the interpolant up to the reference's last time 0.99
        for method in ("euler", "heun"):
            xf = integrate(exact, x0, steps=20, method=method, t_max=0.99)
            xt = interpolate(x0, x1, jnp.full(32, 0.99))
            np.testing.assert_allclose(xf.p, xt.p, atol=1e-9)
            np.testing.assert_allclose(xf.R, xt.R, atol=1e-7)


def test_interpolant_velocity_matches_target():
    """d/dt of the interpolant equals displacement / (1 − t)."""
    cfg = FlowConfig()
    with jax.enable_x64(True):
        x0 = sample_prior(jax.random.PRNGKey(4), 8, 2, jnp.zeros(3), cfg, jnp.float64)
        x1 = sample_prior(jax.random.PRNGKey(5), 8, 2, jnp.zeros(3), cfg, jnp.float64)
        t, h = jnp.full(8, 0.3), 1e-6
        xa, xb = interpolate(x0, x1, t), interpolate(x0, x1, t + h)
        w, v, u = displacement(xa, x1)
        w_fd = so3_log(xb.R @ jnp.swapaxes(xa.R, -1, -2)) / h  # left (scene-frame) increment
        np.testing.assert_allclose(w_fd, w / 0.7, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose((xb.p - xa.p) / h, v / 0.7, rtol=1e-5)
        np.testing.assert_allclose((xb.u - xa.u) / h, u / 0.7, rtol=1e-5)


def test_prior_and_time_sampling():
    cfg = FlowConfig(time_sampling="late")
    x = sample_prior(jax.random.PRNGKey(0), 4000, 3, jnp.array([1.0, 2.0, 3.0]), cfg)
    assert float(jnp.abs(x.p.mean(0) - jnp.array([1.0, 2.0, 3.0])).max()) < 0.01
    assert float((x.p - x.p.mean(0)).std()) == pytest.approx(0.1, rel=0.05)
    assert float(x.u.min()) >= -1 and float(x.u.max()) <= 1
    # uniform rotations: the mean rotation matrix vanishes
    assert float(jnp.abs(x.R.mean(0)).max()) < 0.05
    t = sample_time(jax.random.PRNGKey(1), (10000,), cfg)
    assert float(t.max()) <= 0.99 and float(jnp.median(t)) > 0.6  # late times oversampled
    t_u = sample_time(jax.random.PRNGKey(1), (10000,), FlowConfig())
    assert float(jnp.median(t_u)) == pytest.approx(0.495, abs=0.03)


def test_loss_is_zero_at_target_and_masks_joints():
    cfg = FlowConfig()
    tgt = (jnp.ones((4, 3)), jnp.ones((4, 3)), jnp.ones((4, 2)))
    t = jnp.linspace(0, 0.99, 4)
    assert float(loss_terms(tgt, tgt, t, cfg)["loss"]) == 0.0
    pred = (tgt[0], tgt[1], jnp.zeros((4, 2)))
    full = loss_terms(pred, tgt, t, cfg)["joint"]
    masked = loss_terms(pred, tgt, t, cfg, joint_mask=jnp.array([1.0, 0.0]))["joint"]
    assert float(masked) == pytest.approx(float(full) / 2)
    zero_dof = loss_terms((tgt[0], tgt[1], jnp.zeros((4, 0))), (tgt[0], tgt[1], jnp.zeros((4, 0))), t, cfg)
    assert float(zero_dof["joint"]) == 0.0


def test_guidance_mixes_pose_only_before_cutoff():
    x = GraspState(jnp.eye(3)[None], jnp.zeros((1, 3)), jnp.zeros((1, 2)))
    c = lambda x, t: (jnp.ones((1, 3)), jnp.ones((1, 3)), jnp.ones((1, 2)))  # noqa: E731
    u = lambda x, t: (jnp.zeros((1, 3)), jnp.zeros((1, 3)), 5 * jnp.ones((1, 2)))  # noqa: E731
    g = guided(c, u, beta=2.0, t_until=0.8)
    w, v, q = g(x, jnp.asarray(0.5))
    assert float(w[0, 0]) == 2.0 and float(v[0, 0]) == 2.0 and float(q[0, 0]) == 1.0
    w, v, q = g(x, jnp.asarray(0.9))
    assert float(w[0, 0]) == 1.0


def test_collision_correction_moves_out_of_obstacle():
    # cost: penetration of a point at the origin into a 5 cm sphere around the grasp position
    def cost(x):
        return jax.nn.relu(0.05 - jnp.linalg.norm(x.p - jnp.zeros(3))) ** 2

    corr = collision_correction(cost, start=0.5, lr=0.01, iters=5)
    x = GraspState(jnp.eye(3), jnp.array([0.02, 0.0, 0.0]), jnp.zeros(2))
    y = corr(x, jnp.asarray(0.9))
    assert float(jnp.linalg.norm(y.p)) > 0.05 - 1e-6
    z = corr(x, jnp.asarray(0.1))  # before start: untouched
    np.testing.assert_allclose(z.p, x.p)


def test_collision_correction_lifts_out_of_a_plane():
    """A grasp sunk below a support plane is lifted by exactly its depth (after t ≥ start only)."""
    corr = collision_correction(lambda x: jnp.zeros(()), start=0.5, depth_below=lambda x: 0.01 - (x.p[2] - 0.03))
    x = GraspState(jnp.eye(3), jnp.array([0.1, 0.2, -0.05]), jnp.zeros(1))
    y = corr(x, jnp.asarray(0.9))
    np.testing.assert_allclose(np.asarray(y.p), [0.1, 0.2, 0.04], atol=1e-6)
    np.testing.assert_allclose(np.asarray(corr(y, jnp.asarray(0.9)).p), np.asarray(y.p), atol=1e-7)  # already clear
    np.testing.assert_allclose(np.asarray(corr(x, jnp.asarray(0.2)).p), np.asarray(x.p))


def test_sampled_path_keeps_its_flow_times():
    """A sampled trajectory becomes GraspSet extras whose times are the integrator's (ending at 0.99)."""
    from kinflow.core import registry
    from kinflow.core.flow import time_grid
    from kinflow.core.train import to_grasp_set

    spec = registry.get("franka")
    cfg = FlowConfig()
    x0 = sample_prior(jax.random.PRNGKey(2), 6, spec.n_dofs, jnp.zeros(3), cfg)
    x1 = sample_prior(jax.random.PRNGKey(3), 6, spec.n_dofs, jnp.array([0.1, 0.0, 0.2]), cfg)
    xf, path = integrate(lambda x, t: displacement(x, x1), x0, steps=5, t_max=0.99, return_path=True)
    gs = to_grasp_set("franka", xf, path, scene_id="s", times=time_grid(5, 0.99))
    assert gs.extra["path_poses"].shape == (6, 6, 4, 4) and gs.extra["path_dofs"].shape == (6, 6, spec.n_dofs)
    np.testing.assert_allclose(gs.extra["path_times"], np.tile([0, 0.2, 0.4, 0.6, 0.8, 0.99], (6, 1)), atol=1e-12)
    np.testing.assert_allclose(gs.extra["path_poses"][:, -1], gs.poses, atol=1e-6)
    np.testing.assert_allclose(gs.extra["path_poses"][:, 0, :3, 3], np.asarray(x0.p), atol=1e-6)
    np.testing.assert_allclose(gs.extra["path_dofs"][:, -1], gs.dofs, atol=1e-6)
    assert np.array_equal(to_grasp_set("franka", xf, path).extra["path_times"], gs.extra["path_times"])  # the default
    with pytest.raises(ValueError, match="times has 21 values for a path of 6 steps"):
        to_grasp_set("franka", xf, path, times=time_grid(20))


def test_contact_correction_moves_an_empty_grasp_to_the_object_and_leaves_a_full_one():
    """Position steps of ``lr`` down the pull while ``empty``; nothing before ``start`` or once full."""
    from kinflow.core.flow import contact_correction

    target = jnp.array([0.05, 0.0, 0.0])

    def pull(x):  # (distance, empty)
        d = jnp.linalg.norm(x.p - target)
        return d, d > 0.003

    corr = contact_correction(pull, start=0.5, lr=0.002, iters=3)
    x = GraspState(jnp.eye(3), jnp.array([0.04, 0.0, 0.0]), jnp.zeros(2))
    y = corr(x, jnp.asarray(0.9))  # 1 cm away: three steps of 2 mm straight at the target
    np.testing.assert_allclose(np.asarray(y.p), [0.046, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(y.R), np.eye(3)) and np.testing.assert_allclose(np.asarray(y.u), 0.0)
    z = corr(y, jnp.asarray(0.9))  # 4 mm: one step to 2 mm, then it counts as full and stays
    np.testing.assert_allclose(np.asarray(z.p), [0.048, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(corr(x, jnp.asarray(0.2)).p), np.asarray(x.p))  # before start

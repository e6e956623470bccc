"""Sampling grasps from a trained flow: prior → 20 Euler/Heun steps → GraspSet, with guidance."""

from __future__ import annotations

from collections import OrderedDict

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._collision import collision_model
from .._gripper_spec import DEFAULT_COLLISION_GUIDANCE, DEFAULT_CONTACT_GUIDANCE
from .._registry import registry
from .._scene import GraspSet
from ..flow import (FlowConfig, GraspState, collision_correction, contact_correction, guided, integrate, sample_prior,
                    time_grid)


def _field(net, feats, gripper: str, joints: bool):
    """The network's displacement field for a batch of states; ``joints=False`` for the 0-DoF dummy."""

    def f(x: GraspState, t):
        n = x.p.shape[0]
        T = jnp.zeros((n, 4, 4), x.p.dtype).at[:, :3, :3].set(x.R).at[:, :3, 3].set(x.p).at[:, 3, 3].set(1.0)
        u = x.u if joints else jnp.zeros((n, 0), x.p.dtype)
        w, v, qd = jax.vmap(lambda T_, u_: net.velocity(feats, gripper, T_, u_, t))(T, u)
        return w, v, qd if joints else jnp.zeros_like(x.u)

    return f


# The contact guidance's defaults: a grasp closes on too little with fewer than CONTACT_MIN cloud points
# within CONTACT_RADIUS (m) of its closing region, and is moved CONTACT_LR (m) per step towards them.
CONTACT_MIN, CONTACT_RADIUS, CONTACT_LR = (DEFAULT_CONTACT_GUIDANCE.min_points, DEFAULT_CONTACT_GUIDANCE.radius,
                                          DEFAULT_CONTACT_GUIDANCE.step)


def contact_settings(spec, contact_min: int | None = None, contact_radius: float | None = None,
                     contact_lr: float | None = None) -> tuple[int, float, float]:
    """The contact guidance's ``(min points, radius m, step m)`` for a gripper: each value given here,
    else the gripper spec's ``contact_guidance``, else ``CONTACT_MIN``, ``CONTACT_RADIUS``, ``CONTACT_LR``."""
    cg = spec.contact_guidance or DEFAULT_CONTACT_GUIDANCE
    return (int(cg.min_points if contact_min is None else contact_min),
            float(cg.radius if contact_radius is None else contact_radius),
            float(cg.step if contact_lr is None else contact_lr))


def collision_settings(spec, collision_lr: float | None = None, collision_rot_lr: float | None = None,
                       collision_joint_lr: float | None = None, collision_iters: int | None = None
                       ) -> tuple[float, float, float, int]:
    """The collision guidance's ``(step m, rotation step rad, joint step, iterations)`` for a gripper:
    each value given here, else the gripper spec's ``collision_guidance``, else
    ``DEFAULT_COLLISION_GUIDANCE`` (:func:`kinflow.core.flow.collision_correction`'s defaults)."""
    cg = spec.collision_guidance or DEFAULT_COLLISION_GUIDANCE
    return (float(cg.step if collision_lr is None else collision_lr),
            float(cg.rot_step if collision_rot_lr is None else collision_rot_lr),
            float(cg.joint_step if collision_joint_lr is None else collision_joint_lr),
            int(cg.iters if collision_iters is None else collision_iters))


def make_sampler(net, gripper: str, *, n: int, flow: FlowConfig = FlowConfig(), steps: int = 20, method: str = "euler",
                 guidance: float = 2.0, guidance_until: float = 0.8, dummy: str | None = "dummy",
                 collision_guidance: bool = True, collision_start: float = 0.7, collision_points: int = 2048,
                 table_height: float | None = None, table_margin: float = 0.003, contact_guidance: bool = True,
                 contact_min: int | None = None, contact_radius: float | None = None, contact_lr: float | None = None,
                 collision_lr: float | None = None, collision_rot_lr: float | None = None,
                 collision_joint_lr: float | None = None, collision_iters: int | None = None,
                 return_path: bool = False):
    """A jitted ``sample(points (P, 3), key) -> (GraspState, path or None)`` for one gripper.

    The network and the table's height enter the compiled program as arguments, not as constants:
    samplers of the same settings share one program in this process (two trained models of one
    configuration, every scene of a benchmark) and in JAX's persistent compilation cache.

    ``table_height`` (scene-frame z of the support plane, e.g. ``scene.table.height``): with
    collision guidance on, grasps are also kept ``table_margin`` above that plane (closed-form lift
    of the lowest collision primitive), which the point cloud's sheet of table points alone cannot
    do for a hand that has passed through it.

    ``contact_guidance``: from t = ``collision_start`` on, a grasp whose closing region (as
    :func:`closing_occupancy`: within ``contact_radius`` of its contact points' segments to their
    centroid) holds fewer than ``contact_min`` cloud points is moved ``contact_lr`` (m) per
    iteration towards the nearest of them (:func:`kinflow.core.flow.contact_correction`), before
    the collision guidance of the same step; with ``table_height`` the table's points do not count.
    A gripper without contact points is sampled without it. ``contact_min``, ``contact_radius`` and
    ``contact_lr`` left at None come from the gripper spec's ``contact_guidance``, else the defaults
    (:func:`contact_settings`).

    ``collision_lr`` (m), ``collision_rot_lr`` (rad), ``collision_joint_lr`` (normalised joints) and
    ``collision_iters``: the collision guidance's gradient steps per flow step
    (:func:`kinflow.core.flow.collision_correction`); left at None they come from the gripper spec's
    ``collision_guidance``, else the defaults (:func:`collision_settings`)."""
    spec = registry.get(gripper)
    contact_min, contact_radius, contact_lr = contact_settings(spec, contact_min, contact_radius, contact_lr)
    avoid = collision_settings(spec, collision_lr, collision_rot_lr, collision_joint_lr, collision_iters)
    use_dummy = dummy is not None and dummy in net.grippers and guidance != 1.0
    settings = (gripper, spec.source, spec.model_dump_json(), int(n), flow, int(steps), method, float(guidance),
                float(guidance_until), dummy if use_dummy else None, bool(collision_guidance), float(collision_start),
                int(collision_points), table_height is not None, float(table_margin), bool(contact_guidance),
                contact_min, contact_radius, contact_lr, avoid, bool(return_path))
    compiled = _PROGRAMS.pop(settings, None)
    if compiled is None:
        compiled = eqx.filter_jit(_sample_fn(gripper, spec, *settings[3:]))
    _PROGRAMS[settings] = compiled  # the most recently used last
    while len(_PROGRAMS) > _MAX_PROGRAMS:
        _PROGRAMS.popitem(last=False)
    table = jnp.asarray(0.0 if table_height is None else table_height, jnp.float32)

    def sampler(points, key):
        return compiled(net, points, table, key)

    sampler.lower = lambda points, key: compiled.lower(net, points, table, key)  # the program, for inspection
    return sampler


# Samplers of the same settings and gripper spec (its file and fields; the table's height aside: it is
# an argument) share one traced and compiled program in this process, e.g. every scene of a benchmark, or two models of one config.
_PROGRAMS: OrderedDict = OrderedDict()
_MAX_PROGRAMS = 16


def _sample_fn(gripper, spec, n, flow, steps, method, guidance, guidance_until, dummy, collision_guidance, collision_start,
               collision_points, has_table, table_margin, contact_guidance, contact_min, contact_radius, contact_lr,
               avoid_steps, return_path):
    """The sampling function of :func:`make_sampler`'s settings: ``sample(net, points, table, key)``."""
    lo, hi = jnp.asarray(spec.lower, jnp.float32), jnp.asarray(spec.upper, jnp.float32)
    cm = collision_model(spec)
    contacts_in_base = _contacts_in_base(spec)

    def sample(net, points, table_height, key):
        feats = net.encode_scene(points)
        centre = jnp.mean(points, axis=0)
        k0, kc = jax.random.split(key)
        x0 = sample_prior(k0, n, spec.n_dofs, centre, flow)
        field = _field(net, feats, gripper, True)
        if dummy is not None:
            field = guided(field, _field(net, feats, dummy, False), guidance, guidance_until)
        correction = None
        sub = points[jax.random.choice(kc, points.shape[0], (min(collision_points, points.shape[0]),), replace=False)]
        if collision_guidance and cm.n:

            def cost(x: GraspState):
                T = jnp.eye(4, dtype=x.p.dtype).at[:3, :3].set(x.R).at[:3, 3].set(x.p)
                q = lo + (x.u + 1.0) * 0.5 * (hi - lo)
                return cm.penetration_cost(T, q, sub)

            depth = None
            if has_table:

                def depth(x: GraspState):
                    T = jnp.eye(4, dtype=x.p.dtype).at[:3, :3].set(x.R).at[:3, 3].set(x.p)
                    q = lo + (x.u + 1.0) * 0.5 * (hi - lo)
                    return table_height + table_margin - jnp.min(cm.lowest_points(T, q))

            step, rot_step, joint_step, iters = avoid_steps
            one = collision_correction(cost, start=collision_start, lr=step, lr_rot=rot_step, lr_joint=joint_step,
                                       iters=iters, depth_below=depth)
            correction = jax.vmap(one, in_axes=(0, None))
        if contact_guidance and spec.contacts:
            counted = (sub[:, 2] > table_height + OCCUPANCY_TABLE_MARGIN) if has_table else jnp.ones(sub.shape[0], bool)

            def pull(x: GraspState):  # (mean distance of the nearest counted points, closes on too few)
                q = lo + (x.u + 1.0) * 0.5 * (hi - lo)
                d = jnp.where(counted, _closing_distances(contacts_in_base(q) @ x.R.T + x.p, sub), jnp.inf)
                return -jnp.mean(jax.lax.top_k(-d, contact_min)[0]), jnp.sum(d < contact_radius) < contact_min

            reach = jax.vmap(contact_correction(pull, start=collision_start, lr=contact_lr), in_axes=(0, None))
            if correction is None:
                correction = reach
            else:
                avoid = correction
                correction = lambda x, t: avoid(reach(x, t), t)  # noqa: E731 — reach the object, then clear it
        return integrate(field, x0, steps=steps, method=method, t_max=flow.t_max, correction=correction,
                         return_path=return_path)

    return sample


def to_grasp_set(gripper: str, state: GraspState, path: GraspState | None = None, scene_id: str = "",
                 times=None) -> GraspSet:
    """Sampled states → a GraspSet; with ``path`` (T, N, …) also its flow trajectory as extra fields.

    Args:
        times: (T,) flow time of each path step (default: the sampler's schedule,
            ``time_grid(T - 1)``, which ends at t_max = 0.99); stored as ``extra.path_times`` (N, T).
    """
    spec = registry.get(gripper)
    R, p, u = (np.asarray(a, dtype=float) for a in (state.R, state.p, state.u))
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, p
    q = spec.denormalize(u) if spec.n_dofs else np.zeros((len(p), 0))
    extra = {}
    if path is not None:
        Rp, pp, up = (np.asarray(a, dtype=float) for a in (path.R, path.p, path.u))  # (T+1, N, …)
        Tp = np.tile(np.eye(4), Rp.shape[:2] + (1, 1))
        Tp[..., :3, :3], Tp[..., :3, 3] = Rp, pp
        extra["path_poses"] = np.swapaxes(Tp, 0, 1)
        extra["path_dofs"] = np.swapaxes(spec.denormalize(up) if spec.n_dofs else up, 0, 1)
        ts = time_grid(Rp.shape[0] - 1) if times is None else np.asarray(times, dtype=float).reshape(-1)
        if ts.shape != (Rp.shape[0],):
            raise ValueError(f"to_grasp_set: times has {ts.shape[0]} values for a path of {Rp.shape[0]} steps")
        extra["path_times"] = np.broadcast_to(ts, Rp.shape[1::-1]).copy()
    return GraspSet(gripper, T, q, gripper_version=spec.version, scene_id=scene_id, extra=extra)


def _contacts_in_base(spec):
    """``q (…, D) -> (…, C, 3)``: the gripper's contact points (``spec.contacts``) in its base frame,
    JAX-traceable; a gripper without contact points gets its base link's origin (C = 1)."""
    from .. import kinematics

    kin = kinematics(spec)
    links = np.array([kin.link_index(c.link) for c in spec.contacts]) if spec.contacts else np.array([0])
    local = np.array([c.point for c in spec.contacts], np.float32) if spec.contacts else np.zeros((1, 3), np.float32)
    return lambda q: kin.points(q, links, local)


def contact_points(gs: GraspSet) -> np.ndarray:
    """(N, C, 3) scene-frame positions of the gripper's contact points (``spec.contacts``) at each
    grasp's pose and DoFs; a gripper without contact points gets its base link's origin (C = 1)."""
    tips = np.asarray(_contacts_in_base(registry.get(gs.gripper))(np.asarray(gs.dofs, np.float32)), dtype=float)
    return np.einsum("nij,ncj->nci", gs.poses[:, :3, :3], tips) + gs.poses[:, None, :3, 3]


def assign_objects(gs: GraspSet, points: np.ndarray, object_index: np.ndarray, object_ids) -> GraspSet:
    """Name each grasp's target: the object of the cloud point nearest its fingertips' centroid.

    Args:
        points: (P, 3) scene cloud; object_index: (P,) index into ``object_ids`` (-1 = table).
    """
    on_obj = np.asarray(object_index) >= 0
    if not on_obj.any() or len(gs) == 0:
        return gs
    centre = contact_points(gs).mean(1)  # (N, 3); a gripper without contact points: its base link's origin
    P = np.asarray(points)[on_obj]
    idx = np.asarray(object_index)[on_obj]
    d = np.linalg.norm(centre[:, None, :] - P[None], axis=-1)
    ids = np.asarray(list(object_ids), dtype=str)[idx[np.argmin(d, axis=1)]]
    return GraspSet(gs.gripper, gs.poses, gs.dofs, ids, gs.labels, gs.scores, gs.gripper_version, gs.scene_id, gs.extra)


OCCUPANCY_TABLE_MARGIN = 0.005  # m above the table top below which cloud points are the table's


def _closing_distances(a, P):
    """(M,) distance of each point of ``P`` (M, 3) to the nearest segment from a contact point
    (rows of ``a``, (C, 3)) to the contacts' centroid: the closing region's distance field."""
    ab = jnp.mean(a, axis=0) - a  # (C, 3)
    rel = P[None] - a[:, None]  # (C, M, 3)
    t = jnp.clip(jnp.einsum("cmk,ck->cm", rel, ab) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-12)[:, None], 0.0, 1.0)
    off = rel - t[..., None] * ab[:, None]
    return jnp.min(jnp.sqrt(jnp.sum(off * off, axis=-1) + 1e-12), axis=0)  # smooth at 0, for gradients


@jax.jit
def _occupancy_counts(a, P, counted, radius):
    return jax.vmap(lambda ai: jnp.sum((_closing_distances(ai, P) < radius) & counted))(a)


def closing_occupancy(gs: GraspSet, points: np.ndarray, *, radius: float = 0.01,
                      table_height: float | None = None, table_margin: float = OCCUPANCY_TABLE_MARGIN) -> np.ndarray:
    """Cloud points in each grasp's closing region: (N,) counts, from the cloud alone.

    The region is every point within ``radius`` of a segment from one of the gripper's contact
    points (``spec.contacts``, at the grasp's DoFs) to their centroid: for a parallel jaw the
    cylinder between its pads, for a hand the space its fingertips close on. A grasp whose region
    holds no object point closes on nothing (the lift test's ``no_contact_after_close``). With
    ``table_height``, points less than ``table_margin`` above the table top are not counted. A
    gripper without contact points gets zeros.
    """
    P = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    counted = P[:, 2] > table_height + table_margin if table_height is not None else np.ones(len(P), bool)
    if not registry.get(gs.gripper).contacts or len(gs) == 0 or not counted.any():
        return np.zeros(len(gs), np.int32)
    a = contact_points(gs).astype(np.float32)  # (N, C, 3) scene frame
    return np.asarray(_occupancy_counts(a, P, counted, np.float32(radius)), np.int32)

"""Dexterous grasps by contact matching, in JAX through kinflow's kinematics.

Per seed region: pick one target contact per fingertip near the seed (offset along the surface
normal), then optimise the base pose and joints with AdamW so that each fingertip's best
candidate reaches its target (best fingertip assignment over permutations) with its normal
opposing the surface, within joint limits and without penetrating the object.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
import optax
from pydantic import BaseModel, ConfigDict, Field

from kinflow.core import GripperSpec, collision_model, kinematics
from kinflow.core.flow import so3_exp

from ._gripper_frame import approach_axis, fingertips


def pow2_bucket(n: int, least: int) -> int:
    """The power of two ≥ ``n`` (at least ``least``): the padded size of a batch of ``n``, so that a
    jitted program compiles once per bucket instead of once per size."""
    return max(least, 1 << (n - 1).bit_length())


class ContactMatchingConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    seeds: int = Field(64, gt=0, description="grasp regions per object (farthest-point seeds; one grasp each) of "
                       "an object's shared grasps, so at most this many candidates per object; a placement search "
                       "draws ``table_oversample`` × its count instead")
    region_radius: float = Field(0.10, gt=0, description="targets are drawn within this distance of a seed (m)")
    target_offset: float = Field(0.02, ge=0, description="targets sit this far outside the surface (m)")
    target_draws: int = Field(16, ge=1, description="random target sets drawn per seed; the one whose normals "
                              "oppose best is kept (1: one draw, as the reference)")
    targets: Literal["region", "projected"] = Field(
        "projected", description="'region': each target a random surface point within ``region_radius`` of the seed "
        "(the reference); 'projected': each fingertip's target the region point nearest to that fingertip with the "
        "hand in its initial pose at ``preshape`` — targets the hand's own geometry can reach, one roll per draw")
    preshape: float = Field(0.75, ge=0, le=1, description="'projected' targets: the fingers' start, as a fraction "
                            "of the way from the open to the closed configuration; the optimiser starts there")
    init_distance: float = Field(0.05, gt=0, description="'region' targets: the fingertips start this far off "
                                 "the surface (m); 'projected' targets start them midway through the object")
    steps: int = Field(150, gt=0)
    lr: float = Field(0.03, gt=0, description="AdamW learning rate of the first step (the reference: 0.005, constant)")
    lr_final: float | None = Field(0.001, gt=0, description="cosine decay from ``lr`` to this over the steps "
                                   "(None: constant ``lr``, as the reference)")
    w_normal: float = 1e-3
    w_limits: float = 10.0
    w_penetration: float = 100.0
    penetration_points: int = Field(256, gt=0, description="object surface points for the penetration term")
    max_error: float = Field(0.015, gt=0, description="keep grasps whose mean fingertip error is below this (m)")
    max_inside: float = Field(0.005, ge=0, description="drop grasps with a fingertip contact point this far behind "
                              "the nearest surface sample (m): a fingertip inside the object")
    clearance: float = Field(
        0.002, ge=0, description="open each grasp's fingers towards the spec's open pose until every collision "
        "primitive is this far off the object (m); grasps still penetrating fully open are dropped")
    clearance_points: int = Field(4096, gt=0, description="object surface points for the clearance check")
    finger_gap: float | None = Field(
        0.0025, gt=0, description="after matching (and opening until ``clearance``), close each finger on its own "
        "along its path to q_closed until its collision primitives come this close to the object (m), so every "
        "finger starts the close next to the surface and they squeeze together instead of the first one to "
        "arrive pushing the object away (None: start where the matching left the fingers)")
    seed_up_min: float = Field(0.8, ge=-1, le=1, description="where the table's up direction is known (a "
                               "placement search): seeds only on surface points whose outward normal makes at "
                               "least this cosine with it, so the palm does not start under the object "
                               "(-1: everywhere)")


def _fps_np(points: np.ndarray, k: int, start: int = 0) -> np.ndarray:
    """``k`` farthest-point seeds (at most one per point), exact, through the fast CPU FPS."""
    from ._fps import farthest_point_sampling_cpu

    return farthest_point_sampling_cpu(points, min(k, len(points)), start=start)


def seed_points(points: np.ndarray, normals: np.ndarray, k: int, rng: np.random.Generator, *,
                up=None, up_min: float = -1.0) -> np.ndarray:
    """Indices of ``k`` farthest-point seeds on the surface samples (fewer if there are fewer
    points); with ``up`` only among the points whose outward normal makes a cosine ≥ ``up_min``
    with it (all points if none does)."""
    pool = np.arange(len(points))
    if up is not None and up_min > -1:
        facing = np.flatnonzero(normals @ np.asarray(up, float) >= up_min)
        pool = facing if len(facing) else pool
    return pool[_fps_np(points[pool], k, start=int(rng.integers(len(pool))))]


def _look_at(directions: np.ndarray, up_hint: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations taking base-frame ``up_hint`` onto each of ``directions`` (N, 3) (shortest arc)."""
    a = up_hint / np.linalg.norm(up_hint)
    b = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = b @ a
    K = np.zeros((len(b), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    flip = c < -1 + 1e-8
    R = np.eye(3) + K + (K @ K) / np.where(flip, 1.0, 1 + c)[:, None, None]
    if flip.any():  # opposite: a half turn about an axis perpendicular to a
        perp = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
        w = np.cross(a, perp)
        w /= np.linalg.norm(w)
        R[flip] = 2 * np.outer(w, w) - np.eye(3)
    return R


def _initial_poses(spec, seeds_p, seeds_n, offset, rng, q=None):
    """Base poses with the approach axis along −normal and the fingertips' centroid (at ``q``, default
    the open configuration) ``offset`` (m, scalar or per seed) off the seed along its normal."""
    from ._gripper_frame import contact_centroids

    a = approach_axis(spec)
    centroid = contact_centroids(spec, spec.q_open if q is None else q).mean(0)
    th = rng.uniform(0, 2 * np.pi, size=len(seeds_n))
    rolls = np.asarray(so3_exp(jnp.asarray(-np.asarray(seeds_n) * th[:, None], jnp.float32)), float)  # one batched call
    Rs = np.einsum("nij,njk->nik", rolls, _look_at(-np.asarray(seeds_n, float), a))
    ts = np.asarray(seeds_p) + np.reshape(offset, (-1, 1)) * np.asarray(seeds_n) - Rs @ centroid
    return Rs, ts


def _region_points(points, seeds, radius):
    """For each seed in turn, the indices of the points within ``radius`` of it (squared distances
    of 128 seeds at a time to every point, in one product)."""
    sq = np.einsum("ij,ij->i", points, points)
    for i in range(0, len(seeds), 128):
        block = seeds[i : i + 128]
        d2 = sq[block][:, None] + sq[None] - 2.0 * points[block] @ points.T
        for row in d2:
            yield np.flatnonzero(row < radius**2)


def _targets(points, normals, seeds, k, cfg, rng):
    """``k`` target contacts near each seed: surface points within the radius, offset outward.

    Of ``cfg.target_draws`` random draws per seed the one whose normals cancel best (smallest
    norm of their mean) is kept: contacts that oppose each other squeeze the object instead of
    pushing it away when the fingers close."""
    tp, tn = [], []
    m = cfg.target_draws
    for near in _region_points(points, seeds, cfg.region_radius):
        if m == 1:
            pick = rng.choice(near, size=k, replace=len(near) < k)
        else:
            draws = near[rng.integers(len(near), size=(m, k))]  # (m, k)
            pick = draws[np.argmin(np.linalg.norm(normals[draws].mean(1), axis=-1))]
        tp.append(points[pick] + cfg.target_offset * normals[pick])
        tn.append(normals[pick])
    return np.asarray(tp), np.asarray(tn)


def _projected(spec, points, normals, seeds, cfg, rng):
    """Per seed, ``cfg.target_draws`` random rolls of the initial pose; in each, every fingertip's
    target is the region point nearest to it at the pre-shape. The roll with the lowest score is
    kept: the norm of the targets' mean normal (opposition) plus their mean distance to the
    fingertips in units of the region radius (reach).

    Returns:
        targets (S, K, 3) offset outward, their normals (S, K, 3), initial rotations (S, 3, 3),
        translations (S, 3).
    """
    from ._gripper_frame import contact_centroids

    q0 = _preshape(spec, cfg)
    tips = contact_centroids(spec, q0)  # (K, 3) base frame
    m = cfg.target_draws
    sp, sn = points[seeds], normals[seeds]
    # the fingertips' centroid starts midway through the object below the seed, so the fingers
    # straddle it: depth = half the distance to the first opposite-facing surface along −normal
    half = 0.5 * _through_depth(points, normals, sp, sn, cfg.region_radius)
    R, t = _initial_poses(spec, np.repeat(sp, m, 0), np.repeat(sn, m, 0), -np.repeat(half, m), rng, q=q0)  # (S·m, …)
    world = (np.einsum("nij,kj->nki", R, tips) + t[:, None]).reshape(len(seeds), m, -1, 3)  # (S, m, K, 3)
    K = world.shape[2]
    nn, gap = _nearest_in_region(points, sp, world.reshape(len(seeds), -1, 3), cfg.region_radius)
    nn, gap = nn.reshape(len(seeds), m, K), gap.reshape(len(seeds), m, K)
    score = np.linalg.norm(normals[nn].mean(2), axis=-1) + gap.mean(2) / cfg.region_radius  # (S, m)
    b = np.argmin(score, axis=1)
    pick = nn[np.arange(len(seeds)), b]  # (S, K)
    best = np.arange(len(seeds)) * m + b
    return points[pick] + cfg.target_offset * normals[pick], normals[pick], R[best], t[best]


def _on_accelerator() -> bool:
    """Whether JAX computes on a GPU or TPU: the host searches below then run there instead, as
    brute force over every surface sample (the host's KD-tree and blocked NumPy are faster on a
    CPU, and would not keep up with an accelerator's batch)."""
    return jax.default_backend() != "cpu"


def _nearest_in_region(points, centres, queries, radius, k: int = 16, *, device: bool | None = None):
    """For each centre i (a surface point, so its region holds at least itself) and each of its
    queries (S, Q, 3): the index of the surface point nearest to the query among those within
    ``radius`` of the centre, and its distance — exact: through a
    KD-tree's ``k`` nearest points (all host cores), and over the whole region for the queries none
    of whose ``k`` nearest points lies in it; on an accelerator (``device``, default
    :func:`_on_accelerator`) every point against every query, in float32."""
    if device if device is not None else _on_accelerator():
        nn, gap = _nearest_in_region_jax(*(jnp.asarray(x, jnp.float32) for x in (points, centres, queries)),
                                         float(radius))
        return np.asarray(nn).reshape(-1), np.asarray(gap, float).reshape(-1)
    from scipy.spatial import cKDTree

    S, Q = queries.shape[:2]
    flat = queries.reshape(-1, 3)
    owner = np.repeat(np.arange(S), Q)
    dist, idx = cKDTree(points).query(flat, k=min(k, len(points)), workers=-1)
    dist, idx = dist.reshape(len(flat), -1), idx.reshape(len(flat), -1)
    inside = np.sum((points[idx] - centres[owner][:, None]) ** 2, axis=-1) < radius**2
    first = np.argmax(inside, axis=1)
    rows = np.arange(len(flat))
    nn, gap = idx[rows, first], dist[rows, first]
    for r in np.flatnonzero(~inside.any(axis=1)):
        region = np.flatnonzero(np.sum((points - centres[owner[r]]) ** 2, axis=-1) < radius**2)
        d2 = np.sum((points[region] - flat[r]) ** 2, axis=-1)
        j = int(np.argmin(d2))
        nn[r], gap[r] = region[j], np.sqrt(d2[j])
    return nn, gap


def _blocks(x, block: int):
    """(S, …) → (ceil(S / block), block, …), the last block padded with copies of row 0."""
    pad = (-x.shape[0]) % block
    x = jnp.concatenate([x, jnp.broadcast_to(x[:1], (pad,) + x.shape[1:])])
    return x.reshape((-1, block) + x.shape[1:])


@jax.jit
def _nearest_in_region_jax(points, centres, queries, radius):
    """:func:`_nearest_in_region` on the accelerator: 16 centres at a time, (16, Q, M) distances."""
    S = centres.shape[0]

    def one(args):
        c, q = args  # (b, 3), (b, Q, 3)
        inside = jnp.sum((points[None] - c[:, None]) ** 2, -1) < radius**2  # (b, M)
        d2 = jnp.sum((q[:, :, None] - points[None, None]) ** 2, -1)  # (b, Q, M)
        d2 = jnp.where(inside[:, None], d2, jnp.inf)
        j = jnp.argmin(d2, axis=-1)
        return j, jnp.sqrt(jnp.take_along_axis(d2, j[..., None], -1)[..., 0])

    nn, gap = jax.lax.map(one, (_blocks(centres, 16), _blocks(queries, 16)))
    return nn.reshape((-1,) + nn.shape[2:])[:S], gap.reshape((-1,) + gap.shape[2:])[:S]


@functools.partial(jax.jit, static_argnames=("block",))
def _through_depth_jax(points, normals, sp, sn, cap, radius, block: int = 64):
    """:func:`_through_depth` on the accelerator."""
    S = sp.shape[0]

    def one(args):
        p, n = args  # (b, 3)
        rel = points[:, None] - p[None]  # (M, b, 3)
        s = -jnp.sum(rel * n[None], -1)  # along −normal
        ok = (s > 0.005) & (jnp.sum(rel * rel, -1) - s**2 < radius**2) & (normals @ n.T < 0)
        return jnp.minimum(jnp.min(jnp.where(ok, s, jnp.inf), axis=0), cap)

    return jax.lax.map(one, (_blocks(sp, block), _blocks(sn, block))).reshape(-1)[:S]


def _through_depth(points, normals, sp, sn, cap, radius=0.01, block: int = 64, *, device: bool | None = None):
    """(S,) distance from each seed along its −normal to the nearest surface sample within
    ``radius`` of that line whose normal faces the other way (``cap`` where none); ``block`` seeds
    at a time against every sample (on an accelerator, ``device``: there, in float32)."""
    if device if device is not None else _on_accelerator():
        args = (jnp.asarray(x, jnp.float32) for x in (points, normals, sp, sn))
        return np.asarray(_through_depth_jax(*args, float(cap), float(radius), block=block), float)
    out = np.full(len(sp), float(cap))
    sq = np.einsum("ij,ij->i", points, points)
    for i in range(0, len(sp), block):
        p, n = sp[i : i + block], sn[i : i + block]
        s = -(points @ n.T - np.einsum("ij,ij->i", p, n)[None])  # (M, b) along −normal
        d2 = sq[:, None] - 2.0 * points @ p.T + np.einsum("ij,ij->i", p, p)[None]  # (M, b)
        ok = (s > 0.005) & (d2 - s**2 < radius**2) & (normals @ n.T < 0)
        out[i : i + block] = np.minimum(np.where(ok, s, np.inf).min(axis=0, initial=np.inf), cap)
    return out


def _preshape(spec, cfg) -> np.ndarray:
    q_open, q_closed = np.asarray(spec.q_open, float), np.asarray(spec.q_closed, float)
    if cfg.targets == "region":
        return q_open
    return q_open + cfg.preshape * (q_closed - q_open)


def _solver(spec: GripperSpec, cfg: ContactMatchingConfig):
    """The jitted, vmapped optimiser of one gripper and config (built once per spec)."""
    key = ("contact_matching_solver", cfg.model_dump_json())
    return spec.cached(key, lambda: _build_solver(spec, cfg))


def _build_solver(spec: GripperSpec, cfg: ContactMatchingConfig):
    ft = fingertips(spec)
    kin = kinematics(spec)
    cm = collision_model(spec)
    perms = jnp.asarray(list(itertools.permutations(range(ft.k))) if ft.k <= 5 else [tuple(range(ft.k))])
    lo, hi = jnp.asarray(spec.lower, jnp.float32), jnp.asarray(spec.upper, jnp.float32)
    links = jnp.asarray(ft.link)
    fp, fn = jnp.asarray(ft.points, jnp.float32), jnp.asarray(ft.normals, jnp.float32)
    ar = jnp.arange(ft.k)

    def pose(params, R0):
        return so3_exp(params["w"]) @ R0, params["t"]

    def loss(params, R0, tp, tn, pen_pts):
        R, t = pose(params, R0)
        q = params["q"]
        Rl, tl = kin.link_transforms(q)
        Rw = R @ Rl[links]  # (K, 3, 3)
        tw = jnp.einsum("ij,kj->ki", R, tl[links]) + t
        cp = jnp.einsum("kij,kcj->kci", Rw, fp) + tw[:, None]  # (K, C, 3) candidate points
        cn = jnp.einsum("kij,kcj->kci", Rw, fn)
        d2 = jnp.sum((cp[:, :, None] - tp[None, None]) ** 2, -1)  # (K, C, K): fingertip k, candidate, target
        best = jnp.argmin(d2, axis=1)  # (K, K) each fingertip's best candidate per target
        pos = jnp.min(d2, axis=1)
        ncos = jnp.take_along_axis(jnp.einsum("kcj,mj->kcm", cn, -tn), best[:, None, :], axis=1)[:, 0]
        per_pos = jnp.mean(pos[ar[None], perms], axis=1)  # per permutation
        per = per_pos + cfg.w_normal * jnp.mean(0.5 * (1 - ncos)[ar[None], perms], axis=1)
        lim = jnp.sum(jax.nn.relu(q - hi) ** 2 + jax.nn.relu(lo - q) ** 2)
        T = jnp.eye(4).at[:3, :3].set(R).at[:3, 3].set(t)
        pen = cm.penetration_cost(T, jnp.clip(q, lo, hi), pen_pts) / pen_pts.shape[0]
        return jnp.min(per) + cfg.w_limits * lim + cfg.w_penetration * pen, (jnp.sqrt(jnp.min(per_pos)), cp)

    def inside_depth(cp, pen_pts, pen_nrm):
        """Deepest fingertip contact point behind its nearest surface sample (along that sample's
        outward normal): a fingertip wholly inside the object holds no surface point, so the
        penetration term cannot see it."""
        flat = cp.reshape(-1, 3)
        nn = jnp.argmin(jnp.sum((flat[:, None] - pen_pts[None]) ** 2, -1), axis=1)
        side = jnp.sum((flat - pen_pts[nn]) * pen_nrm[nn], -1)
        return jnp.max(jax.nn.relu(-side))

    lr = cfg.lr if cfg.lr_final is None else optax.cosine_decay_schedule(cfg.lr, cfg.steps, alpha=cfg.lr_final / cfg.lr)
    opt = optax.adamw(lr, weight_decay=0.0)

    def solve(R0, t0, tp, tn, pen_pts, pen_nrm):
        params = {"w": jnp.zeros(3), "t": t0, "q": jnp.asarray(_preshape(spec, cfg), jnp.float32)}

        def step(carry, _):
            params, state = carry
            (val, _), g = jax.value_and_grad(loss, has_aux=True)(params, R0, tp, tn, pen_pts)
            upd, state = opt.update(g, state, params)
            params = optax.apply_updates(params, upd)
            params["q"] = jnp.clip(params["q"], lo, hi)
            return (params, state), val

        (params, _), _ = jax.lax.scan(step, (params, opt.init(params)), None, length=cfg.steps)
        _, (err, cp) = loss(params, R0, tp, tn, pen_pts)
        R, t = pose(params, R0)
        return R, t, params["q"], err, inside_depth(cp, pen_pts, pen_nrm)

    # objects × seeds: each object's penetration samples shared by its seeds
    return jax.jit(jax.vmap(jax.vmap(solve, in_axes=(0, 0, 0, 0, None, None))))


def sample_contact_matching(spec: GripperSpec, points: np.ndarray, normals: np.ndarray,
                            cfg: ContactMatchingConfig = ContactMatchingConfig(), *, seed: int = 0):
    """Dexterous grasps on an object given its surface samples (object frame).

    Args:
        points, normals: (M, 3) surface samples and outward normals.
    Returns:
        T_obj_base (N, 4, 4), DoF vectors (N, D), mean fingertip error (N,) — only the grasps whose
        error is below ``cfg.max_error`` and with no fingertip inside the object (``max_inside``);
        and the unfiltered errors (S,) for yield statistics.
    """
    return sample_contact_matching_many(spec, [(points, normals)], cfg, seeds=[seed])[0]


def sample_contact_matching_many(spec: GripperSpec, clouds, cfg: ContactMatchingConfig = ContactMatchingConfig(), *,
                                 seeds, pad_to: int | None = None, ups=None) -> list[tuple]:
    """:func:`sample_contact_matching` for several objects in one optimiser call (objects × seeds
    under one vmap), each object with its own ``seed``; what each object gets does not depend on
    the others in the call (each seed's optimisation is independent), only on the call's shape.

    Args:
        clouds: per object ``(points (M_i, 3), normals (M_i, 3))``, object frame.
        seeds: one random seed per object.
        pad_to: run the optimiser on this many objects (repeating the last), so that calls with
            fewer objects reuse one compiled shape.
        ups: per object the table's up direction in its frame, or None (anywhere on the object):
            seeds lie on the points whose normal makes a cosine ≥ ``cfg.seed_up_min`` with it.
    Returns:
        per object, what :func:`sample_contact_matching` returns.
    """
    clouds, seeds = list(clouds), list(seeds)
    if len(clouds) != len(seeds):
        raise ValueError(f"sample_contact_matching_many: {len(clouds)} objects but {len(seeds)} seeds")
    if not clouds:
        return []
    ft = fingertips(spec)
    if ft.k == 0:
        raise ValueError(f"gripper '{spec.name}' has no contact candidates; contact matching needs them")
    ups = [None] * len(clouds) if ups is None else list(ups)
    inputs = []
    for (points, normals), seed, up in zip(clouds, seeds, ups):
        rng = np.random.default_rng(seed)
        sd = seed_points(points, normals, cfg.seeds, rng, up=up, up_min=cfg.seed_up_min)
        if len(sd) < cfg.seeds:  # keep the solver's static batch size
            sd = np.resize(sd, cfg.seeds)
        if cfg.targets == "projected":
            tp, tn, R0, t0 = _projected(spec, points, normals, sd, cfg, rng)
        else:
            tp, tn = _targets(points, normals, sd, ft.k, cfg, rng)
            R0, t0 = _initial_poses(spec, points[sd], normals[sd], cfg.init_distance, rng)
        pen_idx = rng.choice(len(points), size=cfg.penetration_points, replace=len(points) < cfg.penetration_points)
        inputs.append((R0, t0, tp, tn, points[pen_idx], normals[pen_idx]))
    rows = inputs + [inputs[-1]] * max(0, (pad_to or 0) - len(inputs))
    stacked = [jnp.asarray(np.stack([r[i] for r in rows]), jnp.float32) for i in range(6)]
    out = _solver(spec, cfg)(*stacked)
    R, t, q, err, inside = (np.asarray(x, dtype=float)[: len(inputs)] for x in out)
    results = []
    for o in range(len(inputs)):
        T = np.tile(np.eye(4), (cfg.seeds, 1, 1))
        T[:, :3, :3], T[:, :3, 3] = R[o], t[o]
        keep = (err[o] < cfg.max_error) & (inside[o] <= cfg.max_inside)
        results.append((T[keep], q[o][keep], err[o][keep], err[o]))
    return results


__all__ = ["ContactMatchingConfig", "sample_contact_matching", "sample_contact_matching_many"]


def open_until_clear(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray, points: np.ndarray,
                     clearance: float, steps: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Each grasp's DoFs moved towards ``spec.q_open`` by the smallest of ``steps`` equal fractions
    that leaves every collision primitive ``clearance`` (m) off ``points`` — the pose the closing
    motion then starts from; grasps that penetrate even fully open are dropped.

    Returns:
        (kept indices (K,), their DoFs (K, D)).
    """
    cm = collision_model(spec)
    n = len(T_obj_base)
    if n == 0 or cm.n == 0:
        return np.arange(n), np.asarray(dofs)
    T = np.asarray(T_obj_base, np.float32)
    q_grasp = np.asarray(dofs, np.float32)
    q_open = np.asarray(spec.q_open, np.float32)
    chosen = np.full(n, -1)
    out = np.asarray(dofs, np.float64).copy()
    for k in range(steps + 1):
        rem = np.flatnonzero(chosen < 0)  # only the grasps not yet clear are checked again
        if len(rem) == 0:
            break
        s = k / steps
        q = (1 - s) * q_grasp[rem] + s * q_open
        new = ~primitive_near(spec, T[rem], q, points, clearance).any(axis=1)
        out[rem[new]] = q[new]
        chosen[rem[new]] = k
    keep = np.flatnonzero(chosen >= 0)
    return keep, out[keep]


def finger_groups(spec: GripperSpec) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per fingertip (contact-candidate link): the DoFs that move it and no other fingertip, and the
    collision primitives those DoFs move — the finger as a chain of its own. Read off the kinematics
    (which links each DoF moves), so it holds for any hand; DoFs shared by fingertips (a wrist) and
    fingertips without DoFs of their own get empty groups. Built once per spec."""
    return spec.cached("finger_groups", lambda: _finger_groups(spec))


def _finger_groups(spec: GripperSpec) -> list[tuple[np.ndarray, np.ndarray]]:
    kin, cm, ft = kinematics(spec), collision_model(spec), fingertips(spec)
    q0 = np.asarray(spec.q_open, np.float32)
    base = np.asarray(kin.forward(q0), float)
    moves = np.zeros((spec.n_dofs, kin.n_links), bool)  # DoF j moves link l
    for j in range(spec.n_dofs):
        for d in (0.05, -0.05):
            q = q0.copy()
            q[j] = np.clip(q[j] + d, spec.lower[j], spec.upper[j])
            moves[j] |= np.abs(np.asarray(kin.forward(q), float) - base).max(axis=(1, 2)) > 1e-7
    tips = moves[:, ft.link]  # (D, K)
    out = []
    for k in range(ft.k):
        own = np.flatnonzero(tips[:, k] & (tips.sum(1) == 1))
        links = moves[own].any(0) if len(own) else np.zeros(kin.n_links, bool)
        out.append((own, np.flatnonzero(links[np.asarray(cm.link)])))
    return out


def close_fingers_until(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray, points: np.ndarray,
                        gap: float, steps: int = 20) -> np.ndarray:
    """Each finger of each grasp (:func:`finger_groups`) moved along its straight DoF path towards
    ``spec.q_closed`` by the largest of ``steps`` equal fractions before which none of its primitives
    comes within ``gap`` (m) of ``points`` — the fingers close on the object together, each stopping
    next to it; a finger that meets nothing ends closed. Fingers already within ``gap`` stay.

    Returns:
        (N, D) the new DoFs.
    """
    n = len(T_obj_base)
    groups = finger_groups(spec)
    if n == 0 or not groups:
        return np.asarray(dofs, np.float64)
    q = np.asarray(dofs, np.float64)
    own = np.zeros(spec.n_dofs, bool)
    for d, _ in groups:
        own[d] = True
    delta = np.where(own, np.asarray(spec.q_closed, float) - q, 0.0)  # (N, D)
    fr = np.arange(steps + 1) / steps
    qs = (q[:, None] + fr[None, :, None] * delta[:, None]).reshape(-1, spec.n_dofs)  # every fraction of every grasp
    Ts = np.repeat(np.asarray(T_obj_base), steps + 1, axis=0)
    close = primitive_near(spec, Ts, qs, points, gap).reshape(n, steps + 1, -1)
    out = q.copy()
    for d, prims in groups:
        if len(d) == 0 or len(prims) == 0:
            continue
        near = close[:, :, prims].any(-1)  # (N, S+1)
        first = np.where(near.any(1), near.argmax(1), steps + 1)  # the first fraction that comes too close
        k = np.maximum(first - 1, 0)
        out[:, d] = q[:, d] + fr[k][:, None] * delta[:, d]
    return out


def primitive_clearances(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray, points: np.ndarray,
                         block: int = 1024) -> np.ndarray:
    """(N, P) smallest signed distance (m) of each grasp's every collision primitive to ``points``
    (M, 3): the primitives' frames in one batched call, then each kind's distances over the points
    for (grasp, primitive) pairs in power-of-two blocks (few compiled sizes)."""
    n, n_prim = len(T_obj_base), collision_model(spec).n
    if n == 0 or n_prim == 0:
        return np.empty((n, n_prim))
    R, t = primitive_frames(spec, T_obj_base, dofs, block)
    return pair_clearances(spec, R.reshape(-1, 3, 3), t.reshape(-1, 3), np.tile(np.arange(n_prim), n),
                           points).reshape(n, n_prim)


def primitive_frames(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray,
                     block: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """(N, P, 3, 3) rotations and (N, P, 3) centres of each grasp's collision primitives, object frame."""
    n, n_prim = len(T_obj_base), collision_model(spec).n
    R, t = np.empty((n, n_prim, 3, 3), np.float32), np.empty((n, n_prim, 3), np.float32)
    fn = _frames_fn(spec)
    T = np.asarray(T_obj_base, np.float32)
    q = np.asarray(dofs, np.float32)
    for a in range(0, n, block):
        idx = np.arange(a, min(a + block, n))
        pad = idx[np.minimum(np.arange(pow2_bucket(len(idx), 16)), len(idx) - 1)]
        r_, t_ = fn(jnp.asarray(T[pad]), jnp.asarray(q[pad]))
        R[idx], t[idx] = np.asarray(r_)[: len(idx)], np.asarray(t_)[: len(idx)]
    return R, t


def pair_clearances(spec: GripperSpec, R: np.ndarray, t: np.ndarray, prim: np.ndarray, points: np.ndarray,
                    block: int = 256) -> np.ndarray:
    """(K,) smallest signed distance (m) to ``points`` (M, 3) of K primitives of ``spec``, primitive
    ``prim[k]`` placed at rotation ``R[k]`` and centre ``t[k]`` (the frame of the points)."""
    cm = collision_model(spec)
    kind, size = np.asarray(cm.kind)[prim], np.asarray(cm.size, np.float32)[prim]
    out = np.empty(len(prim))
    P = jnp.asarray(points, jnp.float32)
    for k in np.unique(kind):
        sel = np.flatnonzero(kind == k)
        fn = _kind_clearance_fn(int(k))
        for a in range(0, len(sel), block):
            idx = sel[a : a + block]
            pad = idx[np.minimum(np.arange(pow2_bucket(len(idx), 16)), len(idx) - 1)]
            out[idx] = np.asarray(fn(jnp.asarray(R[pad]), jnp.asarray(t[pad]), jnp.asarray(size[pad]), P))[: len(idx)]
    return out


def _frames_fn(spec: GripperSpec):
    """Jitted (T (N,4,4), q (N,D)) → the primitives' frames in T's frame, built once per spec."""

    return spec.cached("primitive_frames_fn", lambda: jax.jit(jax.vmap(collision_model(spec).scene_frames)))


@functools.cache
def _kind_clearance_fn(kind: int):
    """Jitted (R (K,3,3), t (K,3), size (K,3), points (M,3)) → (K,) smallest signed distance of
    each of K primitives of one kind to the points (the formulas of ``CollisionModel``)."""
    from kinflow.core._collision import _distance, points_in_frames

    def fn(R, t, size, P):
        return jnp.min(_distance(kind, points_in_frames(P, R, t), size), axis=0)

    return jax.jit(fn)


COVER_POINTS = 256  # farthest-point subset of a point set for the first pass of a threshold test


_COVERS: dict[tuple, tuple[np.ndarray, float]] = {}


def _cover(points: np.ndarray, k: int) -> tuple[np.ndarray, float]:
    """Indices of ``k`` farthest-point samples of ``points`` and their covering radius: every point
    lies within that distance of one of them (kept for the last few point sets: a search checks
    one set many times)."""
    key = (points.shape, k, hashlib.sha1(np.ascontiguousarray(points).tobytes()).hexdigest())
    if key not in _COVERS:
        if len(_COVERS) >= 8:
            _COVERS.pop(next(iter(_COVERS)))
        _COVERS[key] = _cover_of(points, k)
    return _COVERS[key]


def _cover_of(points: np.ndarray, k: int) -> tuple[np.ndarray, float]:
    idx = _fps_np(points, k)
    d = np.full(len(points), np.inf)
    for c in np.array_split(idx, max(1, len(idx) // 64)):  # nearest sample of every point, in blocks
        d = np.minimum(d, np.sqrt(((points[:, None, :] - points[c][None]) ** 2).sum(-1)).min(axis=1))
    return idx, float(d.max())


def primitive_near(spec: GripperSpec, T_obj_base: np.ndarray, dofs: np.ndarray, points: np.ndarray,
                   threshold: float, *, cover: int = COVER_POINTS) -> np.ndarray:
    """(N, P) whether each grasp's every collision primitive comes closer than ``threshold`` (m) to
    ``points`` (M, 3): ``primitive_clearances(...) < threshold``, decided in two passes.

    A signed distance to a box, sphere or capsule changes by at most the distance a point moves, so
    against ``cover`` farthest-point samples of the points (covering radius r) a primitive's
    smallest distance d satisfies d − r ≤ the true one ≤ d. Only the primitives with d between the
    threshold and the threshold + r are measured against every point; the rest are decided by the
    samples alone (the same decisions, up to float32 rounding)."""
    n, n_prim = len(T_obj_base), collision_model(spec).n
    points = np.asarray(points, np.float32)
    if n == 0 or n_prim == 0:
        return np.zeros((n, n_prim), bool)
    if len(points) <= 4 * cover:
        return primitive_clearances(spec, T_obj_base, dofs, points) < threshold
    idx, r = _cover(points.astype(np.float64), cover)
    R, t = primitive_frames(spec, T_obj_base, dofs)
    R, t, prim = R.reshape(-1, 3, 3), t.reshape(-1, 3), np.tile(np.arange(n_prim), n)
    d = pair_clearances(spec, R, t, prim, points[idx])
    near = d < threshold
    unsure = np.flatnonzero(~near & (d - r - 1e-6 < threshold))
    if len(unsure):
        near[unsure] = pair_clearances(spec, R[unsure], t[unsure], prim[unsure], points) < threshold
    return near.reshape(n, n_prim)

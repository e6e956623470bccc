"""The flow-matching loss of one batch: scenes encoded once, each gripper group at its own DoF."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..flow import FlowConfig, GraspState, displacement, interpolate, loss_terms, sample_prior, sample_time
from .._registry import registry


def normalizer(name: str):
    spec = registry.get(name)
    lo, hi = np.asarray(spec.lower, np.float32), np.asarray(spec.upper, np.float32)
    return lo, hi


def group_inputs(feats, centres, name, scene, poses, dofs, key, cfg: FlowConfig):
    """One gripper group's flow-matching sample: ``scene`` (n,), ``poses`` (n, G, 4, 4), ``dofs``
    (n, G, D) → the network's inputs (row scenes, T_t, u_t, t, each (n, G, …)) and the targets."""
    n, G = poses.shape[:2]
    lo, hi = normalizer(name)
    u1 = 2.0 * (dofs - lo) / (hi - lo) - 1.0 if dofs.shape[-1] else dofs
    x1 = GraspState(poses[..., :3, :3].reshape(n * G, 3, 3), poses[..., :3, 3].reshape(n * G, 3), u1.reshape(n * G, -1))
    k0, kt = jax.random.split(key)
    centre = jnp.repeat(centres[scene], G, axis=0)
    x0 = sample_prior(k0, n * G, dofs.shape[-1], jnp.zeros(3, poses.dtype), cfg, poses.dtype)
    x0 = GraspState(x0.R, x0.p + centre, x0.u)
    t = sample_time(kt, (n * G,), cfg, poses.dtype)
    xt = interpolate(x0, x1, t)
    target = displacement(xt, x1)
    T = jnp.zeros((n * G, 4, 4), poses.dtype).at[:, :3, :3].set(xt.R).at[:, :3, 3].set(xt.p).at[:, 3, 3].set(1.0)
    # each grasp reads its row's scene features in place (a per-grasp gather would copy the whole
    # feature pyramid G times)
    rows = jax.tree.map(lambda a: a[scene], feats)
    split = lambda a: a.reshape((n, G) + a.shape[1:])  # noqa: E731
    return (rows, split(T), split(xt.u), split(t)), target, t


def group_loss(net, feats, centres, name, scene, poses, dofs, key, cfg: FlowConfig):
    """Loss terms of one gripper group: ``scene`` (n,), ``poses`` (n, G, 4, 4), ``dofs`` (n, G, D)."""
    inputs, target, t = group_inputs(feats, centres, name, scene, poses, dofs, key, cfg)
    pred = jax.tree.map(lambda a: a.reshape((a.shape[0] * a.shape[1],) + a.shape[2:]), net.velocities_in_rows({name: inputs})[name])
    return loss_terms(pred, target, t, cfg)


def batch_loss(net, batch: dict, key, cfg: FlowConfig):
    """Mean loss over every grasp of the batch (groups weighted by their grasp counts).

    ``batch``: ``points`` (S, P, 3) and ``grippers`` {name: (scene (n,), poses, dofs)}. All groups go
    through the network in one pass (:meth:`FlowNet.velocities_in_rows`), each at its own DoF.
    """
    points = batch["points"]
    feats = jax.vmap(net.encode_scene)(points)
    centres = jnp.mean(points, axis=1)
    names = sorted(batch["grippers"])
    keys = jax.random.split(key, len(names))
    inputs, targets = {}, {}
    for k, name in zip(keys, names):
        scene, poses, dofs = batch["grippers"][name]
        inputs[name], *targets[name] = group_inputs(feats, centres, name, scene, poses, dofs, k, cfg)
    preds = net.velocities_in_rows(inputs)
    total, count, terms = 0.0, 0, {}
    for name in names:
        target, t = targets[name]
        pred = jax.tree.map(lambda a: a.reshape((a.shape[0] * a.shape[1],) + a.shape[2:]), preds[name])
        lt = loss_terms(pred, target, t, cfg)
        w = t.shape[0]
        total = total + lt["loss"] * w
        count += w
        for key_, v in lt.items():
            terms[f"{name}/{key_}"] = v
    return total / count, terms

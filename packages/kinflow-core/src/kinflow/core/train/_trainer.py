"""The training loop: data-parallel jitted steps, NaN guard, atomic checkpoints, exact resume, MCAP logs."""

from __future__ import annotations

import resource
import time
from pathlib import Path
from typing import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._dataset import Dataset
from .._errors import KinflowError
from .._registry import registry
from ..model import FlowNet
from ._batch import prepare
from ._checkpoint import load_checkpoint, read_meta, save_checkpoint, transfer_weights
from ._config import TrainConfig
from ._loss import batch_loss


class TrainingStopped(KinflowError, RuntimeError):
    """Training stopped on purpose (e.g. too many non-finite steps in a row)."""


def optimizer(cfg: TrainConfig):
    o = cfg.optim
    sched = optax.warmup_cosine_decay_schedule(o.init_lr, o.peak_lr, o.warmup_steps, max(o.decay_steps, o.warmup_steps + 1), o.end_lr)
    tx = optax.adamw(sched, weight_decay=o.weight_decay)
    if o.clip_norm:
        tx = optax.chain(optax.clip_by_global_norm(o.clip_norm), tx)
    return tx, sched


def gripper_names(cfg: TrainConfig, ds: Dataset | None = None) -> list[str]:
    names = list(cfg.grippers or (ds.grippers if ds is not None else []))
    if cfg.uncond_units and cfg.dummy not in names:
        names.append(cfg.dummy)
    return sorted(names)


def build_model(cfg: TrainConfig, names: list[str]) -> FlowNet:
    return FlowNet(cfg.model, [registry.get(n) for n in names], key=jax.random.PRNGKey(cfg.seed))


def _mesh():
    devs = jax.devices()
    return jax.sharding.Mesh(np.array(devs), ("data",)) if len(devs) > 1 else None


def shard_batch(arrays: dict, mesh):
    """Grasps split over devices along the grasp axis; scenes replicated (small next to the grasps)."""
    if mesh is None:
        return jax.tree.map(jnp.asarray, arrays)
    from jax.sharding import NamedSharding, PartitionSpec as P

    n = mesh.devices.size
    rep = NamedSharding(mesh, P())
    out = {"points": jax.device_put(arrays["points"], rep), "grippers": {}}
    for name, (scene, poses, dofs) in arrays["grippers"].items():
        spec = P(None, "data") if poses.shape[1] % n == 0 else P()
        sh = NamedSharding(mesh, spec)
        out["grippers"][name] = (jax.device_put(scene, rep), jax.device_put(poses, sh), jax.device_put(dofs, sh))
    return out


def make_step(cfg: TrainConfig, tx, static):
    @eqx.filter_jit
    def step(params, opt_state, batch, key):
        def loss_fn(p):
            net = eqx.combine(p, static)
            return batch_loss(net, batch, key, cfg.flow)

        (loss, terms), grads = jax.value_and_grad(loss_fn, has_aux=True)(params)
        finite = jnp.isfinite(loss) & jnp.all(jnp.array([jnp.all(jnp.isfinite(g)) for g in jax.tree.leaves(grads)]))
        updates, new_opt = tx.update(grads, opt_state, params)
        new_params = optax.apply_updates(params, updates)
        keep = lambda new, old: jax.tree.map(lambda a, b: jnp.where(finite, a, b), new, old)  # noqa: E731
        return keep(new_params, params), keep(new_opt, opt_state), loss, terms, finite, optax.global_norm(grads)

    return step


def _memory() -> dict:
    try:
        stats = jax.devices()[0].memory_stats() or {}
    except Exception:
        stats = {}
    if "peak_bytes_in_use" in stats:
        return {"device_peak_gb": stats["peak_bytes_in_use"] / 2**30}
    return {"host_max_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def checkpoint_dir(cfg: TrainConfig) -> Path:
    return Path(cfg.out) / "checkpoints"


def latest_checkpoint(cfg: TrainConfig) -> Path | None:
    d = checkpoint_dir(cfg)
    files = sorted(d.glob("step_*.npz"))
    return files[-1] if files else None


def train(cfg: TrainConfig, *, resume: bool = False, log=None, progress: Callable[[int, dict], None] | None = None,
          stop_at: int | None = None, max_seconds: float | None = None, init: str | Path | None = None) -> dict:
    """Run (or continue) training; returns the last step's metrics and the checkpoint path.

    ``stop_at`` ends the run early at that step, ``max_seconds`` once that much time has passed
    (a checkpoint is written either way), as an interruption would. ``init``: start from that
    checkpoint's weights (fine-tuning: the same network config; a fresh optimiser and schedule from
    step 0). A run whose gripper list differs from the checkpoint's (a new gripper) takes the
    shared network and the embeddings of the grippers both know, and starts the others' fresh
    (:func:`transfer_weights`). Ignored when ``resume`` finds a checkpoint of this run.
    """
    t_start = time.perf_counter()
    ds = Dataset(cfg.dataset)
    names = gripper_names(cfg, ds)
    data_grippers = [n for n in names if n != cfg.dummy or n in ds.grippers]
    net = build_model(cfg, names)
    params, static = eqx.partition(net, eqx.is_inexact_array)
    tx, sched = optimizer(cfg)
    opt_state = tx.init(params)
    start = 0
    ckpt = latest_checkpoint(cfg) if resume else None
    if ckpt is not None:
        meta = read_meta(ckpt)
        if meta.get("config", {}).get("model") != cfg.model.model_dump(mode="json"):
            raise KinflowError(f"{ckpt}: field 'config.model' differs from the run's config; cannot resume")
        params, opt_state, meta = load_checkpoint(ckpt, params, opt_state)
        start = int(meta["step"])
        if log:
            log.event("resume", f"resumed from {ckpt} at step {start}", path=str(ckpt), step=start)
    elif init is not None:
        meta = read_meta(init)
        if meta.get("config", {}).get("model") != cfg.model.model_dump(mode="json"):
            raise KinflowError(f"{init}: field 'config.model' differs from the run's model config; cannot start from it")
        src = list(meta.get("grippers", []))
        if src == list(names):
            params, _, _ = load_checkpoint(init, params)
            fresh = []
        else:  # another gripper list: the shared network and the grippers both know come from the file
            unknown = [g for g in src if g not in registry.names()]
            if unknown:
                raise KinflowError(f"{init}: field 'grippers' names {unknown}, not installed here; install their "
                                   "plugins to start from this checkpoint")
            src_params, _ = eqx.partition(build_model(cfg, src), eqx.is_inexact_array)
            src_params, _, _ = load_checkpoint(init, src_params)
            params, fresh = transfer_weights(src_params, params)
        if log:
            new = sorted(set(names) - set(src))
            log.event("init", f"weights from {init}" + (f"; new grippers {new} start fresh" if new else ""),
                      path=str(init), step=int(meta.get("step", 0)), grippers=src, new_grippers=new, fresh=fresh)
    mesh = _mesh() if cfg.data_parallel == "auto" else None
    step_fn = make_step(cfg, tx, static)
    batches = ds.batches(units_per_gripper=cfg.units_per_gripper, grasps_per_scene=cfg.grasps_per_scene,
                         grippers=[n for n in data_grippers if n in ds.grippers], seed=cfg.seed, start=start,
                         min_held=cfg.min_scene_grasps)
    bad_in_a_row = 0
    last = {}
    end = min(cfg.steps, stop_at) if stop_at is not None else cfg.steps
    t_prev = time.perf_counter()
    for step in range(start, end):
        raw = next(batches)
        arrays = prepare(raw, seed=cfg.seed, step=step, rotate_z=cfg.rotate_z, shuffle_points=cfg.shuffle_points,
                         uncond_units=cfg.uncond_units if cfg.dummy in names else 0, dummy=cfg.dummy)
        batch = shard_batch(arrays, mesh)
        key = jax.random.fold_in(jax.random.PRNGKey(cfg.seed), step)
        params, opt_state, loss, terms, finite, gnorm = step_fn(params, opt_state, batch, key)
        loss = float(loss)
        now = time.perf_counter()
        last = {"loss": loss, "lr": float(sched(step)), "grad_norm": float(gnorm), "step_time_s": now - t_prev,
                **{k: float(v) for k, v in terms.items()}}
        t_prev = now
        if not bool(finite):
            bad_in_a_row += 1
            if log:
                log.event("nonfinite", f"step {step}: non-finite loss or gradient; update skipped", step=step, loss=loss)
            if bad_in_a_row >= cfg.nan_patience:
                raise TrainingStopped(f"training stopped at step {step}: {bad_in_a_row} non-finite steps in a row "
                                      f"(lower optim.peak_lr or check the dataset)")
        else:
            bad_in_a_row = 0
        if log and (step % cfg.log_every == 0 or step == end - 1):
            log.log_metrics(step, **last, **_memory())
        if progress:
            progress(step + 1, last)
        out_of_time = max_seconds is not None and time.perf_counter() - t_start > max_seconds
        if (step + 1) % cfg.checkpoint_every == 0 or step + 1 == end or out_of_time:
            path = write_checkpoint(cfg, params, opt_state, step + 1, names)
            if log:
                log.event("checkpoint", f"wrote {path}", path=str(path), step=step + 1)
        if out_of_time:
            end = step + 1
            break
    net = eqx.combine(params, static)
    return {"metrics": last, "checkpoint": latest_checkpoint(cfg), "model": net, "step": end}


def write_checkpoint(cfg: TrainConfig, params, opt_state, step: int, names: list[str]) -> Path:
    d = checkpoint_dir(cfg)
    path = save_checkpoint(d / f"step_{step:08d}.npz", params, opt_state,
                           {"step": step, "grippers": names, "config": cfg.model_dump(mode="json")})
    for old in sorted(d.glob("step_*.npz"))[: -cfg.keep_checkpoints]:
        old.unlink(missing_ok=True)
    return path


def load_model(path: str | Path) -> tuple[FlowNet, TrainConfig, dict]:
    """A trained model from a checkpoint (its config and gripper list travel inside)."""
    meta = read_meta(path)
    config = dict(meta["config"])
    if isinstance(config.get("model"), dict) and "tp_mode" not in config["model"]:
        # written before FlowNetConfig.tp_mode existed: its FCTPs were channel-wise
        config["model"] = {**config["model"], "tp_mode": "channelwise"}
    cfg = TrainConfig.model_validate(config)
    net = build_model(cfg, meta["grippers"])
    params, static = eqx.partition(net, eqx.is_inexact_array)
    params, _, meta = load_checkpoint(path, params)
    return eqx.combine(params, static), cfg, meta

"""Checkpoints: parameters, optimiser state and run state in one NPZ (no pickles), written atomically."""

from __future__ import annotations

import io
import json
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from .._errors import KinflowError
from .._scene import atomic_write_bytes, numpy_load_error

FORMAT = "kinflow-checkpoint"
VERSION = 1


class CheckpointError(KinflowError, ValueError):
    """A checkpoint is missing, corrupt or does not fit the model it is loaded into."""


def save_checkpoint(path: str | Path, params, opt_state, meta: dict) -> Path:
    """Write arrays of ``params`` and ``opt_state`` (pytrees) and JSON ``meta`` to ``path``."""
    p_leaves = jax.tree.leaves(params)
    o_leaves = jax.tree.leaves(opt_state)
    arrays = {f"p{i:05d}": np.asarray(x) for i, x in enumerate(p_leaves)}
    arrays.update({f"o{i:05d}": np.asarray(x) for i, x in enumerate(o_leaves)})
    header = {"format": FORMAT, "version": VERSION, "n_params": len(p_leaves), "n_opt": len(o_leaves), **meta}
    arrays["meta"] = np.array(json.dumps(header, sort_keys=True))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


def read_meta(path: str | Path) -> dict:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise CheckpointError(f"{path}: checkpoint not found") from None
    except Exception as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({numpy_load_error(path, exc)})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != VERSION:
        got = (meta.get("format"), meta.get("version")) if isinstance(meta, dict) else (type(meta).__name__, None)
        raise CheckpointError(f"{path}: field 'format': expected {FORMAT} v{VERSION}, got {got[0]} v{got[1]}")
    for key in ("n_params", "n_opt"):
        if not isinstance(meta.get(key), int) or meta[key] < 0:
            raise CheckpointError(f"{path}: field 'meta.{key}': missing or not a count ({meta.get(key)!r})")
    return meta


def load_checkpoint(path: str | Path, params_like, opt_state_like=None):
    """Arrays from ``path`` put into the structures of ``params_like`` (and ``opt_state_like``).

    Returns:
        (params, opt_state or None, meta)
    """
    path = Path(path)
    meta = read_meta(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files if k != "meta"}
    except Exception as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None

    def fill(like, prefix, n):
        leaves, tree = jax.tree.flatten(like)
        if len(leaves) != n:
            raise CheckpointError(f"{path}: holds {n} {prefix} arrays, the model has {len(leaves)} (another config?)")
        out = []
        for i, ref in enumerate(leaves):
            a = data.get(f"{prefix}{i:05d}")
            if a is None:
                raise CheckpointError(f"{path}: field '{prefix}{i:05d}' missing (truncated?)")
            if tuple(a.shape) != tuple(np.shape(ref)):
                raise CheckpointError(f"{path}: field '{prefix}{i:05d}' has shape {a.shape}, the model expects {np.shape(ref)}")
            if a.dtype.kind not in "fiub":
                raise CheckpointError(f"{path}: field '{prefix}{i:05d}' holds {a.dtype} values, not numbers")
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise CheckpointError(f"{path}: field '{prefix}{i:05d}' holds NaN or infinite values (a diverged run?)")
            out.append(jax.numpy.asarray(a, dtype=getattr(ref, "dtype", a.dtype)))
        return jax.tree.unflatten(tree, out)

    params = fill(params_like, "p", meta["n_params"])
    opt = fill(opt_state_like, "o", meta["n_opt"]) if opt_state_like is not None else None
    return params, opt, meta


def transfer_weights(src, dst):
    """``dst`` (a parameter pytree) with every array that ``src`` holds at the same path and shape.

    For networks of one config and different gripper lists: everything but the per-gripper
    embeddings is shared, so a new gripper's embeddings are the only arrays left as ``dst`` has
    them. Returns (the tree, the paths of the arrays not taken from ``src``)."""
    import jax

    have = {jax.tree_util.keystr(k): v for k, v in jax.tree_util.tree_flatten_with_path(src)[0]}
    flat, tree = jax.tree_util.tree_flatten_with_path(dst)
    out, fresh = [], []
    for k, v in flat:
        name = jax.tree_util.keystr(k)
        a = have.get(name)
        if a is not None and np.shape(a) == np.shape(v):
            out.append(a)
        else:
            out.append(v)
            fresh.append(name)
    return jax.tree_util.tree_unflatten(tree, out), fresh


def trainable(model):
    """(arrays, static) split of an equinox model."""
    return eqx.partition(model, eqx.is_inexact_array)


def export_weights(src: str | Path, dst: str | Path, *, half: bool = True, extra: dict | None = None) -> Path:
    """A weights-only copy of checkpoint ``src`` at ``dst`` (what a model package ships): the network
    parameters (float16 when ``half``; loaded back as float32), the config and gripper list, no
    optimiser state; ``extra`` (provenance, results table) is added to its meta."""
    src = Path(src)
    meta = read_meta(src)
    try:
        with np.load(src, allow_pickle=False) as z:
            params = [z[f"p{i:05d}"] for i in range(meta["n_params"])]
    except Exception as exc:
        raise CheckpointError(f"{src}: not a readable checkpoint ({numpy_load_error(src, exc)})") from None
    if half:
        params = [p.astype(np.float16) if p.dtype == np.float32 else p for p in params]
        big = [i for i, p in enumerate(params) if p.dtype == np.float16 and not np.all(np.isfinite(p))]
        if big:
            raise CheckpointError(f"{src}: field 'p{big[0]:05d}' overflows float16; export with half=False")
    keep = {k: v for k, v in meta.items() if k not in ("format", "version", "n_params", "n_opt")}
    keep.update({"weights_only": True, "dtype": "float16" if half else "float32", "exported_from": src.name,
                 **(extra or {})})
    return save_checkpoint(dst, params, [], keep)

"""JAX's persistent compilation cache in the user's cache directory, so a second run does not recompile."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    base = os.environ.get("KINFLOW_CACHE") or os.path.join(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "kinflow")
    return Path(base)


def enable_compilation_cache() -> Path | None:
    """Turn on JAX's persistent cache under ``cache_dir()/jax`` (no-op if it cannot be created).
    A cache folder the user named for JAX itself (``JAX_COMPILATION_CACHE_DIR``) is kept."""
    import jax

    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return Path(os.environ["JAX_COMPILATION_CACHE_DIR"])
    path = cache_dir() / "jax"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    return path

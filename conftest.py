"""Test-session settings shared by every package's tests."""

import os
import tempfile

# One persistent JAX compilation cache per test session (subprocesses inherit it), so tests that
# build the same jitted programs compile them once.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", tempfile.mkdtemp(prefix="kinflow-jax-cache-"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")

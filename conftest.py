"""Test-session settings shared by every package's tests."""

import os
import tempfile

# One persistent JAX compilation cache per test session (subprocesses inherit it), so tests that
# build the same jitted programs compile them once.
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", tempfile.mkdtemp(prefix="kinflow-jax-cache-"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")

# pytest-xdist starts its workers with COLUMNS=80, which the CLI's rich consoles (created at import)
# would keep for good; tests that check wide output set their own width.
if "PYTEST_XDIST_WORKER" in os.environ:
    os.environ.pop("COLUMNS", None)
    os.environ.pop("LINES", None)

# With at least one xdist worker per core the workers already fill the machine: each runs XLA's CPU
# programs (and OpenMP/BLAS) on one thread instead of every worker's thread pools contending for the
# same cores (5 % less wall time for two compile-heavy modules on 2 cores). Set before any JAX
# backend starts; subprocesses inherit it.
_workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT") or 0)
_cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
if _workers and _workers >= _cores and "xla_cpu_multi_thread_eigen" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false").strip()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

import gc  # noqa: E402
import sys  # noqa: E402

import pytest  # noqa: E402


def _mappings() -> tuple[int, int]:
    """This process's memory mappings and the kernel's per-process limit (Linux; else (0, 1))."""
    try:
        with open("/proc/self/maps", "rb") as f:
            used = sum(1 for _ in f)
        with open("/proc/sys/vm/max_map_count") as f:
            return used, int(f.read())
    except OSError:
        return 0, 1


def _release():
    if "jax" in sys.modules:
        sys.modules["jax"].clear_caches()
        gc.collect()


@pytest.fixture(autouse=True)
def _release_compiled_programs_when_mappings_run_high():
    """The same release between two tests of one module once the mappings pass half the limit: a
    module of many in-process CLI runs (the docs' commands) reaches the limit on its own."""
    yield
    used, limit = _mappings()
    if used > limit // 2:
        _release()


@pytest.fixture(scope="module", autouse=True)
def _release_compiled_programs():
    """Free every compiled JAX program after each test module. XLA's CPU backend maps a few
    memory regions per compiled program, and one test process compiles thousands: kept alive, they
    reach the kernel's per-process limit on mappings (vm.max_map_count, 65,530 by default), where
    the next compile fails and the process dies. Programs a later module needs are reloaded from
    the session's persistent compilation cache above."""
    yield
    _release()

"""Every test writes hulls, procedural meshes and run logs under a private temporary folder."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def kinflow_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("kinflow-cache")
    mp.setenv("KINFLOW_CACHE", str(root))
    mp.setenv("KINFLOW_RUNS", str(root / "runs"))
    yield root
    mp.undo()

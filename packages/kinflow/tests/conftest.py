"""Every test writes hulls, procedural meshes and run logs under a private temporary folder."""

from __future__ import annotations

import pytest
from kinflow_testing import private_cache  # noqa: F401


@pytest.fixture(scope="session", autouse=True)
def kinflow_cache(private_cache):  # noqa: F811
    return private_cache

"""Shared fixtures: a private cache folder, the procedural library and one settled scene."""

from __future__ import annotations

import pytest
from kinflow_testing import private_cache  # noqa: F401


@pytest.fixture(scope="session", autouse=True)
def kinflow_cache(private_cache):  # noqa: F811
    """Every test writes hulls, procedural meshes and run logs under a temporary folder."""
    return private_cache


@pytest.fixture(scope="session")
def library(kinflow_cache):
    from kinflow.datagen import procedural_objects

    return procedural_objects()


@pytest.fixture(scope="session")
def scene(library):
    from kinflow.datagen import generate_scene

    return generate_scene(library, seed=4)


@pytest.fixture(scope="session")
def tiny_coacd():
    from kinflow.datagen import CoacdConfig

    return CoacdConfig(threshold=0.1, max_convex_hulls=8, preprocess_mode="off", resolution=300,
                       mcts_iterations=10, mcts_nodes=5, mcts_max_depth=1)

"""Shared fixtures: the registered grippers and the optional reference assets in ../shared."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_ASSETS = Path(os.environ.get("KINFLOW_SHARED_ASSETS", REPO.parent / "shared" / "assets"))


def shared_assets(sub: str = "") -> Path:
    """The reference assets folder, or skip the test with the reason."""
    path = SHARED_ASSETS / sub
    if not path.exists():
        pytest.skip(f"reference assets not found at {path} (set KINFLOW_SHARED_ASSETS to use them)")
    return path


def gripper_names() -> list[str]:
    from kinflow.core import registry

    return registry.names()

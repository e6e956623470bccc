"""Errors of kinflow-datagen: each names the file (or object) and what was expected."""

from __future__ import annotations

from pathlib import Path

from kinflow.core import KinflowError


class DatagenError(KinflowError, ValueError):
    """Base class of datagen errors."""


class MeshError(DatagenError):
    """A mesh file cannot be used: unreadable, not watertight, implausible scale."""

    def __init__(self, path: str | Path | None, message: str):
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if self.path else message)


class PointCloudError(DatagenError):
    """A point cloud is empty, holds NaNs or is too small for the request."""


class DatagenWarning(UserWarning):
    """Work went on with less than asked: a mesh skipped, a scene with fewer objects than wanted."""

"""Errors users see: one line naming the file and the field."""

from __future__ import annotations

from pathlib import Path


class KinflowError(Exception):
    """Base class of every error kinflow raises on purpose."""


class GripperSpecError(KinflowError, ValueError):
    """A gripper spec or its URDF is invalid.

    Args:
        source: the file the problem is in (spec YAML or URDF).
        field: the dotted field path, e.g. ``dofs[3]`` or ``contacts[0].link``.
        message: what is wrong and what was expected.
    """

    def __init__(self, source: str | Path | None, field: str | None, message: str):
        self.source = str(source) if source is not None else None
        self.field = field
        self.message = message
        where = ": ".join(p for p in (self.source, f"field '{field}'" if field else None) if p)
        super().__init__(f"{where}: {message}" if where else message)


class RegistryError(KinflowError, LookupError):
    """A gripper name is unknown or provided twice."""


class PluginWarning(UserWarning):
    """A plugin failed to load or returned invalid data and was skipped."""

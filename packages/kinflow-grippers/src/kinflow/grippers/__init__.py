"""The built-in kinflow grippers. Each lives in its own folder: ``NAME/NAME.urdf`` + ``NAME/NAME.yaml``."""

from ._provider import BUILTIN

__all__ = ["BUILTIN"]

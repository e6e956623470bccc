"""The LEAP hand (right, 16 DoF) as a kinflow gripper plugin: ``leap.urdf`` + ``leap.yaml``."""

from importlib.resources import files

from kinflow.core import GripperSpec, hookimpl

__all__ = ["kinflow_grippers"]


@hookimpl
def kinflow_grippers() -> list[GripperSpec]:
    return [GripperSpec.from_file(files(__name__) / "leap.yaml")]

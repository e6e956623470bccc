"""kinflow core: gripper schema, plugin registry, JAX kinematics, SE(3) math and run logs.

Importing this package loads no network code; ``kinflow.core.model`` does.
"""

from ._errors import GripperSpecError, KinflowError, PluginWarning, RegistryError
from ._gripper_spec import (
    ActuatorSpec,
    ContactCandidate,
    Coupling,
    DofSpec,
    GraspMotion,
    GripperSpec,
    Pose,
    ReferenceModel,
    ReferencePoint,
    SimParams,
)
from ._hookspecs import hookimpl
from ._kinematics import GripperKinematics, build_kinematics
from ._registry import GripperRegistry, Provider, ProviderFailure, registry
from ._urdf import JointInfo, KinematicTree, Primitive, parse_urdf

__version__ = "0.1.0"

__all__ = [
    "ActuatorSpec",
    "ContactCandidate",
    "Coupling",
    "DofSpec",
    "GraspMotion",
    "GripperKinematics",
    "GripperRegistry",
    "GripperSpec",
    "GripperSpecError",
    "JointInfo",
    "KinematicTree",
    "KinflowError",
    "PluginWarning",
    "Pose",
    "Primitive",
    "Provider",
    "ProviderFailure",
    "ReferenceModel",
    "ReferencePoint",
    "RegistryError",
    "SimParams",
    "build_kinematics",
    "hookimpl",
    "kinematics",
    "parse_urdf",
    "registry",
]

_KIN_CACHE: dict[int, GripperKinematics] = {}


def kinematics(spec_or_name: "GripperSpec | str") -> GripperKinematics:
    """The (cached) forward kinematics of a gripper spec or registered gripper name."""
    spec = registry.get(spec_or_name) if isinstance(spec_or_name, str) else spec_or_name
    key = id(spec)
    if key not in _KIN_CACHE:
        _KIN_CACHE[key] = build_kinematics(spec)
    return _KIN_CACHE[key]

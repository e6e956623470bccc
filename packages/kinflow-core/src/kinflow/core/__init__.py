"""kinflow core: gripper schema, plugin registry, JAX kinematics, SE(3) math and run logs.

Importing this package loads no network code; ``kinflow.core.model`` does.
"""

from ._collision import CollisionModel, collision_model
from ._dataset import CloudArrays, Dataset, DatasetError, Layout, load_cloud, merge_datasets, split_of, write_manifest
from ._errors import GripperSpecError, KinflowError, PluginWarning, RegistryError
from ._gripper_spec import (
    ActuatorSpec,
    ContactParams,
    JointParams,
    ContactCandidate,
    CollisionGuidance,
    ContactGuidance,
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
from ._runlog import (
    RunLog,
    RunLogError,
    RunRecord,
    SceneEntity,
    ScenePrimitive,
    decode_point_cloud,
    default_runs_dir,
    read_run,
)
from ._scene import (
    GraspSet,
    MeshRef,
    ObjectSpec,
    PlacedObject,
    PrimitiveGeom,
    RemovedObject,
    SceneSpec,
    SchemaError,
    TableSpec,
    atomic_write_bytes,
)
from ._urdf import JointInfo, KinematicTree, Primitive, parse_urdf

__version__ = "0.1.0"

__all__ = [
    "CloudArrays",
    "Dataset",
    "DatasetError",
    "Layout",
    "load_cloud",
    "split_of",
    "merge_datasets",
    "write_manifest",
    "CollisionModel",
    "collision_model",
    "GraspSet",
    "MeshRef",
    "ObjectSpec",
    "PlacedObject",
    "PrimitiveGeom",
    "RemovedObject",
    "SceneSpec",
    "SchemaError",
    "TableSpec",
    "atomic_write_bytes",
    "ActuatorSpec",
    "ContactParams",
    "JointParams",
    "ContactCandidate",
    "CollisionGuidance",
    "ContactGuidance",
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
    "RunLog",
    "RunLogError",
    "RunRecord",
    "SceneEntity",
    "ScenePrimitive",
    "SimParams",
    "build_kinematics",
    "decode_point_cloud",
    "default_runs_dir",
    "hookimpl",
    "kinematics",
    "parse_urdf",
    "read_run",
    "registry",
]

def kinematics(spec_or_name: "GripperSpec | str") -> GripperKinematics:
    """The forward kinematics of a gripper spec or registered gripper name (built once per spec)."""
    spec = registry.get(spec_or_name) if isinstance(spec_or_name, str) else spec_or_name
    return spec.cached("kinematics", lambda: build_kinematics(spec))

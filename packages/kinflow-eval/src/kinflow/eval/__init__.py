"""kinflow eval: the grasp-execution simulator (MuJoCo / MJX), protocols, metrics and reports."""

from ._mjcf import GripperHandle, SimOptions, gripper_elements, gripper_model, model_xml
from ._scene_mjcf import SceneHandle, find_scene, object_elements, scene_model, scene_xml, table_element

__version__ = "0.1.0"

__all__ = [
    "GripperHandle",
    "SceneHandle",
    "SimOptions",
    "find_scene",
    "gripper_elements",
    "gripper_model",
    "model_xml",
    "object_elements",
    "scene_model",
    "scene_xml",
    "table_element",
]

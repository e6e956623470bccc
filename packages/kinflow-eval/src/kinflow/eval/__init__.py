"""kinflow eval: the grasp-execution simulator (MuJoCo / MJX), protocols, metrics and reports."""

from ._mjcf import GripperHandle, SimOptions, gripper_elements, gripper_model, model_xml

__version__ = "0.1.0"

__all__ = ["GripperHandle", "SimOptions", "gripper_elements", "gripper_model", "model_xml"]

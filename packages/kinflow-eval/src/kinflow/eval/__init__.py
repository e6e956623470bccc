"""kinflow eval: the grasp-execution simulator (MuJoCo / MJX / MuJoCo Warp), protocols, metrics and reports.

Names load on first use (PEP 562), so the CPU backend's pool workers import MuJoCo and NumPy only,
not JAX; ``from kinflow.eval import lift_test`` works as usual.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

_EXPORTS = {
    "EvalConfig": "_config",
    "GraspResults": "_results",
    "Outcome": "_results",
    "agreement": "_results",
    "Schedule": "_schedule",
    "impulse_schedule": "_schedule",
    "lift_schedule": "_schedule",
    "collision_check": "_protocols",
    "evaluate": "_protocols",
    "impulse_test": "_protocols",
    "lift_test": "_protocols",
    "gpu_backend": "_protocols",
    "reason_family": "_hints",
    "reason_hint": "_hints",
    "top_reasons": "_hints",
    "Rate": "_metrics",
    "collision_rate": "_metrics",
    "gripper_cell": "_metrics",
    "njd": "_metrics",
    "njd_of": "_metrics",
    "success_rate": "_metrics",
    "table_markdown": "_metrics",
    "render_grasps": "_render_grasp",
    "write_report": "_report",
    "GripperHandle": "_mjcf",
    "SimOptions": "_mjcf",
    "gripper_elements": "_mjcf",
    "gripper_model": "_mjcf",
    "model_xml": "_mjcf",
    "SceneHandle": "_scene_mjcf",
    "find_scene": "_scene_mjcf",
    "object_elements": "_scene_mjcf",
    "scene_model": "_scene_mjcf",
    "scene_xml": "_scene_mjcf",
    "table_element": "_scene_mjcf",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'kinflow.eval' has no attribute '{name}'")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from ._config import EvalConfig
    from ._hints import reason_family, reason_hint, top_reasons
    from ._metrics import Rate, collision_rate, gripper_cell, njd, njd_of, success_rate, table_markdown
    from ._mjcf import GripperHandle, SimOptions, gripper_elements, gripper_model, model_xml
    from ._protocols import collision_check, evaluate, impulse_test, lift_test
    from ._render_grasp import render_grasps
    from ._report import write_report
    from ._results import GraspResults, Outcome, agreement
    from ._scene_mjcf import SceneHandle, find_scene, object_elements, scene_model, scene_xml, table_element
    from ._schedule import Schedule, impulse_schedule, lift_schedule

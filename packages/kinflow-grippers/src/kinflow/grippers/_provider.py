"""The built-in grippers, registered through the same hook as any external plugin."""

from __future__ import annotations

from importlib.resources import files

from kinflow.core import GripperSpec, hookimpl

BUILTIN = ("franka", "viperx", "dexee", "allegro", "shadow", "dummy")


@hookimpl
def kinflow_grippers() -> list[GripperSpec]:
    root = files("kinflow.grippers")
    out = []
    for name in BUILTIN:
        path = root / name / f"{name}.yaml"
        if path.is_file():
            out.append(GripperSpec.from_file(path))
    return out

"""Trained kinflow models, shipped as weights-only float16 checkpoints (package data).

Each file carries its training config, gripper list, provenance and the benchmark table it was
measured with (``kinflow models list``); ``kinflow sample`` without ``--checkpoint`` picks the first
model that knows the gripper.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__version__ = "0.3.0"

MODELS = ("jaws-small", "jaws-small-multi")  # best first: a gripper samples with the first that knows it


def path(name: str = MODELS[0]) -> Path:
    """The checkpoint file of model ``name``."""
    if name not in MODELS:
        raise KeyError(f"kinflow-models has no model '{name}' (models: {list(MODELS)})")
    return Path(str(files(__name__) / f"{name}.npz"))


def kinflow_models() -> list[Path]:
    """The ``kinflow.models`` entry point: every shipped checkpoint, best first."""
    return [path(n) for n in MODELS]

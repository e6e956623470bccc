"""Trained models installed as packages: the ``kinflow.models`` entry point group.

A model package (e.g. ``kinflow-models``) names a module whose ``kinflow_models()`` returns the
paths of its weights-only checkpoints (:func:`export_weights`). ``kinflow sample`` without
``--checkpoint`` uses the first installed model that knows the gripper; ``--checkpoint`` and
``kinflow train --init`` also take an installed model's name (:func:`checkpoint_path`).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
import warnings
from pathlib import Path

from .._errors import KinflowError

MODEL_GROUP = "kinflow.models"


class ModelError(KinflowError, ValueError):
    """No installed model fits, or a model package is broken."""


@dataclasses.dataclass(frozen=True)
class InstalledModel:
    name: str  # the file's stem
    path: Path
    grippers: tuple[str, ...]
    distribution: str
    version: str
    meta: dict = dataclasses.field(repr=False, default_factory=dict)


def installed_models(entry_points=None) -> list[InstalledModel]:
    """Every model the installed packages provide, in entry-point name order; a broken provider is
    skipped with a warning that names it."""
    from ._checkpoint import read_meta

    eps = sorted(md.entry_points(group=MODEL_GROUP) if entry_points is None else entry_points, key=lambda e: e.name)
    out = []
    for ep in eps:
        dist = ep.dist.name if getattr(ep, "dist", None) else ep.value
        version = ep.dist.version if getattr(ep, "dist", None) else ""
        try:
            paths = [Path(p) for p in ep.load().kinflow_models()]
            for p in paths:
                meta = read_meta(p)
                out.append(InstalledModel(p.stem, p, tuple(meta["grippers"]), dist, version, meta))
        except Exception as exc:  # one broken package must not hide the others
            warnings.warn(f"skipped model provider '{ep.name}' ({ep.value}): {type(exc).__name__}: {exc}", stacklevel=2)
    return out


def default_model(gripper: str, models: list[InstalledModel] | None = None) -> InstalledModel:
    """The first installed model trained for ``gripper``."""
    models = installed_models() if models is None else models
    for m in models:
        if gripper in m.grippers:
            return m
    known = {m.name: list(m.grippers) for m in models}
    raise ModelError(f"no --checkpoint given and no installed model knows gripper '{gripper}' "
                     f"(installed: {known or 'none; pip install kinflow-models'})")


def checkpoint_path(value: str | Path, models: list[InstalledModel] | None = None) -> Path:
    """``value`` as a checkpoint file: a path as given, or the name of an installed model
    (``jaws-small``; ``kinflow models list``) as that model's file. A bare name that is neither
    is one error naming both readings."""
    p = Path(value)
    if p.exists() or p.suffix or len(p.parts) != 1:
        return p
    models = installed_models() if models is None else models
    for m in models:
        if m.name == p.name:
            return m.path
    raise ModelError(f"{value}: no such checkpoint file, and no installed model of that name "
                     f"(installed: {[m.name for m in models] or 'none; pip install kinflow-models'})")

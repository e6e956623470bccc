"""The training job's configuration: one frozen model, loaded from TOML or YAML, defaults = the reference."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .._errors import KinflowError
from ..flow import FlowConfig
from ..model import FlowNetConfig


class ConfigError(KinflowError, ValueError):
    """A training config file is unreadable or invalid."""


class OptimConfig(BaseModel):
    """AdamW with a warm-up cosine schedule (reference: 1e-4 → 3e-4 over 100 steps → 8e-5 at 10k)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    init_lr: float = Field(1e-4, ge=0)
    peak_lr: float = Field(3e-4, gt=0)
    warmup_steps: int = Field(100, ge=0)
    decay_steps: int = Field(10_000, gt=0)
    end_lr: float = Field(8e-5, ge=0)
    weight_decay: float = Field(1e-4, ge=0)
    clip_norm: float | None = Field(1.0, gt=0)


class TrainConfig(BaseModel):
    """Everything a training run needs; written into its MCAP log and its checkpoints."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    dataset: str = Field(..., description="dataset folder (kinflow datagen output)")
    out: str = Field("runs/train", description="checkpoints and logs go here")
    grippers: list[str] | None = Field(None, description="None: every gripper of the dataset")
    model: FlowNetConfig = FlowNetConfig()
    flow: FlowConfig = FlowConfig()
    optim: OptimConfig = OptimConfig()
    units_per_gripper: int = Field(1, ge=1, description="(scene, gripper) units of each gripper per batch")
    grasps_per_scene: int = Field(128, ge=1)
    min_scene_grasps: int = Field(1, ge=1, description="train only on (scene, gripper) units with at least this many "
                                  "held grasps (the reference keeps scenes with ≥ 500 stable grasps); a unit of "
                                  "fewer is drawn as often as a rich one, its few grasps repeated")
    uncond_units: int = Field(1, ge=0, description="units per batch relabelled to the dummy gripper (guidance)")
    dummy: str = Field("dummy", description="the 0-DoF gripper of classifier-free guidance")
    rotate_z: bool = Field(True, description="augment: random rotation of scene and grasps about z")
    shuffle_points: bool = Field(True, description="augment: random point order")
    steps: int = Field(10_000, ge=1)
    seed: int = 0
    checkpoint_every: int = Field(500, ge=1)
    keep_checkpoints: int = Field(3, ge=1)
    log_every: int = Field(10, ge=1)
    sample_every: int = Field(0, ge=0, description="log sampled grasps as 3D scene entities every N steps (0: never)")
    nan_patience: int = Field(5, ge=1, description="stop after this many non-finite steps in a row")
    data_parallel: Literal["auto", "off"] = "auto"

    @field_validator("model", mode="before")
    @classmethod
    def _preset(cls, v):
        """``model = "small"`` (or ``"tiny"``, ``"reference"``), or a table with ``preset`` plus overrides."""
        presets = {"tiny": FlowNetConfig.tiny, "small": FlowNetConfig.small, "reference": FlowNetConfig}
        if isinstance(v, str):
            v = {"preset": v}
        if isinstance(v, dict) and "preset" in v:
            rest = {k: x for k, x in v.items() if k != "preset"}
            if v["preset"] not in presets:
                raise ValueError(f"unknown model preset {v['preset']!r} (presets: {', '.join(presets)})")
            return presets[v["preset"]](**rest)
        return v

    @classmethod
    def from_file(cls, path: str | Path, **overrides) -> "TrainConfig":
        path = Path(path)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise ConfigError(f"{path}: config file not found") from None
        try:
            data = tomllib.loads(text) if path.suffix == ".toml" else yaml.safe_load(text)
        except (tomllib.TOMLDecodeError, yaml.YAMLError) as exc:
            raise ConfigError(f"{path}: not valid {'TOML' if path.suffix == '.toml' else 'YAML'} ({str(exc).splitlines()[0]})") from None
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: expected a mapping at the top level")
        data = {**data, **{k: v for k, v in overrides.items() if v is not None}}
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            e = exc.errors()[0]
            field = ".".join(str(p) for p in e["loc"])
            raise ConfigError(f"{path}: field '{field}': {e['msg'].removeprefix('Value error, ')}") from None

"""Training and sampling of kinflow's grasp flow (imports the network: equinox, e3nn-jax, optax)."""

from ._batch import prepare
from ._checkpoint import CheckpointError, load_checkpoint, read_meta, save_checkpoint
from ._config import ConfigError, OptimConfig, TrainConfig
from ._loss import batch_loss, group_loss
from ._sample import (
    CONTACT_LR,
    CONTACT_MIN,
    CONTACT_RADIUS,
    assign_objects,
    closing_occupancy,
    collision_settings,
    contact_settings,
    make_sampler,
    to_grasp_set,
)
from ._trainer import TrainingStopped, build_model, latest_checkpoint, load_model, optimizer, train, write_checkpoint

__all__ = [
    "CONTACT_LR",
    "CONTACT_MIN",
    "CONTACT_RADIUS",
    "assign_objects",
    "closing_occupancy",
    "collision_settings",
    "contact_settings",
    "CheckpointError",
    "ConfigError",
    "OptimConfig",
    "TrainConfig",
    "TrainingStopped",
    "batch_loss",
    "build_model",
    "group_loss",
    "latest_checkpoint",
    "load_checkpoint",
    "load_model",
    "make_sampler",
    "optimizer",
    "prepare",
    "read_meta",
    "save_checkpoint",
    "to_grasp_set",
    "train",
    "write_checkpoint",
]

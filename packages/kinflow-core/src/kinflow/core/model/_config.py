"""The network's sizes: one frozen config, defaults = the reference implementation's."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class FlowNetConfig(BaseModel):
    """Every size of :class:`FlowNet`. Defaults follow the paper's reference implementation.

    Lengths: the network works in ``position_scale`` × metres (decimetres by default); distances
    in the encodings and ``eps_dist`` are in those units.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    # irreps
    l_max: int = Field(2, ge=1, le=4)
    m_max: int = Field(2, ge=0, description="largest |m| kept by the SO(2) edge convolutions")
    channels: int = Field(64, ge=1, description="channels of the gripper query tokens")

    # scene encoder
    n_points: int = Field(15_000, ge=1)
    stage_points: tuple[int, ...] = (2000, 200, 40)
    stage_channels: tuple[int, ...] = (32, 64, 64)
    stage_layers: tuple[int, ...] = (2, 3, 3)
    knn: int = Field(5, ge=1, description="neighbours within each pyramid stage")

    # gripper–scene relation
    query_knn: int = Field(10, ge=1, description="stage-0 neighbours of each gripper query")
    readout_blocks: int = Field(2, ge=1)
    field_channels: int = Field(32, ge=1, description="latent channels of the projected scene features")

    # kinematic graph
    kin_layers: int = Field(2, ge=0, description="message-passing layers of the kinematics encoder")
    head_layers: int = Field(2, ge=0, description="message-passing layers of the flow head")

    # shared block sizes
    heads: int = Field(4, ge=1, description="attention heads of every aggregation")
    hidden: int = Field(64, ge=1, description="width of the scalar MLPs")
    mlp_depth: int = Field(2, ge=2, description="layers of every scalar MLP (≥ 2: conditioning enters after the first)")
    ffn_multiplier: int = Field(1, ge=1, description="hidden channels of the gated feed-forwards, × their channels")
    relation_dim: int = Field(8, ge=1, description="width of the learned token-graph relation embeddings")
    tp_channels: int = Field(8, ge=1, description="channels of each input entering the fully connected tensor products")
    tp_mode: Literal["full", "channelwise"] = Field(
        "full", description="FCTP coupling: every channel pair with its own weights, or channel u with u only")
    dot_channels: int = Field(8, ge=1, description="channels whose per-ℓ dot products condition an edge")
    dir_channels: int = Field(16, ge=1, description="dir_mod channels of each token-graph message")

    # encodings
    time_dim: int = Field(32, ge=2)
    time_freq: float = Field(400.0, gt=0)
    dist_dim: int = Field(16, ge=2)
    dist_freq: float = Field(50.0, gt=0)
    dist_encoding: Literal["sinusoidal", "bessel"] = "sinusoidal"
    bessel_cutoff: float = Field(2.0, gt=0, description="cut-off of the Bessel basis (scaled units)")
    position_scale: float = Field(10.0, gt=0, description="metres → network units")
    eps_dist: float = Field(1e-3, gt=0, description="edges shorter than this (network units) carry no direction")

    @model_validator(mode="after")
    def _check(self) -> "FlowNetConfig":
        n = len(self.stage_points)
        if n == 0 or len(self.stage_channels) != n or len(self.stage_layers) != n:
            raise ValueError(
                "FlowNetConfig: stage_points, stage_channels and stage_layers need one entry per stage "
                f"(got {len(self.stage_points)}, {len(self.stage_channels)}, {len(self.stage_layers)})"
            )
        sizes = (self.n_points, *self.stage_points)
        if any(b > a for a, b in zip(sizes, sizes[1:])):
            raise ValueError(f"FlowNetConfig: n_points ≥ stage_points must decrease, got {sizes}")
        if self.knn >= min(self.stage_points):
            raise ValueError(f"FlowNetConfig: knn={self.knn} needs every stage to have more points, got {self.stage_points}")
        if self.query_knn > self.stage_points[0]:
            raise ValueError(f"FlowNetConfig: query_knn={self.query_knn} exceeds stage 0's {self.stage_points[0]} points")
        if self.m_max > self.l_max:
            raise ValueError(f"FlowNetConfig: m_max={self.m_max} exceeds l_max={self.l_max}")
        for name in ("channels", "field_channels", "dir_channels"):
            if getattr(self, name) % self.heads:
                raise ValueError(f"FlowNetConfig: {name}={getattr(self, name)} must be a multiple of heads={self.heads}")
        if any(c % self.heads for c in self.stage_channels):
            raise ValueError(f"FlowNetConfig: stage_channels {self.stage_channels} must be multiples of heads={self.heads}")
        if self.time_dim % 2 or (self.dist_encoding == "sinusoidal" and self.dist_dim % 2):
            raise ValueError("FlowNetConfig: sinusoidal encodings need an even time_dim / dist_dim")
        return self

    @classmethod
    def tiny(cls, **overrides) -> "FlowNetConfig":
        """A test-size config (compiles in seconds on a laptop CPU)."""
        base = dict(
            channels=8,
            n_points=96,
            stage_points=(32, 12, 6),
            stage_channels=(4, 8, 8),
            stage_layers=(1, 1, 1),
            knn=3,
            query_knn=4,
            readout_blocks=2,
            field_channels=4,
            kin_layers=1,
            head_layers=1,
            heads=2,
            hidden=16,
            tp_channels=4,
            dot_channels=2,
            dir_channels=4,
            time_dim=8,
            dist_dim=8,
        )
        base.update(overrides)
        return cls(**base)

    @classmethod
    def small(cls, **overrides) -> "FlowNetConfig":
        """A network that sees objects and trains on a laptop CPU: 2,048 points, a pyramid of
        512 / 128 / 32 (stage-0 points ≈ 1 cm apart on a tabletop scene), 16 channels."""
        base = dict(
            channels=16,
            n_points=2048,
            stage_points=(512, 128, 32),
            stage_channels=(16, 32, 32),
            stage_layers=(1, 2, 2),
            knn=5,
            query_knn=8,
            readout_blocks=2,
            field_channels=16,
            kin_layers=1,
            head_layers=2,
            heads=4,
            hidden=32,
            tp_channels=4,
            dot_channels=4,
            dir_channels=8,
            time_dim=16,
            dist_dim=16,
        )
        base.update(overrides)
        return cls(**base)

    @property
    def irreps(self) -> str:
        """The irreps of every feature channel, e.g. ``0e+1e+2e``."""
        return "+".join(f"{l}e" for l in range(self.l_max + 1))

    @property
    def dim(self) -> int:
        """Components per channel: (l_max + 1)²."""
        return (self.l_max + 1) ** 2

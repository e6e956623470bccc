"""Flow matching on SE(3) × joint space: priors, interpolation, targets, loss.

A grasp state is ``(R, p, u)``: base rotation ``R`` (3, 3) and position ``p`` (3,) in the scene
frame, and the DoF vector normalised to [-1, 1] ``u`` (D,). The network predicts the *remaining
displacement* to the data sample: ``ω = R_t log(R_tᵀ R_1)`` (a rotation vector in the scene
frame), ``v = p_1 − p_t`` and ``u̇ = u_1 − u_t``; the velocity is that divided by ``1 − t``.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float
from pydantic import BaseModel, ConfigDict, Field

from ._lie import geodesic, random_rotation, so3_log


class FlowConfig(BaseModel):
    """Flow-matching settings; defaults follow the reference."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    position_scale: float = Field(0.1, gt=0, description="σ (m) of the Gaussian prior on positions")
    t_max: float = Field(0.99, gt=0, le=1)
    time_sampling: Literal["uniform", "late"] = "uniform"
    late_power: float = Field(0.5, gt=0, description="'late': t = t_max · U^late_power (< 1 favours late t)")
    loss_t_cap: float = 0.9
    w_rot: float = 1.0
    w_pos: float = 1.0
    w_joint: float = 1.0
    position_unit: float = Field(0.1, gt=0, description="positions are compared in this unit (m); 0.1 = decimetres")


@dataclasses.dataclass(frozen=True)
class GraspState:
    R: Float[Array, "*b 3 3"]
    p: Float[Array, "*b 3"]
    u: Float[Array, "*b dof"]


jax.tree_util.register_dataclass(GraspState, data_fields=["R", "p", "u"], meta_fields=[])


def sample_prior(key, n: int, n_dofs: int, centre: Float[Array, "3"], cfg: FlowConfig, dtype=jnp.float32) -> GraspState:
    """``n`` samples of the prior: uniform SO(3), N(centre, σ²I) positions, U(-1, 1) joints."""
    kr, kp, ku = jax.random.split(key, 3)
    R = random_rotation(kr, (n,), dtype)
    p = centre + cfg.position_scale * jax.random.normal(kp, (n, 3), dtype)
    u = jax.random.uniform(ku, (n, n_dofs), dtype, -1.0, 1.0)
    return GraspState(R, p, u)


def sample_time(key, shape, cfg: FlowConfig, dtype=jnp.float32) -> Float[Array, "*shape"]:
    u = jax.random.uniform(key, shape, dtype)
    if cfg.time_sampling == "late":
        u = u**cfg.late_power
    return cfg.t_max * u


def interpolate(x0: GraspState, x1: GraspState, t: Float[Array, "*b"]) -> GraspState:
    """Geodesic on SO(3), linear on positions and joints."""
    R = geodesic(x0.R, x1.R, t)
    p = x0.p + t[..., None] * (x1.p - x0.p)
    u = x0.u + t[..., None] * (x1.u - x0.u)
    return GraspState(R, p, u)


def displacement(xt: GraspState, x1: GraspState) -> tuple[Float[Array, "*b 3"], Float[Array, "*b 3"], Float[Array, "*b dof"]]:
    """Remaining displacement from ``xt`` to ``x1``: (ω in the scene frame, Δp, Δu)."""
    w_body = so3_log(jnp.swapaxes(xt.R, -1, -2) @ x1.R)
    omega = jnp.einsum("...ij,...j->...i", xt.R, w_body)
    return omega, x1.p - xt.p, x1.u - xt.u


def loss_terms(pred, target, t, cfg: FlowConfig, joint_mask=None) -> dict[str, Float[Array, ""]]:
    """Weighted MSE per term, each divided by ``1 − min(t, cap)`` (per sample), averaged over samples."""
    w = 1.0 / (1.0 - jnp.minimum(t, cfg.loss_t_cap))
    pw, pv, pu = pred
    tw, tv, tu = target
    rot = jnp.mean(jnp.sum((pw - tw) ** 2, -1) * w)
    pos = jnp.mean(jnp.sum(((pv - tv) / cfg.position_unit) ** 2, -1) * w)
    if tu.shape[-1] == 0:
        joint = jnp.zeros((), tu.dtype)
    else:
        sq = (pu - tu) ** 2
        if joint_mask is not None:
            sq = sq * joint_mask
        joint = jnp.mean(jnp.sum(sq, -1) * w)
    total = cfg.w_rot * rot + cfg.w_pos * pos + cfg.w_joint * joint
    return {"loss": total, "rot": rot, "pos": pos, "joint": joint}

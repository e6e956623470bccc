"""Flow matching on SE(3) × joint space: priors, interpolation, targets, loss and integrators."""

from ._lie import geodesic, hat, random_rotation, so3_exp, so3_log
from ._matching import FlowConfig, GraspState, displacement, interpolate, loss_terms, sample_prior, sample_time
from ._sampling import collision_correction, contact_correction, guided, integrate, step, time_grid, velocity

__all__ = [
    "FlowConfig",
    "GraspState",
    "collision_correction",
    "contact_correction",
    "displacement",
    "geodesic",
    "guided",
    "hat",
    "integrate",
    "interpolate",
    "loss_terms",
    "random_rotation",
    "sample_prior",
    "sample_time",
    "so3_exp",
    "so3_log",
    "step",
    "time_grid",
    "velocity",
]

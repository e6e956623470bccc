"""The judge's parameters: one frozen config, defaults = the reference grasp protocol."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

DIRECTIONS = ("+x", "-x", "+y", "-y", "+z", "-z")


class EvalConfig(BaseModel):
    """Parameters of the three protocols (collision check, zero-gravity impulse test, lift test).

    Defaults follow the reference implementation's protocol; fields marked *kinflow* are
    choices the reference leaves open. Override with ``EvalConfig(**overrides)`` or
    ``cfg.model_copy(update=...)``; the resolved config is written into every result and run log.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    # -- collision check: the pose itself and +-shift along each local axis of the base (7 checks)
    collision_shift: float = Field(0.002, ge=0, description="m, shift along the base's local x, y, z")
    collision_tolerance: float = Field(1e-4, ge=0, description="m; penetration deeper than this is a collision (kinflow)")
    collision_dofs: Literal["grasp", "open"] = Field(
        "grasp", description="DoF vector checked: the grasp's own (where simulation starts) or the spec's q_open (kinflow)")
    reject_initial_collision: bool = Field(
        True, description="impulse / lift: a grasp penetrating at its pose is rejected before simulating (kinflow)")

    # -- closing motion (both dynamic protocols)
    close_steps: int | None = Field(None, ge=0, description="None: the spec's motion.close_steps")
    close_profile: Literal["step", "linear"] | None = Field(
        None, description="None: the spec's motion.close_profile; step: targets jump to q_closed and are held; "
        "linear: they ramp from the grasp DoFs over the close")

    # -- zero-gravity impulse test (single object, no table)
    impulse_force: float = Field(100.0, ge=0, description="N, on the object's centre of mass")
    impulse_pulses: int = Field(5, ge=0)
    impulse_pulse_steps: int = Field(1, ge=1, description="steps the force is on, per pulse")
    impulse_free_steps: int = Field(10, ge=0, description="free steps after each pulse")
    impulse_settle_steps: int = Field(500, ge=0, description="free steps after the pulses, then contact is checked")
    impulse_directions: tuple[Literal["+x", "-x", "+y", "-y", "+z", "-z"], ...] = DIRECTIONS
    impulse_reset: bool = Field(True, description="restore the closed state before each direction (kinflow)")

    # -- lift test (clutter, gravity)
    lift_height: float = Field(0.3, ge=0, description="m, the mocap base rises along world z")
    lift_steps: int = Field(3000, ge=1)
    lift_check_every: int = Field(100, ge=1, description="steps between contact checks")
    lift_min_rise: float = Field(0.5, ge=0, le=1, description="the object must rise this fraction of lift_height (kinflow)")
    gravity: float = Field(9.81, ge=0, description="m/s^2, lift test only")

    # -- simulator
    timestep: float = Field(0.001, gt=0)
    impratio: float = Field(3.0, gt=0)
    noslip_iterations: int = Field(3, ge=0, description="lift world; CPU and MuJoCo Warp: MJX has no noslip solver and uses 0")
    impulse_noslip_iterations: int = Field(2, ge=0, description="zero-gravity world (the reference's 2)")
    tolerance: float = Field(1e-10, gt=0, description="lift world: solver and noslip tolerance")
    impulse_tolerance: float = Field(1e-8, gt=0, description="zero-gravity world: solver and noslip tolerance")
    object_condim: Literal[1, 3, 4, 6] = Field(4, description="object geoms: 4 adds torsional friction")
    object_solref: tuple[float, float] = Field((0.001, 1.0), description="object geoms: stiff contacts")
    object_solimp: tuple[float, float, float] = (0.998, 0.998, 0.001)
    object_damping: float = Field(1e-4, ge=0, description="damping of each object's free joint")
    iterations: int = Field(100, ge=1, description="constraint-solver iterations (MuJoCo's default)")
    ls_iterations: int = Field(50, ge=1, description="line-search iterations (MuJoCo's default)")
    mjx_iterations: int | None = Field(
        10, ge=1, description="MJX only; None: `iterations`. Under vmap a batch iterates until its slowest world "
                              "converges: a lower cap is faster on a GPU. On CPU MuJoCo a cap of 10 left every "
                              "verdict of a mesh-object impulse test unchanged (kinflow)")
    mjx_ls_iterations: int | None = Field(
        25, ge=1, description="MJX only; None: `ls_iterations`. A line-search cap of 5 changed 36-61 % of the "
                              "verdicts on mesh objects (CPU MuJoCo, same caps); 25 changed none (kinflow)")
    mjx_early_exit: bool = Field(
        False, description="MJX only: run the protocols' early exit as a queue of batch slots (a decided grasp's "
                           "slot takes the next grasp). Off: every grasp runs the whole schedule in fixed batches, "
                           "which measured 3.3x faster on an H100 for 518 data-generation candidates (kinflow)")
    warp_iterations: int | None = Field(
        None, ge=1, description="MuJoCo Warp only; None: `iterations` (the CPU judge's model as it is). A batch "
                                "iterates until its slowest world converges, so a cap is faster (kinflow)")
    warp_ls_iterations: int | None = Field(None, ge=1, description="MuJoCo Warp only; None: `ls_iterations` (kinflow)")
    max_speed: float = Field(100.0, gt=0, description="m/s or rad/s; faster is 'sim_unstable' (kinflow)")

    @property
    def directions(self) -> tuple[str, ...]:
        return tuple(self.impulse_directions)

    def resolved_close_steps(self, spec) -> int:
        return spec.motion.close_steps if self.close_steps is None else self.close_steps

    def resolved_close_profile(self, spec) -> str:
        return spec.motion.close_profile if self.close_profile is None else self.close_profile

    @classmethod
    def quick(cls, **overrides) -> EvalConfig:
        """Tiny step counts for tests and smoke runs (not the reference protocol)."""
        base = dict(close_steps=200, impulse_pulses=2, impulse_free_steps=5, impulse_settle_steps=50,
                    lift_height=0.05, lift_steps=300, lift_check_every=100)
        return cls(**{**base, **overrides})

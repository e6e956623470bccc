"""Integrating the learned flow on SE(3) × [-1, 1]^D: Euler and Heun, guidance, collision and contact guidance."""

from __future__ import annotations

from typing import Callable, Literal

import jax
import jax.numpy as jnp
import numpy as np

from ._lie import so3_exp
from ._matching import GraspState

# A displacement field: (state, t) → (ω (…, 3) scene frame, Δp (…, 3), Δu (…, D)), as the network predicts.
Field = Callable[[GraspState, jnp.ndarray], tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]]


def time_grid(steps: int = 20, t_max: float = 0.99) -> np.ndarray:
    """``linspace(0, 1, steps + 1)`` with the last value replaced by ``t_max`` (reference schedule)."""
    ts = np.linspace(0.0, 1.0, steps + 1)
    ts[-1] = t_max
    return ts


def velocity(field: Field, x: GraspState, t, min_remaining: float = 1e-3):
    w, v, u = field(x, t)
    s = 1.0 / jnp.maximum(1.0 - t, min_remaining)
    return w * s, v * s, u * s


def step(x: GraspState, vel, dt) -> GraspState:
    """Move along (ω, v, u̇) for ``dt``: rotations by the left exponential (ω is in the scene frame)."""
    w, v, u = vel
    R = so3_exp(w * dt) @ x.R
    return GraspState(R, x.p + v * dt, jnp.clip(x.u + u * dt, -1.0, 1.0))


def guided(cond: Field, uncond: Field | None, beta: float = 2.0, t_until: float = 0.8) -> Field:
    """Classifier-free guidance on rotation and position: ``β u_c + (1 − β) u_0`` while ``t ≤ t_until``."""
    if uncond is None or beta == 1.0:
        return cond

    def f(x, t):
        wc, vc, uc = cond(x, t)
        w0, v0, _ = uncond(x, t)
        on = jnp.asarray(t <= t_until, wc.dtype)
        g = on * beta + (1 - on)
        return g * wc + (1 - g) * w0, g * vc + (1 - g) * v0, uc

    return f


def integrate(field: Field, x0: GraspState, *, steps: int = 20, method: Literal["euler", "heun"] = "euler",
              t_max: float = 0.99, correction: Callable[[GraspState, jnp.ndarray], GraspState] | None = None,
              return_path: bool = False):
    """Integrate from the prior sample ``x0`` (t = 0) to t_max; optional ``correction(x, t)`` after each step.

    Returns:
        the final state (and, with ``return_path``, a (steps + 1, …) stacked path).
    """
    ts = jnp.asarray(time_grid(steps, t_max), x0.p.dtype)

    def body(x, k):
        t0, t1 = ts[k], ts[k + 1]
        dt = t1 - t0
        v0 = velocity(field, x, t0)
        if method == "heun":
            xe = step(x, v0, dt)
            v1 = velocity(field, xe, t1)
            v0 = jax.tree.map(lambda a, b: 0.5 * (a + b), v0, v1)
        x = step(x, v0, dt)
        if correction is not None:
            x = correction(x, t1)
        return x, x

    xf, path = jax.lax.scan(body, x0, jnp.arange(steps))
    if return_path:
        full = jax.tree.map(lambda a, b: jnp.concatenate([a[None], b], 0), x0, path)
        return xf, full
    return xf


def collision_correction(cost: Callable[[GraspState], jnp.ndarray], *, start: float = 0.7, lr: float = 0.0005,
                         lr_rot: float = 0.005, lr_joint: float = 0.02, iters: int = 3,
                         depth_below: Callable[[GraspState], jnp.ndarray] | None = None,
                         ) -> Callable[[GraspState, jnp.ndarray], GraspState]:
    """Normalised gradient steps on a differentiable penetration ``cost(state)`` once t ≥ ``start``.

    Each iteration moves a penetrating grasp by ``lr`` (m) against the position gradient, ``lr_rot``
    (rad) against the rotation gradient (a scene-frame rotation vector) and ``lr_joint`` against the
    normalised-joint gradient; grasps with zero cost are left alone. The defaults nudge (at most
    ≈ 1 cm and 0.1 rad over the last 30 % of a 20-step flow: 7 steps × 3): larger steps (2 mm, 0.02 rad) rescued
    more samples from collision but carried many off the object, where they pass the collision
    check and close on nothing. ``depth_below(state)`` (m), if
    given, is how far the grasp sinks below a support plane (the table top): after the gradient steps
    the grasp is lifted by exactly that along scene z — a projection, since a plane's penetration has
    a closed form. Works on one grasp; vmap outside.
    """

    def unit(g):
        return g / jnp.sqrt(jnp.sum(g * g) + 1e-20)

    def corr(x: GraspState, t):
        # ``t`` is shared by the batch (vmap it with in_axes None): before ``start`` the gradient steps
        # are skipped, not computed and masked
        return jax.lax.cond(t >= start, lambda x: steps(x, t), lambda x: x, x)

    def steps(x: GraspState, t):
        def one(x, _):
            def c(dw, dp, du):
                return cost(GraspState(so3_exp(dw) @ x.R, x.p + dp, jnp.clip(x.u + du, -1, 1)))

            z3 = jnp.zeros_like(x.p)
            val, (gw, gp, gu) = jax.value_and_grad(c, argnums=(0, 1, 2))(z3, z3, jnp.zeros_like(x.u))
            on = jnp.asarray(val > 0, x.p.dtype)
            dw, dp, du = -on * lr_rot * unit(gw), -on * lr * unit(gp), -on * lr_joint * unit(gu)
            return GraspState(so3_exp(dw) @ x.R, x.p + dp, jnp.clip(x.u + du, -1, 1)), None

        x, _ = jax.lax.scan(one, x, None, length=iters)
        if depth_below is not None:
            lift = jax.nn.relu(depth_below(x))
            x = GraspState(x.R, x.p.at[2].add(lift), x.u)
        return x

    return corr


def contact_correction(pull: Callable[[GraspState], tuple[jnp.ndarray, jnp.ndarray]], *,
                       start: float = 0.7, lr: float = 0.005, iters: int = 3,
                       ) -> Callable[[GraspState, jnp.ndarray], GraspState]:
    """Normalised position steps down a distance for grasps that would close on nothing.

    ``pull(state)`` returns ``(distance, empty)``: a differentiable distance (m) from the grasp's
    closing region to the object's nearest points, and a boolean saying that the region holds too
    little of the object (one evaluation gives both). While ``empty`` and once t ≥ ``start``, each of ``iters`` iterations moves the
    grasp by ``lr`` (m) against the gradient of ``pull`` with respect to its position; rotation and
    joints are left to the flow, and grasps that close on something are left alone. With the
    defaults an empty grasp may travel up to 10.5 cm over the last 30 % of a 20-step flow (7 steps
    × 3 × 5 mm), though one that reaches the object stops there. Works on one grasp; vmap outside,
    as :func:`collision_correction`.
    """

    def corr(x: GraspState, t):
        return jax.lax.cond(t >= start, steps, lambda x: x, x)

    def steps(x: GraspState):
        def one(x, _):
            g, empty = jax.grad(lambda dp: pull(GraspState(x.R, x.p + dp, x.u)), has_aux=True)(jnp.zeros_like(x.p))
            on = jnp.asarray(empty, x.p.dtype)
            return GraspState(x.R, x.p - on * lr * g / jnp.sqrt(jnp.sum(g * g) + 1e-20), x.u), None

        return jax.lax.scan(one, x, None, length=iters)[0]

    return corr

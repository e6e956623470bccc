"""The equivariant flow network: scene encoder → kinematics encoder → tensor field → flow head."""

from __future__ import annotations

from typing import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._gripper_spec import GripperSpec
from . import _init as init
from ._config import FlowNetConfig
from ._flow_head import FlowHead
from ._gripper_graph import GripperGraph
from ._kinematics_encoder import KinematicsEncoder
from ._scene_encoder import SceneEncoder, SceneFeatures
from ._tensor_field import TensorField

Velocity = tuple[Float[Array, "*b 3"], Float[Array, "*b 3"], Float[Array, "*b dof"]]


class FlowNet(eqx.Module):
    """Velocity field (ω, v, q̇) of grasps (T_scene_base, q) given a scene point cloud.

    Frames and units:
        - ``points`` and ``T_scene_base`` are in the scene frame, metres; ``T_scene_base`` is the
          gripper base (the spec's ``base_link``) in the scene.
        - ``q_norm`` are the DoFs normalised to [−1, 1] by the spec's limits; ``t`` ∈ [0, 1].
        - ω and v are 3-vectors **expressed in the scene frame**: ω is the spatial angular velocity
          (Ṙ_scene_base = [ω]× R_scene_base) and v the velocity of the base origin
          (ṗ_scene_base = v, metres per unit of flow time: the network works in
          ``position_scale`` × metres and its translation output is divided by it, so an untrained
          network already predicts velocities of the size the loss compares). q̇ is per
          normalised DoF.
        - Rotating the scene and the pose together by R rotates ω and v by R and leaves q̇
          unchanged; translating both leaves all three unchanged.

    Batching: every method handles one scene and one grasp; ``jax.vmap`` outside (or use
    :meth:`velocities` for a dict gripper → grasps: every gripper at its own DoF, no padding).
    """

    cfg: FlowNetConfig = eqx.field(static=True)
    scene_encoder: SceneEncoder
    kinematics_encoder: KinematicsEncoder
    field: TensorField
    head: FlowHead

    def __init__(self, config: FlowNetConfig, grippers: list[GripperSpec], *, key):
        names = [g.name for g in grippers]
        if len(set(names)) != len(names):
            raise ValueError(f"FlowNet: gripper names must be unique, got {names}")
        self.cfg = config
        k1, k2, k3, k4 = init.split(key, 4)
        graphs = {g.name: GripperGraph.from_spec(g) for g in grippers}
        self.scene_encoder = SceneEncoder(config, key=k1)
        self.kinematics_encoder = KinematicsEncoder(config, graphs, key=k2)
        self.field = TensorField(config, key=k3)
        self.head = FlowHead(config, key=k4)

    @property
    def grippers(self) -> tuple[str, ...]:
        return self.kinematics_encoder.names

    def encode_scene(self, points: Float[Array, "n 3"]) -> SceneFeatures:
        """Scene point cloud (N, 3), metres → features read by every grasp of this scene."""
        return self.scene_encoder(jnp.asarray(points))

    def encode_kinematics(self, gripper: str, q_norm: Float[Array, " dof"]):
        """Query tokens (D+2, C, dim) and positions (D+2, 3) in the gripper frame (network units)."""
        return self.kinematics_encoder(gripper, q_norm)

    def velocity(
        self,
        scene: SceneFeatures,
        gripper: str,
        T_scene_base: Float[Array, "4 4"],
        q_norm: Float[Array, " dof"],
        t: Float[Array, ""],
    ) -> Velocity:
        """(ω (3,), v (3,), q̇ (D,)) of one grasp; ω, v in the scene frame (see the class docstring)."""
        T = jnp.asarray(T_scene_base)
        if T.shape != (4, 4):
            raise ValueError(f"FlowNet: T_scene_base must be (4, 4) for one grasp (vmap for more), got {T.shape}")
        q_norm = jnp.asarray(q_norm, T.dtype)
        tokens, pos = self.kinematics_encoder(gripper, q_norm)
        R = T[:3, :3]
        x = self.field(scene, tokens, pos, R, T[:3, 3] * self.cfg.position_scale, t)
        omega_b, v_b, qdot = self.head(self.kinematics_encoder.graph(gripper), x, pos, t)
        return R @ omega_b, R @ v_b / self.cfg.position_scale, qdot

    def encode_kinematics_batch(self, q_norm: Mapping[str, Array]) -> dict[str, tuple[Array, Array]]:
        """``{gripper: q_norm (B, D)}`` → ``{gripper: (tokens (B, D+2, C, dim), positions (B, D+2, 3))}``,
        every gripper in one pass (see :meth:`KinematicsEncoder.encode`)."""
        return self.kinematics_encoder.encode(q_norm)

    def velocities(
        self, scene: SceneFeatures, grasps: Mapping[str, tuple[Array, Array, Array]]
    ) -> dict[str, Velocity]:
        """Mixed-gripper batch on one scene: ``{gripper: (T_scene_base (B,4,4), q_norm (B,D), t (B,))}``
        → ``{gripper: (ω (B,3), v (B,3), q̇ (B,D))}``, each gripper at its own DoF (no padding)."""
        rows = {}
        for n, (T, q, t) in grasps.items():
            T = jnp.asarray(T)
            if T.ndim != 3 or T.shape[-2:] != (4, 4):
                raise ValueError(f"FlowNet: T_scene_base of '{n}' must be (B, 4, 4), got {T.shape}")
            t = jnp.broadcast_to(jnp.asarray(t, T.dtype), T.shape[:1])
            rows[n] = (jax.tree.map(lambda a: a[None], scene), T[None], jnp.asarray(q, T.dtype)[None], t[None])
        return {n: tuple(o[0] for o in v) for n, v in self.velocities_in_rows(rows).items()}

    def velocities_in_rows(self, groups: Mapping[str, tuple[SceneFeatures, Array, Array, Array]]) -> dict[str, Velocity]:
        """The general batch: ``{gripper: (scenes, T (n, G, 4, 4), q_norm (n, G, D), t (n, G))}`` with
        ``scenes`` batched over the n rows (every leaf with a leading n axis); each of a row's G
        grasps reads that row's scene. Returns ``{gripper: (ω (n, G, 3), v (n, G, 3), q̇ (n, G, D))}``.

        The kinematics encoder and the flow head treat every gripper's token graphs in one pass
        (shared arrays, no padding); the tensor field is vmapped over rows and grasps per gripper."""
        names = list(groups)
        if not names:
            return {}
        shape = {n: tuple(groups[n][1].shape[:2]) for n in names}
        flat = lambda a: a.reshape((a.shape[0] * a.shape[1],) + a.shape[2:])  # noqa: E731  (D may be 0)
        enc = self.kinematics_encoder.encode({n: flat(groups[n][2]) for n in names})
        s = self.cfg.position_scale
        xs = []
        for n in names:
            scenes, T, _, t = groups[n]
            x, pos = (a.reshape(shape[n] + a.shape[1:]) for a in enc[n])
            per_grasp = lambda sc: jax.vmap(lambda x_, p_, T_, t_: self.field(sc, x_, p_, T_[:3, :3], T_[:3, 3] * s, t_))  # noqa: E731
            xs.append(flat(jax.vmap(lambda sc, *a: per_grasp(sc)(*a))(scenes, x, pos, T, t)))
        graphs = [self.kinematics_encoder.graph(n) for n in names]
        heads = self.head.apply_blocks(graphs, xs, [enc[n][1] for n in names], [flat(groups[n][3]) for n in names])
        out = {}
        for n, (omega_b, v_b, qdot) in zip(names, heads):
            R = flat(groups[n][1])[:, :3, :3]
            omega, v = jnp.einsum("bij,bj->bi", R, omega_b), jnp.einsum("bij,bj->bi", R, v_b) / s
            out[n] = tuple(a.reshape(shape[n] + a.shape[1:]) for a in (omega, v, qdot))
        return out

    def __call__(self, points: Float[Array, "n 3"], grasps: Mapping[str, tuple[Array, Array, Array]]) -> dict[str, Velocity]:
        """Encode one scene and evaluate a mixed-gripper batch of grasps on it."""
        return self.velocities(self.encode_scene(points), grasps)

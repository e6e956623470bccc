"""The gripper schema: one declarative definition drives kinematics, simulation and the network."""

from __future__ import annotations

import fnmatch
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from ._errors import GripperSpecError
from ._urdf import KinematicTree, Primitive, parse_urdf

SCHEMA_VERSION = 1

Vec3 = tuple[float, float, float]
Pos = Annotated[float, Field(gt=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Pose(_Model):
    """A rigid transform: position (m) and quaternion ``quat_wxyz``."""

    pos: Vec3 = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    @field_validator("quat_wxyz")
    @classmethod
    def _unit(cls, q):
        n = float(np.linalg.norm(q))
        if not np.isfinite(n) or n < 1e-9:
            raise ValueError("quaternion must be non-zero")
        if abs(n - 1.0) < 1e-12:  # already unit: keep the exact values, so save → load is the identity
            return tuple(float(x) for x in q)
        return tuple(float(x) / n for x in q)

    def matrix(self) -> np.ndarray:
        from ._so3 import quat_wxyz_to_matrix_np

        T = np.eye(4)
        T[:3, :3] = quat_wxyz_to_matrix_np(np.asarray(self.quat_wxyz))
        T[:3, 3] = self.pos
        return T


class DofSpec(_Model):
    """One entry of the DoF vector the model predicts. Type, limits and parent come from the URDF;
    when given here they must agree with it."""

    name: str
    type: Literal["revolute", "prismatic"] | None = None
    lower: float | None = None
    upper: float | None = None
    parent: str | None = None


class Coupling(_Model):
    """A joint driven by a DoF: ``q_joint = multiplier * q_leader + offset`` (URDF ``<mimic>``)."""

    joint: str
    leader: str
    multiplier: float
    offset: float


class ContactCandidate(_Model):
    """A fingertip contact candidate: a point and outward normal in a link frame."""

    link: str
    point: Vec3
    normal: Vec3

    @field_validator("normal")
    @classmethod
    def _unit(cls, n):
        norm = float(np.linalg.norm(n))
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError("normal must be a non-zero vector")
        return tuple(float(x) / norm for x in n)


class ActuatorSpec(_Model):
    """A position actuator on a linear combination of joints (one joint, or a tendon)."""

    name: str
    joints: dict[str, float]
    kp: Pos
    kv: float = Field(0.0, ge=0)
    force_limit: Pos | None = Field(..., description="N or N m; null: unlimited")


class GraspMotion(_Model):
    """The pre-defined closing motion: open pre-grasp and closed targets per DoF, how long
    (simulation steps of 1 ms) to drive from one to the other, and how the targets move."""

    open: dict[str, float]
    closed: dict[str, float]
    close_steps: int = Field(ge=0)
    close_profile: Literal["step", "linear"] = Field(
        "step", description="step: the servo targets jump to ``closed`` and are held (the reference "
        "simulator's close); linear: they ramp from the grasp's DoFs to ``closed`` over ``close_steps``, so "
        "the fingers arrive together and slowly instead of the first one striking the object")


class ContactParams(_Model):
    """MuJoCo contact parameters of a class of gripper geoms; a field left out keeps the default."""

    friction: tuple[float, float, float] | None = None
    condim: Literal[1, 3, 4, 6] | None = None
    solref: tuple[float, float] | None = None
    solimp: tuple[float, float, float] | None = None


class JointParams(_Model):
    """Passive physics of one joint (or of every joint a pattern matches); left out: the default."""

    damping: float | None = Field(None, ge=0)
    armature: float | None = Field(None, ge=0)
    frictionloss: float | None = Field(None, ge=0)


class SimParams(_Model):
    """Simulation parameters: defaults for every joint, actuator and collision geom, with per-joint
    (``joints``) and per-link (``links``) overrides keyed by name or ``fnmatch`` pattern (the last
    matching entry wins field by field)."""

    kp: Pos = 10.0
    kv: float = Field(0.0, ge=0)
    force_limit: Pos | None = Field(10.0, description="N or N m; null: unlimited")
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    condim: Literal[1, 3, 4, 6] = 3
    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float] = (0.9, 0.95, 0.001)
    joint_damping: float = Field(0.1, ge=0)
    armature: float = Field(0.001, ge=0)
    frictionloss: float = Field(0.0, ge=0)
    density: Pos = 1000.0
    joints: dict[str, JointParams] = {}
    links: dict[str, ContactParams] = {}
    independent: list[str] = Field(
        [], description="mimic joints simulated free, each driven by its own actuator: the mimic is kinematics "
                        "(the DoF vector and FK), not a constraint (e.g. two fingers with a motor each)")

    def joint(self, name: str) -> tuple[float, float, float]:
        """(damping, armature, frictionloss) of joint ``name``."""
        out = {"damping": self.joint_damping, "armature": self.armature, "frictionloss": self.frictionloss}
        for pattern, p in self.joints.items():
            if fnmatch.fnmatchcase(name, pattern):
                out.update({k: v for k, v in p.model_dump().items() if v is not None})
        return out["damping"], out["armature"], out["frictionloss"]

    def contact(self, link: str) -> ContactParams:
        """The contact parameters of the collision geoms of ``link``, every field resolved."""
        out = {"friction": self.friction, "condim": self.condim, "solref": self.solref, "solimp": self.solimp}
        for pattern, p in self.links.items():
            if fnmatch.fnmatchcase(link, pattern):
                out.update({k: v for k, v in p.model_dump().items() if v is not None})
        return ContactParams(**out)


class ReferencePoint(_Model):
    """A point fixed in one of our links and in a body of the reference model."""

    link: str
    body: str
    point: Vec3 = (0.0, 0.0, 0.0)
    body_point: Vec3 = (0.0, 0.0, 0.0)


class ContactGuidance(_Model):
    """How the sampler's contact guidance judges this gripper's grasps (``kinflow.core.train.make_sampler``):
    a grasp closes on too little when its closing region holds fewer than ``min_points`` cloud points
    within ``radius`` (m) of the segments from its contact points to their centroid; such a grasp is
    moved ``step`` (m) per iteration towards the object. Left out: the sampler's defaults
    (``kinflow.core.train.CONTACT_MIN``, ``CONTACT_RADIUS``, ``CONTACT_LR``: 3 points, 10 mm, 5 mm), which
    suit a parallel jaw; a hand whose many contact points surround the object asks for more points
    nearer its fingers, or its samples stop short of the object."""

    min_points: int = Field(ge=1)
    radius: Pos
    step: Pos


# What a spec without ``contact_guidance`` is sampled with (``kinflow.core.train.CONTACT_MIN`` … are these).
DEFAULT_CONTACT_GUIDANCE = ContactGuidance(min_points=3, radius=0.01, step=0.005)


class CollisionGuidance(_Model):
    """How far the sampler's collision-aware guidance moves this gripper's penetrating grasps
    (``kinflow.core.train.make_sampler``, :func:`kinflow.core.flow.collision_correction`): in each of
    the flow's last steps, ``iters`` normalised gradient steps of ``step`` (m) on the position,
    ``rot_step`` (rad) on the orientation and ``joint_step`` on the normalised joints (−1…1) against
    the grasp's penetration of the point cloud. Left out: the sampler's defaults (0.5 mm, 0.005 rad,
    0.02, 3 iterations), gentle enough that a parallel jaw's samples stay on the object; a hand's
    samples, whose fingers sink a centimetre or two into the object, need larger steps to get out."""

    step: Pos
    rot_step: Pos
    joint_step: Pos
    iters: int = Field(ge=1)


# What a spec without ``collision_guidance`` is sampled with (``collision_correction``'s defaults).
DEFAULT_COLLISION_GUIDANCE = CollisionGuidance(step=0.0005, rot_step=0.005, joint_step=0.02, iters=3)


class ReferenceModel(_Model):
    """An independent model of the same hand (e.g. MuJoCo Menagerie) for cross-checks.

    ``model`` is a path relative to the reference collection's root; ``T_ref_base`` is the pose of
    our base link in the reference model's ``base_body`` frame (declared, never fitted).
    """

    collection: str = "menagerie"
    model: str
    base_body: str
    T_ref_base: Pose = Pose()
    joints: dict[str, str]
    points: list[ReferencePoint]
    tolerance: Pos = 0.002


class GripperSpec(_Model):
    """A gripper: URDF + the facts the URDF cannot hold. Load with :meth:`from_file`."""

    schema_version: Literal[1] = SCHEMA_VERSION
    name: str = Field(pattern=r"^[a-z][a-z0-9_\-]*$")
    version: str
    description: str = ""
    urdf: str
    base_link: str
    dofs: list[DofSpec]
    contacts: list[ContactCandidate] = []
    motion: GraspMotion
    sim: SimParams = SimParams()
    actuators: list[ActuatorSpec] | None = None
    contact_guidance: ContactGuidance | None = None
    collision_guidance: CollisionGuidance | None = None
    reference: ReferenceModel | None = None

    _source: str = PrivateAttr("<memory>")
    _tree: KinematicTree | None = PrivateAttr(None)
    _cache: dict = PrivateAttr(default_factory=dict)

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_file(cls, path: str | Path) -> "GripperSpec":
        """Load a spec from YAML, resolve its URDF beside it, and validate both."""
        path = Path(path)
        if not path.is_file():
            raise GripperSpecError(path, None, "gripper spec file not found")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise GripperSpecError(path, None, f"invalid YAML: {str(exc).splitlines()[0]}") from None
        if not isinstance(data, dict):
            raise GripperSpecError(path, None, "expected a mapping at the top level")
        return cls.from_dict(data, source=path)

    @classmethod
    def from_dict(cls, data: dict, source: str | Path = "<memory>") -> "GripperSpec":
        try:
            spec = cls.model_validate(data)
        except ValidationError as exc:
            err = exc.errors()[0]
            field = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in err["loc"]).replace(".[", "[")
            more = f" (+{len(exc.errors()) - 1} more)" if len(exc.errors()) > 1 else ""
            msg = err["msg"].removeprefix("Value error, ")
            raise GripperSpecError(source, field or None, f"{msg}{more}") from None
        spec._source = str(source)
        return spec._resolved()

    # ------------------------------------------------------------------ properties
    @property
    def source(self) -> str:
        return self._source

    @property
    def urdf_path(self) -> Path:
        p = Path(self.urdf)
        if not p.is_absolute() and self._source != "<memory>":
            p = Path(self._source).parent / p
        return p

    @property
    def tree(self) -> KinematicTree:
        if self._tree is None:
            self._tree = parse_urdf(self.urdf_path)
        return self._tree

    def cached(self, key: str, build):
        """A value derived from this spec (kinematics, collision model), built on first use."""
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dofs)

    @property
    def n_dofs(self) -> int:
        return len(self.dofs)

    @property
    def lower(self) -> np.ndarray:
        return np.array([d.lower for d in self.dofs], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array([d.upper for d in self.dofs], dtype=float)

    @property
    def links(self) -> tuple[str, ...]:
        return self.tree.subtree_links(self.base_link)

    @property
    def couplings(self) -> tuple[Coupling, ...]:
        links = set(self.links)
        return tuple(
            Coupling(joint=j.name, leader=j.mimic_leader, multiplier=j.mimic_multiplier, offset=j.mimic_offset)
            for j in self.tree.joints
            if j.mimic_leader is not None and j.child in links
        )

    @property
    def primitives(self) -> tuple[Primitive, ...]:
        links = set(self.links)
        return tuple(p for p in self.tree.primitives if p.link in links)

    @property
    def q_open(self) -> np.ndarray:
        return np.array([self.motion.open[n] for n in self.dof_names], dtype=float)

    @property
    def q_closed(self) -> np.ndarray:
        return np.array([self.motion.closed[n] for n in self.dof_names], dtype=float)

    def resolved_actuators(self) -> tuple[ActuatorSpec, ...]:
        """The actuators: as declared, or one position actuator per DoF with the sim defaults."""
        if self.actuators is not None:
            return tuple(self.actuators)
        return tuple(
            ActuatorSpec(name=d.name, joints={d.name: 1.0}, kp=self.sim.kp, kv=self.sim.kv, force_limit=self.sim.force_limit)
            for d in self.dofs
        )

    def normalize(self, q):
        """DoF values → [-1, 1] by the joint limits (works on NumPy and JAX arrays)."""
        lo, hi = self.lower, self.upper
        return 2.0 * (q - lo) / (hi - lo) - 1.0

    def denormalize(self, u):
        lo, hi = self.lower, self.upper
        return lo + (u + 1.0) * 0.5 * (hi - lo)

    # ------------------------------------------------------------------ validation
    def _err(self, field: str, message: str) -> GripperSpecError:
        return GripperSpecError(self._source, field, message)

    def _resolved(self) -> "GripperSpec":
        """Validate against the URDF and fill the DoF facts from it."""
        if not self.urdf_path.is_file():
            raise self._err("urdf", f"URDF file not found: {self.urdf_path}")
        tree = self.tree
        if self.base_link not in tree.links:
            raise self._err("base_link", f"unknown link '{self.base_link}' in {tree.source} (links: {', '.join(tree.links)})")
        links = set(self.links)
        in_tree = {j.name: j for j in tree.joints if j.child in links and j.parent in links}
        dofs = []
        seen = set()
        for i, d in enumerate(self.dofs):
            f = f"dofs[{i}]"
            if d.name in seen:
                raise self._err(f"{f}.name", f"joint '{d.name}' listed twice")
            seen.add(d.name)
            j = in_tree.get(d.name)
            if j is None:
                raise self._err(f"{f}.name", f"unknown joint '{d.name}' below base link '{self.base_link}' in {tree.source}")
            if j.type == "fixed":
                raise self._err(f"{f}.name", f"joint '{d.name}' is fixed in {tree.source}; a DoF must move")
            if j.mimic_leader is not None:
                raise self._err(f"{f}.name", f"joint '{d.name}' mimics '{j.mimic_leader}' in {tree.source}; list the leader instead")
            jtype = "prismatic" if j.type == "prismatic" else "revolute"
            if d.type is not None and d.type != jtype:
                raise self._err(f"{f}.type", f"'{d.type}' but the URDF joint is {j.type}")
            if d.parent is not None and d.parent != j.parent:
                raise self._err(f"{f}.parent", f"'{d.parent}' but the URDF parent link is '{j.parent}'")
            lo = j.lower if d.lower is None else d.lower
            hi = j.upper if d.upper is None else d.upper
            if not lo < hi:
                raise self._err(f"{f}.{'lower' if d.lower is not None else 'upper'}", f"inverted limits: lower {lo} >= upper {hi}")
            if j.type != "continuous" and (lo < j.lower - 1e-9 or hi > j.upper + 1e-9):
                bad = "lower" if lo < j.lower - 1e-9 else "upper"
                raise self._err(f"{f}.{bad}", f"limits [{lo}, {hi}] exceed the URDF's [{j.lower}, {j.upper}]")
            dofs.append(DofSpec(name=d.name, type=jtype, lower=lo, upper=hi, parent=j.parent))
        dof_set = {d.name for d in dofs}
        for name, j in in_tree.items():
            if j.type == "fixed" or name in dof_set:
                continue
            if j.mimic_leader is None:
                raise self._err("dofs", f"moving joint '{name}' of {tree.source} is neither a DoF nor a mimic of one")
            if j.mimic_leader not in dof_set:
                raise self._err("dofs", f"joint '{name}' mimics '{j.mimic_leader}', which is not a DoF")
        for i, c in enumerate(self.contacts):
            if c.link not in links:
                raise self._err(f"contacts[{i}].link", f"link '{c.link}' is not in the tree below '{self.base_link}' in {tree.source}")
        for key in ("open", "closed"):
            values = getattr(self.motion, key)
            missing = [n for n in dof_set if n not in values]
            extra = [n for n in values if n not in dof_set]
            if missing or extra:
                raise self._err(f"motion.{key}", f"needs exactly one value per DoF (missing {sorted(missing)}, unknown {sorted(extra)})")
            for d in dofs:
                v = values[d.name]
                if not d.lower - 1e-9 <= v <= d.upper + 1e-9:
                    raise self._err(f"motion.{key}.{d.name}", f"{v} is outside the limits [{d.lower}, {d.upper}]")
        moving = {n for n, j in in_tree.items() if j.type != "fixed"}
        for i, a in enumerate(self.actuators or []):
            for jn in a.joints:
                if jn not in moving:
                    raise self._err(f"actuators[{i}].joints", f"unknown moving joint '{jn}'")
        if self.actuators is not None:
            driven = {jn for a in self.actuators for jn in a.joints}
            undriven = sorted(dof_set - driven)
            if undriven:
                raise self._err("actuators", f"DoFs without an actuator: {undriven}")
        coupled = {c.joint for c in self.couplings}
        for pattern in self.sim.joints:
            if not any(fnmatch.fnmatchcase(n, pattern) for n in moving):
                raise self._err(f"sim.joints.{pattern}", "matches no moving joint")
        for pattern in self.sim.links:
            if not any(fnmatch.fnmatchcase(n, pattern) for n in links):
                raise self._err(f"sim.links.{pattern}", "matches no link")
        driven_joints = {jn for a in (self.actuators or []) for jn in a.joints}
        for i, jn in enumerate(self.sim.independent):
            if jn not in coupled:
                raise self._err(f"sim.independent[{i}]", f"'{jn}' is not a mimic joint (mimic joints: {sorted(coupled)})")
            if jn not in driven_joints:
                raise self._err(f"sim.independent[{i}]", f"'{jn}' is simulated free but no actuator drives it")
        if self.reference is not None:
            for i, p in enumerate(self.reference.points):
                if p.link not in links:
                    raise self._err(f"reference.points[{i}].link", f"unknown link '{p.link}'")
            for jn in self.reference.joints:
                if jn not in moving:
                    raise self._err("reference.joints", f"unknown moving joint '{jn}'")
        spec = self.model_copy(update={"dofs": dofs})
        spec._source = self._source
        spec._tree = tree
        spec._cache = {}
        return spec

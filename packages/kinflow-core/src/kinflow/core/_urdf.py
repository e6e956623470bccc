"""Parse a URDF once into a topologically sorted kinematic tree (NumPy, host side)."""

from __future__ import annotations

import dataclasses
import io
import warnings
from pathlib import Path
from typing import Literal

import numpy as np

from ._errors import GripperSpecError

JointType = Literal["revolute", "continuous", "prismatic", "fixed"]
_SUPPORTED = ("revolute", "continuous", "prismatic", "fixed")


@dataclasses.dataclass(frozen=True)
class Primitive:
    """A collision primitive rigidly attached to a link.

    ``kind`` is ``box`` (``size`` = half extents, 3), ``sphere`` (``size`` = [radius]) or
    ``capsule`` (``size`` = [radius, half length of the segment], axis = local z).
    A URDF ``<cylinder>`` becomes a capsule of the same radius and the same overall length.
    """

    link: str
    kind: Literal["box", "sphere", "capsule"]
    size: tuple[float, ...]
    T_link_geom: np.ndarray  # (4, 4)
    name: str = ""  # the URDF <collision name=...>, when it has one


@dataclasses.dataclass(frozen=True)
class JointInfo:
    name: str
    type: JointType
    parent: str
    child: str
    T_parent_joint: np.ndarray  # (4, 4) joint origin in the parent link frame
    axis: np.ndarray  # (3,) unit axis in the joint frame
    lower: float
    upper: float
    effort: float | None
    mimic_leader: str | None
    mimic_multiplier: float
    mimic_offset: float


@dataclasses.dataclass(frozen=True)
class InertialInfo:
    mass: float
    T_link_com: np.ndarray  # (4, 4)
    inertia: np.ndarray  # (3, 3)


@dataclasses.dataclass(frozen=True)
class KinematicTree:
    """A URDF as plain arrays: links in topological order (root first), joints likewise."""

    source: str
    robot_name: str
    root: str
    links: tuple[str, ...]
    joints: tuple[JointInfo, ...]
    inertials: dict[str, InertialInfo]
    primitives: tuple[Primitive, ...]

    def joint(self, name: str) -> JointInfo:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def moving_joints(self) -> tuple[JointInfo, ...]:
        return tuple(j for j in self.joints if j.type != "fixed")

    def subtree_links(self, base: str) -> tuple[str, ...]:
        """Links at or below ``base`` in topological order."""
        keep = {base}
        for j in self.joints:
            if j.parent in keep:
                keep.add(j.child)
        return tuple(link for link in self.links if link in keep)


def _primitive(source: str, link: str, i: int, collision) -> Primitive:
    g = collision.geometry
    T = np.eye(4) if collision.origin is None else np.asarray(collision.origin, dtype=float)
    field = f"link[{link}].collision[{i}]"
    if g is None:
        raise GripperSpecError(source, field, "collision has no geometry")
    if g.box is not None:
        size = tuple(float(s) / 2 for s in np.asarray(g.box.size, dtype=float))
        if len(size) != 3 or min(size) <= 0:
            raise GripperSpecError(source, field, f"box size must be 3 positive numbers, got {g.box.size}")
        return Primitive(link, "box", size, T, collision.name or "")
    if g.sphere is not None:
        if g.sphere.radius <= 0:
            raise GripperSpecError(source, field, "sphere radius must be positive")
        return Primitive(link, "sphere", (float(g.sphere.radius),), T, collision.name or "")
    if g.cylinder is not None:
        r, length = float(g.cylinder.radius), float(g.cylinder.length)
        if r <= 0 or length <= 0:
            raise GripperSpecError(source, field, "cylinder radius and length must be positive")
        return Primitive(link, "capsule", (r, max(length / 2 - r, 0.0)), T, collision.name or "")
    raise GripperSpecError(
        source, field, "only box, sphere and cylinder collision geometry is supported (no meshes)"
    )


def parse_urdf(path: str | Path) -> KinematicTree:
    """Parse a URDF file into a :class:`KinematicTree`.

    Raises:
        GripperSpecError: naming the file and the element when the URDF is malformed.
    """
    import yourdfpy  # local: parsing happens once per gripper

    source = str(path)
    p = Path(path)
    if not p.is_file():
        raise GripperSpecError(source, None, "URDF file not found")
    text = p.read_text()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            urdf = yourdfpy.URDF.load(
                io.StringIO(text),
                build_scene_graph=False,
                load_meshes=False,
                build_collision_scene_graph=False,
                load_collision_meshes=False,
            )
    except Exception as exc:  # yourdfpy / lxml raise many kinds
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise GripperSpecError(source, None, f"malformed URDF: {msg}") from None
    robot = urdf.robot
    link_names = [link.name for link in robot.links]
    if len(set(link_names)) != len(link_names):
        dup = sorted({n for n in link_names if link_names.count(n) > 1})
        raise GripperSpecError(source, "link", f"duplicate link names {dup}")
    children: dict[str, list] = {n: [] for n in link_names}
    has_parent: set[str] = set()
    joint_names: set[str] = set()
    for j in robot.joints:
        f = f"joint[{j.name}]"
        if j.name in joint_names:
            raise GripperSpecError(source, f, "duplicate joint name")
        joint_names.add(j.name)
        if j.type not in _SUPPORTED:
            raise GripperSpecError(source, f"{f}.type", f"unsupported joint type '{j.type}' (expected one of {list(_SUPPORTED)})")
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in children:
                raise GripperSpecError(source, f"{f}.{role}", f"unknown link '{link}'")
        if j.child in has_parent:
            raise GripperSpecError(source, f"{f}.child", f"link '{j.child}' has two parent joints")
        has_parent.add(j.child)
        children[j.parent].append(j)
    roots = [n for n in link_names if n not in has_parent]
    if len(roots) != 1:
        raise GripperSpecError(source, "link", f"expected exactly one root link, found {roots}")
    # topological order (depth first, URDF order among siblings)
    order_links: list[str] = []
    order_joints: list[JointInfo] = []
    stack = [roots[0]]
    while stack:
        link = stack.pop()
        order_links.append(link)
        for j in reversed(children[link]):
            stack.append(j.child)
    if len(order_links) != len(link_names):
        raise GripperSpecError(source, "joint", "the joints do not form a tree (cycle detected)")
    by_child = {j.child: j for j in robot.joints}
    for link in order_links[1:]:
        j = by_child[link]
        f = f"joint[{j.name}]"
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
        if j.type != "fixed":
            n = np.linalg.norm(axis)
            if not np.isfinite(n) or n < 1e-9:
                raise GripperSpecError(source, f"{f}.axis", f"axis must be a non-zero vector, got {axis}")
            axis = axis / n
        lower, upper = -np.pi, np.pi
        effort = None
        if j.limit is not None:
            effort = j.limit.effort
            if j.type in ("revolute", "prismatic"):
                if j.limit.lower is None or j.limit.upper is None:
                    raise GripperSpecError(source, f"{f}.limit", "revolute and prismatic joints need lower and upper limits")
                lower, upper = float(j.limit.lower), float(j.limit.upper)
        elif j.type in ("revolute", "prismatic"):
            raise GripperSpecError(source, f"{f}.limit", "revolute and prismatic joints need a <limit>")
        if j.type in ("revolute", "prismatic") and not lower < upper:
            raise GripperSpecError(source, f"{f}.limit", f"inverted limits: lower {lower} >= upper {upper}")
        mimic = j.mimic
        if mimic is not None and mimic.joint not in joint_names:
            raise GripperSpecError(source, f"{f}.mimic.joint", f"unknown joint '{mimic.joint}'")
        T = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        order_joints.append(
            JointInfo(
                name=j.name,
                type=j.type,
                parent=j.parent,
                child=j.child,
                T_parent_joint=T,
                axis=axis,
                lower=lower,
                upper=upper,
                effort=effort,
                mimic_leader=None if mimic is None else mimic.joint,
                mimic_multiplier=1.0 if mimic is None or mimic.multiplier is None else float(mimic.multiplier),
                mimic_offset=0.0 if mimic is None or mimic.offset is None else float(mimic.offset),
            )
        )
    inertials = {}
    primitives = []
    for link in robot.links:
        if link.inertial is not None and link.inertial.mass is not None:
            inertials[link.name] = InertialInfo(
                mass=float(link.inertial.mass),
                T_link_com=np.eye(4) if link.inertial.origin is None else np.asarray(link.inertial.origin, dtype=float),
                inertia=np.eye(3) * 1e-6 if link.inertial.inertia is None else np.asarray(link.inertial.inertia, dtype=float),
            )
        for i, c in enumerate(link.collisions):
            primitives.append(_primitive(source, link.name, i, c))
    order_index = {n: i for i, n in enumerate(order_links)}
    primitives.sort(key=lambda p: order_index[p.link])
    return KinematicTree(
        source=source,
        robot_name=robot.name,
        root=roots[0],
        links=tuple(order_links),
        joints=tuple(order_joints),
        inertials=inertials,
        primitives=tuple(primitives),
    )

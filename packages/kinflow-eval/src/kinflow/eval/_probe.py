"""Physical probes of a gripper in the judge's world: a box between its fingers, closed on.

Used by ``kinflow grippers check`` and by the physics tests: the same measurements a plugin author
and the test suite read (penetration while closing, squeeze force per finger, what blocks the pads).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from kinflow.core import GripperSpec, ObjectSpec, Pose, PrimitiveGeom, kinematics

from ._config import EvalConfig
from ._scene_mjcf import scene_model
from ._world import sim_options


@dataclass
class CloseProbe:
    """What closing from ``q_open`` on a box did (lengths in m, forces in N)."""

    box: ObjectSpec
    pose: Pose
    at: float  # the box fits the fingers this fraction of the way from open to closed
    deepest: float  # deepest gripper-box penetration while closing
    final: float  # penetration when the close ends (where the impulse test starts)
    force: dict[str, float] = field(default_factory=dict)  # normal force per gripper body at the end
    finite: bool = True  # the simulation stayed finite
    travel: float = 1.0  # how far the joints moved towards q_closed (1: all the way), with the box in the way
    pushed: float = 0.0  # how far the object moved while the hand closed on it

    @property
    def touched(self) -> bool:
        return bool(self.force)

    @property
    def total_force(self) -> float:
        return float(sum(self.force.values()))


def contact_points(spec: GripperSpec, q) -> np.ndarray:
    """(C, 3) the contact candidates in the base frame at DoF vector ``q``."""
    kin = kinematics(spec)
    links = np.array([kin.link_index(c.link) for c in spec.contacts])
    local = np.array([c.point for c in spec.contacts])
    return np.asarray(kin.points(np.asarray(q, np.float32), links, local), dtype=float)


def contact_normals(spec: GripperSpec, q) -> np.ndarray:
    """(C, 3) the contact candidates' outward normals in the base frame at ``q``."""
    kin = kinematics(spec)
    T = np.asarray(kin.forward(np.asarray(q, np.float32)), dtype=float)
    return np.array([T[kin.link_index(c.link), :3, :3] @ np.asarray(c.normal, float) for c in spec.contacts])


def _touching(model, data, geoms: set[int]) -> bool:
    return any(int(data.contact[i].geom1) in geoms or int(data.contact[i].geom2) in geoms for i in range(data.ncon))


def box_between_fingers(spec: GripperSpec, *, mass: float = 0.3, at: float = 0.5,
                        shrink: float = 0.85, tries: int = 20) -> tuple[ObjectSpec, Pose, float]:
    """A cube centred among the contact candidates at the configuration a fraction ``at`` of the way
    from open to closed, its half-size their mean distance from the centre there, shrunk until no
    gripper geom touches it at ``q_open``. Returns (cube, its pose in the base frame, the factor it
    was shrunk by: 1 when nothing stood in the way). ValueError if no cube fits."""
    if len(spec.contacts) < 2:
        raise ValueError(f"{spec.name}: fewer than two contact candidates, no box between fingers")
    q_at = spec.q_open + at * (spec.q_closed - spec.q_open)
    p_at = contact_points(spec, q_at)
    centre = p_at.mean(axis=0)
    half0 = half = float(np.linalg.norm(p_at - centre, axis=1).mean())
    for _ in range(tries):
        box = ObjectSpec(id="box", source="probe", primitives=[PrimitiveGeom(kind="box", size=(half,) * 3)], mass=mass)
        model, h = scene_model(None, spec, objects=[(box, Pose(pos=tuple(centre)))])
        data = mujoco.MjData(model)
        h.gripper.set_pose(model, data, np.eye(4), spec.q_open)
        mujoco.mj_forward(model, data)
        if not _touching(model, data, set(h.geom_ids[0].tolist())):
            return box, Pose(pos=tuple(centre)), half / half0
        half *= shrink
    raise ValueError(f"{spec.name}: no box fits between the open fingers (something fills the space between the pads)")


def close_on(spec: GripperSpec, obj: ObjectSpec, pose: Pose, cfg: EvalConfig = EvalConfig(), *,
             every: int = 10, at: float = float("nan"), q=None, base_dir=None) -> CloseProbe:
    """Close from ``q`` (default ``q_open``) on ``obj`` (base at the origin) in the judge's
    zero-gravity world, as the judge closes (``cfg``'s resolved close steps and profile; a linear
    profile moves the targets every ``every`` steps); ``base_dir`` resolves the object's mesh paths."""
    q_start = spec.q_open if q is None else q
    model, h = scene_model(None, spec, objects=[(obj, pose)], options=sim_options(cfg, gravity=False),
                           base_dir=base_dir)
    data = mujoco.MjData(model)
    g = h.gripper
    g.set_pose(model, data, np.eye(4), q_start)
    mujoco.mj_forward(model, data)
    n_close = cfg.resolved_close_steps(spec)
    linear = cfg.resolved_close_profile(spec) == "linear"
    q_from, q_to = np.asarray(q_start, float), np.asarray(spec.q_closed, float)
    g.set_targets(data, q_from if linear else q_to)
    og, gg = set(h.geom_ids[0].tolist()), set(g.geom_ids.tolist())
    obj_body = int(model.geom_bodyid[next(iter(og))])
    p0 = data.xpos[obj_body].copy()
    kin = kinematics(spec)
    j_start = np.asarray(kin.joint_values(np.asarray(q_start, np.float32)), float)
    j_closed = np.asarray(kin.joint_values(np.asarray(spec.q_closed, np.float32)), float)
    deepest = final = 0.0
    finite = True
    chunks = max(n_close // every, 1)
    for k in range(chunks):
        if linear:
            g.set_targets(data, q_from + (k + 1) / chunks * (q_to - q_from))
        mujoco.mj_step(model, data, every)
        if not np.isfinite(data.qpos).all():
            finite = False
            break
        final = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if {int(c.geom1), int(c.geom2)} & og and {int(c.geom1), int(c.geom2)} & gg:
                final = max(final, -float(c.dist))
        deepest = max(deepest, final)
    force: dict[str, float] = {}
    f6 = np.zeros(6)
    for i in range(data.ncon if finite else 0):
        c = data.contact[i]
        pair = (int(c.geom1), int(c.geom2))
        gid = pair[0] if pair[0] in gg else pair[1] if pair[1] in gg else None
        if gid is None or not set(pair) & og:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        body = model.body(model.geom_bodyid[gid]).name
        force[body] = force.get(body, 0.0) + float(f6[0])
    moved = np.abs(data.qpos[g.qpos_adr] - j_start).sum() / max(np.abs(j_closed - j_start).sum(), 1e-12)
    pushed = float(np.linalg.norm(data.xpos[obj_body] - p0)) if finite else float("inf")
    return CloseProbe(obj, pose, at, deepest, final, force, finite, float(moved) if finite else 0.0, pushed)


def probe_close(spec: GripperSpec, cfg: EvalConfig = EvalConfig(), *, ats=(0.5, 0.7, 0.85), mass: float = 0.3) -> CloseProbe:
    """Close on the first of the boxes sized for ``ats`` (see :func:`box_between_fingers`) that the
    closing fingers reach; the last probe when none is reached."""
    probe = None
    for at in ats:
        obj, pose, _ = box_between_fingers(spec, at=at, mass=mass)
        probe = close_on(spec, obj, pose, cfg, at=at)
        if probe.touched or not probe.finite:
            break
    return probe


@dataclass
class PadRay:
    """What an object approaching one contact candidate along its normal meets first, at ``q_open``."""

    index: int
    link: str
    length: float  # the ray's length: from the contacts' centre depth (at least ``min_length``) back to the point
    distance: float | None  # where the first gripper geom was hit, None: nothing
    body: str = ""  # its body
    geom: str = ""
    own: bool = False  # the hit geom belongs to the contact's own link

    @property
    def ahead(self) -> float | None:
        """How far the first geometry stands in front of the contact point (m; < 0: behind it)."""
        return None if self.distance is None else self.length - self.distance


def _urdf_name(spec: GripperSpec, geom: str) -> str:
    """``gripper/<link>/<k>`` -> the URDF name of that link's k-th collision (or the MuJoCo name)."""
    link, _, k = geom.partition("/")[2].rpartition("/")
    prims = [p for p in spec.primitives if p.link == link]
    if k.isdigit() and int(k) < len(prims) and prims[int(k)].name:
        return f"{prims[int(k)].name} (link {link})"
    return geom


def pad_rays(spec: GripperSpec, *, min_length: float = 0.01) -> list[PadRay]:
    """Cast a ray at every contact candidate along minus its normal, from where an object between
    the fingers would be (the contacts' centre, projected on the normal line; at least
    ``min_length`` in front), at ``q_open``. The first gripper geom hit should be the candidate's own
    surface, at the candidate: geometry hit earlier stands in front of the pad (an object would touch
    it first, the pre-grasp collides), nothing hit means the candidate floats off its link."""
    from ._mjcf import gripper_model

    model, h = gripper_model(spec)
    data = mujoco.MjData(model)
    h.set_pose(model, data, np.eye(4), spec.q_open)
    mujoco.mj_forward(model, data)
    kin = kinematics(spec)
    p = contact_points(spec, spec.q_open)
    n = contact_normals(spec, spec.q_open)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    centre = p.mean(axis=0)
    own = set(h.geom_ids.tolist())
    geomid = np.zeros(1, np.int32)
    rays = []
    for k, c in enumerate(spec.contacts):
        body = int(h.body_ids[kin.link_index(c.link)])
        length = float(max((centre - p[k]) @ n[k], min_length))
        d = mujoco.mj_ray(model, data, p[k] + length * n[k], -n[k], None, 1, -1, geomid)
        g = int(geomid[0])
        if d < 0 or g not in own:
            rays.append(PadRay(k, c.link, length, None))
            continue
        rays.append(PadRay(k, c.link, length, float(d), model.body(model.geom_bodyid[g]).name,
                           _urdf_name(spec, model.geom(g).name) or f"geom {g}", int(model.geom_bodyid[g]) == body))
    return rays

"""Build a MuJoCo model of a gripper (and, later, objects and a table) from a ``GripperSpec``.

The gripper sits on a free base welded to a mocap body; every DoF (or tendon of DoFs) has a
position actuator; URDF ``<mimic>`` joints become joint equality constraints.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from kinflow.core import GripperSpec, kinematics
from kinflow.core._so3 import matrix_to_quat_wxyz_np

PREFIX = "gripper/"
MOCAP = "gripper/mocap"
BASE_JOINT = "gripper/base"
# collision bits: gripper geoms collide with objects and the table, never with themselves
GRIPPER_CONTYPE, GRIPPER_CONAFFINITY = 2, 0
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 3


@dataclasses.dataclass(frozen=True)
class SimOptions:
    """MuJoCo solver options; defaults follow the reference grasp protocol."""

    timestep: float = 0.001
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 3.0
    noslip_iterations: int = 3
    iterations: int = 100
    ls_iterations: int = 50
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    weld_solref: tuple[float, float] = (0.01, 1.0)
    tolerance: float = 1e-8
    noslip_tolerance: float = 1e-6
    # objects (the reference's object class): torsional friction, stiff contacts, a damped free joint
    object_condim: int = 4
    object_solref: tuple[float, float] = (0.001, 1.0)
    object_solimp: tuple[float, float, float] = (0.998, 0.998, 0.001)
    object_damping: float = 1e-4
    # weight of the object's solref / solimp when MuJoCo mixes a contact pair's: the object's stiff
    # contact is the pair's (friction still takes the larger of the two geoms')
    object_solmix: float = 1000.0


def _fmt(v) -> str:
    return " ".join(f"{float(x):.10g}" for x in np.ravel(v))


def _pose_attrs(el: ET.Element, T: np.ndarray) -> None:
    if np.any(np.abs(T[:3, 3]) > 0):
        el.set("pos", _fmt(T[:3, 3]))
    if not np.allclose(T[:3, :3], np.eye(3)):
        el.set("quat", _fmt(matrix_to_quat_wxyz_np(T[:3, :3])))


def _add_geom(body: ET.Element, prim, spec: GripperSpec, k: int) -> None:
    g = ET.SubElement(body, "geom", name=f"{PREFIX}{prim.link}/{k}", type=prim.kind)
    if prim.kind == "capsule" and prim.size[1] == 0.0:
        g.set("type", "sphere")
        g.set("size", _fmt(prim.size[:1]))
    else:
        g.set("size", _fmt(prim.size))
    _pose_attrs(g, prim.T_link_geom)
    c = spec.sim.contact(prim.link)
    g.set("friction", _fmt(c.friction))
    g.set("condim", str(c.condim))
    g.set("solref", _fmt(c.solref))
    g.set("solimp", _fmt(c.solimp))
    g.set("contype", str(GRIPPER_CONTYPE))
    g.set("conaffinity", str(GRIPPER_CONAFFINITY))
    g.set("density", f"{spec.sim.density:g}")
    g.set("rgba", "0.55 0.6 0.7 1")


def _add_body(parent: ET.Element, link: str, spec: GripperSpec, T: np.ndarray) -> ET.Element:
    body = ET.SubElement(parent, "body", name=f"{PREFIX}{link}")
    _pose_attrs(body, T)
    inertial = spec.tree.inertials.get(link)
    if inertial is not None and inertial.mass > 0:
        el = ET.SubElement(body, "inertial", mass=f"{inertial.mass:.10g}")
        _pose_attrs(el, inertial.T_link_com)
        if "pos" not in el.attrib:
            el.set("pos", "0 0 0")
        I = inertial.inertia
        el.set("fullinertia", _fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
    for k, prim in enumerate(p for p in spec.primitives if p.link == link):
        _add_geom(body, prim, spec, k)
    return body


def gripper_elements(spec: GripperSpec) -> dict[str, list[ET.Element]]:
    """MJCF elements of a gripper: ``worldbody`` (mocap + free base tree), ``actuator``,
    ``tendon``, ``equality`` and ``contact`` children, ready to merge into a model."""
    tree = spec.tree
    links = set(spec.links)
    mocap = ET.Element("body", name=MOCAP, mocap="true")
    root = ET.Element("body", name=f"{PREFIX}{spec.base_link}")
    ET.SubElement(root, "freejoint", name=BASE_JOINT)
    inertial = tree.inertials.get(spec.base_link)
    if inertial is not None and inertial.mass > 0:
        el = ET.SubElement(root, "inertial", mass=f"{inertial.mass:.10g}", pos=_fmt(inertial.T_link_com[:3, 3]))
        I = inertial.inertia
        el.set("fullinertia", _fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
    prims = [p for p in spec.primitives if p.link == spec.base_link]
    for k, prim in enumerate(prims):
        _add_geom(root, prim, spec, k)
    if inertial is None and not prims:
        ET.SubElement(root, "inertial", mass="0.1", pos="0 0 0", diaginertia="1e-5 1e-5 1e-5")
    bodies = {spec.base_link: root}
    for j in tree.joints:
        if j.parent not in links or j.child not in links:
            continue
        body = _add_body(bodies[j.parent], j.child, spec, j.T_parent_joint)
        bodies[j.child] = body
        if j.type == "fixed":
            continue
        jt = ET.SubElement(body, "joint", name=f"{PREFIX}{j.name}")
        jt.set("type", "slide" if j.type == "prismatic" else "hinge")
        jt.set("axis", _fmt(j.axis))
        if j.type != "continuous":
            jt.set("range", _fmt([j.lower, j.upper]))
            jt.set("limited", "true")
        damping, armature, frictionloss = spec.sim.joint(j.name)
        jt.set("damping", f"{damping:g}")
        jt.set("armature", f"{armature:g}")
        if frictionloss > 0:
            jt.set("frictionloss", f"{frictionloss:g}")
        if spec.tree.inertials.get(j.child) is None and not any(p.link == j.child for p in spec.primitives):
            ET.SubElement(body, "inertial", mass="0.001", pos="0 0 0", diaginertia="1e-7 1e-7 1e-7")
    equality = [
        ET.Element("weld", name=f"{PREFIX}weld", body1=MOCAP, body2=f"{PREFIX}{spec.base_link}",
                   solref=_fmt(SimOptions().weld_solref))
    ]
    free = set(spec.sim.independent)
    for c in spec.couplings:
        if c.joint in free:  # kinematics only: its own actuator drives it in simulation
            continue
        equality.append(
            ET.Element("joint", name=f"{PREFIX}mimic/{c.joint}", joint1=f"{PREFIX}{c.joint}",
                       joint2=f"{PREFIX}{c.leader}", polycoef=_fmt([c.offset, c.multiplier, 0, 0, 0]),
                       solref="0.005 1", solimp="0.95 0.99 0.001")
        )
    actuators, tendons = [], []
    for a in spec.resolved_actuators():
        lo = sum(min(c * tree.joint(jn).lower, c * tree.joint(jn).upper) for jn, c in a.joints.items())
        hi = sum(max(c * tree.joint(jn).lower, c * tree.joint(jn).upper) for jn, c in a.joints.items())
        act = ET.Element("position", name=f"{PREFIX}act/{a.name}", kp=f"{a.kp:g}",
                         ctrlrange=_fmt([lo, hi]), ctrllimited="true")
        if a.force_limit is not None:
            act.set("forcerange", _fmt([-a.force_limit, a.force_limit]))
            act.set("forcelimited", "true")
        if a.kv > 0:
            act.set("kv", f"{a.kv:g}")
        if len(a.joints) == 1 and next(iter(a.joints.values())) == 1.0:
            act.set("joint", f"{PREFIX}{next(iter(a.joints))}")
        else:
            ten = ET.Element("fixed", name=f"{PREFIX}tendon/{a.name}")
            for jn, c in a.joints.items():
                ET.SubElement(ten, "joint", joint=f"{PREFIX}{jn}", coef=f"{c:g}")
            tendons.append(ten)
            act.set("tendon", ten.get("name"))
        actuators.append(act)
    return {"worldbody": [mocap, root], "actuator": actuators, "tendon": tendons, "equality": equality, "contact": []}


def model_xml(spec: GripperSpec | None, *, options: SimOptions = SimOptions(),
              extra: dict[str, list[ET.Element]] | None = None, assets: list[ET.Element] | None = None,
              name: str | None = None) -> str:
    """A complete MJCF document: the gripper (if any) plus ``extra`` elements per section."""
    root = ET.Element("mujoco", model=name or f"kinflow-{spec.name if spec else 'scene'}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto")
    ET.SubElement(root, "option", timestep=f"{options.timestep:g}", integrator=options.integrator,
                  cone=options.cone, impratio=f"{options.impratio:g}",
                  noslip_iterations=str(options.noslip_iterations), iterations=str(options.iterations),
                  ls_iterations=str(options.ls_iterations), gravity=_fmt(options.gravity),
                  tolerance=f"{options.tolerance:g}", noslip_tolerance=f"{options.noslip_tolerance:g}")
    size = ET.SubElement(root, "size")
    size.set("memory", "64M")
    if assets:
        a = ET.SubElement(root, "asset")
        a.extend(assets)
    parts = gripper_elements(spec) if spec is not None else {}
    for key, els in (extra or {}).items():
        parts.setdefault(key, []).extend(els)
    for section in ("tendon", "worldbody", "contact", "equality", "actuator"):
        if parts.get(section):
            ET.SubElement(root, section).extend(parts[section])
    return ET.tostring(root, encoding="unicode")


@dataclasses.dataclass(frozen=True)
class GripperHandle:
    """Indices of a gripper inside a compiled ``MjModel``."""

    spec: GripperSpec
    qpos_adr: np.ndarray  # (J,) qpos address of each moving joint, kinematics order
    dof_adr: np.ndarray  # (J,) qvel address of each moving joint
    base_qpos_adr: int  # 7 entries: pos + quat wxyz of the free base
    base_dof_adr: int
    mocap_id: int
    actuator_ids: np.ndarray  # (A,)
    ctrl_from_dofs: np.ndarray  # (A, D) actuator target = M @ DoF targets
    geom_ids: np.ndarray  # gripper collision geoms
    body_ids: np.ndarray  # bodies of the gripper's links, kinematics link order

    @classmethod
    def find(cls, model: mujoco.MjModel, spec: GripperSpec) -> "GripperHandle":
        kin = kinematics(spec)
        def jid(n):
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
            assert i >= 0, n
            return i
        joints = [jid(f"{PREFIX}{n}") for n in kin.joint_names]
        base = jid(BASE_JOINT)
        acts = spec.resolved_actuators()
        act_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{PREFIX}act/{a.name}") for a in acts]
        M = np.zeros((len(acts), spec.n_dofs))
        dof_i = {n: i for i, n in enumerate(spec.dof_names)}
        coup = {c.joint: c for c in spec.couplings}
        for r, a in enumerate(acts):
            for jn, coef in a.joints.items():
                if jn in dof_i:
                    M[r, dof_i[jn]] += coef
                elif jn in coup:
                    M[r, dof_i[coup[jn].leader]] += coef * coup[jn].multiplier
        bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{PREFIX}{n}") for n in kin.link_names]
        gbodies = set(bodies)
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] in gbodies]
        mocap_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, MOCAP)
        return cls(
            spec=spec,
            qpos_adr=np.array([model.jnt_qposadr[j] for j in joints], dtype=int),
            dof_adr=np.array([model.jnt_dofadr[j] for j in joints], dtype=int),
            base_qpos_adr=int(model.jnt_qposadr[base]),
            base_dof_adr=int(model.jnt_dofadr[base]),
            mocap_id=int(model.body_mocapid[mocap_body]),
            actuator_ids=np.array(act_ids, dtype=int),
            ctrl_from_dofs=M,
            geom_ids=np.array(geoms, dtype=int),
            body_ids=np.array(bodies, dtype=int),
        )

    def set_pose(self, model, data, T_world_base: np.ndarray, q: np.ndarray) -> None:
        """Place the base (and its mocap target) at ``T_world_base`` with DoF vector ``q``."""
        quat = matrix_to_quat_wxyz_np(T_world_base[:3, :3])
        a = self.base_qpos_adr
        data.qpos[a : a + 3] = T_world_base[:3, 3]
        data.qpos[a + 3 : a + 7] = quat
        data.qvel[self.base_dof_adr : self.base_dof_adr + 6] = 0
        data.mocap_pos[self.mocap_id] = T_world_base[:3, 3]
        data.mocap_quat[self.mocap_id] = quat
        kin = kinematics(self.spec)
        data.qpos[self.qpos_adr] = np.asarray(kin.joint_values(np.asarray(q, dtype=float)))
        data.qvel[self.dof_adr] = 0
        self.set_targets(data, q)

    def set_targets(self, data, q_target: np.ndarray) -> None:
        """Position targets of every actuator from a DoF target vector."""
        if len(self.actuator_ids):
            data.ctrl[self.actuator_ids] = self.ctrl_from_dofs @ np.asarray(q_target, dtype=float)


def gripper_model(spec: GripperSpec, *, options: SimOptions = SimOptions()) -> tuple[mujoco.MjModel, GripperHandle]:
    """Compile the gripper alone (free base on a mocap weld)."""
    model = mujoco.MjModel.from_xml_string(model_xml(spec, options=options))
    return model, GripperHandle.find(model, spec)

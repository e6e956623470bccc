"""MuJoCo models of scenes: objects (convex pieces or primitives) on a table, optionally with a gripper."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from kinflow.core import GripperSpec, ObjectSpec, Pose, SceneSpec, SchemaError, TableSpec

from ._mjcf import WORLD_CONAFFINITY, WORLD_CONTYPE, GripperHandle, SimOptions, _fmt, model_xml

OBJECT_PREFIX = "object/"
TABLE_GEOM = "table"


def _prism_vertices(radius: float, half_length: float, segments: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    return np.concatenate([np.c_[ring, np.full(segments, -half_length)], np.c_[ring, np.full(segments, half_length)]])


def object_elements(obj: ObjectSpec, pose: Pose | None = None, *, base_dir: str | Path | None = None,
                    free: bool = True, cylinder_segments: int = 0,
                    options: SimOptions = SimOptions()) -> tuple[list[ET.Element], ET.Element]:
    """Mesh assets and the body of one object (``object/<id>``), free-floating unless ``free=False``.

    ``cylinder_segments > 0`` replaces cylinder primitives by convex prisms of that many sides (MJX
    has no cylinder-box collision)."""
    name = f"{OBJECT_PREFIX}{obj.id}"
    body = ET.Element("body", name=name)
    if pose is not None:
        body.set("pos", _fmt(pose.pos))
        body.set("quat", _fmt(pose.quat_wxyz))
    if free:
        ET.SubElement(body, "joint", name=name, type="free", damping=f"{options.object_damping:g}")
    common = {"friction": _fmt(obj.friction), "condim": str(options.object_condim), "solref": _fmt(options.object_solref),
              "solimp": _fmt(options.object_solimp), "solmix": f"{options.object_solmix:g}", "contype": str(WORLD_CONTYPE),
              "conaffinity": str(WORLD_CONAFFINITY), "rgba": "0.85 0.55 0.3 1"}
    common["density"] = f"{obj.density if obj.mass is None else _density_for_mass(obj, base_dir):.10g}"
    assets = []
    for k, ref in enumerate(obj.collision):
        path = ref.resolve(base_dir)
        if not path.is_file():
            raise SchemaError(path, f"object[{obj.id}].collision[{k}]", "mesh file not found")
        mesh = f"{name}/hull{k}"
        assets.append(ET.Element("mesh", name=mesh, file=str(path.resolve()), scale=_fmt([obj.scale] * 3)))
        ET.SubElement(body, "geom", name=f"{name}/{k}", type="mesh", mesh=mesh, **common)
    for k, prim in enumerate(obj.primitives):
        size = np.asarray(prim.size) * obj.scale
        if prim.kind == "cylinder" and cylinder_segments > 0:
            mesh = f"{name}/prism{k}"
            assets.append(ET.Element("mesh", name=mesh, vertex=_fmt(_prism_vertices(size[0], size[1], cylinder_segments))))
            g = ET.SubElement(body, "geom", name=f"{name}/p{k}", type="mesh", mesh=mesh, **common)
        else:
            g = ET.SubElement(body, "geom", name=f"{name}/p{k}", type=prim.kind, size=_fmt(size), **common)
        g.set("pos", _fmt(np.asarray(prim.pose.pos) * obj.scale))
        g.set("quat", _fmt(prim.pose.quat_wxyz))
    return assets, body


_DENSITY_CACHE: dict[tuple, float] = {}


def _density_for_mass(obj: ObjectSpec, base_dir) -> float:
    """The uniform density giving the object its declared mass (mass spread by volume, not per geom)."""
    key = (obj.model_dump_json(), str(base_dir))
    if key not in _DENSITY_CACHE:
        probe = obj.model_copy(update={"mass": None, "density": 1000.0})
        assets, body = object_elements(probe, None, base_dir=base_dir)
        root = ET.Element("mujoco")
        if assets:
            ET.SubElement(root, "asset").extend(assets)
        ET.SubElement(root, "worldbody").append(body)
        m = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        _DENSITY_CACHE[key] = 1000.0 * obj.mass / float(m.body_mass[1])
    return _DENSITY_CACHE[key]


def table_element(table: TableSpec) -> ET.Element:
    hx, hy, hz = table.half_extents
    return ET.Element("geom", name=TABLE_GEOM, type="box", size=_fmt([hx, hy, hz]),
                      pos=_fmt([0, 0, table.height - hz]), friction=_fmt(table.friction),
                      contype=str(WORLD_CONTYPE), conaffinity=str(WORLD_CONAFFINITY), rgba="0.6 0.6 0.6 1")


@dataclasses.dataclass(frozen=True)
class SceneHandle:
    """Indices of a scene's parts inside a compiled model."""

    object_ids: tuple[str, ...]
    body_ids: np.ndarray  # (O,)
    qpos_adr: np.ndarray  # (O,) start of each object's free joint (7 values)
    dof_adr: np.ndarray  # (O,) start of each object's 6 velocity entries
    geom_ids: tuple[np.ndarray, ...]  # per object
    table_geom: int  # -1 without a table
    gripper: GripperHandle | None

    def object_index(self, object_id: str) -> int:
        try:
            return self.object_ids.index(object_id)
        except ValueError:
            raise KeyError(f"no object '{object_id}' in the model (objects: {list(self.object_ids)})") from None


def scene_xml(scene: SceneSpec | None = None, spec: GripperSpec | None = None, *, objects: list[tuple[ObjectSpec, Pose]] | None = None,
              options: SimOptions = SimOptions(), base_dir: str | Path | None = None, table: TableSpec | None = None,
              cylinder_segments: int = 0) -> str:
    """MJCF of a scene (its objects and table) or of loose ``objects``, with an optional gripper."""
    placed = [(o.object, o.pose) for o in scene.objects] if scene is not None else list(objects or [])
    table = scene.table if scene is not None and table is None else table
    assets, bodies = [], []
    for obj, pose in placed:
        a, b = object_elements(obj, pose, base_dir=base_dir, cylinder_segments=cylinder_segments, options=options)
        assets += a
        bodies.append(b)
    world = ([table_element(table)] if table is not None else []) + bodies
    return model_xml(spec, options=options, extra={"worldbody": world}, assets=assets,
                     name=f"kinflow-{scene.id if scene else 'objects'}")


def scene_model(scene: SceneSpec | None = None, spec: GripperSpec | None = None, **kw) -> tuple[mujoco.MjModel, SceneHandle]:
    """Compile :func:`scene_xml` and locate its parts."""
    model = mujoco.MjModel.from_xml_string(scene_xml(scene, spec, **kw))
    return model, find_scene(model, spec)


def find_scene(model: mujoco.MjModel, spec: GripperSpec | None) -> SceneHandle:
    ids, bodies, qadr, dadr, geoms = [], [], [], [], []
    for b in range(model.nbody):
        name = model.body(b).name
        if not name.startswith(OBJECT_PREFIX):
            continue
        ids.append(name[len(OBJECT_PREFIX):])
        bodies.append(b)
        j = model.body_jntadr[b]
        qadr.append(model.jnt_qposadr[j] if j >= 0 else -1)
        dadr.append(model.jnt_dofadr[j] if j >= 0 else -1)
        geoms.append(np.flatnonzero(model.geom_bodyid == b))
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TABLE_GEOM)
    return SceneHandle(tuple(ids), np.array(bodies, dtype=int), np.array(qadr, dtype=int), np.array(dadr, dtype=int),
                       tuple(geoms), int(table), GripperHandle.find(model, spec) if spec is not None else None)

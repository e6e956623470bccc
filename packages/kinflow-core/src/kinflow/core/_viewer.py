"""``kinflow view``: a grasp file, a dataset scene or an eval report in the browser (viser).

The scene it serves: ``/cloud`` (the point cloud), ``/scene/table`` and ``/scene/objects/<k>_<id>``
(the scene's geometry), ``/grasps/<i>`` (the gripper at grasp ``i``: its collision primitives at the
grasp's DoF vector through the JAX FK, in the base frame, posed at ``T_scene_base``, coloured by
outcome) and, for a grasp file with a flow trajectory, ``/flow/path`` (the selected grasp's base
positions from the prior, t = 0, to the grasp). A flow trajectory is stored in the GraspSet's extra
fields: ``extra.path_poses`` (N, T, 4, 4), ``extra.path_dofs`` (N, T, D) and optionally
``extra.path_times`` (N, T); step 0 is the prior sample, step T - 1 the grasp. Eval verdicts stored
with the grasps, ``extra.outcome_<protocol>`` (N,) Outcome codes and optionally
``extra.reason_<protocol>`` (N,) reasons (as ``kinflow demo`` writes them), colour them by outcome.

Datasets are read by core (kinflow-datagen writes them); reports need kinflow-eval, imported only then.
"""

from __future__ import annotations

import dataclasses
import re
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import KinflowError
from ._scene import GraspSet, SceneSpec, folder_root

LABEL_COLOURS = {1: (44, 160, 44), 0: (214, 39, 40), -1: (127, 140, 170)}  # held, failed, unknown
LABEL_NAMES = {1: "held", 0: "failed", -1: "unknown"}
OUTCOME_COLOURS = {"OK": (44, 160, 44), "COLLISION": (255, 127, 14), "NO_CONTACT": (150, 150, 150),
                   "LOST_CONTACT": (214, 39, 40), "DROPPED": (148, 103, 189), "UNSTABLE": (30, 30, 30)}
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))
TABLE_COLOUR = (200, 200, 195)
MAIN_PROTOCOLS = ("lift", "impulse", "collision")


class ViewerError(KinflowError, ValueError):
    """A PATH the viewer cannot show (unknown kind, missing file, missing package)."""


@dataclasses.dataclass
class Colouring:
    """One way of colouring grasps: a category per grasp and a colour per category."""

    values: np.ndarray  # (N,) int category of each grasp
    colours: dict[int, tuple[int, int, int]]
    names: dict[int, str]
    reasons: list[str] | None = None  # (N,) per-grasp detail, e.g. an eval reason

    def rgb(self, i: int) -> tuple[int, int, int]:
        return self.colours.get(int(self.values[i]), LABEL_COLOURS[-1])


@dataclasses.dataclass
class ViewData:
    """What a PATH resolves to."""

    title: str
    grasps: GraspSet | None = None
    scene: SceneSpec | None = None
    base_dir: Path | None = None  # meshes of the scene are relative to it
    points: np.ndarray | None = None  # (P, 3) point cloud
    point_object: np.ndarray | None = None  # (P,) object index (-1 table) or None
    colourings: dict[str, Colouring] = dataclasses.field(default_factory=dict)


def _need(module: str, package: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ViewerError(f"viewing {what} needs {package} ({exc}); install it: pip install {package}") from None


def _read_cloud(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (P, 3) and object indices of a cloud NPZ (a datagen PointCloud, or any NPZ with ``points``)."""
    if not path.is_file():
        raise ViewerError(f"{path}: point cloud file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            pts = z["points"] if "points" in z.files else None
            obj = z["object_index"] if "object_index" in z.files else None
    except Exception as exc:
        raise ViewerError(f"{path}: not a readable NPZ ({type(exc).__name__}: {exc})") from None
    if pts is None or pts.ndim != 2 or pts.shape[1] != 3:
        raise ViewerError(f"{path}: field 'points' missing or not (P, 3)")
    return pts.astype(np.float32), None if obj is None else obj.astype(int).reshape(len(pts))


def _labels(grasps: GraspSet, *, need_eval: bool = False) -> dict[str, Colouring]:
    """Colourings stored with the grasps: ``labels`` and each ``extra.outcome_<protocol>``.

    Outcome names come from kinflow-eval: without it, outcome fields are left uncoloured unless
    ``need_eval`` (then the missing package is the error).
    """
    out = {}
    if grasps.labels is not None:
        out["labels"] = Colouring(grasps.labels.astype(int), LABEL_COLOURS, LABEL_NAMES)
    protocols = [k.removeprefix("outcome_") for k in grasps.extra if k.startswith("outcome_")]
    if not protocols:
        return out
    try:
        import importlib

        ev = importlib.import_module("kinflow.eval")
    except ImportError:
        if need_eval:
            _need("kinflow.eval", "kinflow-eval", "eval outcomes")
        return out
    colours = {int(o): OUTCOME_COLOURS.get(o.name, LABEL_COLOURS[-1]) for o in ev.Outcome}
    names = {int(o): o.name.lower() for o in ev.Outcome}
    order = {p: k for k, p in enumerate(MAIN_PROTOCOLS)}
    for p in sorted(protocols, key=lambda p: (order.get(p, len(order)), p)):
        codes = grasps.extra[f"outcome_{p}"]
        reasons = grasps.extra.get(f"reason_{p}")
        if codes.shape != (len(grasps),) or codes.dtype.kind not in "iu":
            raise ViewerError(f"grasp file: extra.outcome_{p} must be ({len(grasps)},) integer Outcome codes, "
                              f"got {codes.dtype} {codes.shape}")
        out[p] = Colouring(codes.astype(int), colours, names, None if reasons is None else [str(r) for r in reasons])
    return out


def _load_scene(path: Path) -> SceneSpec:
    """A scene JSON, or a single object JSON (as ``kinflow eval run --scene`` takes) placed at the origin."""
    import json

    from ._scene import ObjectSpec, PlacedObject, _validate

    try:
        raw = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return SceneSpec.load(path)  # its own one-line error
    if isinstance(raw, dict) and "objects" not in raw and "id" in raw:
        obj = _validate(ObjectSpec, raw, path)
        return SceneSpec(id=obj.id, objects=[PlacedObject(object=obj, pose={})])
    return SceneSpec.load(path, root=folder_root(path))


def _load_files(grasps: Path | None, scene: Path | None, cloud: Path | None, title: str) -> ViewData:
    data = ViewData(title)
    if grasps is not None:
        data.grasps = GraspSet.load(grasps)
        data.colourings = _labels(data.grasps)
    if scene is not None:
        data.scene, data.base_dir = _load_scene(Path(scene)), Path(scene).resolve().parent
    if cloud is not None:
        data.points, data.point_object = _read_cloud(Path(cloud))
    return data


def _load_dataset(root: Path, scene_id: str | None, gripper: str | None) -> ViewData:
    from ._dataset import Dataset

    ds = Dataset(root)
    ids = ds.scene_ids()
    if not ids:
        raise ViewerError(f"{root}: the dataset has no scenes")
    sid = scene_id or ids[0]
    if sid not in ids:
        raise ViewerError(f"{root}: no scene '{sid}' (scenes: {', '.join(ids[:8])}{' …' if len(ids) > 8 else ''})")
    data = ViewData(f"{root} · {sid}", scene=ds.scene(sid), base_dir=ds.layout.scene(sid).parent)
    try:
        cloud = ds.cloud(sid)
        data.points, data.point_object = cloud.points, np.asarray(cloud.object_index, dtype=int)
    except KinflowError:
        pass
    have = [g for g in ds.grippers if ds.grasps(sid, g) is not None]
    if gripper is not None and gripper not in have:
        raise ViewerError(f"{root}: scene '{sid}' has no grasps for '{gripper}' (grasps for: {', '.join(have) or 'none'})")
    g = gripper or (have[0] if have else None)
    if g is not None:
        data.grasps, data.title = ds.grasps(sid, g), f"{data.title} · {g}"
        data.colourings = _labels(data.grasps)
    return data


def _resolve_logged(p: str, folder: Path) -> Path | None:
    for cand in (Path(p), folder / p, folder.parent / p, folder / Path(p).name):
        if cand.is_file():
            return cand
    return None


def _load_report(folder: Path, grasps: Path | None, scene: Path | None, cloud: Path | None) -> ViewData:
    """An eval report folder: ``<protocol>.npz`` results; grasps and scene from the run log (or given)."""
    ev = _need("kinflow.eval", "kinflow-eval", f"the eval report {folder}")
    given = {"grasps": grasps, "scene": scene}
    if None in given.values():
        from ._runlog import read_run

        logs = sorted(folder.glob("eval-run-*.mcap"))
        config = read_run(logs[-1]).config if logs else {}
        for key in [k for k, v in given.items() if v is None]:
            given[key] = _resolve_logged(config[key], folder) if key in config else None
            if given[key] is None:
                raise ViewerError(f"{folder}: cannot find the report's {key} file "
                                  f"({config.get(key, 'no eval-run run log')}); pass --{key}")
    grasps, scene = given["grasps"], given["scene"]
    data = _load_files(grasps, scene, cloud, f"{folder} (eval report)")
    results = {p: ev.GraspResults.load(folder / f"{p}.npz") for p in MAIN_PROTOCOLS if (folder / f"{p}.npz").is_file()}
    if not results:
        raise ViewerError(f"{folder}: no results (lift.npz, impulse.npz or collision.npz)")
    colours = {int(o): OUTCOME_COLOURS.get(o.name, LABEL_COLOURS[-1]) for o in ev.Outcome}
    names = {int(o): o.name.lower() for o in ev.Outcome}
    for name, r in results.items():
        if len(r) != len(data.grasps):
            raise ViewerError(f"{folder / (name + '.npz')}: {len(r)} results for {len(data.grasps)} grasps in {grasps}")
        data.colourings[name] = Colouring(r.codes.astype(int), colours, names, r.reasons)
    return data


DEMO_KIND = "kinflow-demo"
GUIDANCE_NAMES = {"plain": "no guidance", "guided": "collision-aware and contact guidance"}


def _read_report(folder: Path) -> dict | None:
    """The report.json of a folder as a dict, or None when it is not JSON of an object."""
    import json

    try:
        rep = json.loads((folder / "report.json").read_text())
    except (OSError, ValueError):
        return None
    return rep if isinstance(rep, dict) else None


def _load_demo(folder: Path, rep: dict, grasps: Path | None, gripper: str | None) -> ViewData:
    """A ``kinflow demo`` report folder: the held-out scene, its cloud and one sampled grasp file
    (``--gripper``'s collision-aware one by default; ``--grasps`` picks another), coloured by the
    outcomes stored with it."""
    where = folder / "report.json"
    files, held_out = rep.get("grasp_files"), rep.get("heldout")
    if not isinstance(files, dict) or not files:
        raise ViewerError(f"{where}: field 'grasp_files' missing or empty (a demo report names its sampled grasp files)")
    if not isinstance(held_out, dict) or not {"scene", "cloud"} <= set(held_out):
        raise ViewerError(f"{where}: field 'heldout' must name the held-out 'scene' and 'cloud' files")
    if grasps is None:
        g = gripper or next(iter(files))
        if g not in files:
            raise ViewerError(f"{where}: no sampled grasps for '{g}' (grippers: {', '.join(files)})")
        modes = files[g]
        mode = "guided" if "guided" in modes else next(iter(modes))
        grasps = folder / modes[mode]
    else:
        grasps = grasps if grasps.is_absolute() or grasps.is_file() else folder / grasps
        mode = next((m for fs in files.values() for m, f in fs.items() if (folder / f).resolve() == grasps.resolve()), None)
    scene_path, cloud_path = folder / held_out["scene"], folder / held_out["cloud"]  # relative to the report
    for key, p in (("scene", scene_path), ("cloud", cloud_path)):
        if not p.is_file():
            raise ViewerError(f"{where}: field 'heldout.{key}': {p} not found")
    if not grasps.is_file():
        raise ViewerError(f"{grasps}: grasp file not found")
    data = _load_files(None, scene_path, cloud_path, "")
    data.grasps = GraspSet.load(grasps)
    data.colourings = _labels(data.grasps, need_eval=True)
    data.title = f"{folder} (demo report) · {data.grasps.gripper}" + (f" · {GUIDANCE_NAMES.get(mode, mode)}" if mode else "")
    return data


def load_view(path: str | Path, *, scene: str | Path | None = None, cloud: str | Path | None = None,
              grasps: str | Path | None = None, gripper: str | None = None) -> ViewData:
    """Resolve PATH: a dataset folder (``scene`` = scene id), a ``kinflow demo`` report folder
    (``gripper``, ``grasps``), an eval report folder, a grasp file (``scene`` = scene JSON), a scene
    JSON or a point-cloud NPZ."""
    path = Path(path)
    if path.is_dir():
        if (path / "manifest.json").is_file():
            return _load_dataset(path, None if scene is None else str(scene), gripper)
        rep = _read_report(path) if (path / "report.json").is_file() else None
        if rep is not None and rep.get("kind") == DEMO_KIND:
            return _load_demo(path, rep, None if grasps is None else Path(grasps), gripper)
        if (path / "report.json").is_file() or list(path.glob("*.npz")) and list(path.glob("eval-run-*.mcap")):
            return _load_report(path, None if grasps is None else Path(grasps), None if scene is None else Path(scene),
                                None if cloud is None else Path(cloud))
        raise ViewerError(f"{path}: not a dataset (no manifest.json) nor an eval report (no report.json)")
    if not path.is_file():
        raise ViewerError(f"{path}: no such file or folder")
    scene = None if scene is None else Path(scene)
    cloud = None if cloud is None else Path(cloud)
    if path.suffix == ".json":
        return _load_files(None, path, cloud, str(path))
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                keys = set(z.files)
        except Exception as exc:
            raise ViewerError(f"{path}: not a readable NPZ ({type(exc).__name__}: {exc})") from None
        if "poses" in keys:
            return _load_files(path, scene, cloud, str(path))
        if "points" in keys:
            return _load_files(None, scene, path, str(path))
    raise ViewerError(f"{path}: expected a grasp file (.npz with 'poses'), a cloud (.npz with 'points'), "
                      "a scene (.json), a dataset folder or an eval report folder")


# ------------------------------------------------------------------------------------ geometry
class GripperMesher:
    """One merged triangle mesh of a gripper's collision primitives at DoF vectors, in its base frame."""

    def __init__(self, spec, resolution: int = 8):
        from . import kinematics
        from ._geometry import primitive_mesh

        self.kin = kinematics(spec)
        self.prims = spec.primitives
        self.local, faces, off = [], [], 0
        for p in self.prims:
            v, f = primitive_mesh(p.kind, p.size, None, resolution)
            self.local.append(v.astype(np.float32))
            faces.append(f + off)
            off += len(v)
        self.faces = np.concatenate(faces).astype(np.uint32) if faces else np.zeros((0, 3), np.uint32)
        self.link_idx = np.array([self.kin.link_index(p.link) for p in self.prims], dtype=np.int32)
        self.T_link_geom = np.stack([p.T_link_geom for p in self.prims]) if self.prims else np.zeros((0, 4, 4))

    def link_poses(self, q: np.ndarray) -> np.ndarray:
        """(*b, D) DoF vectors → (*b, L, 4, 4) ``Ts_base_link`` (one jitted FK call; one compile per shape)."""
        import jax

        fk = jax.jit(self.kin.forward)
        return np.asarray(fk(np.asarray(q, dtype=np.float32)), dtype=np.float64)

    def vertices(self, Ts_base_link: np.ndarray) -> np.ndarray:
        """(*b, L, 4, 4) link poses → (*b, V, 3) float32 vertices in the base frame."""
        T = Ts_base_link[..., self.link_idx, :, :] @ self.T_link_geom  # (*b, P, 4, 4)
        out = [np.einsum("...ij,mj->...mi", T[..., k, :3, :3], v) + T[..., k, None, :3, 3]
               for k, v in enumerate(self.local)]
        return np.concatenate(out, axis=-2).astype(np.float32) if out else np.zeros(T.shape[:-3] + (0, 3), np.float32)


def _cylinder(r: float, h: float, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([r * np.cos(a), r * np.sin(a)], -1)
    v = np.concatenate([np.c_[ring, np.full(n, -h)], np.c_[ring, np.full(n, h)], [[0, 0, -h], [0, 0, h]]])
    i = np.arange(n)
    j = (i + 1) % n
    f = np.concatenate([np.c_[i, j, n + j], np.c_[i, n + j, n + i], np.c_[np.full(n, 2 * n), j, i],
                        np.c_[np.full(n, 2 * n + 1), n + i, n + j]])
    return v, f


def object_meshes(obj, base_dir: Path | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Triangle meshes (object frame) of an ObjectSpec: its primitives and readable collision meshes."""
    from ._geometry import primitive_mesh

    out = []
    for g in obj.primitives:
        T = g.pose.matrix()
        if g.kind == "cylinder":
            v, f = _cylinder(*g.size)
            out.append((v @ T[:3, :3].T + T[:3, 3], f))
        else:
            out.append(primitive_mesh(g.kind, g.size, T))
    for ref in obj.collision:
        p = ref.resolve(base_dir)
        try:
            import trimesh

            m = trimesh.load(p, force="mesh")
            out.append((np.asarray(m.vertices) * obj.scale, np.asarray(m.faces)))
        except Exception:  # a missing or unreadable piece is left out of the picture, not an error
            continue
    return out


def _quat(R: np.ndarray) -> np.ndarray:
    from ._so3 import matrix_to_quat_wxyz_np

    return matrix_to_quat_wxyz_np(R)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


# ------------------------------------------------------------------------------------ server
@dataclasses.dataclass(eq=False)
class ViewerHandle:
    """A running viewer: the server, every scene node it created and its GUI controls.

    Attributes:
        server: the ``viser.ViserServer``.
        url: where a browser opens it.
        nodes: scene node name → kind (``point_cloud``, ``mesh``, ``frame``, ``line_segments``).
        handles: scene node name → viser handle.
        gui: control name → viser GUI handle (``grasp`` and ``flow_step`` sliders, ``colour_by``, …).
        n_grasps: grasps drawn (the first ``max_grasps``); ``n_total`` grasps in the file.
        n_steps: flow steps T of the trajectory (0 without one).
    """

    server: Any
    url: str
    data: ViewData
    nodes: dict[str, str] = dataclasses.field(default_factory=dict)
    handles: dict[str, Any] = dataclasses.field(default_factory=dict)
    gui: dict[str, Any] = dataclasses.field(default_factory=dict)
    n_grasps: int = 0
    n_total: int = 0
    n_steps: int = 0
    selected: int = 0
    camera: tuple | None = None  # (position, look_at, radius) the browser starts at
    _mesher: Any = None
    _flow_links: np.ndarray | None = None  # (n, T, L, 4, 4) link poses along each flow path
    _lock: Any = dataclasses.field(default_factory=threading.RLock)  # GUI callbacks run in a thread pool

    def _add(self, name: str, kind: str, handle) -> None:
        self.nodes[name], self.handles[name] = kind, handle

    def grasp_node(self, i: int) -> str:
        return f"/grasps/{i:05d}"

    def select(self, i: int, step: int | None = None) -> None:
        """Show grasp ``i`` highlighted, at flow step ``step`` (moves the sliders, as a user would)."""
        if step is not None and self.n_steps:
            self.gui["flow_step"].value = int(step)
        if "grasp" in self.gui:
            self.gui["grasp"].value = int(i)
        self._show()

    def _show(self, restyle: bool = False) -> None:
        """Redraw after a control changed: the selected grasp, its flow step, visibility and colours."""
        if not self.n_grasps:
            return
        with self._lock:
            self._redraw(restyle)

    def _redraw(self, restyle: bool) -> None:
        old, i = self.selected, int(self.gui["grasp"].value)
        self.selected = i
        if self.n_steps:
            if old != i:
                self._pose(old, self.n_steps - 1)
            self._pose(i, int(self.gui["flow_step"].value))
            path = self.data.grasps.extra["path_poses"][i, :, :3, 3]
            self.handles["/flow/path"].points = np.stack([path[:-1], path[1:]], 1).astype(np.float32)
        show_all = self.gui["show_all"].value
        colouring = self.data.colourings.get(self.gui["colour_by"].value) if "colour_by" in self.gui else None
        for j in range(self.n_grasps) if restyle else {old, i}:
            h = self.handles[self.grasp_node(j)]
            h.visible = show_all or j == i
            if self.nodes[self.grasp_node(j)] == "mesh":
                h.color = colouring.rgb(j) if colouring is not None else PALETTE[0]
                h.opacity = 1.0 if j == i else 0.35
        self.gui["info"].content = self._info(colouring)

    def _pose(self, i: int, k: int) -> None:
        """Put grasp ``i``'s gripper at flow step ``k`` (k = T - 1: the grasp itself)."""
        g, h = self.data.grasps, self.handles[self.grasp_node(i)]
        T = g.extra["path_poses"][i, k]
        h.position, h.wxyz = T[:3, 3], _quat(T[:3, :3])
        if self.nodes[self.grasp_node(i)] == "mesh":
            h.vertices = self._mesher.vertices(self._flow_links[i, k])

    def _info(self, colouring: Colouring | None) -> str:
        g, i = self.data.grasps, self.selected
        lines = [f"**grasp {i}** of {self.n_total} · `{g.gripper}`", f"object: `{g.object_ids[i] or '–'}`"]
        if colouring is not None:
            lines.append(f"{self.gui['colour_by'].value}: **{colouring.names.get(int(colouring.values[i]), '?')}**"
                         + (f" (`{colouring.reasons[i]}`)" if colouring.reasons else ""))
        if g.scores is not None:
            lines.append(f"score: {g.scores[i]:.3f}")
        if self.n_steps:
            k = self.gui["flow_step"].value
            t = g.extra["path_times"][i, k] if "path_times" in g.extra else k / max(self.n_steps - 1, 1)
            lines.append(f"flow step {k} / {self.n_steps - 1} (t = {float(t):.2f})")
        return "  \n".join(lines)

    def stop(self) -> None:
        self.server.stop()

    def wait(self) -> None:
        """Serve until Ctrl-C."""
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()


def _flow_arrays(g: GraspSet) -> int:
    """T of a valid flow trajectory in ``g.extra`` (0 when there is none)."""
    if "path_poses" not in g.extra and "path_dofs" not in g.extra:
        return 0
    P, Q = g.extra.get("path_poses"), g.extra.get("path_dofs")
    n, d = len(g), g.dofs.shape[1]
    if P is None or Q is None or P.ndim != 4 or P.shape[2:] != (4, 4) or Q.shape != (n, P.shape[1], d):
        raise ViewerError(f"grasp file: a flow trajectory needs extra.path_poses (N, T, 4, 4) and extra.path_dofs "
                          f"(N, T, D) = ({n}, T, {d}); got {None if P is None else P.shape} and "
                          f"{None if Q is None else Q.shape}")
    if "path_times" in g.extra and g.extra["path_times"].shape != P.shape[:2]:
        raise ViewerError(f"grasp file: extra.path_times must be (N, T) = {P.shape[:2]}, got {g.extra['path_times'].shape}")
    return P.shape[1]


CAMERA_FOV = 75.0 * np.pi / 180.0  # viser's default vertical field of view
CAMERA_MARGIN = 0.05  # m around the objects: a gripper near them stays in view
CAMERA_DIRECTION = np.array([1.0, -1.0, 0.9]) / np.linalg.norm([1.0, -1.0, 0.9])  # from the target, ≈ 40° up


def frame_camera(data: ViewData) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the browser's camera starts: (position, look_at, radius), looking down at the objects
    (their cloud points, else their poses, else the whole cloud, else the grasps) with a gripper's
    margin around them, so that they fill the view rather than the whole table."""
    on = None
    if data.points is not None and data.point_object is not None:
        on = data.point_object >= 0
    if on is not None and on.any():
        core = data.points[on]
    elif data.scene is not None and data.scene.objects:
        core = np.array([p.pose.matrix()[:3, 3] for p in data.scene.objects])
    elif data.points is not None and len(data.points):
        core = data.points
    elif data.grasps is not None and len(data.grasps):
        core = data.grasps.poses[:, :3, 3]
    else:
        return np.array([0.6, -0.6, 0.5]), np.zeros(3), 0.3
    lo, hi = core.min(axis=0), core.max(axis=0)
    look = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2 + CAMERA_MARGIN
    dist = 1.1 * radius / np.sin(CAMERA_FOV / 2)
    return look + dist * CAMERA_DIRECTION, look, radius


def _build_scene(v: ViewerHandle, data: ViewData) -> None:
    scene = v.server.scene
    if data.points is not None:
        cols = np.tile(np.array(TABLE_COLOUR, np.uint8), (len(data.points), 1))
        if data.point_object is not None:
            on = data.point_object >= 0
            cols[on] = np.array(PALETTE, np.uint8)[data.point_object[on] % len(PALETTE)]
        else:
            z = data.points[:, 2]
            s = (z - z.min()) / max(float(np.ptp(z)), 1e-9)
            cols = (np.array(PALETTE[0]) * (1 - s[:, None]) + np.array(PALETTE[1]) * s[:, None]).astype(np.uint8)
        v._add("/cloud", "point_cloud", scene.add_point_cloud("/cloud", data.points, cols, point_size=0.003))
    if data.scene is not None:
        if data.scene.table is not None:
            t = data.scene.table
            Tt = np.eye(4)
            Tt[2, 3] = t.height - t.half_extents[2]
            from ._geometry import primitive_mesh

            vt, ft = primitive_mesh("box", t.half_extents, Tt)
            v._add("/scene/table", "mesh", scene.add_mesh_simple("/scene/table", vt.astype(np.float32), ft,
                                                                 color=TABLE_COLOUR, opacity=0.5))
        for k, placed in enumerate(data.scene.objects):
            meshes = object_meshes(placed.object, data.base_dir)
            if not meshes:
                continue
            offs = np.cumsum([0] + [len(m[0]) for m in meshes[:-1]])
            vo = np.concatenate([m[0] for m in meshes]).astype(np.float32)
            fo = np.concatenate([m[1] + o for m, o in zip(meshes, offs)])
            name = f"/scene/objects/{k:03d}_{_safe(placed.object.id)}"
            T = placed.pose.matrix()
            v._add(name, "mesh", scene.add_mesh_simple(name, vo, fo, color=PALETTE[k % len(PALETTE)], opacity=0.6,
                                                       position=T[:3, 3], wxyz=_quat(T[:3, :3])))


def _build_grasps(v: ViewerHandle, data: ViewData, max_grasps: int) -> None:
    from . import registry

    g = data.grasps
    spec = registry.get(g.gripper)
    g.check_gripper(spec)
    v.n_total, v.n_grasps = len(g), min(len(g), max_grasps)
    v.n_steps = _flow_arrays(g)
    v._mesher = GripperMesher(spec)
    n, q = v.n_grasps, g.dofs[: v.n_grasps]
    if v.n_steps:  # the grasps and every step of their paths in one FK call
        q = np.concatenate([q, g.extra["path_dofs"][:n].reshape(n * v.n_steps, g.dofs.shape[1])])
    Ts = v._mesher.link_poses(q)
    v._flow_links = Ts[n:].reshape((n, v.n_steps) + Ts.shape[1:]) if v.n_steps else None
    base_vertices = v._mesher.vertices(Ts[:n])
    scene, gui = v.server.scene, v.server.gui
    for i in range(v.n_grasps):
        name, T = v.grasp_node(i), g.poses[i]
        pose = {"position": T[:3, 3], "wxyz": _quat(T[:3, :3])}
        if len(v._mesher.faces):
            v._add(name, "mesh", scene.add_mesh_simple(name, base_vertices[i], v._mesher.faces, **pose))
        else:  # a gripper without collision primitives: its base frame
            v._add(name, "frame", scene.add_frame(name, axes_length=0.05, axes_radius=0.003, **pose))
    if v.n_steps and v.n_grasps:
        v._add("/flow/path", "line_segments", scene.add_line_segments(
            "/flow/path", np.zeros((v.n_steps - 1, 2, 3), np.float32), (31, 119, 180), thickness=0.002))
    if not v.n_grasps:
        return
    with gui.add_folder(f"grasps ({v.n_grasps} of {v.n_total} shown)"):
        v.gui["grasp"] = gui.add_slider("grasp", min=0, max=max(v.n_grasps - 1, 0), step=1, initial_value=0,
                                        disabled=v.n_grasps == 1)
        if v.n_steps:
            v.gui["flow_step"] = gui.add_slider("flow step", min=0, max=v.n_steps - 1, step=1,
                                                initial_value=v.n_steps - 1)
        v.gui["show_all"] = gui.add_checkbox("show all grasps", True)
        if data.colourings:
            options = list(data.colourings)
            main = next((p for p in MAIN_PROTOCOLS if p in options), options[0])
            v.gui["colour_by"] = gui.add_dropdown("colour by", options, initial_value=main)
            v.gui["colour_by"].on_update(lambda _: v._show(restyle=True))
        v.gui["info"] = gui.add_markdown("")
    v.gui["grasp"].on_update(lambda _: v._show())
    v.gui["show_all"].on_update(lambda _: v._show(restyle=True))
    if v.n_steps:
        v.gui["flow_step"].on_update(lambda _: v._show())


def legend(data: ViewData) -> str:
    """Markdown: the colour of each category of every colouring."""
    rows = []
    for name, c in data.colourings.items():
        present = sorted({int(x) for x in c.values})
        rows.append(f"**{name}**: " + ", ".join(f"{c.names.get(k, k)} {sum(c.values == k)}" for k in present))
    return "  \n".join(rows)


def view(path: str | Path, *, scene=None, cloud=None, grasps=None, gripper: str | None = None, max_grasps: int = 100,
         host: str = "127.0.0.1", port: int = 8080) -> ViewerHandle:
    """Load PATH (see :func:`load_view`) and serve it; returns at once with the running viewer.

    Args:
        max_grasps: grasps drawn (the first ones of the file); the slider runs over them.
        host, port: where the server listens (viser moves to the next free port if taken).
    Returns:
        The :class:`ViewerHandle`; ``stop()`` it, or ``wait()`` for Ctrl-C.
    """
    if max_grasps < 0:
        raise ViewerError(f"--max-grasps {max_grasps}: expected ≥ 0")
    data = load_view(path, scene=scene, cloud=cloud, grasps=grasps, gripper=gripper)
    import viser

    server = viser.ViserServer(host=host, port=port, label=f"kinflow · {data.title}", verbose=False)
    try:
        server.scene.set_up_direction("+z")
        shown = "localhost" if host in ("0.0.0.0", "127.0.0.1", "") else host
        v = ViewerHandle(server, f"http://{shown}:{server.get_port()}", data)
        v.camera = frame_camera(data)
        server.initial_camera.position, server.initial_camera.look_at = v.camera[0], v.camera[1]
        server.initial_camera.up = (0.0, 0.0, 1.0)
        _build_scene(v, data)
        if data.grasps is not None:
            _build_grasps(v, data, max_grasps)
        if data.colourings:
            server.gui.add_markdown(legend(data))
        v._show(restyle=True)
    except BaseException:
        server.stop()
        raise
    return v

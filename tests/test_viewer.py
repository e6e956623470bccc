"""``kinflow view``: the viser scene served for a grasp file, a dataset scene and an eval report."""

from __future__ import annotations

import json
import socket
import sys
import urllib.request

import numpy as np
import pytest
from kinflow.core import (
    GraspSet,
    ObjectSpec,
    PlacedObject,
    Pose,
    PrimitiveGeom,
    SceneSpec,
    TableSpec,
    kinematics,
    registry,
    write_manifest,
)
from kinflow.core._geometry import gripper_meshes
from kinflow.core._viewer import LABEL_COLOURS, OUTCOME_COLOURS, ViewerError, view
from kinflow.core.cli import main

N, T = 5, 4
LABELS = [1, 0, 1, -1, 0]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scene() -> SceneSpec:
    box = ObjectSpec(id="box", primitives=[PrimitiveGeom(kind="box", size=(0.05, 0.025, 0.05))], mass=0.2)
    can = ObjectSpec(id="ycb/can", primitives=[PrimitiveGeom(kind="cylinder", size=(0.03, 0.05))], mass=0.2)
    return SceneSpec(id="two", table=TableSpec(), objects=[PlacedObject(object=box, pose=Pose(pos=(0, 0, 0.05))),
                                                           PlacedObject(object=can, pose=Pose(pos=(0.2, 0, 0.05)))])


def grasps(flow: bool = True) -> GraspSet:
    """Franka grasps in a row above the box; with a flow path descending 0.3 m onto each grasp."""
    P = np.tile(np.diag([1.0, -1.0, -1.0, 1.0]), (N, 1, 1))
    P[:, :3, 3] = np.c_[np.arange(N) * 0.05, np.zeros(N), np.full(N, 0.2)]
    dofs = np.linspace(0.0, 0.04, N)[:, None]
    extra = {}
    if flow:
        path = np.repeat(P[:, None], T, axis=1)
        path[:, :, 2, 3] += np.linspace(0.3, 0.0, T)
        extra = {"path_poses": path, "path_dofs": np.repeat(np.full((N, 1), 0.04)[:, None], T, axis=1)}
        extra["path_dofs"][:, -1] = dofs
    return GraspSet("franka", P, dofs, ["box"] * N, labels=LABELS, extra=extra)


@pytest.fixture
def files(tmp_path):
    g = grasps().save(tmp_path / "grasps.npz")
    s = scene().save(tmp_path / "scene.json")
    c = tmp_path / "cloud.npz"
    pts = np.random.default_rng(0).uniform(-0.1, 0.1, (200, 3)).astype(np.float32)
    np.savez(c, points=pts, normals=np.tile([0, 0, 1.0], (200, 1)), object_index=np.repeat([-1, 0, 1, 1], 50))
    return g, s, c


@pytest.fixture
def open_view():
    opened = []

    def _open(*args, **kw):
        v = view(*args, port=free_port(), **kw)
        opened.append(v)
        return v

    yield _open
    for v in opened:
        v.stop()


def test_grasp_file_scene(files, open_view):
    g, s, c = files
    v = open_view(g, scene=s, cloud=c)
    names = set(v.nodes)
    grasp_nodes = sorted(n for n in names if n.startswith("/grasps/"))
    assert grasp_nodes == [f"/grasps/{i:05d}" for i in range(N)]
    assert {"/cloud", "/scene/table", "/scene/objects/000_box", "/scene/objects/001_ycb_can", "/flow/path"} <= names
    assert len(names) == N + 5
    assert {v.nodes[n] for n in grasp_nodes} == {"mesh"} and v.nodes["/cloud"] == "point_cloud"
    # the server's own scene tree holds every node the viewer reports
    served = getattr(v.server.scene, "_handle_from_node_name", None)
    if served is not None:
        assert names <= set(served)
    assert v.handles["/cloud"].points.shape == (200, 3)
    with urllib.request.urlopen(v.url, timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read(2000).lower()

    slider, flow = v.gui["grasp"], v.gui["flow_step"]
    assert (slider.min, slider.max, slider.step, slider.value) == (0, N - 1, 1, 0)
    assert (flow.min, flow.max, flow.step, flow.value) == (0, T - 1, 1, T - 1)
    assert (v.n_grasps, v.n_total, v.n_steps) == (N, N, T)
    assert v.gui["colour_by"].value == "labels"
    for i, lab in enumerate(LABELS):
        assert tuple(v.handles[f"/grasps/{i:05d}"].color) == LABEL_COLOURS[lab]

    # vertices = the primitives at the grasp's DoFs through the FK, in the base frame; pose = T_scene_base
    spec = registry.get("franka")
    kin = kinematics(spec)
    g2 = GraspSet.load(g)
    Ts = np.asarray(kin.forward(g2.dofs[2].astype(np.float32)), dtype=float)
    ref = np.concatenate([m[1] for m in gripper_meshes(spec, Ts, kin.link_names)])
    h2 = v.handles["/grasps/00002"]
    np.testing.assert_allclose(h2.vertices, ref, atol=1e-5)
    np.testing.assert_allclose(h2.position, g2.poses[2, :3, 3], atol=1e-6)

    # the sliders: grasp 2 selected, then back along the flow to the prior
    v.select(2, step=0)
    assert v.gui["grasp"].value == 2 and v.gui["flow_step"].value == 0
    np.testing.assert_allclose(h2.position, g2.extra["path_poses"][2, 0, :3, 3], atol=1e-6)
    assert v.handles["/flow/path"].points.shape == (T - 1, 2, 3)
    assert h2.opacity == 1.0 and v.handles["/grasps/00000"].opacity < 1.0
    assert "grasp 2" in v.gui["info"].content and "flow step 0" in v.gui["info"].content
    v.gui["grasp"].value = 3  # as a user moving the slider: grasp 2 goes back to its grasp pose
    np.testing.assert_allclose(h2.position, g2.poses[2, :3, 3], atol=1e-6)
    np.testing.assert_allclose(v.handles["/grasps/00003"].position, g2.extra["path_poses"][3, 0, :3, 3], atol=1e-6)
    v.gui["show_all"].value = False
    assert [v.handles[n].visible for n in grasp_nodes] == [i == 3 for i in range(N)]


def test_max_grasps_and_no_flow(tmp_path, open_view):
    g = grasps(flow=False).save(tmp_path / "g.npz")
    v = open_view(g, max_grasps=2)
    assert sorted(n for n in v.nodes if n.startswith("/grasps/")) == ["/grasps/00000", "/grasps/00001"]
    assert "/flow/path" not in v.nodes and "flow_step" not in v.gui and "/cloud" not in v.nodes
    assert (v.gui["grasp"].max, v.n_grasps, v.n_total, v.n_steps) == (1, 2, N, 0)


def test_dataset_scene(tmp_path, files, open_view):
    c = files[2]
    root = tmp_path / "data"
    (root / "scenes").mkdir(parents=True)
    (root / "grasps" / "two").mkdir(parents=True)
    scene().save(root / "scenes" / "two.json")
    (root / "scenes" / "two.cloud.npz").write_bytes(c.read_bytes())
    grasps(flow=False).save(root / "grasps" / "two" / "franka.npz")
    write_manifest(root, config={}, grippers={"franka": "1"}, test_fraction=0.5)
    v = open_view(root, scene="two")
    assert sum(n.startswith("/grasps/") for n in v.nodes) == N and "/cloud" in v.nodes
    assert "/scene/objects/000_box" in v.nodes and "franka" in v.data.title
    with pytest.raises(ViewerError, match="no scene 'nope'"):
        view(root, scene="nope", port=free_port())


def test_eval_report(tmp_path, files, open_view):
    pytest.importorskip("kinflow.eval")
    from kinflow.core import RunLog
    from kinflow.eval import GraspResults, Outcome, write_report

    g, s, _ = files
    spec = registry.get("franka")
    codes = {"collision": [0, 0, 1, 0, 0], "lift": [0, 4, 1, 2, 0]}
    res = {p: GraspResults(p, "franka", c, [0] * N, ["r"]) for p, c in codes.items()}
    out = tmp_path / "report"
    write_report(out, res, spec, GraspSet.load(g), n_renders=0)
    with RunLog.create(out, command="eval-run", config={"grasps": str(g), "scene": str(s)}):
        pass
    v = open_view(out)
    assert v.gui["colour_by"].value == "lift" and set(v.data.colourings) == {"labels", "collision", "lift"}
    want = [OUTCOME_COLOURS[Outcome(c).name] for c in codes["lift"]]
    assert [tuple(v.handles[f"/grasps/{i:05d}"].color) for i in range(N)] == want
    v.gui["colour_by"].value = "collision"
    assert tuple(v.handles["/grasps/00002"].color) == OUTCOME_COLOURS["COLLISION"]
    assert "/scene/table" in v.nodes


def demo_report(root, cloud):
    """A ``kinflow demo``-style report folder: held-out scene beside it, two sampled Franka sets with
    their verdicts (extra.outcome_*, extra.reason_*) and flow paths ending at t = 0.99."""
    report, held = root / "report", root / "heldout"
    report.mkdir(parents=True)
    held.mkdir()
    scene().save(held / "heldout.json")
    (held / "heldout.cloud.npz").write_bytes(cloud.read_bytes())
    times = np.tile([0.0, 1 / 3, 2 / 3, 0.99], (N, 1))
    for mode, lift in (("guided", DEMO_LIFT), ("plain", [1, 1, 1, 1, 2])):
        g = grasps()
        reasons = ["held" if c == 0 else f"code_{c}" for c in lift]
        extra = {**g.extra, "path_times": times, "outcome_lift": np.array(lift, np.int8), "reason_lift": np.array(reasons),
                 "outcome_collision": np.array([int(c == 1) for c in lift], np.int8)}
        GraspSet("franka", g.poses, g.dofs, g.object_ids, [int(c == 0) for c in lift], extra=extra).save(
            report / f"franka-{mode}.npz")
    rep = {"kind": "kinflow-demo", "heldout": {"scene": "../heldout/heldout.json", "cloud": "../heldout/heldout.cloud.npz"},
           "grasp_files": {"franka": {"plain": "franka-plain.npz", "guided": "franka-guided.npz"}}}
    (report / "report.json").write_text(json.dumps(rep))
    return report


DEMO_LIFT = [0, 3, 0, 1, 4]  # held, lost contact, held, collision, dropped


def _frames_the_objects(v):
    """The browser starts looking at the objects from above the table, close enough that they fill
    the view (not the whole table): every object point lies inside the view cone, and their
    bounding sphere takes at least a third of the view's height."""
    from kinflow.core._viewer import CAMERA_FOV

    pos, look, radius = v.camera
    np.testing.assert_allclose(v.server.initial_camera.position, pos)
    np.testing.assert_allclose(v.server.initial_camera.look_at, look)
    pts = v.data.points[v.data.point_object >= 0]
    assert np.linalg.norm(pts.mean(axis=0) - look) < radius
    axis = (look - pos) / np.linalg.norm(look - pos)
    rel = pts - pos
    angle = np.arccos(np.clip(rel @ axis / np.linalg.norm(rel, axis=1), -1, 1))
    assert angle.max() < CAMERA_FOV / 2, "an object point lies outside the view"
    assert pos[2] > look[2] + 0.2 * np.linalg.norm(pos - look), "the camera does not look down at the table"
    half = np.linalg.norm(pos - look) * np.tan(CAMERA_FOV / 2)
    extent = np.linalg.norm(np.ptp(pts, axis=0)) / 2  # the objects' bounding sphere
    assert extent / half > 1 / 3, f"the objects take {extent / half:.0%} of the view's half-height"
    table = v.data.scene.table.half_extents[0]
    assert half < table, "the view is framed on the whole table, not the objects"


def test_demo_report(tmp_path, files, open_view):
    pytest.importorskip("kinflow.eval")
    from kinflow.eval import Outcome

    report = demo_report(tmp_path / "demo", files[2])
    v = open_view(report)
    names = set(v.nodes)
    assert sorted(n for n in names if n.startswith("/grasps/")) == [f"/grasps/{i:05d}" for i in range(N)]
    assert {"/cloud", "/scene/table", "/scene/objects/000_box", "/scene/objects/001_ycb_can", "/flow/path"} <= names
    assert len(names) == N + 5 and v.handles["/cloud"].points.shape == (200, 3)
    assert (v.n_grasps, v.n_steps) == (N, T) and "collision-aware and contact guidance" in v.data.title
    assert v.gui["colour_by"].value == "lift" and set(v.data.colourings) == {"labels", "lift", "collision"}
    assert [tuple(v.handles[f"/grasps/{i:05d}"].color) for i in range(N)] == [
        OUTCOME_COLOURS[Outcome(c).name] for c in DEMO_LIFT]
    assert "t = 0.99" in v.gui["info"].content  # the sampler's last step, not 1
    _frames_the_objects(v)
    v.select(1, step=1)
    assert "t = 0.33" in v.gui["info"].content and "lost_contact" in v.gui["info"].content
    v.gui["colour_by"].value = "labels"
    assert tuple(v.handles["/grasps/00002"].color) == LABEL_COLOURS[1]
    assert tuple(v.handles["/grasps/00004"].color) == LABEL_COLOURS[0]

    plain = open_view(report, grasps="franka-plain.npz")
    assert "no guidance" in plain.data.title
    assert tuple(plain.handles["/grasps/00000"].color) == OUTCOME_COLOURS["COLLISION"]
    with pytest.raises(ViewerError, match="no sampled grasps for 'dexee' \\(grippers: franka\\)"):
        view(report, gripper="dexee", port=free_port())
    (tmp_path / "demo" / "heldout" / "heldout.cloud.npz").unlink()
    with pytest.raises(ViewerError, match="report.json: field 'heldout.cloud'"):
        view(report, port=free_port())


def test_errors(tmp_path, files, monkeypatch):
    bad = grasps()
    bad.extra["path_dofs"] = bad.extra["path_dofs"][:, :2]
    bad.save(tmp_path / "bad.npz")
    with pytest.raises(ViewerError, match=r"extra.path_dofs \(N, T, D\)"):
        view(tmp_path / "bad.npz", port=free_port())
    with pytest.raises(ViewerError, match="not a dataset"):
        view(tmp_path, port=free_port())
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "report.json").write_text("{}")
    monkeypatch.setitem(sys.modules, "kinflow.eval", None)  # as if kinflow-eval were not installed
    with pytest.raises(ViewerError, match="needs kinflow-eval"):
        view(tmp_path / "r", port=free_port())


def test_cli_no_block(files, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    g, s, c = files
    with pytest.raises(SystemExit) as e:
        main(["view", str(g), "--scene", str(s), "--cloud", str(c), "--port", str(free_port()), "--no-block"])
    out = " ".join(capsys.readouterr().out.split())  # rich wraps long lines
    assert e.value.code in (0, None), out
    assert f"{N} of {N} grasps, {T} flow steps" in out and "viewer at http://localhost:" in out

"""The demo's data stage tops a gripper up with extra scenes until it has enough held grasps, or says
which gripper it could not; NJD is reported only where it is defined."""

from __future__ import annotations

import json

import numpy as np
import pytest
from kinflow.core import GraspSet, registry
from kinflow.core._dataset import Layout
from rich.console import Console

import kinflow.datagen
from kinflow.datagen import DatagenError
from kinflow.pipeline._demo import DemoConfig, _njd
from kinflow.pipeline._demo_data import build_data


class NullLog:
    def __init__(self):
        self.events = []

    def event(self, kind, message="", **fields):
        self.events.append((kind, message, fields))

    def log_metrics(self, step, **values):
        pass


@pytest.fixture
def fake_units(monkeypatch):
    """run_units without the simulator: each object is stable for every gripper, each scene unit
    holds HELD[gripper] grasps. Records (gripper, scene ids) of every call."""
    calls = []

    def run_units(root, scenes, grippers, cfg, *, base_dir=None, on_unit=None, map_fn=None):
        lay = Layout(root)
        calls.append((tuple(grippers), [s.id for s in scenes]))
        if not STABLE:  # the first scene's first object is the only one with stable grasps
            STABLE.add(scenes[0].objects[0].object.id)
        for g in grippers:
            spec = registry.get(g)
            for s in scenes:
                for p in s.objects:
                    f = lay.object_grasps(p.object.id, g)
                    f.parent.mkdir(parents=True, exist_ok=True)
                    f.with_suffix(".json").write_text(json.dumps({"impulse_stable": int(p.object.id in STABLE)}))
                    GraspSet(g, np.zeros((0, 4, 4)), np.zeros((0, spec.n_dofs))).save(f)
                lay.yields(s.id, g).parent.mkdir(parents=True, exist_ok=True)
                lay.yields(s.id, g).write_text(json.dumps({"held": HELD[g]}))
                GraspSet(g, np.zeros((0, 4, 4)), np.zeros((0, spec.n_dofs)), scene_id=s.id).save(lay.grasps(s.id, g))

    monkeypatch.setattr(kinflow.datagen, "run_units", run_units)
    return calls


HELD = {"franka": 2, "dexee": 0}
STABLE: set[str] = set()
SMALL = dict(scenes=1, points=256, resolution=96, min_held=3, max_extra_scenes=4, topup_batch=2, model="tiny")


def test_a_short_gripper_gets_extra_scenes_then_a_clear_error(tmp_path, fake_units):
    STABLE.clear()
    cfg = DemoConfig(grippers=("franka", "dexee"), **SMALL)
    log = NullLog()
    with pytest.raises(DatagenError, match=r"gripper 'dexee': 0 held grasps after 1 scenes and 4 extra ones; "
                                           r"the demo trains on at least 3"):
        build_data(tmp_path / "data", cfg, log, Console(quiet=True))
    first, *extra = fake_units
    assert first == (("franka", "dexee"), ["scene_000000"])
    # franka: 2 held < 3 → one batch of two extra scenes (6 held), then no more
    assert [c for c in extra if c[0] == ("franka",)] == [(("franka",), ["extra_franka_0000", "extra_franka_0001"])]
    # dexee: batches until its bound of 4, only its own units on them
    assert [c for c in extra if c[0] == ("dexee",)] == [(("dexee",), ["extra_dexee_0000", "extra_dexee_0001"]),
                                                       (("dexee",), ["extra_dexee_0002", "extra_dexee_0003"])]
    # extra scenes are made of the objects with impulse-stable grasps
    lay = Layout(tmp_path / "data")
    for sid in ("extra_franka_0000", "extra_franka_0001", "extra_dexee_0000", "extra_dexee_0003"):
        assert {p["object"]["id"] for p in json.loads(lay.scene(sid).read_text())["objects"]} == STABLE, sid
    assert [f["gripper"] for k, _, f in log.events if k == "top-up"] == ["franka", "dexee", "dexee"]


def test_enough_held_grasps_need_no_extra_scenes(tmp_path, fake_units):
    cfg = DemoConfig(grippers=("franka",), **{**SMALL, "min_held": 2})
    data = build_data(tmp_path / "data", cfg, NullLog(), Console(quiet=True))
    assert data == {"scenes": ["scene_000000"], "extra_scenes": {"franka": 0}, "held": {"franka": 2}}
    assert len(fake_units) == 1
    manifest = json.loads((tmp_path / "data" / "manifest.json").read_text())
    assert [e["id"] for e in manifest["scenes"]] == ["scene_000000"]


def test_njd_needs_two_held_grasps():
    spec = registry.get("dexee")
    rng = np.random.default_rng(0)
    q = rng.uniform(spec.lower, spec.upper, (4, spec.n_dofs))
    assert _njd(spec, q, np.array([True, False, False, False])) is None
    assert _njd(spec, q, np.zeros(4, bool)) is None
    v = _njd(spec, q, np.array([True, True, False, False]))
    assert isinstance(v, float) and 0.0 < v <= 1.0
    u = 2 * (q[:2] - spec.lower) / (spec.upper - spec.lower) - 1
    assert v == pytest.approx(float(np.mean(np.std(u, axis=0))))


def test_the_gpu_demo_judges_with_mujoco_warp_where_installed(monkeypatch):
    """MuJoCo Warp simulates the CPU judge's own model, so a GPU run labels as the CPU would; MJX
    only where Warp is missing."""
    import importlib.util

    cpu, gpu = DemoConfig.for_device("cpu"), DemoConfig.for_device("gpu")
    assert cpu.backend == "cpu"
    assert gpu.backend == ("warp" if importlib.util.find_spec("warp") else "mjx")
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "warp" else real(name, *a))
    assert gpu.backend == "mjx"


def test_the_short_training_fine_tunes_the_installed_model_of_the_same_network():
    """The demo's network is the shipped model's (small, 2,048 points): training starts from it
    (grippers it lacks start fresh); another size, or --from-scratch, starts from random weights."""
    pytest.importorskip("kinflow.models")
    from kinflow.core.train import load_model

    from kinflow.pipeline._demo import starting_weights

    m = starting_weights(DemoConfig.for_device("cpu"))
    assert m is not None and m.name == "jaws-small" and "franka" in m.grippers
    _, tcfg, _ = load_model(m.path)
    assert tcfg.model == DemoConfig.for_device("cpu").flownet()
    assert starting_weights(DemoConfig.for_device("cpu", points=768)) is None
    assert starting_weights(DemoConfig.for_device("cpu", from_scratch=True)) is None
    assert starting_weights(DemoConfig.for_device("cpu", model="tiny")) is None

"""``kinflow benchmark``: the paper's protocol for a checkpoint over a dataset's scenes."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
from kinflow_testing import run_cli, toy_dataset

from kinflow.core.model import FlowNetConfig
from kinflow.core.train import TrainConfig, train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("bench")
    toy = toy_dataset(root / "data", n_grasps=32, n_points=256, n_scenes=2)
    # the smallest network (one pyramid stage, no message passing): the protocol is under test, not the model
    small = FlowNetConfig.tiny(n_points=256, stage_points=(16,), stage_channels=(4,), stage_layers=(1,), kin_layers=0,
                               head_layers=0, readout_blocks=1)
    cfg = TrainConfig(dataset=str(toy), out=str(root / "run"), model=small,
                      grasps_per_scene=8, steps=2, checkpoint_every=2, seed=0)
    return toy, train(cfg)["checkpoint"], root


def test_benchmark_refuses_a_gripper_the_model_lacks(trained):
    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, root = trained
    with pytest.raises(ValueError, match="the model has no \\['shadow'\\]"):
        run_benchmark(ckpt, toy, root / "out2", grippers=["shadow"], split=None, quick=True)


def test_model_presets():
    small = FlowNetConfig.small()
    assert small.n_points >= 2048 and small.stage_points[0] >= 512
    cfg = TrainConfig(dataset="d", model="small")
    assert cfg.model == small
    assert TrainConfig(dataset="d", model={"preset": "small", "channels": 32}).model.channels == 32
    with pytest.raises(ValueError, match="unknown model preset 'huge'"):
        TrainConfig(dataset="d", model="huge")
    assert np.all(np.diff((small.n_points, *small.stage_points)) < 0)


def test_benchmark_cli_writes_the_table(trained, tmp_path, capsys, monkeypatch):
    toy, ckpt, _ = trained
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    monkeypatch.setenv("COLUMNS", "200")
    base = ["benchmark", "--checkpoint", ckpt, "--data", toy]
    code, out, err = run_cli(capsys, *base, "--split", "test", "-o", tmp_path / "bench", "--quick", "--target", "4",
                             "--batch", "8", "--rounds", "1")
    # the toy dataset holds no test scenes: one clear line, exit 2
    assert code == 2 and "no scenes in split 'test'" in err + out, out[-2000:] + err[-2000:]
    code, out, err = run_cli(capsys, *base, "-o", tmp_path / "bad", "--contact-radius", "0")
    assert code == 2 and "--contact-radius" in err + out and "above 0" in err + out, out[-2000:] + err[-2000:]
    assert not (tmp_path / "bad").exists()  # refused before anything is written
    code, out, err = run_cli(capsys, *base, "--split", "all", "-o", tmp_path / "bench", "--quick", "--target", "4",
                             "--batch", "8", "--rounds", "1", "--scenes", "2", "--steps", "4", "--method", "heun",
                             "--guidance", "1.5", "--min-occupancy", "1", "--gripper", "franka", "--no-collision-guidance",
                             "--no-contact-guidance", "--all-scenes", "--contact-min", "10", "--contact-radius", "0.005",
                             "--contact-lr", "0.01", "--collision-lr", "0.002", "--collision-rot-lr", "0.02",
                             "--collision-joint-lr", "0.1", "--collision-iters", "10")
    assert code == 0, out[-2000:] + err[-2000:]
    assert "| franka | 2 |" in out and (tmp_path / "bench" / "benchmark.md").is_file()
    assert list((tmp_path / "runs").glob("benchmark-*.mcap"))
    rep = json.loads((tmp_path / "bench" / "benchmark.json").read_text())
    r = rep["grippers"]["franka"]
    rows = [s for s in rep["scenes"] if s["gripper"] == "franka"]
    assert len(rows) == 2 == r["scenes"] and rep["protocol"] == "quick"
    md = (tmp_path / "bench" / "benchmark.md").read_text()
    assert rep["sampler"] == {"steps": 4, "method": "heun", "guidance": 1.5, "contact_guidance": False,
                              "min_occupancy": 1, "collision_guidance": False, "contact_min": 10,
                              "contact_radius": 0.005, "contact_lr": 0.01, "collision_lr": 0.002,
                              "collision_rot_lr": 0.02, "collision_joint_lr": 0.1, "collision_iters": 10} \
        and "4 heun steps with guidance 1.5; lift-tested only where at least 1 cloud points" in md \
        and "no collision-aware guidance (the collision check alone filters); no contact guidance" in md \
        and "collision_guidance" not in r and "collision guidance step" not in md  # its steps matter only when on
    for s in rows:  # one round of 8, the first 4 collision-free ones with a point in their closing region lift-tested
        assert s["sampled"] == 8 and s["lift_tested"] == min(4, s["collision_free"] - s["empty_closing"])
        assert s["held"] <= s["lift_tested"]
        # every lift-tested grasp has one judge's reason; "held" counts the held ones
        assert sum(s["lift_outcomes"].values()) == s["lift_tested"] and s["lift_outcomes"].get("held", 0) == s["held"]
    assert r["lift_outcomes"] == dict(sum((Counter(s["lift_outcomes"]) for s in rows), Counter()))
    lost = r["lift_tested"] - r["held"]
    from kinflow.eval import top_reasons

    if lost:  # the table names where the others went
        reason, n = top_reasons(r["lift_outcomes"])[0]
        assert f"- franka: {reason} {n}" in md
    else:
        assert "Where the lift-tested grasps were lost" not in md
    assert r["empty_closing"] == sum(s["empty_closing"] for s in rows)
    assert r["lift_tested"] == sum(s["lift_tested"] for s in rows) and r["held"] == sum(s["held"] for s in rows)
    assert r["sampled"] == 16
    if r["lift_tested"]:
        assert r["success_rate"] == pytest.approx(r["held"] / r["lift_tested"])
        lo, hi = r["success_ci95"]
        assert lo <= r["success_rate"] <= hi
    assert r["collision_rate"] == pytest.approx(1 - sum(s["collision_free"] for s in rows) / r["sampled"])
    assert r["raw_rate"] == pytest.approx(r["held"] / r["sampled"])


def test_scenes_without_a_grasp_in_the_data_are_left_out(trained, tmp_path):
    """As the paper's test set holds graspable objects only: a scene whose data holds no grasp for
    the gripper is skipped and counted, unless all_scenes."""
    import shutil

    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, _ = trained
    data = tmp_path / "data"
    shutil.copytree(toy, data)
    m = json.loads((data / "manifest.json").read_text())
    m["yields"]["scene_000001/franka"]["held"] = 0
    (data / "manifest.json").write_text(json.dumps(m))
    kw = dict(split=None, quick=True, target=2, batch=4, max_rounds=1)
    rep = run_benchmark(ckpt, data, tmp_path / "b1", **kw)
    assert rep["grippers"]["franka"]["scenes"] == 1 and rep["grippers"]["franka"]["ungraspable_skipped"] == 1
    assert [s["scene"] for s in rep["scenes"]] == ["scene_000000"]
    assert "| franka | 1 (+1 ungraspable) |" in (tmp_path / "b1" / "benchmark.md").read_text()
    rep = run_benchmark(ckpt, data, tmp_path / "b2", all_scenes=True, **kw)
    assert rep["grippers"]["franka"]["scenes"] == 2
    # with `scenes`, an ungraspable scene passed over before the last evaluated one is counted
    m["yields"]["scene_000001/franka"]["held"], m["yields"]["scene_000000/franka"]["held"] = 5, 0
    (data / "manifest.json").write_text(json.dumps(m))
    assert run_benchmark(ckpt, data, tmp_path / "b3", scenes=1, **kw)["grippers"]["franka"]["ungraspable_skipped"] == 1


def test_min_occupancy_lift_tests_only_grasps_that_close_on_the_cloud(trained, tmp_path):
    """With min_occupancy, a collision-free grasp is lift-tested only when its closing region holds
    that many cloud points; the ones dropped are counted, and none is dropped with the filter off."""
    from kinflow.core import Dataset, GraspSet
    from kinflow.core.train import closing_occupancy
    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, _ = trained
    ds = Dataset(toy)
    kw = dict(split=None, quick=True, target=4, batch=8, max_rounds=1)
    off = run_benchmark(ckpt, toy, tmp_path / "off", **kw)
    assert off["sampler"]["min_occupancy"] == 0 and off["grippers"]["franka"]["empty_closing"] == 0
    on = run_benchmark(ckpt, toy, tmp_path / "on", min_occupancy=1, grasps_dir=tmp_path / "g", **kw)
    for s in on["scenes"]:
        f = tmp_path / "g" / f"franka-{s['scene']}.npz"
        if s["lift_tested"]:
            gs = GraspSet.load(f)
            table = ds.scene(s["scene"]).table
            occ = closing_occupancy(gs, ds.cloud(s["scene"]).points, table_height=table.height if table else None)
            assert (occ >= 1).all() and len(gs) == s["lift_tested"]
    never = run_benchmark(ckpt, toy, tmp_path / "never", min_occupancy=10**6, **kw)
    assert never["grippers"]["franka"]["lift_tested"] == 0
    assert never["grippers"]["franka"]["empty_closing"] == sum(s["collision_free"] for s in never["scenes"])
    with pytest.raises(ValueError, match="min_occupancy must be at least 0"):
        run_benchmark(ckpt, toy, tmp_path / "bad", min_occupancy=-1, **kw)


def test_collision_and_contact_guidance_can_be_turned_off(trained, tmp_path, monkeypatch):
    """The reference filters its samples by the collision check alone: collision_guidance=False
    builds the sampler without collision-aware guidance, contact_guidance=False without contact
    guidance (both are on by default), and the report says so."""
    import kinflow.core.train as T
    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, _ = trained
    seen, make = [], T.make_sampler

    def recording(*a, **kw):
        seen.append((kw["collision_guidance"], kw["contact_guidance"]))
        return make(*a, **kw)

    monkeypatch.setattr(T, "make_sampler", recording)
    kw = dict(split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1)
    on = run_benchmark(ckpt, toy, tmp_path / "on", **kw)
    off = run_benchmark(ckpt, toy, tmp_path / "off", collision_guidance=False, **kw)
    bare = run_benchmark(ckpt, toy, tmp_path / "bare", collision_guidance=False, contact_guidance=False, **kw)
    assert seen == [(True, True), (False, True), (False, False)]
    assert on["sampler"]["collision_guidance"] is True and off["sampler"]["collision_guidance"] is False
    assert on["sampler"]["contact_guidance"] is True and bare["sampler"]["contact_guidance"] is False
    assert "no contact guidance" in (tmp_path / "bare" / "benchmark.md").read_text()
    assert "contact guidance" not in (tmp_path / "on" / "benchmark.md").read_text()


def test_contact_guidance_settings_reach_the_sampler_and_the_report(trained, tmp_path, monkeypatch):
    """--contact-min / --contact-radius / --contact-lr reach make_sampler; the defaults are the
    sampler's own (nothing passed, nothing in the header); a value at or below 0 is refused."""
    import kinflow.core.train as T
    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, _ = trained
    seen, make = [], T.make_sampler

    def recording(*a, **kw):
        seen.append({k: kw[k] for k in ("contact_min", "contact_radius", "contact_lr") if k in kw})
        return make(*a, **kw)

    monkeypatch.setattr(T, "make_sampler", recording)
    kw = dict(split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1)
    plain = run_benchmark(ckpt, toy, tmp_path / "plain", **kw)
    strict = run_benchmark(ckpt, toy, tmp_path / "strict", contact_min=10, contact_radius=0.005, contact_lr=0.01, **kw)
    assert seen == [{}, {"contact_min": 10, "contact_radius": 0.005, "contact_lr": 0.01}]
    assert "contact_min" not in plain["sampler"] and strict["sampler"]["contact_radius"] == 0.005
    for g, row in plain["grippers"].items():  # each row says what its gripper was sampled with, and why
        assert row["contact_guidance"] == {"min_points": 3, "radius": 0.01, "step": 0.005, "from": "default"}, g
        assert strict["grippers"][g]["contact_guidance"] == {"min_points": 10, "radius": 0.005, "step": 0.01, "from": "option"}
    assert "contact guidance" not in (tmp_path / "plain" / "benchmark.md").read_text()
    assert "contact guidance to 10 cloud points within 5 mm, 10 mm a step" in (tmp_path / "strict" / "benchmark.md").read_text()
    with pytest.raises(ValueError, match="contact_radius"):
        run_benchmark(ckpt, toy, tmp_path / "bad", contact_radius=0.0, **kw)
    assert not (tmp_path / "bad").exists()  # refused before anything is written


def test_a_grippers_spec_sets_its_contact_guidance(trained, tmp_path, monkeypatch):
    """A spec's contact_guidance is what its gripper is sampled with when no option is given: the
    sampler receives the spec's values, the row records them as the spec's, the table names them."""
    import kinflow.core.train._sample as S
    from kinflow.core import ContactGuidance, registry
    from kinflow.pipeline._benchmark import run_benchmark

    toy, ckpt, _ = trained
    g = next(iter(run_benchmark(ckpt, toy, tmp_path / "probe", split=None, quick=True, target=1, batch=2,
                                max_rounds=1, scenes=1)["grippers"]))
    own = registry.get(g).model_copy(update={"contact_guidance": ContactGuidance(min_points=7, radius=0.004, step=0.02)})
    get = registry.get
    monkeypatch.setattr(registry, "get", lambda name: own if name == g else get(name))
    seen, settings = [], S.contact_settings
    monkeypatch.setattr(S, "contact_settings", lambda spec, *a: seen.append(settings(spec, *a)) or seen[-1])
    rep = run_benchmark(ckpt, toy, tmp_path / "spec", split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1)
    assert seen and set(seen) == {(7, 0.004, 0.02)}
    assert rep["grippers"][g]["contact_guidance"] == {"min_points": 7, "radius": 0.004, "step": 0.02, "from": "spec"}
    assert (f"Contact guidance from the gripper's spec: {g} to 7 cloud points within 4 mm, 20 mm a step."
            in (tmp_path / "spec" / "benchmark.md").read_text())
    # one option given: it wins, the spec gives the rest, and the header names the option alone
    one = run_benchmark(ckpt, toy, tmp_path / "one", split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1,
                        contact_min=5)
    assert one["grippers"][g]["contact_guidance"] == {"min_points": 5, "radius": 0.004, "step": 0.02, "from": "spec"}
    assert "; contact guidance to 5 cloud points, " in (tmp_path / "one" / "benchmark.md").read_text()


def test_a_grippers_spec_sets_its_collision_guidance(trained, tmp_path, monkeypatch):
    """A spec's collision_guidance is what the sampler's collision correction runs with when no
    option is given, the row records it as the spec's and the table names it; an option wins."""
    import kinflow.core.train._sample as S
    from kinflow.core import CollisionGuidance, registry
    from kinflow.pipeline._benchmark import run_benchmark

    from kinflow.core.train import read_meta

    toy, ckpt, _ = trained
    g = next(n for n in read_meta(ckpt)["grippers"] if registry.get(n).n_dofs)  # the gripper a benchmark judges
    own = registry.get(g).model_copy(update={"collision_guidance": CollisionGuidance(step=0.003, rot_step=0.03,
                                                                                     joint_step=0.2, iters=6)})
    get = registry.get
    monkeypatch.setattr(registry, "get", lambda name: own if name == g else get(name))
    seen, correction = [], S.collision_correction

    def spy(cost, **kw):
        seen.append((kw["lr"], kw["lr_rot"], kw["lr_joint"], kw["iters"]))
        return correction(cost, **kw)

    monkeypatch.setattr(S, "collision_correction", spy)
    rep = run_benchmark(ckpt, toy, tmp_path / "spec", split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1)
    assert seen and set(seen) == {(0.003, 0.03, 0.2, 6)}
    assert rep["grippers"][g]["collision_guidance"] == {"step": 0.003, "rot_step": 0.03, "joint_step": 0.2, "iters": 6,
                                                        "from": "spec"}
    assert (f"Collision guidance from the gripper's spec: {g} 6 steps of 3 mm, 0.03 rad and 0.2 on the normalised "
            "joints." in (tmp_path / "spec" / "benchmark.md").read_text())
    seen.clear()
    one = run_benchmark(ckpt, toy, tmp_path / "one", split=None, quick=True, target=2, batch=4, max_rounds=1, scenes=1,
                        collision_iters=2)
    assert set(seen) == {(0.003, 0.03, 0.2, 2)}
    assert one["grippers"][g]["collision_guidance"]["iters"] == 2
    assert one["sampler"]["collision_iters"] == 2
    assert "; collision guidance iterations 2" in (tmp_path / "one" / "benchmark.md").read_text()
    with pytest.raises(ValueError, match="collision_lr"):
        run_benchmark(ckpt, toy, tmp_path / "bad", collision_lr=-1.0, quick=True)
    assert not (tmp_path / "bad").exists()  # refused before anything is written


def test_sample_stores_each_grasps_occupancy_and_min_occupancy_drops_empty_ones(trained, tmp_path, capsys, monkeypatch):
    from kinflow.core import Dataset, GraspSet
    from kinflow.core.train import closing_occupancy

    toy, ckpt, _ = trained
    scene = toy / "scenes" / "scene_000000.json"
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    monkeypatch.setenv("COLUMNS", "200")
    base = ["sample", "--checkpoint", ckpt, "--scene", scene, "--gripper", "franka", "-n", "16", "--steps", "4"]
    code, out, err = run_cli(capsys, *base, "-o", tmp_path / "all.npz")
    assert code == 0, out[-2000:] + err[-2000:]
    every = GraspSet.load(tmp_path / "all.npz")
    ds = Dataset(toy)
    table = ds.scene("scene_000000").table
    occ = closing_occupancy(every, ds.cloud("scene_000000").points, table_height=table.height if table else None)
    assert len(every) == 16 and list(every.extra["closing_occupancy"]) == list(occ)
    need = max(1, int(np.median(occ)))
    code, out, err = run_cli(capsys, *base, "--min-occupancy", need, "-o", tmp_path / "kept.npz")
    assert code == 0, out[-2000:] + err[-2000:]
    kept = GraspSet.load(tmp_path / "kept.npz")
    assert len(kept) == int((occ >= need).sum()) and (kept.extra["closing_occupancy"] >= need).all()
    assert f"{16 - len(kept)} of 16 dropped" in " ".join(out.split())

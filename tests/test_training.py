"""Training: exact resume, NaN guard, data parallel = single device, checkpoints, overfitting one object."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest
from kinflow_testing import toy_dataset

from kinflow.core.model import FlowNetConfig
from kinflow.core.train import CheckpointError, TrainConfig, TrainingStopped, latest_checkpoint, load_checkpoint, train

OPTIM = {"init_lr": 1e-4, "peak_lr": 2e-3, "warmup_steps": 5, "decay_steps": 400, "end_lr": 2e-4}


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return toy_dataset(tmp_path_factory.mktemp("toy") / "data", n_grasps=64, n_points=512)


# the smallest network (one pyramid stage, no message passing): compiles in about half of tiny()'s time
FAST = FlowNetConfig.tiny(n_points=512, stage_points=(16,), stage_channels=(4,), stage_layers=(1,), kin_layers=0,
                          head_layers=0, readout_blocks=1)


def config(toy, out, **kw):
    base = dict(dataset=str(toy), out=str(out), model=FAST, grasps_per_scene=8,
                steps=4, checkpoint_every=2, optim=OPTIM, seed=1)
    return TrainConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def first(toy, tmp_path_factory):
    """A two-step run of config()'s defaults, the starting point several tests read (one run, not one each)."""
    return train(config(toy, tmp_path_factory.mktemp("first") / "a", steps=2))


def leaves(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files if k != "meta"}


def test_resume_is_bit_identical(toy, tmp_path):
    full = train(config(toy, tmp_path / "a"))
    train(config(toy, tmp_path / "b"), stop_at=2)
    assert latest_checkpoint(config(toy, tmp_path / "b")).name == "step_00000002.npz"
    resumed = train(config(toy, tmp_path / "b"), resume=True)
    a, b = leaves(full["checkpoint"]), leaves(resumed["checkpoint"])
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_init_starts_from_given_weights_and_exports_weights_only(toy, first, tmp_path):
    from kinflow.core.train import load_model
    from kinflow.core.train._checkpoint import export_weights, read_meta

    w = export_weights(first["checkpoint"], tmp_path / "w.npz", extra={"results": {"note": "toy"}})
    meta = read_meta(w)
    assert meta["weights_only"] and meta["n_opt"] == 0 and meta["results"] == {"note": "toy"} and meta["step"] == 2
    with np.load(w, allow_pickle=False) as z:
        assert z["p00000"].dtype == np.float16
    net, _, _ = load_model(w)  # float16 on disk, float32 in the model
    before = leaves(first["checkpoint"])
    tuned = train(config(toy, tmp_path / "b", steps=1, seed=2), init=first["checkpoint"])
    scratch = train(config(toy, tmp_path / "s", steps=1, seed=2))
    after, fresh = leaves(tuned["checkpoint"]), leaves(scratch["checkpoint"])
    # one step from the given weights stays next to them; the same step from seed 2's init does not
    p = [k for k in before if k.startswith("p") and before[k].size]
    d_init = max(float(np.abs(after[k] - before[k]).max()) for k in p)
    d_scratch = max(float(np.abs(fresh[k] - before[k]).max()) for k in p)
    assert d_init < 0.1 * d_scratch, (d_init, d_scratch)
    with pytest.raises(Exception, match="config.model"):
        train(config(toy, tmp_path / "c", steps=1, model=FlowNetConfig.tiny(n_points=256)), init=first["checkpoint"])


def _by_path(checkpoint):
    import equinox as eqx

    from kinflow.core.train import load_model

    net, _, _ = load_model(checkpoint)
    params, _ = eqx.partition(net, eqx.is_inexact_array)
    return net, {jax.tree_util.keystr(k): np.asarray(v) for k, v in jax.tree_util.tree_flatten_with_path(params)[0]}


def test_init_with_a_new_gripper_keeps_the_shared_network_and_starts_its_embeddings_fresh(toy, first, tmp_path):
    """Fine-tuning for a new gripper: a Franka model's weights start a Franka + ViperX run; only the
    ViperX embeddings are new, and one step keeps everything else next to the given weights."""
    tuned = train(config(toy, tmp_path / "b", steps=1, seed=2, grippers=["franka", "viperx"]), init=first["checkpoint"])
    scratch = train(config(toy, tmp_path / "s", steps=1, seed=2, grippers=["franka", "viperx"]))
    (net0, a), (net1, b), (_, c) = _by_path(first["checkpoint"]), _by_path(tuned["checkpoint"]), _by_path(scratch["checkpoint"])
    assert "viperx" not in net0.grippers and "viperx" in net1.grippers
    new = sorted(set(b) - set(a))
    assert new and all("['viperx']" in k for k in new), new  # its embeddings, nothing else
    shared = [k for k in a if a[k].size]
    d_init = max(float(np.abs(b[k] - a[k]).max()) for k in shared)
    d_scratch = max(float(np.abs(c[k] - a[k]).max()) for k in shared)
    assert d_init < 0.1 * d_scratch, (d_init, d_scratch)
    assert all(np.isfinite(b[k]).all() for k in new)


def test_models_export_cli_writes_a_weights_only_file(first, tmp_path):
    import json

    from typer.testing import CliRunner

    from kinflow.core.cli import app, load_command_plugins
    from kinflow.core.train._checkpoint import read_meta

    load_command_plugins()
    ckpt = first["checkpoint"]
    (tmp_path / "benchmark.json").write_text(json.dumps({"grippers": {"franka": {"success_rate": 0.5}}, "protocol": "reference"}))
    res = CliRunner().invoke(app, ["models", "export", "--checkpoint", str(ckpt), "--results",
                                   str(tmp_path / "benchmark.json"), "-o", str(tmp_path / "m.npz")])
    assert res.exit_code == 0, res.output
    meta = read_meta(tmp_path / "m.npz")
    assert meta["weights_only"] and meta["results"]["grippers"]["franka"]["success_rate"] == 0.5


def test_a_checkpoint_is_a_path_or_an_installed_models_name(tmp_path, monkeypatch):
    from kinflow.core.train._models import InstalledModel, ModelError, checkpoint_path

    shipped = InstalledModel("jaws-small", tmp_path / "pkg" / "jaws-small.npz", ("franka",), "kinflow-models", "0.2.0")
    monkeypatch.chdir(tmp_path)
    assert checkpoint_path("jaws-small", [shipped]) == shipped.path
    assert checkpoint_path("runs/a.npz", [shipped]) == tmp_path.joinpath("runs/a.npz").relative_to(tmp_path)
    (tmp_path / "jaws-small").write_bytes(b"")  # a file of that name wins: a path is a path
    assert checkpoint_path("jaws-small", [shipped]) == tmp_path.joinpath("jaws-small").relative_to(tmp_path)
    with pytest.raises(ModelError, match=r"jaws-large: no such checkpoint file.*\['jaws-small'\]"):
        checkpoint_path("jaws-large", [shipped])


def test_checkpoint_errors_name_the_file(first, tmp_path):
    r = first
    path = r["checkpoint"]
    data = path.read_bytes()
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[: len(data) // 3])
    import equinox as eqx

    params = eqx.filter(r["model"], eqx.is_inexact_array)
    with pytest.raises(CheckpointError, match="truncated.npz"):
        load_checkpoint(bad, params)


def test_nonfinite_steps_are_skipped_then_stop(toy, first, tmp_path):
    # a run from weights so large that every step's loss and gradient overflow (finite on disk, as a
    # checkpoint must be); config()'s optimiser, so the module's compiled training step serves
    blown = tmp_path / "blown.npz"
    with np.load(first["checkpoint"], allow_pickle=False) as z:
        arrays = {k: (z[k] * np.float32(1e30) if k.startswith("p") and z[k].dtype.kind == "f" else z[k]) for k in z.files}
    assert any(np.abs(a).max() > 1e20 for k, a in arrays.items() if k.startswith("p") and a.size)
    np.savez(blown, **arrays)
    cfg = config(toy, tmp_path / "nan", steps=30, nan_patience=3)
    with pytest.raises(TrainingStopped, match="non-finite steps in a row"):
        train(cfg, init=blown)


def test_data_parallel_loss_equals_single_device(toy, tmp_path):
    """Two CPU devices (XLA host platform) give the loss of one device on the same batch."""
    code = textwrap.dedent(f"""
        import os, sys, json
        import jax, equinox as eqx, numpy as np
        sys.path.insert(0, {str(os.path.dirname(__file__))!r})
        from kinflow.core import Dataset
        from kinflow.core.model import FlowNetConfig
        from kinflow.core.train import TrainConfig, build_model, prepare, batch_loss
        from kinflow.core.train._trainer import shard_batch, _mesh
        cfg = TrainConfig(dataset={str(toy)!r}, model=FlowNetConfig.model_validate_json({FAST.model_dump_json()!r}),
                          grasps_per_scene=8)
        ds = Dataset(cfg.dataset)
        net = build_model(cfg, ["dummy", "franka"])
        raw = next(ds.batches(grasps_per_scene=8))
        arrays = prepare(raw, seed=0, step=0, rotate_z=True, shuffle_points=True, uncond_units=1, dummy="dummy")
        key = jax.random.PRNGKey(0)
        f = eqx.filter_jit(lambda n, b: batch_loss(n, b, key, cfg.flow)[0])
        one = float(f(net, shard_batch(arrays, None)))
        mesh = _mesh()
        two = float(f(net, shard_batch(arrays, mesh)))
        print(json.dumps({{"devices": jax.device_count(), "one": one, "two": two}}))
    """)
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_PLATFORMS": "cpu"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    import json

    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["devices"] == 2
    assert r["two"] == pytest.approx(r["one"], rel=1e-5)


def test_min_scene_grasps_leaves_out_sparse_units(tmp_path):
    """Units with fewer held grasps than ``min_scene_grasps`` are not drawn; when none is left the
    error names the option (before anything is compiled or written)."""
    from kinflow.core import Dataset, DatasetError

    root = toy_dataset(tmp_path / "data", n_grasps=[6, 2, 5], n_points=512, n_scenes=3)
    ds = Dataset(root)
    assert [s for s, _ in ds.units(min_held=5)] == ["scene_000000", "scene_000002"]
    assert len(ds.units()) == 3 and ds.units(min_held=0) == ds.units()
    drawn = {u[0] for b in ds.batches(grasps_per_scene=4, min_held=5, stop=12) for u in b["units"]}
    assert drawn == {"scene_000000", "scene_000002"}
    assert {u[0] for b in ds.batches(grasps_per_scene=4, stop=12) for u in b["units"]} == set(ds.scene_ids())
    with pytest.raises(DatasetError, match=r"no train scene has at least 7 held grasps \(min_scene_grasps\) for \['franka'\]"):
        next(ds.batches(min_held=7))
    cfg = TrainConfig(dataset=str(root), out=str(tmp_path / "run"), model=FAST, grasps_per_scene=4, steps=1,
                      min_scene_grasps=7)
    with pytest.raises(DatasetError, match="min_scene_grasps"):
        train(cfg)
    assert not list((tmp_path / "run").rglob("*.npz"))
    with pytest.raises(ValueError, match="min_scene_grasps"):
        TrainConfig(dataset=str(root), min_scene_grasps=0)


@pytest.mark.slow
def test_overfit_one_object(toy, tmp_path):
    """On a one-object dataset the loss falls ≥ 10×, sampled grasps land near the training grasps,
    and they pass kinflow-eval's lift test far more often than random poses do."""
    from kinflow.core import Dataset, GraspSet, read_run
    from kinflow.core.flow import so3_log
    from kinflow.core.train import load_model, make_sampler, to_grasp_set
    from kinflow.eval import EvalConfig, lift_test

    from kinflow.core import RunLog

    cfg = config(toy, tmp_path / "fit", model=FlowNetConfig.tiny(n_points=512), steps=400, grasps_per_scene=16, checkpoint_every=400, rotate_z=False, log_every=1,
                 optim={**OPTIM, "decay_steps": 400})
    with RunLog.create(tmp_path / "runs", command="train", config=cfg) as log:
        r = train(cfg, log=log)
    steps, loss = read_run(log.path).metric("loss")
    first, last = np.median(loss[:10]), np.median(loss[-20:])
    assert last * 10 <= first, f"loss fell only from {first:.3g} to {last:.3g}"
    net, tcfg, _ = load_model(r["checkpoint"])
    ds = Dataset(toy)
    sid = ds.scene_ids()[0]
    pts = jax.numpy.asarray(ds.cloud(sid).points)
    sampler = make_sampler(net, "franka", n=32, flow=tcfg.flow, collision_guidance=True)
    gs = to_grasp_set("franka", sampler(pts, jax.random.PRNGKey(0)), scene_id=sid)
    gs = GraspSet("franka", gs.poses, gs.dofs, ["box"] * len(gs), gripper_version="1.0.0", scene_id=sid)
    train_gs = ds.grasps(sid, "franka")
    dpos = np.linalg.norm(gs.poses[:, None, :3, 3] - train_gs.poses[None, :, :3, 3], axis=-1)
    rel = np.einsum("nij,mik->nmjk", gs.poses[:, :3, :3], train_gs.poses[:, :3, :3])
    drot = np.linalg.norm(np.asarray(so3_log(jax.numpy.asarray(rel.reshape(-1, 3, 3)))), axis=-1).reshape(dpos.shape)
    near = ((dpos < 0.03) & (drot < 0.5)).any(axis=1).mean()
    print(f"loss {first:.3g} -> {last:.3g}; near a training grasp: {near:.0%}")
    assert near >= 0.2, f"only {near:.0%} of samples near a training grasp"
    ecfg = EvalConfig.quick()
    held = lift_test(ds.scene(sid), "franka", gs, ecfg).success.mean()
    rng = np.random.default_rng(0)
    from kinflow.core.flow import random_rotation

    Rr = np.asarray(random_rotation(jax.random.PRNGKey(1), (32,)))
    Tr = np.tile(np.eye(4), (32, 1, 1))
    Tr[:, :3, :3] = Rr
    Tr[:, :3, 3] = np.asarray(pts).mean(0) + rng.normal(size=(32, 3)) * 0.1
    rand = GraspSet("franka", Tr, rng.uniform(0, 0.04, (32, 1)), ["box"] * 32)
    held_random = lift_test(ds.scene(sid), "franka", rand, ecfg).success.mean()
    print(f"lift test: sampled {held:.0%} held, random poses {held_random:.0%}")
    assert held >= max(0.2, held_random + 0.15), f"held {held:.0%} vs random poses {held_random:.0%}"


def test_sampler_program_does_not_hold_the_weights():
    """Two models of one configuration lower to the same sampling program (the weights are inputs,
    not constants), so a freshly trained model reuses the compiled sampler from JAX's cache."""
    from kinflow.core import registry
    from kinflow.core.model import FlowNet
    from kinflow.core.train import make_sampler

    cfg = FlowNetConfig.tiny(n_points=512)
    specs = [registry.get("franka"), registry.get("dummy")]
    pts = jax.random.normal(jax.random.PRNGKey(0), (512, 3)) * 0.05
    texts = []
    for seed in (0, 1):
        net = FlowNet(cfg, specs, key=jax.random.PRNGKey(seed))
        texts.append(make_sampler(net, "franka", n=8, steps=2).lower(pts, jax.random.PRNGKey(0)).as_text())
    assert texts[0] == texts[1]
    # and the program does take the weights: a different architecture lowers differently
    other = FlowNet(FlowNetConfig.tiny(n_points=512).model_copy(update={"hidden": 32}), specs, key=jax.random.PRNGKey(0))
    assert make_sampler(other, "franka", n=8, steps=2).lower(pts, jax.random.PRNGKey(0)).as_text() != texts[0]


def test_contact_guidance_fills_closing_regions_and_keeps_the_table_out():
    """A flow that does not move (a network with every weight zero: samples stay at their prior
    draws around the cloud's centre) closes on a 4 cm cube above a table sheet more often with contact
    guidance than without, from the same draws, and only by moving positions; the table's points
    never count, so on a cloud of table alone every sample stays where it was."""
    import equinox as eqx

    from kinflow.core import registry
    from kinflow.core.model import FlowNet
    from kinflow.core.train import closing_occupancy, make_sampler, to_grasp_set

    rng = np.random.default_rng(0)
    cube = rng.uniform(-0.02, 0.02, (384, 3)) + [0.0, 0.0, 0.02]
    table = np.c_[rng.uniform(-0.15, 0.15, (128, 2)), np.zeros(128)]
    pts = jax.numpy.asarray(np.r_[cube, table], np.float32)
    net = FlowNet(FlowNetConfig.tiny(n_points=512), [registry.get("franka"), registry.get("dummy")], key=jax.random.PRNGKey(3))
    still = jax.tree.map(lambda a: a * 0 if eqx.is_inexact_array(a) else a, net)

    samplers = {c: make_sampler(still, "franka", n=32, steps=10, collision_guidance=False, table_height=0.0,
                                contact_guidance=c, contact_lr=0.01) for c in (False, True)}  # reach 4 × 3 × 1 cm

    def sampled(contact, cloud):
        return to_grasp_set("franka", samplers[contact](cloud, jax.random.PRNGKey(0)))

    plain, guided = sampled(False, pts), sampled(True, pts)
    occ0, occ1 = (closing_occupancy(g, np.asarray(pts), table_height=0.0) >= 3 for g in (plain, guided))
    print(f"closing on the cube: {occ0.mean():.0%} without contact guidance, {occ1.mean():.0%} with")
    assert occ1.mean() >= occ0.mean() + 0.25
    assert np.allclose(guided.poses[:, :3, :3], plain.poses[:, :3, :3], atol=1e-6)  # positions only
    assert np.allclose(guided.dofs, plain.dofs)
    flat = jax.numpy.asarray(np.r_[table, table, table, table], np.float32)
    assert np.allclose(sampled(True, flat).poses, sampled(False, flat).poses, atol=1e-6)

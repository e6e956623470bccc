"""``kinflow demo``: the whole pipeline, small, from nothing to a report folder.

procedural objects → cluttered scenes → validated grasp data (kinflow-eval) → a short training run
→ grasps sampled on a held-out scene, with and without collision-aware guidance → kinflow-eval
(collision check, lift test) → report (Markdown, JSON, PNG, MCAP logs).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from kinflow.core import atomic_write_bytes


class DemoConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    scenes: int = Field(4, ge=1)
    grippers: tuple[str, ...] = ("franka", "dexee")
    minutes: float = Field(3.0, gt=0, description="training time budget")
    device: str = "cpu"
    seed: int = 0
    candidates: int = 48
    points: int = 2048
    resolution: int = 160
    grasps_per_scene: int = 32
    samples: int = 32
    max_steps: int = 2000
    quick_eval: bool = True


def _loss_png(log_path: Path, out: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from kinflow.core import read_run

    steps, loss = read_run(log_path).metric("loss")
    if len(steps) == 0:
        return None
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(steps, loss, lw=1.2)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("flow-matching loss")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    from kinflow.core._render import save_figure

    return save_figure(fig, out, 110)


def run_demo(out: Path, cfg: DemoConfig, console) -> dict:
    """Run every stage into ``out``; returns the report dict (also written as report/report.json)."""
    import jax

    from kinflow.core import Dataset, SceneSpec, registry
    from kinflow.core.cli import run_log
    from kinflow.core.model import FlowNetConfig
    from kinflow.core.train import TrainConfig, assign_objects, load_model, make_sampler, to_grasp_set, train
    from kinflow.eval import EvalConfig, collision_check, lift_test, njd_of, render_grasps, success_rate

    from ._data_commands import datagen
    from ._objects import load_objects
    from ._capture import CloudConfig, scene_point_cloud
    from ._render import render_scene
    from ._scenes import generate_scene

    t_all = time.perf_counter()
    out = Path(out)
    report_dir = out / "report"
    report_dir.mkdir(parents=True, exist_ok=True)
    timings = {}
    for g in cfg.grippers:
        registry.get(g)
    backend = "mjx" if cfg.device == "gpu" else "cpu"

    console.rule("demo 1/4: scenes and validated grasp data")
    t0 = time.perf_counter()
    datagen(gripper=",".join(cfg.grippers), scenes=cfg.scenes, objects="procedural", seed=cfg.seed, backend=backend,
            workers=None, out=out / "data", candidates=cfg.candidates, keep=1500, test_fraction=0.0, quick=cfg.quick_eval,
            ray=None, points=cfg.points, resolution=cfg.resolution)
    timings["data_s"] = time.perf_counter() - t0
    ds = Dataset(out / "data")
    trainable = [g for g in cfg.grippers if ds.units("train", [g])]
    skipped = [g for g in cfg.grippers if g not in trainable]
    if not trainable:
        raise RuntimeError("no gripper got any held grasp in the generated scenes; raise --scenes")

    console.rule("demo 2/4: training")
    t0 = time.perf_counter()
    tcfg = TrainConfig(dataset=str(out / "data"), out=str(out / "train"), grippers=trainable,
                       model=FlowNetConfig.tiny(n_points=cfg.points), grasps_per_scene=cfg.grasps_per_scene,
                       steps=cfg.max_steps, seed=cfg.seed, checkpoint_every=250, log_every=5,
                       optim={"init_lr": 1e-4, "peak_lr": 2e-3, "warmup_steps": 20, "decay_steps": cfg.max_steps, "end_lr": 2e-4})
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with run_log("train", tcfg.model_dump(mode="json")) as tlog, Progress(
            TextColumn("{task.description}"), BarColumn(), TextColumn("step {task.fields[step]} loss {task.fields[loss]}"),
            TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task(f"training ({cfg.minutes:g} min budget)", total=cfg.minutes * 60, loss="-", step=0)

        result = train(tcfg, log=tlog, max_seconds=cfg.minutes * 60,
                       progress=lambda s, m: bar.update(task, completed=min(time.perf_counter() - t0, cfg.minutes * 60),
                                                        loss=f"{m['loss']:.3g}", step=s))
    timings["train_s"] = time.perf_counter() - t0
    loss_png = _loss_png(tlog.path, report_dir / "loss.png")

    console.rule("demo 3/4: sampling on a held-out scene")
    t0 = time.perf_counter()
    library = load_objects("procedural", seed=cfg.seed)
    from ._export import bundle_objects

    library = bundle_objects(library, out / "heldout")
    scene = generate_scene(library, seed=10_000 + cfg.seed, scene_id="heldout", base_dir=out / "heldout")
    scene.save(out / "heldout" / "heldout.json")
    cloud = scene_point_cloud(scene, CloudConfig(width=cfg.resolution, height=cfg.resolution, n_points=cfg.points),
                              base_dir=out / "heldout")
    cloud.save(out / "heldout" / "heldout.cloud.npz")
    scene_png = render_scene(scene, cloud, report_dir / "scene.png", base_dir=out / "heldout")
    net, tcfg2, _ = load_model(result["checkpoint"])
    pts = jax.numpy.asarray(cloud.points)
    ecfg = EvalConfig.quick() if cfg.quick_eval else EvalConfig()
    rows, images = {}, [str(scene_png.name)]
    if loss_png:
        images.insert(0, loss_png.name)
    console.rule("demo 4/4: evaluation (kinflow-eval)")
    for g in trainable:
        spec = registry.get(g)
        rows[g] = {}
        for guided in (False, True):
            sampler = make_sampler(net, g, n=cfg.samples, flow=tcfg2.flow, collision_guidance=guided,
                                   table_height=scene.table.height)
            gs = to_grasp_set(g, sampler(pts, jax.random.PRNGKey(cfg.seed)), scene_id=scene.id)
            gs = assign_objects(gs, cloud.points, cloud.object_index, cloud.object_ids)
            gs.save(report_dir / f"{g}-{'guided' if guided else 'plain'}.npz")
            col = collision_check(scene, spec, gs, ecfg, backend=backend, base_dir=out / "heldout")
            lift = lift_test(scene, spec, gs, ecfg, backend=backend, base_dir=out / "heldout")
            held = lift.success
            sr, cr = success_rate(held), success_rate(~col.success)
            rows[g]["guided" if guided else "plain"] = {
                "n": len(gs), "success_rate": sr.rate, "success_ci95": [sr.low, sr.high], "collision_rate": cr.rate,
                "njd": njd_of(spec, gs.dofs, held) if held.any() and spec.n_dofs else None,
                "outcomes": lift.counts()}
            if guided:
                idx = list(np.flatnonzero(held)[:4]) + list(np.flatnonzero(~held)[:4])
                if idx:
                    p = render_grasps(scene, spec, gs, idx, report_dir / f"{g}-grasps.png",
                                      labels=[("held" if held[i] else lift.reasons[i]) for i in idx],
                                      base_dir=out / "heldout", title=f"{g}: sampled grasps on the held-out scene")
                    images.append(p.name)
    timings["sample_eval_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_all
    rep = {"config": cfg.model_dump(mode="json"), "dataset": Dataset(out / "data").info(), "trained_on": trainable,
           "no_training_data": skipped, "training": {"steps": result["step"], "final_loss": result["metrics"].get("loss"),
                                                      "checkpoint": str(result["checkpoint"])},
           "results": rows, "timings": timings, "images": images,
           "logs": sorted(str(p) for p in Path(tlog.path).parent.glob("*.mcap"))}
    atomic_write_bytes(report_dir / "report.json", json.dumps(rep, indent=1, default=float).encode())
    atomic_write_bytes(report_dir / "README.md", _markdown(rep).encode())
    return rep


def _pct(x):
    return "–" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{100 * x:.1f}"


def _markdown(rep: dict) -> str:
    lines = ["# kinflow demo report", "",
             f"Trained on {', '.join(rep['trained_on'])} for {rep['training']['steps']} steps "
             f"(final loss {rep['training']['final_loss']:.3g}); evaluated on a held-out scene with kinflow-eval.", ""]
    if rep["no_training_data"]:
        lines += [f"No held grasps were generated for {', '.join(rep['no_training_data'])}; not trained.", ""]
    lines += ["| gripper | guidance | success % [95 % CI] | collision % | NJD |", "|---|---|---|---:|---:|"]
    for g, r in rep["results"].items():
        for mode, e in r.items():
            ci = e["success_ci95"]
            njd = "–" if e["njd"] is None else f"{e['njd']:.3f}"
            lines.append(f"| {g} | {'collision-aware' if mode == 'guided' else 'none'} | {_pct(e['success_rate'])} "
                         f"[{_pct(ci[0])}, {_pct(ci[1])}] | {_pct(e['collision_rate'])} | {njd} |")
    d = rep["dataset"]
    lines += ["", f"## Dataset: {d['scenes']} scenes", "", "| gripper | candidates | impulse-stable | collision-free | held |",
              "|---|---:|---:|---:|---:|"]
    for g, y in d["grippers"].items():
        lines.append(f"| {g} | {int(y.get('candidates', 0))} | {int(y.get('impulse_stable', 0))} | "
                     f"{int(y.get('collision_free', 0))} | {int(y.get('held', 0))} |")
    t = rep["timings"]
    lines += ["", f"Time: data {t['data_s']:.0f} s, training {t['train_s']:.0f} s, sampling + evaluation "
              f"{t['sample_eval_s']:.0f} s, total {t['total_s'] / 60:.1f} min.", ""]
    lines += [f"![{Path(p).stem}]({p})" for p in rep["images"]]
    lines += ["", "Run logs (MCAP, open in Foxglove):", ""] + [f"- `{p}`" for p in rep["logs"]]
    return "\n".join(lines) + "\n"

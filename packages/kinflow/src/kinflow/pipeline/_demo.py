"""``kinflow demo``: the shipped model on fresh scenes, then the whole pipeline, small, into a report folder.

The installed models (kinflow-models) on fresh procedural scenes, judged with the paper's protocol
beside its Table I → procedural objects → cluttered scenes → validated grasp data (kinflow-eval), topped up until every
gripper has enough → a short training run → grasps sampled on a held-out scene, with and without
collision-aware and contact guidance → kinflow-eval (collision check, lift test) → report (Markdown, JSON, PNG,
the grasp files with their verdicts and flow paths, this run's MCAP logs).
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import time
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from kinflow.core import GraspSet, atomic_write_bytes

from kinflow.datagen import DatagenError

SAMPLE_STEPS = 20  # Euler steps of the flow, the reference's
MODES = ("plain", "guided")  # without / with collision-aware and contact guidance

# What each --device runs when an option is not given: a few minutes on 2 CPU cores, or a GPU-sized run
# (the datagen and TrainConfig defaults, the reference network, the GPU judge (MuJoCo Warp, else MJX) with the reference protocol).
DEVICE_DEFAULTS = {
    "cpu": dict(scenes=4, candidates=48, per_placement=0, points=2048, resolution=160, grasps_per_scene=32, samples=32,
                max_steps=2000, model="small", quick_eval=True, min_held=12, fresh_scenes=5, fresh_target=25),
    "gpu": dict(scenes=16, candidates=512, per_placement=64, points=8192, resolution=320, grasps_per_scene=128, samples=256,
                max_steps=10_000, model="reference", quick_eval=False, min_held=64, fresh_scenes=10, fresh_target=100),
}


class DemoConfig(BaseModel):
    """Every size of a demo run; :meth:`for_device` fills what is not given from DEVICE_DEFAULTS."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    device: Literal["cpu", "gpu"] = "cpu"
    scenes: int = Field(4, ge=1, description="training scenes made first")
    grippers: tuple[str, ...] = ("franka", "dexee")
    minutes: float = Field(3.0, gt=0, description="training time budget")
    seed: int = 0
    candidates: int = Field(48, ge=1, description="sampled grasps per object and gripper")
    per_placement: int = Field(0, ge=0, description="grasps sampled per object for where it lies in each scene "
                                                      "(GraspDataConfig.placement_candidates)")
    points: int = Field(2048, ge=64, description="points per scene cloud (and the network's input)")
    resolution: int = Field(160, ge=16, description="depth image size (pixels)")
    grasps_per_scene: int = Field(32, ge=1, description="grasps per (scene, gripper) unit of a training batch")
    samples: int = Field(32, ge=1, description="grasps sampled per gripper on the held-out scene")
    max_steps: int = Field(2000, ge=1, description="training steps at most (the time budget usually ends it first)")
    model: Literal["tiny", "small", "reference"] = Field("small", description="FlowNetConfig.tiny(), .small() or the "
                                                        "reference sizes")
    quick_eval: bool = Field(True, description="EvalConfig.quick() (short simulations) instead of the reference protocol")
    min_held: int = Field(12, ge=1, description="held grasps every gripper needs before training")
    max_extra_scenes: int = Field(64, ge=0, description="extra scenes a gripper short of min_held may get")
    topup_batch: int = Field(4, ge=1, description="extra scenes made at a time")
    topup_objects: tuple[int, int] = Field((1, 3), description="objects per extra scene (low, high)")
    fresh_scenes: int = Field(5, ge=0, description="fresh scenes the installed models are judged on first, per gripper (0: skip)")
    fresh_target: int = Field(25, ge=1, description="collision-free grasps lift-tested per fresh scene (paper: 100)")
    from_scratch: bool = Field(False, description="train from random weights, not from an installed model of the same "
                                                  "network")
    shipped_grippers: tuple[str, ...] | None = Field(None, description="grippers the installed models are judged "
                                                        "for on fresh scenes (None: every gripper with joints)")

    @classmethod
    def for_device(cls, device: str = "cpu", **given) -> DemoConfig:
        """The config of ``device`` with every non-None value of ``given`` on top."""
        return cls(device=device, **{**DEVICE_DEFAULTS[device], **{k: v for k, v in given.items() if v is not None}})

    @model_validator(mode="after")
    def _check(self) -> DemoConfig:
        if not self.grippers:
            raise ValueError("DemoConfig: grippers is empty")
        if self.shipped_grippers is not None and not self.shipped_grippers:
            raise ValueError("DemoConfig: shipped_grippers is empty (use fresh_scenes=0 to skip the installed models)")
        if not 1 <= self.topup_objects[0] <= self.topup_objects[1]:
            raise ValueError(f"DemoConfig: topup_objects must be (low, high) with 1 <= low <= high, got {self.topup_objects}")
        self.flownet()  # the network must fit the cloud size
        return self

    @property
    def backend(self) -> str:
        """The judge's backend: MuJoCo processes on the CPU; on the GPU MuJoCo Warp where installed
        (the CPU judge's model), else MJX."""
        if self.device != "gpu":
            return "cpu"
        from kinflow.eval import gpu_backend

        return gpu_backend()

    def flownet(self):
        from kinflow.core.model import FlowNetConfig

        if self.model == "tiny":
            return FlowNetConfig.tiny(n_points=self.points)
        if self.model == "small":
            try:
                return FlowNetConfig.small(n_points=self.points)
            except ValueError as exc:
                raise ValueError(f"DemoConfig: points={self.points} is too few for the small network "
                                 f"(its first stage keeps {FlowNetConfig.small().stage_points[0]} points)") from exc
        try:
            return FlowNetConfig(n_points=self.points)
        except ValueError as exc:
            raise ValueError(f"DemoConfig: points={self.points} is too few for the reference network "
                             f"(its first stage keeps {FlowNetConfig().stage_points[0]} points)") from exc

    def eval_config(self):
        from kinflow.eval import EvalConfig

        return EvalConfig.quick() if self.quick_eval else EvalConfig()


# the fields that decide the data (a folder made with others is not resumed)
DATA_FIELDS = ("device", "scenes", "grippers", "seed", "candidates", "per_placement", "points", "resolution", "quick_eval", "min_held",
               "max_extra_scenes", "topup_batch", "topup_objects")


def _check_folder(out: Path, cfg: DemoConfig) -> None:
    path = out / "demo.json"
    mine = {k: v for k, v in cfg.model_dump(mode="json").items() if k in DATA_FIELDS}
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            raise DatagenError(f"{path}: not valid JSON; remove it or use another folder (-o)") from None
        diff = [k for k in DATA_FIELDS if old.get(k) != mine[k]]
        if diff:
            shown = ", ".join(f"{k} {old.get(k)!r} -> {mine[k]!r}" for k in diff)
            raise DatagenError(f"{path}: this folder was made with other settings ({shown}); use another folder (-o)")
    atomic_write_bytes(path, json.dumps(mine, indent=1).encode())


@contextlib.contextmanager
def _stage(name: str, title: str, log, timings: dict, console):
    console.rule(title)
    log.event("stage", f"{name}: started", stage=name)
    t0 = time.perf_counter()
    yield
    timings[f"{name}_s"] = time.perf_counter() - t0
    log.event("stage", f"{name}: finished in {timings[f'{name}_s']:.1f} s", stage=name, seconds=timings[f"{name}_s"])


def _bar(console, what: str):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn(what),
                    TimeElapsedColumn(), console=console)


def _held_out(out: Path, cfg: DemoConfig):
    """The held-out scene (objects and seed unlike any training scene) and its point cloud."""
    from kinflow.datagen import (CloudConfig, PointCloud, bundle_objects, generate_scene, load_objects,
                                 scene_point_cloud)

    d = out / "heldout"
    scene_path, cloud_path = d / "heldout.json", d / "heldout.cloud.npz"
    if scene_path.is_file() and cloud_path.is_file():
        from kinflow.core import SceneSpec

        return SceneSpec.load(scene_path), PointCloud.load(cloud_path), d
    library = bundle_objects(load_objects("procedural", seed=cfg.seed), d)
    scene = generate_scene(library, seed=10_000 + cfg.seed, scene_id="heldout", base_dir=d)
    cloud = scene_point_cloud(scene, CloudConfig(width=cfg.resolution, height=cfg.resolution, n_points=cfg.points),
                              base_dir=d)
    cloud.save(cloud_path)
    scene.save(scene_path)
    return scene, cloud, d


def starting_weights(cfg: DemoConfig):
    """The installed model whose network is the demo's (same config) and whose grippers are all
    installed: the short training fine-tunes it (``train --init``; grippers it lacks start fresh).
    None with ``cfg.from_scratch`` or when no installed model fits."""
    from kinflow.core import registry
    from kinflow.core.train._models import installed_models

    if cfg.from_scratch:
        return None
    want = cfg.flownet().model_dump(mode="json")
    for m in installed_models():
        if m.meta.get("config", {}).get("model") == want and all(g in registry.names() for g in m.grippers):
            return m
    return None


def _train(out: Path, cfg: DemoConfig, grippers: list[str], console):
    from kinflow.core.cli import run_log
    from kinflow.core.train import TrainConfig, train

    shutil.rmtree(out / "train", ignore_errors=True)  # a fresh run: no checkpoint of an earlier one is picked up
    start = starting_weights(cfg)
    peak = 2e-3 if start is None else 3e-4  # fine-tuning: a gentler schedule keeps what the model knows
    tcfg = TrainConfig(dataset=str(out / "data"), out=str(out / "train"), grippers=grippers, model=cfg.flownet(),
                       grasps_per_scene=cfg.grasps_per_scene, steps=cfg.max_steps, seed=cfg.seed, checkpoint_every=250,
                       log_every=5, optim={"init_lr": 1e-4, "peak_lr": peak, "warmup_steps": 20,
                                           "decay_steps": cfg.max_steps, "end_lr": peak / 10})
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    budget, t0 = cfg.minutes * 60, time.perf_counter()
    with run_log("train", tcfg.model_dump(mode="json")) as tlog, Progress(
            TextColumn("{task.description}"), BarColumn(), TextColumn("step {task.fields[step]} loss {task.fields[loss]}"),
            TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task(f"training ({cfg.minutes:g} min budget)", total=budget, loss="-", step=0)
        result = train(tcfg, log=tlog, max_seconds=budget, init=None if start is None else start.path,
                       progress=lambda s, m: bar.update(task, completed=min(time.perf_counter() - t0, budget),
                                                        loss=f"{m['loss']:.3g}", step=s))
    result["init"] = None if start is None else {"model": start.name, "version": start.version,
                                                  "distribution": start.distribution, "grippers": list(start.grippers)}
    return result, tlog.path


def _sample(result, scene, cloud, cfg: DemoConfig, log, console) -> dict[tuple[str, str], GraspSet]:
    """Grasps for every gripper on the held-out scene, plain and collision-aware, with their flow paths."""
    import jax

    from kinflow.core.flow import time_grid
    from kinflow.core.train import assign_objects, load_model, make_sampler, to_grasp_set

    net, tcfg, _ = load_model(result["checkpoint"])
    missing = [g for g in cfg.grippers if g not in net.grippers]
    if missing:
        raise DatagenError(f"{result['checkpoint']}: the model has no {missing} (trained for {list(net.grippers)})")
    pts = jax.numpy.asarray(cloud.points)
    times = time_grid(SAMPLE_STEPS, tcfg.flow.t_max)
    out = {}
    with _bar(console, "") as bar:
        task = bar.add_task(f"sampling ({cfg.samples} grasps each, {SAMPLE_STEPS} flow steps)",
                            total=len(cfg.grippers) * len(MODES))
        for g in cfg.grippers:
            for mode in MODES:
                t0 = time.perf_counter()
                sampler = make_sampler(net, g, n=cfg.samples, flow=tcfg.flow, steps=SAMPLE_STEPS, dummy=tcfg.dummy,
                                       collision_guidance=mode == "guided", contact_guidance=mode == "guided",
                                       table_height=scene.table.height,
                                       return_path=True)
                state, path = sampler(pts, jax.random.PRNGKey(cfg.seed))  # one prior draw for both modes
                gs = to_grasp_set(g, state, path, scene_id=scene.id, times=times)
                out[(g, mode)] = assign_objects(gs, cloud.points, cloud.object_index, cloud.object_ids)
                dt = time.perf_counter() - t0
                log.event("sampled", f"{g} ({mode}): {len(gs)} grasps in {dt:.1f} s", gripper=g, guidance=mode,
                          n=len(gs), seconds=dt, steps=SAMPLE_STEPS)
                bar.advance(task)
    return out


def _njd(spec, dofs, held) -> float | None:
    """NJD over the held grasps; None when it is undefined (fewer than two held, or 0 DoF)."""
    from kinflow.eval import njd_of

    if int(np.sum(held)) < 2 or not spec.n_dofs:
        return None
    v = njd_of(spec, dofs, held)
    return v if math.isfinite(v) else None


def _evaluate(sampled, scene, cloud, base_dir: Path, report_dir: Path, cfg: DemoConfig, log, console):
    """Collision check and lift test of every sampled set; each is saved with its verdicts."""
    from kinflow.core import registry
    from kinflow.core.train import closing_occupancy
    from kinflow.eval import collision_check, lift_test, success_rate

    from ._benchmark import OCCUPIED

    ecfg = cfg.eval_config()
    table = scene.table.height if scene.table is not None else None
    rows, results, files = {}, {}, {}
    total = 2 * sum(len(gs) for gs in sampled.values())
    with _bar(console, "grasps") as bar:
        task = bar.add_task(f"evaluation (collision check + lift test, {'quick' if cfg.quick_eval else 'reference'} "
                            f"protocol, {cfg.backend})", total=total)
        done = 0
        for k, ((g, mode), gs) in enumerate(sampled.items()):
            spec = registry.get(g)
            t0 = time.perf_counter()
            col = collision_check(scene, spec, gs, ecfg, backend=cfg.backend, base_dir=base_dir,
                                  progress=lambda d, _t, b=done: bar.update(task, completed=b + d))
            done += len(gs)
            lift = lift_test(scene, spec, gs, ecfg, backend=cfg.backend, base_dir=base_dir,
                             progress=lambda d, _t, b=done: bar.update(task, completed=b + d))
            done += len(gs)
            bar.update(task, completed=done)
            held = lift.success
            extra = {**gs.extra, "outcome_lift": lift.codes, "reason_lift": np.asarray(lift.reasons),
                     "outcome_collision": col.codes, "reason_collision": np.asarray(col.reasons)}
            scored = GraspSet(g, gs.poses, gs.dofs, gs.object_ids, held.astype(np.int8), gs.scores, gs.gripper_version,
                              gs.scene_id, extra)
            name = f"{g}-{mode}.npz"
            scored.save(report_dir / name)
            files.setdefault(g, {})[mode] = name
            sr, cr = success_rate(held), success_rate(~col.success)
            e = {"n": len(gs), "held": int(held.sum()), "success_rate": sr.rate, "success_ci95": [sr.low, sr.high],
                 "collision_rate": cr.rate, "njd": _njd(spec, gs.dofs, held), "outcomes": lift.counts(),
                 "collision_outcomes": col.counts(), "seconds": time.perf_counter() - t0}
            # the collision-free grasps whose closing region holds OCCUPIED cloud points (`--min-occupancy`)
            occ = col.success & (closing_occupancy(gs, cloud.points, table_height=table) >= OCCUPIED)
            e["occupied"] = {"min_points": OCCUPIED, "lift_tested": int(occ.sum()), "held": int((occ & held).sum())}
            rows.setdefault(g, {})[mode] = e
            results[(g, mode)] = (scored, lift)
            log.log_metrics(k, gripper=g, guidance=mode, **{key: e[key] for key in
                                                            ("n", "held", "success_rate", "collision_rate", "njd", "seconds")})
            log.event("evaluated", f"{g} ({mode}): {e['held']} of {e['n']} held, collision {100 * cr.rate:.0f} %",
                      gripper=g, guidance=mode, **e)
    return rows, results, files


def run_demo(out: Path, cfg: DemoConfig, console) -> dict:
    """Run every stage into ``out``; returns the report dict (also written as report/report.json).

    The report folder is built as ``report.partial`` and renamed to ``report`` at the end, so a
    killed run leaves the previous report whole.
    """
    from kinflow.core import Dataset, read_run
    from kinflow.core._runlog import to_jsonable
    from kinflow.core.cli import run_log

    from ._demo_data import build_data
    from ._demo_report import markdown, render_report, render_shipped
    from ._shipped import shipped_rows

    t_all = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_folder(out, cfg)
    work = out / "report.partial"
    shutil.rmtree(work, ignore_errors=True)
    (work / "logs").mkdir(parents=True)
    timings = {}
    with run_log("demo", {**cfg.model_dump(mode="json"), "out": str(out)}) as log:
        with _stage("shipped", "demo 1/6: the installed models on fresh scenes (paper protocol)", log, timings, console):
            with _bar(console, "scenes") as bar:
                task = bar.add_task("sample until collision-free, lift test", total=None)

                def advance(g, sid, row, total):
                    t = bar.tasks[task]
                    if t.total != total or t.completed >= total:  # each model's benchmark counts from 0
                        bar.reset(task, total=total)
                    bar.update(task, description=f"{g}: sample until collision-free, lift test")
                    bar.advance(task)

                shipped = shipped_rows(out, work, cfg, log, advance)
            shipped_images = render_shipped(work, shipped)
        with _stage("data", "demo 2/6: scenes and validated grasp data", log, timings, console):
            data = build_data(out / "data", cfg, log, console)
        with _stage("train", "demo 3/6: training", log, timings, console):
            result, train_log = _train(out, cfg, list(cfg.grippers), console)
        with _stage("sample", "demo 4/6: sampling on a held-out scene", log, timings, console):
            scene, cloud, held_dir = _held_out(out, cfg)
            log.point_cloud("/heldout/cloud", cloud.points)
            sampled = _sample(result, scene, cloud, cfg, log, console)
        with _stage("eval", "demo 5/6: evaluation (kinflow-eval)", log, timings, console):
            rows, results, files = _evaluate(sampled, scene, cloud, held_dir, work, cfg, log, console)
        with _stage("report", "demo 6/6: report", log, timings, console):
            images = {"shipped": shipped_images, **render_report(work, out, cfg, data, train_log, scene, cloud, held_dir,
                                                                  results)}
        timings["total_s"] = time.perf_counter() - t_all
        ds = Dataset(out / "data")
        loss = result["metrics"].get("loss")
        steps, step_s = read_run(train_log).metric("step_time_s")
        first_step_s = float(step_s[0]) if len(steps) and steps[0] == 0 else None  # compiles the step
        rep = {"kind": "kinflow-demo", "config": cfg.model_dump(mode="json"),
               "judge": {"protocol": "quick" if cfg.quick_eval else "reference", "backend": cfg.backend,
                         "config": cfg.eval_config().model_dump(mode="json")},
               "dataset": ds.info(), "data": data, "trained_on": list(cfg.grippers),
               "training": {"steps": result["step"], "final_loss": loss, "checkpoint": str(result["checkpoint"]),
                            "init": result["init"],
                            "model": cfg.model, "first_step_s": first_step_s},
               "heldout": {"scene": "../heldout/heldout.json", "cloud": "../heldout/heldout.cloud.npz",
                           "objects": [p.object.id for p in scene.objects]},
               "shipped": shipped, "results": rows, "grasp_files": files, "timings": timings, "images": images,
               "logs": [f"logs/{Path(log.path).name}", f"logs/{Path(train_log).name}"]}
        rep = to_jsonable(rep)  # NaN → null
        body = json.dumps(rep, indent=1, allow_nan=False).encode()
        atomic_write_bytes(work / "report.json", body)
        atomic_write_bytes(work / "README.md", markdown(rep).encode())
        log.event("results", "per gripper and guidance: success, collision, NJD", results=rows, timings=timings,
                  shipped=shipped["rows"], report=str(out / "report"))
    for p in (log.path, train_log):
        shutil.copy2(p, work / "logs" / Path(p).name)
        read_run(work / "logs" / Path(p).name)  # a copy that reads back, or a clear error now
    final = out / "report"
    shutil.rmtree(final, ignore_errors=True)
    work.rename(final)
    return rep

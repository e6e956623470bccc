"""``kinflow datagen`` (validated grasp data for any gripper), ``kinflow data info|verify|render`` and ``kinflow grippers check``."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Optional

import typer
from pydantic import BaseModel, ConfigDict, Field

from kinflow.core import atomic_write_bytes, hookimpl

data_app = typer.Typer(help="Inspect and check kinflow datasets.", no_args_is_help=True)


@hookimpl
def kinflow_commands(app: typer.Typer) -> None:
    app.command("datagen")(datagen)
    app.add_typer(data_app, name="data")
    for group in app.registered_groups:  # the core CLI's `kinflow grippers` group gets the doctor
        if group.name == "grippers":
            group.typer_instance.command("check")(grippers_check)


def _grippers(arg: str) -> list[str]:
    from kinflow.core import registry

    names = [n for n in registry.names() if registry.get(n).n_dofs] if arg == "all" else [s.strip() for s in arg.split(",")]
    for n in names:
        if registry.get(n).n_dofs == 0:  # registry.get: a clear error for unknown names
            raise typer.BadParameter(f"gripper '{n}' has no DoF: there is nothing to grasp with", param_hint="--gripper")
    return names


class DatagenRecipe(BaseModel):
    """A dataset's recipe in a TOML file: any of ``kinflow datagen``'s data options (``per_placement``
    for ``--per-placement``, ...), a ``[scenes_per_gripper]`` table (a gripper's own scene count;
    ``scenes`` is every other's, and stage 1 makes as many scenes as the largest count) and a
    ``[per_placement_per_gripper]`` table (a gripper's own placement grasps per object and scene;
    ``per_placement`` is every other's)."""

    model_config = ConfigDict(extra="forbid")
    gripper: Optional[str] = None
    scenes: Optional[int] = Field(None, ge=1)
    objects: Optional[str] = None
    seed: Optional[int] = None
    candidates: Optional[int] = Field(None, ge=1)
    per_placement: Optional[int] = Field(None, ge=0)
    placement_impulse: Optional[bool] = None
    keep: Optional[int] = Field(None, ge=1)
    test_fraction: Optional[float] = Field(None, ge=0.0, le=1.0)
    quick: Optional[bool] = None
    points: Optional[int] = Field(None, ge=1)
    resolution: Optional[int] = Field(None, ge=16)
    scenes_per_gripper: dict[str, Annotated[int, Field(ge=1)]] = {}
    per_placement_per_gripper: dict[str, Annotated[int, Field(ge=0)]] = {}


RECIPE_OPTIONS = ("gripper", "scenes", "objects", "seed", "candidates", "per_placement", "placement_impulse", "keep",
                  "test_fraction", "quick", "points", "resolution")
PER_GRIPPER_TABLES = ("scenes_per_gripper", "per_placement_per_gripper")
assert set(DatagenRecipe.model_fields) == {*RECIPE_OPTIONS, *PER_GRIPPER_TABLES}


def load_recipe(path: Path) -> DatagenRecipe:
    """The recipe in ``path``; one error naming the file and the field when it is not one."""
    import tomllib

    from pydantic import ValidationError

    from kinflow.core._scene import first_error

    from ._errors import DatagenError

    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise DatagenError(f"{path}: recipe file not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DatagenError(f"{path}: not valid TOML ({str(exc).splitlines()[0]})") from None
    try:
        return DatagenRecipe.model_validate(data)
    except ValidationError as exc:
        field, msg = first_error(exc)
        raise DatagenError(f"{path}: field '{field}': {msg}") from None


def datagen(
    ctx: typer.Context,
    gripper: str = typer.Option("all", "--gripper", help="a gripper name, a comma-separated list, or 'all'"),
    scenes: int = typer.Option(20, "--scenes", min=1, help="number of cluttered scenes"),
    objects: str = typer.Option("procedural", "--objects", help="'procedural' or a folder (YCB, GSO or meshes)"),
    seed: int = typer.Option(0, "--seed"),
    backend: str = typer.Option("cpu", "--backend", help="cpu (MuJoCo process pool), mjx (GPU) or warp (MuJoCo Warp, GPU)"),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="simulation processes (default: all cores)"),
    jobs: int = typer.Option(1, "--jobs", min=1, help="work units run at once, each in a process of its own; the "
                             "--workers are split between them (the dataset is the same for any count)"),
    object_batch: Optional[int] = typer.Option(
        None, "--object-batch", min=1, help="objects whose contact matching runs in one batched call "
        "(default: 1 when JAX computes on the CPU, 16 on a GPU)"),
    out: Path = typer.Option(..., "-o", "--out", help="dataset folder"),
    candidates: int = typer.Option(512, min=1, help="sampled grasps per object and gripper"),
    per_placement: int = typer.Option(64, "--per-placement", min=0, help="grasps sampled per object for where it "
                                      "lies in each scene, clear of that table and its neighbours, placed beside "
                                      "the object's shared grasps (0: the shared grasps only)"),
    placement_impulse: bool = typer.Option(False, "--placement-impulse", help="impulse-test those placement grasps "
                                           "too before the scene's lift test (folders made before this option)"),
    keep: int = typer.Option(1500, min=1, help="held grasps kept per scene and gripper"),
    test_fraction: float = typer.Option(0.1, min=0.0, max=1.0, help="fraction of scenes held out for testing"),
    quick: bool = typer.Option(False, "--quick", help="short simulations (smoke runs; not the reference protocol)"),
    ray: Optional[str] = typer.Option(None, "--ray", help="Ray cluster address ('local' starts one) for the grasp units"),
    points: int = typer.Option(15_000, min=1, help="points per scene cloud"),
    resolution: int = typer.Option(480, min=16, help="depth image size (pixels)"),
    split: str = typer.Option("all", "--split", help="make only this split's scene units: test (the held-out "
                              "scenes, to judge a model on), train, or all; each unit is the one a whole run "
                              "writes, and a later run with another split adds the rest"),
    recipe: Optional[Path] = typer.Option(None, "--recipe", help="a TOML file of these options and scenes per "
                                          "gripper (configs/training-set.toml); options given here win"),
) -> None:
    """Scenes → per-object grasps (impulse test) → per-scene grasps (collision check, lift test) → dataset."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from kinflow.core import SceneSpec, registry
    from kinflow.core.cli import console, run_log

    from ._commands import generate as generate_scenes
    from kinflow.core._dataset import Dataset, Layout, write_manifest
    from ._errors import DatagenError
    from ._grasp_data import GraspDataConfig, default_object_batch, process_map, ray_map, run_units

    if backend not in ("cpu", "mjx", "warp"):
        raise DatagenError(f"--backend must be cpu, mjx or warp, not '{backend}'")
    if split not in ("all", "train", "test"):
        raise typer.BadParameter(f"must be test, train or all, not '{split}'", param_hint="--split")
    if ray and jobs > 1:
        raise typer.BadParameter("--jobs and --ray both say how units run: give one of them", param_hint="--jobs")
    per_gripper: dict[str, int] = {}
    placement_of: dict[str, int] = {}
    if recipe is not None:
        r = load_recipe(recipe)
        options = RECIPE_OPTIONS  # the command's own parameter names, in the order unpacked below
        given = {k: getattr(r, k) for k in r.model_fields_set & set(options)
                 if getattr(ctx.get_parameter_source(k), "name", None) != "COMMANDLINE"}  # the command line wins
        values = {**{k: ctx.params[k] for k in options}, **given}
        (gripper, scenes, objects, seed, candidates, per_placement, placement_impulse, keep, test_fraction, quick,
         points, resolution) = (values[k] for k in options)
        per_gripper = r.scenes_per_gripper
        if getattr(ctx.get_parameter_source("per_placement"), "name", None) != "COMMANDLINE":
            placement_of = r.per_placement_per_gripper  # --per-placement given here is every gripper's
    names = _grippers(gripper)
    for table in PER_GRIPPER_TABLES:
        if recipe is not None and (unknown := sorted(set(getattr(r, table)) - set(names))):
            raise DatagenError(f"{recipe}: field '{table}.{unknown[0]}': not one of this run's grippers ({', '.join(names)})")
    counts = {g: per_gripper.get(g, scenes) for g in names}  # scenes per gripper: its prefix of the scene list
    scenes = max(counts.values())
    eval_overrides = {}
    if quick:
        from kinflow.eval import EvalConfig

        eval_overrides = EvalConfig.quick().model_dump(mode="json")
    if object_batch is None:
        object_batch = default_object_batch()
    if jobs > 1:
        from kinflow.eval._cpu import default_workers

        workers = max(1, (workers or default_workers()) // jobs)
    cfg = GraspDataConfig(seed=seed, candidates_per_object=candidates, placement_candidates=per_placement,
                          placement_impulse=placement_impulse, keep_per_scene=keep, backend=backend,
                          workers=workers, object_batch=object_batch, eval=eval_overrides)
    lay = Layout(out)
    settings = {"grippers": {n: registry.get(n).version for n in names}, "objects": objects, "seed": seed,
                "config": cfg.model_dump(mode="json", exclude={"workers"}), "points": points, "resolution": resolution,
                # placement grasps per object of the grippers whose count is not config.placement_candidates
                "per_placement_per_gripper": {g: v for g, v in sorted(placement_of.items()) if v != per_placement}}
    path = lay.root / "datagen.json"
    if path.is_file():
        old = json.loads(path.read_text())
        old.setdefault("per_placement_per_gripper", {})  # a folder made before the table: every gripper alike
        from ._commands import settings_differ

        if isinstance(old.get("config"), dict):  # a folder made before a field existed was made as its value here
            old["config"] = {**ADDED_FIELDS, **old["config"]}
            if not old["config"].get("placement_candidates"):  # no placement grasps: nothing was impulse-tested
                old["config"]["placement_impulse"] = cfg.placement_impulse
            _added_contact_fields(old)
        settings_differ(path, {k: old.get(k) for k in settings}, settings)
    lay.root.mkdir(parents=True, exist_ok=True)
    from kinflow.core._dataset import remove_temporaries

    if (stale := remove_temporaries(lay.root)):
        console.print(f"removed {stale} temporary files left by an interrupted run")
    atomic_write_bytes(path, json.dumps(settings, indent=1, sort_keys=True).encode())

    console.rule("stage 1: scenes and point clouds")
    generate_scenes(n=scenes, objects=objects, seed=seed, out=lay.scenes_dir, start=0, min_objects=1, max_objects=7,
                    cloud=True, views="ring", n_views=None, resolution=resolution, points=points, noise=0.0, hulls="auto",
                    jobs=jobs)
    scene_list = [SceneSpec.load(p) for p in sorted(lay.scenes_dir.glob("scene_*.json"))][:scenes]
    from kinflow.core._dataset import split_of

    chosen = {s.id for s in scene_list if split == "all" or split_of(s.id, test_fraction) == split}
    if not chosen:
        raise DatagenError(f"--split {split}: none of the {len(scene_list)} scenes is in it (--test-fraction {test_fraction})")

    def scenes_of(g):
        return [s for s in scene_list[: counts[g]] if s.id in chosen]

    def objects_of(g):
        return {p.object.id for s in scenes_of(g) for p in s.objects}
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    mapper = ray_map(ray) if ray else process_map(jobs) if jobs > 1 else None
    with run_log("datagen", {**settings, "out": str(out), "scenes": scenes, "scenes_per_gripper": counts, "split": split, "ray": ray,
                             "jobs": jobs, "recipe": None if recipe is None else str(recipe)}) as log, \
            Progress(*columns, console=console) as bar:
        t_obj = bar.add_task("stage 2: object grasps (sample + impulse test)", total=sum(len(objects_of(g)) for g in names))
        t_scene = bar.add_task("stage 3: scene grasps (collision + lift test)", total=sum(len(scenes_of(g)) for g in names))
        done = {"object": sum(lay.object_grasps(o, g).is_file() for g in names for o in objects_of(g)),
                "scene": sum(lay.grasps(s.id, g).is_file() for g in names for s in scenes_of(g))}
        bar.update(t_obj, completed=done["object"])
        bar.update(t_scene, completed=done["scene"])
        t0 = {"object": time.perf_counter(), "scene": None}
        count = {"object": 0, "scene": 0}

        def on_unit(stage, name, g, y):
            if stage == "scene" and t0["scene"] is None:
                t0["scene"] = time.perf_counter()
            count[stage] += 1
            elapsed = time.perf_counter() - (t0[stage] or time.perf_counter())
            log.log_metrics(count["object"] + count["scene"], stage=stage, gripper=g, unit=name,
                            units_per_s=count[stage] / max(elapsed, 1e-9),
                            **{k: v for k, v in y.items() if isinstance(v, (int, float))})
            if y.get("reasons"):
                log.event("reasons", f"{stage} unit {name} / {g}", stage=stage, gripper=g, unit=name,
                          reasons=y["reasons"])
            bar.advance(t_obj if stage == "object" else t_scene)

        placements = {g: settings["per_placement_per_gripper"].get(g, per_placement) for g in names}
        for n, k in sorted({(counts[g], placements[g]) for g in names}, reverse=True):
            # grippers of one scene count and one placement count share a call
            run_units(out, scene_list[:n], [g for g in names if (counts[g], placements[g]) == (n, k)],
                      cfg.model_copy(update={"placement_candidates": k}), base_dir=lay.scenes_dir,
                      on_unit=on_unit, map_fn=mapper, only=None if split == "all" else chosen)
        manifest = write_manifest(out, config=settings, grippers=settings["grippers"], test_fraction=test_fraction,
                                  scenes=[s.id for s in scene_list[: max(counts.values())] if s.id in chosen])
        info = Dataset(out).info()
        log.event("dataset", f"wrote {lay.manifest}", info=info)
    _print_info(info)
    console.print(f"[green]dataset[/]: {len(manifest['scenes'])} scenes in {out}/  (run log: {log.path})")


def _print_info(info: dict) -> None:
    from rich.table import Table

    from kinflow.core.cli import console

    t = Table(title=f"{info['scenes']} scenes ({', '.join(f'{k} {v}' for k, v in sorted(info['splits'].items()))})")
    stages = ("candidates", "impulse_stable", "placement_candidates", "placement_impulse_stable", "transferred",
              "collision_free", "lift_tested", "held")
    heads = {"placement_candidates": "placement cand.", "placement_impulse_stable": "placement stable"}
    for col in ("gripper", "scenes", *stages):
        t.add_column(heads.get(col, col))
    for g, y in info["grippers"].items():
        t.add_row(g, str(y.get("scenes", 0)), *(str(int(y.get(s, 0))) for s in stages))
    console.print(t)
    print_losses(info)


# GraspDataConfig fields added after datasets were made, with the value that reproduces those datasets
# (a folder made before placement grasps extends with --per-placement 0, one made while they were
# impulse-tested with --placement-impulse)
ADDED_FIELDS = {"placement_candidates": 0, "neighbour_clearance": 0.002, "placement_impulse": True}


def _added_contact_fields(old: dict) -> None:
    """Contact-matching fields that came after datasets were made. ``contact.finger_gap`` (the finger
    pre-close, on by default since) acts on contact matching only: a folder of parallel jaws reads as
    today's default under any value, a hand's folder made before it was made without (None), so
    resuming it with today's default is refused. ``contact.seed_up_min`` (table-facing seeds of a
    placement search): a folder whose grippers never ran a contact-matching placement search
    (parallel jaws, or ``placement_candidates`` 0) is the same under any value and reads as today's
    default; one that did was made with seeds everywhere (-1), so resuming it is refused too."""
    from kinflow.core import registry

    from ._contact_matching import ContactMatchingConfig
    from ._gripper_frame import is_parallel_jaw

    contact = old["config"].get("contact")
    if not isinstance(contact, dict):
        return
    hands = [g for g in old.get("grippers") or {} if g in registry.names() and not is_parallel_jaw(registry.get(g))]
    if not hands:  # the finger pre-close acts on contact matching only: a jaws-only folder is today's under any value
        contact["finger_gap"] = ContactMatchingConfig.model_fields["finger_gap"].default
    elif "finger_gap" not in contact:  # a hand's folder made before it existed was made without it
        contact["finger_gap"] = None
    if "seed_up_min" in contact:
        return
    searched = bool(old["config"].get("placement_candidates")) and bool(hands)
    contact["seed_up_min"] = -1.0 if searched else ContactMatchingConfig.model_fields["seed_up_min"].default


# the judge stage whose reasons explain each yield step, and the step's survivors
_LOSS_STAGES = (("table", "table_clear", "pre-grasp clear of the table"), ("impulse", "impulse_stable", "impulse test"),
                ("placement", "placement_candidates", "placement search (its table and neighbours)"),
                ("placement_impulse", "placement_impulse_stable", "placement impulse test"),
                ("collision", "collision_free", "collision check in clutter"), ("lift", "held", "lift test"))


def print_losses(info: dict, k: int = 3) -> None:
    """Per gripper and stage, the top failure reasons; a warning for a stage no grasp survived."""
    from rich.table import Table

    from kinflow.core.cli import console
    from kinflow.eval import reason_hint, top_reasons

    t = Table(title="where grasps were lost (top reasons per stage)")
    for col in ("gripper", "stage", "lost", "top reasons"):
        t.add_column(col)
    warnings = []
    for g, y in info["grippers"].items():
        reasons = y.get("reasons", {})
        for stage, survivors, label in _LOSS_STAGES:
            top = top_reasons(reasons.get(stage, {}), k)
            lost = sum(n for _, n in top_reasons(reasons.get(stage, {}), 1000))
            if not top:
                continue
            text = ", ".join(f"{r} {n}" for r, n in top)
            hits: dict[str, int] = {}
            for r, n in reasons.get(stage, {}).items():
                if "/" in r:
                    hits[r.split("/", 1)[1]] = hits.get(r.split("/", 1)[1], 0) + n
            if hits:
                text += " (hit " + ", ".join(f"{h} {n}" for h, n in sorted(hits.items(), key=lambda kv: -kv[1])) + ")"
            t.add_row(g, label, str(lost), text)
            if int(y.get(survivors, 0)) == 0:
                hint = reason_hint(top[0][0])
                warnings.append(f"[yellow]warning[/]: {g}: no grasp survived the {label}; mostly {top[0][0]} "
                                f"({top[0][1]})" + (f": {hint}" if hint else ""))
    if t.row_count:
        console.print(t)
    for w in warnings:
        console.print(w)


@data_app.command("info")
def info(folder: Path = typer.Argument(..., help="dataset folder")) -> None:
    """Scenes, splits and per-stage yields per gripper."""
    from kinflow.core._dataset import Dataset

    _print_info(Dataset(folder).info())


@data_app.command("merge")
def merge(
    folders: list[Path] = typer.Argument(..., help="dataset folders made on the same scenes, one per gripper (or gripper set)"),
    out: Path = typer.Option(..., "-o", "--out", help="the merged dataset's folder (new or empty)"),
) -> None:
    """One dataset from several made on the same scenes for different grippers (train them together)."""
    from kinflow.core import Dataset, merge_datasets
    from kinflow.core.cli import console

    m = merge_datasets(folders, out)
    _print_info(Dataset(out).info())
    console.print(f"[green]merged[/] {len(folders)} datasets: {len(m['scenes'])} scenes, grippers "
                  f"{', '.join(sorted(m['grippers']))}, in {out}/")


@data_app.command("verify")
def verify(folder: Path = typer.Argument(..., help="dataset folder")) -> None:
    """Check every file against the manifest's checksums and schemas; name each bad file."""
    from kinflow.core.cli import console, err_console

    from kinflow.core._dataset import Dataset

    ds = Dataset(folder)
    problems = ds.verify()
    n = len(ds.manifest["checksums"])
    if problems:
        for p in problems:
            err_console.print(f"[red]bad[/]: {p}")
        err_console.print(f"{len(problems)} of {n} files failed verification")
        raise typer.Exit(1)
    console.print(f"[green]ok[/]: {n} files match the manifest")


@data_app.command("render")
def render(
    folder: Path = typer.Argument(..., help="dataset folder"),
    scene: str = typer.Option(..., "--scene", help="scene id"),
    gripper: str = typer.Option(..., "--gripper"),
    n: int = typer.Option(12, "-n", help="grasps drawn"),
    out: Path = typer.Option(Path("grasps.png"), "-o", "--out"),
    seed: int = typer.Option(0),
) -> None:
    """A picture of a scene's point cloud with a sample of its held grasps drawn as the gripper."""
    from kinflow.core.cli import console, run_log

    from kinflow.core._dataset import Dataset
    from ._render_grasps import render_dataset_grasps

    ds = Dataset(folder)
    with run_log("data-render", {"folder": str(folder), "scene": scene, "gripper": gripper, "n": n}) as log:
        path = render_dataset_grasps(ds, scene, gripper, out, n=n, seed=seed)
        log.event("artifact", f"wrote {path}", path=str(path))
    console.print(f"wrote {path}  (run log: {log.path})")


def grippers_check(
    name: str = typer.Argument(..., help="a registered gripper, or a gripper spec file (.yaml / .json)"),
    candidates: int = typer.Option(32, "--candidates", help="sampler candidates judged on a 5 cm box (0: skip)"),
    seed: int = typer.Option(0, "--seed"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="also write the findings to this JSON file"),
) -> None:
    """The plugin author's doctor: spec and URDF, kinematics, nothing in front of the pads, closing on a
    0.3 kg box (contact, penetration, squeeze force), sampler candidates judged; exit 1 on a failure."""
    from rich.table import Table

    from kinflow.core import GripperSpec, registry
    from kinflow.core.cli import console, run_log

    from ._check import as_json, check_gripper

    path = Path(name)
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        spec = GripperSpec.from_file(path)
    else:
        spec = registry.get(name)
    spec.tree  # the URDF loads (a clear error naming the file otherwise)
    with run_log("grippers-check", {"gripper": spec.name, "source": spec.source, "candidates": candidates, "seed": seed}) as log, \
            console.status(f"checking {spec.name}") as status:
        findings = check_gripper(spec, candidates=candidates, seed=seed,
                                 on_check=lambda c: status.update(f"checking {spec.name}: {c}"))
        report = as_json(spec, findings)
        log.event("check", f"{spec.name}: {'ok' if report['ok'] else 'failed'}", **report)
    style = {"ok": "green", "warn": "yellow", "fail": "red"}
    table = Table(title=f"kinflow grippers check {spec.name} ({spec.version}, {spec.source})")
    for col in ("check", "result", "measured"):
        table.add_column(col, overflow="fold")
    for f in findings:
        table.add_row(f.check, f"[{style[f.status]}]{f.status}[/]", f.detail)
    console.print(table)
    for f in findings:
        if f.status != "ok" and f.hint:
            console.print(f"[{style[f.status]}]{f.check}[/]: {f.hint}", highlight=False)
    if json_out is not None:
        atomic_write_bytes(json_out, json.dumps(report, indent=1).encode())
    n_fail = sum(f.status == "fail" for f in findings)
    console.print(f"[{'red' if n_fail else 'green'}]{spec.name}: {n_fail} failed, "
                  f"{sum(f.status == 'warn' for f in findings)} warnings, {sum(f.status == 'ok' for f in findings)} ok[/]")
    if n_fail:
        raise typer.Exit(1)

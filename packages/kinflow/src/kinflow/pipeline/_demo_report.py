"""The demo's report: PNG renders (the shipped model's grasps on fresh scenes, scenes, loss curve,
sampled grasps) and the Markdown page."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._benchmark import OCCUPIED, _occupied

GUIDANCE = {"plain": "none", "guided": "collision-aware and contact"}
TRAIN_SCENE_RENDERS = 2  # training scenes drawn beside the held-out one
GRASP_PANELS = 4  # held and failed grasps drawn per sampled set, each


def _loss_png(log_path: Path, out: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from kinflow.core import read_run
    from kinflow.core._render import save_figure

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
    return save_figure(fig, out, 110)


def render_shipped(report_dir: Path, shipped: dict) -> list[str]:
    """Per gripper a shipped model knows: up to four held and four failed grasps on the fresh scene
    with the most held ones (their lift-test verdicts as captions)."""
    from kinflow.core import Dataset, GraspSet, Layout, registry
    from kinflow.eval import render_grasps

    names = []
    for g, row in shipped["rows"].items():
        if row.get("model") is None or not row.get("scenes"):
            continue
        info = shipped["models"][row["model"]]
        folder = report_dir / "shipped" / row["model"] / "grasps"
        sets = {p.stem.removeprefix(f"{g}-"): GraspSet.load(p) for p in sorted(folder.glob(f"{g}-*.npz"))}
        if not sets:
            continue
        sid, gs = max(sets.items(), key=lambda kv: int((kv[1].labels == 1).sum()))
        held = gs.labels == 1
        idx = [int(i) for i in np.flatnonzero(held)[:GRASP_PANELS]] + [int(i) for i in np.flatnonzero(~held)[:GRASP_PANELS]]
        ds = Dataset(info["data"])
        p = render_grasps(ds.scene(sid), registry.get(g), gs, idx, report_dir / f"shipped-{g}-grasps.png",
                          labels=["held" if held[i] else str(gs.extra["reason_lift"][i]) for i in idx],
                          base_dir=Layout(ds.root).scenes_dir,
                          title=f"{g}, model {row['model']}: {int(held.sum())} of {len(gs)} held on fresh scene {sid}")
        names.append(p.name)
    return names


def render_report(report_dir: Path, out: Path, cfg, data: dict, train_log: Path, scene, cloud, held_dir: Path,
                  results: dict) -> dict[str, list[str]]:
    """Write the report's PNGs; returns their file names by kind (``scenes``, ``training``, ``grasps``)."""
    from kinflow.core import SceneSpec, registry
    from kinflow.core._dataset import Layout
    from kinflow.eval import render_grasps

    from kinflow.datagen import PointCloud, render_scene

    images = {"scenes": [], "training": [], "grasps": []}
    images["scenes"].append(render_scene(scene, cloud, report_dir / "scene-heldout.png", base_dir=held_dir).name)
    lay = Layout(out / "data")
    for sid in data["scenes"][:TRAIN_SCENE_RENDERS]:
        p = render_scene(SceneSpec.load(lay.scene(sid)), PointCloud.load(lay.cloud(sid)),
                         report_dir / f"scene-train-{sid}.png", base_dir=lay.scenes_dir)
        images["scenes"].append(p.name)
    loss = _loss_png(train_log, report_dir / "loss.png")
    if loss is not None:
        images["training"].append(loss.name)
    for (g, mode), (gs, lift) in results.items():
        held = lift.success
        idx = [int(i) for i in np.flatnonzero(held)[:GRASP_PANELS]] + [int(i) for i in np.flatnonzero(~held)[:GRASP_PANELS]]
        if not idx:
            continue
        reasons = lift.reasons
        p = render_grasps(scene, registry.get(g), gs, idx, report_dir / f"{g}-{mode}-grasps.png",
                          labels=["held" if held[i] else reasons[i] for i in idx], base_dir=held_dir,
                          title=f"{g}, {GUIDANCE[mode]} guidance: {int(held.sum())} of {len(gs)} held "
                                "(sampled on the held-out scene)")
        images["grasps"].append(p.name)
    return images


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def _njd(x) -> str:
    return "–" if x is None else f"{x:.3f}"


def result_line(g: str, mode: str, e: dict) -> str:
    """One line of the summary the demo prints: success, collision rate and NJD of a sampled set."""
    return (f"{g:8s} {GUIDANCE[mode] + ' guidance':38s} success {_pct(e['success_rate']):>5s} % "
            f"[{_pct(e['success_ci95'][0])}, {_pct(e['success_ci95'][1])}]  collision {_pct(e['collision_rate']):>5s} %  "
            f"NJD {_njd(e['njd'])}")


def _judge(rep: dict) -> str:
    j = rep["judge"]
    c = j["config"]
    if j["protocol"] == "quick":
        return (f"Judged by kinflow-eval ({j['backend']}) with the **quick protocol** (`EvalConfig.quick()`: "
                f"{c['close_steps']} closing steps, a {100 * c['lift_height']:g} cm lift over {c['lift_steps']} "
                "steps), not the reference protocol, so these rates are not comparable with published ones.")
    return f"Judged by kinflow-eval ({j['backend']}) with the reference protocol (`EvalConfig()`)."


def shipped_line(g: str, row: dict) -> str:
    """One line of the summary the demo prints for an installed model on the fresh scenes."""
    paper = row.get("paper")
    ref = f"  (paper: {paper['me']:.1f} %)" if paper else ""
    if row.get("model") is None:
        return f"{g:8s} no installed model knows it{ref}"
    skipped = f" (+{row['ungraspable_skipped']} ungraspable)" if row.get("ungraspable_skipped") else ""
    if not row.get("scenes"):
        return f"{g:8s} model {row['model']:12s} no fresh scene holds a grasp of it in the data{skipped}{ref}"
    lo, hi = row["success_ci95"]
    occ = row.get("occupied") or {}
    occupied = (f"  closing on ≥ {occ['min_points']} cloud points: {_pct(occ['held'] / occ['lift_tested'])} %"
                if occ.get("lift_tested") else "")
    return (f"{g:8s} model {row['model']:12s} success {_pct(row['success_rate']):>5s} % [{_pct(lo)}, {_pct(hi)}] "
            f"over {row['scenes']} fresh scenes{skipped}  NJD {_njd(row['njd'])}{occupied}{ref}")


def _shipped_lines(rep: dict) -> list[str]:
    sh = rep["shipped"]
    if not sh["models"]:
        return ["No installed model knows these grippers (`pip install kinflow-models`), or `fresh_scenes` is 0.", ""]
    n, target = len(sh["scenes"]), rep["config"]["fresh_target"]
    lines = ["## The installed models on fresh scenes", "",
             f"{n} procedural scenes drawn of objects no shipped model was trained on (procedural seed "
             f"{sh['object_seed']}), judged with the reference protocol (`EvalConfig()`, "
             f"{rep['judge']['backend']} judge): grasps sampled with collision-aware and contact guidance in rounds of 100 until "
             f"{target} per scene are collision-free (the paper: 100), those lift-tested. The interval is a "
             "scene-level bootstrap. As the paper's test set (scenes of its dataset, objects with stable grasps), "
             f"an object is placed only when some judged gripper holds at least {sh.get('graspable_min', 2)} of "
             f"{sh.get('graspable_candidates', 32)} sampled grasps of it in the impulse test, and a gripper is "
             "judged only on the scenes in which the data generator holds a grasp for it (its units: "
             f"{sh.get('graspable_candidates', 32)} table-aware candidates per object, impulse test, the scene's "
             "collision check, lift tests); the scenes it skips are counted (\"+N ungraspable\").", "",
             "| gripper | model | scenes | success % [95 % CI] | NJD | raw % | collisions before filtering % | "
             f"held / lift-tested | of them, ≥ {OCCUPIED} cloud points in the closing region | paper ME success % / NJD | "
             "paper SE success % |",
             "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for g, r in sh["rows"].items():
        p = r.get("paper")
        paper = f"{p['me']:.1f} / {p['njd']:.3f} | {p['se']:.1f}" if p else "– | –"
        if r.get("model") is None:
            lines.append(f"| {g} | none installed | – | – | – | – | – | – | – | {paper} |")
            continue
        skipped = f" (+{r['ungraspable_skipped']} ungraspable)" if r.get("ungraspable_skipped") else ""
        if not r.get("scenes"):
            lines.append(f"| {g} | {r['model']} | 0{skipped} | – | – | – | – | – | – | {paper} |")
            continue
        lo, hi = r["success_ci95"]
        lines.append(f"| {g} | {r['model']} | {r['scenes']}{skipped} | {_pct(r['success_rate'])} [{_pct(lo)}, {_pct(hi)}] | "
                     f"{_njd(r['njd'])} | {_pct(r['raw_rate'])} | {_pct(r['collision_rate'])} | {r['held']} / "
                     f"{r['lift_tested']} | {_occupied(r)} | {paper} |")
    lines += ["", "Paper: its Table I (ME: the multi-embodiment model; SE: single-embodiment models), 10 held-out "
              "scenes × 100 collision-free grasps. The closing-region column reads the same lift tests: the grasps "
              "whose closing region (within 1 cm of the segments from each contact point to their centroid) holds at "
              f"least {OCCUPIED} cloud points, as `kinflow sample --min-occupancy {OCCUPIED}` keeps. Per-model tables: "
              + ", ".join(f"[`{m['benchmark']}`]({m['benchmark']})" for m in sh["models"].values()) + ".", ""]
    return lines


def markdown(rep: dict) -> str:
    t, tr, d = rep["timings"], rep["training"], rep["dataset"]
    loss = "–" if tr["final_loss"] is None else f"{tr['final_loss']:.3g}"
    cfg = rep["config"]
    first = "" if tr.get("first_step_s") is None else f", of which the first step, compiling, took {tr['first_step_s']:.0f} s"
    lines = ["# kinflow demo report", ""] + _shipped_lines(rep) + [
             "## The short pipeline", "",
             (f"Fine-tuned the installed model {tr['init']['model']} {tr['init']['version']} (trained for "
              f"{', '.join(g for g in tr['init']['grippers'] if g != 'dummy')}; a gripper it lacks starts fresh) "
              if tr.get("init") else f"Trained the {tr['model']} flow network from random weights ")
             + f"on {', '.join(rep['trained_on'])} for {tr['steps']} "
             f"step{'' if tr['steps'] == 1 else 's'} ({cfg['minutes']:g} min budget{first}; final loss {loss}); "
             f"sampled {cfg['samples']} grasps per gripper on a "
             f"held-out scene ({', '.join(rep['heldout']['objects'])}), without and with collision-aware and contact guidance "
             "(the same prior samples for both).", "", _judge(rep), "",
             "| gripper | guidance | success % [95 % CI] | collision % | NJD | held / sampled | held of the "
             f"collision-free ones with ≥ {OCCUPIED} cloud points in the closing region |",
             "|---|---|---|---:|---:|---:|---:|"]
    for g, r in rep["results"].items():
        for mode, e in r.items():
            ci = e["success_ci95"]
            lines.append(f"| {g} | {GUIDANCE[mode]} | {_pct(e['success_rate'])} [{_pct(ci[0])}, {_pct(ci[1])}] | "
                         f"{_pct(e['collision_rate'])} | {_njd(e['njd'])} | {e['held']} / {e['n']} | {_occupied(e)} |")
    lines += ["", "NJD (normalised joint diversity) is taken over the held grasps; – where fewer than two were held.",
              "", f"## Dataset: {d['scenes']} scenes", "",
              f"{cfg['scenes']} scenes of 1–7 procedural objects, then extra scenes of "
              f"{cfg['topup_objects'][0]}–{cfg['topup_objects'][1]} objects for a gripper with fewer than "
              f"{cfg['min_held']} held grasps, drawn from the objects it has impulse-stable grasps on.", "",
              "| gripper | scenes | extra scenes | candidates | impulse-stable | collision-free | held |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for g, y in d["grippers"].items():
        lines.append(f"| {g} | {int(y.get('scenes', 0))} | {rep['data']['extra_scenes'].get(g, 0)} | "
                     f"{int(y.get('candidates', 0))} | {int(y.get('impulse_stable', 0))} | "
                     f"{int(y.get('collision_free', 0))} | {int(y.get('held', 0))} |")
    lines += ["", f"Time: installed models on fresh scenes {t['shipped_s']:.0f} s, data {t['data_s']:.0f} s, "
              f"training {t['train_s']:.0f} s, sampling {t['sample_s']:.0f} s, "
              f"evaluation {t['eval_s']:.0f} s, report {t['report_s']:.0f} s; total {t['total_s'] / 60:.1f} min.", ""]
    img = rep["images"]
    if img.get("shipped"):
        lines += ["## Grasps of the installed models on fresh scenes", "",
                  "Up to four held and four failed grasps, with the lift test's verdict:", ""]
        lines += [f"![{Path(p).stem}]({p})" for p in img["shipped"]] + [""]
    lines += ["## Scenes", "", "The held-out scene, then training scenes (geometry left, point cloud right):", ""]
    lines += [f"![{Path(p).stem}]({p})" for p in img["scenes"]]
    lines += ["", "## Training", ""] + [f"![{Path(p).stem}]({p})" for p in img["training"]]
    lines += ["", "## Sampled grasps", "", "Up to four held and four failed grasps of each set, with the lift test's "
              "verdict:", ""] + [f"![{Path(p).stem}]({p})" for p in img["grasps"]]
    lines += ["", "## Files", "",
              "The sampled grasps with their verdicts (`extra.outcome_lift`, `extra.outcome_collision`) and flow "
              "paths (`extra.path_poses`, `extra.path_dofs`, `extra.path_times`): "
              + ", ".join(f"`{f}`" for fs in rep["grasp_files"].values() for f in fs.values())
              + ". `kinflow view` on this folder shows them on the held-out scene, coloured by outcome, with a "
              "slider over flow time.", "", "Run logs (MCAP, open in Foxglove):", ""]
    lines += [f"- [`{p}`]({p})" for p in rep["logs"]]
    return "\n".join(lines) + "\n"

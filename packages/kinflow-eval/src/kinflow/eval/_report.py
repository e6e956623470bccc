"""The report of an evaluation run: results NPZ per protocol, JSON, Markdown and PNG renders."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from kinflow.core import atomic_write_bytes

from ._metrics import collision_rate, njd_of, success_rate, table_markdown
from ._results import GraspResults

MAIN_ORDER = ("lift", "impulse", "collision")


def _num(x):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else x


def report_dict(results: dict[str, GraspResults], spec, grasps) -> dict:
    """Metrics of each protocol: success rate (95 % bootstrap CI), collision rate, NJD of held grasps."""
    out = {"gripper": spec.name, "gripper_version": spec.version, "n_grasps": len(grasps), "protocols": {}}
    coll = results.get("collision")
    for name, r in results.items():
        rate = success_rate(r.success)
        entry = {**r.summary(), "success_rate": _num(rate.rate), "success_ci95": [_num(rate.low), _num(rate.high)],
                 "collision_rate": _num(collision_rate(r).rate), "njd": _num(njd_of(spec, grasps.dofs, r.success))}
        if coll is not None and name != "collision":
            free = coll.success
            sub = success_rate(r.success[free])
            entry["success_rate_collision_free"] = _num(sub.rate)
            entry["success_ci95_collision_free"] = [_num(sub.low), _num(sub.high)]
            entry["n_collision_free"] = int(free.sum())
        out["protocols"][name] = entry
    return out


def _markdown(rep: dict, results: dict[str, GraspResults], images: list[str]) -> str:
    lines = [f"# kinflow eval: {rep['gripper']} ({rep['n_grasps']} grasps)", ""]
    lines += ["| protocol | backend | held / free | success % [95 % CI] | collision % | NJD (held) |",
              "|---|---|---:|---|---:|---:|"]
    for name, e in rep["protocols"].items():
        ci = e["success_ci95"]
        s = "–" if e["success_rate"] is None else f"{100 * e['success_rate']:.1f} [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
        c = "–" if e["collision_rate"] is None else f"{100 * e['collision_rate']:.1f}"
        d = "–" if e["njd"] is None else f"{e['njd']:.3f}"
        lines.append(f"| {name} | {e['backend']} | {e['success']} / {e['n']} | {s} | {c} | {d} |")
    main = next((p for p in MAIN_ORDER if p in rep["protocols"]), None)
    if main is not None:
        e = rep["protocols"][main]
        rate = e.get("success_rate_collision_free", e["success_rate"])
        lines += ["", f"Table I format ({main}" + (", collision-free grasps" if "success_rate_collision_free" in e else "") + "):", "",
                  table_markdown({"this run": {rep["gripper"]: (math.nan if rate is None else rate,
                                                               math.nan if e["njd"] is None else e["njd"])}}).rstrip()]
    for name, r in results.items():
        lines += ["", f"## {name}: outcomes", "", "| reason | grasps |", "|---|---:|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(r.counts().items(), key=lambda kv: -kv[1])]
    if images:
        lines += ["", "## renders", ""] + [f"![{Path(p).stem}]({Path(p).name})" for p in images]
    return "\n".join(lines) + "\n"


def write_report(out: str | Path, results: dict[str, GraspResults], spec, grasps, scene=None, *, base_dir=None,
                 n_renders: int = 4) -> dict[str, Path]:
    """Write ``<protocol>.npz``, ``report.json``, ``report.md`` and (with ``scene``) ``held.png`` /
    ``failed.png`` with up to ``n_renders`` grasps each of the main protocol (lift, impulse, collision)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, r in results.items():
        files[f"{name}.npz"] = r.save(out / f"{name}.npz")
    rep = report_dict(results, spec, grasps)
    rep["config"] = next(iter(results.values())).config if results else {}
    images = []
    main = next((p for p in MAIN_ORDER if p in results), None)
    if scene is not None and main is not None and n_renders > 0 and len(grasps):
        from ._render_grasp import render_grasps

        r = results[main]
        reasons = r.reasons
        for tag, mask in (("held", r.success), ("failed", ~r.success)):
            idx = np.flatnonzero(mask)[:n_renders]
            if len(idx):
                p = render_grasps(scene, spec, grasps, idx, out / f"{tag}.png", labels=[reasons[i] for i in idx],
                                  dofs=r.info.get("q_after_close"), base_dir=base_dir,
                                  title=f"{spec.name}: {tag} ({main}" + ("; as closed in simulation)" if
                                                                         "q_after_close" in r.info else ")"))
                images.append(str(p))
                files[f"{tag}.png"] = p
    rep["renders"] = [Path(p).name for p in images]
    files["report.json"] = atomic_write_bytes(out / "report.json", json.dumps(rep, indent=1).encode())
    files["report.md"] = atomic_write_bytes(out / "report.md", _markdown(rep, results, images).encode())
    return files

"""Where CPU MuJoCo and MJX disagree in the impulse test on one object: contacts and trajectories.

Run (capsule, then a mesh hull or a Google Scanned Object):
    python benchmarks/judge_trace.py --k 8 --quick
    python benchmarks/judge_trace.py --mesh .gpu_assets/006_mustard_bottle_hull.stl --k 16
    python benchmarks/judge_trace.py --gso Perricone_MD_Vitamin_C_Ester_Serum --k 16 --ccd 64

Every part uses one model, built with the MJX options (no noslip, MJX solver caps), so the backends
differ only in their code, not their settings:

1. contacts at fixed states: CPU ``mj_forward`` and ``mjx.forward`` on the same state (the grasp
   pose, then the CPU state at every check of the schedule), per gripper-geom / object-geom pair:
   contacts (dist < 0), deepest dist, angle between the deepest contacts' normals, distance
   between the pairs' contact centroids;
2. trajectories: both backends step the impulse schedule (MJX: one jitted, vmapped scan); per
   check, gripper-object contacts and the object's displacement in the hand frame, for every grasp
   whose verdicts differ;
3. ``--ccd N``: CPU MuJoCo only, N grasps, the impulse test with MuJoCo's collision flags toggled
   (multiccd, nativeccd), verdicts and contact counts against the reference CPU judge and, with
   ``--ccd-mjx``, against MJX.

The baseline of each ratio is CPU MuJoCo on the same model (contacts, verdicts).
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine  # noqa: E402
from kinflow.core import GraspSet, registry  # noqa: E402
from kinflow.eval import EvalConfig  # noqa: E402
from kinflow.eval._cpu_worker import dynamic_chunk  # noqa: E402
from kinflow.eval._job import GRIPPER  # noqa: E402
from kinflow.eval._protocols import MJX_CYLINDER_SEGMENTS  # noqa: E402
from kinflow.eval._schedule import decide_dynamic, impulse_schedule  # noqa: E402
from kinflow.eval._world import build_job, grasp_batch, sim_options, target_ids  # noqa: E402

FLAGS = {"multiccd": mujoco.mjtDisableBit.mjDSBL_MULTICCD, "nativeccd": mujoco.mjtDisableBit.mjDSBL_NATIVECCD}


# ---------------------------------------------------------------------------------- inputs
def load(args, spec):
    """(scene or object, grasp set) for the chosen object."""
    if args.gso:
        from kinflow.datagen import load_gso
        from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates

        root = Path(args.gso_root)
        (obj,) = load_gso(root, names=[args.gso])
        base = GraspDataConfig()
        n = max(args.k, args.ccd)
        cfg = base.model_copy(update={"candidates_per_object": n, "contact": base.contact.model_copy(update={"seeds": n})})
        T, q = sample_candidates(spec, obj, cfg, seed=args.seed)
        return obj, GraspSet(spec.name, T, q, [obj.id] * len(T))
    from eval_throughput import setup

    scene, _, grasps, _ = setup(spec, max(args.k, args.ccd), seed=args.seed, mesh=args.mesh)
    return scene, grasps


def base_body(model, spec) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"gripper/{spec.base_link}")


def with_flags(job, model, disable: int):
    """A copy of ``job`` / ``model`` with MuJoCo disable flags added (in the MJCF, for pool workers)."""
    import dataclasses
    import xml.etree.ElementTree as ET

    root = ET.fromstring(job.xml)
    opt = root.find("option")
    flag = opt.find("flag") if opt.find("flag") is not None else ET.SubElement(opt, "flag")
    for name, bit in FLAGS.items():
        if disable & bit:
            flag.set(name, "disable")
    xml = ET.tostring(root, encoding="unicode")
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.opt.disableflags & disable == disable
    return dataclasses.replace(job, xml=xml), m


# ---------------------------------------------------------------------------------- CPU side
def cpu_trace(job, model, batch, sched, spec, max_speed):
    """Step the schedule on CPU MuJoCo for every grasp, never stopping early.

    Returns:
        dict: ``state`` (N, 1 + C) per grasp a list of states (pose, then each check) as
        (qpos, qvel, act, ctrl, mocap_pos, mocap_quat, qacc_warmstart); ``n_contacts`` (N, C);
        ``rel`` (N, 1 + C, 3) object position in the base frame; ``unstable`` (N, C).
    """
    C, n = len(sched.labels), len(batch)
    bb = base_body(model, spec)
    states = [[] for _ in range(n)]
    rels = np.zeros((n, C + 1, 3))

    def observe(i, check, model_, data):  # the judge's own loop calls this at the pose and each check
        body = int(job.object_bodies[int(batch.target[i])])
        rels[i, check + 1] = data.xmat[bb].reshape(3, 3).T @ (data.xpos[body] - data.xpos[bb])
        states[i].append(tuple(np.array(x) for x in (data.qpos, data.qvel, data.act, data.ctrl, data.mocap_pos,
                                                     data.mocap_quat, data.qacc_warmstart)))

    got = dynamic_chunk(job, batch, sched.segments(), C, reject_tol=None, max_speed=max_speed,
                        stop_at_failure=False, observe=observe)
    out = {"state": states, "n_contacts": got["n_contacts"].astype(int), "rel": rels,
           "unstable": got["unstable"], "penetration0": got["penetration0"]}
    return out


def cpu_contacts(model, data, owner, target):
    """Gripper-object contacts of ``data`` as rows (gripper geom, object geom, dist, pos(3), normal(3)),
    normals pointing from the gripper geom into the object."""
    rows = []
    n = data.ncon
    c = data.contact
    g1, g2, dist = c.geom1[:n], c.geom2[:n], c.dist[:n]
    pos, nrm = c.pos[:n], c.frame[:n, :3]
    for i in range(n):
        o1, o2 = owner[g1[i]], owner[g2[i]]
        if o1 == GRIPPER and o2 == target:
            rows.append((g1[i], g2[i], dist[i], *pos[i], *nrm[i]))
        elif o2 == GRIPPER and o1 == target:
            rows.append((g2[i], g1[i], dist[i], *pos[i], *(-nrm[i])))
    return rows


def set_state(model, data, s):
    qpos, qvel, act, ctrl, mpos, mquat, warm = s
    data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
    if model.na:
        data.act[:] = act
    data.mocap_pos[:], data.mocap_quat[:], data.qacc_warmstart[:] = mpos, mquat, warm
    mujoco.mj_forward(model, data)


# ---------------------------------------------------------------------------------- MJX side
def mjx_forward_program(world):
    """jit(vmap): states → contact arrays (geom (n, 2), dist (n,), pos (n, 3), normal (n, 3)) per world."""
    import jax
    from mujoco import mjx

    m, d0 = world.m, world.d0

    def one(qpos, qvel, act, ctrl, mpos, mquat, warm):
        d = d0.replace(qpos=qpos, qvel=qvel, act=act, ctrl=ctrl, mocap_pos=mpos, mocap_quat=mquat, qacc_warmstart=warm)
        d = mjx.forward(m, d)
        c = d._impl.contact
        return c.geom, c.dist, c.pos, c.frame[:, 0]

    return jax.jit(jax.vmap(one))


def mjx_contacts(geom, dist, pos, normal, owner, target):
    rows = []
    for (g1, g2), dd, p, nrm in zip(geom, dist, pos, normal):
        if dd >= 0:
            continue
        o1, o2 = owner[g1], owner[g2]
        if o1 == GRIPPER and o2 == target:
            rows.append((g1, g2, dd, *p, *nrm))
        elif o2 == GRIPPER and o1 == target:
            rows.append((g2, g1, dd, *p, *(-nrm)))
    return rows


def mjx_trace(world, batch, sched, spec, max_speed):
    """The schedule on MJX, every grasp, every row (the judge's own step): per check contacts,
    instability and the object's position in the base frame."""
    import jax
    import jax.numpy as jnp
    from kinflow.eval._mjx import _grasp_args, _rows

    C = len(sched.labels)
    bb = base_body(world.model, spec)
    rows = _rows(sched)
    c1 = jnp.asarray(batch.ctrl_closed, jnp.float32)
    w = {"m": world.m, "d0": world.d0, "owner": world.owner}

    def one(w, rows, c1, pos, quat, R, qj, c0, target):
        body = jnp.asarray(world.job.object_bodies)[target]

        def rel(d):
            return d.xmat[bb].T @ (d.xpos[body] - d.xpos[bb])

        d, saved, outs, pen0, _, _ = world._start(w, pos, quat, qj, c0, target, C)
        rel_all = jnp.zeros((C + 1, 3)).at[0].set(rel(d))

        def step(carry, row):
            d, saved, outs, rel_all = carry
            d, saved, outs, _ = world._step(w, d, saved, outs, row, pos, R, c0, c1, target, max_speed)
            check = row[3]
            rel_all = jnp.where(check >= 0, rel_all.at[jnp.maximum(check, 0) + 1].set(rel(d)), rel_all)
            return (d, saved, outs, rel_all), None

        (_, _, outs, rel_all), _ = jax.lax.scan(step, (d, saved, outs, rel_all), rows)
        return pen0, outs["contact"], outs["unstable"], rel_all

    f = jax.jit(jax.vmap(one, in_axes=(None, None, None, 0, 0, 0, 0, 0, 0)))
    pen0, nc, bad, rel_all = f(w, rows, c1, *_grasp_args(batch))
    return {"penetration0": np.asarray(pen0), "n_contacts": np.asarray(nc), "unstable": np.asarray(bad),
            "rel": np.asarray(rel_all, float)}


# ---------------------------------------------------------------------------------- comparison
def by_pair(rows):
    d = collections.defaultdict(list)
    for r in rows:
        d[(int(r[0]), int(r[1]))].append(np.asarray(r[2:], float))
    return {k: np.stack(v) for k, v in d.items()}


def compare_rows(cpu_rows, mjx_rows, model):
    """Per-pair statistics of one state: list of dicts."""
    a, b = by_pair(cpu_rows), by_pair(mjx_rows)
    out = []
    for key in sorted(set(a) | set(b)):
        ca, cb = a.get(key), b.get(key)
        r = {"pair": key, "type": mujoco.mjtGeom(model.geom_type[key[0]]).name[7:].lower(),
             "n_cpu": 0 if ca is None else len(ca), "n_mjx": 0 if cb is None else len(cb)}
        if ca is not None and cb is not None:
            ia, ib = np.argmin(ca[:, 0]), np.argmin(cb[:, 0])
            r["depth_cpu"], r["depth_mjx"] = -ca[ia, 0], -cb[ib, 0]
            cosang = np.clip(ca[ia, 4:7] @ cb[ib, 4:7], -1, 1)
            r["angle"] = float(np.degrees(np.arccos(cosang)))
            r["centroid"] = float(np.linalg.norm(ca[:, 1:4].mean(0) - cb[:, 1:4].mean(0)))
        out.append(r)
    return out


def summarize_pairs(stats, phase):
    """One table row per gripper geom type."""
    by_type = collections.defaultdict(list)
    for r in stats:
        by_type[r["type"]].append(r)
    print(f"\n### contacts at {phase} (pairs in contact on either backend)")
    print("| gripper geom | pairs | both | CPU only | MJX only | contacts/pair CPU | contacts/pair MJX | "
          "depth CPU mm | depth MJX mm | normal angle ° (median, p90) | centroid gap mm (median) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    tot = collections.Counter()
    for t, rs in sorted(by_type.items()):
        both = [r for r in rs if r["n_cpu"] and r["n_mjx"]]
        nc = np.array([r["n_cpu"] for r in rs if r["n_cpu"]])
        nm = np.array([r["n_mjx"] for r in rs if r["n_mjx"]])
        ang = np.array([r["angle"] for r in both])
        cen = np.array([r["centroid"] for r in both])
        dc = np.array([r["depth_cpu"] for r in both])
        dm = np.array([r["depth_mjx"] for r in both])
        f = lambda x, s=1.0, q=50: f"{np.percentile(x, q) * s:.2f}" if len(x) else "–"  # noqa: E731
        print(f"| {t} | {len(rs)} | {len(both)} | {sum(1 for r in rs if r['n_cpu'] and not r['n_mjx'])} | "
              f"{sum(1 for r in rs if r['n_mjx'] and not r['n_cpu'])} | {nc.mean() if len(nc) else 0:.2f} | "
              f"{nm.mean() if len(nm) else 0:.2f} | {f(dc, 1e3)} | {f(dm, 1e3)} | {f(ang)}, {f(ang, q=90)} | "
              f"{f(cen, 1e3)} |")
        tot["cpu"] += int(nc.sum())
        tot["mjx"] += int(nm.sum())
    print(f"total contacts: CPU {tot['cpu']}, MJX {tot['mjx']} (ratio MJX/CPU {tot['mjx'] / max(tot['cpu'], 1):.2f})")


def verdicts(sched, cfg, pen0, n_contacts, unstable):
    contact = (n_contacts > 0).astype(np.int8)
    codes, _, decided = decide_dynamic(sched, pen0, contact, unstable, np.zeros(len(pen0)), cfg)
    return codes, decided


# ---------------------------------------------------------------------------------- main parts
def part_contacts(job, model, batch, sched, spec, cfg, world, trace):
    import jax.numpy as jnp

    prog = mjx_forward_program(world)
    data = mujoco.MjData(model)
    phases = ("pose",) + sched.labels
    k = len(batch)
    t0 = time.perf_counter()
    for p, phase in enumerate(phases):
        states = [trace["state"][i][p] for i in range(k)]
        arrays = [jnp.asarray(np.stack([s[j] for s in states]), jnp.float32) for j in range(7)]
        geom, dist, pos, nrm = (np.asarray(x) for x in prog(*arrays))
        if p == 0:
            print(f"(mjx.forward: first call {time.perf_counter() - t0:.0f} s)")
        stats = []
        for i in range(k):
            tgt = int(batch.target[i])
            set_state(model, data, states[i])
            stats += compare_rows(cpu_contacts(model, data, job.geom_owner, tgt),
                                  mjx_contacts(geom[i], dist[i], pos[i], nrm[i], job.geom_owner, tgt), model)
        summarize_pairs(stats, phase)


def part_trajectories(job, model, batch, sched, spec, cfg, world, trace):
    t0 = time.perf_counter()
    mj = mjx_trace(world, batch, sched, spec, cfg.max_speed)
    print(f"\n### trajectories (MJX scan of {sched.n_steps} steps × {len(batch)} grasps: {time.perf_counter() - t0:.0f} s "
          "with compilation)")
    vc, dc = verdicts(sched, cfg, trace["penetration0"], trace["n_contacts"], trace["unstable"])
    vm, dm = verdicts(sched, cfg, mj["penetration0"], mj["n_contacts"], mj["unstable"])
    agree = float((vc == vm).mean())
    print(f"verdicts equal on {agree:.3f} of {len(batch)} grasps; held CPU {(vc == 0).mean():.2f}, MJX {(vm == 0).mean():.2f}")
    labels = ("pose",) + sched.labels
    mean_c = trace["n_contacts"].mean(0)
    mean_m = mj["n_contacts"].mean(0)
    print("| check | contacts CPU (mean) | contacts MJX (mean) | MJX/CPU | object shift in hand CPU mm (median) | "
          "MJX mm | CPU-MJX object gap mm (median) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for c, lab in enumerate(labels):
        sc = np.linalg.norm(trace["rel"][:, c] - trace["rel"][:, 0], axis=1) * 1e3
        sm = np.linalg.norm(mj["rel"][:, c] - mj["rel"][:, 0], axis=1) * 1e3
        gap = np.linalg.norm(trace["rel"][:, c] - mj["rel"][:, c], axis=1) * 1e3
        nc = f"{mean_c[c - 1]:.1f} | {mean_m[c - 1]:.1f} | {mean_m[c - 1] / max(mean_c[c - 1], 1e-9):.2f}" if c else "| |"
        print(f"| {lab} | {nc} | {np.median(sc):.2f} | {np.median(sm):.2f} | {np.median(gap):.2f} |")
    for i in np.flatnonzero(vc != vm):
        print(f"\ngrasp {i}: CPU {_code(vc[i], dc[i], labels)}, MJX {_code(vm[i], dm[i], labels)}")
        print("| check | contacts CPU | contacts MJX | shift CPU mm | shift MJX mm | CPU-MJX gap mm |")
        print("|---|---:|---:|---:|---:|---:|")
        for c, lab in enumerate(labels[1:], 1):
            sc = np.linalg.norm(trace["rel"][i, c] - trace["rel"][i, 0]) * 1e3
            sm = np.linalg.norm(mj["rel"][i, c] - mj["rel"][i, 0]) * 1e3
            gap = np.linalg.norm(trace["rel"][i, c] - mj["rel"][i, c]) * 1e3
            print(f"| {lab} | {trace['n_contacts'][i, c - 1]} | {mj['n_contacts'][i, c - 1]} | {sc:.1f} | {sm:.1f} | {gap:.1f} |")
    return vm


def _code(code, decided, labels):
    return "held" if code == 0 else f"fails (code {code}) at {labels[decided + 1] if decided >= 0 else 'pose'}"


def part_ccd(job_ref, job, model, batch, sched, spec, cfg, mjx_verdicts=None):
    """CPU MuJoCo: the impulse test with collision flags toggled, against the reference CPU judge."""
    segs, C = sched.segments(), len(sched.labels)
    kw = {"segments": segs, "n_checks": C, "max_speed": cfg.max_speed, "stop_at_failure": False,
          "reject_tol": cfg.collision_tolerance if cfg.reject_initial_collision else None}

    def run(j):
        t = time.perf_counter()
        raw = dynamic_chunk(j, batch, **kw)
        codes, _ = verdicts(sched, cfg, raw["penetration0"], raw["n_contacts"], raw["unstable"])
        return codes, raw["n_contacts"], time.perf_counter() - t

    ref_codes, ref_nc, ref_t = run(job_ref)
    print(f"\n### collision flags on CPU MuJoCo ({len(batch)} grasps; reference: the CPU judge's options, "
          f"{ref_t:.0f} s)")
    head = "| model options | disabled flags | verdicts = reference | held | contacts after close (mean) |"
    sep = "|---|---|---:|---:|---:|"
    if mjx_verdicts is not None:
        head += " verdicts = MJX |"
        sep += "---:|"
    print(head)
    print(sep)
    variants = [("CPU judge", job_ref, 0), ("CPU judge", job_ref, FLAGS["multiccd"]), ("MJX options", job, 0),
                ("MJX options", job, FLAGS["multiccd"]), ("MJX options", job, FLAGS["nativeccd"]),
                ("MJX options", job, FLAGS["multiccd"] | FLAGS["nativeccd"])]
    for name, j, bits in variants:
        if bits:
            j, _ = with_flags(j, model, bits)
        codes, nc, _ = (ref_codes, ref_nc, 0) if (j is job_ref and not bits) else run(j)
        flags = ",".join(n for n, b in FLAGS.items() if bits & b) or "none"
        line = (f"| {name} | {flags} | {(codes == ref_codes).mean():.3f} | {(codes == 0).mean():.2f} | "
                f"{nc[:, 0].mean():.1f} |")
        if mjx_verdicts is not None:
            line += f" {(codes == mjx_verdicts).mean():.3f} |"
        print(line, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--mesh", default=None, help="a convex hull file (STL/OBJ), grasped like the benchmark capsule")
    src.add_argument("--gso", default=None, help="a Google Scanned Object name (contact-matching candidates)")
    ap.add_argument("--gso-root", default=str(Path(__file__).resolve().parents[2] / "shared/assets/objects/gso_object_sim"))
    ap.add_argument("--gripper", default="dexee")
    ap.add_argument("--k", type=int, default=8, help="grasps for the contact and trajectory comparison")
    ap.add_argument("--ccd", type=int, default=0, help="grasps for the CPU collision-flag experiment (0: skip)")
    ap.add_argument("--ccd-mjx", action="store_true", help="also run MJX on the --ccd grasps and compare verdicts")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="EvalConfig.quick() step counts (not the reference)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="EvalConfig override, e.g. close_profile=linear (repeatable)")
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: contacts, trajectories")
    args = ap.parse_args()

    import jax

    jax.config.update("jax_compilation_cache_dir", str(Path.home() / ".cache/kinflow/jax"))
    from kinflow.eval._mjx import MjxWorld

    spec = registry.get(args.gripper)
    cfg = EvalConfig.quick() if args.quick else EvalConfig()
    if args.set:
        cfg = cfg.model_validate({**cfg.model_dump(), **dict(kv.split("=", 1) for kv in args.set)})
    target, grasps = load(args, spec)
    from kinflow.eval._world import as_scene

    scene = as_scene(target)
    targets = target_ids(scene, grasps)
    opts = sim_options(cfg, gravity=False, mjx=True)
    job, model = build_job(scene, spec, options=opts, table=False, cylinder_segments=MJX_CYLINDER_SEGMENTS)
    sched = impulse_schedule(cfg, cfg.resolved_close_steps(spec), cfg.resolved_close_profile(spec))
    obj = args.gso or args.mesh or "capsule"
    flags = [n for n, b in FLAGS.items() if model.opt.disableflags & b]
    print(f"# judge trace — {machine()}; object {obj}; gripper {spec.name}; config {'quick' if args.quick else 'reference'}"
          f"{' with ' + ', '.join(args.set) if args.set else ''}")
    print(f"model options: noslip {model.opt.noslip_iterations}, iterations {model.opt.iterations}, line search "
          f"{model.opt.ls_iterations}, cone {mujoco.mjtCone(model.opt.cone).name}, disabled flags {flags or 'none'} "
          f"(multiccd and nativeccd on unless disabled), ccd_iterations {model.opt.ccd_iterations}, "
          f"ccd_tolerance {model.opt.ccd_tolerance:g}; {len(grasps)} grasps, {sched.n_steps} steps")
    types = collections.Counter(mujoco.mjtGeom(model.geom_type[g]).name[7:].lower() for g in range(model.ngeom)
                                if job.geom_owner[g] == GRIPPER)
    otypes = collections.Counter(mujoco.mjtGeom(model.geom_type[g]).name[7:].lower() for g in range(model.ngeom)
                                 if job.geom_owner[g] >= 0)
    print(f"gripper geoms {dict(types)}; object geoms {dict(otypes)}; mesh vertices {[int(v) for v in model.mesh_vertnum]}")

    skip = set(filter(None, args.skip.split(",")))
    k = min(args.k, len(grasps))
    if k and not {"contacts", "trajectories"} <= skip:
        batch = grasp_batch(job, model, spec, grasps.subset(np.arange(k)), targets[:k])
        t0 = time.perf_counter()
        trace = cpu_trace(job, model, batch, sched, spec, cfg.max_speed)
        print(f"(CPU trace of {k} grasps: {time.perf_counter() - t0:.1f} s)")
        world = MjxWorld(job, model, chunk=k)
        if "contacts" not in skip:
            part_contacts(job, model, batch, sched, spec, cfg, world, trace)
        if "trajectories" not in skip:
            part_trajectories(job, model, batch, sched, spec, cfg, world, trace)
    if args.ccd:
        n = min(args.ccd, len(grasps))
        job_ref, _ = build_job(scene, spec, options=sim_options(cfg, gravity=False), table=False)
        batch = grasp_batch(job, model, spec, grasps.subset(np.arange(n)), targets[:n])
        mjx_v = None
        if args.ccd_mjx:
            world = MjxWorld(job, model, chunk=n)
            raw = world.dynamic(batch, sched, cfg.max_speed)
            mjx_v, _ = verdicts(sched, cfg, raw["penetration0"], raw["n_contacts"], raw["unstable"])
        part_ccd(job_ref, job, model, batch, sched, spec, cfg, mjx_v)


if __name__ == "__main__":
    main()

"""Grasps judged per second, per protocol and gripper: CPU MuJoCo (process pool), MJX and MuJoCo Warp.

Run (CPU):
    uv run python benchmarks/eval_throughput.py --backend cpu [--grippers franka,shadow] [--n 16]
Run (MJX and MuJoCo Warp on a GPU machine, e.g. one H100 80 GB; also measures their agreement with
the CPU judge there):
    python benchmarks/eval_throughput.py --backend cpu,mjx,warp --n 4096 --agreement 512

Each gripper grasps a capsule placed by a rule read from its spec alone (no per-gripper tables):
the capsule lies along the base's x axis at the centroid of the contact candidates at q_closed,
with the largest radius in 1..4 cm that the open gripper does not penetrate; grasps jitter that
pose by a few mm and degrees. For the lift scene the world's up is the base axis that leaves the
gripper highest above the capsule, and the table top touches the lowest of the two. Every grasp is
simulated for the whole protocol (no early exit), so the figure is the full cost per grasp.

The baseline, printed as a ratio, is the physical limit of the same simulator: bare ``mj_step``
in one C loop on the same model (steps/s ÷ steps per grasp × processes). The reference
simulator's impulse test (one process, 2-core machine) ran Panda 5–6.5, Allegro 1.8–3.4 and
DEX-EE 5–14 tests/s (figures published with its code).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import judge_backends, machine, solver_caps  # noqa: E402
from kinflow.core import (  # noqa: E402
    GraspSet,
    ObjectSpec,
    PlacedObject,
    Pose,
    PrimitiveGeom,
    SceneSpec,
    TableSpec,
    kinematics,
    registry,
)
from kinflow.core._geometry import gripper_meshes  # noqa: E402
from kinflow.eval import EvalConfig, agreement, collision_check, impulse_test, lift_test  # noqa: E402
from kinflow.eval._cpu import default_workers, shutdown_pool  # noqa: E402
from kinflow.eval._schedule import impulse_schedule, lift_schedule  # noqa: E402
from kinflow.eval._world import build_job, grasp_batch, sim_options, target_ids  # noqa: E402

FNS = {"collision": collision_check, "impulse": impulse_test, "lift": lift_test}


def _gripper_points(spec, q, T_world_base):
    kin = kinematics(spec)
    T = np.asarray(kin.forward(np.asarray(q, np.float32)), float)
    return np.concatenate([v for _, v, _ in gripper_meshes(spec, T, kin.link_names, T_world_base)])


def _contact_centroid(spec) -> np.ndarray:
    kin = kinematics(spec)
    if not spec.contacts:
        return np.array([0.0, 0.0, 0.05])
    T = np.asarray(kin.forward(np.asarray(spec.q_closed, np.float32)), float)
    pts = [T[kin.link_index(c.link), :3, :3] @ np.asarray(c.point) + T[kin.link_index(c.link), :3, 3] for c in spec.contacts]
    return np.mean(pts, axis=0)


def _capsule(r: float, half: float, mass: float = 0.15) -> ObjectSpec:
    return ObjectSpec(id="capsule", source="benchmark", primitives=[PrimitiveGeom(kind="capsule", size=(r, half),
                      pose=Pose(quat_wxyz=(np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)))], mass=mass)


def _mesh(path: str, r: float) -> tuple[ObjectSpec, Pose]:
    """A mesh object scaled so its smaller horizontal half-extent is ``r``, centred on the origin."""
    from kinflow.core import MeshRef
    from kinflow.eval import scene_model

    probe = ObjectSpec(id="capsule", source="benchmark", collision=[MeshRef(path=str(Path(path).resolve()))], mass=0.2)
    model, h = scene_model(SceneSpec(id="probe", objects=[PlacedObject(object=probe, pose=Pose())]))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    g = h.geom_ids[0][0]
    v = model.mesh_vert @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]  # in the object frame
    lo, hi = v.min(0), v.max(0)
    scale = r / (0.5 * float(min(hi[0] - lo[0], hi[1] - lo[1])))
    # the mesh's z (a can's axis) along the base's x, like the capsule
    q = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)
    return probe.model_copy(update={"scale": scale}), Pose(pos=tuple(-R @ ((lo + hi) / 2 * scale)), quat_wxyz=q)


def setup(spec, n: int, seed: int = 0, mesh: str | None = None):
    """(impulse scene, lift scene, grasp set, lift grasp set) for ``spec``; see the module docstring."""
    c = _contact_centroid(spec)
    half = 0.05
    cfg = EvalConfig()
    T0 = np.eye(4)
    T0[:3, 3] = -c  # base pose with the capsule centre at the origin
    make = (lambda r: _mesh(mesh, r)) if mesh else (lambda r: (_capsule(r, half), Pose()))
    radius = 0.01
    for r in (0.04, 0.035, 0.03, 0.025, 0.02, 0.015, 0.01):
        obj, opose = make(r)
        g = GraspSet(spec.name, T0[None], spec.q_open[None], ["capsule"])
        if collision_check(PlacedObject(object=obj, pose=opose), spec, g, cfg, workers=1).success[0]:
            radius = r
            break
    obj, opose = make(radius)
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(n):
        a = rng.normal(0, 0.05, 3)
        th = np.linalg.norm(a)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]) / max(th, 1e-9)
        T = T0.copy()
        T[:3, :3] = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
        T[:3, 3] = T[:3, :3] @ -c + rng.normal(0, 0.003, 3)
        poses.append(T)
    grasps = GraspSet(spec.name, np.stack(poses), np.tile(spec.q_open, (n, 1)), ["capsule"] * n)
    # lift scene: choose world up among the base axes, so the gripper stays above the capsule's bottom
    best = None
    for axis in range(3):
        for sign in (1.0, -1.0):
            up = np.zeros(3)
            up[axis] = sign
            R = _rotation_to_z(up)
            Tw = np.eye(4)
            Tw[:3, :3] = R
            pts = np.concatenate([_gripper_points(spec, q, Tw @ T0) for q in (spec.q_open, spec.q_closed)])
            low = min(pts[:, 2].min(), -radius)  # the capsule lies along base x: its bottom is -radius
            score = low
            if best is None or score > best[0]:
                best = (score, R, low)
    _, R, low = best
    Tw = np.eye(4)
    Tw[:3, :3] = R
    Tw[:3, 3] = (0, 0, -low + 0.0005)
    lift_grasps = GraspSet(spec.name, np.einsum("ij,njk->nik", Tw, grasps.poses), grasps.dofs, grasps.object_ids)
    impulse_scene = SceneSpec(id=f"bench-{spec.name}", objects=[PlacedObject(object=obj, pose=opose)])
    from kinflow.core._so3 import matrix_to_quat_wxyz_np

    To = Tw @ opose.matrix()
    lift_scene = SceneSpec(id=f"bench-{spec.name}-table", table=TableSpec(), objects=[PlacedObject(
        object=obj, pose=Pose(pos=tuple(To[:3, 3]), quat_wxyz=tuple(matrix_to_quat_wxyz_np(To[:3, :3]))))])
    return impulse_scene, lift_scene, grasps, lift_grasps


def _rotation_to_z(u: np.ndarray) -> np.ndarray:
    """A rotation taking unit vector ``u`` to +z (axis-aligned ``u`` only)."""
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(u, z):
        return np.eye(3)
    if np.allclose(u, -z):
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(u, z)
    axis /= np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + K + K @ K  # 90 degrees


def bare_step_rate(scene, spec, grasps, cfg, gravity: bool, steps: int = 2000) -> float:
    """Steps/s of bare mj_step (one C loop) on the protocol's model with the first grasp closed."""
    job, model = build_job(scene, spec, options=sim_options(cfg, gravity=gravity), table=gravity)
    b = grasp_batch(job, model, spec, grasps.subset([0]), target_ids(scene, grasps.subset([0])))
    from kinflow.eval._cpu_worker import _place

    data = mujoco.MjData(model)
    _place(model, data, job, b.base_pos[0], b.base_quat[0], b.qj[0], b.ctrl_closed)
    mujoco.mj_step(model, data, 200)
    t = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="cpu",
                    help="comma-separated backends of cpu, mjx, warp ('both': cpu,mjx); device backends are "
                         "compared with the CPU judge when cpu is among them and --agreement is set")
    ap.add_argument("--grippers", default=",".join(n for n in registry.names()))
    ap.add_argument("--protocols", default="impulse,lift,collision")
    ap.add_argument("--n", type=int, default=8, help="grasps per measurement (CPU); MJX batch size")
    ap.add_argument("--n-cpu", type=int, default=None, help="grasps for the CPU figure when --backend both")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--agreement", type=int, default=0, help="grasps to compare CPU vs MJX verdicts on (0: skip)")
    ap.add_argument("--quick", action="store_true", help="EvalConfig.quick() step counts (not the reference)")
    ap.add_argument("--mesh", default=None, help="a mesh file to grasp instead of the capsule (e.g. a YCB V-HACD STL)")
    ap.add_argument("--early-exit", action="store_true",
                    help="stop simulating a grasp once its verdict is known (both backends; default: every step)")
    ap.add_argument("--mjx-solver", default=None,
                    help="comma-separated ITERATIONS/LS_ITERATIONS caps for MJX, each measured (default: the config's)")
    ap.add_argument("--warp-solver", default=None,
                    help="comma-separated ITERATIONS/LS_ITERATIONS caps for MuJoCo Warp, each measured "
                         "(default: the CPU judge's)")
    args = ap.parse_args()
    backends = judge_backends(ap, args.backend)
    cfg = EvalConfig.quick() if args.quick else EvalConfig()
    workers = args.workers or default_workers()
    mjx_opts = sim_options(cfg, gravity=False, mjx=True)
    solvers = solver_caps(args.mjx_solver) if args.mjx_solver else [(mjx_opts.iterations, mjx_opts.ls_iterations)]
    print(f"# eval throughput — {machine()}; CPU workers {workers}; config {'quick' if args.quick else 'reference'}; "
          f"object {args.mesh or 'capsule'}")
    print("| gripper | protocol | steps/grasp | backend | grasps/s | bare mj_step limit | ratio | held | agreement |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|")
    for name in args.grippers.split(","):
        spec = registry.get(name)
        n_mjx = args.n
        n_cpu = args.n_cpu or (args.n if backends == ["cpu"] else min(args.n, 64))
        imp_scene, lift_scene, grasps_all, lift_all = setup(spec, max(n_cpu, n_mjx, args.agreement), mesh=args.mesh)
        for proto in args.protocols.split(","):
            scene, gs = (lift_scene, lift_all) if proto == "lift" else (imp_scene, grasps_all)
            close = cfg.resolved_close_steps(spec)
            prof = cfg.resolved_close_profile(spec)
            T = {"impulse": impulse_schedule(cfg, close, prof).n_steps, "lift": lift_schedule(cfg, close, prof).n_steps,
                 "collision": 0}[proto]
            kw = {} if proto == "collision" else {"early_exit": args.early_exit}
            cpu_res = None
            if "cpu" in backends:
                g = gs.subset(np.arange(n_cpu))
                FNS[proto](scene, spec, gs.subset([0, 1]), cfg, workers=workers, **kw)  # start the pool
                t = time.perf_counter()
                cpu_res = FNS[proto](scene, spec, g, cfg, workers=workers, **kw)
                rate = n_cpu / (time.perf_counter() - t)
                if T:
                    limit = bare_step_rate(scene, spec, gs, cfg, gravity=proto == "lift") / T * workers
                    lim, ratio = f"{limit:.2f}", f"{rate / limit:.2f}"
                else:
                    lim = ratio = "–"
                print(f"| {name} | {proto} | {T} | cpu ×{workers} | {rate:.2f} | {lim} | {ratio} | "
                      f"{cpu_res.success.mean():.2f} | |", flush=True)
            ref = None
            if args.agreement and "cpu" in backends and set(backends) - {"cpu"}:
                ref = FNS[proto](scene, spec, gs.subset(np.arange(args.agreement)), cfg, workers=workers)
            for backend in [b for b in backends if b != "cpu"]:
                g = gs.subset(np.arange(n_mjx))
                caps = solvers if backend == "mjx" else (solver_caps(args.warp_solver) if args.warp_solver else
                                                         [(cfg.iterations, cfg.ls_iterations)])
                for it, ls in caps:
                    mcfg = cfg.model_copy(update={f"{backend}_iterations": it, f"{backend}_ls_iterations": ls})
                    t = time.perf_counter()
                    FNS[proto](scene, spec, g, mcfg, backend=backend, chunk_size=n_mjx, **kw)
                    compile_s = time.perf_counter() - t
                    t = time.perf_counter()
                    res = FNS[proto](scene, spec, g, mcfg, backend=backend, chunk_size=n_mjx, **kw)
                    rate = n_mjx / (time.perf_counter() - t)
                    agree = ""
                    if ref is not None:
                        k = args.agreement
                        other = (res.subset(np.arange(k)) if k <= n_mjx else
                                 FNS[proto](scene, spec, gs.subset(np.arange(k)), mcfg, backend=backend,
                                            chunk_size=n_mjx, **kw))
                        agree = f"{agreement(ref, other):.3f} (n={k})"
                    solver = f"solver {it}/{ls}" + ("" if backend == "mjx" else f", noslip {cfg.noslip_iterations}")
                    print(f"| {name} | {proto} | {T} | {backend} batch {n_mjx}, {solver} (first call {compile_s:.0f} s) "
                          f"| {rate:.1f} | | | {res.success.mean():.2f} | {agree} |", flush=True)
    shutdown_pool()


if __name__ == "__main__":
    main()

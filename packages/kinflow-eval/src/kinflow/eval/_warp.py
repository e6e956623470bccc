"""MuJoCo Warp backend: the CPU judge's schedule and model, many worlds stepped together.

MuJoCo Warp (``mujoco_warp``, the optional extra ``kinflow-eval[warp]``) runs a batch of worlds of
one model on an NVIDIA GPU, or on the CPU through Warp's CPU backend. Unlike MJX's JAX
implementation it has MuJoCo's noslip solver and its collision pipeline (GJK/EPA with multi-point
contacts on convex hulls), so this backend simulates the very model the CPU judge compiles: same
solver iterations, same noslip, same contacts up to float32.

One :class:`WarpWorld` per compiled world (object or scene with a gripper). The host walks the
schedule's segments (runs of identical rows, as the CPU worker does); every grasp of a batch is a
world of one ``mujoco_warp.Data``. On a CUDA device one physics step is captured once as a CUDA
graph and replayed. At each check the contacts, joint states and object heights come back to the
host and are read exactly as the CPU worker reads them, so the raw outputs have the CPU backend's
layout (``contact`` −1 and ``object_z`` NaN where a grasp was decided earlier).
"""

from __future__ import annotations

import numpy as np

from ._job import GRIPPER, SHIFTS, TABLE
from ._world import batch_bucket

_READY: list = []
_KERNELS: dict = {}


class WarpUnavailable(RuntimeError):
    pass


def _warp():
    try:
        import warp as wp

        try:
            import mujoco_warp as mjw
        except ImportError:  # the copy that mujoco-mjx ships for its own Warp implementation
            from mujoco.mjx.third_party import mujoco_warp as mjw
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise WarpUnavailable("backend 'warp' needs MuJoCo Warp: pip install 'kinflow-eval[warp]' "
                              f"(import failed: {e})") from None
    if not _READY:
        wp.config.quiet = True  # no banner; no per-module load lines (Warp >= 1.20 reads log_level)
        if hasattr(wp, "LOG_WARNING"):
            wp.config.log_level = wp.LOG_WARNING
        wp.init()
        _READY.append(True)
    return wp, mjw


def _peak_kernel():
    """A kernel that raises ``peak`` to this step's contact count and each world's constraint
    count: launched after every step (inside the captured graph on CUDA), it shows a fill that
    happens between two host reads, which MuJoCo Warp's per-step counters forget."""
    if "peak" not in _KERNELS:
        wp, _ = _warp()

        @wp.kernel
        def peak(nacon: wp.array(dtype=int), nefc: wp.array(dtype=int), out: wp.array(dtype=int)):
            w = wp.tid()
            if w == 0:
                wp.atomic_max(out, 0, nacon[0])
            wp.atomic_max(out, 1, nefc[w])

        _KERNELS["peak"] = peak
    return _KERNELS["peak"]


def _per_world(d, owner, targets):
    """Every world's contacts read as the CPU worker reads one world's: deepest gripper penetration
    and what it touches (0 target, 1 other object, 2 table, -1 nothing), and the number of
    gripper–target contacts. ``targets`` (nworld,) geom-owner id of each world's target object."""
    B = d.nworld
    n = min(int(d.nacon.numpy()[0]), d.naconmax)
    c = d.contact
    geom, dist, world = c.geom.numpy()[:n], c.dist.numpy()[:n], c.worldid.numpy()[:n]
    o1, o2 = owner[geom[:, 0]], owner[geom[:, 1]]
    tgt = targets[world]
    hits = ((o1 == GRIPPER) & (o2 == tgt)) | ((o2 == GRIPPER) & (o1 == tgt))
    n_contacts = np.bincount(world[hits], minlength=B)[:B]
    grip = ((o1 == GRIPPER) | (o2 == GRIPPER)) & (dist < 0)
    depth = np.zeros(B, np.float32)
    kind = np.full(B, -1, np.int8)
    if grip.any():
        w, dep = world[grip], -dist[grip]
        other = np.where(o1 == GRIPPER, o2, o1)[grip]
        order = np.lexsort((-dep, w))  # per world, deepest first (ties: contact order, as argmax)
        w, first = np.unique(w[order], return_index=True)
        k = order[first]
        depth[w] = dep[k]
        kind[w] = np.where(other[k] == TABLE, 2, np.where(other[k] == tgt[grip][k], 0, 1))
    return depth, kind, n_contacts


class WarpWorld:
    """A world compiled once for MuJoCo Warp; batches of grasps run as ``nworld`` worlds of it.

    Args:
        job, model: the world as the other backends get it (the CPU judge's options).
        chunk: the most worlds stepped together; smaller grasp sets use the power of two at or above
            their size.
        contacts_per_world, constraints_per_world: contact and constraint capacity; a batch that
            fills either at any step is rerun with twice the capacity (MuJoCo Warp would drop
            what does not fit).
    """

    def __init__(self, job, model, *, chunk: int = 4096, contacts_per_world: int = 64,
                 constraints_per_world: int | None = None):
        wp, mjw = _warp()
        self.job, self.model, self.chunk = job, model, chunk
        self.contacts_per_world = contacts_per_world
        self.constraints_per_world = constraints_per_world
        self.device = wp.get_device()
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(model)
        self._data: dict[int, dict] = {}  # batch size -> device data, saved state, captured step
        self.steps_simulated = 0

    # ------------------------------------------------------------------ data of one batch size
    def _size(self, n: int) -> int:
        return min(self.chunk, batch_bucket(n))

    def _make(self, B: int):
        wp, mjw = _warp()
        cap = self.contacts_per_world
        nj = self.constraints_per_world or max(6 * cap + 2 * self.model.nv, 64)
        with wp.ScopedDevice(self.device):
            d = mjw.make_data(self.model, nworld=B, naconmax=B * cap, njmax=nj)
            saved = {k: wp.clone(getattr(d, k)) for k in ("qpos", "qvel", "act", "qacc_warmstart", "time")}
            peak = wp.zeros(2, dtype=int)
        return {"d": d, "saved": saved, "graph": None, "njmax": nj, "peak": peak}

    def _get(self, B: int):
        if B not in self._data:
            self._data[B] = self._make(B)
        return self._data[B]

    def _grow(self, B: int):
        self.contacts_per_world *= 2
        if self.constraints_per_world:
            self.constraints_per_world *= 2
        self._data.pop(B, None)

    def _full(self, slot) -> bool:
        """Whether any step since the batch was placed filled the contact or constraint capacity."""
        nacon, nefc = (int(x) for x in slot["peak"].numpy())
        return nacon >= slot["d"].naconmax or nefc >= slot["njmax"]

    def _watch(self, slot):
        wp, _ = _warp()
        d = slot["d"]
        wp.launch(_peak_kernel(), dim=d.nworld, inputs=[d.nacon, d.nefc, slot["peak"]], device=self.device)

    def _physics_step(self, slot):
        _, mjw = _warp()
        mjw.step(self.m, slot["d"])
        self._watch(slot)

    # ------------------------------------------------------------------ host <-> device
    def _place(self, slot, batch, offset=None):
        """Every world at its grasp's pose (the CPU worker's ``_place``) and ``forward``."""
        _, mjw = _warp()
        j, m, d = self.job, self.model, slot["d"]
        B = d.nworld
        mjw.reset_data(self.m, d)
        qpos = np.tile(m.qpos0, (B, 1))
        a = j.base_qpos_adr
        pos = batch.base_pos if offset is None else batch.base_pos + np.einsum("nij,j->ni", batch.R, offset)
        qpos[:, a : a + 3] = pos
        qpos[:, a + 3 : a + 7] = batch.base_quat
        qpos[:, j.qpos_adr] = batch.qj
        mocap_pos, mocap_quat = d.mocap_pos.numpy().copy(), d.mocap_quat.numpy().copy()  # the model's, after the reset
        mocap_pos[:, j.mocap_id] = pos
        mocap_quat[:, j.mocap_id] = batch.base_quat
        ctrl = np.zeros((B, m.nu))
        if len(j.actuator_ids):
            ctrl[:, j.actuator_ids] = batch.ctrl_grasp
        d.qpos.assign(qpos.astype(np.float32))
        d.mocap_pos.assign(mocap_pos.astype(np.float32))
        d.mocap_quat.assign(mocap_quat.astype(np.float32))
        d.ctrl.assign(ctrl.astype(np.float32))
        mjw.forward(self.m, d)
        slot["peak"].zero_()
        self._watch(slot)

    def _step(self, slot, n: int):
        wp, _ = _warp()
        if n <= 0:
            return
        if self.device.is_cuda:
            if slot["graph"] is None:
                self._physics_step(slot)  # compiles and loads every kernel before the capture
                n -= 1
                with wp.ScopedCapture(device=self.device) as cap:
                    self._physics_step(slot)
                slot["graph"] = cap.graph
                n -= 1
            for _ in range(n):
                wp.capture_launch(slot["graph"])
        else:
            for _ in range(n):
                self._physics_step(slot)

    # ------------------------------------------------------------------ protocols
    def collision(self, batch, shift: float, progress=None) -> dict[str, np.ndarray]:
        return self._chunks(batch, lambda slot, b: self._collision_chunk(slot, b, SHIFTS * shift))

    def _collision_chunk(self, slot, b, offsets):
        n = len(b.target)
        pen = np.zeros((n, 7), np.float32)
        kind = np.full((n, 7), -1, np.int8)
        for s, off in enumerate(offsets):
            self._place(slot, b, off)
            if self._full(slot):
                return None
            pen[:, s], kind[:, s], _ = _per_world(slot["d"], self.job.geom_owner, b.target)
        return {"penetration": pen, "collision_kind": kind}

    def dynamic(self, batch, schedule, max_speed: float, *, early_exit: bool = True,
                reject_tol: float | None = None) -> dict[str, np.ndarray]:
        """Raw checks of a dynamic protocol, in the CPU worker's layout. With ``early_exit`` a grasp
        records nothing after its first failed check (as on the CPU) and a batch stops once every
        grasp in it is decided; its worlds are still stepped until then."""
        segments = schedule.segments()
        C = len(schedule.labels)
        return self._chunks(batch, lambda slot, b: self._dynamic_chunk(slot, b, segments, C, max_speed,
                                                                       early_exit, reject_tol))

    def _dynamic_chunk(self, slot, b, segments, C, max_speed, early_exit, reject_tol):
        wp, _ = _warp()
        j, m, d = self.job, self.model, slot["d"]
        B, n, nd = d.nworld, len(b.target), len(j.dof_joint)  # n == B: chunks arrive padded
        owner = j.geom_owner
        bodies = np.asarray(j.object_bodies)[b.target]
        world_ids = np.arange(B)
        out = {
            "penetration0": np.zeros(n, np.float32), "collision_kind": np.full(n, -1, np.int8),
            "contact": np.full((n, C), -1, np.int8), "n_contacts": np.zeros((n, C), np.int16),
            "unstable": np.zeros((n, C), bool), "object_z": np.full((n, C), np.nan, np.float32),
            "object_z0": np.zeros(n, np.float32), "q_after_close": np.full((n, nd), np.nan, np.float32),
        }
        self._place(slot, b)
        if self._full(slot):
            return None
        out["penetration0"], out["collision_kind"], _ = _per_world(d, owner, b.target)
        out["object_z0"] = d.xpos.numpy()[world_ids, bodies, 2]
        live = np.zeros(B, bool)
        live[:n] = True
        if reject_tol is not None:
            live[:n] &= out["penetration0"] <= reject_tol
        c0, c1 = np.zeros((B, m.nu)), np.zeros((B, m.nu))
        if len(j.actuator_ids):
            c0[:, j.actuator_ids] = b.ctrl_grasp
            c1[:, j.actuator_ids] = b.ctrl_closed
        mocap0 = d.mocap_pos.numpy().copy()  # on the CPU device numpy() is a view of the live array
        xfrc = np.zeros((B, m.nbody, 6), np.float32)
        last = {}  # what the device holds: a row's inputs are written only when they change
        for nsteps, alpha, lift, force, restore, save, check in segments:
            if early_exit and not live.any():
                break
            if restore:
                for k, v in slot["saved"].items():
                    wp.copy(getattr(d, k), v)
            if last.get("alpha") != alpha:
                d.ctrl.assign((c0 + alpha * (c1 - c0)).astype(np.float32))
            if last.get("lift") != lift:
                mp = mocap0.copy()
                mp[:, j.mocap_id, 2] += lift
                d.mocap_pos.assign(mp)
            pushed = (force, live.tobytes()) if any(force) else None
            if last.get("push", 0) != pushed:
                xfrc[:] = 0.0
                if pushed:
                    xfrc[world_ids, bodies, :3] = (b.R @ np.asarray(force)) * live[:, None]
                d.xfrc_applied.assign(xfrc)
            last = {"alpha": alpha, "lift": lift, "push": pushed}
            self._step(slot, nsteps)
            self.steps_simulated += B * nsteps
            if save:
                for k, v in slot["saved"].items():
                    wp.copy(v, getattr(d, k))
            if check < 0:
                continue
            # the device's peak covers every step since the placement, so reading it at the checks
            # (not after each short pulse segment) keeps the GPU's queue full between them
            if self._full(slot):
                return None
            _, _, nc = _per_world(d, owner, b.target)
            qpos, qvel = d.qpos.numpy(), d.qvel.numpy()
            bad = (~np.isfinite(qpos).all(1) | ~np.isfinite(qvel).all(1)
                   | (np.nan_to_num(np.abs(qvel), nan=np.inf).max(1, initial=0.0) > max_speed))
            z = d.xpos.numpy()[world_ids, bodies, 2]
            on = live.copy()
            if check == 0:
                out["q_after_close"][on] = qpos[on][:, j.qpos_adr][:, j.dof_joint]
            out["unstable"][on, check] = bad[on]
            out["n_contacts"][on, check] = nc[on]
            out["contact"][on, check] = (nc[on] > 0).astype(np.int8)
            out["object_z"][on, check] = z[on]
            if early_exit:
                live &= ~(bad | (nc == 0))
        if self._full(slot):  # steps after the last check, if any
            return None
        return out

    def _chunks(self, batch, fn):
        """``fn(slot, sub-batch)`` over fixed-size chunks; a chunk that overflowed the contact or
        constraint capacity is rerun with twice the capacity."""
        n = len(batch)
        size = self._size(n)
        res = []
        for s in range(0, n, size):
            idx = np.minimum(np.arange(s, s + size), n - 1)
            take = min(size, n - s)
            while True:
                out = fn(self._get(size), batch.take(idx))
                if out is not None:
                    break
                self._grow(size)
            res.append({k: v[:take] for k, v in out.items()})
        return {k: np.concatenate([r[k] for r in res]) for k in res[0]}

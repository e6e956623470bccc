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

from ._job import GRIPPER, TABLE
from ._world import batch_bucket


_READY: list = []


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


def _penetration(geom, dist, owner, target) -> tuple[float, int]:
    """The CPU worker's rule for one world's contacts (``geom`` (k, 2), ``dist`` (k,))."""
    if len(dist) == 0:
        return 0.0, -1
    o1, o2 = owner[geom[:, 0]], owner[geom[:, 1]]
    grip = (o1 == GRIPPER) | (o2 == GRIPPER)
    if not grip.any():
        return 0.0, -1
    other = np.where(o1 == GRIPPER, o2, o1)[grip]
    depth = -dist[grip]
    k = int(np.argmax(depth))
    if depth[k] <= 0:
        return 0.0, -1
    return float(depth[k]), 2 if other[k] == TABLE else (0 if other[k] == target else 1)


class WarpWorld:
    """A world compiled once for MuJoCo Warp; batches of grasps run as ``nworld`` worlds of it.

    Args:
        job, model: the world as the other backends get it (the CPU judge's options).
        chunk: the most worlds stepped together; smaller grasp sets use the power of two at or above
            their size.
        contacts_per_world, constraints_per_world: contact and constraint capacity; a batch that
            fills either is rerun with twice the capacity (MuJoCo Warp would drop what does not fit).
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
        self._data: dict[int, tuple] = {}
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
        return {"d": d, "saved": saved, "graph": None, "cap": cap, "njmax": nj}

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
        d = slot["d"]
        return int(d.nacon.numpy()[0]) >= d.naconmax or int(d.nefc.numpy().max(initial=0)) >= slot["njmax"]

    # ------------------------------------------------------------------ host <-> device
    def _place(self, slot, batch, offset=None):
        """Every world at its grasp's pose (the CPU worker's ``_place``) and ``forward``."""
        wp, mjw = _warp()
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

    @staticmethod
    def _contacts(d):
        """Each world's contacts: (geom (k, 2), dist (k,)) per world index."""
        n = min(int(d.nacon.numpy()[0]), d.naconmax)
        c = d.contact
        geom, dist, world = c.geom.numpy()[:n], c.dist.numpy()[:n], c.worldid.numpy()[:n]
        order = np.argsort(world, kind="stable")
        bounds = np.searchsorted(world[order], np.arange(d.nworld + 1))
        return geom[order], dist[order], bounds

    def _step(self, slot, n: int):
        wp, mjw = _warp()
        d = slot["d"]
        if n <= 0:
            return
        if self.device.is_cuda:
            if slot["graph"] is None:
                mjw.step(self.m, d)  # compiles and loads every kernel before the capture
                n -= 1
                with wp.ScopedCapture(device=self.device) as cap:
                    mjw.step(self.m, d)
                slot["graph"] = cap.graph
                n -= 1
            for _ in range(n):
                wp.capture_launch(slot["graph"])
        else:
            for _ in range(n):
                mjw.step(self.m, d)

    # ------------------------------------------------------------------ protocols
    def collision(self, batch, shift: float, progress=None) -> dict[str, np.ndarray]:
        offsets = np.concatenate([np.zeros((1, 3)), np.repeat(np.eye(3), 2, axis=0) * np.tile([1.0, -1.0], 3)[:, None]]) * shift
        return self._chunks(batch, lambda slot, b: self._collision_chunk(slot, b, offsets))

    def _collision_chunk(self, slot, b, offsets):
        n = len(b.target)
        pen = np.zeros((n, 7), np.float32)
        kind = np.full((n, 7), -1, np.int8)
        for s, off in enumerate(offsets):
            self._place(slot, b, off)
            if self._full(slot):
                return None
            geom, dist, bounds = self._contacts(slot["d"])
            for i in range(n):
                lo, hi = bounds[i], bounds[i + 1]
                pen[i, s], kind[i, s] = _penetration(geom[lo:hi], dist[lo:hi], self.job.geom_owner, int(b.target[i]))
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
        out = {
            "penetration0": np.zeros(n, np.float32), "collision_kind": np.full(n, -1, np.int8),
            "contact": np.full((n, C), -1, np.int8), "n_contacts": np.zeros((n, C), np.int16),
            "unstable": np.zeros((n, C), bool), "object_z": np.full((n, C), np.nan, np.float32),
            "object_z0": np.zeros(n, np.float32), "q_after_close": np.full((n, nd), np.nan, np.float32),
        }
        self._place(slot, b)
        if self._full(slot):
            return None
        geom, dist, bounds = self._contacts(d)
        xpos = d.xpos.numpy()
        for i in range(n):
            lo, hi = bounds[i], bounds[i + 1]
            out["penetration0"][i], out["collision_kind"][i] = _penetration(geom[lo:hi], dist[lo:hi], owner, int(b.target[i]))
            out["object_z0"][i] = xpos[i, bodies[i], 2]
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
        world_ids = np.arange(B)
        for nsteps, alpha, lift, force, restore, save, check in segments:
            if early_exit and not live.any():
                break
            if restore:
                for k, v in slot["saved"].items():
                    wp.copy(getattr(d, k), v)
            d.ctrl.assign((c0 + alpha * (c1 - c0)).astype(np.float32))
            mp = mocap0.copy()
            mp[:, j.mocap_id, 2] += lift
            d.mocap_pos.assign(mp)
            xfrc[:] = 0.0
            if any(force):
                xfrc[world_ids, bodies, :3] = (b.R @ np.asarray(force)) * live[:, None]
            d.xfrc_applied.assign(xfrc)
            self._step(slot, nsteps)
            self.steps_simulated += B * nsteps
            if save:
                for k, v in slot["saved"].items():
                    wp.copy(v, getattr(d, k))
            if check < 0:
                continue
            if self._full(slot):
                return None
            geom, dist, bounds = self._contacts(d)
            qpos, qvel, xpos = d.qpos.numpy(), d.qvel.numpy(), d.xpos.numpy()
            for i in np.flatnonzero(live[:n]):
                lo, hi = bounds[i], bounds[i + 1]
                g = geom[lo:hi]
                o1, o2 = owner[g[:, 0]], owner[g[:, 1]]
                tgt = int(b.target[i])
                nc = int((((o1 == GRIPPER) & (o2 == tgt)) | ((o2 == GRIPPER) & (o1 == tgt))).sum())
                bad = bool(not np.all(np.isfinite(qpos[i])) or not np.all(np.isfinite(qvel[i]))
                           or np.abs(qvel[i]).max(initial=0.0) > max_speed)
                if check == 0:
                    out["q_after_close"][i] = qpos[i, j.qpos_adr][j.dof_joint]
                out["unstable"][i, check] = bad
                out["n_contacts"][i, check] = nc
                out["contact"][i, check] = int(nc > 0)
                out["object_z"][i, check] = xpos[i, bodies[i], 2]
                if early_exit and (bad or nc == 0):
                    live[i] = False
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
